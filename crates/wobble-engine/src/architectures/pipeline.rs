//! The one frame driver of every architecture: the stages run in the physics' order, each timed,
//! through the [`Stages`] an architecture implements.

use std::time::Instant;

use super::Architecture;
use glam::Vec3;

use crate::collision::{
    Attachment, BoxCollider, DriveError, Pose, SceneCollider, SceneShapeCollider, ShapeCollider, drive_collider,
};
use crate::diagnostics::{
    BodyState, FrameMetrics, FrameReport, MemoryUse, SceneState, SimulationError, Stage, StageTimings,
};
use crate::forces::{Pull, PullError, Push, PushError};
use crate::model::{SceneModel, SimulationClock, SimulationConfig};

/// What the driver keeps between frames: the scene's settings, the simulated time, the steps per
/// frame and the scene's boxes, posed anew at every step.
#[derive(Clone, Debug)]
pub(crate) struct FrameDriver {
    config: SimulationConfig,
    clock: SimulationClock,
    substeps: u32,
    colliders: Vec<SceneCollider>,
    poses: Vec<BoxCollider>,
    shaped_colliders: Vec<SceneShapeCollider>,
    shape_poses: Vec<ShapeCollider>,
    attachments: Vec<Attachment>,
    /// Pushes for the next frame.
    pushes: Vec<Push>,
}

impl FrameDriver {
    pub fn of(model: &SceneModel) -> Self {
        Self {
            config: SimulationConfig::of(model),
            clock: SimulationClock::of(model),
            substeps: model.substeps,
            colliders: model.colliders.clone(),
            poses: Vec::new(),
            shaped_colliders: model.shaped_colliders.clone(),
            shape_poses: Vec::new(),
            attachments: model.attachments.clone(),
            pushes: Vec::new(),
        }
    }

    /// Drives shaped collider `index` to `target` over the next frame (see
    /// [`Architecture::drive_shaped_collider`]).
    pub fn drive_shaped_collider(&mut self, index: usize, target: Pose) -> Result<(), DriveError> {
        let frame_time = self.config.dt * self.substeps as f32;
        let now = self.time() as f32;
        drive_collider(&mut self.shaped_colliders, index, target, now, frame_time)
    }

    /// The shaped colliders as they move now.
    pub fn shaped_colliders(&self) -> &[SceneShapeCollider] {
        &self.shaped_colliders
    }

    /// Queues `push` for the next frame, if it names points of the scene and is finite.
    pub fn push(&mut self, push: Push, body_sizes: &[usize]) -> Result<(), PushError> {
        push.validate(body_sizes)?;
        self.pushes.push(push);
        Ok(())
    }

    /// Gives the points of every push the velocity it adds this step: the same to each of its
    /// unpinned points, so that their momentum changes by the push's (`first_step`: the frame's
    /// first step, when impulses act).
    fn apply_pushes(&self, stages: &mut impl Stages, first_step: bool) {
        if self.pushes.is_empty() {
            return;
        }
        let sizes = stages.body_sizes();
        for push in &self.pushes {
            let (body, set) = (push.points.body(), push.points);
            let points = set.candidates(sizes.get(body).copied().unwrap_or(0));
            let mut mass = 0.0;
            for i in points.clone() {
                stages.drive_point(body, i, |x, v, inverse_mass| {
                    if inverse_mass > 0.0 && set.holds(x) {
                        mass += 1.0 / inverse_mass;
                    }
                    v
                });
            }
            let Some(change) = push.velocity_change(mass, self.config.dt, first_step) else {
                continue;
            };
            for i in points {
                stages.drive_point(body, i, |x, v, inverse_mass| {
                    if inverse_mass > 0.0 && set.holds(x) {
                        v + change
                    } else {
                        v
                    }
                });
            }
        }
    }

    /// Gives every attached point the velocity that takes it, over this step, to where its
    /// collider's motion carries its place.
    fn drive_attached_points(&self, stages: &mut impl Stages) {
        let dt = self.config.dt;
        let end = self.clock.time(dt) as f32 + dt;
        for attachment in &self.attachments {
            if let Some(target) = attachment.position_at(&self.colliders, &self.shaped_colliders, end) {
                stages.drive_point(attachment.body, attachment.point, |position, _, _| {
                    (target - position) / dt
                });
            }
        }
    }

    /// Frames completed.
    pub fn frame(&self) -> u64 {
        self.clock.frame
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.clock.time(self.config.dt)
    }

    /// Runs one frame of `stages`: the topology stage if a body rebuilds its springs, then
    /// `substeps` steps of forces (and the pull), collisions and integration, each stage timed.
    /// Fails if any point's state stops being finite.
    pub fn run_frame(&mut self, stages: &mut impl Stages, pull: Option<&Pull>) -> Result<FrameReport, SimulationError> {
        let config = self.config;
        let mut timings = StageTimings::default();
        if stages.has_dynamic_topology() {
            let start = Instant::now();
            stages.topology();
            timings.add(Stage::Topology, start.elapsed());
        }
        let mut contacts = 0;
        for step in 0..self.substeps {
            let start = Instant::now();
            stages.set_clock(self.clock);
            self.poses.clear();
            self.shape_poses.clear();
            if !stages.moves_scene_boxes() {
                let t = self.clock.time(config.dt) as f32;
                self.poses.extend(self.colliders.iter().map(|c| c.at_time(t)));
                let posed = self.shaped_colliders.iter().map(|c| c.over_step(t, config.dt));
                self.shape_poses.extend(posed);
            }
            stages.forces();
            if let Some(pull) = pull {
                stages.pull(pull, config.dt);
            }
            self.apply_pushes(stages, step == 0);
            self.drive_attached_points(stages);
            let forces_done = Instant::now();
            timings.add(Stage::Forces, forces_done - start);
            contacts = stages.collisions(&self.poses, &self.shape_poses);
            let collisions_done = Instant::now();
            timings.add(Stage::Collisions, collisions_done - forces_done);
            stages.integration();
            timings.add(Stage::Integration, collisions_done.elapsed());
            self.clock.step += 1;
        }
        self.clock.frame += 1;
        self.pushes.clear();
        stages.set_clock(self.clock);
        stages.check_finite(self.clock.frame)?;
        Ok(FrameReport {
            frame: self.clock.frame,
            time: self.time(),
            timings,
            springs: stages.spring_count(),
            contacts,
        })
    }
}

/// The stages as one architecture implements them.
pub(crate) trait Stages {
    /// Told the simulated time at the start of every step and at the end of every frame, for
    /// stages whose systems read it (the ECS keeps it in a resource); nothing by default.
    fn set_clock(&mut self, _clock: SimulationClock) {}
    /// Whether the stages pose the scene's colliders themselves (the ECS's systems do); otherwise
    /// the driver poses them at every step and hands them to [`Self::collisions`].
    fn moves_scene_boxes(&self) -> bool {
        false
    }
    fn has_dynamic_topology(&self) -> bool;
    /// Rebuilds every-frame topologies.
    fn topology(&mut self);
    /// Spring and external forces, then the velocity update.
    fn forces(&mut self);
    /// Soft-soft then scene contacts (each point meets the boxes, then the shapes); returns the
    /// contacts of the step.
    fn collisions(&mut self, boxes: &[BoxCollider], shapes: &[ShapeCollider]) -> u32;
    /// Applies a pull to its point's velocity, after the force stage's velocity update.
    fn pull(&mut self, pull: &Pull, dt: f32);
    /// Sets the velocity of point `point` of body `body` to
    /// `velocity_of(position, velocity, inverse mass)` (nothing if there is no such point): how
    /// kinematic and pushed points are moved, after the force stage's velocity update.
    fn drive_point(&mut self, body: usize, point: usize, velocity_of: impl FnOnce(Vec3, Vec3, f32) -> Vec3);
    /// Points per body, in scene order.
    fn body_sizes(&self) -> Vec<usize>;
    /// The position update.
    fn integration(&mut self);
    fn spring_count(&self) -> usize;
    /// Every spring, per body, as `[lower, higher]` point indices.
    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>>;
    /// Fails on the first non-finite point in scene order.
    fn check_finite(&mut self, frame: u64) -> Result<(), SimulationError>;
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
    driver: FrameDriver,
    pull: Option<Pull>,
}

impl<S: Stages> Driven<S> {
    pub fn new(stages: S, model: &SceneModel) -> Self {
        Self {
            stages,
            driver: FrameDriver::of(model),
            pull: None,
        }
    }
}

impl<S: Stages> Architecture for Driven<S> {
    fn step_frame(&mut self) -> Result<FrameReport, SimulationError> {
        self.driver.run_frame(&mut self.stages, self.pull.as_ref())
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
            frame: self.driver.frame(),
            time: self.time(),
            bodies: self.stages.body_states(),
        }
    }

    fn metrics(&self) -> FrameMetrics {
        self.stages.metrics()
    }

    fn drive_shaped_collider(&mut self, index: usize, target: Pose) -> Result<(), DriveError> {
        self.driver.drive_shaped_collider(index, target)
    }

    fn push(&mut self, push: Push) -> Result<(), PushError> {
        self.driver.push(push, &self.stages.body_sizes())
    }

    fn shaped_colliders(&self) -> &[SceneShapeCollider] {
        self.driver.shaped_colliders()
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
        self.driver.time()
    }

    fn memory(&self) -> MemoryUse {
        self.stages.memory()
    }
}
