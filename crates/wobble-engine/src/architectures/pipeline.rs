//! The one frame driver of every architecture: the stages run in the physics' order, each timed,
//! through the [`Stages`] an architecture implements.

use std::time::Instant;

use super::Architecture;
use glam::Vec3;

use crate::collision::{
    Attachment, AttachmentHold, BoxCollider, ColliderContacts, ColliderTally, DriveError, FrameContacts, Pose,
    SceneCollider, SceneShapeCollider, ShapeCollider, drive_collider,
};
use crate::diagnostics::{
    BodyState, FrameMetrics, FrameReport, MemoryUse, SceneState, SimulationError, Stage, StageTimings,
};
use crate::forces::{
    AirCoefficients, Pull, PullError, Push, PushError, Wind, WindError, add_air_velocity_changes, pulled_velocity,
};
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
    /// The air, if the scene has any.
    wind: Option<Wind>,
    /// The bodies whose triangles catch it.
    air_surfaces: Vec<AirSurface>,
    air_scratch: AirScratch,
    /// Each collider's contacts of the frame so far, when contact reports are on.
    frame_contacts: Option<FrameContacts>,
    /// Each collider's contacts over the last frame, when contact reports are on.
    collider_contacts: Option<ColliderContacts>,
}

/// A body's triangles as the air meets them.
#[derive(Clone, Debug)]
struct AirSurface {
    body: usize,
    point_count: usize,
    triangles: Vec<[u32; 3]>,
    air: AirCoefficients,
    /// The velocity the air adds to each point this step.
    changes: Vec<Vec3>,
}

/// One body's points as the air's force reads them.
#[derive(Clone, Debug, Default)]
struct AirScratch {
    positions: Vec<Vec3>,
    velocities: Vec<Vec3>,
    inverse_masses: Vec<f32>,
}

impl AirScratch {
    fn clear(&mut self) {
        self.positions.clear();
        self.velocities.clear();
        self.inverse_masses.clear();
    }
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
            wind: model.wind,
            air_surfaces: model
                .bodies
                .iter()
                .enumerate()
                .filter(|(_, b)| !b.triangles.is_empty())
                .map(|(body, b)| AirSurface {
                    body,
                    point_count: b.point_count(),
                    // A model built in code may name points a body does not have: those
                    // triangles catch no air.
                    triangles: b
                        .triangles
                        .iter()
                        .filter(|t| t.iter().all(|&i| (i as usize) < b.point_count()))
                        .copied()
                        .collect(),
                    air: b.settings.air,
                    changes: Vec::new(),
                })
                .collect(),
            air_scratch: AirScratch::default(),
            frame_contacts: None,
            collider_contacts: None,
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

    /// Gives every rigidly attached point the velocity that takes it, over this step, to where
    /// its collider's motion carries its place; pulls every point held by a spring towards it.
    fn drive_attached_points(&self, stages: &mut impl Stages) {
        let dt = self.config.dt;
        let end = self.clock.time(dt) as f32 + dt;
        for attachment in &self.attachments {
            let Some(target) = attachment.position_at(&self.colliders, &self.shaped_colliders, end) else {
                continue;
            };
            let (body, point) = (attachment.body, attachment.point);
            match attachment.hold {
                AttachmentHold::Rigid => stages.drive_point(body, point, |position, _, _| (target - position) / dt),
                AttachmentHold::Spring { stiffness, damping } => {
                    let pull = Pull {
                        body,
                        point,
                        target,
                        stiffness,
                        damping,
                    };
                    stages.drive_point(body, point, |position, velocity, inverse_mass| {
                        pulled_velocity(position, velocity, inverse_mass, &pull, dt)
                    });
                }
            }
        }
    }

    /// Sets the air the bodies move through (none: no aerodynamic force).
    pub fn set_wind(&mut self, wind: Option<Wind>) -> Result<(), WindError> {
        if let Some(wind) = &wind {
            wind.validate()?;
        }
        self.wind = wind;
        Ok(())
    }

    /// Finds the velocity the air's drag and lift add to the points of every body with
    /// triangles over this step, from the points as the step starts (as every other force) and
    /// the wind as it blows then.
    fn measure_air(&mut self, stages: &mut impl Stages) {
        let Some(wind) = self.wind else {
            return;
        };
        let dt = self.config.dt;
        let air = wind.velocity_at(self.clock.time(dt) as f32);
        let scratch = &mut self.air_scratch;
        for surface in &mut self.air_surfaces {
            scratch.clear();
            stages.drive_body(surface.body, |_, position, velocity, inverse_mass| {
                scratch.positions.push(position);
                scratch.velocities.push(velocity);
                scratch.inverse_masses.push(inverse_mass);
                velocity
            });
            surface.changes.clear();
            surface.changes.resize(scratch.positions.len(), Vec3::ZERO);
            if scratch.positions.len() != surface.point_count {
                continue;
            }
            let points = (
                &scratch.positions[..],
                &scratch.velocities[..],
                &scratch.inverse_masses[..],
            );
            let changes = &mut surface.changes;
            add_air_velocity_changes(&surface.triangles, points, air, wind.density, surface.air, dt, changes);
        }
    }

    /// Adds the velocity [`Self::measure_air`] found, after the force stage's velocity update
    /// and the pull.
    fn apply_air(&self, stages: &mut impl Stages) {
        if self.wind.is_none() {
            return;
        }
        for surface in &self.air_surfaces {
            let changes = &surface.changes;
            stages.drive_body(surface.body, |i, _, velocity, _| {
                velocity + changes.get(i).copied().unwrap_or(Vec3::ZERO)
            });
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

    /// Turns each collider's contact report on or off (off by default: it costs a little on
    /// every contact).
    pub fn set_contact_reports(&mut self, stages: &mut impl Stages, on: bool) {
        if on == self.frame_contacts.is_some() {
            return;
        }
        self.frame_contacts = on.then(FrameContacts::default);
        self.collider_contacts = None;
        stages.record_contacts(on.then(|| ColliderTally::new(self.colliders.len(), self.shaped_colliders.len())));
    }

    /// Each collider's contacts over the last frame, when contact reports are on.
    pub fn collider_contacts(&self) -> Option<&ColliderContacts> {
        self.collider_contacts.as_ref()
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
            if stages.moves_scene_boxes() {
                self.shape_poses.clear();
            } else {
                let t = self.clock.time(config.dt) as f32;
                self.poses.extend(self.colliders.iter().map(|c| c.at_time(t)));
                pose_shapes(&mut self.shape_poses, &self.shaped_colliders, t, config.dt);
            }
            self.measure_air(stages);
            stages.forces();
            // The pull after the force stage's update (the ECS's force schedule applies it
            // itself), then the air's change: one order in every architecture.
            if let Some(pull) = pull {
                stages.pull(pull, config.dt);
            }
            self.apply_air(stages);
            self.apply_pushes(stages, step == 0);
            self.drive_attached_points(stages);
            let forces_done = Instant::now();
            timings.add(Stage::Forces, forces_done - start);
            contacts = stages.collisions(&self.poses, &self.shape_poses);
            let collisions_done = Instant::now();
            timings.add(Stage::Collisions, collisions_done - forces_done);
            if let Some(frame) = &mut self.frame_contacts {
                stages.take_step_contacts(frame);
            }
            stages.integration();
            timings.add(Stage::Integration, collisions_done.elapsed());
            self.clock.step += 1;
        }
        if let Some(frame) = &mut self.frame_contacts {
            self.collider_contacts = Some(frame.finish(self.substeps as f32 * config.dt));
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
    /// Starts recording each collider's contacts in every collision stage into `tally` (sized
    /// for the scene's colliders), or stops (`None`).
    fn record_contacts(&mut self, tally: Option<ColliderTally>);
    /// Moves the contacts the last collision stage recorded into `frame`.
    fn take_step_contacts(&mut self, frame: &mut FrameContacts);
    /// Applies a pull to its point's velocity, after the force stage's velocity update.
    fn pull(&mut self, pull: &Pull, dt: f32);
    /// Sets the velocity of point `point` of body `body` to
    /// `velocity_of(position, velocity, inverse mass)` (nothing if there is no such point): how
    /// kinematic and pushed points are moved, after the force stage's velocity update.
    fn drive_point(&mut self, body: usize, point: usize, velocity_of: impl FnOnce(Vec3, Vec3, f32) -> Vec3);
    /// Sets the velocity of every point `i` of body `body`, in point order, to
    /// `velocity_of(i, position, velocity, inverse mass)` (nothing if there is no such body).
    fn drive_body(&mut self, body: usize, mut velocity_of: impl FnMut(usize, Vec3, Vec3, f32) -> Vec3) {
        let size = self.body_sizes().get(body).copied().unwrap_or(0);
        for i in 0..size {
            self.drive_point(body, i, |x, v, inverse_mass| velocity_of(i, x, v, inverse_mass));
        }
    }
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

    fn set_wind(&mut self, wind: Option<Wind>) -> Result<(), WindError> {
        self.driver.set_wind(wind)
    }

    fn set_contact_reports(&mut self, on: bool) {
        self.driver.set_contact_reports(&mut self.stages, on);
    }

    fn collider_contacts(&self) -> Option<&ColliderContacts> {
        self.driver.collider_contacts()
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

/// Brings `poses` to the shaped colliders over the step from `t` to `t + dt`. A collider that
/// stays put keeps the pose it had over the last step, which is the one it would be given again
/// (the same bits); the others are posed anew. A scene of many still shapes poses none of them.
/// A kept pose is never stale: the one edit of a collider, [`FrameDriver::drive_shaped_collider`],
/// leaves it moving (an edit that could leave a replaced collider still must pose it anew).
fn pose_shapes(poses: &mut Vec<ShapeCollider>, colliders: &[SceneShapeCollider], t: f32, dt: f32) {
    if poses.len() != colliders.len() {
        poses.clear();
        poses.extend(colliders.iter().map(|c| c.over_step(t, dt)));
        return;
    }
    for (pose, collider) in poses.iter_mut().zip(colliders) {
        if !collider.stays_put() {
            *pose = collider.over_step(t, dt);
        }
    }
}
