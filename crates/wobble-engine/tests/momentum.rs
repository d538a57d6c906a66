//! With no gravity and no contact, internal spring forces are equal and opposite, so every
//! topology keeps the body's total momentum (to rounding).

use std::path::PathBuf;

use glam::Vec3;
use wobble_engine::ecs::Simulation;
use wobble_engine::scene::{SceneOrigin, parse_scene};

/// A small jittered lattice with a swirl of velocities, as RON points.
fn jittered_points(n: usize, spacing: f32) -> (String, Vec<Vec3>) {
    let mut points = Vec::new();
    let mut state = 12345u32;
    let mut rand = move || {
        state = state.wrapping_mul(1664525).wrapping_add(1013904223);
        (state >> 8) as f32 / (1u32 << 24) as f32 - 0.5
    };
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = Vec3::new(x as f32, y as f32, z as f32) * spacing
                    + Vec3::new(rand(), rand(), rand()) * (0.3 * spacing);
                points.push(p);
            }
        }
    }
    let text = points
        .iter()
        .map(|p| format!("({}, {}, {})", p.x, p.y, p.z))
        .collect::<Vec<_>>()
        .join(", ");
    (text, points)
}

fn momentum_drift(springs: &str, rest: &str, shape: &str) -> (f32, f32) {
    let text = format!(
        "Scene(gravity: (0.0, 0.0, 0.0), bodies: [Body(shape: {shape}, springs: {springs}, rest_length: {rest},
            velocity: (0.3, -0.2, 0.1), mass: 0.01, stiffness: 80.0, damping: 0.05)])"
    );
    let loaded = parse_scene(&text, &SceneOrigin::File(PathBuf::from("momentum.ron"))).expect("valid scene");
    let mut sim = Simulation::new(&loaded.model);
    // Give every point a different velocity so that damping works too.
    {
        use wobble_engine::ecs::components::{BodyMember, Velocity};
        let world = sim.world_mut();
        let mut q = world.query::<(&BodyMember, &mut Velocity)>();
        for (member, mut v) in q.iter_mut(world) {
            let i = member.index as f32;
            v.0 += Vec3::new((i * 0.37).sin(), (i * 0.11).cos(), (i * 0.73).sin()) * 0.5;
        }
    }
    let start = sim.metrics().momentum;
    let mut scale: f32 = 0.0;
    for _ in 0..120 {
        sim.step_frame().expect("finite");
        scale = scale.max(sim.metrics().kinetic_energy.sqrt() as f32);
    }
    let end = sim.metrics().momentum;
    ((end - start).length(), start.length().max(scale))
}

#[test]
fn every_topology_conserves_momentum() {
    let (points, _) = jittered_points(6, 0.05);
    let points_shape = format!("Points([{points}])");
    let cloth = "Cloth(counts: (10, 10), spacing: 0.05)";
    let cases = [
        ("MeshEdges", "Initial", cloth.to_string()),
        ("MeshBending", "Constant(0.04)", cloth.to_string()),
        ("ClosestPoints(radius: 0.075)", "Initial", points_shape.clone()),
        ("ClosestPoints(radius: 0.075)", "Constant(0.05)", points_shape.clone()),
        ("NearestNeighbours(k: 12)", "Constant(0.05)", points_shape.clone()),
        ("NearestNeighbours(k: 12)", "Initial", points_shape.clone()),
        ("FixedRadius(radius: 0.09)", "Constant(0.045)", points_shape.clone()),
        ("FixedNearest(k: 16)", "Initial", points_shape.clone()),
        (
            "Explicit([(0, 1), (1, 2), (2, 3), (0, 3), (5, 17), (100, 101)])",
            "Constant(0.02)",
            points_shape.clone(),
        ),
    ];
    for (springs, rest, shape) in cases {
        let (drift, scale) = momentum_drift(springs, rest, &shape);
        assert!(
            drift <= 2e-5 * scale.max(1e-3),
            "{springs} / {rest}: momentum changed by {drift} (scale {scale})"
        );
    }
}

#[test]
fn soft_soft_contact_conserves_momentum() {
    let loaded = wobble_engine::scene::load_scene(&SceneOrigin::builtin("two_bodies").unwrap()).unwrap();
    let mut sim = Simulation::new(&loaded.model);
    let start = sim.metrics().momentum;
    let mut touched = 0;
    for _ in 0..90 {
        touched += sim.step_frame().unwrap().contacts;
    }
    assert!(touched > 0, "the bodies never touched");
    let drift = (sim.metrics().momentum - start).length();
    assert!(drift < 1e-5, "momentum changed by {drift}");
    // And the collision did something: kinetic energy was lost (inelastic contact).
    assert!(sim.metrics().kinetic_energy < 0.9 * 2.31);
}
