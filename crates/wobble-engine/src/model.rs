//! The architecture-neutral model of a scene: plain data built from a scene file, from which any
//! architecture (the ECS here, others later) spawns its own representation.
//!
//! Following Jolt's split, [`BodySettings`] are shared settings of a body and the per-point arrays
//! are its instance state.

use glam::Vec3;

use crate::collision::SceneCollider;
use crate::topology::{RestLength, SpringGraph, SpringRule, Topology};

/// Shared settings of one soft body.
#[derive(Clone, Debug, PartialEq)]
pub struct BodySettings {
    /// Spring stiffness `k`, N/m.
    pub stiffness: f32,
    /// Spring damping `c` on the relative velocity along the spring, N·s/m.
    pub damping: f32,
    /// Surface friction coefficient.
    pub friction: f32,
    /// How springs are built.
    pub topology: Topology,
    /// Where rest lengths come from.
    pub rest_length: RestLength,
    /// Whether this body's points collide with other bodies' points.
    pub collides_with_bodies: bool,
}

impl BodySettings {
    /// The rule new springs of this body follow.
    pub fn spring_rule(&self) -> SpringRule {
        SpringRule {
            stiffness: self.stiffness,
            rest_length: self.rest_length,
            weaken_by_degree: self.topology.weakens_by_degree(),
        }
    }
}

/// One soft body, ready to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyModel {
    /// Name, for messages and output.
    pub name: String,
    /// Shared settings.
    pub settings: BodySettings,
    /// Initial positions, metres.
    pub positions: Vec<Vec3>,
    /// Initial velocities, m/s (zero for pinned points).
    pub velocities: Vec<Vec3>,
    /// Mass of each point, kg.
    pub masses: Vec<f32>,
    /// Collision half extent of each point, metres.
    pub radii: Vec<f32>,
    /// Which points are pinned in space.
    pub pinned: Vec<bool>,
    /// Surface triangles, when the shape has them (mesh, cloth).
    pub triangles: Vec<[u32; 3]>,
    /// The skin a renderer draws over the points (see [`crate::scene::shapes::ShapePoints::surface`]).
    pub surface: Vec<[u32; 3]>,
    /// The springs at creation.
    pub springs: SpringGraph,
}

impl BodyModel {
    /// Number of mass points.
    pub fn point_count(&self) -> usize {
        self.positions.len()
    }

    /// Inverse mass of point `i`: zero when pinned.
    pub fn inverse_mass(&self, i: usize) -> f32 {
        if self.pinned[i] { 0.0 } else { 1.0 / self.masses[i] }
    }
}

/// A whole scene, ready to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneModel {
    /// Scene name.
    pub name: String,
    /// Gravitational acceleration, m/s².
    pub gravity: Vec3,
    /// Linear drag rate, 1/s.
    pub drag: f32,
    /// Simulated time of one frame, seconds.
    pub frame_time: f32,
    /// Integration steps per frame.
    pub substeps: u32,
    /// The soft bodies.
    pub bodies: Vec<BodyModel>,
    /// The scene's boxes.
    pub colliders: Vec<SceneCollider>,
}

impl SceneModel {
    /// Length of one integration step, seconds.
    pub fn step_time(&self) -> f32 {
        self.frame_time / self.substeps as f32
    }

    /// Total number of mass points.
    pub fn point_count(&self) -> usize {
        self.bodies.iter().map(|b| b.point_count()).sum()
    }

    /// Total number of springs at creation.
    pub fn spring_count(&self) -> usize {
        self.bodies.iter().map(|b| b.springs.spring_count()).sum()
    }
}
