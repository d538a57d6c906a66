//! The architecture-neutral model of a scene: plain data built from a scene file, from which any
//! architecture spawns its own representation, and the settings and clock every architecture's
//! stages read.
//!
//! Following Jolt's split, [`BodySettings`] are shared settings of a body and the per-point arrays
//! are its instance state.

use bevy_ecs::prelude::Resource;
use glam::Vec3;

use crate::collision::{Attachment, CollisionLayers, SceneCollider, SceneShapeCollider};
use crate::diagnostics::SceneState;
use crate::forces::{AirCoefficients, Wind};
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
    /// How its triangles catch the air, where the scene has a wind.
    pub air: AirCoefficients,
    /// The collision layers it is in and collides with (bodies and colliders).
    pub layers: CollisionLayers,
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
    /// The scene's shaped colliders; a point meets them after the boxes, in this order.
    pub shaped_colliders: Vec<SceneShapeCollider>,
    /// Pinned points that move with a collider, in body and point order.
    pub attachments: Vec<Attachment>,
    /// The air the bodies move through: without it, no aerodynamic force acts (only the linear
    /// `drag`).
    pub wind: Option<Wind>,
    /// Where the clock starts: zero for a new scene, later for one resumed from a state.
    pub start: SceneStart,
}

/// Frame count and simulated time at which a simulation starts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SceneStart {
    /// Frames already simulated.
    pub frame: u64,
    /// Simulated time, seconds.
    pub time: f64,
}

/// A state that does not fit the scene it is resumed into.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StateMismatch {
    /// Another number of bodies.
    #[error("the state has {state} bodies but the scene has {scene}")]
    BodyCount {
        /// Bodies in the state.
        state: usize,
        /// Bodies in the scene.
        scene: usize,
    },
    /// A body with another number of points.
    #[error("body \"{body}\" has {scene} points in the scene but {state} in the state")]
    PointCount {
        /// Body name in the scene.
        body: String,
        /// Points in the state.
        state: usize,
        /// Points in the scene.
        scene: usize,
    },
    /// A non-finite position, velocity or time.
    #[error("the state is not finite (body \"{body}\"): it cannot be resumed")]
    NotFinite {
        /// Body name, or empty for the time.
        body: String,
    },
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

    /// Makes the scene start from `state` (another simulation's positions, velocities, frame and
    /// time) instead of from its initial shape, keeping everything else: springs and their rest
    /// lengths still come from the shape the scene was built from, so a body deformed in the state
    /// keeps its rest shape. Used to carry a running scene over into new settings (stiffness,
    /// damping, substeps, another architecture) without a restart. Fails, leaving the model as it
    /// was, if the state has other bodies or point counts.
    pub fn resume_from(&mut self, state: &SceneState) -> Result<(), StateMismatch> {
        if state.bodies.len() != self.bodies.len() {
            return Err(StateMismatch::BodyCount {
                state: state.bodies.len(),
                scene: self.bodies.len(),
            });
        }
        for (body, saved) in self.bodies.iter().zip(&state.bodies) {
            if saved.positions.len() != body.point_count() || saved.velocities.len() != body.point_count() {
                return Err(StateMismatch::PointCount {
                    body: body.name.clone(),
                    state: saved.positions.len().min(saved.velocities.len()),
                    scene: body.point_count(),
                });
            }
            let finite = |v: &[[f32; 3]]| v.iter().all(|p| Vec3::from_array(*p).is_finite());
            if !finite(&saved.positions) || !finite(&saved.velocities) {
                return Err(StateMismatch::NotFinite {
                    body: body.name.clone(),
                });
            }
        }
        if !state.time.is_finite() || state.time < 0.0 {
            return Err(StateMismatch::NotFinite { body: String::new() });
        }
        for (body, saved) in self.bodies.iter_mut().zip(&state.bodies) {
            body.positions = saved.positions.iter().map(|&p| Vec3::from_array(p)).collect();
            body.velocities = saved
                .velocities
                .iter()
                .zip(&body.pinned)
                .map(|(&v, &pinned)| if pinned { Vec3::ZERO } else { Vec3::from_array(v) })
                .collect();
        }
        self.start = SceneStart {
            frame: state.frame,
            time: state.time,
        };
        Ok(())
    }

    /// The step the clock starts at: the start time in whole steps of [`Self::step_time`].
    pub fn start_step(&self) -> u64 {
        (self.start.time / f64::from(self.step_time())).round() as u64
    }

    /// Total number of springs at creation.
    pub fn spring_count(&self) -> usize {
        self.bodies.iter().map(|b| b.springs.spring_count()).sum()
    }
}

/// Scene-wide settings every stage reads, the same for every architecture (an ECS resource where
/// the architecture runs on a world).
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct SimulationConfig {
    /// Gravitational acceleration, m/s².
    pub gravity: Vec3,
    /// Linear drag rate, 1/s.
    pub drag: f32,
    /// Length of one integration step, seconds.
    pub dt: f32,
    /// Whether points of different bodies collide (at least two bodies take part).
    pub soft_contacts: bool,
}

impl SimulationConfig {
    /// The settings of `model`.
    pub fn of(model: &SceneModel) -> Self {
        Self {
            gravity: model.gravity,
            drag: model.drag,
            dt: model.step_time(),
            soft_contacts: model.bodies.iter().filter(|b| b.settings.collides_with_bodies).count() >= 2,
        }
    }
}

/// Simulated time. Steps are counted and time derived from them, so it never drifts and never
/// depends on wall-clock frame time.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct SimulationClock {
    /// Steps completed.
    pub step: u64,
    /// Frames completed.
    pub frame: u64,
}

impl SimulationClock {
    /// The clock `model` starts at.
    pub fn of(model: &SceneModel) -> Self {
        Self {
            step: model.start_step(),
            frame: model.start.frame,
        }
    }

    /// Simulated time at the start of the current step, seconds, for steps of `dt`.
    pub fn time(&self, dt: f32) -> f64 {
        self.step as f64 * dt as f64
    }
}
