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
