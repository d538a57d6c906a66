//! `WobblePlugin`: Wobble's simulation inside a Bevy app, stepped in the app's fixed-timestep
//! schedule, and drawn as a smooth skin per body plus the scene's boxes.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use bevy::asset::RenderAssetUsages;
use bevy::gizmos::config::GizmoConfigStore;
use bevy::mesh::{Indices, PrimitiveTopology, VertexAttributeValues};
use bevy::prelude::*;
use wobble_engine::architectures::{Arch, Architecture};
use wobble_engine::collision::{ColliderContacts, DriveError, Pose};
use wobble_engine::diagnostics::{FrameReport, SceneState, SimulationError};
use wobble_engine::ecs::SimulationOptions;
use wobble_engine::forces::{Pull, PullError, Push, PushError, Wind, WindError};
use wobble_engine::model::SceneModel;
use wobble_engine::queries::{self, Ray, RayHit};

mod components;

pub use components::{ShapedCollider, SimulatedBody, SimulatedCollider, SoftBody, WobbleWorld};
use components::{adopt_components, drive_colliders};

use crate::scenery::{
    BODY_ROUGHNESS, BOX_COLOUR_SRGB, BOX_ROUGHNESS, body_colour, box_mesh, point_sphere_mesh, point_sphere_radius,
    shape_mesh, shape_transform,
};
use crate::skin::Skin;

/// Adds a Wobble scene to the app: steps it in [`FixedUpdate`] at the scene's frame rate (one
/// fixed step is one scene frame of `substeps` steps) and keeps a mesh per body and one per
/// scene collider in step with it. [`ShapedCollider`] entities are driven to their transforms
/// before each step.
///
/// The simulation's own entities (for `ecs` and `soa`, bevy_ecs 0.19 entities and systems, the
/// same version as the app's) live in a world of their own inside the [`WobbleSimulation`]
/// resource, not in the app's world: so the architecture can be switched while the scene runs,
/// the app's systems cannot disturb the engine's determinism, and the CLI, the benchmarks and the
/// app run one and the same engine object. The app sees bodies through [`SoftBody`] entities, the
/// skin and sphere entities the plugin spawns, and [`WobbleSimulation::state`].
///
/// ```no_run
/// use bevy::prelude::*;
/// use wobble_view::{WobblePlugin, WobbleScene};
///
/// App::new()
///     .add_plugins((DefaultPlugins, WobblePlugin))
///     .insert_resource(WobbleScene::builtin("cloth").unwrap())
///     .run();
/// ```
pub struct WobblePlugin;

impl Plugin for WobblePlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<WobbleControls>()
            .init_resource::<WobbleWorld>()
            .init_resource::<WobbleDisplay>()
            .init_resource::<SpringLinesDrawn>()
            .init_resource::<SyncCost>()
            .add_message::<ColliderContactsMessage>()
            .add_systems(
                PreUpdate,
                (
                    adopt_components,
                    start_scene.run_if(resource_exists_and_changed::<WobbleScene>),
                )
                    .chain(),
            )
            .add_systems(
                FixedUpdate,
                (drive_colliders, step_scene)
                    .chain()
                    .run_if(resource_exists::<WobbleSimulation>),
            )
            .add_systems(
                Update,
                (
                    sync_bodies,
                    sync_colliders,
                    apply_display,
                    // Only in apps that draw gizmos (not, for example, under MinimalPlugins).
                    draw_springs.run_if(resource_exists::<GizmoConfigStore>),
                )
                    .run_if(resource_exists::<WobbleSimulation>),
            );
    }
}

/// The scene to simulate. Inserting or replacing it (re)starts the simulation.
#[derive(Resource, Clone)]
pub struct WobbleScene {
    /// The scene, as the engine builds it from a scene file.
    pub model: SceneModel,
    /// The architecture that simulates it (any but `oop`, which cannot leave its thread).
    pub arch: Arch,
}

impl WobbleScene {
    /// A built-in scene by name (see `wobble scenes`), in the default architecture.
    pub fn builtin(name: &str) -> Option<Self> {
        let origin = wobble_engine::scene::SceneOrigin::builtin(name)?;
        let loaded = wobble_engine::scene::load_scene(&origin).ok()?;
        Some(Self::new(loaded.model))
    }

    /// A scene model, in the default architecture.
    pub fn new(model: SceneModel) -> Self {
        Self {
            model,
            arch: Arch::default(),
        }
    }

    /// The nearest hit of `ray` on this scene's bodies where `simulation` (this scene's) has them
    /// now: the body, the point and the skin triangle it meets, and how far along the ray (see
    /// [`queries::ray_cast`]).
    pub fn ray_cast(&self, simulation: &WobbleSimulation, ray: &Ray) -> Option<RayHit> {
        queries::ray_cast(&self.model, &simulation.state(), ray)
    }
}

/// What the plugin draws: each body's skin, a sphere per mass point (always for bodies without a
/// skin), and a line per spring. Change it at any time.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct WobbleDisplay {
    /// The smooth skin of bodies that have a surface.
    pub skins: bool,
    /// A sphere per mass point of skinned bodies too.
    pub points: bool,
    /// A line per spring.
    pub springs: bool,
}

impl Default for WobbleDisplay {
    fn default() -> Self {
        Self {
            skins: true,
            points: false,
            springs: false,
        }
    }
}

/// Springs drawn as lines in the last frame (0 unless [`WobbleDisplay::springs`] is on).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SpringLinesDrawn(pub usize);

/// Shows and hides skins and optional point spheres as [`WobbleDisplay`] says.
fn apply_display(
    display: Res<WobbleDisplay>,
    mut skins: Query<&mut Visibility, (With<BodySkin>, Without<PointSphere>)>,
    mut points: Query<(&PointSphere, &mut Visibility), Without<BodySkin>>,
) {
    if !display.is_changed() {
        return;
    }
    let shown = |on: bool| if on { Visibility::Inherited } else { Visibility::Hidden };
    for mut visibility in &mut skins {
        visibility.set_if_neq(shown(display.skins));
    }
    for (point, mut visibility) in &mut points {
        if point.optional {
            visibility.set_if_neq(shown(display.points));
        }
    }
}

/// Draws a line per spring, when asked to.
fn draw_springs(
    display: Res<WobbleDisplay>,
    simulation: Res<WobbleSimulation>,
    mut drawn: ResMut<SpringLinesDrawn>,
    mut gizmos: Gizmos,
) {
    if !display.springs {
        drawn.0 = 0;
        return;
    }
    let (state, pairs) = simulation.with(|sim| (sim.state(), sim.spring_pairs()));
    let colour = Color::srgba(0.1, 0.1, 0.15, 0.6);
    let mut count = 0;
    for (body, pairs) in state.bodies.iter().zip(&pairs) {
        for &[a, b] in pairs {
            let (Some(pa), Some(pb)) = (body.positions.get(a as usize), body.positions.get(b as usize)) else {
                continue;
            };
            gizmos.line(Vec3::from_array(*pa), Vec3::from_array(*pb), colour);
            count += 1;
        }
    }
    drawn.0 = count;
}

/// Run controls: pause and single steps.
#[derive(Resource, Default, Debug)]
pub struct WobbleControls {
    /// While paused, fixed steps do nothing.
    pub paused: bool,
    /// Frames to step while paused (each fixed step uses one).
    pub pending_steps: u32,
}

/// Each collider's contacts over one scene frame, written after every frame of a scene with
/// colliders: how many points touched each box and shaped collider in the frame's last step,
/// and the mean force the bodies put on it (the same bits whatever the architecture or threads).
/// A [`ShapedCollider`] entity's collider is `contacts.shapes[index]` of its
/// [`SimulatedCollider`].
#[derive(Message, Clone, Debug, PartialEq)]
pub struct ColliderContactsMessage {
    /// The scene frame just run (1 for the first).
    pub frame: u64,
    /// Per box, then per shaped collider, in scene order.
    pub contacts: ColliderContacts,
}

/// Frame reports kept in [`WobbleSimulation::history`]: ten seconds at 60 frames a second.
pub const HISTORY_FRAMES: usize = 600;

/// The running simulation, with the reports of its recent frames.
#[derive(Resource)]
pub struct WobbleSimulation {
    simulation: Mutex<Box<dyn Architecture + Send>>,
    /// The last frame's timings and counts.
    pub last_report: Option<FrameReport>,
    /// The last [`HISTORY_FRAMES`] frames' reports, oldest first, each with the wall-clock time
    /// it finished at: a live view of where the time goes (the dissertation's Entity Debugger).
    pub history: VecDeque<(Instant, FrameReport)>,
    /// Why the simulation stopped, if it diverged.
    pub error: Option<SimulationError>,
    colliders: Vec<wobble_engine::collision::SceneCollider>,
}

impl WobbleSimulation {
    /// Builds the scene's simulation; `None` for an architecture that cannot be a resource.
    pub fn new(scene: &WobbleScene) -> Option<Self> {
        let mut simulation = scene.arch.build_send(&scene.model, SimulationOptions::default())?;
        // Each collider's contacts, for [`ColliderContactsMessage`].
        simulation.set_contact_reports(!scene.model.colliders.is_empty() || !scene.model.shaped_colliders.is_empty());
        Some(Self {
            simulation: Mutex::new(simulation),
            last_report: None,
            history: VecDeque::with_capacity(HISTORY_FRAMES),
            error: None,
            colliders: scene.model.colliders.clone(),
        })
    }

    /// Runs one scene frame, unless a previous frame diverged.
    pub fn step_frame(&mut self) -> Result<(), SimulationError> {
        if let Some(e) = &self.error {
            return Err(e.clone());
        }
        let sim = self.simulation.get_mut().unwrap_or_else(|e| e.into_inner());
        match sim.step_frame() {
            Ok(report) => {
                if self.history.len() == HISTORY_FRAMES {
                    self.history.pop_front();
                }
                self.history.push_back((Instant::now(), report));
                self.last_report = Some(report);
                Ok(())
            }
            Err(e) => {
                self.error = Some(e.clone());
                Err(e)
            }
        }
    }

    /// Pulls a point towards a target from the next step on (see [`Pull`]); `None` releases it.
    pub fn set_pull(&mut self, pull: Option<Pull>) -> Result<(), PullError> {
        let sim = self.simulation.get_mut().unwrap_or_else(|e| e.into_inner());
        sim.set_pull(pull)
    }

    /// Moves shaped collider `index` to `target` over the next frame and holds it there (see
    /// [`Architecture::drive_shaped_collider`]; [`ShapedCollider`] entities are driven so).
    pub fn drive_shaped_collider(&mut self, index: usize, target: Pose) -> Result<(), DriveError> {
        let sim = self.simulation.get_mut().unwrap_or_else(|e| e.into_inner());
        sim.drive_shaped_collider(index, target)
    }

    /// Pushes points over the next frame: an impulse or a force on a point, a region or a body
    /// (see [`Architecture::push`]).
    pub fn push(&mut self, push: Push) -> Result<(), PushError> {
        let sim = self.simulation.get_mut().unwrap_or_else(|e| e.into_inner());
        sim.push(push)
    }

    /// Sets the air the bodies move through from the next step on: a steady or gusting wind
    /// whose drag and lift act on every cloth and mesh body's triangles (`None`: no air; see
    /// [`Architecture::set_wind`]).
    pub fn set_wind(&mut self, wind: Option<Wind>) -> Result<(), WindError> {
        let sim = self.simulation.get_mut().unwrap_or_else(|e| e.into_inner());
        sim.set_wind(wind)
    }

    /// Every point's position and velocity now.
    pub fn state(&self) -> SceneState {
        self.with(|sim| sim.state())
    }

    /// Runs `f` on the simulation.
    pub fn with<R>(&self, f: impl FnOnce(&dyn Architecture) -> R) -> R {
        let sim = self.simulation.lock().unwrap_or_else(|e| e.into_inner());
        f(sim.as_ref())
    }
}

/// A body's skin mesh, and which body it draws.
#[derive(Component)]
pub struct BodySkin {
    /// The body's index in the scene.
    pub body: usize,
    skin: Skin,
}

/// One mass point drawn as a small sphere (bodies without a surface); every sphere of a body
/// shares one mesh and one material, so Bevy draws them as instances.
#[derive(Component)]
pub struct PointSphere {
    /// The body's index in the scene.
    pub body: usize,
    /// The point's index in the body.
    pub point: usize,
    /// Whether it is an overlay on a skinned body, shown only with [`WobbleDisplay::points`].
    pub optional: bool,
}

/// A scene collider's box, and which collider it draws.
#[derive(Component)]
pub struct ColliderBox {
    /// The collider's index in the scene.
    pub collider: usize,
}

/// A shaped scene collider's mesh, and which shaped collider it draws.
#[derive(Component, Clone, Copy, Debug)]
pub struct ColliderShapeVisual {
    /// The collider's index among the scene's shaped colliders.
    pub collider: usize,
}

/// Everything the plugin spawned for the current scene.
#[derive(Component)]
struct SceneVisual;

fn start_scene(
    mut commands: Commands,
    scene: Res<WobbleScene>,
    old: Query<Entity, With<SceneVisual>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    (mut fixed, mut virtual_time): (ResMut<Time<Fixed>>, ResMut<Time<Virtual>>),
    display: Res<WobbleDisplay>,
) {
    for e in &old {
        commands.entity(e).despawn();
    }
    let Some(simulation) = WobbleSimulation::new(&scene) else {
        error!("the {} architecture cannot run inside Bevy; choose another", scene.arch);
        commands.remove_resource::<WobbleSimulation>();
        return;
    };
    fixed.set_timestep_seconds(f64::from(scene.model.frame_time));
    // A scene slower than real time runs slower instead of falling ever further behind: at most
    // a few fixed steps per rendered frame.
    virtual_time.set_max_delta(Duration::from_secs_f32(scene.model.frame_time * 3.0));
    for (b, body) in scene.model.bodies.iter().enumerate() {
        let skin = Skin::of(body);
        let material = materials.add(StandardMaterial {
            base_color: body_colour(b),
            perceptual_roughness: BODY_ROUGHNESS,
            // Cloth is seen from both sides.
            cull_mode: None,
            double_sided: true,
            ..default()
        });
        // Every point gets a sphere: the body's only visual where it has no skin, an optional
        // overlay (half the size, darker) where it has one.
        let skinless = skin.is_empty();
        let sphere = meshes.add(point_sphere_mesh(point_sphere_radius(body, skinless)));
        let sphere_material = if skinless {
            material.clone()
        } else {
            materials.add(StandardMaterial {
                base_color: body_colour(b).darker(0.3),
                ..default()
            })
        };
        let visibility = if skinless || display.points {
            Visibility::Inherited
        } else {
            Visibility::Hidden
        };
        for (i, &p) in body.positions.iter().enumerate() {
            commands.spawn((
                SceneVisual,
                PointSphere {
                    body: b,
                    point: i,
                    optional: !skinless,
                },
                Mesh3d(sphere.clone()),
                MeshMaterial3d(sphere_material.clone()),
                Transform::from_translation(p),
                visibility,
            ));
        }
        if skinless {
            continue;
        }
        let mesh = meshes.add(skin_mesh(&skin, &body.positions));
        commands.spawn((
            SceneVisual,
            BodySkin { body: b, skin },
            Mesh3d(mesh),
            MeshMaterial3d(material),
            Transform::IDENTITY,
            if display.skins {
                Visibility::Inherited
            } else {
                Visibility::Hidden
            },
        ));
    }
    let [r, g, b] = BOX_COLOUR_SRGB;
    let box_material = materials.add(StandardMaterial {
        base_color: Color::srgb(r, g, b),
        perceptual_roughness: BOX_ROUGHNESS,
        ..default()
    });
    for (c, collider) in scene.model.colliders.iter().enumerate() {
        commands.spawn((
            SceneVisual,
            ColliderBox { collider: c },
            Mesh3d(meshes.add(box_mesh(collider.half_extents))),
            MeshMaterial3d(box_material.clone()),
            Transform::from_translation(collider.center),
        ));
    }
    for (c, collider) in scene.model.shaped_colliders.iter().enumerate() {
        commands.spawn((
            SceneVisual,
            ColliderShapeVisual { collider: c },
            Mesh3d(meshes.add(shape_mesh(&collider.shape))),
            MeshMaterial3d(box_material.clone()),
            shape_transform(collider.shape_pose_at(0.0)),
        ));
    }
    commands.insert_resource(simulation);
}

fn step_scene(
    mut simulation: ResMut<WobbleSimulation>,
    mut controls: ResMut<WobbleControls>,
    mut contacts: MessageWriter<ColliderContactsMessage>,
) {
    if controls.paused {
        if controls.pending_steps == 0 {
            return;
        }
        controls.pending_steps -= 1;
    }
    if let Err(e) = simulation.step_frame() {
        error!("{e}");
        controls.paused = true;
        return;
    }
    let frame = simulation.last_report.map_or(0, |r| r.frame);
    if let Some(reported) = simulation.with(|sim| sim.collider_contacts().cloned()) {
        contacts.write(ColliderContactsMessage {
            frame,
            contacts: reported,
        });
    }
}

/// A triangle mesh over the skin's vertices, with normals; kept in main-world memory so it can be
/// rewritten every frame.
pub(crate) fn skin_mesh(skin: &Skin, positions: &[Vec3]) -> Mesh {
    let vertices: Vec<[f32; 3]> = skin
        .vertices
        .iter()
        .map(|&i| positions[i as usize].to_array())
        .collect();
    let mut mesh = Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::MAIN_WORLD | RenderAssetUsages::RENDER_WORLD,
    );
    mesh.insert_attribute(Mesh::ATTRIBUTE_POSITION, vertices);
    mesh.insert_indices(Indices::U32(skin.triangles.clone()));
    mesh.compute_smooth_normals();
    mesh
}

/// Moves every body's skin vertices and point spheres to the simulation's latest state (read once
/// per frame for all of them).
fn sync_bodies(
    simulation: Res<WobbleSimulation>,
    skins: Query<(&BodySkin, &Mesh3d)>,
    mut points: Query<(&PointSphere, &mut Transform)>,
    mut meshes: ResMut<Assets<Mesh>>,
    display: Res<WobbleDisplay>,
    mut cost: ResMut<SyncCost>,
) {
    if !simulation.is_changed() && !display.is_changed() {
        return;
    }
    let started = Instant::now();
    let state = simulation.state();
    for (skin, mesh) in &skins {
        let (Some(body), Some(mut mesh)) = (state.bodies.get(skin.body), meshes.get_mut(&mesh.0)) else {
            continue;
        };
        if let Some(VertexAttributeValues::Float32x3(vertices)) = mesh.attribute_mut(Mesh::ATTRIBUTE_POSITION) {
            for (v, &i) in vertices.iter_mut().zip(&skin.skin.vertices) {
                *v = body.positions[i as usize];
            }
        }
        mesh.compute_smooth_normals();
    }
    for (point, mut transform) in &mut points {
        if point.optional && !display.points {
            continue;
        }
        if let Some(p) = state.bodies.get(point.body).and_then(|b| b.positions.get(point.point)) {
            transform.translation = Vec3::from_array(*p);
        }
    }
    cost.last = started.elapsed();
}

/// What the plugin's own share of drawing cost in the last frame it ran: reading the state and
/// re-meshing every skin with smooth normals, and moving the point spheres (the CPU side; Bevy's
/// rendering comes on top).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct SyncCost {
    /// Wall-clock time of the last update of skins and spheres.
    pub last: Duration,
}

fn sync_colliders(
    simulation: Res<WobbleSimulation>,
    mut boxes: Query<(&ColliderBox, &mut Transform), Without<ColliderShapeVisual>>,
    mut shapes: Query<(&ColliderShapeVisual, &mut Transform), Without<ColliderBox>>,
) {
    if !simulation.is_changed() {
        return;
    }
    let time = simulation.with(|sim| sim.time()) as f32;
    for (collider, mut transform) in &mut boxes {
        if let Some(c) = simulation.colliders.get(collider.collider) {
            transform.translation = c.at_time(time).center;
        }
    }
    let poses: Vec<Pose> =
        simulation.with(|sim| sim.shaped_colliders().iter().map(|c| c.shape_pose_at(time)).collect());
    for (collider, mut transform) in &mut shapes {
        if let Some(&pose) = poses.get(collider.collider) {
            *transform = shape_transform(pose);
        }
    }
}
