//! The data-oriented layout on the same ECS: an entity per body whose components are packed
//! arrays (structure of arrays, springs in compressed rows), with systems that run over every
//! point of a body in parallel chunks.

use bevy_ecs::prelude::*;
use bevy_tasks::{ComputeTaskPool, ParallelSliceMut};
use glam::Vec3;

use super::pipeline::{Stages, StepConfig};
use crate::collision::{BoxCollider, ContactPoint, collide_point_with_scene};
use crate::diagnostics::{BodyState, FrameMetrics, MetricsAccumulator, SimulationError, find_non_finite};
use crate::ecs::SimulationOptions;
use crate::ecs::resources::{ColliderPoses, ContactCounters, SimulationConfig, SoftContactSnapshot};
use crate::ecs::systems::{MIN_POINTS_PER_TASK, PARALLEL_THRESHOLD};
use crate::forces::{Pull, point_force, pulled_velocity};
use crate::integration::{integrate_position, integrate_velocity};
use crate::model::{BodySettings, SceneModel};
use crate::topology::{NeighbourQuery, PointGrid, SpringGraph, rebuild_springs};

/// Which body this is and where its points start in the scene's order.
#[derive(Component, Clone, Debug)]
pub struct PackedBody {
    /// Name.
    pub name: String,
    /// Index of the body in the scene.
    pub index: u32,
    /// Scene-wide index of its first point.
    pub first_global: u32,
    /// Shared settings.
    pub settings: BodySettings,
}

/// Positions of all the body's points.
#[derive(Component, Clone, Debug, Default)]
pub struct Positions(pub Vec<Vec3>);
/// Velocities of all the body's points.
#[derive(Component, Clone, Debug, Default)]
pub struct Velocities(pub Vec<Vec3>);
/// Forces on all the body's points.
#[derive(Component, Clone, Debug, Default)]
pub struct Forces(pub Vec<Vec3>);
/// Masses and inverse masses (zero for pinned points).
#[derive(Component, Clone, Debug, Default)]
pub struct Masses {
    /// kg.
    pub mass: Vec<f32>,
    /// 1/kg.
    pub inverse: Vec<f32>,
}
/// Collision half extents.
#[derive(Component, Clone, Debug, Default)]
pub struct Radii(pub Vec<f32>);
/// The body's springs in compressed rows.
#[derive(Component, Clone, Debug, Default)]
pub struct SpringRows(pub SpringGraph);
/// Scratch for rebuilding every-frame topologies.
#[derive(Component, Clone, Debug, Default)]
pub struct RebuildScratch {
    query: Option<NeighbourQuery>,
    grid: PointGrid,
}

/// Points per parallel task for a body of `len` points: one task per thread, never fewer than
/// [`MIN_POINTS_PER_TASK`]; `None` when the body should be updated on the calling thread (small
/// body, or a pool of one thread, where a hand-off to the worker only adds latency).
fn parallel_chunk(len: usize) -> Option<usize> {
    let threads = ComputeTaskPool::get().thread_num();
    (len >= PARALLEL_THRESHOLD && threads > 1).then(|| len.div_ceil(threads).max(MIN_POINTS_PER_TASK))
}

/// Runs `update(i, item)` for every element, in parallel chunks for large bodies.
fn for_each_index<T: Send>(mut items: &mut [T], update: impl Fn(usize, &mut T) + Send + Sync) {
    if let Some(chunk_len) = parallel_chunk(items.len()) {
        items.par_chunk_map_mut(ComputeTaskPool::get(), chunk_len, |chunk, slice| {
            for (k, item) in slice.iter_mut().enumerate() {
                update(chunk * chunk_len + k, item);
            }
        });
    } else {
        for (i, item) in items.iter_mut().enumerate() {
            update(i, item);
        }
    }
}

/// Runs `update(i, position, velocity)` for every point, in parallel chunks for large bodies, and
/// returns the sum of what it returned (each task sums its own, so no counter is shared per point).
fn for_each_pair(
    positions: &mut [Vec3],
    velocities: &mut [Vec3],
    update: impl Fn(usize, &mut Vec3, &mut Vec3) -> u32 + Send + Sync,
) -> u32 {
    if let Some(chunk_len) = parallel_chunk(positions.len()) {
        let update = &update;
        let sums = ComputeTaskPool::get().scope(|scope| {
            for (chunk, (ps, vs)) in positions
                .chunks_mut(chunk_len)
                .zip(velocities.chunks_mut(chunk_len))
                .enumerate()
            {
                scope.spawn(async move {
                    ps.iter_mut()
                        .zip(vs.iter_mut())
                        .enumerate()
                        .map(|(k, (p, v))| update(chunk * chunk_len + k, p, v))
                        .sum::<u32>()
                });
            }
        });
        sums.into_iter().sum()
    } else {
        positions
            .iter_mut()
            .zip(velocities.iter_mut())
            .enumerate()
            .map(|(i, (p, v))| update(i, p, v))
            .sum()
    }
}

fn rebuild_packed_springs(mut bodies: Query<(&PackedBody, &Positions, &mut SpringRows, &mut RebuildScratch)>) {
    for (body, positions, mut rows, mut scratch) in &mut bodies {
        let Some(query) = scratch.query else { continue };
        let graph = rebuild_springs(
            &positions.0,
            query,
            body.settings.spring_rule(),
            &rows.0,
            &mut scratch.grid,
            true,
        );
        rows.0 = graph;
    }
}

fn accumulate_packed_forces(
    config: Res<SimulationConfig>,
    mut bodies: Query<(&PackedBody, &Positions, &Velocities, &Masses, &SpringRows, &mut Forces)>,
) {
    let c = *config;
    for (body, p, v, m, rows, mut forces) in &mut bodies {
        let (p, v, damping, rows) = (&p.0, &v.0, body.settings.damping, &rows.0);
        for_each_index(&mut forces.0, |i, force| {
            let ends = rows
                .springs_of(i)
                .iter()
                .map(|l| (p[l.other as usize], v[l.other as usize], l.rest, l.stiffness));
            *force = point_force(m.mass[i], p[i], v[i], damping, c.gravity, c.drag, ends);
        });
    }
}

fn apply_packed_forces(config: Res<SimulationConfig>, mut bodies: Query<(&Forces, &Masses, &mut Velocities)>) {
    let dt = config.dt;
    for (forces, masses, mut velocities) in &mut bodies {
        for_each_index(&mut velocities.0, |i, v| {
            *v = integrate_velocity(*v, forces.0[i], masses.inverse[i], dt)
        });
    }
}

fn snapshot_packed_contacts(
    config: Res<SimulationConfig>,
    mut snapshot: ResMut<SoftContactSnapshot>,
    bodies: Query<(&PackedBody, &Positions, &Velocities, &Radii, &Masses)>,
) {
    if !config.soft_contacts {
        return;
    }
    let mut ordered: Vec<_> = bodies
        .iter()
        .filter(|(b, ..)| b.settings.collides_with_bodies)
        .collect();
    ordered.sort_by_key(|(b, ..)| b.index);
    snapshot.0.rebuild(ordered.iter().flat_map(|(body, p, v, r, m)| {
        (0..p.0.len()).map(move |i| {
            (
                body.first_global + i as u32,
                ContactPoint {
                    position: p.0[i],
                    velocity: v.0[i],
                    radius: r.0[i],
                    inverse_mass: m.inverse[i],
                    friction: body.settings.friction,
                    body: body.index,
                },
            )
        })
    }));
    snapshot.0.count_all_contacts(true);
}

fn resolve_packed_contacts(
    config: Res<SimulationConfig>,
    snapshot: Res<SoftContactSnapshot>,
    counters: Res<ContactCounters>,
    mut bodies: Query<(&PackedBody, &mut Positions, &mut Velocities)>,
) {
    if !config.soft_contacts || snapshot.0.is_empty() {
        return;
    }
    let contacts = &snapshot.0;
    for (body, mut positions, mut velocities) in &mut bodies {
        if !body.settings.collides_with_bodies {
            continue;
        }
        let first = body.first_global;
        let touched = for_each_pair(&mut positions.0, &mut velocities.0, |i, p, v| {
            let Some(k) = contacts.index_of_global(first + i as u32) else {
                return 0;
            };
            let response = contacts.response(k);
            if response.contacts == 0 {
                return 0;
            }
            *v += response.velocity_change;
            *p += response.position_change;
            1
        });
        counters.soft.fetch_add(touched, std::sync::atomic::Ordering::Relaxed);
    }
}

fn resolve_packed_scene_contacts(
    config: Res<SimulationConfig>,
    poses: Res<ColliderPoses>,
    counters: Res<ContactCounters>,
    mut bodies: Query<(&PackedBody, &Radii, &Masses, &mut Positions, &mut Velocities)>,
) {
    if poses.0.is_empty() {
        return;
    }
    let (dt, boxes) = (config.dt, &poses.0);
    for (body, radii, masses, mut positions, mut velocities) in &mut bodies {
        let friction = body.settings.friction;
        let touched = for_each_pair(&mut positions.0, &mut velocities.0, |i, p, v| {
            if masses.inverse[i] == 0.0 {
                0
            } else {
                collide_point_with_scene(p, v, radii.0[i], friction, boxes, dt)
            }
        });
        counters.scene.fetch_add(touched, std::sync::atomic::Ordering::Relaxed);
    }
}

fn integrate_packed_positions(config: Res<SimulationConfig>, mut bodies: Query<(&Velocities, &mut Positions)>) {
    let dt = config.dt;
    for (velocities, mut positions) in &mut bodies {
        for_each_index(&mut positions.0, |i, p| {
            *p = integrate_position(*p, velocities.0[i], dt)
        });
    }
}

/// The packed (structure-of-arrays) simulation on a `bevy_ecs` world.
pub struct PackedEcs {
    world: World,
    topology: Schedule,
    forces: Schedule,
    collisions: Schedule,
    integration: Schedule,
    bodies: Vec<Entity>,
    config: StepConfig,
    has_dynamic: bool,
}

impl PackedEcs {
    /// Spawns an entity per body with packed components.
    pub fn new(model: &SceneModel, options: SimulationOptions) -> Self {
        crate::ecs::init_thread_pool(None);
        let config = StepConfig::of(model);
        let mut world = World::new();
        world.insert_resource(SimulationConfig {
            gravity: config.gravity,
            drag: config.drag,
            dt: config.dt,
            soft_contacts: config.soft_contacts,
        });
        world.init_resource::<ColliderPoses>();
        world.init_resource::<ContactCounters>();
        world.init_resource::<SoftContactSnapshot>();
        let mut first_global = 0u32;
        let bodies = model
            .bodies
            .iter()
            .enumerate()
            .map(|(b, body)| {
                let n = body.point_count();
                let entity = world.spawn((
                    PackedBody {
                        name: body.name.clone(),
                        index: b as u32,
                        first_global,
                        settings: body.settings.clone(),
                    },
                    Positions(body.positions.clone()),
                    Velocities(body.velocities.clone()),
                    Forces(vec![Vec3::ZERO; n]),
                    Masses {
                        mass: body.masses.clone(),
                        inverse: (0..n).map(|i| body.inverse_mass(i)).collect(),
                    },
                    Radii(body.radii.clone()),
                    SpringRows(body.springs.clone()),
                    RebuildScratch {
                        query: if body.settings.topology.is_dynamic() {
                            body.settings.topology.query()
                        } else {
                            None
                        },
                        grid: PointGrid::default(),
                    },
                ));
                first_global += n as u32;
                entity.id()
            })
            .collect();
        let mut topology = Schedule::default();
        topology.add_systems(rebuild_packed_springs);
        let mut forces = Schedule::default();
        forces.add_systems((accumulate_packed_forces, apply_packed_forces).chain());
        let mut collisions = Schedule::default();
        collisions.add_systems(
            (
                snapshot_packed_contacts,
                resolve_packed_contacts,
                resolve_packed_scene_contacts,
            )
                .chain(),
        );
        let mut integration = Schedule::default();
        integration.add_systems(integrate_packed_positions);
        if !options.parallel_systems {
            for schedule in [&mut topology, &mut forces, &mut collisions, &mut integration] {
                schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
            }
        }
        let has_dynamic = model.bodies.iter().any(|b| b.settings.topology.is_dynamic());
        Self {
            world,
            topology,
            forces,
            collisions,
            integration,
            bodies,
            config,
            has_dynamic,
        }
    }

    fn packed(&self) -> impl Iterator<Item = (&PackedBody, &Positions, &Velocities, &Masses, &SpringRows)> + '_ {
        self.bodies.iter().filter_map(|&e| {
            let w = &self.world;
            Some((
                w.get::<PackedBody>(e)?,
                w.get::<Positions>(e)?,
                w.get::<Velocities>(e)?,
                w.get::<Masses>(e)?,
                w.get::<SpringRows>(e)?,
            ))
        })
    }
}

impl Stages for PackedEcs {
    fn config(&self) -> StepConfig {
        self.config
    }

    fn has_dynamic_topology(&self) -> bool {
        self.has_dynamic
    }

    fn topology(&mut self) {
        self.topology.run(&mut self.world);
    }

    fn forces(&mut self) {
        self.forces.run(&mut self.world);
    }

    fn pull(&mut self, pull: &Pull, dt: f32) {
        // Direct component access: no query state built on the per-step path.
        let Some(&entity) = self.bodies.get(pull.body) else {
            return;
        };
        let w = &self.world;
        let (Some(&x), Some(&inverse_mass)) = (
            w.get::<Positions>(entity).and_then(|p| p.0.get(pull.point)),
            w.get::<Masses>(entity).and_then(|m| m.inverse.get(pull.point)),
        ) else {
            return;
        };
        if let Some(mut velocities) = self.world.get_mut::<Velocities>(entity)
            && let Some(v) = velocities.0.get_mut(pull.point)
        {
            *v = pulled_velocity(x, *v, inverse_mass, pull, dt);
        }
    }

    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>> {
        self.packed().map(|(.., rows)| rows.0.pairs()).collect()
    }

    fn body_sizes(&self) -> Vec<usize> {
        self.packed().map(|(_, p, ..)| p.0.len()).collect()
    }

    fn collisions(&mut self, boxes: &[BoxCollider]) -> u32 {
        {
            let mut poses = self.world.resource_mut::<ColliderPoses>();
            poses.0.clear();
            poses.0.extend_from_slice(boxes);
        }
        self.world.resource::<ContactCounters>().reset();
        self.collisions.run(&mut self.world);
        self.world.resource::<ContactCounters>().total()
    }

    fn integration(&mut self) {
        self.integration.run(&mut self.world);
    }

    fn spring_count(&self) -> usize {
        self.packed().map(|(.., rows)| rows.0.spring_count()).sum()
    }

    fn check_finite(&self, frame: u64) -> Result<(), SimulationError> {
        find_non_finite(
            frame,
            self.packed().flat_map(|(body, p, v, ..)| {
                (0..p.0.len()).map(move |i| (body.name.as_str(), i as u32, p.0[i], v.0[i]))
            }),
        )
    }

    fn body_states(&self) -> Vec<BodyState> {
        self.packed()
            .map(|(body, p, v, ..)| BodyState {
                name: body.name.clone(),
                positions: p.0.iter().map(|x| x.to_array()).collect(),
                velocities: v.0.iter().map(|x| x.to_array()).collect(),
            })
            .collect()
    }

    fn metrics(&self) -> FrameMetrics {
        let mut m = MetricsAccumulator::new(self.config.gravity);
        for (_, p, v, masses, rows) in self.packed() {
            for i in 0..p.0.len() {
                m.add_point(masses.mass[i], p.0[i], v.0[i]);
                for l in rows.0.springs_of(i) {
                    m.add_spring_end(p.0[i].distance(p.0[l.other as usize]), l.rest, l.stiffness);
                }
            }
        }
        m.finish()
    }

    fn point_count(&self) -> usize {
        self.packed().map(|(_, p, ..)| p.0.len()).sum()
    }
}
