//! Integration system (the dissertation's PositionJob): the position half of the step.

use bevy_ecs::prelude::*;

use crate::ecs::components::{Position, Velocity};
use crate::ecs::resources::SimulationConfig;
use crate::integration::integrate_position;

/// `x += v dt` for every point, in parallel.
pub fn integrate_point_positions(config: Res<SimulationConfig>, mut points: Query<(&mut Position, &Velocity)>) {
    let dt = config.dt;
    for_each_point!(points, |(mut pos, vel)| {
        pos.0 = integrate_position(pos.0, vel.0, dt);
    });
}
