//! Stage 4 of the pipeline: integration.
//!
//! Semi-implicit (symplectic) Euler: the velocity is advanced from the forces first, the
//! collision stage then edits that velocity, and the position is advanced last from the edited
//! velocity. This is the dissertation's order and it is what keeps undamped springs from gaining
//! energy.

use glam::Vec3;

use crate::lanes::{Real, V3, run_in_widest_lanes};

/// `v += F/m · dt`. A pinned point has `inverse_mass == 0` and keeps its velocity.
#[inline(always)]
pub fn integrate_velocity(velocity: Vec3, force: Vec3, inverse_mass: f32, dt: f32) -> Vec3 {
    integrate_velocity_of(velocity.into(), force.into(), inverse_mass, dt).into()
}

/// [`integrate_velocity`] on one point or a row of points.
#[inline(always)]
pub fn integrate_velocity_of<R: Real>(velocity: V3<R>, force: V3<R>, inverse_mass: R, dt: R) -> V3<R> {
    velocity + force.scale(inverse_mass * dt)
}

/// `x += v · dt`.
#[inline(always)]
pub fn integrate_position(position: Vec3, velocity: Vec3, dt: f32) -> Vec3 {
    integrate_position_of(position.into(), velocity.into(), dt).into()
}

/// [`integrate_position`] on one point or a row of points.
#[inline(always)]
pub fn integrate_position_of<R: Real>(position: V3<R>, velocity: V3<R>, dt: R) -> V3<R> {
    position + velocity.scale(dt)
}

/// [`integrate_position`] for every point of packed arrays (three columns each, equal lengths),
/// in the widest vector lanes the CPU has.
pub fn integrate_positions(positions: [&mut [f32]; 3], velocities: [&[f32]; 3], dt: f32) {
    run_in_widest_lanes(PositionRows {
        positions,
        velocities,
        dt,
    })
}

struct PositionRows<'a> {
    positions: [&'a mut [f32]; 3],
    velocities: [&'a [f32]; 3],
    dt: f32,
}

crate::lane_kernel!(PositionRows<'_> => (), |kernel| positions_in_lanes::<W>(kernel));

/// [`integrate_positions`], a row of lanes at a time, the rest one point at a time.
#[inline(always)]
fn positions_in_lanes<W: Real>(kernel: PositionRows<'_>) {
    let ([px, py, pz], v) = (kernel.positions, kernel.velocities);
    let len = px.len();
    let mut k = 0;
    while k + W::LANES <= len {
        let p = V3::new(W::load(px, k), W::load(py, k), W::load(pz, k));
        let moved = integrate_position_of(
            p,
            V3::new(W::load(v[0], k), W::load(v[1], k), W::load(v[2], k)),
            W::splat(kernel.dt),
        );
        moved.x.store(px, k);
        moved.y.store(py, k);
        moved.z.store(pz, k);
        k += W::LANES;
    }
    for k in k..len {
        let moved = integrate_position_of(
            V3::new(px[k], py[k], pz[k]),
            V3::new(v[0][k], v[1][k], v[2][k]),
            kernel.dt,
        );
        (px[k], py[k], pz[k]) = (moved.x, moved.y, moved.z);
    }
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
