//! Stage 2 of the pipeline: forces.
//!
//! The spring law of the dissertation's Figure 4-1 and the external forces (gravity, linear drag,
//! pushes from outside, the wind's drag and lift on cloth).
//! Every architecture calls these functions, so that a difference in speed is a difference of
//! architecture alone.

mod banded;
mod pushes;
mod sliced;
mod wind;

use glam::Vec3;

pub use pushes::{PointSet, Push, PushError, PushKind};
pub use wind::{AIR_DENSITY, AirCoefficients, Wind, WindError, add_air_velocity_changes, triangle_air_force};

use crate::lanes::{Real, V3};
pub(crate) use banded::{BandedForces, banded_velocities};
pub(crate) use sliced::{SlicedForces, sliced_velocities};

/// What a force stage over packed arrays reads besides the springs: the points' arrays and the
/// body's settings.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PackedPoints<'a> {
    /// x, y, z of every point.
    pub positions: [&'a [f32]; 3],
    /// x, y, z of every velocity.
    pub velocities: [&'a [f32]; 3],
    /// Masses (kg).
    pub masses: &'a [f32],
    /// Inverse masses (zero: pinned, or a ghost point of the padding).
    pub inverse_masses: &'a [f32],
    /// The body's spring damping, N·s/m.
    pub damping: f32,
    /// Gravity, m/s².
    pub gravity: Vec3,
    /// Linear drag rate, 1/s.
    pub drag: f32,
    /// Step, s.
    pub dt: f32,
}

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
/// Swapping `i` and `j` gives exactly the negated vector in every nonzero component (every
/// floating-point operation sees the same operands up to sign), so the pair of forces is equal
/// and opposite to the last bit. A zero component comes out with the same sign both ways (`p - p`
/// is `+0` in either order); adding `+0` or `-0` to a sum gives the same bits unless the sum is
/// `-0`, which a point's total never is (see [`external_force_of`]), so applying the negated
/// force to the other end gives the same state as computing it there.
#[inline(always)]
pub fn spring_force(pos_i: Vec3, vel_i: Vec3, pos_j: Vec3, vel_j: Vec3, spring: SpringParams) -> Vec3 {
    spring_force_of(
        pos_i.into(),
        vel_i.into(),
        pos_j.into(),
        vel_j.into(),
        spring.rest,
        spring.stiffness,
        spring.damping,
    )
    .into()
}

/// [`spring_force`] on one spring or on a row of springs at once (one per lane): the formula
/// itself, which every architecture runs.
#[inline(always)]
pub fn spring_force_of<R: Real>(
    pos_i: V3<R>,
    vel_i: V3<R>,
    pos_j: V3<R>,
    vel_j: V3<R>,
    rest: R,
    stiffness: R,
    damping: R,
) -> V3<R> {
    let delta = pos_j - pos_i;
    let distance = delta.dot(delta).sqrt();
    // Coincident points have no direction: a zero direction makes the force zero (zeroing the
    // direction rather than the result keeps the pair antisymmetric as described above).
    let coincident = distance.le(R::splat(MIN_SPRING_LENGTH));
    // One division, then products: division is the slowest operation here.
    let inverse = R::select(coincident, R::splat(0.0), R::splat(1.0) / distance);
    let dir = delta.scale(inverse);
    let compression = distance - rest;
    let relative_speed = (vel_i - vel_j).dot(dir);
    let magnitude = stiffness * compression - damping * relative_speed;
    dir.scale(magnitude)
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
    external_force_of(mass, velocity.into(), gravity.into(), drag).into()
}

/// [`external_force`] on one point or a row of points. No component of the result is `-0`:
/// scenes have their gravity's zeros made `+0` when they are built, `g·m` is then never `-0`,
/// and `a - b` is `-0` only for `a = -0`. A sum that starts from it never becomes `-0` either
/// (only `-0 + -0` is), which is why spring forces may be added in either sign of zero.
#[inline(always)]
pub fn external_force_of<R: Real>(mass: R, velocity: V3<R>, gravity: V3<R>, drag: R) -> V3<R> {
    gravity.scale(mass) - velocity.scale(drag * mass)
}

/// Total force on one point: external forces, then every spring in the order given. `springs`
/// yields `(other position, other velocity, rest, stiffness)`; the order is part of the result
/// (floating-point sums are not associative), so every architecture gives each point's springs in ascending order of the other end.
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

/// A spring of zero rest length from one mass point to a point in space: what a mouse grab
/// applies. It acts in every step until replaced or released.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pull {
    /// The body's index in the scene.
    pub body: usize,
    /// The point's index in the body.
    pub point: usize,
    /// Where the point is pulled to, metres.
    pub target: Vec3,
    /// Spring stiffness, N/m.
    pub stiffness: f32,
    /// Damping on the point's velocity, N·s/m.
    pub damping: f32,
}

/// A body or point the scene does not have.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("there is no point {point} in body {body}: the scene has {bodies} bodies and that body {points} points")]
pub struct NoSuchPoint {
    /// Body asked for.
    pub body: usize,
    /// Point asked for.
    pub point: usize,
    /// Bodies in the scene.
    pub bodies: usize,
    /// Points of that body (0 if it does not exist).
    pub points: usize,
}

impl NoSuchPoint {
    /// Checks that body `body` of a scene with these body sizes (points per body, in scene
    /// order) has a point `point`.
    pub fn check(body_sizes: &[usize], body: usize, point: usize) -> Result<(), NoSuchPoint> {
        let points = body_sizes.get(body).copied().unwrap_or(0);
        if point >= points {
            return Err(NoSuchPoint {
                body,
                point,
                bodies: body_sizes.len(),
                points,
            });
        }
        Ok(())
    }
}

/// A pull that cannot be applied.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PullError {
    /// The body or point does not exist.
    #[error(transparent)]
    NoSuchPoint(#[from] NoSuchPoint),
    /// Target, stiffness or damping is not a finite value, or stiffness or damping is negative.
    #[error(
        "a pull needs a finite target and finite, non-negative stiffness and damping (got target {target}, stiffness {stiffness}, damping {damping})"
    )]
    BadValue {
        /// Target asked for.
        target: Vec3,
        /// Stiffness asked for.
        stiffness: f32,
        /// Damping asked for.
        damping: f32,
    },
}

impl Pull {
    /// Checks the pull against the scene's body sizes (points per body, in scene order).
    pub fn validate(&self, body_sizes: &[usize]) -> Result<(), PullError> {
        if !self.target.is_finite()
            || !self.stiffness.is_finite()
            || !self.damping.is_finite()
            || self.stiffness < 0.0
            || self.damping < 0.0
        {
            return Err(PullError::BadValue {
                target: self.target,
                stiffness: self.stiffness,
                damping: self.damping,
            });
        }
        NoSuchPoint::check(body_sizes, self.body, self.point)?;
        Ok(())
    }
}

/// The pulled point's velocity after one step of the pull, applied after the spring forces'
/// velocity update. The pull is integrated implicitly (backward Euler on the point alone):
/// `v' = (v + h/m k (target - x)) / (1 + h/m c + h²/m k)`, so it is stable for any stiffness and
/// a grab can be as firm as the user likes. A pinned point (`inverse_mass == 0`) does not move.
#[inline]
pub fn pulled_velocity(position: Vec3, velocity: Vec3, inverse_mass: f32, pull: &Pull, dt: f32) -> Vec3 {
    let h_im = dt * inverse_mass;
    let numerator = velocity + (pull.target - position) * (h_im * pull.stiffness);
    numerator / (1.0 + h_im * pull.damping + h_im * dt * pull.stiffness)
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

    fn pull_to(target: Vec3, stiffness: f32, damping: f32) -> Pull {
        Pull {
            body: 0,
            point: 0,
            target,
            stiffness,
            damping,
        }
    }

    #[test]
    fn weak_pull_matches_the_explicit_spring_to_first_order() {
        // For h·k/m and h·c/m small the implicit step is v + h/m (k (t - x) - c v).
        let pull = pull_to(Vec3::new(1.0, 0.0, 0.0), 2.0, 0.1);
        let (x, v, dt) = (Vec3::ZERO, Vec3::new(0.0, 0.5, 0.0), 1e-3);
        let implicit = pulled_velocity(x, v, 1.0, &pull, dt);
        let explicit = v + (pull.target - x) * pull.stiffness * dt - v * pull.damping * dt;
        assert!((implicit - explicit).length() < 1e-5, "{implicit} vs {explicit}");
    }

    #[test]
    fn stiff_pull_is_stable_and_settles_on_the_target() {
        // k h²/m = 1e4: an explicit spring would explode in a few steps.
        let pull = pull_to(Vec3::new(0.3, -0.2, 0.5), 1e6, 0.0);
        let (mut x, mut v, dt) = (Vec3::ZERO, Vec3::ZERO, 0.1);
        let mut previous_distance = f32::INFINITY;
        for _ in 0..50 {
            v = pulled_velocity(x, v, 1.0, &pull, dt);
            x += v * dt;
            let distance = x.distance(pull.target);
            assert!(distance <= previous_distance + 1e-6, "the pull gained energy");
            previous_distance = distance;
        }
        assert!(previous_distance < 1e-3, "ended {previous_distance} m from the target");
    }

    #[test]
    fn pinned_point_ignores_the_pull() {
        let pull = pull_to(Vec3::ONE, 1e3, 1.0);
        assert_eq!(pulled_velocity(Vec3::ZERO, Vec3::ZERO, 0.0, &pull, 0.01), Vec3::ZERO);
    }

    #[test]
    fn pulls_are_validated() {
        assert!(pull_to(Vec3::ONE, 1.0, 0.0).validate(&[3]).is_ok());
        assert!(matches!(
            Pull {
                point: 3,
                ..pull_to(Vec3::ONE, 1.0, 0.0)
            }
            .validate(&[3]),
            Err(PullError::NoSuchPoint(NoSuchPoint { points: 3, .. }))
        ));
        assert!(matches!(
            Pull {
                body: 1,
                ..pull_to(Vec3::ONE, 1.0, 0.0)
            }
            .validate(&[3]),
            Err(PullError::NoSuchPoint(NoSuchPoint {
                points: 0,
                bodies: 1,
                ..
            }))
        ));
        assert!(matches!(
            pull_to(Vec3::NAN, 1.0, 0.0).validate(&[3]),
            Err(PullError::BadValue { .. })
        ));
        assert!(matches!(
            pull_to(Vec3::ONE, -1.0, 0.0).validate(&[3]),
            Err(PullError::BadValue { .. })
        ));
    }
}
