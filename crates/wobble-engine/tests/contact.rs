//! Contacts against scene boxes: nothing ends a frame below a surface, the stairs body goes down
//! the stairs, the pusher plate moves its body.

use std::path::PathBuf;

use wobble_engine::ecs::Simulation;
use wobble_engine::scene::{SceneOrigin, load_scene, parse_scene};

fn scene(text: &str) -> Simulation {
    Simulation::new(
        &parse_scene(text, &SceneOrigin::File(PathBuf::from("contact.ron")))
            .expect("valid scene")
            .model,
    )
}

fn lowest_box_bottom(sim: &Simulation, radius: f32) -> f32 {
    sim.state()
        .bodies
        .iter()
        .flat_map(|b| b.positions.iter().map(|p| p[1] - radius))
        .fold(f32::INFINITY, f32::min)
}

#[test]
fn dropped_point_never_ends_below_the_ground() {
    let mut sim = scene(
        "Scene(bodies: [Body(shape: Points([(0.0, 2.0, 0.0)]), springs: Explicit([]), radius: 0.02, velocity: (0.5, -3.0, 0.0))],
         colliders: [Collider(center: (0.0, -0.5, 0.0), half_extents: (10.0, 0.5, 10.0))])",
    );
    for frame in 0..240 {
        sim.step_frame().unwrap();
        let bottom = lowest_box_bottom(&sim, 0.02);
        assert!(bottom >= -1e-5, "frame {frame}: point's box bottom at {bottom}");
    }
    let s = sim.state();
    assert!(
        (s.bodies[0].positions[0][1] - 0.02).abs() < 1e-4,
        "came to rest on the ground"
    );
}

#[test]
fn dropped_body_never_ends_below_the_ground() {
    let mut sim = scene(
        "Scene(bodies: [Body(shape: Lattice(counts: (6, 6, 6), spacing: 0.05), position: (0.0, 1.0, 0.0), velocity: (0.0, -2.0, 0.0))],
         colliders: [Collider(center: (0.0, -0.5, 0.0), half_extents: (10.0, 0.5, 10.0))])",
    );
    for frame in 0..240 {
        sim.step_frame().unwrap();
        let bottom = lowest_box_bottom(&sim, 0.025);
        assert!(bottom >= -1e-5, "frame {frame}: lowest box bottom at {bottom}");
    }
    let com = sim.metrics().center_of_mass;
    assert!(
        com.y > 0.025 && com.y < 0.2,
        "body should rest on the ground, centre of mass at {com}"
    );
}

#[test]
fn stairs_body_ends_lower_and_past_the_last_step() {
    let loaded = load_scene(&SceneOrigin::builtin("stairs").unwrap()).unwrap();
    let last_step_edge = loaded
        .model
        .colliders
        .iter()
        .filter(|c| c.name.starts_with("step"))
        .map(|c| c.center.x + c.half_extents.x)
        .fold(f32::NEG_INFINITY, f32::max);
    let mut sim = Simulation::new(&loaded.model);
    let start = sim.metrics().center_of_mass;
    for _ in 0..300 {
        sim.step_frame().unwrap();
    }
    let end = sim.metrics().center_of_mass;
    assert!(
        end.y < start.y - 0.5,
        "started at y = {}, ended at y = {}",
        start.y,
        end.y
    );
    let min_x = sim.state().bodies[0]
        .positions
        .iter()
        .map(|p| p[0])
        .fold(f32::INFINITY, f32::min);
    assert!(
        min_x > last_step_edge,
        "body's rearmost point at x = {min_x}, last step ends at x = {last_step_edge}"
    );
}

#[test]
fn pusher_plate_moves_the_body() {
    let loaded = load_scene(&SceneOrigin::builtin("pusher").unwrap()).unwrap();
    let mut sim = Simulation::new(&loaded.model);
    let start = sim.metrics().center_of_mass;
    for _ in 0..300 {
        sim.step_frame().unwrap();
    }
    let end = sim.metrics().center_of_mass;
    // The plate travels 1.75 m; the body ahead of it must travel most of that.
    assert!(end.x - start.x > 1.4, "body moved only {} m", end.x - start.x);
    assert!(end.y > 0.0, "and stays on the ground");
}

#[test]
fn rising_platform_lifts_the_body() {
    let mut sim = scene(
        "Scene(bodies: [Body(shape: Lattice(counts: (4, 4, 4), spacing: 0.05), position: (0.0, 0.2, 0.0))],
         colliders: [Collider(center: (0.0, 0.0, 0.0), half_extents: (1.0, 0.1, 1.0),
                     motion: Waypoints(points: [(0.5, (0.0, 0.0, 0.0)), (1.5, (0.0, 0.5, 0.0))]))])",
    );
    for _ in 0..120 {
        sim.step_frame().unwrap();
    }
    let com = sim.metrics().center_of_mass;
    // Platform top ends at y = 0.6; the body sits on it.
    assert!(com.y > 0.6, "centre of mass at {com}");
}

#[test]
fn body_dropped_on_another_rests_on_it() {
    let mut sim = scene(
        "Scene(bodies: [
            Body(name: \"bottom\", shape: Lattice(counts: (6, 6, 6), spacing: 0.05), position: (0.0, 0.13, 0.0)),
            Body(name: \"top\", shape: Lattice(counts: (4, 4, 4), spacing: 0.05), position: (0.0, 0.6, 0.0))],
         colliders: [Collider(center: (0.0, -0.5, 0.0), half_extents: (10.0, 0.5, 10.0))])",
    );
    for _ in 0..300 {
        sim.step_frame().unwrap();
    }
    let state = sim.state();
    let ys = |b: usize| state.bodies[b].positions.iter().map(|p| p[1]).collect::<Vec<f32>>();
    let bottom_top = ys(0).into_iter().fold(f32::NEG_INFINITY, f32::max);
    let top_bottom = ys(1).into_iter().fold(f32::INFINITY, f32::min);
    // Boxes of half extent 0.025 each: the centres of touching points are 0.05 apart.
    assert!(
        top_bottom > bottom_top + 0.05 - 0.01,
        "top body sank into the bottom one: {top_bottom} vs {bottom_top}"
    );
    assert!(
        sim.metrics().max_speed < 0.2,
        "and came to rest: {}",
        sim.metrics().max_speed
    );
}
