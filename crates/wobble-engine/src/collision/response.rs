//! The collision formulas: a mass point's box against a scene box, and against another point's box.

use glam::Vec3;

use super::colliders::BoxCollider;
use super::reports::{ColliderKind, ContactRecorder};
use crate::lanes::{Real, V3, every_lane, no_lane, select_mask};

/// Combined friction of two surfaces (geometric mean, as Box2D and Jolt do by default).
#[inline]
pub fn combine_friction(a: f32, b: f32) -> f32 {
    combine_friction_in(a, b)
}

/// [`combine_friction`] for any [`Real`] (the same bits in every lane).
#[inline(always)]
pub(crate) fn combine_friction_in<R: Real>(a: R, b: R) -> R {
    (a * b).sqrt()
}

/// The share of a contact's correction each of its points takes: one over the larger of their
/// contact counts (at least one), so that a point with several contacts is not pushed by each in
/// full (counts as `f32`, exact below 2^24).
#[inline(always)]
pub(crate) fn contact_share<R: Real>(count_i: R, count_j: R) -> R {
    // (Selects, not a closure: a closure would not inherit a lane kernel's target features.)
    let one = R::splat(1.0);
    let larger = R::select(count_i.ge(count_j), count_i, count_j);
    one / R::select(larger.ge(one), larger, one)
}

/// Which axis, as one mask per axis (exactly one set in every lane).
#[derive(Clone, Copy)]
struct AxisMask<R: Real> {
    x: R::Mask,
    y: R::Mask,
    z: R::Mask,
}

impl<R: Real> AxisMask<R> {
    /// Component `axis` of `v`.
    #[inline(always)]
    fn pick(self, v: V3<R>) -> R {
        R::select(self.x, v.x, R::select(self.y, v.y, v.z))
    }

    /// `v` with component `axis` replaced by `value`.
    #[inline(always)]
    fn replace(self, v: V3<R>, value: R) -> V3<R> {
        V3::new(
            R::select(self.x, value, v.x),
            R::select(self.y, value, v.y),
            R::select(self.z, value, v.z),
        )
    }
}

/// Whether a path from `delta` to `end` (relative to a box's centre) certainly misses the box of
/// half extents `reach`: on some axis both ends lie at or beyond the same face. The first test of
/// the box formula, and the quick rejection of the batched contact stage (so a path it rejects is
/// one the formula leaves alone); NaN lanes never count as missing.
#[inline(always)]
pub(crate) fn path_misses_box<R: Real>(delta: V3<R>, end: V3<R>, reach: V3<R>) -> R::Mask {
    R::or(
        R::or(beyond(delta.x, end.x, reach.x), beyond(delta.y, end.y, reach.y)),
        beyond(delta.z, end.z, reach.z),
    )
}

/// Both ends of a step's path on one axis at or beyond the face at `r` (or the one at `-r`).
#[inline(always)]
fn beyond<R: Real>(d: R, e: R, r: R) -> R::Mask {
    let (lo, hi) = (R::select(d.le(e), d, e), R::select(d.ge(e), d, e));
    R::or(lo.ge(r), hi.le(-r))
}

/// Axis of least penetration of two overlapping boxes, given the centre offset `delta` (from the
/// first to the second) and the summed half extents: whether they overlap (on every axis), the
/// axis (ties to the lower axis) and the depth along it.
#[inline(always)]
fn least_penetration<R: Real>(delta: V3<R>, reach: V3<R>) -> (R::Mask, AxisMask<R>, R) {
    let overlap = reach - V3::new(delta.x.abs(), delta.y.abs(), delta.z.abs());
    let zero = R::splat(0.0);
    let overlaps = R::and(R::and(zero.lt(overlap.x), zero.lt(overlap.y)), zero.lt(overlap.z));
    let y_below_x = overlap.y.lt(overlap.x);
    let least_of_xy = R::select(y_below_x, overlap.y, overlap.x);
    let z_least = overlap.z.lt(least_of_xy);
    let axis = AxisMask {
        x: R::and_not(R::and_not(every_lane::<R>(), y_below_x), z_least),
        y: R::and_not(y_below_x, z_least),
        z: z_least,
    };
    (overlaps, axis, R::select(z_least, overlap.z, least_of_xy))
}

/// Where a point at `delta` from a box's centre, moving by `motion` this step, first enters the
/// box of half extents `reach` (a slab test on the segment, so thin boxes cannot be tunnelled
/// through): whether it enters during the step, the axis of the face it enters, and its gap to
/// that face now.
#[inline(always)]
fn entry_face<R: Real>(delta: V3<R>, motion: V3<R>, reach: V3<R>) -> (R::Mask, AxisMask<R>, R) {
    let mut missed = path_misses_box(delta, delta + motion, reach);
    let (mut enter, mut exit) = (R::splat(f32::NEG_INFINITY), R::splat(f32::INFINITY));
    let zero = R::splat(0.0);
    let mut axis = AxisMask {
        x: every_lane::<R>(),
        y: no_lane::<R>(),
        z: no_lane::<R>(),
    };
    for (a, (d, m, r)) in [
        (delta.x, motion.x, reach.x),
        (delta.y, motion.y, reach.y),
        (delta.z, motion.z, reach.z),
    ]
    .into_iter()
    .enumerate()
    {
        // Not moving along this axis: outside the slab is a miss, inside it says nothing.
        let still = R::and(m.le(zero), m.ge(zero));
        missed = R::or(missed, R::and(still, d.abs().ge(r)));
        let (t1, t2) = ((-r - d) / m, (r - d) / m);
        let ordered = t1.lt(t2);
        let (near, far) = (R::select(ordered, t1, t2), R::select(ordered, t2, t1));
        let later = R::and_not(enter.lt(near), still);
        enter = R::select(later, near, enter);
        match a {
            0 => axis.x = R::or(axis.x, later),
            1 => {
                axis.x = R::and_not(axis.x, later);
                axis.y = R::or(axis.y, later);
            }
            _ => {
                axis.x = R::and_not(axis.x, later);
                axis.y = R::and_not(axis.y, later);
                axis.z = R::or(axis.z, later);
            }
        }
        exit = R::select(R::and_not(far.lt(exit), still), far, exit);
    }
    // Fractions of the step: it enters before the step ends and leaves after it begins.
    let enters = R::and(R::and(enter.lt(exit), zero.lt(exit)), enter.le(R::splat(1.0)));
    let gap = axis.pick(V3::new(delta.x.abs(), delta.y.abs(), delta.z.abs())) - axis.pick(reach);
    (R::and_not(enters, missed), axis, gap)
}

/// Removes the normal part `dvn` of a velocity change from `rel` (relative velocity), then
/// applies Coulomb friction: the tangential relative speed drops by at most `friction · dvn`.
#[inline(always)]
pub(crate) fn cancel_normal_with_friction<R: Real>(rel: V3<R>, normal: V3<R>, dvn: R, friction: R) -> V3<R> {
    let rel = rel + normal.scale(dvn);
    let vn = rel.dot(normal);
    let tangential = rel - normal.scale(vn);
    let speed = tangential.dot(tangential).sqrt();
    let kept = R::splat(1.0) - friction * dvn.abs() / speed;
    let kept = R::select(kept.ge(R::splat(0.0)), kept, R::splat(0.0));
    let slowed = normal.scale(vn) + tangential.scale(kept);
    V3::select(speed.le(R::splat(0.0)), rel, slowed)
}

/// Collides one mass point's axis-aligned box (centre `position`, half extent `radius`) with a
/// scene box, for a step of `dt` seconds. Edits the point in place and returns whether they touch.
///
/// The response works in the box's frame, on the relative velocity, so a moving box carries the
/// point with it:
/// 1. if the point is already inside, it is pushed out along the axis of least penetration;
/// 2. if its path this step enters the box, the normal relative velocity for the face it enters
///    through is limited so that the step ends exactly on that face (a speculative contact), which
///    is why a point never ends a step inside;
/// 3. friction removes tangential relative velocity in proportion to the normal velocity removed.
#[inline]
pub fn collide_point_with_box(
    position: &mut Vec3,
    velocity: &mut Vec3,
    radius: f32,
    friction: f32,
    collider: &BoxCollider,
    dt: f32,
) -> bool {
    let (mut p, mut v) = (V3::from(*position), V3::from(*velocity));
    // The formula's own first test, alone: a point whose path misses the box is left as it is,
    // and most points a broad phase lists miss most of their boxes.
    let reach = V3::splat(collider.half_extents) + V3::new(radius, radius, radius);
    let delta = p - V3::splat(collider.center);
    let relative = v - V3::splat(collider.velocity);
    if path_misses_box(delta, delta + relative.scale(dt), reach) {
        return false;
    }
    let touched = collide_point_with_box_of(&mut p, &mut v, radius, friction, collider, dt);
    (*position, *velocity) = (p.into(), v.into());
    touched
}

/// [`collide_point_with_box`] on one point or on a row of lanes (one point per lane): the one
/// formula, written with selects so that every lane takes every branch and keeps its own. Lanes
/// that do not touch the box are left exactly as they were.
#[inline(always)]
pub fn collide_point_with_box_of<R: Real>(
    position: &mut V3<R>,
    velocity: &mut V3<R>,
    radius: R,
    friction: f32,
    collider: &BoxCollider,
    dt: R,
) -> R::Mask {
    let reach = V3::splat(collider.half_extents) + V3::new(radius, radius, radius);
    let box_velocity = V3::splat(collider.velocity);
    let relative = *velocity - box_velocity;
    let delta = *position - V3::splat(collider.center);

    // Inside already (a moving box ran into it): pushed out, no velocity gained from it.
    let (inside, inside_axis, depth) = least_penetration(delta, reach);
    let outward = R::select(inside_axis.pick(delta).ge(R::splat(0.0)), depth, -depth);
    let pushed = inside_axis.replace(*position, inside_axis.pick(*position) + outward);
    *position = V3::select(inside, pushed, *position);
    // Otherwise, entering this step.
    let (enters, entry_axis, gap) = entry_face(delta, relative.scale(dt), reach);
    let touched = R::or(inside, enters);
    let axis = AxisMask {
        x: select_mask::<R>(inside, inside_axis.x, entry_axis.x),
        y: select_mask::<R>(inside, inside_axis.y, entry_axis.y),
        z: select_mask::<R>(inside, inside_axis.z, entry_axis.z),
    };
    let separation = R::select(inside, R::splat(0.0), gap);

    let delta = *position - V3::splat(collider.center);
    let side = R::select(axis.pick(delta).ge(R::splat(0.0)), R::splat(1.0), R::splat(-1.0));
    let normal = axis.replace(V3::new(R::splat(0.0), R::splat(0.0), R::splat(0.0)), side);
    let vn = relative.dot(normal);
    // Fastest approach that still ends the step on the surface.
    let allowed = -separation / dt;
    let limits = R::and(touched, vn.lt(allowed));
    let rel = cancel_normal_with_friction(
        relative,
        normal,
        allowed - vn,
        R::splat(combine_friction(friction, collider.friction)),
    );
    *velocity = V3::select(limits, box_velocity + rel, *velocity);
    touched
}

/// Collides one mass point with every scene box in turn (in scene order) and returns how many it
/// touches.
#[inline]
pub fn collide_point_with_scene(
    position: &mut Vec3,
    velocity: &mut Vec3,
    radius: f32,
    friction: f32,
    boxes: &[BoxCollider],
    dt: f32,
) -> u32 {
    collide_point_with_boxes_recorded(position, velocity, radius, friction, (boxes, 0), dt, &mut ())
}

/// [`collide_point_with_scene`] through `boxes`, the first of them box `first` of the stage's
/// list, telling `recorder` of each contact.
#[inline]
pub fn collide_point_with_boxes_recorded<R: ContactRecorder>(
    position: &mut Vec3,
    velocity: &mut Vec3,
    radius: f32,
    friction: f32,
    (boxes, first): (&[BoxCollider], usize),
    dt: f32,
    recorder: &mut R,
) -> u32 {
    let mut touched = 0;
    for (k, collider) in boxes.iter().enumerate() {
        let before = *velocity;
        if collide_point_with_box(position, velocity, radius, friction, collider, dt) {
            touched += 1;
            if R::RECORDS {
                recorder.contact(ColliderKind::Box, first + k, *velocity - before);
            }
        }
    }
    touched
}

/// A contact between the boxes of two mass points of different bodies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointContact {
    /// Unit normal from the first point towards the second.
    pub normal: Vec3,
    /// Overlap along the normal, metres.
    pub depth: f32,
}

/// Tests two points' boxes for overlap. `first_is_lower` breaks the tie when the centres coincide
/// along the contact axis, so that the two points always see opposite normals.
#[inline]
pub fn point_contact(
    pos_i: Vec3,
    radius_i: f32,
    pos_j: Vec3,
    radius_j: f32,
    first_is_lower: bool,
) -> Option<PointContact> {
    let delta = pos_j - pos_i;
    let reach = radius_i + radius_j;
    let (overlaps, axis, depth) = least_penetration::<f32>(delta.into(), V3::new(reach, reach, reach));
    if !overlaps {
        return None;
    }
    let along = axis.pick(delta.into());
    let sign = if along > 0.0 || (along == 0.0 && first_is_lower) {
        1.0
    } else {
        -1.0
    };
    let normal = axis.replace(V3::new(0.0, 0.0, 0.0), sign).into();
    Some(PointContact { normal, depth })
}

/// One side of a soft-soft contact: the velocity and position change of point `i`.
///
/// The normal relative velocity is removed (inelastic) with an impulse shared by inverse mass,
/// friction damps the tangential relative velocity, and the overlap is split by inverse mass.
/// Point `j` computes the same impulse with the opposite sign from the same data, so momentum is
/// conserved. `share` (at most 1) scales the correction down where a point has several contacts,
/// which keeps a Jacobi-style parallel update from overshooting.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn soft_contact_response(
    contact: PointContact,
    vel_i: Vec3,
    inv_mass_i: f32,
    vel_j: Vec3,
    inv_mass_j: f32,
    friction: f32,
    share: f32,
) -> (Vec3, Vec3) {
    let (velocity_change, position_change) = soft_contact_response_in::<f32>(
        contact.normal.into(),
        contact.depth,
        vel_i.into(),
        inv_mass_i,
        vel_j.into(),
        inv_mass_j,
        friction,
        share,
    );
    (velocity_change.into(), position_change.into())
}

/// [`soft_contact_response`] for any [`Real`]: one contact, or one per lane, with the same
/// operations in every lane (so the same bits as one at a time). Where both points are pinned
/// there is no change, and where they do not approach only the overlap is split; those lanes
/// compute the rest too and drop it, without branching.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn soft_contact_response_in<R: Real>(
    normal: V3<R>,
    depth: R,
    vel_i: V3<R>,
    inv_mass_i: R,
    vel_j: V3<R>,
    inv_mass_j: R,
    friction: R,
    share: R,
) -> (V3<R>, V3<R>) {
    let zero = R::splat(0.0);
    let none = V3::new(zero, zero, zero);
    let inv_sum = inv_mass_i + inv_mass_j;
    let weight = inv_mass_i / inv_sum * share;
    let position_change = (-normal).scale(depth * weight);
    let rel = vel_i - vel_j;
    let approach = rel.dot(normal);
    // Relative velocity change that stops the approach, with friction on the tangential part.
    let new_rel = cancel_normal_with_friction(rel, normal, -approach, friction);
    let velocity_change = (new_rel - rel).scale(weight);
    let pinned = inv_sum.le(zero);
    (
        V3::select(R::or(pinned, approach.le(zero)), none, velocity_change),
        V3::select(pinned, none, position_change),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ground() -> BoxCollider {
        BoxCollider {
            center: Vec3::new(0.0, -0.5, 0.0),
            half_extents: Vec3::new(10.0, 0.5, 10.0),
            velocity: Vec3::ZERO,
            friction: 0.5,
        }
    }

    #[test]
    fn falling_point_lands_exactly_on_the_surface() {
        let (mut p, mut v) = (Vec3::new(0.0, 0.15, 0.0), Vec3::new(0.0, -10.0, 0.0));
        let dt = 0.01;
        assert!(collide_point_with_box(&mut p, &mut v, 0.1, 0.0, &ground(), dt));
        let landed = p + v * dt;
        assert!((landed.y - 0.1).abs() < 1e-6, "{landed}");
    }

    #[test]
    fn buried_point_is_pushed_out_without_gaining_speed() {
        let (mut p, mut v) = (Vec3::new(0.0, -0.05, 0.0), Vec3::ZERO);
        assert!(collide_point_with_box(&mut p, &mut v, 0.1, 0.5, &ground(), 0.01));
        assert!((p.y - 0.1).abs() < 1e-6);
        assert_eq!(v, Vec3::ZERO);
    }

    #[test]
    fn moving_box_carries_the_point() {
        let plate = BoxCollider {
            center: Vec3::ZERO,
            half_extents: Vec3::splat(0.5),
            velocity: Vec3::new(2.0, 0.0, 0.0),
            friction: 0.0,
        };
        let (mut p, mut v) = (Vec3::new(0.6, 0.0, 0.0), Vec3::ZERO);
        assert!(collide_point_with_box(&mut p, &mut v, 0.1, 0.0, &plate, 0.01));
        assert!((v.x - 2.0).abs() < 1e-5, "{v}");
    }

    #[test]
    fn friction_slows_sliding() {
        let (mut p, mut v) = (Vec3::new(0.0, 0.1, 0.0), Vec3::new(1.0, -1.0, 0.0));
        collide_point_with_box(&mut p, &mut v, 0.1, 0.5, &ground(), 0.01);
        assert_eq!(v.y, 0.0);
        assert!(v.x < 1.0 && v.x > 0.0);
    }

    #[test]
    fn point_coming_in_over_an_edge_lands_on_the_face_it_reaches_last() {
        // Moving left and down towards the top-right edge of a box: it crosses the x face's plane
        // first, while still above the box, and only then comes down onto the top.
        let block = BoxCollider {
            center: Vec3::ZERO,
            half_extents: Vec3::new(1.0, 0.5, 1.0),
            velocity: Vec3::ZERO,
            friction: 0.0,
        };
        let (mut p, mut v) = (Vec3::new(1.025, 0.521, 0.0), Vec3::new(-6.0, -1.0, 0.0));
        let dt = 1.0 / 600.0;
        assert!(collide_point_with_box(&mut p, &mut v, 0.02, 0.0, &block, dt));
        assert_eq!(v.x, -6.0, "the sideways motion is untouched");
        assert!(
            ((p + v * dt).y - 0.52).abs() < 1e-6,
            "it ends on top: {}",
            (p + v * dt).y
        );
    }

    #[test]
    fn fast_point_cannot_tunnel_through_a_thin_box() {
        let sheet = BoxCollider {
            center: Vec3::ZERO,
            half_extents: Vec3::new(1.0, 0.001, 1.0),
            velocity: Vec3::ZERO,
            friction: 0.0,
        };
        let (mut p, mut v) = (Vec3::new(0.0, 0.05, 0.0), Vec3::new(0.0, -100.0, 0.0));
        let dt = 0.01;
        assert!(collide_point_with_box(&mut p, &mut v, 0.01, 0.0, &sheet, dt));
        assert!(((p + v * dt).y - 0.011).abs() < 1e-6);
    }

    #[test]
    fn point_passing_beside_a_box_is_left_alone() {
        let block = BoxCollider {
            center: Vec3::ZERO,
            half_extents: Vec3::splat(0.5),
            velocity: Vec3::ZERO,
            friction: 0.5,
        };
        // Its path's end lies beside the box and never crosses it.
        let (mut p, mut v) = (Vec3::new(0.7, 0.0, 0.0), Vec3::new(0.0, 10.0, 0.0));
        assert!(!collide_point_with_box(&mut p, &mut v, 0.1, 0.5, &block, 0.01));
        assert_eq!(v, Vec3::new(0.0, 10.0, 0.0));
    }

    #[test]
    fn separating_point_is_left_alone() {
        let (mut p, mut v) = (Vec3::new(0.0, 0.5, 0.0), Vec3::new(0.0, 1.0, 0.0));
        assert!(!collide_point_with_box(&mut p, &mut v, 0.1, 0.5, &ground(), 0.01));
        assert_eq!(v, Vec3::new(0.0, 1.0, 0.0));
    }

    #[test]
    fn soft_contact_conserves_momentum() {
        let (pi, pj) = (Vec3::ZERO, Vec3::new(0.15, 0.02, 0.0));
        let (vi, vj) = (Vec3::new(1.0, 0.3, 0.0), Vec3::new(-2.0, 0.0, 0.1));
        let (mi, mj) = (0.5f32, 2.0f32);
        let ci = point_contact(pi, 0.1, pj, 0.1, true).unwrap();
        let cj = point_contact(pj, 0.1, pi, 0.1, false).unwrap();
        assert_eq!(ci.normal, -cj.normal);
        let (dvi, _) = soft_contact_response(ci, vi, 1.0 / mi, vj, 1.0 / mj, 0.3, 1.0);
        let (dvj, _) = soft_contact_response(cj, vj, 1.0 / mj, vi, 1.0 / mi, 0.3, 1.0);
        let dp = dvi * mi + dvj * mj;
        assert!(dp.length() < 1e-6, "{dp}");
        // The approach along the normal is gone.
        assert!(((vi + dvi) - (vj + dvj)).dot(ci.normal).abs() < 1e-6);
    }
}
