//! The collision formulas: a mass point's box against a scene box, and against another point's box.

use glam::Vec3;

use super::colliders::BoxCollider;

/// Combined friction of two surfaces (geometric mean, as Box2D and Jolt do by default).
#[inline]
pub fn combine_friction(a: f32, b: f32) -> f32 {
    (a * b).sqrt()
}

/// Axis of least penetration of two overlapping boxes, given the centre offset `delta` (from the
/// first to the second) and the summed half extents. Returns `(axis, depth)` or `None` when the
/// boxes do not overlap.
#[inline]
fn least_penetration(delta: Vec3, reach: Vec3) -> Option<(usize, f32)> {
    let overlap = reach - delta.abs();
    if overlap.min_element() <= 0.0 {
        return None;
    }
    let mut axis = 0;
    for a in 1..3 {
        if overlap[a] < overlap[axis] {
            axis = a;
        }
    }
    Some((axis, overlap[axis]))
}

/// Where a point at `delta` from a box's centre, moving by `motion` this step, first enters the
/// box of half extents `reach` (a slab test on the segment, so thin boxes cannot be tunnelled
/// through): the axis of the face it enters and its gap to that face now. `None` if it does not
/// enter during the step.
#[inline]
fn entry_face(delta: Vec3, motion: Vec3, reach: Vec3) -> Option<(usize, f32)> {
    // Cheap rejection first: the box around this step's path misses the box.
    let end = delta + motion;
    if (delta.min(end).cmpge(reach) | delta.max(end).cmple(-reach)).any() {
        return None;
    }
    let (mut enter, mut exit, mut axis) = (f32::NEG_INFINITY, f32::INFINITY, 0);
    for a in 0..3 {
        let (d, m, r) = (delta[a], motion[a], reach[a]);
        if m == 0.0 {
            if d.abs() >= r {
                return None;
            }
            continue;
        }
        let (t1, t2) = ((-r - d) / m, (r - d) / m);
        let (near, far) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
        if near > enter {
            enter = near;
            axis = a;
        }
        exit = exit.min(far);
    }
    // Fractions of the step: it enters before the step ends and leaves after it begins.
    (enter < exit && exit > 0.0 && enter <= 1.0).then(|| (axis, delta[axis].abs() - reach[axis]))
}

/// Removes the normal part `dvn` of a velocity change from `rel` (relative velocity), then
/// applies Coulomb friction: the tangential relative speed drops by at most `friction · dvn`.
#[inline]
fn cancel_normal_with_friction(rel: Vec3, normal: Vec3, dvn: f32, friction: f32) -> Vec3 {
    let rel = rel + normal * dvn;
    let vn = rel.dot(normal);
    let tangential = rel - normal * vn;
    let speed = tangential.length();
    if speed <= 0.0 {
        return rel;
    }
    let kept = (1.0 - friction * dvn.abs() / speed).max(0.0);
    normal * vn + tangential * kept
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
    let reach = collider.half_extents + Vec3::splat(radius);
    let relative = *velocity - collider.velocity;
    let delta = *position - collider.center;

    let (axis, separation) = if let Some((axis, depth)) = least_penetration(delta, reach) {
        // Inside already (a moving box ran into it): push out, no velocity gained from it.
        let sign = if delta[axis] >= 0.0 { 1.0 } else { -1.0 };
        position[axis] += sign * depth;
        (axis, 0.0)
    } else if let Some(entry) = entry_face(delta, relative * dt, reach) {
        entry
    } else {
        return false;
    };

    let delta = *position - collider.center;
    let mut normal = Vec3::ZERO;
    normal[axis] = if delta[axis] >= 0.0 { 1.0 } else { -1.0 };
    let vn = relative.dot(normal);
    // Fastest approach that still ends the step on the surface.
    let allowed = -separation / dt;
    if vn < allowed {
        let dvn = allowed - vn;
        let rel = cancel_normal_with_friction(relative, normal, dvn, combine_friction(friction, collider.friction));
        *velocity = collider.velocity + rel;
    }
    true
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
    boxes
        .iter()
        .map(|b| collide_point_with_box(position, velocity, radius, friction, b, dt) as u32)
        .sum()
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
    let (axis, depth) = least_penetration(delta, Vec3::splat(radius_i + radius_j))?;
    let sign = if delta[axis] > 0.0 || (delta[axis] == 0.0 && first_is_lower) {
        1.0
    } else {
        -1.0
    };
    let mut normal = Vec3::ZERO;
    normal[axis] = sign;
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
    let inv_sum = inv_mass_i + inv_mass_j;
    if inv_sum <= 0.0 {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let n = contact.normal;
    let weight = inv_mass_i / inv_sum * share;
    let position_change = -n * (contact.depth * weight);
    let rel = vel_i - vel_j;
    let approach = rel.dot(n);
    if approach <= 0.0 {
        return (Vec3::ZERO, position_change);
    }
    // Relative velocity change that stops the approach, with friction on the tangential part.
    let new_rel = cancel_normal_with_friction(rel, n, -approach, friction);
    let velocity_change = (new_rel - rel) * weight;
    (velocity_change, position_change)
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
