//! Resources: scene-wide settings and the per-step scratch data that systems share.

use std::sync::atomic::{AtomicU32, Ordering};

use bevy_ecs::prelude::*;
use glam::Vec3;

use crate::collision::{BoxCollider, ColliderFilter, ColliderTally, ShapeCollider, SoftContacts};
use crate::forces::Pull;
pub use crate::model::{SimulationClock, SimulationConfig};
use crate::topology::{NeighbourQuery, PointGrid, SpringGraph};

/// The scene boxes as they stand during the current step.
#[derive(Resource, Clone, Debug, Default)]
pub struct ColliderPoses(pub Vec<BoxCollider>);

/// The shaped scene colliders as they stand during the current step, in scene order.
#[derive(Resource, Clone, Debug, Default)]
pub struct ShapePoses(pub Vec<ShapeCollider>);

/// The colliders each body meets, with this step's poses of each body's choice.
#[derive(Resource, Clone, Debug, Default)]
pub struct SceneColliderFilter(pub ColliderFilter);

/// Where the scene-contact stage records each collider's contacts of the step, when contact
/// reports are on.
#[derive(Resource, Debug, Default)]
pub struct ContactReports(pub Option<ColliderTally>);

/// Contacts counted during the current step, by the parallel collision systems.
#[derive(Resource, Debug, Default)]
pub struct ContactCounters {
    /// Point-box contacts.
    pub scene: AtomicU32,
    /// Points touching a point of another body.
    pub soft: AtomicU32,
}

impl ContactCounters {
    /// Zeroes both counters.
    pub fn reset(&self) {
        self.scene.store(0, Ordering::Relaxed);
        self.soft.store(0, Ordering::Relaxed);
    }

    /// Total contacts of the step.
    pub fn total(&self) -> u32 {
        self.scene.load(Ordering::Relaxed) + self.soft.load(Ordering::Relaxed)
    }
}

/// The pull on one point (a mouse grab), if any, with the point's entity.
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct ActivePull(pub Option<(Entity, Pull)>);

/// The soft-soft contact snapshot of the current step.
#[derive(Resource, Debug, Default)]
pub struct SoftContactsOfStep(pub SoftContacts);

/// Per-body scratch for rebuilding springs every frame.
#[derive(Debug, Default)]
pub struct DynamicBodyScratch {
    /// Positions collected from the point entities, by index within the body.
    pub positions: Vec<Vec3>,
    /// The point entities, by index within the body.
    pub entities: Vec<Entity>,
    /// Grid over `positions`.
    pub grid: PointGrid,
    /// The neighbour query of the body's topology.
    pub query: Option<NeighbourQuery>,
    /// The body's springs after the latest rebuild.
    pub graph: SpringGraph,
}

/// Scratch for every body whose springs are rebuilt every frame, by body index (empty entries for
/// the others).
#[derive(Resource, Debug, Default)]
pub struct DynamicTopology(pub Vec<DynamicBodyScratch>);
