//! Every built-in scene loads without warnings and runs 300 frames without error.

use wobble_engine::ecs::Simulation;
use wobble_engine::scene::{BUILTIN_SCENES, SceneOrigin, load_scene};

#[test]
fn every_builtin_scene_runs_300_frames() {
    for builtin in BUILTIN_SCENES {
        let loaded = load_scene(&SceneOrigin::Builtin(builtin)).unwrap_or_else(|e| panic!("{}: {e}", builtin.name));
        assert!(loaded.warnings.is_empty(), "{}: {:?}", builtin.name, loaded.warnings);
        let mut sim = Simulation::new(&loaded.model);
        for _ in 0..300 {
            sim.step_frame().unwrap_or_else(|e| panic!("{}: {e}", builtin.name));
        }
        let m = sim.metrics();
        assert!(
            m.min_y > -10.0 || builtin.name == "two_bodies",
            "{}: fell through the floor: {m:?}",
            builtin.name
        );
    }
}

#[test]
fn dynamic_topologies_rebuild_springs_every_frame() {
    let loaded = load_scene(&SceneOrigin::builtin("nearest_update").unwrap()).unwrap();
    let mut sim = Simulation::new(&loaded.model);
    let initial = sim.spring_count();
    let mut counts = vec![initial];
    for _ in 0..60 {
        counts.push(sim.step_frame().unwrap().springs);
    }
    // Landing squashes the body, which changes who is nearest to whom.
    assert!(
        counts.iter().any(|&c| c != initial),
        "spring count never changed: {counts:?}"
    );
}

#[test]
fn the_rust_constructors_give_the_scene_file_defaults() {
    use wobble_engine::scene::format::{BodyDesc, ShapeDesc};
    use wobble_engine::scene::{SceneFile, SceneOrigin, parse_scene_file};
    let origin = SceneOrigin::File("defaults.ron".into());
    let parsed = parse_scene_file(
        "Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1))])",
        &origin,
    )
    .unwrap();
    let mut built = SceneFile::empty();
    built.bodies.push(BodyDesc::new(ShapeDesc::Lattice {
        counts: (2, 2, 2),
        spacing: 0.1,
    }));
    assert_eq!(built, parsed);
}

/// No point of a built-in scene with shaped colliders ever ends a frame inside one of them: its
/// centre stays at least its radius from each surface (less a rounding allowance), at the
/// collider's pose at the end of the frame. Pinned points (held in space, or attached to a
/// collider) go where their pins take them and are left out, as are the colliders a point's
/// body does not meet (its collision layers).
#[test]
fn no_point_ends_a_frame_inside_a_shaped_collider() {
    use wobble_engine::architectures::Arch;
    use wobble_engine::ecs::SimulationOptions;

    for builtin in BUILTIN_SCENES {
        let model = load_scene(&SceneOrigin::Builtin(builtin)).unwrap().model;
        if model.shaped_colliders.is_empty() {
            continue;
        }
        let radii: Vec<f32> = model.bodies.iter().flat_map(|b| b.radii.iter().copied()).collect();
        let pinned: Vec<bool> = model.bodies.iter().flat_map(|b| b.pinned.iter().copied()).collect();
        let layers: Vec<_> = (model.bodies.iter())
            .flat_map(|b| std::iter::repeat_n(b.settings.layers, b.point_count()))
            .collect();
        let mut sim = Arch::Soa.build(&model, SimulationOptions::default());
        for frame in 1..=300 {
            sim.step_frame().unwrap_or_else(|e| panic!("{}: {e}", builtin.name));
            let t = sim.time() as f32;
            let state = sim.state();
            let points = state.bodies.iter().flat_map(|b| b.positions.iter());
            for (i, (&p, &radius)) in points.zip(&radii).enumerate() {
                if pinned[i] {
                    continue;
                }
                for collider in model
                    .shaped_colliders
                    .iter()
                    .filter(|c| c.layers.interacts_with(layers[i]))
                {
                    let (distance, _) = collider
                        .over_step(t, model.step_time())
                        .surface_at::<f32>(glam::Vec3::from(p).into());
                    assert!(
                        distance >= radius - 1e-4,
                        "{}: point {i} is {distance} m from {} after frame {frame} (radius {radius})",
                        builtin.name,
                        collider.name
                    );
                }
            }
        }
    }
}

/// The ramp's jelly slides down the board and comes to rest in the bowl (a triangle mesh),
/// neither stuck on the board nor through the bowl's floor.
#[test]
fn the_ramp_jelly_slides_into_the_bowl_and_rests_there() {
    use wobble_engine::architectures::Arch;
    use wobble_engine::ecs::SimulationOptions;

    let origin = SceneOrigin::builtin("ramp").unwrap();
    let model = load_scene(&origin).unwrap().model;
    let mut sim = Arch::Soa.build(&model, SimulationOptions::default());
    for _ in 0..240 {
        sim.step_frame().unwrap();
    }
    let state = sim.state();
    let points = &state.bodies[0].positions;
    let centre = points
        .iter()
        .fold(glam::Vec3::ZERO, |sum, &p| sum + glam::Vec3::from(p))
        / points.len() as f32;
    let lowest = points.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min);
    // The bowl: its lowest point at (0.8, 0.005, 0), its rim 0.49 m round and 0.26 m up.
    let across = glam::Vec2::new(centre.x - 0.8, centre.z).length();
    assert!(across < 0.3, "the jelly is {across} m from the bowl's axis: {centre}");
    assert!(
        centre.y < 0.2 && lowest > 0.01,
        "centre {centre}, lowest point {lowest}"
    );
    assert!(
        sim.metrics().max_speed < 0.05,
        "still moving at {}",
        sim.metrics().max_speed
    );
}
