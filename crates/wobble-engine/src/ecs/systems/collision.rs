//! Collision systems (the dissertation's CollisionJob): scene boxes and soft-soft contact.

use std::sync::atomic::Ordering;

use bevy_ecs::prelude::*;

use crate::collision::{CollectedBodies, ContactPoint};
use crate::ecs::components::{
    BodyMember, PointCollider, PointMass, PointMaterial, Position, SceneBox, SceneShape, Velocity,
};
use crate::ecs::resources::{
    ColliderPoses, ContactCounters, ContactReports, SceneColliderFilter, ShapePoses, SimulationClock, SimulationConfig,
    SoftContactsOfStep,
};

/// Moves the kinematic scene colliders to where their paths put them at the start of this step.
pub fn update_collider_poses(
    config: Res<SimulationConfig>,
    clock: Res<SimulationClock>,
    boxes: Query<&SceneBox>,
    shapes: Query<&SceneShape>,
    mut poses: ResMut<ColliderPoses>,
    mut shape_poses: ResMut<ShapePoses>,
    mut filter: ResMut<SceneColliderFilter>,
) {
    let t = clock.time(config.dt) as f32;
    poses.0.clear();
    poses.0.extend(boxes.iter().map(|b| b.0.at_time(t)));
    shape_poses.0.clear();
    shape_poses.0.extend(shapes.iter().map(|s| s.0.over_step(t, config.dt)));
    if filter.0.filters_any() {
        filter.0.update(&poses.0, &shape_poses.0);
    }
}

/// Takes the snapshot soft-soft contacts are solved from: every colliding point, in scene order,
/// collected into columns per body; then finds each point's contacts in parallel.
pub fn snapshot_soft_contacts(
    config: Res<SimulationConfig>,
    mut snapshot: ResMut<SoftContactsOfStep>,
    mut collected: Local<CollectedBodies>,
    points: Query<(
        &BodyMember,
        &Position,
        &Velocity,
        &PointCollider,
        &PointMass,
        &PointMaterial,
    )>,
) {
    if !config.soft_contacts {
        return;
    }
    let mut ordered: Vec<(u32, ContactPoint)> = points
        .iter()
        .filter(|(.., material)| material.collides_with_bodies)
        .map(|(member, pos, vel, collider, mass, material)| {
            (
                member.id,
                ContactPoint {
                    position: pos.0,
                    velocity: vel.0,
                    radius: collider.radius,
                    inverse_mass: mass.inverse_mass,
                    friction: material.friction,
                    body: member.body_index,
                },
            )
        })
        .collect();
    ordered.sort_unstable_by_key(|(id, _)| *id);
    collected.collect(ordered);
    snapshot.0.rebuild(&collected.bodies(), &crate::parallel::ComputePool);
}

/// Applies each point's soft-soft response, in parallel, from the snapshot.
pub fn resolve_soft_contacts(
    config: Res<SimulationConfig>,
    snapshot: Res<SoftContactsOfStep>,
    counters: Res<ContactCounters>,
    mut points: Query<(&BodyMember, &PointMaterial, &mut Position, &mut Velocity)>,
) {
    if !config.soft_contacts || snapshot.0.is_empty() {
        return;
    }
    let contacts = &snapshot.0;
    let counters = &*counters;
    for_each_point!(points, |(member, material, mut pos, mut vel)| {
        if !material.collides_with_bodies {
            return;
        }
        let Some(i) = contacts.index_of_id(member.id) else {
            return;
        };
        let response = contacts.response(i);
        if response.contacts > 0 {
            vel.0 += response.velocity_change;
            pos.0 += response.position_change;
            counters.soft.fetch_add(1, Ordering::Relaxed);
        }
    });
}

/// Collides every point with every scene box, then every shaped collider (those its body meets),
/// in parallel.
#[allow(clippy::type_complexity)]
pub fn resolve_scene_contacts(
    config: Res<SimulationConfig>,
    poses: Res<ColliderPoses>,
    shape_poses: Res<ShapePoses>,
    filter: Res<SceneColliderFilter>,
    counters: Res<ContactCounters>,
    reports: Res<ContactReports>,
    mut points: Query<(
        &BodyMember,
        &PointCollider,
        &PointMass,
        &PointMaterial,
        &mut Position,
        &mut Velocity,
    )>,
) {
    if poses.0.is_empty() && shape_poses.0.is_empty() {
        return;
    }
    let dt = config.dt;
    let (all_boxes, all_shapes, filter, counters) = (&poses.0, &shape_poses.0, &filter.0, &*counters);
    let tally = reports.0.as_ref();
    for_each_point!(points, |(member, collider, mass, material, mut pos, mut vel)| {
        if mass.inverse_mass == 0.0 {
            return;
        }
        let (mut p, mut v) = (pos.0, vel.0);
        let point = (&mut p, &mut v, collider.radius, mass.inverse_mass);
        let colliders = (&all_boxes[..], &all_shapes[..]);
        let body = member.body_index as usize;
        let touching = filter.collide_point(body, point, material.friction, colliders, tally, dt);
        if touching > 0 {
            pos.0 = p;
            vel.0 = v;
            counters.scene.fetch_add(touching, Ordering::Relaxed);
        }
    });
}
