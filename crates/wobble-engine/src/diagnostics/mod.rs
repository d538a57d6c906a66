//! What the engine measures about itself: per-stage time (the dissertation's Entity Debugger,
//! Figure 5-8) and per-frame physical bookkeeping (momentum, energies, extents).

use std::time::Duration;

use glam::Vec3;
use serde::Serialize;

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
