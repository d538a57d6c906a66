//! Spawning soft bodies and colliders as components: the plugin builds the scene from them, a
//! body spawned later joins the running scene without restarting the others, and a collider
//! follows its entity's transform.

use bevy::asset::AssetPlugin;
use bevy::prelude::*;
use wobble_engine::scene::format::{ColliderShapeDesc, ShapedColliderDesc};
use wobble_view::{
    ColliderShapeVisual, ShapedCollider, SimulatedBody, SimulatedCollider, SoftBody, WobblePlugin, WobbleScene,
    WobbleSimulation, WobbleWorld,
};

fn app() -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), TransformPlugin))
        .init_asset::<Mesh>()
        .init_asset::<StandardMaterial>()
        .add_plugins(WobblePlugin)
        .insert_resource(WobbleWorld::with_ground());
    app
}

fn simulation(app: &App) -> &WobbleSimulation {
    app.world().resource::<WobbleSimulation>()
}

/// Steps the simulation directly (the app's fixed clock follows the wall clock).
fn step(app: &mut App, frames: usize) {
    let mut sim = app.world_mut().resource_mut::<WobbleSimulation>();
    for _ in 0..frames {
        sim.step_frame().unwrap();
    }
}

#[test]
fn a_body_spawned_as_a_component_is_simulated_and_a_later_one_joins_it() {
    let mut app = app();
    let first = app
        .world_mut()
        .spawn(SoftBody::lattice((4, 4, 4), 0.05).at(Vec3::new(0.0, 0.5, 0.0)))
        .id();
    app.update();
    let state = simulation(&app).state();
    assert_eq!(state.bodies.len(), 1);
    assert_eq!(state.bodies[0].positions.len(), 64);
    assert_eq!(
        app.world().get::<SimulatedBody>(first),
        Some(&SimulatedBody { index: 0 })
    );
    let start: Vec<[f32; 3]> = app.world().resource::<WobbleScene>().model.bodies[0]
        .positions
        .iter()
        .map(|p| p.to_array())
        .collect();

    step(&mut app, 30);
    let before = simulation(&app).state();
    assert!(before.time > 0.4, "{}", before.time);

    let second = app
        .world_mut()
        .spawn(SoftBody::cloth((5, 5), 0.05).at(Vec3::new(0.5, 1.0, 0.0)))
        .id();
    app.update();
    let after = simulation(&app).state();
    assert_eq!(after.bodies.len(), 2);
    assert_eq!(after.bodies[1].positions.len(), 25);
    assert_eq!(
        app.world().get::<SimulatedBody>(second),
        Some(&SimulatedBody { index: 1 })
    );
    // The first body went on from where it was: same clock (give or take the frames the app's
    // fixed clock ran during the update), not back at its starting shape.
    assert!(after.time >= before.time, "{} < {}", after.time, before.time);
    assert_ne!(after.bodies[0].positions, start, "the first body started over");

    app.world_mut().entity_mut(first).despawn();
    app.update();
    let last = simulation(&app).state();
    assert_eq!(last.bodies.len(), 1);
    assert_eq!(last.bodies[0].positions.len(), 25, "the cloth is left");
    assert_eq!(
        app.world().get::<SimulatedBody>(second),
        Some(&SimulatedBody { index: 0 })
    );
}

#[test]
fn a_body_that_cannot_be_built_is_reported_and_nothing_runs() {
    let mut app = app();
    app.world_mut()
        .spawn(SoftBody::lattice((4, 4, 4), 0.05).stiffness(-3.0));
    app.update();
    assert!(!app.world().contains_resource::<WobbleSimulation>());
}

#[test]
fn a_body_attached_to_a_collider_entity_hangs_from_it_as_it_moves() {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), TransformPlugin))
        .init_asset::<Mesh>()
        .init_asset::<StandardMaterial>()
        .add_plugins(WobblePlugin);
    // A cloth's first row of points hung from a hook that the app moves sideways.
    app.world_mut().spawn(
        SoftBody::cloth((5, 5), 0.05)
            .at(Vec3::new(0.0, 1.0, 0.0))
            .pinned(0..5)
            .attached_to("hook"),
    );
    let hook = app
        .world_mut()
        .spawn((
            ShapedCollider::sphere(0.01).named("hook"),
            Transform::from_xyz(0.0, 1.0, 0.0),
        ))
        .id();
    app.update();
    let start = simulation(&app).state().bodies[0].positions[0];
    for frame in 1..=30 {
        let mut transform = app.world_mut().get_mut::<Transform>(hook).unwrap();
        transform.translation.x = 0.01 * frame as f32;
        app.world_mut().run_schedule(FixedUpdate);
    }
    let state = simulation(&app).state();
    let moved = state.bodies[0].positions[0][0] - start[0];
    assert!(
        (moved - 0.3).abs() < 1e-3,
        "the attached point moved {moved} m with the hook's 0.3 m"
    );
    let lowest = state.bodies[0]
        .positions
        .iter()
        .map(|p| p[1])
        .fold(f32::INFINITY, f32::min);
    assert!(
        lowest < 0.95,
        "the free rows hang below the hook: lowest point at {lowest}"
    );
}

#[test]
fn a_collider_entity_follows_its_transform_and_carries_a_body() {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), TransformPlugin))
        .init_asset::<Mesh>()
        .init_asset::<StandardMaterial>()
        .add_plugins(WobblePlugin)
        .insert_resource(WobbleWorld {
            // A floor a metre down, from the settings; the entity's collider comes after it.
            shaped_colliders: vec![ShapedColliderDesc::new(ColliderShapeDesc::Plane {
                normal: Vec3::Y,
                offset: -1.0,
            })],
            ..default()
        });
    app.world_mut().spawn(
        SoftBody::lattice((4, 4, 4), 0.05)
            .at(Vec3::new(0.0, 0.3, 0.0))
            .stiffness(300.0),
    );
    let tray = app
        .world_mut()
        .spawn((
            ShapedCollider::cuboid(Vec3::new(0.4, 0.02, 0.4)).friction(0.9),
            Transform::default(),
        ))
        .id();
    app.update();
    assert_eq!(
        app.world().get::<SimulatedCollider>(tray),
        Some(&SimulatedCollider { index: 1 })
    );
    let frame_time = app.world().resource::<WobbleScene>().model.frame_time;
    // Lift the tray 0.3 m/s and turn it 0.5 rad/s, a frame at a time, as a game would.
    let frames = 120;
    for frame in 1..=frames {
        let t = frame as f32 * frame_time;
        let mut transform = app.world_mut().get_mut::<Transform>(tray).unwrap();
        *transform = Transform::from_xyz(0.0, 0.3 * t, 0.0).with_rotation(Quat::from_rotation_y(0.5 * t));
        app.world_mut().run_schedule(FixedUpdate);
    }
    let simulation = simulation(&app);
    let time = simulation.state().time as f32;
    let pose = simulation.with(|sim| sim.shaped_colliders()[1].pose_at(time));
    let end = frames as f32 * frame_time;
    assert!((pose.position.y - 0.3 * end).abs() < 1e-4, "{pose:?}");
    assert!(
        pose.rotation.angle_between(Quat::from_rotation_y(0.5 * end)) < 1e-3,
        "{pose:?}"
    );
    let state = simulation.state();
    let positions = &state.bodies[0].positions;
    let lowest = positions.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min);
    // On the tray, not fallen through it: its top is at 0.3 t + 0.02.
    assert!(
        (lowest - (0.3 * end + 0.02)).abs() < 0.03,
        "lowest point at {lowest} after {end} s"
    );
    // The plugin draws it where the simulation has it.
    app.update();
    let mut visuals = app.world_mut().query::<(&ColliderShapeVisual, &Transform)>();
    let drawn: Vec<(usize, Transform)> = visuals.iter(app.world()).map(|(v, t)| (v.collider, *t)).collect();
    assert_eq!(drawn.len(), 2);
    let (_, tray_drawn) = drawn.iter().find(|(c, _)| *c == 1).unwrap();
    assert!((tray_drawn.translation.y - 0.3 * end).abs() < 0.02, "{tray_drawn:?}");
}

/// A body whose layers do not meet a collider entity's falls through it onto the floor, and the
/// plugin's messages tell each collider's contacts: none on the collider it ignores, its weight
/// on the floor.
#[test]
fn a_body_passes_a_collider_it_ignores_and_messages_tell_each_colliders_contacts() {
    use bevy::ecs::message::Messages;
    use wobble_view::ColliderContactsMessage;

    let mut app = App::new();
    let mut floor = ShapedColliderDesc::new(ColliderShapeDesc::Plane {
        normal: Vec3::Y,
        offset: -0.5,
    });
    floor.layers = Some(vec!["floor".into()]);
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), TransformPlugin))
        .init_asset::<Mesh>()
        .init_asset::<StandardMaterial>()
        .add_plugins(WobblePlugin)
        .insert_resource(WobbleWorld {
            shaped_colliders: vec![floor],
            ..default()
        });
    app.world_mut().spawn(
        SoftBody::lattice((4, 4, 4), 0.05)
            .at(Vec3::new(0.0, 0.3, 0.0))
            .stiffness(300.0)
            .damping(0.3)
            .layers(["ghost"])
            .collides_with(["floor"]),
    );
    app.world_mut().spawn((
        ShapedCollider::cuboid(Vec3::new(0.4, 0.02, 0.4)).layers(["tray"]),
        Transform::default(),
    ));
    app.update();
    for _ in 0..300 {
        app.world_mut().run_schedule(FixedUpdate);
    }
    let state = simulation(&app).state();
    let lowest = state.bodies[0]
        .positions
        .iter()
        .map(|p| p[1])
        .fold(f32::INFINITY, f32::min);
    assert!(
        lowest < -0.45,
        "the body did not fall through the tray: lowest point {lowest}"
    );
    let messages = app.world().resource::<Messages<ColliderContactsMessage>>();
    let mut cursor = messages.get_cursor();
    let reported: Vec<&ColliderContactsMessage> = cursor.read(messages).collect();
    assert_eq!(reported.last().map(|m| m.frame), Some(300), "one message per frame");
    let last = &reported.last().unwrap().contacts;
    assert_eq!(last.shapes.len(), 2);
    assert_eq!(last.shapes[1].contacts, 0, "the ignored tray is touched");
    assert_eq!(last.shapes[0].contacts, 16, "the bottom layer rests on the floor");
    // The floor carries the body's weight (64 points of 0.01 kg), averaged over the last second.
    let tail = &reported[reported.len() - 60..];
    let mean = tail.iter().map(|m| m.contacts.shapes[0].force.y).sum::<f32>() / tail.len() as f32;
    let weight = 64.0 * 0.01 * 9.81;
    assert!(
        (mean + weight).abs() < 0.03 * weight,
        "mean force {mean} N, weight {weight} N"
    );
}
