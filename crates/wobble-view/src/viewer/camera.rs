//! The orbit camera: drag to turn around the focus, scroll to come closer, shift-drag (or the
//! middle button) to move the focus.

use bevy::camera::CameraOutputMode;
use bevy::camera::visibility::RenderLayers;
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll, MouseScrollUnit};
use bevy::prelude::*;
use bevy::render::render_resource::BlendState;
use bevy_egui::input::EguiWantsInput;
use bevy_egui::{EguiGlobalSettings, PrimaryEguiContext};

use super::grab::Grab;
use crate::plugin::WobbleScene;
use crate::scenery::framing;

/// A camera that circles a focus point.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at, metres.
    pub focus: Vec3,
    /// Turn about the vertical axis, radians.
    pub yaw: f32,
    /// Angle above the horizon, radians.
    pub pitch: f32,
    /// Distance from the focus, metres.
    pub distance: f32,
}

/// Set to put the camera back to the scene's framing on the next update.
#[derive(Resource, Default, Debug)]
pub struct Reframe(pub bool);

/// Radians turned per pixel dragged.
const TURN_PER_PIXEL: f32 = 0.006;
/// Closest and farthest the camera goes, metres.
const DISTANCE_RANGE: (f32, f32) = (0.05, 500.0);

impl OrbitCamera {
    /// The camera standing at `eye`, looking at `focus`.
    pub fn looking(eye: Vec3, focus: Vec3) -> Self {
        let offset = eye - focus;
        let distance = offset.length().max(DISTANCE_RANGE.0);
        Self {
            focus,
            yaw: offset.x.atan2(offset.z),
            pitch: (offset.y / distance).clamp(-1.0, 1.0).asin(),
            distance,
        }
    }

    /// Where the camera stands.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.focus + Vec3::new(sy * cp, sp, cy * cp) * self.distance
    }

    /// The camera's transform.
    pub fn transform(&self) -> Transform {
        Transform::from_translation(self.eye()).looking_at(self.focus, Vec3::Y)
    }

    /// Turns by a mouse drag of `delta` pixels.
    pub fn turn(&mut self, delta: Vec2) {
        self.yaw -= delta.x * TURN_PER_PIXEL;
        self.pitch = (self.pitch + delta.y * TURN_PER_PIXEL).clamp(-1.5, 1.5);
    }

    /// Moves the focus by a drag of `delta` pixels in a view `viewport_height` pixels high.
    pub fn pan(&mut self, delta: Vec2, viewport_height: f32) {
        let transform = self.transform();
        // With a 45-degree field of view the view is about 0.83 distances high at the focus.
        let metres_per_pixel = self.distance * 0.83 / viewport_height.max(1.0);
        self.focus += (transform.left() * delta.x + transform.up() * delta.y) * metres_per_pixel;
    }

    /// Comes closer (positive `steps`) or goes away, by 10% a step.
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * 0.9f32.powf(steps)).clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
    }
}

/// Spawns the camera framing the scene, and the camera the panels are drawn with: egui's own,
/// over the whole window and after the 3D view, so the panels sit at the window's edges
/// whatever part of the window the 3D view is given.
pub fn spawn_camera(mut commands: Commands, scene: Res<WobbleScene>, mut egui: ResMut<EguiGlobalSettings>) {
    let (eye, focus) = framing(&scene.model);
    let orbit = OrbitCamera::looking(eye, focus);
    commands.spawn((Camera3d::default(), orbit.transform(), orbit));
    egui.auto_create_primary_context = false;
    commands.spawn((
        PrimaryEguiContext,
        Camera2d,
        // The panels only: no scene entity is drawn by this camera.
        RenderLayers::none(),
        Camera {
            order: 1,
            output_mode: CameraOutputMode::Write {
                blend_state: Some(BlendState::ALPHA_BLENDING),
                clear_color: ClearColorConfig::None,
            },
            clear_color: ClearColorConfig::Custom(Color::NONE),
            ..default()
        },
    ));
}

/// Turns, pans and zooms the camera from the mouse, unless the pointer is on the panel or holds
/// a mass point.
#[allow(clippy::too_many_arguments)]
pub fn orbit_camera(
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    egui: Option<Res<EguiWantsInput>>,
    grab: Res<Grab>,
    scene: Option<Res<WobbleScene>>,
    mut reframe: ResMut<Reframe>,
    windows: Query<&Window>,
    mut cameras: Query<(&mut OrbitCamera, &mut Transform)>,
) {
    let Ok((mut orbit, mut transform)) = cameras.single_mut() else {
        return;
    };
    if reframe.0 {
        reframe.0 = false;
        if let Some(scene) = scene {
            let (eye, focus) = framing(&scene.model);
            *orbit = OrbitCamera::looking(eye, focus);
        }
    }
    let on_panel = egui.is_some_and(|e| e.wants_any_pointer_input());
    if !on_panel && !grab.is_holding() {
        let shift = keys.pressed(KeyCode::ShiftLeft) || keys.pressed(KeyCode::ShiftRight);
        let drag = buttons.pressed(MouseButton::Left) || buttons.pressed(MouseButton::Right);
        if buttons.pressed(MouseButton::Middle) || (drag && shift) {
            let height = windows.iter().next().map_or(720.0, |w| w.height());
            orbit.pan(motion.delta, height);
        } else if drag {
            orbit.turn(motion.delta);
        }
        let steps = match scroll.unit {
            MouseScrollUnit::Line => scroll.delta.y,
            MouseScrollUnit::Pixel => scroll.delta.y / 40.0,
        };
        if steps != 0.0 {
            orbit.zoom(steps);
        }
    }
    let wanted = orbit.transform();
    if *transform != wanted {
        *transform = wanted;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looking_from_an_eye_puts_the_camera_back_at_that_eye() {
        let (eye, focus) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.5, 0.1, -0.2));
        let orbit = OrbitCamera::looking(eye, focus);
        assert!(orbit.eye().distance(eye) < 1e-5, "{} vs {eye}", orbit.eye());
    }

    #[test]
    fn turning_keeps_the_distance_and_zooming_changes_only_it() {
        let mut orbit = OrbitCamera::looking(Vec3::new(0.0, 1.0, 4.0), Vec3::ZERO);
        let d = orbit.distance;
        orbit.turn(Vec2::new(120.0, -40.0));
        assert!((orbit.eye().distance(orbit.focus) - d).abs() < 1e-4);
        let (yaw, pitch) = (orbit.yaw, orbit.pitch);
        orbit.zoom(2.0);
        assert!((orbit.distance - d * 0.81).abs() < 1e-4);
        assert_eq!((orbit.yaw, orbit.pitch), (yaw, pitch));
    }

    #[test]
    fn the_camera_never_turns_over_the_pole() {
        let mut orbit = OrbitCamera::looking(Vec3::new(0.0, 1.0, 4.0), Vec3::ZERO);
        orbit.turn(Vec2::new(0.0, 10_000.0));
        assert!(orbit.pitch <= 1.5);
    }
}
