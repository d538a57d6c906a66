//! What an interactive viewer does to a running simulation: pull a point with the mouse, and carry
//! the scene over into new settings or another architecture without a restart.

use glam::Vec3;
use wobble_engine::architectures::{Arch, Architecture};
use wobble_engine::diagnostics::SceneState;
use wobble_engine::ecs::SimulationOptions;
use wobble_engine::forces::{Pull, PullError};
use wobble_engine::model::{SceneModel, StateMismatch};
use wobble_engine::scene::{SceneOrigin, load_scene};

fn builtin(name: &str) -> SceneModel {
    load_scene(&SceneOrigin::builtin(name).unwrap()).unwrap().model
}

fn step(sim: &mut dyn Architecture, frames: usize) {
    for _ in 0..frames {
        sim.step_frame().unwrap();
    }
}

fn point(state: &SceneState, body: usize, point: usize) -> Vec3 {
    Vec3::from_array(state.bodies[body].positions[point])
}

fn pull_up(model: &SceneModel) -> Pull {
    let start = model.bodies[0].positions[0];
    Pull {
        body: 0,
        point: 0,
        target: start + Vec3::new(0.0, 1.0, 0.0),
        stiffness: 50.0 * model.bodies[0].masses[0] / model.step_time().powi(2),
        damping: 0.0,
    }
}

#[test]
fn a_pull_drags_its_point_to_the_target_and_every_architecture_agrees() {
    let model = builtin("stairs");
    let pull = pull_up(&model);
    let mut reference: Option<SceneState> = None;
    for arch in Arch::ALL {
        let mut sim = arch.build(&model, SimulationOptions::default());
        sim.set_pull(Some(pull)).unwrap();
        step(sim.as_mut(), 60);
        let state = sim.state();
        let distance = point(&state, 0, 0).distance(pull.target);
        assert!(
            distance < 0.1,
            "{arch}: the pulled point is {distance} m from the target"
        );
        match &reference {
            None => reference = Some(state),
            Some(r) => assert_eq!(&state, r, "{arch} differs from {}", Arch::ALL[0]),
        }
    }
}

#[test]
fn releasing_a_pull_lets_the_point_fall_back() {
    let model = builtin("stairs");
    let pull = pull_up(&model);
    let mut sim = Arch::Soa.build(&model, SimulationOptions::default());
    sim.set_pull(Some(pull)).unwrap();
    step(sim.as_mut(), 30);
    let held = point(&sim.state(), 0, 0);
    sim.set_pull(None).unwrap();
    step(sim.as_mut(), 60);
    let released = point(&sim.state(), 0, 0);
    assert!(released.y < held.y - 0.2, "held at {held}, after release {released}");
}

#[test]
fn a_bad_pull_is_refused_and_the_previous_one_stays() {
    let model = builtin("stairs");
    let good = pull_up(&model);
    for arch in Arch::ALL {
        let mut sim = arch.build(&model, SimulationOptions::default());
        sim.set_pull(Some(good)).unwrap();
        let too_far = Pull {
            point: model.bodies[0].point_count(),
            ..good
        };
        assert!(
            matches!(sim.set_pull(Some(too_far)), Err(PullError::NoSuchPoint(_))),
            "{arch}"
        );
        let no_body = Pull { body: 7, ..good };
        assert!(
            matches!(sim.set_pull(Some(no_body)), Err(PullError::NoSuchPoint(_))),
            "{arch}"
        );
        let nan = Pull {
            target: Vec3::NAN,
            ..good
        };
        assert!(
            matches!(sim.set_pull(Some(nan)), Err(PullError::BadValue { .. })),
            "{arch}"
        );
        step(sim.as_mut(), 60);
        let distance = point(&sim.state(), 0, 0).distance(good.target);
        assert!(distance < 0.1, "{arch}: the good pull was lost ({distance} m off)");
    }
}

#[test]
fn resuming_a_state_continues_the_run_to_the_bit_in_every_architecture() {
    // `pusher` has a moving plate, so the resumed clock must be right too.
    for name in ["stairs", "pusher", "cloth"] {
        let model = builtin(name);
        for arch in Arch::ALL {
            let mut straight = arch.build(&model, SimulationOptions::default());
            step(straight.as_mut(), 40);
            let halfway = straight.state();
            step(straight.as_mut(), 40);

            let mut resumed_model = model.clone();
            resumed_model.resume_from(&halfway).unwrap();
            // Resume in another architecture: the state carries over between layouts.
            let other = Arch::ALL[(Arch::ALL.iter().position(|&a| a == arch).unwrap() + 1) % Arch::ALL.len()];
            let mut resumed = other.build(&resumed_model, SimulationOptions::default());
            assert_eq!(resumed.time(), halfway.time, "{name}: {arch} -> {other}");
            step(resumed.as_mut(), 40);
            assert_eq!(resumed.state(), straight.state(), "{name}: {arch} resumed as {other}");
        }
    }
}

#[test]
fn resuming_with_more_substeps_keeps_the_clock() {
    let model = builtin("pusher");
    let mut sim = Arch::Soa.build(&model, SimulationOptions::default());
    step(sim.as_mut(), 25);
    let state = sim.state();
    let mut finer = model.clone();
    finer.substeps *= 2;
    finer.resume_from(&state).unwrap();
    let mut resumed = Arch::Soa.build(&finer, SimulationOptions::default());
    assert!((resumed.time() - state.time).abs() < 1e-9);
    resumed.step_frame().unwrap();
    assert_eq!(resumed.state().frame, state.frame + 1);
    assert!((resumed.time() - state.time - f64::from(model.frame_time)).abs() < 1e-6);
}

#[test]
fn a_state_of_another_scene_is_refused() {
    let stairs = builtin("stairs");
    let two = builtin("two_bodies");
    let state = Arch::Soa.build(&two, SimulationOptions::default()).state();
    let mut model = stairs.clone();
    assert!(matches!(
        model.resume_from(&state),
        Err(StateMismatch::BodyCount { .. })
    ));
    assert_eq!(model, stairs, "a refused state must leave the model as it was");
    let mut one_body = state.clone();
    one_body.bodies.truncate(1);
    assert!(matches!(
        model.resume_from(&one_body),
        Err(StateMismatch::PointCount { .. })
    ));
    let mut nan = Arch::Soa.build(&stairs, SimulationOptions::default()).state();
    nan.bodies[0].velocities[3][1] = f32::NAN;
    assert!(matches!(model.resume_from(&nan), Err(StateMismatch::NotFinite { .. })));
    assert_eq!(model, stairs);
}

#[test]
fn every_architecture_lists_the_same_springs_as_the_model_and_after_rebuilds() {
    for name in ["stairs", "cloth", "nearest_update", "viscosity"] {
        let model = builtin(name);
        let at_start: Vec<Vec<[u32; 2]>> = model.bodies.iter().map(|b| b.springs.pairs()).collect();
        let mut after: Option<Vec<Vec<[u32; 2]>>> = None;
        for arch in Arch::ALL {
            let mut sim = arch.build(&model, SimulationOptions::default());
            assert_eq!(sim.spring_pairs(), at_start, "{name}: {arch} at the start");
            step(sim.as_mut(), 20);
            let pairs = sim.spring_pairs();
            let count: usize = pairs.iter().map(Vec::len).sum();
            assert_eq!(count, sim.spring_count(), "{name}: {arch}");
            match &after {
                None => after = Some(pairs),
                Some(a) => assert_eq!(&pairs, a, "{name}: {arch} after 20 frames"),
            }
        }
    }
}
