//! The packed architecture's contacts with the shaped colliders, a row of lanes at a time, to
//! the bit as [`collide_point_with_shapes`] gives them point by point.

use super::Points;
use crate::collision::shapes::{ShapeCollider, collide_point_with_shape_of, collide_point_with_shapes};
use crate::lanes::{self, Real, V3, run_in_widest_lanes};

/// Collides every point of a packed body (or a piece of one) with every shaped collider in turn
/// and returns the contacts. Points with zero inverse mass (pinned) are left alone.
pub fn collide_points_with_shapes(
    positions: [&mut [f32]; 3],
    velocities: [&mut [f32]; 3],
    radii: &[f32],
    inverse_masses: &[f32],
    friction: f32,
    shapes: &[ShapeCollider],
    dt: f32,
) -> u32 {
    if shapes.is_empty() {
        return 0;
    }
    run_in_widest_lanes(ShapeContacts {
        points: Points {
            positions,
            velocities,
            radii,
            inverse_masses,
        },
        friction,
        shapes,
        dt,
    })
}

/// [`collide_points_with_shapes`] as a loop over rows of lanes.
struct ShapeContacts<'a> {
    points: Points<'a>,
    friction: f32,
    shapes: &'a [ShapeCollider],
    dt: f32,
}

crate::lane_kernel!(ShapeContacts<'_> => u32, |contacts| collide_with_shapes_in_lanes::<W>(contacts));

/// Each row of lanes through every shape (the pinned lanes keep their state), then the points
/// short of a row one at a time.
#[inline(always)]
fn collide_with_shapes_in_lanes<W: Real>(contacts: ShapeContacts<'_>) -> u32 {
    let ShapeContacts {
        mut points,
        friction,
        shapes,
        dt,
    } = contacts;
    let len = points.radii.len();
    let mut touched = 0;
    let mut k = 0;
    while k + W::LANES <= len {
        let row = points.row::<W>(k);
        let movable = W::and_not(lanes::every_lane::<W>(), points.pinned::<W>(k));
        let (mut position, mut velocity) = (row.position, row.velocity);
        for shape in shapes {
            let (mut p, mut v) = (position, velocity);
            let hit = collide_point_with_shape_of(&mut p, &mut v, row.radius, friction, shape, dt);
            position = V3::select(movable, p, position);
            velocity = V3::select(movable, v, velocity);
            touched += W::bits(W::and(hit, movable)).count_ones();
        }
        points.store_row(k, position, velocity);
        k += W::LANES;
    }
    for i in k..len {
        if points.inverse_masses[i] != 0.0 {
            let radius = points.radii[i];
            touched += points.with_point(i, |p, v| collide_point_with_shapes(p, v, radius, friction, shapes, dt));
        }
    }
    touched
}
