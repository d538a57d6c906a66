//! What every view of a scene shares, the GPU renderer's, the CPU renderer's and the viewer's:
//! where the camera starts, the lights, the colours, the background. Each value is defined once
//! here, so both renderers draw the same scene.

use bevy::prelude::*;
use wobble_engine::collision::{Pose, Shape, Triangle};
use wobble_engine::model::{BodyModel, SceneModel};

/// The background colour, sRGB.
pub(crate) const BACKGROUND_SRGB: [f32; 3] = [0.93, 0.94, 0.96];

/// The background colour.
pub(crate) const BACKGROUND: ClearColor =
    ClearColor(Color::srgb(BACKGROUND_SRGB[0], BACKGROUND_SRGB[1], BACKGROUND_SRGB[2]));

/// Brightness of the soft light from everywhere, so shadowed sides are not black (Bevy's
/// `GlobalAmbientLight::brightness`, white).
pub(crate) const AMBIENT_BRIGHTNESS: f32 = 300.0;

/// A directional light: it shines from `from` towards the origin with `illuminance` lux, white.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sunlight {
    pub from: Vec3,
    pub illuminance: f32,
}

/// A key light from above and in front, and a weaker fill light from the other side.
pub(crate) const LIGHTS: [Sunlight; 2] = [
    Sunlight {
        from: Vec3::new(2.0, 6.0, 3.0),
        illuminance: 9000.0,
    },
    Sunlight {
        from: Vec3::new(-4.0, 2.0, -1.0),
        illuminance: 2500.0,
    },
];

/// A body's colour by its index in the scene, sRGB, cycling.
pub(crate) const BODY_COLOURS_SRGB: [[f32; 3]; 4] = [
    [0.90, 0.35, 0.25],
    [0.25, 0.55, 0.90],
    [0.35, 0.75, 0.35],
    [0.85, 0.70, 0.25],
];

/// The colour of body `index`, sRGB.
pub(crate) fn body_colour_srgb(index: usize) -> [f32; 3] {
    BODY_COLOURS_SRGB[index % BODY_COLOURS_SRGB.len()]
}

/// The colour of body `index`.
pub(crate) fn body_colour(index: usize) -> Color {
    let [r, g, b] = body_colour_srgb(index);
    Color::srgb(r, g, b)
}

/// Perceptual roughness of the bodies' surfaces.
pub(crate) const BODY_ROUGHNESS: f32 = 0.6;

/// The scene boxes' colour, sRGB, and roughness.
pub(crate) const BOX_COLOUR_SRGB: [f32; 3] = [0.55, 0.57, 0.60];
pub(crate) const BOX_ROUGHNESS: f32 = 0.9;

/// Soft light from everywhere, so shadowed sides are not black.
pub(crate) fn ambient_light() -> GlobalAmbientLight {
    GlobalAmbientLight {
        color: Color::WHITE,
        brightness: AMBIENT_BRIGHTNESS,
        ..default()
    }
}

/// Spawns [`LIGHTS`].
pub(crate) fn spawn_lights(commands: &mut Commands) {
    for light in LIGHTS {
        commands.spawn((
            DirectionalLight {
                illuminance: light.illuminance,
                ..default()
            },
            Transform::from_translation(light.from).looking_at(Vec3::ZERO, Vec3::Y),
        ));
    }
}

/// The radius of the sphere drawn at each of the body's points: the body's only visual where it
/// has no skin, an optional overlay (half the size) where it has one.
pub(crate) fn point_sphere_radius(body: &BodyModel, skinless: bool) -> f32 {
    body.radii.first().copied().unwrap_or(0.01) * if skinless { 1.0 } else { 0.5 }
}

/// The mesh of the sphere drawn at a point.
pub(crate) fn point_sphere_mesh(radius: f32) -> Mesh {
    Sphere::new(radius)
        .mesh()
        .ico(1)
        .unwrap_or_else(|_| Sphere::new(radius).into())
}

/// The mesh of a scene box with these half extents, centred on the origin.
pub(crate) fn box_mesh(half_extents: Vec3) -> Mesh {
    let size = half_extents * 2.0;
    Cuboid::new(size.x, size.y, size.z).into()
}

/// Half the side of the square that draws a plane collider (a plane has no edge; this is what
/// a view of a scene shows of it).
const PLANE_HALF_SIDE: f32 = 10.0;

/// The mesh of a shaped collider, in the collider's own frame.
pub(crate) fn shape_mesh(shape: &Shape) -> Mesh {
    match *shape {
        Shape::Plane => Plane3d::new(Vec3::Y, Vec2::splat(PLANE_HALF_SIDE)).into(),
        Shape::Sphere { radius } => Sphere::new(radius)
            .mesh()
            .ico(4)
            .unwrap_or_else(|_| Sphere::new(radius).into()),
        Shape::Capsule { half_length, radius } => Capsule3d { radius, half_length }.into(),
        Shape::Cuboid { half_extents } => box_mesh(half_extents),
        Shape::Mesh(ref mesh) => triangle_mesh(mesh.triangles()),
        Shape::Hull(ref hull) => triangle_mesh(hull.triangles()),
    }
}

/// The mesh of a triangle-mesh or hull collider: each triangle on its own, flat-shaded, both
/// sides.
fn triangle_mesh(triangles: &[Triangle]) -> Mesh {
    let mut positions = Vec::with_capacity(6 * triangles.len());
    let mut normals = Vec::with_capacity(6 * triangles.len());
    for t in triangles {
        for (corners, normal) in [([t.a, t.b, t.c], t.normal), ([t.a, t.c, t.b], -t.normal)] {
            for corner in corners {
                positions.push(corner.to_array());
                normals.push(normal.to_array());
            }
        }
    }
    Mesh::new(
        bevy::mesh::PrimitiveTopology::TriangleList,
        bevy::asset::RenderAssetUsages::default(),
    )
    .with_inserted_indices(bevy::mesh::Indices::U32((0..positions.len() as u32).collect()))
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
    .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
}

/// Where a shaped collider's frame stands: its pose as a transform.
pub(crate) fn shape_transform(pose: Pose) -> Transform {
    Transform {
        translation: pose.position,
        rotation: pose.rotation,
        scale: Vec3::ONE,
    }
}

/// The bounding box (lowest and highest corner) of the points, if there are any.
pub(crate) fn bounds(points: impl Iterator<Item = Vec3>) -> Option<(Vec3, Vec3)> {
    let (lo, hi) = points.fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    );
    (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

/// The centre of the points' bounding box, if there are any.
pub(crate) fn bodies_centre(points: impl Iterator<Item = Vec3>) -> Option<Vec3> {
    bounds(points).map(|(lo, hi)| (lo + hi) * 0.5)
}

/// The largest shaped collider (the radius of the ball about its origin that holds it, metres)
/// that the camera keeps in the shot.
const MOST_FRAMED: f32 = 3.0;

/// Where the camera stands and what it looks at: the bodies' starting bounds seen from the front,
/// a little above, far enough to keep them and their path in view.
pub(crate) fn framing(model: &SceneModel) -> (Vec3, Vec3) {
    let Some((mut lo, mut hi)) = bounds(model.bodies.iter().flat_map(|b| b.positions.iter().copied())) else {
        return (Vec3::new(0.0, 1.5, 4.0), Vec3::ZERO);
    };
    // Colliders of a size with the bodies (steps, plates, a ramp, a patch of terrain) are in the
    // shot; a ground plane is not.
    let body_size = (hi - lo).max_element().max(0.1);
    for c in &model.colliders {
        if c.half_extents.max_element() < 4.0 * body_size {
            lo = lo.min(c.center - c.half_extents);
            hi = hi.max(c.center + c.half_extents);
        }
    }
    for c in &model.shaped_colliders {
        // Within a ball about its frame's origin (a plane in none).
        let reach = match c.shape {
            Shape::Plane => f32::INFINITY,
            Shape::Sphere { radius } => radius,
            Shape::Capsule { half_length, radius } => half_length + radius,
            Shape::Cuboid { half_extents } => half_extents.length(),
            Shape::Mesh(_) | Shape::Hull(_) => {
                let (lo, hi) = c.shape.bounds().unwrap_or_default();
                lo.abs().max(hi.abs()).length()
            }
        };
        if reach < (8.0 * body_size).min(MOST_FRAMED) {
            lo = lo.min(c.position - Vec3::splat(reach));
            hi = hi.max(c.position + Vec3::splat(reach));
        }
    }
    // Falling bodies end lower: aim a little below the centre.
    let centre = (lo + hi) * 0.5 - Vec3::Y * 0.15 * (hi - lo).y;
    let radius = ((hi - lo).length() * 0.5).max(0.2);
    // A 45-degree vertical field of view: distance for the radius to fill about two thirds.
    let distance = radius * 2.2 / (std::f32::consts::FRAC_PI_8).tan() * 0.5;
    let direction = Vec3::new(0.45, 0.45, 1.0).normalize();
    (centre + direction * distance, centre)
}
