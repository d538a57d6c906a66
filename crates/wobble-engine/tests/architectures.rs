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
    use wobble_engine::collision::{ColliderMotion, ColliderTurning, SceneShapeCollider, Shape};

    // A small body and a large one (the packed architecture's parallel pieces) fall onto a
    // tilted plane, a ball turning through waypoints, a capsule spinning up and a moving box
    // swinging about its axis; one pinned point.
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
        SceneShapeCollider {
            turning: ColliderTurning::Waypoints {
                points: vec![
                    (0.2, Quat::IDENTITY),
                    (0.8, Quat::from_rotation_z(-1.5)),
                    (1.2, Quat::from_rotation_x(0.7)),
                ],
                repeat: true,
            },
            ..SceneShapeCollider::fixed(
                "ball",
                Shape::Sphere { radius: 0.15 },
                Vec3::new(0.3, 0.1, 0.0),
                Quat::IDENTITY,
                0.8,
            )
        },
        SceneShapeCollider {
            turning: ColliderTurning::Spin {
                angular_velocity: Vec3::new(0.0, 3.0, 0.0),
                start: 0.1,
                ramp: 0.5,
            },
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
            turning: ColliderTurning::Swing {
                axis: Vec3::new(0.6, 0.0, 0.8),
                amplitude: 0.9,
                period: 0.6,
            },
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
    let slope = model.shaped_colliders[0].over_step(0.0, model.step_time());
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

#[test]
fn a_collider_driven_from_outside_every_frame_agrees_in_every_architecture_and_carries_a_body() {
    use glam::{Quat, Vec3};
    use wobble_engine::collision::{DriveError, Pose, SceneShapeCollider, Shape};

    // A body rests on a tray; from the API the tray is lifted and turned a little every frame,
    // as a game would set a kinematic object's transform, after `still` frames at rest (where
    // an architecture may keep the still tray's pose from step to step).
    let text = "Scene(bodies: [Body(shape: Lattice(counts: (4, 4, 4), spacing: 0.05), position: (0.0, 0.3, 0.0), friction: 0.9)])";
    let mut model = parse_scene(text, &SceneOrigin::File(PathBuf::from("tray.ron")))
        .unwrap()
        .model;
    let tray = Shape::Cuboid {
        half_extents: Vec3::new(0.4, 0.02, 0.4),
    };
    model.shaped_colliders = vec![SceneShapeCollider::fixed("tray", tray, Vec3::ZERO, Quat::IDENTITY, 0.9)];
    let pose_at_frame = |frame: usize| {
        let t = frame as f32 / 60.0;
        Pose::new(Vec3::new(0.0, 0.3 * t, 0.0), Quat::from_rotation_y(0.8 * t))
    };
    let (still, driven) = (9, 120);
    let mut finals = Vec::new();
    for arch in Arch::ALL {
        let mut sim = arch.build(&model, SimulationOptions::default());
        for frame in 1..=still + driven {
            if frame > still {
                sim.drive_shaped_collider(0, pose_at_frame(frame - still)).unwrap();
            }
            sim.step_frame().unwrap_or_else(|e| panic!("{arch}: {e}"));
        }
        // The collider ends the frames where it was driven.
        let end = sim.shaped_colliders()[0].pose_at(sim.time() as f32);
        assert!(
            (end.position - pose_at_frame(driven).position).length() < 1e-4,
            "{arch}: {end:?}"
        );
        assert_eq!(
            sim.drive_shaped_collider(1, Pose::IDENTITY),
            Err(DriveError::NoSuchCollider { index: 1, count: 1 })
        );
        let bad = Pose::new(Vec3::new(f32::NAN, 0.0, 0.0), Quat::IDENTITY);
        assert!(matches!(
            sim.drive_shaped_collider(0, bad),
            Err(DriveError::BadPose { .. })
        ));
        finals.push((arch, sim.state()));
    }
    let (_, reference) = &finals[0];
    for (arch, state) in &finals {
        let same = bits(&state.bodies[0].positions).eq(bits(&reference.bodies[0].positions))
            && bits(&state.bodies[0].velocities).eq(bits(&reference.bodies[0].velocities));
        assert!(same, "{arch} differs from {}", finals[0].0);
    }
    // The body went up with the tray (0.6 m in 2 s) and turned with it.
    let positions = &reference.bodies[0].positions;
    let centre = positions.iter().map(|&p| Vec3::from(p)).sum::<Vec3>() / positions.len() as f32;
    assert!(centre.y > 0.6, "the body's centre is at {centre}");
    let corner = Vec3::from(positions[0]) - centre;
    let angle = corner.z.atan2(corner.x) - (-0.025f32).atan2(-0.025);
    let turned = (-angle).rem_euclid(std::f32::consts::TAU);
    assert!((turned - 1.6).abs() < 0.1, "turned by {turned} rad, the tray by 1.6");
}

#[test]
fn points_attached_to_turning_colliders_agree_in_every_architecture_and_stay_in_place() {
    use glam::Vec3;

    // A cloth hung from a swinging, turning bar by its pinned edge, and a lattice whose top
    // layer is fixed to a box that slides away; both bodies fall under gravity otherwise.
    let text = r#"Scene(
        bodies: [
            Body(shape: Cloth(counts: (8, 6), spacing: 0.05), position: (0.0, 1.0, 0.0),
                 pinned_region: Region(min: (-1.0, 0.9, -0.13), max: (1.0, 1.1, -0.12)), attached_to: "bar"),
            Body(shape: Lattice(counts: (4, 4, 4), spacing: 0.05), position: (1.0, 0.5, 0.0),
                 pinned_region: Region(min: (0.0, 0.57, -1.0), max: (2.0, 0.6, 1.0)), attached_to: "slider"),
        ],
        colliders: [Collider(name: "slider", center: (1.0, 0.7, 0.0), half_extents: (0.2, 0.05, 0.2),
                             motion: Linear(velocity: (0.3, 0.1, 0.0)))],
        shaped_colliders: [
            ShapedCollider(name: "bar", shape: Capsule(half_length: 0.3, radius: 0.01), position: (0.0, 1.02, -0.125),
                           rotation: AxisAngle(axis: (0.0, 0.0, 1.0), degrees: 90.0),
                           turning: Spin(angular_velocity: (0.0, 2.0, 0.0), ramp: 0.5),
                           motion: Oscillate(amplitude: (0.0, 0.1, 0.0), period: 1.5)),
        ],
    )"#;
    let model = parse_scene(text, &SceneOrigin::File(PathBuf::from("attached.ron")))
        .unwrap()
        .model;
    assert_eq!(
        model.attachments.len(),
        8 + 16,
        "the cloth's edge and the lattice's top layer"
    );
    assert_all_architectures_agree("attached points", &model, 120);
    // Every attached point is where its place on the collider is, at the end of each frame.
    let mut sim = Arch::Soa.build(&model, SimulationOptions::default());
    for frame in 1..=120 {
        sim.step_frame().unwrap();
        let (state, t) = (sim.state(), sim.time() as f32);
        for a in &model.attachments {
            let want = a.position_at(&model.colliders, &model.shaped_colliders, t).unwrap();
            let got = Vec3::from(state.bodies[a.body].positions[a.point]);
            assert!(
                (got - want).length() < 1e-4,
                "frame {frame}: body {} point {} at {got}, its place at {want}",
                a.body,
                a.point
            );
        }
    }
    // The cloth hangs from the bar: its free edge is below the pinned one.
    let state = sim.state();
    let lowest = state.bodies[0]
        .positions
        .iter()
        .map(|p| p[1])
        .fold(f32::INFINITY, f32::min);
    assert!(lowest < 0.95, "the cloth's lowest point is at {lowest}");
}

#[test]
fn pushes_change_momentum_by_their_impulse_in_every_architecture() {
    use glam::Vec3;
    use wobble_engine::forces::{NoSuchPoint, PointSet, Push, PushError, PushKind};

    // Two bodies floating free (no gravity, no colliders), and a third held by a pinned point.
    let text = "Scene(gravity: (0.0, 0.0, 0.0),
                      bodies: [Body(shape: Lattice(counts: (4, 4, 4), spacing: 0.05)),
                               Body(shape: Lattice(counts: (3, 3, 3), spacing: 0.05), position: (1.0, 0.0, 0.0)),
                               Body(shape: Lattice(counts: (3, 3, 3), spacing: 0.05), position: (-1.0, 0.0, 0.0), pinned: [4])])";
    let model = parse_scene(text, &SceneOrigin::File(PathBuf::from("pushes.ron")))
        .unwrap()
        .model;
    let frame_time = model.frame_time;
    let pushes = [
        Push {
            points: PointSet::Body(1),
            kind: PushKind::Impulse(Vec3::new(0.2, 0.0, -0.1)),
        },
        Push {
            points: PointSet::Point { body: 0, point: 63 },
            kind: PushKind::Force(Vec3::new(0.0, 3.0, 0.0)),
        },
        Push {
            points: PointSet::Region {
                body: 0,
                min: Vec3::splat(-1.0),
                max: Vec3::new(1.0, 1.0, 0.0),
            },
            kind: PushKind::Impulse(Vec3::new(0.0, 0.0, 0.05)),
        },
    ];
    let mut finals = Vec::new();
    for arch in Arch::ALL {
        let mut sim = arch.build(&model, SimulationOptions::default());
        let mut expected = Vec3::ZERO;
        for (k, push) in pushes.iter().enumerate() {
            sim.push(*push).unwrap();
            sim.step_frame().unwrap();
            expected += match push.kind {
                PushKind::Impulse(j) => j,
                PushKind::Force(f) => f * frame_time,
            };
            // The springs act within each body: the momentum is what the pushes gave.
            let momentum = sim.metrics().momentum;
            assert!(
                (momentum - expected).length() < 2e-3 * expected.length().max(0.1),
                "{arch}, push {k}: momentum {momentum}, pushes gave {expected}"
            );
        }
        assert!(matches!(
            sim.push(Push {
                points: PointSet::Point { body: 1, point: 27 },
                kind: PushKind::Impulse(Vec3::X),
            }),
            Err(PushError::NoSuchPoint(NoSuchPoint { body: 1, point: 27, .. }))
        ));
        assert!(matches!(
            sim.push(Push {
                points: PointSet::Body(0),
                kind: PushKind::Force(Vec3::new(f32::NAN, 0.0, 0.0)),
            }),
            Err(PushError::NotFinite(_))
        ));
        // A pinned point takes no part in a push on its body; the others move.
        let held = sim.state().bodies[2].clone();
        sim.push(Push {
            points: PointSet::Body(2),
            kind: PushKind::Impulse(Vec3::new(0.0, 0.1, 0.0)),
        })
        .unwrap();
        for _ in 0..20 {
            sim.step_frame().unwrap();
        }
        let state = sim.state();
        assert_eq!(
            state.bodies[2].positions[4], held.positions[4],
            "{arch}: the pinned point moved"
        );
        assert!(state.bodies[2].positions[0][1] > held.positions[0][1] + 1e-3, "{arch}");
        finals.push((arch, state));
    }
    let (_, reference) = &finals[0];
    for (arch, state) in &finals {
        for (b, body) in state.bodies.iter().enumerate() {
            let same = bits(&body.positions).eq(bits(&reference.bodies[b].positions))
                && bits(&body.velocities).eq(bits(&reference.bodies[b].velocities));
            assert!(same, "{arch}: body {b} differs from {}", finals[0].0);
        }
    }
}
