//! The ECS pipeline as an explicit step, like rapier's: one schedule per stage, run in the
//! physics' order by the frame driver every architecture shares, and timed, so each stage's cost
//! is reported separately.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::ScheduleLabel;
use bevy_tasks::{ComputeTaskPool, TaskPoolBuilder};
use glam::Vec3;

use super::components::*;
use super::resources::*;
use super::systems::{collision, forces, integration, topology};
use crate::architectures::pipeline::{FrameDriver, Stages};
use crate::collision::{
    BodyPairFilter, BoxCollider, ColliderContacts, ColliderFilter, ColliderTally, DriveError, FrameContacts, Pose,
    SceneShapeCollider, ShapeCollider, SoftContacts,
};
use crate::diagnostics::{
    BodyState, FrameMetrics, FrameReport, MemoryUse, MetricsAccumulator, SceneState, SimulationError,
};
use crate::forces::{Pull, PullError, Push, PushError, Wind, WindError};
use crate::model::SceneModel;

/// Schedule of the topology stage, run once per frame.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct TopologyStage;
/// Schedule of the force stage, run every step.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct ForceStage;
/// Schedule of the collision stage, run every step.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct CollisionStage;
/// Schedule of the integration stage, run every step.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct IntegrationStage;

/// Sets the number of threads the simulations use (the size of Bevy's compute pool, which the ECS
/// scheduler and `par_iter` use, and of each packed simulation's crew), and returns the number in
/// force. It is global to the process: the first call (or the first simulation built) fixes it,
/// and later calls only report it.
pub fn init_thread_pool(threads: Option<usize>) -> usize {
    let threads = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1))
        .max(1);
    // Already built (by an earlier call or by the application) is fine: it is kept.
    ComputeTaskPool::get_or_init(|| {
        TaskPoolBuilder::new()
            .num_threads(threads)
            .thread_name("wobble".into())
            .build()
    })
    .thread_num()
}

/// How the stage schedules run their systems.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimulationOptions {
    /// Run each stage's schedule on Bevy's multi-threaded executor, which runs systems that share
    /// no data side by side. Off by default: no stage has two heavy independent systems, and
    /// handing systems to worker threads costs tens of microseconds per schedule run (measured
    /// in docs/results.md). Either way every per-point system spreads its points over all threads
    /// with `par_iter`, and the results are the same to the bit.
    pub parallel_systems: bool,
}

/// A scene simulated on a `bevy_ecs` world: an entity per mass point, parallel systems.
pub struct Simulation {
    stages: EcsStages,
    driver: FrameDriver,
}

/// The four stage schedules of an architecture that runs on a world.
pub(crate) struct StageSchedules {
    pub topology: Schedule,
    pub forces: Schedule,
    pub collisions: Schedule,
    pub integration: Schedule,
}

impl StageSchedules {
    /// The topology, force, collision and integration schedules, each on the single-threaded
    /// executor unless `options` ask for Bevy's multi-threaded one.
    pub(crate) fn new(schedules: [Schedule; 4], options: SimulationOptions) -> Self {
        let [mut topology, mut forces, mut collisions, mut integration] = schedules;
        if !options.parallel_systems {
            for schedule in [&mut topology, &mut forces, &mut collisions, &mut integration] {
                schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
            }
        }
        Self {
            topology,
            forces,
            collisions,
            integration,
        }
    }
}

/// The world and the stage schedules, as the frame driver runs them.
pub(crate) struct EcsStages {
    world: World,
    schedules: StageSchedules,
    /// Body entities in scene order.
    bodies: Vec<Entity>,
    /// Spring count as of the last rebuild, per body.
    spring_counts: Vec<usize>,
    has_dynamic: bool,
}

impl Simulation {
    /// Spawns the scene into a new world and builds the stage schedules, with default options.
    pub fn new(model: &SceneModel) -> Self {
        Self::with_options(model, SimulationOptions::default())
    }

    /// Spawns the scene into a new world and builds the stage schedules.
    pub fn with_options(model: &SceneModel, options: SimulationOptions) -> Self {
        init_thread_pool(None);
        let mut world = World::new();
        world.insert_resource(SimulationConfig::of(model));
        world.insert_resource(SimulationClock::of(model));
        world.init_resource::<ColliderPoses>();
        world.init_resource::<ShapePoses>();
        world.insert_resource(SceneColliderFilter(ColliderFilter::of(model)));
        world.init_resource::<ContactCounters>();
        world.init_resource::<ContactReports>();
        world.insert_resource(SoftContactsOfStep(SoftContacts::with_filter(BodyPairFilter::of(model))));
        world.init_resource::<ActivePull>();
        let (bodies, has_dynamic) = spawn_scene(&mut world, model);
        let schedules = StageSchedules::new(stage_schedules(), options);
        Self {
            stages: EcsStages {
                world,
                schedules,
                bodies,
                spring_counts: model.bodies.iter().map(|b| b.springs.spring_count()).collect(),
                has_dynamic,
            },
            driver: FrameDriver::of(model),
        }
    }

    /// The ECS world, for inspection or for adding systems and components of one's own.
    pub fn world(&self) -> &World {
        &self.stages.world
    }

    /// Mutable access to the world.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.stages.world
    }

    /// Frames completed.
    pub fn frame(&self) -> u64 {
        self.driver.frame()
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.driver.time()
    }

    /// Springs in the scene now.
    pub fn spring_count(&self) -> usize {
        self.stages.spring_count()
    }

    /// Pulls one point towards a target in every step from now on; `None` releases it.
    pub fn set_pull(&mut self, pull: Option<Pull>) -> Result<(), PullError> {
        let entity = match &pull {
            None => None,
            Some(pull) => {
                let sizes = self.stages.body_sizes();
                pull.validate(&sizes)?;
                self.stages
                    .world
                    .get::<SoftBody>(self.stages.bodies[pull.body])
                    .map(|s| (s.points[pull.point], *pull))
            }
        };
        self.stages.world.resource_mut::<ActivePull>().0 = entity;
        Ok(())
    }

    /// Drives shaped collider `index` to `target` over the next frame (see
    /// [`crate::architectures::Architecture::drive_shaped_collider`]): the collider's entity
    /// takes the driven path.
    pub fn drive_shaped_collider(&mut self, index: usize, target: Pose) -> Result<(), DriveError> {
        self.driver.drive_shaped_collider(index, target)?;
        let driven = self.driver.shaped_colliders()[index].clone();
        let world = &mut self.stages.world;
        // The entities in the order the posing system meets them, which is scene order.
        if let Some(mut shape) = world.query::<&mut SceneShape>().iter_mut(world).nth(index) {
            shape.0 = driven;
        }
        Ok(())
    }

    /// The shaped colliders as they move now.
    pub fn shaped_colliders(&self) -> &[SceneShapeCollider] {
        self.driver.shaped_colliders()
    }

    /// Pushes points from outside over the next frame (see
    /// [`crate::architectures::Architecture::push`]).
    pub fn push(&mut self, push: Push) -> Result<(), PushError> {
        self.driver.push(push, &self.stages.body_sizes())
    }

    /// Turns contact reports on or off (see
    /// [`crate::architectures::Architecture::set_contact_reports`]).
    pub fn set_contact_reports(&mut self, on: bool) {
        self.driver.set_contact_reports(&mut self.stages, on);
    }

    /// Each collider's contacts over the last frame, when reports are on.
    pub fn collider_contacts(&self) -> Option<&ColliderContacts> {
        self.driver.collider_contacts()
    }

    /// Sets the air (see [`crate::architectures::Architecture::set_wind`]).
    pub fn set_wind(&mut self, wind: Option<Wind>) -> Result<(), WindError> {
        self.driver.set_wind(wind)
    }

    /// Every spring now, per body, as `[lower, higher]` point indices, read from the point
    /// entities' spring lists.
    pub fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>> {
        self.stages.spring_pairs()
    }

    /// Bytes of component data: the per-point components (state) and every point's springs and
    /// each body's spring graph (topology); the ECS's own tables and indices are not counted.
    pub fn memory(&self) -> MemoryUse {
        self.stages.memory()
    }

    /// Number of mass points.
    pub fn point_count(&self) -> usize {
        self.stages.point_count()
    }

    /// Runs one frame: the topology stage once, then `substeps` steps of forces, collisions and
    /// integration. Fails if any point's state stops being finite.
    pub fn step_frame(&mut self) -> Result<FrameReport, SimulationError> {
        self.driver.run_frame(&mut self.stages, None)
    }

    /// Every point's position and velocity, per body, in index order.
    pub fn state(&self) -> SceneState {
        SceneState {
            frame: self.frame(),
            time: self.time(),
            bodies: self.stages.body_states(),
        }
    }

    /// Momentum, energies and extents of the scene now, summed in scene order.
    pub fn metrics(&self) -> FrameMetrics {
        self.stages.metrics()
    }
}

impl Stages for EcsStages {
    /// The clock resource the systems read.
    fn set_clock(&mut self, clock: SimulationClock) {
        *self.world.resource_mut::<SimulationClock>() = clock;
    }

    /// The force schedule poses the scene's boxes (`update_collider_poses`, from the `SceneBox`
    /// entities).
    fn moves_scene_boxes(&self) -> bool {
        true
    }

    fn has_dynamic_topology(&self) -> bool {
        self.has_dynamic
    }

    fn topology(&mut self) {
        self.schedules.topology.run(&mut self.world);
        let dynamic = self.world.resource::<DynamicTopology>();
        for (count, frame) in self.spring_counts.iter_mut().zip(&dynamic.0) {
            if frame.query.is_some() {
                *count = frame.graph.spring_count();
            }
        }
    }

    fn forces(&mut self) {
        self.world.resource::<ContactCounters>().reset();
        self.schedules.forces.run(&mut self.world);
    }

    /// Nothing: the force schedule applies the pull (`apply_pull`, from [`ActivePull`]).
    fn pull(&mut self, _pull: &Pull, _dt: f32) {}

    fn drive_point(&mut self, body: usize, point: usize, velocity_of: impl FnOnce(Vec3, Vec3, f32) -> Vec3) {
        let entity = self
            .bodies
            .get(body)
            .and_then(|&b| self.world.get::<SoftBody>(b)?.points.get(point).copied());
        let Some(entity) = entity else {
            return;
        };
        let (Some(position), Some(mass)) = (self.world.get::<Position>(entity), self.world.get::<PointMass>(entity))
        else {
            return;
        };
        let (position, inverse_mass) = (position.0, mass.inverse_mass);
        if let Some(mut velocity) = self.world.get_mut::<Velocity>(entity) {
            velocity.0 = velocity_of(position, velocity.0, inverse_mass);
        }
    }

    /// The collision schedule, on the colliders the force schedule posed.
    fn collisions(&mut self, _boxes: &[BoxCollider], _shapes: &[ShapeCollider]) -> u32 {
        self.schedules.collisions.run(&mut self.world);
        self.world.resource::<ContactCounters>().total()
    }

    fn record_contacts(&mut self, tally: Option<ColliderTally>) {
        self.world.resource_mut::<ContactReports>().0 = tally;
    }

    fn take_step_contacts(&mut self, frame: &mut FrameContacts) {
        if let Some(tally) = &self.world.resource::<ContactReports>().0 {
            tally.take_step_into(frame);
        }
    }

    fn body_sizes(&self) -> Vec<usize> {
        self.bodies
            .iter()
            .map(|&b| self.world.get::<SoftBody>(b).map_or(0, |s| s.points.len()))
            .collect()
    }

    fn integration(&mut self) {
        self.schedules.integration.run(&mut self.world);
    }

    fn spring_count(&self) -> usize {
        self.spring_counts.iter().sum()
    }

    /// Every spring now, per body, as `[lower, higher]` point indices, read from the point
    /// entities' spring lists.
    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>> {
        self.bodies
            .iter()
            .filter_map(|&b| self.world.get::<SoftBody>(b))
            .map(|body| {
                let mut pairs = Vec::new();
                for (i, &e) in body.points.iter().enumerate() {
                    for s in self.world.get::<Springs>(e).map_or(&[][..], |s| &s.0[..]) {
                        if let Some(other) = self.world.get::<BodyMember>(s.other)
                            && other.index as usize > i
                        {
                            pairs.push([i as u32, other.index]);
                        }
                    }
                }
                pairs
            })
            .collect()
    }

    fn check_finite(&mut self, frame: u64) -> Result<(), SimulationError> {
        let mut worst: Option<(u32, Entity, u32, &'static str, String)> = None;
        let mut query = self.world.query::<(&BodyMember, &Position, &Velocity)>();
        for (member, pos, vel) in query.iter(&self.world) {
            let bad = if !pos.0.is_finite() {
                Some(("position", pos.0))
            } else if !vel.0.is_finite() {
                Some(("velocity", vel.0))
            } else {
                None
            };
            if let Some((quantity, value)) = bad
                && worst.as_ref().is_none_or(|w| member.id < w.0)
            {
                worst = Some((member.id, member.body, member.index, quantity, format!("{value}")));
            }
        }
        match worst {
            None => Ok(()),
            Some((_, body, point, quantity, value)) => Err(SimulationError::NonFinite {
                body: self
                    .world
                    .get::<SoftBody>(body)
                    .map(|b| b.name.clone())
                    .unwrap_or_default(),
                point,
                frame,
                quantity,
                value,
            }),
        }
    }

    fn body_states(&self) -> Vec<BodyState> {
        self.bodies
            .iter()
            .filter_map(|&b| self.world.get::<SoftBody>(b))
            .map(|body| {
                let mut state = BodyState {
                    name: body.name.clone(),
                    ..Default::default()
                };
                for &e in &body.points {
                    let p = self.world.get::<Position>(e).map_or(Vec3::NAN, |p| p.0);
                    let v = self.world.get::<Velocity>(e).map_or(Vec3::NAN, |v| v.0);
                    state.positions.push(p.to_array());
                    state.velocities.push(v.to_array());
                }
                state
            })
            .collect()
    }

    /// Momentum, energies and extents of the scene now, summed in scene order.
    fn metrics(&self) -> FrameMetrics {
        let mut m = MetricsAccumulator::new(self.world.resource::<SimulationConfig>().gravity);
        for body in self.bodies.iter().filter_map(|&b| self.world.get::<SoftBody>(b)) {
            for &e in &body.points {
                let (Some(p), Some(v), Some(mass)) = (
                    self.world.get::<Position>(e),
                    self.world.get::<Velocity>(e),
                    self.world.get::<PointMass>(e),
                ) else {
                    continue;
                };
                m.add_point(mass.mass, p.0, v.0);
                for s in self.world.get::<Springs>(e).map_or(&[][..], |s| &s.0[..]) {
                    if let Some(q) = self.world.get::<Position>(s.other) {
                        m.add_spring_end(p.0.distance(q.0), s.rest, s.stiffness);
                    }
                }
            }
        }
        m.finish()
    }

    /// Number of mass points.
    fn point_count(&self) -> usize {
        self.bodies
            .iter()
            .map(|&b| self.world.get::<SoftBody>(b).map_or(0, |s| s.points.len()))
            .sum()
    }

    /// Bytes of component data: the per-point components (state) and every point's springs and
    /// each body's spring graph (topology); the ECS's own tables and indices are not counted.
    fn memory(&self) -> MemoryUse {
        let per_point = size_of::<Position>()
            + size_of::<Velocity>()
            + size_of::<Force>()
            + size_of::<PointMass>()
            + size_of::<PointCollider>()
            + size_of::<PointMaterial>()
            + size_of::<BodyMember>()
            + size_of::<Springs>();
        let mut use_ = MemoryUse::default();
        for &b in &self.bodies {
            let Some(body) = self.world.get::<SoftBody>(b) else {
                continue;
            };
            use_.state_bytes += body.points.len() * per_point;
            use_.topology_bytes += body
                .points
                .iter()
                .filter_map(|&p| self.world.get::<Springs>(p))
                .map(|s| s.0.capacity() * size_of::<Spring>())
                .sum::<usize>();
        }
        use_
    }
}

/// Spawns an entity per mass point and one per body, with their springs, and one per scene
/// box; returns the body entities in scene order and whether any body rebuilds its springs.
fn spawn_scene(world: &mut World, model: &SceneModel) -> (Vec<Entity>, bool) {
    let mut dynamic = DynamicTopology::default();
    let mut bodies = Vec::new();
    let mut id = 0u32;
    for (body_index, body) in model.bodies.iter().enumerate() {
        let body_entity = world.spawn_empty().id();
        let is_dynamic = body.settings.topology.is_dynamic();
        let material = PointMaterial {
            damping: body.settings.damping,
            friction: body.settings.friction,
            collides_with_bodies: body.settings.collides_with_bodies,
        };
        let points: Vec<Entity> = (0..body.point_count())
            .map(|i| {
                let member = BodyMember {
                    body: body_entity,
                    body_index: body_index as u32,
                    index: i as u32,
                    id,
                };
                id += 1;
                let mut e = world.spawn((
                    Position(body.positions[i]),
                    Velocity(body.velocities[i]),
                    Force::default(),
                    PointMass {
                        mass: body.masses[i],
                        inverse_mass: body.inverse_mass(i),
                    },
                    PointCollider { radius: body.radii[i] },
                    material,
                    member,
                    Springs::default(),
                ));
                if is_dynamic {
                    e.insert(NeighbourPicks::default());
                }
                e.id()
            })
            .collect();
        for (i, &e) in points.iter().enumerate() {
            let springs = body
                .springs
                .springs_of(i)
                .iter()
                .map(|l| Spring {
                    other: points[l.other as usize],
                    rest: l.rest,
                    stiffness: l.stiffness,
                })
                .collect();
            world.entity_mut(e).insert(Springs(springs));
        }
        dynamic.0.push(DynamicBodyScratch {
            query: if is_dynamic {
                body.settings.topology.query()
            } else {
                None
            },
            graph: body.springs.clone(),
            entities: points.clone(),
            ..Default::default()
        });
        world.entity_mut(body_entity).insert(SoftBody {
            name: body.name.clone(),
            index: body_index as u32,
            settings: body.settings.clone(),
            points,
            triangles: body.triangles.clone(),
        });
        bodies.push(body_entity);
    }
    let has_dynamic = dynamic.0.iter().any(|f| f.query.is_some());
    world.insert_resource(dynamic);
    spawn_colliders(world, model);
    (bodies, has_dynamic)
}

/// An entity for each of the scene's boxes and shaped colliders, in scene order.
fn spawn_colliders(world: &mut World, model: &SceneModel) {
    for collider in &model.colliders {
        world.spawn(SceneBox(collider.clone()));
    }
    for collider in &model.shaped_colliders {
        world.spawn(SceneShape(collider.clone()));
    }
}

/// The topology, force, collision and integration schedules and their systems.
fn stage_schedules() -> [Schedule; 4] {
    let mut topology_schedule = Schedule::new(TopologyStage);
    topology_schedule.add_systems(
        (
            topology::collect_dynamic_bodies,
            topology::pick_neighbours,
            topology::link_picked_springs,
            topology::write_picked_springs,
        )
            .chain(),
    );
    let mut force_schedule = Schedule::new(ForceStage);
    // The collider update shares no data with the force systems, so the multi-threaded
    // executor runs it beside them.
    force_schedule.add_systems((
        collision::update_collider_poses,
        (forces::accumulate_forces, forces::apply_forces, forces::apply_pull).chain(),
    ));
    let mut collision_schedule = Schedule::new(CollisionStage);
    collision_schedule.add_systems(
        (
            collision::snapshot_soft_contacts,
            collision::resolve_soft_contacts,
            collision::resolve_scene_contacts,
        )
            .chain(),
    );
    let mut integration_schedule = Schedule::new(IntegrationStage);
    integration_schedule.add_systems(integration::integrate_point_positions);

    [
        topology_schedule,
        force_schedule,
        collision_schedule,
        integration_schedule,
    ]
}
