//! Collision layers: a body goes through the colliders and bodies it does not meet exactly as if
//! they were not there, in every architecture, and the `layers` scene does what it says.

use std::path::PathBuf;

use wobble_engine::architectures::Arch;
use wobble_engine::diagnostics::SceneState;
use wobble_engine::ecs::SimulationOptions;
use wobble_engine::model::SceneModel;
use wobble_engine::scene::{SceneOrigin, load_scene, parse_scene};

fn model(text: &str) -> SceneModel {
    parse_scene(text, &SceneOrigin::File(PathBuf::from("layers.ron")))
        .unwrap_or_else(|e| panic!("{e}"))
        .model
}

fn run(arch: Arch, model: &SceneModel, frames: usize) -> SceneState {
    let mut sim = arch.build(model, SimulationOptions::default());
    for _ in 0..frames {
        sim.step_frame().unwrap_or_else(|e| panic!("{arch}: {e}"));
    }
    sim.state()
}

/// Every position and velocity bit of body `b`.
fn body_bits(state: &SceneState, b: usize) -> Vec<u32> {
    let body = &state.bodies[b];
    body.positions
        .iter()
        .chain(&body.velocities)
        .flat_map(|v| v.map(f32::to_bits))
        .collect()
}

fn centre(state: &SceneState, b: usize) -> glam::Vec3 {
    let points = &state.bodies[b].positions;
    points.iter().map(|&p| glam::Vec3::from(p)).sum::<glam::Vec3>() / points.len() as f32
}

fn lowest(state: &SceneState, b: usize) -> f32 {
    state.bodies[b]
        .positions
        .iter()
        .map(|p| p[1])
        .fold(f32::INFINITY, f32::min)
}

/// A field of 20 posts (boxes) and 20 balls (shaped colliders), enough for both broad phases,
/// over a floor, and a body above it given `layers` (a body field or nothing).
fn field(layers: &str, with_balls: bool, with_posts: bool) -> String {
    let mut boxes = Vec::new();
    let mut balls = Vec::new();
    for i in 0..20 {
        let (x, z) = ((i % 5) as f32 * 0.12 - 0.24, (i / 5) as f32 * 0.12 - 0.18);
        if with_posts {
            boxes.push(format!(
                "Collider(center: ({x}, 0.1, {z}), half_extents: (0.02, 0.1, 0.02), layers: [\"posts\"])"
            ));
        }
        if with_balls {
            balls.push(format!(
                "ShapedCollider(shape: Sphere(radius: 0.03), position: ({}, 0.25, {}), layers: [\"balls\"])",
                x + 0.06,
                z + 0.06
            ));
        }
    }
    format!(
        "Scene(substeps: 4, bodies: [Body(shape: Lattice(counts: (8, 4, 8), spacing: 0.05), position: (0.0, 0.5, 0.0), \
         stiffness: 80.0, friction: 0.5, {layers})], colliders: [{}], \
         shaped_colliders: [ShapedCollider(shape: Plane(normal: (0.0, 1.0, 0.0), offset: 0.0)), {}])",
        boxes.join(", "),
        balls.join(", ")
    )
}

/// A body that ignores the balls falls through the field exactly as if they were absent, and
/// one that ignores the posts as if those were: to the bit, in every architecture (the packed
/// architecture through each body's own broad phases, the others point by point).
#[test]
fn ignored_colliders_are_as_if_absent_to_the_bit_in_every_architecture() {
    let cases = [
        ("collides_with: [\"posts\"]", true, true, false, true),
        (
            "layers: [\"body\"], collides_with: [\"balls\"]",
            true,
            true,
            true,
            false,
        ),
    ];
    for (layers, balls, posts, balls_alone, posts_alone) in cases {
        let filtered = model(&field(layers, balls, posts));
        let without = model(&field("", balls_alone, posts_alone));
        let reference = run(Arch::Ecs, &without, 60);
        assert!(
            lowest(&reference, 0) < 0.45,
            "{layers}: the body never reached the field"
        );
        for arch in Arch::ALL {
            let state = run(arch, &filtered, 60);
            assert!(
                body_bits(&state, 0) == body_bits(&reference, 0),
                "{layers}: {arch} differs from the scene without the ignored colliders"
            );
        }
    }
}

/// The same field with every collider met: the filter is not what makes the runs agree (the
/// balls and posts do change the fall).
#[test]
fn the_colliders_a_body_meets_change_its_fall() {
    let every = run(Arch::Soa, &model(&field("", true, true)), 60);
    let no_balls = run(Arch::Soa, &model(&field("", false, true)), 60);
    assert!(body_bits(&every, 0) != body_bits(&no_balls, 0));
}

/// Two bodies thrown at each other that are not in a layer the other collides with pass through
/// each other exactly as two bodies that collide with no body at all; in layers that meet, they
/// collide.
#[test]
fn bodies_in_layers_that_do_not_meet_pass_through_each_other() {
    let pair = |left: &str, right: &str| {
        format!(
            "Scene(gravity: (0.0, 0.0, 0.0), bodies: [\
             Body(shape: Lattice(counts: (4, 4, 4), spacing: 0.05), position: (-0.3, 0.0, 0.0), velocity: (1.5, 0.0, 0.0), {left}), \
             Body(shape: Sphere(radius: 0.1, spacing: 0.05), position: (0.3, 0.02, 0.0), velocity: (-1.5, 0.0, 0.0), {right})])"
        )
    };
    let phantoms = model(&pair(
        "layers: [\"a\"], collides_with: [\"world\"]",
        "layers: [\"b\"], collides_with: [\"world\"]",
    ));
    let apart = model(&pair("collide_with_bodies: false", "collide_with_bodies: false"));
    let meeting = model(&pair("layers: [\"a\"], collides_with: [\"b\"]", "layers: [\"b\"]"));
    let reference = run(Arch::Ecs, &apart, 40);
    assert!(centre(&reference, 0).x > centre(&reference, 1).x, "they never crossed");
    for arch in Arch::ALL {
        let state = run(arch, &phantoms, 40);
        for b in 0..2 {
            assert!(body_bits(&state, b) == body_bits(&reference, b), "{arch}: body {b}");
        }
        let met = run(arch, &meeting, 40);
        assert!(
            centre(&met, 0).x < centre(&met, 1).x,
            "{arch}: bodies in layers that meet passed through each other"
        );
    }
}

/// The built-in `layers` scene: the solid body rests on the shelf, the ghost falls through it to
/// the floor, the phantoms cross each other in the air and land on the floor.
#[test]
fn the_layers_scene_shows_each_filter() {
    let model = load_scene(&SceneOrigin::builtin("layers").unwrap()).unwrap().model;
    let names: Vec<&str> = model.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["solid", "ghost", "phantom left", "phantom right"]);
    let state = run(Arch::Soa, &model, 150);
    let shelf_top = 0.47;
    assert!(lowest(&state, 0) > shelf_top - 0.01, "solid: {}", lowest(&state, 0));
    assert!(
        lowest(&state, 1) < 0.05 && centre(&state, 1).y < 0.2,
        "ghost: {}",
        centre(&state, 1)
    );
    assert!(
        centre(&state, 2).x > 0.3 && centre(&state, 3).x < -0.3,
        "phantoms: {} and {}",
        centre(&state, 2),
        centre(&state, 3)
    );
    for b in 2..4 {
        assert!(
            lowest(&state, b) > -0.01 && lowest(&state, b) < 0.05,
            "phantom {b} is not on the floor"
        );
    }
}

/// Layer names: every distinct name is one of 32 bits; an empty name, or a 33rd name, is refused
/// naming the field.
#[test]
fn bad_layer_names_are_refused_naming_the_field() {
    let scene =
        |layers: &str| format!("Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1), {layers})])");
    let refused = |text: &str| match parse_scene(text, &SceneOrigin::File(PathBuf::from("bad.ron"))) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    };
    let message = refused(&scene("layers: [\"\"]"));
    assert!(
        message.contains("bodies[0].layers") && message.contains("empty"),
        "{message}"
    );
    let many: Vec<String> = (0..33).map(|i| format!("\"layer{i}\"")).collect();
    let message = refused(&scene(&format!("collides_with: [{}]", many.join(", "))));
    assert!(
        message.contains("bodies[0].collides_with") && message.contains("layer32") && message.contains("32"),
        "{message}"
    );
    let fine: Vec<String> = (0..32).map(|i| format!("\"layer{i}\"")).collect();
    let accepted = model(&scene(&format!(
        "layers: [\"layer31\"], collides_with: [{}]",
        fine.join(", ")
    )));
    let layers = accepted.bodies[0].settings.layers;
    assert_eq!((layers.memberships, layers.filter), (1 << 0, u32::MAX));
}
