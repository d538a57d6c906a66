//! The scene-collision stage over packed per-point arrays: rows of points that no box can touch
//! this step are recognised in vector lanes and left alone; every other point goes through
//! [`collide_point_with_scene`], so the results are those of the one-point path to the bit.

use super::colliders::BoxCollider;
use super::response::collide_point_with_scene;
use crate::forces::lanes::{LaneKernel, Real, V3, run_in_widest_lanes};

/// Whether a point (one per lane) certainly misses `collider` this step: on some axis, both where
/// it is and where its path ends lie beyond the same face. It is the quick rejection that
/// [`collide_point_with_box`](super::collide_point_with_box) makes before the slab test (and it
/// implies that the point is not inside the box), computed with the same operations, so such a
/// point would be left untouched; NaN lanes never count as missing.
#[inline(always)]
pub fn misses_box<R: Real>(position: V3<R>, velocity: V3<R>, radius: R, collider: &BoxCollider, dt: R) -> R::Mask {
    let reach = V3::splat(collider.half_extents) + V3::new(radius, radius, radius);
    let relative = velocity - V3::splat(collider.velocity);
    let delta = position - V3::splat(collider.center);
    let end = delta + relative.scale(dt);
    R::or(
        R::or(
            beyond_a_face(delta.x, end.x, reach.x),
            beyond_a_face(delta.y, end.y, reach.y),
        ),
        beyond_a_face(delta.z, end.z, reach.z),
    )
}

/// Start and end both at or past `reach`, or both at or past `-reach`.
#[inline(always)]
fn beyond_a_face<R: Real>(start: R, end: R, reach: R) -> R::Mask {
    // `0 - reach` equals `-reach` in every comparison (they differ only in the sign of a zero).
    let below = R::splat(0.0) - reach;
    R::or(
        R::and(start.ge(reach), end.ge(reach)),
        R::and(start.le(below), end.le(below)),
    )
}

/// Collides every point of a packed body with every scene box in turn (as
/// [`collide_point_with_scene`] does point by point) and returns the contacts. Points with zero
/// inverse mass (pinned) are skipped. The arrays are one body's points (or a chunk of them).
#[allow(clippy::too_many_arguments)]
pub fn collide_points_with_scene(
    positions: [&mut [f32]; 3],
    velocities: [&mut [f32]; 3],
    radii: &[f32],
    inverse_masses: &[f32],
    friction: f32,
    boxes: &[BoxCollider],
    dt: f32,
) -> u32 {
    run_in_widest_lanes(SceneContacts {
        points: Points {
            positions,
            velocities,
            radii,
            inverse_masses,
        },
        friction,
        boxes,
        dt,
    })
}

/// One body's points (or a chunk of them).
struct Points<'a> {
    positions: [&'a mut [f32]; 3],
    velocities: [&'a mut [f32]; 3],
    radii: &'a [f32],
    inverse_masses: &'a [f32],
}

/// [`collide_points_with_scene`] as a loop over rows of lanes.
struct SceneContacts<'a> {
    points: Points<'a>,
    friction: f32,
    boxes: &'a [BoxCollider],
    dt: f32,
}

impl LaneKernel for SceneContacts<'_> {
    type Output = u32;
    #[inline(always)]
    fn run<W: Real>(self) -> u32 {
        collide_in_lanes::<W>(self.points, self.friction, self.boxes, self.dt)
    }
}

#[inline(always)]
fn collide_in_lanes<W: Real>(points: Points, friction: f32, boxes: &[BoxCollider], dt: f32) -> u32 {
    let Points {
        positions: [px, py, pz],
        velocities: [vx, vy, vz],
        radii,
        inverse_masses,
    } = points;
    let (len, lanes) = (px.len(), W::LANES);
    let (mut touched, mut k) = (0, 0);
    while k < len {
        let group = lanes.min(len - k);
        // Lanes some box may touch: all of a short row at the end.
        let mut candidates = if group == lanes {
            boxes_may_touch::<W>([px, py, pz], [vx, vy, vz], radii, k, boxes, dt)
        } else {
            (1u32 << group) - 1
        };
        while candidates != 0 {
            let i = k + candidates.trailing_zeros() as usize;
            candidates &= candidates - 1;
            if inverse_masses[i] == 0.0 {
                continue;
            }
            let mut p = glam::Vec3::new(px[i], py[i], pz[i]);
            let mut v = glam::Vec3::new(vx[i], vy[i], vz[i]);
            touched += collide_point_with_scene(&mut p, &mut v, radii[i], friction, boxes, dt);
            (px[i], py[i], pz[i]) = (p.x, p.y, p.z);
            (vx[i], vy[i], vz[i]) = (v.x, v.y, v.z);
        }
        k += group;
    }
    touched
}

/// The lanes of the row starting at `k` that some box may touch, as bits.
#[inline(always)]
fn boxes_may_touch<W: Real>(
    p: [&[f32]; 3],
    v: [&[f32]; 3],
    radii: &[f32],
    k: usize,
    boxes: &[BoxCollider],
    dt: f32,
) -> u32 {
    let position = V3::new(W::load(p[0], k), W::load(p[1], k), W::load(p[2], k));
    let velocity = V3::new(W::load(v[0], k), W::load(v[1], k), W::load(v[2], k));
    let (radius, dt) = (W::load(radii, k), W::splat(dt));
    let every_lane = u32::MAX >> (32 - W::LANES);
    let mut may_touch = 0;
    for collider in boxes {
        may_touch |= !W::bits(misses_box(position, velocity, radius, collider, dt)) & every_lane;
    }
    may_touch
}
