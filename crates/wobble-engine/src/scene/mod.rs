//! Scenes: the RON file format, its validation, the built-in scenes, and loading them into a
//! [`SceneModel`].

mod build;
mod colliders;
mod error;
pub mod format;
mod layers;
pub mod shapes;

use std::path::{Path, PathBuf};

use glam::Vec3;

pub use build::{MAX_K, MAX_SCENE_POINTS, MAX_SCENE_SPRINGS, MIN_STEP, SceneWarning, build_scene, max_stable_step};
pub use error::{Problem, SceneError};
pub use format::SceneFile;
pub use layers::MAX_LAYERS;

use crate::model::SceneModel;

/// A scene shipped inside the engine.
#[derive(Clone, Copy, Debug)]
pub struct BuiltinScene {
    /// Name, as given on the command line.
    pub name: &'static str,
    /// What it shows.
    pub summary: &'static str,
    /// The RON text.
    pub text: &'static str,
}

macro_rules! builtin {
    ($name:literal, $summary:literal) => {
        BuiltinScene {
            name: $name,
            summary: $summary,
            text: include_str!(concat!("../../../../scenes/", $name, ".ron")),
        }
    };
}

/// Every built-in scene, the default first.
pub const BUILTIN_SCENES: &[BuiltinScene] = &[
    builtin!(
        "stairs",
        "a fixed-neighbour body squashing down a flight of stairs (dissertation Figure 9-3)"
    ),
    builtin!("cloth", "a sheet pinned at two corners draping over a box"),
    builtin!("large_body", "a big lattice cube dropped on the ground"),
    builtin!(
        "lattice",
        "the standard speed workload: a 26-neighbour lattice cube dropped on frictionless ground"
    ),
    builtin!(
        "nearest_update",
        "a body whose nearest-neighbour springs are rebuilt every frame (Figure 9-2)"
    ),
    builtin!("pusher", "a moving plate pushing a body along the ground"),
    builtin!("two_bodies", "two soft bodies colliding"),
    builtin!(
        "layers",
        "collision layers: a body that ignores a shelf, two that pass through each other"
    ),
    builtin!(
        "viscosity",
        "a row of bodies from stiff jelly to a loose closest-points blob"
    ),
    builtin!(
        "mesh",
        "a body built from a small OBJ mesh: springs along its triangle edges, plus bending springs"
    ),
    builtin!("drape", "a cloth dropped over a ball and a capsule"),
    builtin!(
        "turntable",
        "a jelly on a turntable that speeds up, flung off when friction gives way"
    ),
    builtin!(
        "carousel",
        "a banner hung from a turning arm by its attached top edge, swung out as the arm speeds up"
    ),
    builtin!(
        "ramp",
        "a jelly sliding down a tilted board into a bowl made of triangles"
    ),
    builtin!(
        "terrain",
        "three bodies dropped on rolling ground, a heightfield, one of them onto a convex rock"
    ),
    builtin!(
        "flag",
        "a flag hung from a swinging pole, held out and flapping in a gusting wind"
    ),
];

/// Assets that built-in scenes refer to, by the path they use.
const BUILTIN_ASSETS: &[(&str, &str)] = &[
    ("meshes/blob.obj", include_str!("../../../../scenes/meshes/blob.obj")),
    ("meshes/bowl.obj", include_str!("../../../../scenes/meshes/bowl.obj")),
];

/// The name of the scene run when none is given.
pub const DEFAULT_SCENE: &str = "stairs";

/// Where a scene's text came from, which decides how relative asset paths resolve.
#[derive(Clone, Debug)]
pub enum SceneOrigin {
    /// A built-in scene.
    Builtin(&'static BuiltinScene),
    /// A file on disk.
    File(PathBuf),
}

impl SceneOrigin {
    /// Resolves a command-line argument: an existing file first, then a built-in scene name.
    pub fn resolve(arg: &str) -> Result<Self, SceneError> {
        let path = Path::new(arg);
        if path.exists() {
            return Ok(SceneOrigin::File(path.to_path_buf()));
        }
        if let Some(b) = BUILTIN_SCENES.iter().find(|b| b.name == arg) {
            return Ok(SceneOrigin::Builtin(b));
        }
        Err(SceneError::NotFound {
            name: arg.to_string(),
            builtins: BUILTIN_SCENES.iter().map(|b| b.name).collect::<Vec<_>>().join(", "),
        })
    }

    /// The built-in scene of this name.
    pub fn builtin(name: &str) -> Option<Self> {
        BUILTIN_SCENES.iter().find(|b| b.name == name).map(SceneOrigin::Builtin)
    }

    /// How errors name this scene.
    pub fn path(&self) -> PathBuf {
        match self {
            SceneOrigin::Builtin(b) => PathBuf::from(format!("scenes/{}.ron", b.name)),
            SceneOrigin::File(p) => p.clone(),
        }
    }

    fn default_name(&self) -> String {
        match self {
            SceneOrigin::Builtin(b) => b.name.to_string(),
            SceneOrigin::File(p) => p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scene".into()),
        }
    }

    fn read_text(&self) -> Result<String, SceneError> {
        match self {
            SceneOrigin::Builtin(b) => Ok(b.text.to_string()),
            SceneOrigin::File(p) => std::fs::read_to_string(p).map_err(|source| SceneError::Read {
                path: p.clone(),
                source,
            }),
        }
    }

    /// Reads a file the scene refers to, relative to the scene file's folder.
    pub fn read_asset(&self, relative: &str) -> Result<String, String> {
        match self {
            SceneOrigin::Builtin(_) => BUILTIN_ASSETS
                .iter()
                .find(|(name, _)| *name == relative)
                .map(|(_, text)| text.to_string())
                .ok_or_else(|| "no such built-in asset".to_string()),
            SceneOrigin::File(p) => {
                let full = p.parent().unwrap_or(Path::new(".")).join(relative);
                std::fs::read_to_string(&full).map_err(|e| format!("{} ({})", e, full.display()))
            }
        }
    }
}

/// A scene ready to simulate, with the warnings found while building it.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The model.
    pub model: SceneModel,
    /// Things that will run but probably not as intended.
    pub warnings: Vec<SceneWarning>,
}

/// Parses scene text (RON) as if it came from `origin`, into the file's description without
/// building it.
pub fn parse_scene_file(text: &str, origin: &SceneOrigin) -> Result<SceneFile, SceneError> {
    let options = ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    options.from_str(text).map_err(|e| SceneError::Parse {
        path: origin.path(),
        line: e.position.line,
        column: e.position.col,
        message: e.code.to_string(),
    })
}

/// Builds and validates a scene description (for example one edited live in a viewer).
pub fn build_scene_file(file: &SceneFile, origin: &SceneOrigin) -> Result<LoadedScene, SceneError> {
    let (model, warnings) = build_scene(file, origin).map_err(|problems| SceneError::Invalid {
        path: origin.path(),
        problems,
    })?;
    Ok(LoadedScene { model, warnings })
}

/// Parses scene text (RON) as if it came from `origin`.
pub fn parse_scene(text: &str, origin: &SceneOrigin) -> Result<LoadedScene, SceneError> {
    build_scene_file(&parse_scene_file(text, origin)?, origin)
}

/// Reads a scene's description without building it.
pub fn read_scene_file(origin: &SceneOrigin) -> Result<SceneFile, SceneError> {
    parse_scene_file(&origin.read_text()?, origin)
}

/// Loads and validates a scene.
pub fn load_scene(origin: &SceneOrigin) -> Result<LoadedScene, SceneError> {
    parse_scene(&origin.read_text()?, origin)
}

/// The standard speed workload (the built-in `lattice` scene) with `n` points along each side:
/// the cube keeps its spacing and its lowest layer at y = 0.5 m. `None` for `n == 0`.
pub fn lattice_workload(n: u32) -> Option<SceneFile> {
    let origin = SceneOrigin::builtin("lattice")?;
    let mut file = read_scene_file(&origin).ok()?;
    let body = file.bodies.first_mut()?;
    let format::ShapeDesc::Lattice { counts, spacing } = &mut body.shape else {
        return None;
    };
    if n == 0 {
        return None;
    }
    *counts = (n, n, n);
    body.position.y = LATTICE_WORKLOAD_FLOOR + 0.5 * *spacing * (n - 1) as f32;
    file.name = Some(format!("lattice-{n}"));
    Some(file)
}

/// Height of the standard workload's lowest layer, metres.
pub const LATTICE_WORKLOAD_FLOOR: f32 = 0.5;

/// Points in each body of the collision workload (25 x 20 x 25).
pub const COLLISION_WORKLOAD_BODY: (u32, u32, u32) = (25, 20, 25);

/// The collision workload of docs/results.md ("Collisions"): soft lattice bodies of
/// [`COLLISION_WORKLOAD_BODY`] points (0.05 m apart, the standard workload's springs and mass,
/// point boxes 0.02 m in half size, friction 0.5) in stacks of two, dropped onto a field of
/// `boxes` static pillars (0.2 m square, 0.1-0.4 m tall, 0.4 m apart) on the ground, so that
/// every body meets pillars and the bodies above and beside it. `points` is rounded to whole
/// bodies (at least one). `None` only if the built-in `lattice` scene it starts from is missing.
pub fn collision_workload(points: u32, boxes: u32) -> Option<SceneFile> {
    let mut file = lattice_workload(2)?;
    let template = file.bodies.pop()?;
    let (nx, ny, nz) = COLLISION_WORKLOAD_BODY;
    let spacing = 0.05;
    let body_points = nx * ny * nz;
    let bodies = (points as f64 / body_points as f64).round().max(1.0) as u32;
    for (i, site, h) in pillar_sites(boxes) {
        file.colliders.push(format::ColliderDesc {
            name: Some(format!("pillar{i}")),
            friction: 0.5,
            ..format::ColliderDesc::new(Vec3::new(site.x, h, site.y), Vec3::new(0.1, h, 0.1))
        });
    }
    // Stacks of two on a square layout 1.5 m apart, centred on the field.
    let stacks = bodies.div_ceil(2);
    let columns = (stacks as f64).sqrt().ceil() as u32;
    let size = Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32) * spacing;
    let (bottom, gap) = (0.45, 0.05);
    for b in 0..bodies {
        let (stack, level) = (b / 2, b % 2);
        let offset = |k: u32| (k as f32 - 0.5 * (columns - 1) as f32) * 1.5;
        let mut body = template.clone();
        body.name = Some(format!("body{b}"));
        body.shape = format::ShapeDesc::Lattice {
            counts: (nx, ny, nz),
            spacing,
        };
        body.position = Vec3::new(
            offset(stack % columns),
            bottom + 0.5 * size.y + level as f32 * (size.y + gap),
            offset(stack / columns),
        );
        body.radius = Some(0.02);
        body.friction = 0.5;
        body.collide_with_bodies = true;
        file.bodies.push(body);
    }
    file.name = Some(format!("collisions-{bodies}x{body_points}-{boxes}"));
    Some(file)
}

/// How the mesh workload gives its ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshGround {
    /// As a heightfield, whose cells find the triangles near a point.
    Heightfield,
    /// As the same triangles in a plain triangle mesh, whose tree finds them (as for any mesh
    /// read from a file).
    Triangles,
}

/// The collision workload's bodies dropped onto rolling ground of about `triangles` triangles
/// instead of pillars: a heightfield 6 m square, wide enough for the scaling curve's 16 bodies
/// (waves 3 cm high, so every point of a bottom layer rests on a different slope), met as a
/// two-sided surface 2 mm thick, given as `ground` says.
pub fn collision_workload_on_mesh(points: u32, triangles: u32, ground: MeshGround) -> Option<SceneFile> {
    use format::{ColliderShapeDesc, MeshSidesDesc, ShapedColliderDesc};

    let mut file = collision_workload(points, 0)?;
    file.colliders.clear();
    // Two triangles a cell, `cells` cells a side.
    let cells = ((triangles as f64 / 2.0).sqrt().round() as u32).max(1);
    let columns = cells + 1;
    let spacing = MESH_WORKLOAD_SIDE / cells as f32;
    let heights = (0..columns * columns)
        .map(|i| {
            let (x, z) = ((i % columns) as f32 * spacing, (i / columns) as f32 * spacing);
            0.015 * ((7.0 * x).sin() + (5.0 * z + 1.0).cos())
        })
        .collect();
    let thickness = 0.002;
    let shape = match ground {
        MeshGround::Heightfield => ColliderShapeDesc::Heightfield {
            heights,
            columns,
            spacing: (spacing, spacing),
            sides: MeshSidesDesc::Both { thickness },
        },
        MeshGround::Triangles => {
            let both = crate::collision::MeshSides::Both { thickness };
            // (Finite heights on a positive spacing: it is always built.)
            let field =
                crate::collision::TriangleMesh::heightfield(&heights, columns as usize, (spacing, spacing), both)
                    .ok()?;
            ColliderShapeDesc::triangles_of(&field)
        }
    };
    let mut ground = ShapedColliderDesc::new(shape);
    ground.name = Some("ground".into());
    ground.friction = 0.0;
    file.shaped_colliders.push(ground);
    file.name = file.name.map(|name| format!("{name}-{}-triangles", 2 * cells * cells));
    Some(file)
}

/// The side of the mesh workload's ground, metres.
const MESH_WORKLOAD_SIDE: f32 = 6.0;

/// `count` places 0.4 m apart on a square centred on the origin, `(index, (x, z), height)`, each
/// with a height of 0.05-0.2 m from a fixed hash of its index: the same field on every run.
fn pillar_sites(count: u32) -> impl Iterator<Item = (u32, glam::Vec2, f32)> {
    let side = (count as f64).sqrt().ceil().max(1.0) as u32;
    let pitch = 0.4;
    let field = side as f32 * pitch;
    (0..count).map(move |i| {
        let (x, z) = ((i % side) as f32 * pitch, (i / side) as f32 * pitch);
        let height = 0.05 + 0.15 * hash_thousandths(i) as f32 / 1000.0;
        (i, glam::Vec2::new(x - 0.5 * field, z - 0.5 * field), height)
    })
}

/// A whole number in `0..1000` from a fixed hash of `i`.
fn hash_thousandths(i: u32) -> u32 {
    (i.wrapping_mul(2_654_435_761) >> 16) % 1000
}

/// The collision workload ([`collision_workload`]) among shaped colliders instead of boxes: a
/// ground plane (frictionless, as the workload's ground box) and `shapes` pillars on the same sites, by turns a box turned about an axis of
/// its own (any orientation), a ball and a capsule lying at an angle of its own.
pub fn collision_workload_with_shapes(points: u32, shapes: u32) -> Option<SceneFile> {
    use format::{ColliderShapeDesc, RotationDesc, ShapedColliderDesc};

    let mut file = collision_workload(points, 0)?;
    file.colliders.clear();
    let mut ground = ShapedColliderDesc::new(ColliderShapeDesc::Plane {
        normal: Vec3::Y,
        offset: 0.0,
    });
    ground.name = Some("ground".into());
    ground.friction = 0.0;
    file.shaped_colliders.push(ground);
    for (i, site, h) in pillar_sites(shapes) {
        let fraction = |k: u32| hash_thousandths(i.wrapping_add(k)) as f32 / 1000.0;
        let (u, w) = (fraction(7), fraction(13));
        let (shape, height, rotation) = match i % 3 {
            0 => (
                ColliderShapeDesc::Box {
                    half_extents: Vec3::new(0.1, h, 0.1),
                },
                h,
                RotationDesc::AxisAngle {
                    axis: Vec3::new(u - 0.5, 1.0, w - 0.5),
                    degrees: 90.0 * u,
                },
            ),
            1 => {
                let radius = 0.1 + 0.05 * u;
                (ColliderShapeDesc::Sphere { radius }, 0.8 * radius, RotationDesc::None)
            }
            _ => (
                ColliderShapeDesc::Capsule {
                    half_length: 0.12,
                    radius: 0.06,
                },
                0.06,
                RotationDesc::AxisAngle {
                    axis: Vec3::new(w - 0.5, 0.0, 1.0),
                    degrees: 90.0,
                },
            ),
        };
        file.shaped_colliders.push(ShapedColliderDesc {
            name: Some(format!("pillar{i}")),
            position: Vec3::new(site.x, height, site.y),
            rotation,
            ..ShapedColliderDesc::new(shape)
        });
    }
    file.name = file.name.map(|name| format!("{name}-{shapes}-shapes"));
    Some(file)
}
