//! The dissertation's fastest object-oriented variant (section 5.5): one "master script" object
//! owning an array of mass-point structs and every spring list, updated in plain loops on one
//! thread.

use glam::Vec3;

use super::pipeline::Stages;
use crate::collision::{
    BodyPairFilter, BoxCollider, CollectedBodies, ColliderFilter, ColliderTally, ContactPoint, FrameContacts,
    ShapeCollider, SoftContacts,
};
use crate::diagnostics::{BodyState, FrameMetrics, MemoryUse, MetricsAccumulator, SimulationError, find_non_finite};
use crate::forces::{Pull, point_force, pulled_velocity};
use crate::integration::{integrate_position, integrate_velocity};
use crate::model::{BodySettings, SceneModel, SimulationConfig};
use crate::parallel::OneThread;
use crate::topology::{BodySpringGraph, SpringGraph};

/// One mass point, as the master script stores it.
#[derive(Clone, Copy, Debug)]
struct MassPoint {
    position: Vec3,
    velocity: Vec3,
    force: Vec3,
    mass: f32,
    inverse_mass: f32,
    radius: f32,
    body: u32,
}

/// One end of a spring: the other point's index in the scene-wide array.
#[derive(Clone, Copy, Debug)]
struct SpringEnd {
    other: u32,
    rest: f32,
    stiffness: f32,
}

#[derive(Clone, Debug)]
struct BodyRecord {
    name: String,
    settings: BodySettings,
    first: usize,
    len: usize,
    springs: BodySpringGraph,
}

/// The master-script simulation.
pub struct MasterScript {
    points: Vec<MassPoint>,
    springs: Vec<Vec<SpringEnd>>,
    bodies: Vec<BodyRecord>,
    config: SimulationConfig,
    soft: SoftContacts,
    /// The points' columns the soft-soft stage reads, collected every step.
    collected: CollectedBodies,
    /// The colliders each body meets.
    filter: ColliderFilter,
    /// Where contacts are recorded, when contact reports are on.
    tally: Option<ColliderTally>,
    positions_scratch: Vec<Vec3>,
}

impl MasterScript {
    /// Builds the arrays from the model.
    pub fn new(model: &SceneModel) -> Self {
        let mut points = Vec::with_capacity(model.point_count());
        let mut springs = Vec::with_capacity(model.point_count());
        let mut bodies = Vec::new();
        for (b, body) in model.bodies.iter().enumerate() {
            let first = points.len();
            for i in 0..body.point_count() {
                points.push(MassPoint {
                    position: body.positions[i],
                    velocity: body.velocities[i],
                    force: Vec3::ZERO,
                    mass: body.masses[i],
                    inverse_mass: body.inverse_mass(i),
                    radius: body.radii[i],
                    body: b as u32,
                });
                springs.push(spring_ends_of(&body.springs, i, first));
            }
            bodies.push(BodyRecord {
                name: body.name.clone(),
                settings: body.settings.clone(),
                first,
                len: body.point_count(),
                springs: BodySpringGraph::new(body.springs.clone(), &body.settings.topology),
            });
        }
        Self {
            points,
            springs,
            bodies,
            config: SimulationConfig::of(model),
            soft: SoftContacts::with_filter(BodyPairFilter::of(model)),
            collected: CollectedBodies::default(),
            filter: ColliderFilter::of(model),
            tally: None,
            positions_scratch: Vec::new(),
        }
    }
}

fn spring_ends_of(graph: &SpringGraph, i: usize, first: usize) -> Vec<SpringEnd> {
    graph
        .springs_of(i)
        .iter()
        .map(|l| SpringEnd {
            other: (first + l.other as usize) as u32,
            rest: l.rest,
            stiffness: l.stiffness,
        })
        .collect()
}

impl Stages for MasterScript {
    fn has_dynamic_topology(&self) -> bool {
        self.bodies.iter().any(|b| b.springs.is_dynamic())
    }

    fn topology(&mut self) {
        for body in self.bodies.iter_mut().filter(|b| b.springs.is_dynamic()) {
            self.positions_scratch.clear();
            self.positions_scratch.extend(
                self.points[body.first..body.first + body.len]
                    .iter()
                    .map(|p| p.position),
            );
            body.springs
                .rebuild(&self.positions_scratch, body.settings.spring_rule());
            for i in 0..body.len {
                self.springs[body.first + i] = spring_ends_of(&body.springs.graph, i, body.first);
            }
        }
    }

    fn forces(&mut self) {
        let c = self.config;
        for i in 0..self.points.len() {
            let p = &self.points[i];
            let damping = self.bodies[p.body as usize].settings.damping;
            let ends = self.springs[i].iter().map(|s| {
                let o = &self.points[s.other as usize];
                (o.position, o.velocity, s.rest, s.stiffness)
            });
            let force = point_force(p.mass, p.position, p.velocity, damping, c.gravity, c.drag, ends);
            self.points[i].force = force;
        }
        for p in &mut self.points {
            p.velocity = integrate_velocity(p.velocity, p.force, p.inverse_mass, c.dt);
        }
    }

    fn pull(&mut self, pull: &Pull, dt: f32) {
        let Some(body) = self.bodies.get(pull.body).filter(|b| pull.point < b.len) else {
            return;
        };
        let p = &mut self.points[body.first + pull.point];
        p.velocity = pulled_velocity(p.position, p.velocity, p.inverse_mass, pull, dt);
    }

    fn drive_point(&mut self, body: usize, point: usize, velocity_of: impl FnOnce(Vec3, Vec3, f32) -> Vec3) {
        if let Some(body) = self.bodies.get(body).filter(|b| point < b.len) {
            let p = &mut self.points[body.first + point];
            p.velocity = velocity_of(p.position, p.velocity, p.inverse_mass);
        }
    }

    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>> {
        self.bodies.iter().map(|b| b.springs.graph.pairs()).collect()
    }

    fn body_sizes(&self) -> Vec<usize> {
        self.bodies.iter().map(|b| b.len).collect()
    }

    fn collisions(&mut self, boxes: &[BoxCollider], shapes: &[ShapeCollider]) -> u32 {
        let mut contacts = 0;
        if self.config.soft_contacts {
            let bodies = &self.bodies;
            self.collected.collect(
                self.points
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| bodies[p.body as usize].settings.collides_with_bodies)
                    .map(|(i, p)| {
                        let settings = &bodies[p.body as usize].settings;
                        (
                            i as u32,
                            ContactPoint {
                                position: p.position,
                                velocity: p.velocity,
                                radius: p.radius,
                                inverse_mass: p.inverse_mass,
                                friction: settings.friction,
                                body: p.body,
                            },
                        )
                    }),
            );
            self.soft.rebuild(&self.collected.bodies(), &OneThread);
            if !self.soft.is_empty() {
                for i in 0..self.points.len() {
                    let Some(k) = self.soft.index_of_id(i as u32) else {
                        continue;
                    };
                    let response = self.soft.response(k);
                    if response.contacts > 0 {
                        self.points[i].velocity += response.velocity_change;
                        self.points[i].position += response.position_change;
                        contacts += 1;
                    }
                }
            }
        }
        if !boxes.is_empty() || !shapes.is_empty() {
            let dt = self.config.dt;
            if self.filter.filters_any() {
                self.filter.update(boxes, shapes);
            }
            for p in &mut self.points {
                if p.inverse_mass == 0.0 {
                    continue;
                }
                let friction = self.bodies[p.body as usize].settings.friction;
                let point = (&mut p.position, &mut p.velocity, p.radius, p.inverse_mass);
                let tally = self.tally.as_ref();
                contacts += self
                    .filter
                    .collide_point(p.body as usize, point, friction, (boxes, shapes), tally, dt);
            }
        }
        contacts
    }

    fn record_contacts(&mut self, tally: Option<ColliderTally>) {
        self.tally = tally;
    }

    fn take_step_contacts(&mut self, frame: &mut FrameContacts) {
        if let Some(tally) = &self.tally {
            tally.take_step_into(frame);
        }
    }

    fn integration(&mut self) {
        let dt = self.config.dt;
        for p in &mut self.points {
            p.position = integrate_position(p.position, p.velocity, dt);
        }
    }

    fn spring_count(&self) -> usize {
        self.springs.iter().map(Vec::len).sum::<usize>() / 2
    }

    fn check_finite(&mut self, frame: u64) -> Result<(), SimulationError> {
        find_non_finite(
            frame,
            self.points.iter().enumerate().map(|(i, p)| {
                let body = &self.bodies[p.body as usize];
                (body.name.as_str(), (i - body.first) as u32, p.position, p.velocity)
            }),
        )
    }

    fn body_states(&self) -> Vec<BodyState> {
        self.bodies
            .iter()
            .map(|b| {
                let pts = &self.points[b.first..b.first + b.len];
                BodyState {
                    name: b.name.clone(),
                    positions: pts.iter().map(|p| p.position.to_array()).collect(),
                    velocities: pts.iter().map(|p| p.velocity.to_array()).collect(),
                }
            })
            .collect()
    }

    fn metrics(&self) -> FrameMetrics {
        let mut m = MetricsAccumulator::new(self.config.gravity);
        for (i, p) in self.points.iter().enumerate() {
            m.add_point(p.mass, p.position, p.velocity);
            for s in &self.springs[i] {
                m.add_spring_end(
                    p.position.distance(self.points[s.other as usize].position),
                    s.rest,
                    s.stiffness,
                );
            }
        }
        m.finish()
    }

    fn point_count(&self) -> usize {
        self.points.len()
    }

    fn memory(&self) -> MemoryUse {
        MemoryUse {
            state_bytes: self.points.capacity() * size_of::<MassPoint>(),
            topology_bytes: self
                .springs
                .iter()
                .map(|list| size_of::<Vec<SpringEnd>>() + list.capacity() * size_of::<SpringEnd>())
                .sum::<usize>()
                + self
                    .bodies
                    .iter()
                    .map(|b| b.springs.graph.memory_bytes())
                    .sum::<usize>(),
        }
    }
}
