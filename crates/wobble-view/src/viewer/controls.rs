//! Everything the viewer can be told to do, as messages: the panel, the keyboard and the
//! autopilot send the same ones, and one system carries them out.

use bevy::input::keyboard::KeyCode;
use bevy::prelude::*;
use bevy_egui::input::EguiWantsInput;
use wobble_engine::architectures::Arch;
use wobble_engine::scene::format::SpringsDesc;

use super::grab::Grab;
use super::session::ViewerSession;
use crate::plugin::{WobbleControls, WobbleDisplay, WobbleScene, WobbleSimulation};

/// Slowest and fastest simulation speed, as a fraction of real time.
pub const SPEED_RANGE: (f32, f32) = (0.05, 1.0);
/// The speed the slow-motion key switches to.
pub const SLOW_MOTION: f32 = 0.25;

/// A request to the viewer.
#[derive(Message, Clone, Debug, PartialEq)]
pub enum ViewerCommand {
    /// Pause or run.
    SetPaused(bool),
    /// Flip between paused and running.
    TogglePause,
    /// Run one frame, then stay paused.
    Step,
    /// Start the scene again from its initial state, with the current settings.
    Reset,
    /// Simulated seconds per real second (slow motion below 1).
    SetSpeed(f32),
    /// Load another scene (a built-in name or a file).
    LoadScene(String),
    /// Run the scene in another architecture, from where it is now.
    SetArch(Arch),
    /// Integration steps per frame.
    SetSubsteps(u32),
    /// One body's spring stiffness, N/m.
    SetStiffness { body: usize, stiffness: f32 },
    /// One body's spring damping, N·s/m.
    SetDamping { body: usize, damping: f32 },
    /// How one body's springs are built.
    SetSprings { body: usize, springs: SpringsDesc },
    /// Put the camera back where it started.
    FrameCamera,
    /// What to draw: skins, point spheres, spring lines.
    SetDisplay(WobbleDisplay),
}

/// Keyboard shortcuts: Space pauses, N steps, R resets, M toggles slow motion, F frames the
/// camera.
pub fn keyboard_shortcuts(
    keys: Res<ButtonInput<KeyCode>>,
    egui: Option<Res<EguiWantsInput>>,
    time: Res<Time<Virtual>>,
    mut commands: MessageWriter<ViewerCommand>,
) {
    if egui.is_some_and(|e| e.wants_any_keyboard_input()) {
        return;
    }
    if keys.just_pressed(KeyCode::Space) {
        commands.write(ViewerCommand::TogglePause);
    }
    if keys.just_pressed(KeyCode::KeyN) {
        commands.write(ViewerCommand::Step);
    }
    if keys.just_pressed(KeyCode::KeyR) {
        commands.write(ViewerCommand::Reset);
    }
    if keys.just_pressed(KeyCode::KeyF) {
        commands.write(ViewerCommand::FrameCamera);
    }
    if keys.just_pressed(KeyCode::KeyM) {
        let speed = if time.relative_speed() < 1.0 { 1.0 } else { SLOW_MOTION };
        commands.write(ViewerCommand::SetSpeed(speed));
    }
}

/// Carries out the commands of this frame.
#[allow(clippy::too_many_arguments)]
pub fn apply_commands(
    mut commands: Commands,
    mut messages: MessageReader<ViewerCommand>,
    mut session: ResMut<ViewerSession>,
    mut controls: ResMut<WobbleControls>,
    mut time: ResMut<Time<Virtual>>,
    simulation: Option<Res<WobbleSimulation>>,
    mut grab: ResMut<Grab>,
    mut reframe: ResMut<super::camera::Reframe>,
    mut display: ResMut<WobbleDisplay>,
) {
    let mut next: Option<WobbleScene> = None;
    for message in messages.read() {
        // Edits carry the running state over; a reset or a new scene starts afresh.
        let current = || simulation.as_ref().map(|s| s.state());
        match message.clone() {
            ViewerCommand::SetPaused(paused) => {
                controls.paused = paused;
                if !paused {
                    controls.pending_steps = 0;
                }
            }
            ViewerCommand::TogglePause => {
                controls.paused = !controls.paused;
                controls.pending_steps = 0;
            }
            ViewerCommand::Step => {
                controls.paused = true;
                controls.pending_steps += 1;
            }
            ViewerCommand::SetSpeed(speed) => {
                time.set_relative_speed(speed.clamp(SPEED_RANGE.0, SPEED_RANGE.1));
            }
            ViewerCommand::FrameCamera => reframe.0 = true,
            ViewerCommand::SetDisplay(wanted) => *display = wanted,
            ViewerCommand::Reset => next = session.apply(None, |_, _| {}),
            ViewerCommand::LoadScene(name) => {
                next = session.switch(&name);
                if next.is_some() {
                    reframe.0 = true;
                }
            }
            ViewerCommand::SetArch(arch) => next = session.apply(current().as_ref(), |_, a| *a = arch),
            ViewerCommand::SetSubsteps(substeps) => {
                next = session.apply(current().as_ref(), |f, _| f.substeps = i64::from(substeps));
            }
            ViewerCommand::SetStiffness { body, stiffness } => {
                next = session.apply(current().as_ref(), |f, _| {
                    if let Some(b) = f.bodies.get_mut(body) {
                        b.stiffness = stiffness;
                    }
                });
            }
            ViewerCommand::SetDamping { body, damping } => {
                next = session.apply(current().as_ref(), |f, _| {
                    if let Some(b) = f.bodies.get_mut(body) {
                        b.damping = damping;
                    }
                });
            }
            ViewerCommand::SetSprings { body, springs } => {
                next = session.apply(current().as_ref(), |f, _| {
                    if let Some(b) = f.bodies.get_mut(body) {
                        b.springs = Some(springs);
                    }
                });
            }
        }
        if let Some(scene) = next.take() {
            // The new simulation has no pull; the grab lets go.
            grab.release();
            // A new scene or a reset runs (also after a divergence paused the old one), with no
            // steps left over from before.
            if matches!(message, ViewerCommand::Reset | ViewerCommand::LoadScene(_)) {
                controls.paused = false;
                controls.pending_steps = 0;
            }
            commands.insert_resource(scene);
        }
    }
}
