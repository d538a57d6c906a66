//! What the engine measures about itself: per-stage time (the dissertation's Entity Debugger,
//! Figure 5-8) and per-frame physical bookkeeping (momentum, energies, extents).

mod state_hash;

use std::time::Duration;

use glam::Vec3;

use crate::forces::spring_energy;
use serde::Serialize;

pub use state_hash::StateHash;

/// The pipeline's stages, in the order the physics runs them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Stage {
    /// Rebuilding springs.
    Topology,
    /// Spring and external forces, velocity update.
    Forces,
    /// Scene and soft-soft contacts.
    Collisions,
    /// Position update.
    Integration,
}

impl Stage {
    /// All stages in pipeline order.
    pub const ALL: [Stage; 4] = [Stage::Topology, Stage::Forces, Stage::Collisions, Stage::Integration];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Topology => "topology",
            Stage::Forces => "forces",
            Stage::Collisions => "collisions",
            Stage::Integration => "integration",
        }
    }
}

/// Wall-clock time spent in each stage during one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    /// By stage, in [`Stage::ALL`] order.
    pub per_stage: [Duration; 4],
}

impl StageTimings {
    /// Adds time to a stage.
    pub fn add(&mut self, stage: Stage, time: Duration) {
        self.per_stage[stage as usize] += time;
    }

    /// Time of one stage.
    pub fn get(&self, stage: Stage) -> Duration {
        self.per_stage[stage as usize]
    }

    /// Time of all stages.
    pub fn total(&self) -> Duration {
        self.per_stage.iter().sum()
    }
}

/// What happened during one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameReport {
    /// The frame just completed (1 for the first).
    pub frame: u64,
    /// Simulated time at its end, seconds.
    pub time: f64,
    /// Time per stage.
    pub timings: StageTimings,
    /// Springs during the frame.
    pub springs: usize,
    /// Contacts during the frame's last step: point-box contacts plus points touching another
    /// body.
    pub contacts: u32,
}

/// Physical bookkeeping of the whole scene at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FrameMetrics {
    /// Centre of mass, metres.
    pub center_of_mass: Vec3,
    /// Total linear momentum, kg·m/s.
    pub momentum: Vec3,
    /// Kinetic energy, J.
    pub kinetic_energy: f64,
    /// Elastic energy stored in springs, J.
    pub spring_energy: f64,
    /// Gravitational potential energy relative to the origin, J.
    pub gravity_energy: f64,
    /// Lowest point's y, metres.
    pub min_y: f32,
    /// Fastest point's speed, m/s.
    pub max_speed: f32,
}

/// Memory an architecture holds for a scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MemoryUse {
    /// Per-point data: positions, velocities (and their second buffer), forces where stored,
    /// masses, collision sizes.
    pub state_bytes: usize,
    /// Springs: rest lengths, stiffness, neighbour indices.
    pub topology_bytes: usize,
}

/// Positions and velocities of one body's points.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BodyState {
    /// Body name.
    pub name: String,
    /// By point index, metres.
    pub positions: Vec<[f32; 3]>,
    /// By point index, m/s.
    pub velocities: Vec<[f32; 3]>,
}

/// The state of every body.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SceneState {
    /// Frames simulated.
    pub frame: u64,
    /// Simulated time, seconds.
    pub time: f64,
    /// Bodies in scene order.
    pub bodies: Vec<BodyState>,
}

/// The simulation went wrong while running.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    /// A position or velocity became NaN or infinite.
    #[error(
        "body \"{body}\", point {point}: its {quantity} became {value} during frame {frame}; the simulation diverged \
         (usually a time step beyond the stability bound: raise substeps, or lower stiffness or damping)"
    )]
    NonFinite {
        /// Body name.
        body: String,
        /// Point index within the body.
        point: u32,
        /// Frame during which it happened (1-based).
        frame: u64,
        /// "position" or "velocity".
        quantity: &'static str,
        /// The offending value.
        value: String,
    },
}

/// Adds up [`FrameMetrics`] point by point, in f64, in the order points are given.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    gravity: Vec3,
    metrics: FrameMetrics,
    total_mass: f64,
    weighted: [f64; 3],
    momentum: [f64; 3],
}

impl MetricsAccumulator {
    /// Starts empty, for a scene with this gravity.
    pub fn new(gravity: Vec3) -> Self {
        Self {
            gravity,
            metrics: FrameMetrics {
                min_y: f32::INFINITY,
                ..Default::default()
            },
            total_mass: 0.0,
            weighted: [0.0; 3],
            momentum: [0.0; 3],
        }
    }

    /// Adds one mass point.
    pub fn add_point(&mut self, mass: f32, position: Vec3, velocity: Vec3) {
        let m = mass as f64;
        self.total_mass += m;
        for a in 0..3 {
            self.weighted[a] += m * position[a] as f64;
            self.momentum[a] += m * velocity[a] as f64;
        }
        self.metrics.kinetic_energy += 0.5 * m * velocity.length_squared() as f64;
        self.metrics.gravity_energy -= m * self.gravity.dot(position) as f64;
        self.metrics.min_y = self.metrics.min_y.min(position.y);
        self.metrics.max_speed = self.metrics.max_speed.max(velocity.length());
    }

    /// Adds one end of a spring: every spring is listed at both its ends, so each end counts half
    /// of its energy.
    pub fn add_spring_end(&mut self, distance: f32, rest: f32, stiffness: f32) {
        self.metrics.spring_energy += 0.5 * spring_energy(distance, rest, stiffness) as f64;
    }

    /// The totals.
    pub fn finish(mut self) -> FrameMetrics {
        if self.total_mass > 0.0 {
            let c = self.weighted.map(|w| (w / self.total_mass) as f32);
            self.metrics.center_of_mass = Vec3::from(c);
        }
        self.metrics.momentum = Vec3::from(self.momentum.map(|p| p as f32));
        self.metrics
    }
}

/// The first point (in scene order) whose position or velocity is not finite, as the error to
/// report. `points` yields `(body name, index in body, position, velocity)` in scene order.
pub fn find_non_finite<'a>(
    frame: u64,
    points: impl IntoIterator<Item = (&'a str, u32, Vec3, Vec3)>,
) -> Result<(), SimulationError> {
    for (body, point, position, velocity) in points {
        let bad = if !position.is_finite() {
            Some(("position", position))
        } else if !velocity.is_finite() {
            Some(("velocity", velocity))
        } else {
            None
        };
        if let Some((quantity, value)) = bad {
            return Err(SimulationError::NonFinite {
                body: body.to_string(),
                point,
                frame,
                quantity,
                value: format!("{value}"),
            });
        }
    }
    Ok(())
}
