//! Components: small, so that each system touches only the data it needs (dissertation 4.4).

use bevy_ecs::prelude::*;
use glam::Vec3;

use crate::model::BodySettings;

/// Position of a mass point, metres.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Position(pub Vec3);

/// Velocity of a mass point, m/s.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Velocity(pub Vec3);

/// Force accumulated on a mass point during the current step, N.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Force(pub Vec3);

/// Mass of a point and its inverse (zero when pinned in space).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct PointMass {
    /// kg.
    pub mass: f32,
    /// 1/kg; zero for a pinned point, which no force or contact moves.
    pub inverse_mass: f32,
}

/// The point's axis-aligned collision box.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct PointCollider {
    /// Half extent of the box, metres.
    pub radius: f32,
}

/// The surface and damping properties a point takes from its body.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct PointMaterial {
    /// Spring damping, N·s/m.
    pub damping: f32,
    /// Surface friction coefficient.
    pub friction: f32,
    /// Whether the point collides with other bodies' points.
    pub collides_with_bodies: bool,
}

/// Which body a point belongs to, and where it sits in the body and in the scene.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct BodyMember {
    /// The body entity.
    pub body: Entity,
    /// Index of the body in the scene.
    pub body_index: u32,
    /// Index of the point within its body.
    pub index: u32,
    /// The point's id: its index in the whole scene (bodies in order), the order of every output.
    pub id: u32,
}

/// One spring seen from one of its ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spring {
    /// The point at the other end.
    pub other: Entity,
    /// Rest length, metres.
    pub rest: f32,
    /// Stiffness, N/m.
    pub stiffness: f32,
}

/// The springs of a mass point: a real collection, where the dissertation's Unity ECS needed 48
/// numbered fields and a rest length per field (its Figure 4-3).
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct Springs(pub Vec<Spring>);

/// The neighbours a point picked in the latest rebuild, as indices within its body. Only points
/// of bodies whose topology is rebuilt every frame have it.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct NeighbourPicks {
    /// The picked neighbours, ascending.
    pub picked: Vec<u32>,
    /// The squared distance of the farthest of them: where the next search looks first.
    pub reach: f32,
}

/// A soft body: its shared settings and its points in index order.
#[derive(Component, Clone, Debug)]
pub struct SoftBody {
    /// Name, for messages and output.
    pub name: String,
    /// Index of the body in the scene.
    pub index: u32,
    /// Shared settings.
    pub settings: BodySettings,
    /// The point entities, by index within the body.
    pub points: Vec<Entity>,
    /// Surface triangles, if the shape had them.
    pub triangles: Vec<[u32; 3]>,
}

/// A scene box and how it moves.
#[derive(Component, Clone, Debug)]
pub struct SceneBox(pub crate::collision::SceneCollider);

/// A shaped scene collider and how it moves and turns.
#[derive(Component, Clone, Debug)]
pub struct SceneShape(pub crate::collision::SceneShapeCollider);
