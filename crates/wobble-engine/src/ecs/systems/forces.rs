//! Force systems (the dissertation's ForceSystem): spring and external forces, then the velocity
//! half of the semi-implicit Euler step.

use bevy_ecs::prelude::*;

use crate::ecs::components::{Force, PointMass, PointMaterial, Position, Springs, Velocity};
use crate::ecs::resources::{ActivePull, SimulationConfig};
use crate::forces::{point_force, pulled_velocity};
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
        let springs = springs
            .0
            .iter()
            .filter_map(|s| others.get(s.other).ok().map(|(p, v)| (p.0, v.0, s.rest, s.stiffness)));
        force.0 = point_force(
            mass.mass,
            pos.0,
            vel.0,
            material.damping,
            config.gravity,
            config.drag,
            springs,
        );
    });
}

/// `v += F/m dt` for every point, in parallel.
pub fn apply_forces(config: Res<SimulationConfig>, mut points: Query<(&mut Velocity, &Force, &PointMass)>) {
    let dt = config.dt;
    for_each_point!(points, |(mut vel, force, mass)| {
        vel.0 = integrate_velocity(vel.0, force.0, mass.inverse_mass, dt);
    });
}

/// Applies the pull on one point, if any, after the velocity update.
pub fn apply_pull(
    config: Res<SimulationConfig>,
    pull: Res<ActivePull>,
    mut points: Query<(&Position, &mut Velocity, &PointMass)>,
) {
    let Some((entity, pull)) = pull.0 else {
        return;
    };
    if let Ok((pos, mut vel, mass)) = points.get_mut(entity) {
        vel.0 = pulled_velocity(pos.0, vel.0, mass.inverse_mass, &pull, config.dt);
    }
}
