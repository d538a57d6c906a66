//! The dissertation's object-oriented version (section 4.3), written the way a games programmer
//! writes it in an object-oriented engine: every mass point is a heap object behind a behaviour
//! trait, holding shared references to its neighbour objects, its body and the scene's collider
//! objects, and the scene calls each object's update methods in turn. Single-threaded, as in the
//! dissertation.

use std::cell::RefCell;
use std::rc::Rc;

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

/// A soft body as an object: its settings, shared by its points.
#[derive(Debug)]
struct BodyObject {
    name: String,
    settings: BodySettings,
    index: u32,
}

/// The scene's colliders as one shared object, moved by the scene each step.
#[derive(Debug, Default)]
struct ColliderObjects {
    boxes: RefCell<Vec<BoxCollider>>,
    shapes: RefCell<Vec<ShapeCollider>>,
    /// The colliders each body meets.
    filter: RefCell<ColliderFilter>,
    /// Where contacts are recorded, when contact reports are on.
    tally: RefCell<Option<ColliderTally>>,
}

/// A spring seen from one end: a reference to the object at the other end.
#[derive(Debug)]
struct Neighbour {
    point: Rc<RefCell<MassPoint>>,
    rest: f32,
    stiffness: f32,
}

/// One mass point object.
#[derive(Debug)]
struct MassPoint {
    position: Vec3,
    velocity: Vec3,
    force: Vec3,
    mass: f32,
    inverse_mass: f32,
    radius: f32,
    /// Index within the body, and id (index in the whole scene).
    index: u32,
    id: u32,
    body: Rc<BodyObject>,
    neighbours: Vec<Neighbour>,
    colliders: Rc<ColliderObjects>,
}

/// What every scene object does each step, called through dynamic dispatch like an engine's
/// per-object update callbacks.
trait MassPointBehaviour {
    fn update_force(&mut self, config: &SimulationConfig);
    fn update_velocity(&mut self, dt: f32);
    fn update_soft_contact(&mut self, contacts: &SoftContacts) -> bool;
    fn update_scene_contact(&mut self, dt: f32) -> u32;
    fn update_position(&mut self, dt: f32);
}

impl MassPointBehaviour for MassPoint {
    fn update_force(&mut self, c: &SimulationConfig) {
        let ends = self.neighbours.iter().map(|n| {
            let other = n.point.borrow();
            (other.position, other.velocity, n.rest, n.stiffness)
        });
        let force = point_force(
            self.mass,
            self.position,
            self.velocity,
            self.body.settings.damping,
            c.gravity,
            c.drag,
            ends,
        );
        self.force = force;
    }

    fn update_velocity(&mut self, dt: f32) {
        self.velocity = integrate_velocity(self.velocity, self.force, self.inverse_mass, dt);
    }

    fn update_soft_contact(&mut self, contacts: &SoftContacts) -> bool {
        let Some(k) = contacts.index_of_id(self.id) else {
            return false;
        };
        let response = contacts.response(k);
        if response.contacts == 0 {
            return false;
        }
        self.velocity += response.velocity_change;
        self.position += response.position_change;
        true
    }

    fn update_scene_contact(&mut self, dt: f32) -> u32 {
        if self.inverse_mass == 0.0 {
            return 0;
        }
        let (boxes, shapes) = (self.colliders.boxes.borrow(), self.colliders.shapes.borrow());
        let (filter, tally) = (self.colliders.filter.borrow(), self.colliders.tally.borrow());
        let point = (&mut self.position, &mut self.velocity, self.radius, self.inverse_mass);
        let body = self.body.index as usize;
        let friction = self.body.settings.friction;
        filter.collide_point(body, point, friction, (&boxes, &shapes), tally.as_ref(), dt)
    }

    fn update_position(&mut self, dt: f32) {
        self.position = integrate_position(self.position, self.velocity, dt);
    }
}

/// Per-body bookkeeping for rebuilding springs every frame.
#[derive(Debug)]
struct BodyTopology {
    body: Rc<BodyObject>,
    points: Vec<Rc<RefCell<MassPoint>>>,
    springs: BodySpringGraph,
}

/// The object-oriented simulation: a list of mass point objects.
pub struct ObjectOriented {
    objects: Vec<Rc<RefCell<MassPoint>>>,
    bodies: Vec<BodyTopology>,
    colliders: Rc<ColliderObjects>,
    config: SimulationConfig,
    soft: SoftContacts,
    /// The points' columns the soft-soft stage reads, collected every step.
    collected: CollectedBodies,
}

impl ObjectOriented {
    /// Creates an object per mass point and links neighbours by reference.
    pub fn new(model: &SceneModel) -> Self {
        let colliders = Rc::new(ColliderObjects {
            filter: RefCell::new(ColliderFilter::of(model)),
            ..ColliderObjects::default()
        });
        let mut objects = Vec::new();
        let mut bodies = Vec::new();
        for (b, body) in model.bodies.iter().enumerate() {
            let object = Rc::new(BodyObject {
                name: body.name.clone(),
                settings: body.settings.clone(),
                index: b as u32,
            });
            let points: Vec<Rc<RefCell<MassPoint>>> = (0..body.point_count())
                .map(|i| {
                    Rc::new(RefCell::new(MassPoint {
                        position: body.positions[i],
                        velocity: body.velocities[i],
                        force: Vec3::ZERO,
                        mass: body.masses[i],
                        inverse_mass: body.inverse_mass(i),
                        radius: body.radii[i],
                        index: i as u32,
                        id: (objects.len() + i) as u32,
                        body: Rc::clone(&object),
                        neighbours: Vec::new(),
                        colliders: Rc::clone(&colliders),
                    }))
                })
                .collect();
            link(&points, &body.springs);
            objects.extend(points.iter().cloned());
            bodies.push(BodyTopology {
                body: object,
                points,
                springs: BodySpringGraph::new(body.springs.clone(), &body.settings.topology),
            });
        }
        Self {
            objects,
            bodies,
            colliders,
            config: SimulationConfig::of(model),
            soft: SoftContacts::with_filter(BodyPairFilter::of(model)),
            collected: CollectedBodies::default(),
        }
    }
}

/// Points each object at its neighbours, in the order of the graph's lists.
fn link(points: &[Rc<RefCell<MassPoint>>], graph: &SpringGraph) {
    for (i, point) in points.iter().enumerate() {
        let neighbours = graph
            .springs_of(i)
            .iter()
            .map(|l| Neighbour {
                point: Rc::clone(&points[l.other as usize]),
                rest: l.rest,
                stiffness: l.stiffness,
            })
            .collect();
        point.borrow_mut().neighbours = neighbours;
    }
}

impl Stages for ObjectOriented {
    fn has_dynamic_topology(&self) -> bool {
        self.bodies.iter().any(|b| b.springs.is_dynamic())
    }

    fn topology(&mut self) {
        for body in self.bodies.iter_mut().filter(|b| b.springs.is_dynamic()) {
            let positions: Vec<Vec3> = body.points.iter().map(|p| p.borrow().position).collect();
            body.springs.rebuild(&positions, body.body.settings.spring_rule());
            link(&body.points, &body.springs.graph);
        }
    }

    fn forces(&mut self) {
        let config = self.config;
        for object in &self.objects {
            let behaviour: &mut dyn MassPointBehaviour = &mut *object.borrow_mut();
            behaviour.update_force(&config);
        }
        for object in &self.objects {
            let behaviour: &mut dyn MassPointBehaviour = &mut *object.borrow_mut();
            behaviour.update_velocity(config.dt);
        }
    }

    fn pull(&mut self, pull: &Pull, dt: f32) {
        if let Some(object) = self.bodies.get(pull.body).and_then(|b| b.points.get(pull.point)) {
            let mut p = object.borrow_mut();
            p.velocity = pulled_velocity(p.position, p.velocity, p.inverse_mass, pull, dt);
        }
    }

    fn drive_point(&mut self, body: usize, point: usize, velocity_of: impl FnOnce(Vec3, Vec3, f32) -> Vec3) {
        if let Some(object) = self.bodies.get(body).and_then(|b| b.points.get(point)) {
            let mut p = object.borrow_mut();
            p.velocity = velocity_of(p.position, p.velocity, p.inverse_mass);
        }
    }

    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>> {
        self.bodies.iter().map(|b| b.springs.graph.pairs()).collect()
    }

    fn body_sizes(&self) -> Vec<usize> {
        self.bodies.iter().map(|b| b.points.len()).collect()
    }

    fn collisions(&mut self, boxes: &[BoxCollider], shapes: &[ShapeCollider]) -> u32 {
        let mut contacts = 0;
        if self.config.soft_contacts {
            self.collected.collect(self.objects.iter().filter_map(|o| {
                let p = o.borrow();
                p.body.settings.collides_with_bodies.then(|| {
                    (
                        p.id,
                        ContactPoint {
                            position: p.position,
                            velocity: p.velocity,
                            radius: p.radius,
                            inverse_mass: p.inverse_mass,
                            friction: p.body.settings.friction,
                            body: p.body.index,
                        },
                    )
                })
            }));
            self.soft.rebuild(&self.collected.bodies(), &OneThread);
            if !self.soft.is_empty() {
                for object in &self.objects {
                    let behaviour: &mut dyn MassPointBehaviour = &mut *object.borrow_mut();
                    contacts += behaviour.update_soft_contact(&self.soft) as u32;
                }
            }
        }
        {
            let mut shared = self.colliders.boxes.borrow_mut();
            shared.clear();
            shared.extend_from_slice(boxes);
            let mut shared = self.colliders.shapes.borrow_mut();
            shared.clear();
            shared.extend_from_slice(shapes);
            let mut filter = self.colliders.filter.borrow_mut();
            if filter.filters_any() {
                filter.update(boxes, shapes);
            }
        }
        if !boxes.is_empty() || !shapes.is_empty() {
            for object in &self.objects {
                let behaviour: &mut dyn MassPointBehaviour = &mut *object.borrow_mut();
                contacts += behaviour.update_scene_contact(self.config.dt);
            }
        }
        contacts
    }

    fn record_contacts(&mut self, tally: Option<ColliderTally>) {
        *self.colliders.tally.borrow_mut() = tally;
    }

    fn take_step_contacts(&mut self, frame: &mut FrameContacts) {
        if let Some(tally) = &*self.colliders.tally.borrow() {
            tally.take_step_into(frame);
        }
    }

    fn integration(&mut self) {
        for object in &self.objects {
            let behaviour: &mut dyn MassPointBehaviour = &mut *object.borrow_mut();
            behaviour.update_position(self.config.dt);
        }
    }

    fn spring_count(&self) -> usize {
        self.objects.iter().map(|o| o.borrow().neighbours.len()).sum::<usize>() / 2
    }

    fn check_finite(&mut self, frame: u64) -> Result<(), SimulationError> {
        let points: Vec<(Rc<BodyObject>, u32, Vec3, Vec3)> = self
            .objects
            .iter()
            .map(|o| {
                let p = o.borrow();
                (Rc::clone(&p.body), p.index, p.position, p.velocity)
            })
            .collect();
        find_non_finite(frame, points.iter().map(|(b, i, p, v)| (b.name.as_str(), *i, *p, *v)))
    }

    fn body_states(&self) -> Vec<BodyState> {
        self.bodies
            .iter()
            .map(|b| BodyState {
                name: b.body.name.clone(),
                positions: b.points.iter().map(|p| p.borrow().position.to_array()).collect(),
                velocities: b.points.iter().map(|p| p.borrow().velocity.to_array()).collect(),
            })
            .collect()
    }

    fn metrics(&self) -> FrameMetrics {
        let mut m = MetricsAccumulator::new(self.config.gravity);
        for object in &self.objects {
            let p = object.borrow();
            m.add_point(p.mass, p.position, p.velocity);
            for n in &p.neighbours {
                m.add_spring_end(p.position.distance(n.point.borrow().position), n.rest, n.stiffness);
            }
        }
        m.finish()
    }

    fn point_count(&self) -> usize {
        self.objects.len()
    }

    fn memory(&self) -> MemoryUse {
        // Each object sits in its own allocation behind an `Rc` (two counters), and every body's
        // list holds a second `Rc` to it.
        let per_object = size_of::<RefCell<MassPoint>>() + 2 * size_of::<usize>();
        let handles = size_of::<Rc<RefCell<MassPoint>>>();
        let lists: usize = self.bodies.iter().map(|b| b.points.capacity() * handles).sum();
        MemoryUse {
            state_bytes: self.objects.len() * per_object + self.objects.capacity() * handles + lists,
            topology_bytes: self
                .objects
                .iter()
                .map(|o| o.borrow().neighbours.capacity() * size_of::<Neighbour>())
                .sum::<usize>()
                + self
                    .bodies
                    .iter()
                    .map(|b| b.springs.graph.memory_bytes())
                    .sum::<usize>(),
        }
    }
}

impl Drop for ObjectOriented {
    /// Neighbours hold each other by reference counting: break the cycles so the objects are freed.
    fn drop(&mut self) {
        for object in &self.objects {
            object.borrow_mut().neighbours.clear();
        }
    }
}
