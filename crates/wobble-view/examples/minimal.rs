//! The smallest app with a Wobble soft body: a built-in scene in a window, stepped in Bevy's
//! fixed-timestep schedule and drawn as a smooth skin.
//!
//! ```sh
//! cargo run --release -p wobble-view --example minimal [SCENE]
//! ```

use bevy::prelude::*;
use wobble_view::{WobblePlugin, WobbleScene};

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "cloth".to_string());
    let Some(scene) = WobbleScene::builtin(&name) else {
        eprintln!("no built-in scene `{name}`; `wobble scenes` lists them");
        std::process::exit(2);
    };
    App::new()
        .add_plugins((DefaultPlugins, WobblePlugin))
        .insert_resource(scene)
        .add_systems(Startup, camera_and_light)
        .run();
}

fn camera_and_light(mut commands: Commands) {
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(1.2, 1.4, 2.6).looking_at(Vec3::new(0.0, 0.3, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight::default(),
        Transform::from_xyz(2.0, 5.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
}
