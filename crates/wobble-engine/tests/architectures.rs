//! Every architecture computes the same physics through the same formula functions, in the same
//! order for every point, so all of them must give bit-identical trajectories.

use std::path::PathBuf;

use wobble_engine::architectures::Arch;
use wobble_engine::diagnostics::SceneState;
use wobble_engine::ecs::SimulationOptions;
use wobble_engine::model::SceneModel;
use wobble_engine::scene::{BUILTIN_SCENES, SceneOrigin, load_scene, parse_scene};

fn run(arch: Arch, model: &SceneModel, frames: usize) -> (SceneState, Vec<(usize, u32)>) {
    let mut sim = arch.build(model, SimulationOptions::default());
    let mut per_frame = Vec::new();
    for _ in 0..frames {
        let report = sim.step_frame().unwrap_or_else(|e| panic!("{arch}: {e}"));
        per_frame.push((report.springs, report.contacts));
    }
    (sim.state(), per_frame)
}

/// Every vector's bit patterns.
fn bits(vectors: &[[f32; 3]]) -> impl Iterator<Item = [u32; 3]> + '_ {
    vectors.iter().map(|v| v.map(f32::to_bits))
}

fn assert_all_architectures_agree(name: &str, model: &SceneModel, frames: usize) {
    let (reference, reference_counts) = run(Arch::Ecs, model, frames);
    for arch in Arch::ALL {
        let (state, counts) = run(arch, model, frames);
        assert_eq!(
            counts, reference_counts,
            "{name}: springs or contacts per frame differ between {arch} and ecs"
        );
        assert_eq!(state.bodies.len(), reference.bodies.len(), "{name}: {arch}");
        for (b, (got, want)) in state.bodies.iter().zip(&reference.bodies).enumerate() {
            // Bits, not `==`: that would take -0 for +0 and never match a NaN.
            let first = bits(&got.positions)
                .zip(bits(&want.positions))
                .position(|(g, w)| g != w);
            assert!(
                first.is_none(),
                "{name}: body {b}, point {first:?}: {arch} differs from ecs after {frames} frames"
            );
            assert!(
                bits(&got.velocities).eq(bits(&want.velocities)),
                "{name}: body {b}: {arch} velocities differ from ecs"
            );
        }
        assert_eq!(state.frame, reference.frame, "{name}: {arch}");
    }
}

#[test]
fn every_builtin_scene_is_bit_identical_in_every_architecture_over_300_frames() {
    for builtin in BUILTIN_SCENES {
        let loaded = load_scene(&SceneOrigin::Builtin(builtin)).unwrap();
        assert_all_architectures_agree(builtin.name, &loaded.model, 300);
    }
}

#[test]
fn every_topology_is_bit_identical_in_every_architecture() {
    let points: Vec<String> = (0..216)
        .map(|i| {
            let (x, y, z) = (i % 6, (i / 6) % 6, i / 36);
            let jitter = ((i * 7919) % 13) as f32 * 0.001;
            format!(
                "({}, {}, {})",
                x as f32 * 0.05 + jitter,
                y as f32 * 0.05 + 0.3,
                z as f32 * 0.05 - jitter
            )
        })
        .collect();
    let shape = format!("Points([{}])", points.join(", "));
    let cloth = "Cloth(counts: (10, 10), spacing: 0.05)".to_string();
    let cases = [
        ("MeshEdges", cloth.clone()),
        ("MeshBending", cloth),
        ("ClosestPoints(radius: 0.075)", shape.clone()),
        ("NearestNeighbours(k: 12)", shape.clone()),
        ("FixedRadius(radius: 0.09)", shape.clone()),
        ("FixedNearest(k: 16)", shape.clone()),
        ("Explicit([(0, 1), (1, 2), (2, 3), (5, 17), (100, 101)])", shape),
    ];
    for (springs, shape) in cases {
        let text = format!(
            "Scene(bodies: [Body(shape: {shape}, springs: {springs}, velocity: (0.3, -1.0, 0.1), pinned: [3]),
                            Body(shape: Lattice(counts: (4, 4, 4), spacing: 0.05), position: (0.1, 0.9, 0.05))],
                   colliders: [Collider(center: (0.0, -0.5, 0.0), half_extents: (5.0, 0.5, 5.0)),
                               Collider(center: (0.6, 0.1, 0.0), half_extents: (0.1, 0.1, 0.5), motion: Oscillate(amplitude: (0.2, 0.0, 0.0), period: 1.5))])"
        );
        let model = parse_scene(&text, &SceneOrigin::File(PathBuf::from("topology.ron")))
            .unwrap()
            .model;
        assert_all_architectures_agree(springs, &model, 120);
    }
}

#[test]
fn large_bodies_take_the_parallel_paths_and_still_agree() {
    // 1,728 points: above every parallel threshold (per-point systems, packed chunks, the packed
    // neighbour rebuild), on the test process's pool of one thread per core.
    for springs in [
        "NearestNeighbours(k: 16)",
        "ClosestPoints(radius: 0.08)",
        "FixedNearest(k: 20)",
    ] {
        let text = format!(
            "Scene(bodies: [Body(shape: Lattice(counts: (12, 12, 12), spacing: 0.05), position: (0.0, 0.4, 0.0), springs: {springs}, stiffness: 40.0),
                            Body(shape: Lattice(counts: (12, 12, 12), spacing: 0.05), position: (0.1, 1.1, 0.0), stiffness: 40.0)],
                   colliders: [Collider(center: (0.0, -0.5, 0.0), half_extents: (5.0, 0.5, 5.0))])"
        );
        let model = parse_scene(&text, &SceneOrigin::File(PathBuf::from("large.ron")))
            .unwrap()
            .model;
        assert_all_architectures_agree(springs, &model, 40);
    }
}

#[test]
fn a_field_of_boxes_takes_the_broad_phase_and_still_agrees() {
    // 48 small pillars (above the broad phase's threshold), two of them moving, the ground, and
    // two bodies falling onto them and onto each other.
    let mut colliders = vec!["Collider(center: (0.0, -0.5, 0.0), half_extents: (5.0, 0.5, 5.0))".to_string()];
    for i in 0..48 {
        let (x, z) = ((i % 8) as f32 * 0.12 - 0.42, (i / 8) as f32 * 0.12 - 0.3);
        let h = 0.02 + 0.01 * (i % 5) as f32;
        let motion = if i % 23 == 5 {
            ", motion: Oscillate(amplitude: (0.0, 0.05, 0.0), period: 0.4)"
        } else {
            ""
        };
        colliders.push(format!(
            "Collider(center: ({x}, {h}, {z}), half_extents: (0.03, {h}, 0.03){motion})"
        ));
    }
    let text = format!(
        "Scene(bodies: [Body(shape: Lattice(counts: (10, 6, 10), spacing: 0.05), position: (0.0, 0.3, 0.0), radius: 0.02, stiffness: 40.0, friction: 0.4),
                        Body(shape: Lattice(counts: (8, 6, 8), spacing: 0.05), position: (0.05, 0.62, 0.0), radius: 0.02, stiffness: 40.0)],
               colliders: [{}])",
        colliders.join(", ")
    );
    let model = parse_scene(&text, &SceneOrigin::File(PathBuf::from("field.ron")))
        .unwrap()
        .model;
    assert!(model.colliders.len() >= wobble_engine::collision::BROAD_PHASE_FROM_BOXES);
    let (_, counts) = run(Arch::Soa, &model, 90);
    assert!(
        counts.iter().any(|&(_, contacts)| contacts > 200),
        "the bodies land on the pillars"
    );
    assert_all_architectures_agree("field of boxes", &model, 90);
}

#[test]
fn shaped_colliders_moving_and_turning_agree_in_every_architecture() {
    use glam::{Quat, Vec3};
    use wobble_engine::collision::{ColliderMotion, SceneShapeCollider, Shape};

    // A small body and a large one (the packed architecture's parallel pieces) fall onto a
    // tilted plane, a ball, a turning capsule and a swinging, spinning box; one pinned point.
    let text = "Scene(bodies: [Body(shape: Lattice(counts: (5, 5, 5), spacing: 0.05), position: (0.3, 0.5, 0.0), friction: 0.6, pinned: [7]),
                               Body(shape: Lattice(counts: (12, 12, 12), spacing: 0.05), position: (-0.3, 0.9, 0.1), stiffness: 40.0)])";
    let mut model = parse_scene(text, &SceneOrigin::File(PathBuf::from("shapes.ron")))
        .unwrap()
        .model;
    model.shaped_colliders = vec![
        SceneShapeCollider::fixed(
            "slope",
            Shape::Plane,
            Vec3::new(0.0, -0.2, 0.0),
            Quat::from_rotation_z(0.3),
            0.5,
        ),
        SceneShapeCollider::fixed(
            "ball",
            Shape::Sphere { radius: 0.15 },
            Vec3::new(0.3, 0.1, 0.0),
            Quat::IDENTITY,
            0.8,
        ),
        SceneShapeCollider {
            spin: Vec3::new(0.0, 3.0, 0.0),
            ..SceneShapeCollider::fixed(
                "fan",
                Shape::Capsule {
                    half_length: 0.3,
                    radius: 0.05,
                },
                Vec3::new(-0.3, 0.2, 0.1),
                Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
                0.4,
            )
        },
        SceneShapeCollider {
            spin: Vec3::new(1.0, 0.0, 2.0),
            motion: ColliderMotion::Oscillate {
                amplitude: Vec3::new(0.1, 0.05, 0.0),
                period: 0.7,
            },
            ..SceneShapeCollider::fixed(
                "paddle",
                Shape::Cuboid {
                    half_extents: Vec3::new(0.2, 0.02, 0.1),
                },
                Vec3::new(-0.2, 0.45, 0.0),
                Quat::from_rotation_y(0.4),
                0.7,
            )
        },
    ];
    assert_all_architectures_agree("shaped colliders", &model, 90);
    // The bodies came to the slope and none passed into it.
    let (state, _) = run(Arch::Soa, &model, 90);
    let slope = model.shaped_colliders[0].at_time(0.0);
    let distances: Vec<f32> = state
        .bodies
        .iter()
        .flat_map(|b| b.positions.iter())
        .map(|&p| slope.surface_at::<f32>(Vec3::from(p).into()).0)
        .collect();
    let lowest = distances.iter().copied().fold(f32::INFINITY, f32::min);
    assert!(
        (0.0..0.03).contains(&lowest),
        "the lowest point is {lowest} m from the slope"
    );
}
