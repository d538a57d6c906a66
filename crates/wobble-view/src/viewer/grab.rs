//! Grabbing a mass point with the mouse: press on a point, drag, and a stiff spring (a
//! [`Pull`]) draws the point to the cursor, on the plane through the point that faces the camera.

use bevy::prelude::*;
use bevy_egui::input::EguiWantsInput;
use wobble_engine::forces::Pull;

use super::camera::OrbitCamera;
use crate::plugin::{WobbleScene, WobbleSimulation};

/// How close the cursor must be to a point's image to pick it, pixels.
pub const PICK_RADIUS_PX: f32 = 14.0;
/// The grab spring's stiffness as `k·h²/m`, with critical damping: each step closes about a third
/// of the gap between the point and the cursor, firm enough to drag a body by one point (the pull
/// is integrated implicitly, so any value is stable).
const GRAB_FIRMNESS: f32 = 2.0;

/// Where the pointer is and what its main button does this frame: from the mouse, or from the
/// autopilot (which sets `scripted` and then owns it).
#[derive(Resource, Default, Clone, Copy, Debug, PartialEq)]
pub struct Pointer {
    /// Cursor position in the window, logical pixels from the top left.
    pub position: Option<Vec2>,
    /// The main button is down.
    pub pressed: bool,
    /// It went down this frame (not on the panel).
    pub just_pressed: bool,
    /// Set by the autopilot: the mouse no longer writes here.
    pub scripted: bool,
}

/// A held mass point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Held {
    /// Body index in the scene.
    pub body: usize,
    /// Point index in the body.
    pub point: usize,
    /// The drag plane: through the point as it was picked, facing the camera.
    plane_point: Vec3,
    plane_normal: Vec3,
    /// Where the point is being pulled to, metres.
    pub target: Vec3,
}

/// The grab in progress, if any.
#[derive(Resource, Default, Debug)]
pub struct Grab {
    held: Option<Held>,
}

impl Grab {
    /// Whether a point is held.
    pub fn is_holding(&self) -> bool {
        self.held.is_some()
    }

    /// The held point.
    pub fn held(&self) -> Option<&Held> {
        self.held.as_ref()
    }

    /// Lets go (the simulation's pull is cleared by [`grab_points`] or by a new simulation).
    pub fn release(&mut self) {
        self.held = None;
    }
}

/// Copies the mouse into [`Pointer`], unless the autopilot drives it.
pub fn read_mouse(
    windows: Query<&Window>,
    buttons: Res<ButtonInput<MouseButton>>,
    egui: Option<Res<EguiWantsInput>>,
    mut pointer: ResMut<Pointer>,
) {
    if pointer.scripted {
        return;
    }
    let on_panel = egui.is_some_and(|e| e.wants_any_pointer_input());
    pointer.position = windows.iter().next().and_then(|w| w.cursor_position());
    pointer.pressed = buttons.pressed(MouseButton::Left);
    pointer.just_pressed = buttons.just_pressed(MouseButton::Left) && !on_panel;
}

/// The point under `cursor`: of the points whose image lies within [`PICK_RADIUS_PX`] of it, the
/// one nearest the camera. Returns `(body, point, position)`.
pub fn pick_point(
    camera: &Camera,
    camera_transform: &GlobalTransform,
    cursor: Vec2,
    bodies: impl Iterator<Item = (usize, Vec<Vec3>)>,
) -> Option<(usize, usize, Vec3)> {
    let eye = camera_transform.translation();
    let mut best: Option<(f32, usize, usize, Vec3)> = None;
    for (b, positions) in bodies {
        for (i, &p) in positions.iter().enumerate() {
            let Ok(screen) = camera.world_to_viewport(camera_transform, p) else {
                continue;
            };
            if screen.distance(cursor) > PICK_RADIUS_PX {
                continue;
            }
            let depth = eye.distance_squared(p);
            if best.is_none_or(|(d, ..)| depth < d) {
                best = Some((depth, b, i, p));
            }
        }
    }
    best.map(|(_, b, i, p)| (b, i, p))
}

/// Starts, moves and ends the grab from the pointer, and hands the pull to the simulation.
pub fn grab_points(
    pointer: Res<Pointer>,
    mut grab: ResMut<Grab>,
    cameras: Query<(&Camera, &GlobalTransform), With<OrbitCamera>>,
    scene: Option<Res<WobbleScene>>,
    simulation: Option<ResMut<WobbleSimulation>>,
) {
    let (Some(scene), Some(mut simulation)) = (scene, simulation) else {
        grab.release();
        return;
    };
    let Ok((camera, camera_transform)) = cameras.single() else {
        return;
    };
    if pointer.just_pressed
        && let Some(cursor) = pointer.position
    {
        // A release and a new press can fall in one slow frame: let go of the old point first.
        if grab.held.take().is_some() {
            let _ = simulation.set_pull(None);
        }
        let state = simulation.state();
        let bodies = state
            .bodies
            .iter()
            .enumerate()
            .map(|(b, body)| (b, body.positions.iter().map(|p| Vec3::from_array(*p)).collect()));
        grab.held = pick_point(camera, camera_transform, cursor, bodies).map(|(body, point, p)| Held {
            body,
            point,
            plane_point: p,
            plane_normal: camera_transform.forward().as_vec3(),
            target: p,
        });
    }
    if !pointer.pressed {
        if grab.held.take().is_some() {
            // Releasing a pull never fails.
            let _ = simulation.set_pull(None);
        }
        return;
    }
    let Some(held) = grab.held.as_mut() else {
        return;
    };
    if let Some(cursor) = pointer.position
        && let Ok(ray) = camera.viewport_to_world(camera_transform, cursor)
    {
        let denominator = ray.direction.dot(held.plane_normal);
        if denominator.abs() > 1e-6 {
            let t = (held.plane_point - ray.origin).dot(held.plane_normal) / denominator;
            if t > 0.0 {
                held.target = ray.origin + ray.direction * t;
            }
        }
    }
    let model = &scene.model;
    let mass = model
        .bodies
        .get(held.body)
        .and_then(|b| b.masses.get(held.point))
        .copied();
    let Some(mass) = mass else {
        grab.held = None;
        let _ = simulation.set_pull(None);
        return;
    };
    let dt = model.step_time();
    let stiffness = GRAB_FIRMNESS * mass / (dt * dt);
    let pull = Pull {
        body: held.body,
        point: held.point,
        target: held.target,
        stiffness,
        damping: 2.0 * (stiffness * mass).sqrt(),
    };
    if let Err(e) = simulation.set_pull(Some(pull)) {
        warn!("grab: {e}");
        grab.held = None;
        // A refused pull leaves the previous one on: take it off too.
        let _ = simulation.set_pull(None);
    }
}

/// Draws the grab: a line from the held point to the cursor's target.
pub fn draw_grab(grab: Res<Grab>, simulation: Option<Res<WobbleSimulation>>, mut gizmos: Gizmos) {
    let (Some(held), Some(simulation)) = (grab.held(), simulation) else {
        return;
    };
    let state = simulation.state();
    if let Some(p) = state.bodies.get(held.body).and_then(|b| b.positions.get(held.point)) {
        let colour = Color::srgb(0.95, 0.75, 0.1);
        gizmos.line(Vec3::from_array(*p), held.target, colour);
        gizmos.sphere(Isometry3d::from_translation(held.target), 0.01, colour);
    }
}
