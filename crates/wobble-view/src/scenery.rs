//! What every view of a scene shares, the renderer's and the viewer's: where the camera starts,
//! the lights, the background.

use bevy::prelude::*;
use wobble_engine::model::SceneModel;

/// The background colour.
pub(crate) const BACKGROUND: ClearColor = ClearColor(Color::srgb(0.93, 0.94, 0.96));

/// Soft light from everywhere, so shadowed sides are not black.
pub(crate) fn ambient_light() -> GlobalAmbientLight {
    GlobalAmbientLight {
        color: Color::WHITE,
        brightness: 300.0,
        ..default()
    }
}

/// A key light from above and in front, and a weaker fill light from the other side.
pub(crate) fn spawn_lights(commands: &mut Commands) {
    commands.spawn((
        DirectionalLight {
            illuminance: 9000.0,
            ..default()
        },
        Transform::from_xyz(2.0, 6.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 2500.0,
            ..default()
        },
        Transform::from_xyz(-4.0, 2.0, -1.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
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

/// Where the camera stands and what it looks at: the bodies' starting bounds seen from the front,
/// a little above, far enough to keep them and their path in view.
pub(crate) fn framing(model: &SceneModel) -> (Vec3, Vec3) {
    let Some((mut lo, mut hi)) = bounds(model.bodies.iter().flat_map(|b| b.positions.iter().copied())) else {
        return (Vec3::new(0.0, 1.5, 4.0), Vec3::ZERO);
    };
    // Colliders of a size with the bodies (steps, plates) are in the shot; a ground plane is not.
    let body_size = (hi - lo).max_element().max(0.1);
    for c in &model.colliders {
        if c.half_extents.max_element() < 4.0 * body_size {
            lo = lo.min(c.center - c.half_extents);
            hi = hi.max(c.center + c.half_extents);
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
