//! Force systems (the dissertation's ForceSystem): spring and external forces, then the velocity
//! half of the semi-implicit Euler step.

use bevy_ecs::prelude::*;

use crate::ecs::components::{Force, PointMass, PointMaterial, Position, Springs, Velocity};
use crate::ecs::resources::SimulationConfig;
use crate::forces::{SpringParams, external_force, spring_force};
use crate::integration::integrate_velocity;

/// Sums every force on each point, in parallel. Each point reads its neighbours' positions and
/// velocities and writes only its own force, in the fixed order of its spring list: the sum is
/// the same whichever thread computes it.
pub fn accumulate_forces(
    config: Res<SimulationConfig>,
    mut points: Query<(&Position, &Velocity, &PointMass, &PointMaterial, &Springs, &mut Force)>,
    others: Query<(&Position, &Velocity)>,
) {
    let config = *config;
    for_each_point!(points, |(pos, vel, mass, material, springs, mut force)| {
        let mut total = external_force(mass.mass, vel.0, config.gravity, config.drag);
        for s in &springs.0 {
            let Ok((other_pos, other_vel)) = others.get(s.other) else {
                continue;
            };
            let params = SpringParams {
                rest: s.rest,
                stiffness: s.stiffness,
                damping: material.damping,
            };
            total += spring_force(pos.0, vel.0, other_pos.0, other_vel.0, params);
        }
        force.0 = total;
    });
}

/// `v += F/m dt` for every point, in parallel.
pub fn apply_forces(config: Res<SimulationConfig>, mut points: Query<(&mut Velocity, &Force, &PointMass)>) {
    let dt = config.dt;
    for_each_point!(points, |(mut vel, force, mass)| {
        vel.0 = integrate_velocity(vel.0, force.0, mass.inverse_mass, dt);
    });
}
