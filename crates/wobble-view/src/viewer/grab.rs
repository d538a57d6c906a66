//! Grabbing a mass point with the mouse: press on a body, drag, and a stiff spring (a [`Pull`])
//! draws the point pressed on to the cursor, on the plane through the point that faces the
//! camera. The point is the one the engine's ray cast from the camera through the cursor meets.

use bevy::prelude::*;
use bevy_egui::input::EguiWantsInput;
use wobble_engine::diagnostics::SceneState;
use wobble_engine::forces::Pull;
use wobble_engine::model::SceneModel;
use wobble_engine::queries::{self, ray_cast};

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

/// The point a press at `cursor` grabs, and where it is now: the mass point of the nearest body
/// the ray from the camera through the cursor meets (see [`ray_cast`]; on a skin, the hit
/// triangle's corner nearest the hit), so a body in front hides the bodies behind it. Where that
/// ray meets no body, [`pick_point_image`]'s point, so a press just beside a thin cloth or a small
/// point still grabs it. Returns `(body, point, position)`.
pub fn pick_point(
    camera: &Camera,
    camera_transform: &GlobalTransform,
    cursor: Vec2,
    model: &SceneModel,
    state: &SceneState,
) -> Option<(usize, usize, Vec3)> {
    let hit = ray_through(camera, camera_transform, cursor).and_then(|ray| ray_cast(model, state, &ray));
    if let Some(hit) = hit
        && let Some(p) = state.bodies.get(hit.body).and_then(|b| b.positions.get(hit.point))
    {
        return Some((hit.body, hit.point, Vec3::from_array(*p)));
    }
    pick_point_image(camera, camera_transform, cursor, body_positions(state))
}

/// The ray from the camera through `cursor`, from the near plane on without a limit; `None`
/// where the cursor is off the camera's viewport.
pub fn ray_through(camera: &Camera, camera_transform: &GlobalTransform, cursor: Vec2) -> Option<queries::Ray> {
    let ray = camera.viewport_to_world(camera_transform, cursor).ok()?;
    queries::Ray::unbounded(ray.origin, ray.direction.as_vec3()).ok()
}

/// Every body's index and point positions in `state`.
pub fn body_positions(state: &SceneState) -> impl Iterator<Item = (usize, Vec<Vec3>)> + '_ {
    state
        .bodies
        .iter()
        .enumerate()
        .map(|(b, body)| (b, body.positions.iter().map(|p| Vec3::from_array(*p)).collect()))
}

/// The point whose image is under `cursor`: of the points whose image lies within
/// [`PICK_RADIUS_PX`] of it, the one nearest the camera. Returns `(body, point, position)`.
pub fn pick_point_image(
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
        grab.held = pick_point(camera, camera_transform, cursor, &scene.model, &state).map(|(body, point, p)| Held {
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

#[cfg(test)]
mod tests {
    use std::f32::consts::FRAC_PI_4;

    use bevy::camera::{ComputedCameraValues, RenderTargetInfo};
    use wobble_engine::diagnostics::BodyState;
    use wobble_engine::model::BodyModel;

    use super::*;
    use crate::plugin::WobbleScene;

    /// A camera at `eye` looking at the origin, its viewport 800 × 600 pixels.
    fn camera(eye: Vec3) -> (Camera, GlobalTransform) {
        let camera = Camera {
            computed: ComputedCameraValues {
                clip_from_view: Mat4::perspective_infinite_reverse_rh(FRAC_PI_4, 800.0 / 600.0, 0.1),
                target_info: Some(RenderTargetInfo {
                    physical_size: UVec2::new(800, 600),
                    scale_factor: 1.0,
                }),
                ..default()
            },
            ..default()
        };
        let transform = Transform::from_translation(eye).looking_at(Vec3::ZERO, Vec3::Y);
        (camera, GlobalTransform::from(transform))
    }

    /// A body at `positions`, each point 1 cm in radius, with skin `surface`.
    fn body(template: &BodyModel, positions: &[Vec3], surface: &[[u32; 3]]) -> BodyModel {
        let n = positions.len();
        BodyModel {
            positions: positions.to_vec(),
            velocities: vec![Vec3::ZERO; n],
            masses: vec![0.01; n],
            radii: vec![0.01; n],
            pinned: vec![false; n],
            triangles: Vec::new(),
            surface: surface.to_vec(),
            ..template.clone()
        }
    }

    /// A scene of `bodies` on a built-in scene's settings, and its state at their positions.
    fn scene(bodies: impl Fn(&BodyModel) -> Vec<BodyModel>) -> (SceneModel, SceneState) {
        let mut model = WobbleScene::builtin("two_bodies").unwrap().model;
        model.bodies = bodies(&model.bodies[0]);
        let state = SceneState {
            bodies: model
                .bodies
                .iter()
                .map(|b| BodyState {
                    name: b.name.clone(),
                    positions: b.positions.iter().map(|p| p.to_array()).collect(),
                    velocities: vec![[0.0; 3]; b.point_count()],
                })
                .collect(),
            ..default()
        };
        (model, state)
    }

    /// Body 0: one small point at `BEHIND`; body 1, when `sheet`, a 2 m square sheet in front of
    /// it whose corners are far from that point's image.
    const BEHIND: Vec3 = Vec3::new(0.2, 0.1, -1.0);
    fn point_behind_a_sheet(sheet: bool) -> (SceneModel, SceneState) {
        scene(|template| {
            let mut bodies = vec![body(template, &[BEHIND], &[])];
            if sheet {
                let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, y)| Vec3::new(x, y, 1.0));
                bodies.push(body(template, &corners, &[[0, 1, 2], [0, 2, 3]]));
            }
            bodies
        })
    }

    #[test]
    fn a_press_where_two_bodies_overlap_grabs_the_front_one() {
        let (camera, transform) = camera(Vec3::new(0.0, 0.0, 5.0));
        let (model, state) = point_behind_a_sheet(true);
        let cursor = camera.world_to_viewport(&transform, BEHIND).unwrap();
        // The nearest point image is the point behind: picking by images alone grabs it.
        let by_image = pick_point_image(&camera, &transform, cursor, body_positions(&state));
        assert_eq!(by_image.map(|(b, i, _)| (b, i)), Some((0, 0)));
        // The ray meets the sheet first, in its first triangle, nearest its corner (1, 1).
        let (b, i, p) = pick_point(&camera, &transform, cursor, &model, &state).unwrap();
        assert_eq!((b, i, p), (1, 2, Vec3::new(1.0, 1.0, 1.0)));
    }

    #[test]
    fn a_press_just_beside_a_point_the_ray_misses_still_grabs_it() {
        let (camera, transform) = camera(Vec3::new(0.0, 0.0, 5.0));
        let (model, state) = point_behind_a_sheet(false);
        let image = camera.world_to_viewport(&transform, BEHIND).unwrap();
        let beside = image + Vec2::new(PICK_RADIUS_PX * 0.6, 0.0);
        let ray = ray_through(&camera, &transform, beside).unwrap();
        assert_eq!(ray_cast(&model, &state, &ray), None, "the ray passes beside the point");
        assert_eq!(
            pick_point(&camera, &transform, beside, &model, &state),
            Some((0, 0, BEHIND))
        );
        let far = image + Vec2::new(PICK_RADIUS_PX * 2.0, 0.0);
        assert_eq!(pick_point(&camera, &transform, far, &model, &state), None);
    }

    #[test]
    fn the_ray_through_a_point_image_passes_through_the_point() {
        let (camera, transform) = camera(Vec3::new(1.0, 2.0, 4.0));
        let p = Vec3::new(0.3, -0.2, 0.1);
        let ray = ray_through(&camera, &transform, camera.world_to_viewport(&transform, p).unwrap()).unwrap();
        let along = (p - ray.origin()).dot(ray.direction());
        assert!(ray.at(along).distance(p) < 1e-4, "{} misses {p}", ray.at(along));
    }

    #[test]
    fn the_scene_casts_rays_at_its_simulation_as_it_is_now() {
        let scene = WobbleScene::builtin("two_bodies").unwrap();
        let mut simulation = WobbleSimulation::new(&scene).unwrap();
        simulation.step_frame().unwrap();
        let state = simulation.state();
        let target = Vec3::from_array(state.bodies[1].positions[0]);
        let ray = queries::Ray::unbounded(target + Vec3::new(0.0, 3.0, 0.0), Vec3::NEG_Y).unwrap();
        let hit = scene.ray_cast(&simulation, &ray);
        assert!(hit.is_some(), "a ray down onto a point hits a body");
        assert_eq!(hit, ray_cast(&scene.model, &state, &ray));
    }
}
