//! The scene file format (RON), as it is written on disk. `docs/scenes.md` documents every field.

use glam::Vec3;
use serde::{Deserialize, Serialize};

fn default_gravity() -> Vec3 {
    Vec3::new(0.0, -9.81, 0.0)
}
fn default_frame_time() -> f32 {
    1.0 / 60.0
}
fn default_substeps() -> i64 {
    10
}
fn default_mass() -> f32 {
    0.01
}
fn default_stiffness() -> f32 {
    100.0
}
fn default_damping() -> f32 {
    0.1
}
/// A collider's friction coefficient where the scene gives none.
pub const DEFAULT_FRICTION: f32 = 0.5;

fn default_friction() -> f32 {
    DEFAULT_FRICTION
}
fn default_true() -> bool {
    true
}
fn default_scale() -> f32 {
    1.0
}

/// A scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Scene")]
pub struct SceneFile {
    /// Scene name; defaults to the file name.
    #[serde(default)]
    pub name: Option<String>,
    /// Gravitational acceleration, m/s².
    #[serde(default = "default_gravity")]
    pub gravity: Vec3,
    /// Linear drag rate, 1/s.
    #[serde(default)]
    pub drag: f32,
    /// Simulated time of one frame, seconds.
    #[serde(default = "default_frame_time")]
    pub frame_time: f32,
    /// Integration steps per frame.
    #[serde(default = "default_substeps")]
    pub substeps: i64,
    /// Soft bodies.
    #[serde(default)]
    pub bodies: Vec<BodyDesc>,
    /// Scene boxes.
    #[serde(default)]
    pub colliders: Vec<ColliderDesc>,
    /// Colliders of other shapes, which may turn.
    #[serde(default)]
    pub shaped_colliders: Vec<ShapedColliderDesc>,
    /// The air: without it, no aerodynamic force acts.
    #[serde(default)]
    pub wind: Option<WindDesc>,
}

/// A uniform flow of air, steady or gusting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Wind")]
pub struct WindDesc {
    /// Mean velocity of the air, m/s.
    #[serde(default)]
    pub velocity: Vec3,
    /// How far gusts swell and slacken the speed, a fraction of the mean (0 to 1).
    #[serde(default)]
    pub gust: f32,
    /// How far gusts swing the direction either way about the vertical, degrees.
    #[serde(default)]
    pub sway: f32,
    /// Period of the gusts, seconds.
    #[serde(default = "default_gust_period")]
    pub period: f32,
    /// Density of the air, kg/m³.
    #[serde(default = "default_air_density")]
    pub density: f32,
}

fn default_gust_period() -> f32 {
    2.0
}
fn default_air_density() -> f32 {
    crate::forces::AIR_DENSITY
}

/// How a body's triangles catch the air (flat-plate coefficients).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Air")]
pub struct AirDesc {
    /// Drag coefficient.
    #[serde(default = "default_air_drag")]
    pub drag: f32,
    /// Lift coefficient.
    #[serde(default = "default_air_lift")]
    pub lift: f32,
}

fn default_air_drag() -> f32 {
    crate::forces::AirCoefficients::default().drag
}
fn default_air_lift() -> f32 {
    crate::forces::AirCoefficients::default().lift
}

impl Default for AirDesc {
    fn default() -> Self {
        Self {
            drag: default_air_drag(),
            lift: default_air_lift(),
        }
    }
}

/// How attached points hold to their collider.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum AttachmentDesc {
    /// Fixed in its frame: they move and turn with it exactly.
    #[default]
    Rigid,
    /// Pulled to their place in its frame by a spring of zero rest length (N/m) with damping
    /// (N·s/m) on their own velocity, as the grab's: a hook that can stretch.
    Spring { stiffness: f32, damping: f32 },
}

/// One soft body in a scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Body")]
pub struct BodyDesc {
    /// Name; defaults to `body<index>`.
    #[serde(default)]
    pub name: Option<String>,
    /// What the points are.
    pub shape: ShapeDesc,
    /// Where the shape's centre goes, metres.
    #[serde(default)]
    pub position: Vec3,
    /// How the shape is turned (about its own origin) before it is placed at `position`.
    #[serde(default)]
    pub rotation: RotationDesc,
    /// Initial velocity of every point, m/s.
    #[serde(default)]
    pub velocity: Vec3,
    /// Mass of each point, kg.
    #[serde(default = "default_mass")]
    pub mass: f32,
    /// Collision half extent of each point's box, metres.
    #[serde(default)]
    pub radius: Option<f32>,
    /// Spring stiffness, N/m.
    #[serde(default = "default_stiffness")]
    pub stiffness: f32,
    /// Spring damping on the relative velocity along the spring, N·s/m.
    #[serde(default = "default_damping")]
    pub damping: f32,
    /// How springs are built.
    #[serde(default)]
    pub springs: Option<SpringsDesc>,
    /// Where rest lengths come from.
    #[serde(default)]
    pub rest_length: RestLengthDesc,
    /// Surface friction coefficient (0 = ice).
    #[serde(default = "default_friction")]
    pub friction: f32,
    /// Indices of points fixed in space.
    #[serde(default)]
    pub pinned: Vec<u32>,
    /// Pins every point inside this box as well.
    #[serde(default)]
    pub pinned_region: Option<RegionDesc>,
    /// Moves and turns the pinned points with the collider (a box or a shaped collider) of this
    /// name, as if fixed to it, instead of holding them in space.
    #[serde(default)]
    pub attached_to: Option<String>,
    /// How the attached points hold to that collider.
    #[serde(default)]
    pub attachment: AttachmentDesc,
    /// Whether the body's points collide with other bodies' points.
    #[serde(default = "default_true")]
    pub collide_with_bodies: bool,
    /// How its triangles catch the scene's wind.
    #[serde(default)]
    pub air: AirDesc,
    /// The collision layers it is in, by name (at most 32 names in a scene); every layer where
    /// absent.
    #[serde(default)]
    pub layers: Option<Vec<String>>,
    /// The layers whose bodies and colliders it collides with, by name; every layer where absent.
    /// Two objects meet when each is in a layer the other collides with.
    #[serde(default)]
    pub collides_with: Option<Vec<String>>,
}

impl BodyDesc {
    /// A body of this shape with every other field at its scene-file default.
    pub fn new(shape: ShapeDesc) -> Self {
        Self {
            name: None,
            shape,
            position: Vec3::ZERO,
            rotation: RotationDesc::None,
            velocity: Vec3::ZERO,
            mass: default_mass(),
            radius: None,
            stiffness: default_stiffness(),
            damping: default_damping(),
            springs: None,
            rest_length: RestLengthDesc::default(),
            friction: default_friction(),
            pinned: Vec::new(),
            pinned_region: None,
            attached_to: None,
            attachment: AttachmentDesc::default(),
            collide_with_bodies: default_true(),
            air: AirDesc::default(),
            layers: None,
            collides_with: None,
        }
    }
}

impl ColliderDesc {
    /// A static box centred at `center` with these half extents, default friction.
    pub fn new(center: Vec3, half_extents: Vec3) -> Self {
        Self {
            name: None,
            center,
            half_extents,
            friction: default_friction(),
            motion: MotionDesc::Static,
            layers: None,
            collides_with: None,
        }
    }
}

impl SceneFile {
    /// A scene with no bodies and no colliders, every setting at its scene-file default.
    pub fn empty() -> Self {
        Self {
            name: None,
            gravity: default_gravity(),
            drag: 0.0,
            frame_time: default_frame_time(),
            substeps: default_substeps(),
            bodies: Vec::new(),
            colliders: Vec::new(),
            shaped_colliders: Vec::new(),
            wind: None,
        }
    }
}

/// An axis-aligned region, in world coordinates (after `position` is applied).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Region")]
pub struct RegionDesc {
    /// Lowest corner, metres.
    pub min: Vec3,
    /// Highest corner, metres.
    pub max: Vec3,
}

/// What a body's points are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ShapeDesc {
    /// A filled box lattice of `counts` points along x, y, z, `spacing` metres apart.
    Lattice { counts: (u32, u32, u32), spacing: f32 },
    /// The points of a cubic lattice of `spacing` that lie inside a ball of `radius`.
    Sphere { radius: f32, spacing: f32 },
    /// A horizontal sheet of `counts` points along x and z, `spacing` apart, triangulated.
    Cloth { counts: (u32, u32), spacing: f32 },
    /// The vertices and triangles of an OBJ file (path relative to the scene file), scaled.
    Mesh {
        path: String,
        #[serde(default = "default_scale")]
        scale: f32,
    },
    /// Explicit points, relative to `position`.
    Points(Vec<Vec3>),
}

/// How a body's springs are built.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SpringsDesc {
    /// One spring per triangle edge (mesh and cloth shapes).
    MeshEdges,
    /// Triangle edges plus a bending spring across every shared edge (mesh and cloth shapes).
    MeshBending,
    /// Every pair within `radius`, rebuilt every frame, weakened by spring count.
    ClosestPoints { radius: f32 },
    /// Each point's `k` nearest, rebuilt every frame.
    NearestNeighbours { k: i64 },
    /// Every pair within `radius` at creation, kept.
    FixedRadius { radius: f32 },
    /// Each point's `k` nearest at creation, kept.
    FixedNearest { k: i64 },
    /// These pairs of point indices.
    Explicit(Vec<(u32, u32)>),
}

/// Where rest lengths come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum RestLengthDesc {
    /// The distance when the spring is made.
    #[default]
    Initial,
    /// One constant for every spring, metres.
    Constant(f32),
}

/// A scene box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Collider")]
pub struct ColliderDesc {
    /// Name; defaults to `collider<index>`.
    #[serde(default)]
    pub name: Option<String>,
    /// Centre at time zero, metres.
    pub center: Vec3,
    /// Half the size along each axis, metres.
    pub half_extents: Vec3,
    /// Surface friction coefficient.
    #[serde(default = "default_friction")]
    pub friction: f32,
    /// How it moves.
    #[serde(default)]
    pub motion: MotionDesc,
    /// The collision layers it is in, by name (at most 32 names in a scene); every layer where
    /// absent.
    #[serde(default)]
    pub layers: Option<Vec<String>>,
    /// The layers whose bodies and colliders it collides with, by name; every layer where absent.
    /// Two objects meet when each is in a layer the other collides with.
    #[serde(default)]
    pub collides_with: Option<Vec<String>>,
}

/// How a scene box moves.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum MotionDesc {
    /// It does not.
    #[default]
    Static,
    /// At `velocity` m/s from `start` to `stop` seconds.
    Linear {
        velocity: Vec3,
        #[serde(default)]
        start: f32,
        #[serde(default)]
        stop: Option<f32>,
    },
    /// Through `(time, offset)` waypoints.
    Waypoints {
        points: Vec<(f32, Vec3)>,
        #[serde(default)]
        repeat: bool,
    },
    /// `amplitude · sin(2π t / period)` about the centre.
    Oscillate { amplitude: Vec3, period: f32 },
}

/// A collider of any shape, placed, turned, moving and turning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "ShapedCollider")]
pub struct ShapedColliderDesc {
    /// Name; defaults to `shape<index>`.
    #[serde(default)]
    pub name: Option<String>,
    /// The shape, in the collider's own frame.
    pub shape: ColliderShapeDesc,
    /// Where the collider's frame is at time zero, metres.
    #[serde(default)]
    pub position: Vec3,
    /// How the frame is turned at time zero.
    #[serde(default)]
    pub rotation: RotationDesc,
    /// How the frame turns about its origin.
    #[serde(default)]
    pub turning: TurningDesc,
    /// Surface friction coefficient.
    #[serde(default = "default_friction")]
    pub friction: f32,
    /// Coefficient of restitution, 0 (no bounce) to 1.
    #[serde(default)]
    pub restitution: f32,
    /// How the frame's origin moves.
    #[serde(default)]
    pub motion: MotionDesc,
    /// The collision layers it is in, by name (at most 32 names in a scene); every layer where
    /// absent.
    #[serde(default)]
    pub layers: Option<Vec<String>>,
    /// The layers whose bodies and colliders it collides with, by name; every layer where absent.
    /// Two objects meet when each is in a layer the other collides with.
    #[serde(default)]
    pub collides_with: Option<Vec<String>>,
}

impl ShapedColliderDesc {
    /// A static collider of `shape` at the origin, not turned, default friction.
    pub fn new(shape: ColliderShapeDesc) -> Self {
        Self {
            name: None,
            shape,
            position: Vec3::ZERO,
            rotation: RotationDesc::None,
            turning: TurningDesc::None,
            friction: default_friction(),
            restitution: 0.0,
            motion: MotionDesc::Static,
            layers: None,
            collides_with: None,
        }
    }
}

/// A shaped collider's shape, in the collider's frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ColliderShapeDesc {
    /// The half-space below the plane of unit `normal` at `offset` metres from the frame's origin
    /// along it (`normal · p = offset`); solid on the side away from the normal.
    Plane { normal: Vec3, offset: f32 },
    /// A ball of `radius` about the frame's origin.
    Sphere { radius: f32 },
    /// The points within `radius` of the segment from `-half_length` to `half_length` along the
    /// frame's y axis.
    Capsule { half_length: f32, radius: f32 },
    /// A box of `half_extents` along the frame's axes.
    Box { half_extents: Vec3 },
    /// A triangle mesh in the frame's coordinates: read from an OBJ file at `path` (relative to
    /// the scene file; its vertices as written, times `scale`), or given as `vertices` and
    /// `triangles` (corner indices, counter-clockwise seen from the front).
    Mesh {
        #[serde(default)]
        path: Option<String>,
        #[serde(default = "default_scale")]
        scale: f32,
        #[serde(default)]
        vertices: Vec<Vec3>,
        #[serde(default)]
        triangles: Vec<(u32, u32, u32)>,
        #[serde(default)]
        sides: MeshSidesDesc,
    },
    /// The convex hull of `points` (in the frame's coordinates), or of the vertices of the OBJ
    /// file at `path` (relative to the scene file), either times `scale`.
    Hull {
        #[serde(default)]
        path: Option<String>,
        #[serde(default = "default_scale")]
        scale: f32,
        #[serde(default)]
        points: Vec<Vec3>,
    },
    /// A grid of `heights` (metres; row after row of `columns` along x, the rows along z),
    /// `spacing` metres apart along x and z, centred on the frame's origin; its surface faces +y.
    Heightfield {
        heights: Vec<f32>,
        columns: u32,
        spacing: (f32, f32),
        #[serde(default)]
        sides: MeshSidesDesc,
    },
}

/// Which sides of a mesh's triangles meet points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum MeshSidesDesc {
    /// Both sides, each triangle a slab `thickness` metres thick.
    Both { thickness: f32 },
    /// Only the front (the side counter-clockwise corners are seen from).
    Front,
}

impl Default for MeshSidesDesc {
    fn default() -> Self {
        MeshSidesDesc::Both { thickness: 0.0 }
    }
}

impl From<crate::collision::MeshSides> for MeshSidesDesc {
    fn from(sides: crate::collision::MeshSides) -> Self {
        match sides {
            crate::collision::MeshSides::Both { thickness } => MeshSidesDesc::Both { thickness },
            crate::collision::MeshSides::Front => MeshSidesDesc::Front,
        }
    }
}

impl ColliderShapeDesc {
    /// `mesh` as a scene file gives it: a heightfield as one, any other mesh as its triangles
    /// inline.
    pub fn of_mesh(mesh: &crate::collision::TriangleMesh) -> Self {
        match mesh.as_heightfield() {
            Some((heights, columns, spacing)) => ColliderShapeDesc::Heightfield {
                heights: heights.to_vec(),
                columns: columns as u32,
                spacing,
                sides: mesh.sides().into(),
            },
            None => Self::triangles_of(mesh),
        }
    }

    /// `mesh`'s triangles inline (a heightfield's too), in the order given.
    pub fn triangles_of(mesh: &crate::collision::TriangleMesh) -> Self {
        let (vertices, triangles) = mesh.vertices_and_triangles();
        ColliderShapeDesc::Mesh {
            path: None,
            scale: 1.0,
            vertices,
            triangles: triangles.into_iter().map(|[a, b, c]| (a, b, c)).collect(),
            sides: mesh.sides().into(),
        }
    }
}

/// An orientation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum RotationDesc {
    /// Not turned.
    #[default]
    None,
    /// Turned by `degrees` about `axis` (any non-zero length), right-handed.
    AxisAngle { axis: Vec3, degrees: f32 },
    /// The unit quaternion `(x, y, z, w)`.
    Quaternion(f32, f32, f32, f32),
}

/// How a shaped collider's frame turns about its origin, after its `rotation` at time zero.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum TurningDesc {
    /// It does not.
    #[default]
    None,
    /// At `angular_velocity` rad/s (world axes) from `start` seconds, reached from rest over
    /// `ramp` seconds.
    Spin {
        angular_velocity: Vec3,
        #[serde(default)]
        start: f32,
        #[serde(default)]
        ramp: f32,
    },
    /// Through `(time, rotation)` waypoints, by slerp.
    Waypoints {
        points: Vec<(f32, RotationDesc)>,
        #[serde(default)]
        repeat: bool,
    },
    /// `degrees · sin(2π t / period)` about `axis` (world axes).
    Swing { axis: Vec3, degrees: f32, period: f32 },
}
