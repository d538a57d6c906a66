//! Bodies and colliders as components: [`SoftBody`] and [`ShapedCollider`] entities, with the
//! scene-wide [`WobbleWorld`], make the scene the plugin simulates; a collider entity's
//! `Transform` drives its collider every frame.

use std::sync::Arc;

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use wobble_engine::architectures::Arch;
use wobble_engine::collision::{ConvexHull, HullError, MeshError, MeshSides, Pose, Shape, TriangleMesh};
use wobble_engine::diagnostics::{BodyState, SceneState};
use wobble_engine::model::SceneModel;
use wobble_engine::scene::format::{
    AirDesc, AttachmentDesc, BodyDesc, ColliderDesc, ColliderShapeDesc, DEFAULT_FRICTION, RotationDesc, ShapeDesc,
    ShapedColliderDesc, SpringsDesc,
};
use wobble_engine::scene::{SceneFile, SceneOrigin, build_scene_file};

use super::{WobbleScene, WobbleSimulation};

/// Scene-wide settings for bodies spawned as [`SoftBody`] components.
#[derive(Resource, Clone, Debug)]
pub struct WobbleWorld {
    /// Gravitational acceleration, m/s².
    pub gravity: Vec3,
    /// Linear drag rate, 1/s.
    pub drag: f32,
    /// Simulated time of one frame (one fixed step of the app), seconds.
    pub frame_time: f32,
    /// Integration steps per frame.
    pub substeps: u32,
    /// The scene's boxes (a ground, walls, moving plates).
    pub colliders: Vec<ColliderDesc>,
    /// The scene's colliders of other shapes, as a scene file gives them (scripted motion and
    /// turning); [`ShapedCollider`] entities join them, after them.
    pub shaped_colliders: Vec<ShapedColliderDesc>,
    /// The architecture that simulates the bodies.
    pub arch: Arch,
}

impl Default for WobbleWorld {
    fn default() -> Self {
        let defaults = SceneFile::empty();
        Self {
            gravity: defaults.gravity,
            drag: defaults.drag,
            frame_time: defaults.frame_time,
            substeps: defaults.substeps as u32,
            colliders: Vec::new(),
            shaped_colliders: Vec::new(),
            arch: Arch::default(),
        }
    }
}

impl WobbleWorld {
    /// The default settings with a static ground box whose top is at `y = 0`.
    pub fn with_ground() -> Self {
        let mut ground = ColliderDesc::new(Vec3::new(0.0, -0.5, 0.0), Vec3::new(10.0, 0.5, 10.0));
        ground.name = Some("ground".into());
        Self {
            colliders: vec![ground],
            ..default()
        }
    }
}

/// A soft body as a component: spawn an entity with one and the plugin adds the body to the
/// simulation (the bodies already running go on from where they are). Use either these (and
/// [`ShapedCollider`]s) with [`WobbleWorld`], or a whole [`WobbleScene`]; the plugin draws the
/// body itself.
///
/// ```no_run
/// use bevy::prelude::*;
/// use wobble_view::SoftBody;
///
/// fn spawn(mut commands: Commands) {
///     commands.spawn(SoftBody::lattice((8, 8, 8), 0.05).at(Vec3::new(0.0, 1.0, 0.0)).stiffness(600.0));
/// }
/// ```
#[derive(Component, Clone, Debug, PartialEq)]
pub struct SoftBody(pub BodyDesc);

impl SoftBody {
    /// A filled box lattice of `counts` points, `spacing` metres apart, with springs to every
    /// neighbour within 1.75 spacings (edges and diagonals), built once.
    pub fn lattice(counts: (u32, u32, u32), spacing: f32) -> Self {
        let mut desc = BodyDesc::new(ShapeDesc::Lattice { counts, spacing });
        desc.springs = Some(SpringsDesc::FixedRadius { radius: spacing * 1.75 });
        Self(desc)
    }

    /// A horizontal sheet of `counts` points, `spacing` apart, with springs along its triangle
    /// edges and bending springs across them.
    pub fn cloth(counts: (u32, u32), spacing: f32) -> Self {
        let mut desc = BodyDesc::new(ShapeDesc::Cloth { counts, spacing });
        desc.springs = Some(SpringsDesc::MeshBending);
        Self(desc)
    }

    /// Centred at `position`, metres.
    pub fn at(mut self, position: Vec3) -> Self {
        self.0.position = position;
        self
    }

    /// Spring stiffness, N/m.
    pub fn stiffness(mut self, stiffness: f32) -> Self {
        self.0.stiffness = stiffness;
        self
    }

    /// Spring damping, N·s/m.
    pub fn damping(mut self, damping: f32) -> Self {
        self.0.damping = damping;
        self
    }

    /// Mass of each point, kg.
    pub fn point_mass(mut self, mass: f32) -> Self {
        self.0.mass = mass;
        self
    }

    /// How the springs are built.
    pub fn springs(mut self, springs: SpringsDesc) -> Self {
        self.0.springs = Some(springs);
        self
    }

    /// Pins these points (indices into the body's points) in space, or to the collider given by
    /// [`Self::attached_to`].
    pub fn pinned(mut self, points: impl IntoIterator<Item = u32>) -> Self {
        self.0.pinned = points.into_iter().collect();
        self
    }

    /// Moves and turns the pinned points with the collider of this name (a box of
    /// [`WobbleWorld::colliders`], a shaped collider of [`WobbleWorld::shaped_colliders`], or a
    /// [`ShapedCollider`] entity given that name with [`ShapedCollider::named`]), as if fixed
    /// to it.
    pub fn attached_to(mut self, collider: &str) -> Self {
        self.0.attached_to = Some(collider.to_owned());
        self
    }

    /// Holds the attached points to their places through springs of zero rest length
    /// (`stiffness` N/m, `damping` N·s/m) instead of rigidly: a hook that can stretch.
    pub fn on_springs(mut self, stiffness: f32, damping: f32) -> Self {
        self.0.attachment = AttachmentDesc::Spring { stiffness, damping };
        self
    }

    /// With these drag and lift coefficients for its triangles in the scene's wind.
    pub fn air(mut self, drag: f32, lift: f32) -> Self {
        self.0.air = AirDesc { drag, lift };
        self
    }

    /// In these collision layers only (by name; every layer by default).
    pub fn layers<S: Into<String>>(mut self, layers: impl IntoIterator<Item = S>) -> Self {
        self.0.layers = Some(layers.into_iter().map(Into::into).collect());
        self
    }

    /// Colliding only with the bodies and colliders in these layers (by name; every layer by
    /// default): two objects meet when each is in a layer the other collides with.
    pub fn collides_with<S: Into<String>>(mut self, layers: impl IntoIterator<Item = S>) -> Self {
        self.0.collides_with = Some(layers.into_iter().map(Into::into).collect());
        self
    }
}

/// Which body of the running scene a [`SoftBody`] entity became.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimulatedBody {
    /// The body's index in the scene (in [`WobbleSimulation::state`], pulls, etc.).
    pub index: usize,
}

/// A kinematic collider of any shape as a component: spawn it with a `Transform` and the plugin
/// adds it to the scene (after [`WobbleWorld::shaped_colliders`]); move or turn the entity and the
/// collider follows, driven to the entity's transform over the next scene frame, carrying what
/// rests on it (contacts never push it back). The transform is read as world space (an entity
/// without a parent); its scale is not applied: size the shape instead. The plugin draws it.
///
/// ```no_run
/// use bevy::prelude::*;
/// use wobble_view::ShapedCollider;
///
/// fn spawn(mut commands: Commands) {
///     commands.spawn((ShapedCollider::plane(), Transform::default()));
///     commands.spawn((ShapedCollider::capsule(0.4, 0.05).friction(0.8), Transform::from_xyz(0.0, 0.5, 0.0)));
/// }
/// ```
#[derive(Component, Clone, Debug, PartialEq)]
#[require(Transform)]
pub struct ShapedCollider {
    /// The shape, in the entity's frame.
    pub shape: Shape,
    /// Surface friction coefficient (at least zero).
    pub friction: f32,
    /// Coefficient of restitution, 0 (no bounce, the default) to 1.
    pub restitution: f32,
    /// The collider's name in the scene (for [`SoftBody::attached_to`] and messages); by
    /// default `entity collider <k> (<entity>)`.
    pub name: Option<String>,
    /// The collision layers it is in, by name (every layer where `None`).
    pub layers: Option<Vec<String>>,
    /// The layers whose bodies it collides with, by name (every layer where `None`).
    pub collides_with: Option<Vec<String>>,
}

impl ShapedCollider {
    /// The half-space below the entity's x-z plane (a ground, a wall): solid on the side away
    /// from its local +y.
    pub fn plane() -> Self {
        Self::of(Shape::Plane)
    }

    /// A ball of `radius` metres about the entity's origin.
    pub fn sphere(radius: f32) -> Self {
        Self::of(Shape::Sphere { radius })
    }

    /// The points within `radius` of the segment from `-half_length` to `half_length` along the
    /// entity's local y axis, metres.
    pub fn capsule(half_length: f32, radius: f32) -> Self {
        Self::of(Shape::Capsule { half_length, radius })
    }

    /// A box of `half_extents` metres along the entity's axes.
    pub fn cuboid(half_extents: Vec3) -> Self {
        Self::of(Shape::Cuboid { half_extents })
    }

    /// A triangle mesh in the entity's frame: `triangles` index `vertices`, counter-clockwise
    /// seen from the front; met on `sides`. Errors name what is wrong (no triangles, a
    /// degenerate one, an index past the vertices).
    pub fn mesh(vertices: &[Vec3], triangles: &[[u32; 3]], sides: MeshSides) -> Result<Self, MeshError> {
        TriangleMesh::new(vertices, triangles, sides).map(|mesh| Self::of(Shape::Mesh(Arc::new(mesh))))
    }

    /// The convex hull of `points` (at least four, not all in one plane) in the entity's frame.
    pub fn hull(points: &[Vec3]) -> Result<Self, HullError> {
        ConvexHull::new(points).map(|hull| Self::of(Shape::Hull(Arc::new(hull))))
    }

    /// A heightfield in the entity's frame: `heights` row after row of `columns` along x, rows
    /// along z, `spacing` metres apart, centred on the entity's origin, facing its +y.
    pub fn heightfield(
        heights: &[f32],
        columns: usize,
        spacing: (f32, f32),
        sides: MeshSides,
    ) -> Result<Self, MeshError> {
        TriangleMesh::heightfield(heights, columns, spacing, sides).map(|mesh| Self::of(Shape::Mesh(Arc::new(mesh))))
    }

    /// With this friction coefficient.
    pub fn friction(mut self, friction: f32) -> Self {
        self.friction = friction;
        self
    }

    /// With this coefficient of restitution (0 to 1): points that meet it faster than
    /// [`wobble_engine::collision::BOUNCE_THRESHOLD`] bounce back at this fraction of their
    /// normal speed.
    pub fn restitution(mut self, restitution: f32) -> Self {
        self.restitution = restitution;
        self
    }

    /// With this name in the scene.
    pub fn named(mut self, name: &str) -> Self {
        self.name = Some(name.to_owned());
        self
    }

    /// In these collision layers only (by name; every layer by default).
    pub fn layers<S: Into<String>>(mut self, layers: impl IntoIterator<Item = S>) -> Self {
        self.layers = Some(layers.into_iter().map(Into::into).collect());
        self
    }

    /// Colliding only with the bodies in these layers (by name; every layer by default): a body
    /// and a collider meet when each is in a layer the other collides with.
    pub fn collides_with<S: Into<String>>(mut self, layers: impl IntoIterator<Item = S>) -> Self {
        self.collides_with = Some(layers.into_iter().map(Into::into).collect());
        self
    }

    fn of(shape: Shape) -> Self {
        Self {
            shape,
            friction: DEFAULT_FRICTION,
            restitution: 0.0,
            name: None,
            layers: None,
            collides_with: None,
        }
    }

    /// The collider as a scene file gives one, placed at `transform`.
    fn desc(&self, name: String, transform: &Transform) -> ShapedColliderDesc {
        let shape = match self.shape {
            Shape::Plane => ColliderShapeDesc::Plane {
                normal: Vec3::Y,
                offset: 0.0,
            },
            Shape::Sphere { radius } => ColliderShapeDesc::Sphere { radius },
            Shape::Capsule { half_length, radius } => ColliderShapeDesc::Capsule { half_length, radius },
            Shape::Cuboid { half_extents } => ColliderShapeDesc::Box { half_extents },
            Shape::Hull(ref hull) => ColliderShapeDesc::Hull {
                path: None,
                scale: 1.0,
                points: hull.vertices_and_triangles().0.to_vec(),
            },
            // A heightfield stays one, so that its cells find its triangles in their order.
            Shape::Mesh(ref mesh) => ColliderShapeDesc::of_mesh(mesh),
        };
        let q = transform.rotation;
        ShapedColliderDesc {
            name: Some(name),
            position: transform.translation,
            rotation: RotationDesc::Quaternion(q.x, q.y, q.z, q.w),
            friction: self.friction,
            restitution: self.restitution,
            layers: self.layers.clone(),
            collides_with: self.collides_with.clone(),
            ..ShapedColliderDesc::new(shape)
        }
    }
}

/// Which shaped collider of the running scene a [`ShapedCollider`] entity became.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimulatedCollider {
    /// The collider's index among the scene's shaped colliders.
    pub index: usize,
}

/// The entities adopted into the running scene, in scene order.
#[derive(Default)]
pub(super) struct Adopted {
    bodies: Vec<Entity>,
    colliders: Vec<Entity>,
}

/// `known` entities still present, then the new ones (by entity order).
fn in_scene_order(known: &[Entity], present: impl Iterator<Item = Entity>) -> Vec<Entity> {
    let present: Vec<Entity> = present.collect();
    let mut order: Vec<Entity> = known.iter().copied().filter(|e| present.contains(e)).collect();
    let mut fresh: Vec<Entity> = present.into_iter().filter(|e| !order.contains(e)).collect();
    fresh.sort();
    order.extend(fresh);
    order
}

/// A body or collider entity new since the last look.
type JustSpawned = Or<(Added<SoftBody>, Added<ShapedCollider>)>;

/// The body and collider entities, and which came or went since the last look.
#[derive(SystemParam)]
pub(super) struct SpawnedComponents<'w, 's> {
    bodies: Query<'w, 's, (Entity, &'static SoftBody)>,
    colliders: Query<'w, 's, (Entity, &'static ShapedCollider, &'static Transform)>,
    added: Query<'w, 's, (), JustSpawned>,
    removed_bodies: RemovedComponents<'w, 's, SoftBody>,
    removed_colliders: RemovedComponents<'w, 's, ShapedCollider>,
}

/// Rebuilds the scene when [`SoftBody`] or [`ShapedCollider`] entities come or go, or
/// [`WobbleWorld`] changes; bodies that were already running carry their state over.
pub(super) fn adopt_components(
    mut commands: Commands,
    settings: Res<WobbleWorld>,
    mut spawned: SpawnedComponents,
    simulation: Option<Res<WobbleSimulation>>,
    mut adopted: Local<Adopted>,
) {
    let gone = spawned.removed_bodies.read().count() + spawned.removed_colliders.read().count() > 0;
    let (bodies, colliders) = (&spawned.bodies, &spawned.colliders);
    let settings_changed = settings.is_changed() && !bodies.is_empty();
    if spawned.added.is_empty() && !gone && !settings_changed {
        return;
    }
    let body_order = in_scene_order(&adopted.bodies, bodies.iter().map(|(e, _)| e));
    let collider_order = in_scene_order(&adopted.colliders, colliders.iter().map(|(e, ..)| e));
    let mut file = SceneFile::empty();
    file.name = Some("soft bodies".into());
    file.gravity = settings.gravity;
    file.drag = settings.drag;
    file.frame_time = settings.frame_time;
    file.substeps = i64::from(settings.substeps);
    file.colliders = settings.colliders.clone();
    file.bodies = body_order
        .iter()
        .filter_map(|&e| bodies.get(e).ok())
        .map(|(_, b)| b.0.clone())
        .collect();
    file.shaped_colliders = settings.shaped_colliders.clone();
    let first_entity_collider = file.shaped_colliders.len();
    for (k, &entity) in collider_order.iter().enumerate() {
        if let Ok((_, collider, transform)) = colliders.get(entity) {
            let name = collider
                .name
                .clone()
                .unwrap_or_else(|| format!("entity collider {k} ({entity})"));
            file.shaped_colliders.push(collider.desc(name, transform));
        }
    }
    let origin = SceneOrigin::File("soft-bodies.ron".into());
    let mut model = match build_scene_file(&file, &origin) {
        Ok(loaded) => {
            for warning in &loaded.warnings {
                warn!("{warning}");
            }
            loaded.model
        }
        Err(e) => {
            error!("the soft bodies cannot be simulated: {e}");
            return;
        }
    };
    if let Some(simulation) = simulation.filter(|_| !adopted.bodies.is_empty()) {
        carry_running_bodies(&mut model, &simulation, &adopted.bodies, &body_order);
    }
    for (index, &entity) in body_order.iter().enumerate() {
        commands.entity(entity).insert(SimulatedBody { index });
    }
    for (k, &entity) in collider_order.iter().enumerate() {
        let index = first_entity_collider + k;
        commands.entity(entity).insert(SimulatedCollider { index });
    }
    *adopted = Adopted {
        bodies: body_order,
        colliders: collider_order,
    };
    commands.insert_resource(WobbleScene {
        model,
        arch: settings.arch,
    });
}

/// Starts `model` where the running simulation's bodies are (those of `adopted` still in
/// `order`), new bodies from their initial state.
fn carry_running_bodies(model: &mut SceneModel, simulation: &WobbleSimulation, adopted: &[Entity], order: &[Entity]) {
    let running = simulation.state();
    let mut state = SceneState {
        frame: running.frame,
        time: running.time,
        bodies: Vec::new(),
    };
    for (i, entity) in order.iter().enumerate() {
        let carried = adopted
            .iter()
            .position(|e| e == entity)
            .and_then(|j| running.bodies.get(j));
        state.bodies.push(carried.cloned().unwrap_or_else(|| {
            let body = &model.bodies[i];
            BodyState {
                name: body.name.clone(),
                positions: body.positions.iter().map(|p| p.to_array()).collect(),
                velocities: body.velocities.iter().map(|v| v.to_array()).collect(),
            }
        }));
    }
    if let Err(e) = model.resume_from(&state) {
        warn!("the running bodies start over: {e}");
    }
}

/// Drives each adopted collider whose entity moved or turned to the entity's transform over the
/// next scene frame (run in the fixed schedule before the frame is stepped).
pub(super) fn drive_colliders(
    mut simulation: ResMut<WobbleSimulation>,
    colliders: Query<(&SimulatedCollider, &Transform), Changed<Transform>>,
) {
    for (collider, transform) in &colliders {
        let target = Pose::new(transform.translation, transform.rotation);
        if let Err(e) = simulation.drive_shaped_collider(collider.index, target) {
            warn!("the collider of an entity cannot follow it: {e}");
        }
    }
}
