//! Stage 4 of the pipeline: integration.
//!
//! Semi-implicit (symplectic) Euler: the velocity is advanced from the forces first, the
//! collision stage then edits that velocity, and the position is advanced last from the edited
//! velocity. This is the dissertation's order and it is what keeps undamped springs from gaining
//! energy.

use glam::Vec3;

/// `v += F/m · dt`. A pinned point has `inverse_mass == 0` and keeps its velocity.
#[inline(always)]
pub fn integrate_velocity(velocity: Vec3, force: Vec3, inverse_mass: f32, dt: f32) -> Vec3 {
    velocity + force * (inverse_mass * dt)
}

/// `x += v · dt`.
#[inline(always)]
pub fn integrate_position(position: Vec3, velocity: Vec3, dt: f32) -> Vec3 {
    position + velocity * dt
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinned_point_ignores_force() {
        assert_eq!(integrate_velocity(Vec3::ZERO, Vec3::splat(5.0), 0.0, 0.1), Vec3::ZERO);
    }

    #[test]
    fn free_fall_matches_symplectic_euler() {
        let g = Vec3::new(0.0, -10.0, 0.0);
        let (mut x, mut v) = (Vec3::ZERO, Vec3::ZERO);
        for _ in 0..2 {
            v = integrate_velocity(v, g, 1.0, 0.5);
            x = integrate_position(x, v, 0.5);
        }
        // v1 = -5, x1 = -2.5; v2 = -10, x2 = -7.5
        assert_eq!(v, Vec3::new(0.0, -10.0, 0.0));
        assert_eq!(x, Vec3::new(0.0, -7.5, 0.0));
    }
}
