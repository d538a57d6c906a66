//! Stage 2 of the pipeline: forces.
//!
//! The spring law of the dissertation's Figure 4-1 and the external forces (gravity, linear drag).
//! Every architecture calls these functions, so that a difference in speed is a difference of
//! architecture alone.

use glam::Vec3;

/// Below this distance two points count as coincident: the spring has no direction and exerts no
/// force (instead of dividing by zero and producing NaN).
pub const MIN_SPRING_LENGTH: f32 = 1e-9;

/// Parameters of one spring as seen from one of its ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringParams {
    /// Rest length in metres.
    pub rest: f32,
    /// Stiffness `k` in N/m.
    pub stiffness: f32,
    /// Damping `c` on the relative velocity along the spring, in N·s/m.
    pub damping: f32,
}

/// Force on point `i` from the spring joining it to point `j` (Figure 4-1):
/// `F = (k (d - rest) - c (v_i - v_j)·dir) dir`, with `dir` the unit vector from `i` to `j`.
///
/// Swapping `i` and `j` gives exactly the negated vector (every floating-point operation sees the
/// same operands up to sign), so the pair of forces is equal and opposite to the last bit.
#[inline(always)]
pub fn spring_force(pos_i: Vec3, vel_i: Vec3, pos_j: Vec3, vel_j: Vec3, spring: SpringParams) -> Vec3 {
    let delta = pos_j - pos_i;
    let distance = delta.length();
    if distance <= MIN_SPRING_LENGTH {
        return Vec3::ZERO;
    }
    let dir = delta / distance;
    let compression = distance - spring.rest;
    let relative_speed = (vel_i - vel_j).dot(dir);
    let magnitude = spring.stiffness * compression - spring.damping * relative_speed;
    dir * magnitude
}

/// Potential energy stored in a spring of the given stiffness and rest length at `distance`.
#[inline]
pub fn spring_energy(distance: f32, rest: f32, stiffness: f32) -> f32 {
    let stretch = distance - rest;
    0.5 * stiffness * stretch * stretch
}

/// External force on a point of mass `mass` moving at `velocity`: gravity plus linear drag.
/// `drag` is a rate in 1/s, so `F = -drag · m · v` slows every point alike whatever its mass.
#[inline(always)]
pub fn external_force(mass: f32, velocity: Vec3, gravity: Vec3, drag: f32) -> Vec3 {
    gravity * mass - velocity * (drag * mass)
}

/// Total force on one point: external forces, then every spring in the order given. `springs`
/// yields `(other position, other velocity, rest, stiffness)`; the order is part of the result
/// (floating-point sums are not associative), so every architecture gives springs in row order.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn point_force(
    mass: f32,
    position: Vec3,
    velocity: Vec3,
    damping: f32,
    gravity: Vec3,
    drag: f32,
    springs: impl Iterator<Item = (Vec3, Vec3, f32, f32)>,
) -> Vec3 {
    let mut total = external_force(mass, velocity, gravity, drag);
    for (other_pos, other_vel, rest, stiffness) in springs {
        total += spring_force(
            position,
            velocity,
            other_pos,
            other_vel,
            SpringParams {
                rest,
                stiffness,
                damping,
            },
        );
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPRING: SpringParams = SpringParams {
        rest: 1.0,
        stiffness: 10.0,
        damping: 0.5,
    };

    #[test]
    fn stretched_spring_pulls_points_together() {
        let f = spring_force(Vec3::ZERO, Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::ZERO, SPRING);
        assert_eq!(f, Vec3::new(10.0, 0.0, 0.0));
    }

    #[test]
    fn compressed_spring_pushes_points_apart() {
        let f = spring_force(Vec3::ZERO, Vec3::ZERO, Vec3::new(0.0, 0.5, 0.0), Vec3::ZERO, SPRING);
        assert_eq!(f, Vec3::new(0.0, -5.0, 0.0));
    }

    #[test]
    fn damping_opposes_approach() {
        // i moves towards j at 2 m/s: the damping term pushes i back.
        let f = spring_force(Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::X, Vec3::ZERO, SPRING);
        assert_eq!(f, Vec3::new(-1.0, 0.0, 0.0));
    }

    #[test]
    fn forces_are_exactly_equal_and_opposite() {
        let (pi, vi) = (Vec3::new(0.1, 0.37, -2.2), Vec3::new(0.3, -1.7, 0.01));
        let (pj, vj) = (Vec3::new(1.13, -0.4, 0.9), Vec3::new(-0.2, 0.8, 4.0));
        let fij = spring_force(pi, vi, pj, vj, SPRING);
        let fji = spring_force(pj, vj, pi, vi, SPRING);
        assert_eq!(fij, -fji);
    }

    #[test]
    fn coincident_points_give_no_force_and_no_nan() {
        let f = spring_force(Vec3::ONE, Vec3::X, Vec3::ONE, Vec3::Y, SPRING);
        assert_eq!(f, Vec3::ZERO);
    }

    #[test]
    fn drag_is_mass_proportional() {
        let f = external_force(2.0, Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, -9.81, 0.0), 0.5);
        assert_eq!(f, Vec3::new(-1.0, -19.62, 0.0));
    }
}
