//! The smallest app with Wobble soft bodies: two bodies spawned as components onto a ground box,
//! stepped in Bevy's fixed-timestep schedule and drawn as smooth skins; press Space to drop
//! another.
//!
//! ```sh
//! cargo run --release -p wobble-view --example minimal
//! ```
//!
//! (A whole scene file runs the same way: `app.insert_resource(WobbleScene::builtin("cloth").unwrap())`.)

use bevy::prelude::*;
use wobble_view::{SoftBody, WobblePlugin, WobbleWorld};

fn main() {
    App::new()
        .add_plugins((DefaultPlugins, WobblePlugin))
        .insert_resource(WobbleWorld::with_ground())
        .add_systems(Startup, setup)
        .add_systems(Update, drop_another)
        .run();
}

fn setup(mut commands: Commands) {
    commands.spawn(
        SoftBody::lattice((8, 8, 8), 0.05)
            .at(Vec3::new(0.0, 0.5, 0.0))
            .stiffness(600.0),
    );
    commands.spawn(
        SoftBody::cloth((20, 20), 0.04)
            .at(Vec3::new(0.0, 1.2, 0.0))
            .stiffness(400.0),
    );
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(1.2, 1.2, 2.4).looking_at(Vec3::new(0.0, 0.3, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight::default(),
        Transform::from_xyz(2.0, 5.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
}

fn drop_another(keys: Res<ButtonInput<KeyCode>>, mut commands: Commands, mut dropped: Local<f32>) {
    if keys.just_pressed(KeyCode::Space) {
        *dropped += 1.0;
        commands.spawn(SoftBody::lattice((6, 6, 6), 0.05).at(Vec3::new(0.1 * *dropped, 1.5, 0.0)));
    }
}
