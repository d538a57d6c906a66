//! The air's force and attachments against analytic results, and the `flag` scene's behaviour.

use std::path::PathBuf;

use glam::Vec3;
use wobble_engine::architectures::{Arch, Architecture};
use wobble_engine::ecs::SimulationOptions;
use wobble_engine::forces::Wind;
use wobble_engine::model::SceneModel;
use wobble_engine::scene::{SceneOrigin, load_scene, parse_scene};

fn model(text: &str) -> SceneModel {
    parse_scene(text, &SceneOrigin::File(PathBuf::from("test.ron")))
        .unwrap_or_else(|e| panic!("{e}"))
        .model
}

fn mean_velocity(sim: &dyn Architecture) -> Vec3 {
    let state = sim.state();
    let v = &state.bodies[0].velocities;
    v.iter().map(|&v| Vec3::from(v)).sum::<Vec3>() / v.len() as f32
}

/// A flat plate falling face down through still air reaches the terminal speed at which drag
/// carries its weight: `M g = ρ C_D A v² / 2`, so `v = sqrt(2 M g / (ρ C_D A))`. The plate is one
/// triangle, so each corner bears the same share and it stays flat.
#[test]
fn a_falling_plate_reaches_the_terminal_speed_of_its_drag() {
    let dir = std::env::temp_dir().join(format!("wobble-air-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("plate.obj"), "v 0 0 0\nv 0.2 0 0\nv 0 0 0.2\nf 1 2 3\n").unwrap();
    let (mass, drag, density) = (0.001f32, 1.2f32, 1.2f32);
    let text = format!(
        "Scene(wind: Wind(velocity: (0.0, 0.0, 0.0), density: {density}), bodies: [Body(
            shape: Mesh(path: \"plate.obj\"), position: (0.0, 20.0, 0.0), mass: {mass},
            springs: MeshEdges, stiffness: 50.0, damping: 0.01, air: Air(drag: {drag}, lift: 0.7))])"
    );
    let model = parse_scene(&text, &SceneOrigin::File(dir.join("plate.ron")))
        .unwrap()
        .model;
    let weight = 3.0 * mass * 9.81;
    let terminal = (2.0 * weight / (density * drag * 0.02)).sqrt();
    for arch in Arch::ALL {
        let mut sim = arch.build(&model, SimulationOptions::default());
        for _ in 0..120 {
            sim.step_frame().unwrap();
        }
        let velocity = mean_velocity(sim.as_ref());
        assert!(
            (-velocity.y - terminal).abs() < 1e-3 * terminal,
            "{arch}: falls at {velocity} m/s, terminal {terminal}"
        );
        // Lift needs an angle of attack: falling flat, the plate does not drift sideways.
        let drift = velocity * Vec3::new(1.0, 0.0, 1.0);
        assert!(drift.length() < 1e-4 * terminal, "{arch}: drifts at {drift}");
    }
}

/// A sheet held in a steady wind is carried along by it, and moving with the wind it feels none:
/// a free sheet's speed relative to the air falls towards zero.
#[test]
fn a_free_sheet_is_carried_along_by_the_wind() {
    let text = "Scene(gravity: (0.0, 0.0, 0.0), wind: Wind(velocity: (0.0, 0.0, 0.0)), bodies: [Body(
            shape: Cloth(counts: (6, 6), spacing: 0.05), mass: 0.0005,
            springs: FixedRadius(radius: 0.0725), stiffness: 10.0, damping: 0.01,
            rotation: AxisAngle(axis: (0.0, 0.0, 1.0), degrees: 90.0))])";
    let model = model(text);
    let mut sim = Arch::Soa.build(&model, SimulationOptions::default());
    sim.set_wind(Some(Wind::steady(Vec3::X * 5.0))).unwrap();
    let mut previous = 5.0;
    for second in 0..4 {
        for _ in 0..60 {
            sim.step_frame().unwrap();
        }
        let relative = (mean_velocity(sim.as_ref()) - Vec3::X * 5.0).length();
        assert!(
            relative < previous,
            "second {second}: {relative} m/s against the air, was {previous}"
        );
        previous = relative;
    }
    assert!(previous < 1.0, "still {previous} m/s against the air after 4 s");
    assert!(
        sim.set_wind(Some(Wind {
            gust: 2.0,
            ..Wind::steady(Vec3::X)
        }))
        .is_err()
    );
}

/// A point hung from a collider by a spring attachment sags below its place by `m g / k`, and
/// one attached rigidly stays at its place.
#[test]
fn a_point_on_a_spring_hook_sags_by_its_weight_over_the_stiffness() {
    let (mass, stiffness) = (0.02f32, 5.0f32);
    let scene = |attachment: &str| {
        format!(
            "Scene(bodies: [Body(shape: Points([(0.0, 1.0, 0.0)]), springs: Explicit([]), mass: {mass}, pinned: [0], attached_to: \"hook\",
                attachment: {attachment})],
             shaped_colliders: [ShapedCollider(name: \"hook\", shape: Sphere(radius: 0.01), position: (0.0, 1.2, 0.0))])"
        )
    };
    for arch in Arch::ALL {
        let model = model(&scene(&format!("Spring(stiffness: {stiffness}, damping: 0.3)")));
        assert!(!model.bodies[0].pinned[0], "a point on a spring hook has its mass");
        let mut sim = arch.build(&model, SimulationOptions::default());
        for _ in 0..600 {
            sim.step_frame().unwrap();
        }
        let y = sim.state().bodies[0].positions[0][1];
        let sag = 1.0 - y;
        let expected = mass * 9.81 / stiffness;
        assert!((sag - expected).abs() < 1e-4, "{arch}: sags {sag}, expected {expected}");
        let rigid = model_rigid(&scene("Rigid"));
        let mut sim = arch.build(&rigid, SimulationOptions::default());
        for _ in 0..60 {
            sim.step_frame().unwrap();
        }
        assert!((sim.state().bodies[0].positions[0][1] - 1.0).abs() < 1e-5, "{arch}");
    }
}

fn model_rigid(text: &str) -> SceneModel {
    let model = model(text);
    assert!(model.bodies[0].pinned[0]);
    model
}

/// A hook that moves drags a spring-held body along after it (one-way: the body does not hold
/// the collider back).
#[test]
fn a_moving_hook_drags_its_spring_held_body_along() {
    let text = "Scene(gravity: (0.0, 0.0, 0.0), bodies: [Body(shape: Lattice(counts: (3, 3, 3), spacing: 0.05),
            position: (0.0, 1.0, 0.0), pinned: [0, 1, 2], attached_to: \"hook\",
            attachment: Spring(stiffness: 50.0, damping: 0.2))],
         shaped_colliders: [ShapedCollider(name: \"hook\", shape: Sphere(radius: 0.01), position: (0.0, 2.0, 0.0),
            motion: Linear(velocity: (0.5, 0.0, 0.0)))])";
    let model = model(text);
    let mut sim = Arch::Soa.build(&model, SimulationOptions::default());
    for _ in 0..180 {
        sim.step_frame().unwrap();
    }
    let v = mean_velocity(sim.as_ref());
    assert!(
        (v.x - 0.5).abs() < 0.05,
        "the body moves at {v}, the hook at 0.5 m/s along x"
    );
}

/// The flag's wind holds it out from the pole and makes it flap: its fly end rides higher and
/// farther from the pole than it hangs in still air, and keeps moving.
#[test]
fn the_flag_flies_in_its_wind_and_hangs_without_it() {
    let origin = SceneOrigin::builtin("flag").unwrap();
    let windy = load_scene(&origin).unwrap().model;
    let still = SceneModel {
        wind: None,
        ..windy.clone()
    };
    let fly_end = |model: &SceneModel| {
        let mut sim = Arch::Soa.build(model, SimulationOptions::default());
        let mut heights = Vec::new();
        let mut reach = 0.0;
        for frame in 0..360 {
            sim.step_frame().unwrap();
            let state = sim.state();
            // The fly end: the column of points farthest from the hoist (x index 17 of 18).
            let end: Vec<Vec3> = (0..12)
                .map(|row| Vec3::from(state.bodies[0].positions[17 + 18 * row]))
                .collect();
            let centre = end.iter().sum::<Vec3>() / end.len() as f32;
            if frame >= 120 {
                heights.push(centre.y);
                reach += Vec3::new(centre.x, 0.0, centre.z).length() / 240.0;
            }
        }
        let mean = heights.iter().sum::<f32>() / heights.len() as f32;
        let spread = heights.iter().map(|h| (h - mean).abs()).fold(0.0, f32::max);
        (mean, reach, spread)
    };
    let (windy_height, windy_reach, flapping) = fly_end(&windy);
    let (still_height, still_reach, _) = fly_end(&still);
    assert!(
        windy_height > still_height + 0.2,
        "the fly end rides at {windy_height} m in the wind, {still_height} m without"
    );
    assert!(
        windy_reach > still_reach + 0.3,
        "the fly end is {windy_reach} m from the pole in the wind, {still_reach} m without"
    );
    assert!(
        flapping > 0.02,
        "the fly end moves only {flapping} m up and down: no flapping"
    );
}

/// With a pull, a gusting wind and spring hooks at once, every architecture ends in the same
/// state to the bit (the pull and the air's change are applied in one order everywhere).
#[test]
fn every_architecture_agrees_with_a_pull_in_the_wind_on_spring_hooks() {
    use wobble_engine::collision::AttachmentHold;
    use wobble_engine::forces::Pull;

    let mut model = load_scene(&SceneOrigin::builtin("flag").unwrap()).unwrap().model;
    for attachment in &mut model.attachments {
        attachment.hold = AttachmentHold::Spring {
            stiffness: 20.0,
            damping: 0.05,
        };
        model.bodies[0].pinned[attachment.point] = false;
    }
    let pull = Pull {
        body: 0,
        point: 17 + 18 * 5,
        target: Vec3::new(0.9, 1.3, 0.4),
        stiffness: 4.0,
        damping: 0.05,
    };
    let hashes: Vec<String> = Arch::ALL
        .iter()
        .map(|&arch| {
            let mut sim = arch.build(&model, SimulationOptions::default());
            sim.set_pull(Some(pull)).unwrap();
            for _ in 0..60 {
                sim.step_frame().unwrap();
            }
            sim.state().hash().to_string()
        })
        .collect();
    assert!(hashes.iter().all(|h| h == &hashes[0]), "{:?}: {hashes:?}", Arch::ALL);
}
