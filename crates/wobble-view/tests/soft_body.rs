//! Spawning soft bodies as components: the plugin builds the scene from them, and a body spawned
//! later joins the running scene without restarting the others.

use bevy::asset::AssetPlugin;
use bevy::prelude::*;
use wobble_view::{SimulatedBody, SoftBody, WobblePlugin, WobbleScene, WobbleSimulation, WobbleWorld};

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
