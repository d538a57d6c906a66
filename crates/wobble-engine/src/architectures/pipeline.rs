//! The frame driver shared by the architectures that are not schedules on an ECS world: the
//! stages run in the physics' order and are timed one by one, as the ECS's schedules are.

use std::time::Instant;

use glam::Vec3;

use super::Architecture;
use crate::collision::{BoxCollider, SceneCollider};
use crate::diagnostics::{
    BodyState, FrameMetrics, FrameReport, MemoryUse, SceneState, SimulationError, Stage, StageTimings,
};
use crate::forces::{Pull, PullError};
use crate::model::SceneModel;

/// Scene-wide settings every stage reads.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepConfig {
    pub gravity: Vec3,
    pub drag: f32,
    pub dt: f32,
    /// Whether points of different bodies collide (at least two bodies take part).
    pub soft_contacts: bool,
}

impl StepConfig {
    pub fn of(model: &SceneModel) -> Self {
        Self {
            gravity: model.gravity,
            drag: model.drag,
            dt: model.step_time(),
            soft_contacts: model.bodies.iter().filter(|b| b.settings.collides_with_bodies).count() >= 2,
        }
    }
}

/// Simulated time and the scene's boxes.
#[derive(Clone, Debug)]
pub(crate) struct Clock {
    pub step: u64,
    pub frame: u64,
    pub substeps: u32,
    pub colliders: Vec<SceneCollider>,
    pub poses: Vec<BoxCollider>,
}

impl Clock {
    pub fn of(model: &SceneModel) -> Self {
        Self {
            step: model.start_step(),
            frame: model.start.frame,
            substeps: model.substeps,
            colliders: model.colliders.clone(),
            poses: Vec::new(),
        }
    }

    /// Simulated time, computed the way the ECS's clock computes it.
    pub fn time(&self, dt: f32) -> f64 {
        self.step as f64 * dt as f64
    }
}

/// The stages as one architecture implements them.
pub(crate) trait Stages {
    fn config(&self) -> StepConfig;
    fn has_dynamic_topology(&self) -> bool;
    /// Rebuilds every-frame topologies.
    fn topology(&mut self);
    /// Spring and external forces, then the velocity update.
    fn forces(&mut self);
    /// Soft-soft then scene contacts; returns the contacts of the step.
    fn collisions(&mut self, boxes: &[BoxCollider]) -> u32;
    /// Applies a pull to its point's velocity, after the force stage's velocity update.
    fn pull(&mut self, pull: &Pull, dt: f32);
    /// Points per body, in scene order.
    fn body_sizes(&self) -> Vec<usize>;
    /// The position update.
    fn integration(&mut self);
    fn spring_count(&self) -> usize;
    /// Every spring, per body, as `[lower, higher]` point indices.
    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>>;
    /// Fails on the first non-finite point in scene order.
    fn check_finite(&self, frame: u64) -> Result<(), SimulationError>;
    /// Every body's positions and velocities, in scene order.
    fn body_states(&self) -> Vec<BodyState>;
    /// Momentum, energies and extents, summed in scene order.
    fn metrics(&self) -> FrameMetrics;
    fn point_count(&self) -> usize;
    /// Bytes of state and topology.
    fn memory(&self) -> MemoryUse;
}

/// An architecture's stages together with the clock that drives them: the one implementation of
/// [`Architecture`] for every layout that is not the ECS's own schedules.
pub(crate) struct Driven<S> {
    stages: S,
    clock: Clock,
    pull: Option<Pull>,
}

impl<S: Stages> Driven<S> {
    pub fn new(stages: S, model: &SceneModel) -> Self {
        Self {
            stages,
            clock: Clock::of(model),
            pull: None,
        }
    }
}

impl<S: Stages> Architecture for Driven<S> {
    fn step_frame(&mut self) -> Result<FrameReport, SimulationError> {
        run_frame(&mut self.stages, &mut self.clock, self.pull.as_ref())
    }

    fn set_pull(&mut self, pull: Option<Pull>) -> Result<(), PullError> {
        if let Some(pull) = &pull {
            pull.validate(&self.stages.body_sizes())?;
        }
        self.pull = pull;
        Ok(())
    }

    fn state(&self) -> SceneState {
        SceneState {
            frame: self.clock.frame,
            time: self.time(),
            bodies: self.stages.body_states(),
        }
    }

    fn metrics(&self) -> FrameMetrics {
        self.stages.metrics()
    }

    fn spring_count(&self) -> usize {
        self.stages.spring_count()
    }

    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>> {
        self.stages.spring_pairs()
    }

    fn point_count(&self) -> usize {
        self.stages.point_count()
    }

    fn time(&self) -> f64 {
        self.clock.time(self.stages.config().dt)
    }

    fn memory(&self) -> MemoryUse {
        self.stages.memory()
    }
}

/// Runs one frame of `stages`.
pub(crate) fn run_frame(
    stages: &mut impl Stages,
    clock: &mut Clock,
    pull: Option<&Pull>,
) -> Result<FrameReport, SimulationError> {
    let config = stages.config();
    let mut timings = StageTimings::default();
    if stages.has_dynamic_topology() {
        let start = Instant::now();
        stages.topology();
        timings.add(Stage::Topology, start.elapsed());
    }
    let mut contacts = 0;
    for _ in 0..clock.substeps {
        let start = Instant::now();
        let t = clock.time(config.dt) as f32;
        clock.poses.clear();
        clock.poses.extend(clock.colliders.iter().map(|c| c.at_time(t)));
        stages.forces();
        if let Some(pull) = pull {
            stages.pull(pull, config.dt);
        }
        let forces_done = Instant::now();
        timings.add(Stage::Forces, forces_done - start);
        contacts = stages.collisions(&clock.poses);
        let collisions_done = Instant::now();
        timings.add(Stage::Collisions, collisions_done - forces_done);
        stages.integration();
        timings.add(Stage::Integration, collisions_done.elapsed());
        clock.step += 1;
    }
    clock.frame += 1;
    stages.check_finite(clock.frame)?;
    Ok(FrameReport {
        frame: clock.frame,
        time: clock.time(config.dt),
        timings,
        springs: stages.spring_count(),
        contacts,
    })
}
