//! Two points and one spring, checked against the analytic solution of the damped oscillator.
//!
//! The relative coordinate x = d - rest of two masses m joined by a spring (k, c) obeys
//! x'' = -(2k/m) x - (2c/m) x', so the period is 2π / sqrt(2k/m - (c/m)²) and the amplitude decays
//! as exp(-(c/m) t).

use std::path::PathBuf;

use wobble_engine::ecs::Simulation;
use wobble_engine::scene::{SceneOrigin, parse_scene};

const MASS: f32 = 1.0;
const STIFFNESS: f32 = 100.0;
const REST: f32 = 1.0;
const STRETCH: f32 = 0.1;

fn oscillator(damping: f32, substeps: u32) -> Simulation {
    let text = format!(
        "Scene(gravity: (0.0, 0.0, 0.0), frame_time: 0.016666668, substeps: {substeps}, bodies: [Body(
            shape: Points([(0.0, 0.0, 0.0), ({len}, 0.0, 0.0)]),
            springs: Explicit([(0, 1)]), rest_length: Constant({REST}),
            mass: {MASS}, stiffness: {STIFFNESS}, damping: {damping}, radius: 0.01)])",
        len = REST + STRETCH
    );
    let loaded = parse_scene(&text, &SceneOrigin::File(PathBuf::from("oscillator.ron"))).expect("valid scene");
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    Simulation::new(&loaded.model)
}

fn separation(sim: &Simulation) -> f32 {
    let s = sim.state();
    let p = &s.bodies[0].positions;
    (p[1][0] - p[0][0]).abs()
}

/// Samples x = d - rest once per frame for `frames` frames.
fn trace(sim: &mut Simulation, frames: usize) -> Vec<(f64, f32)> {
    let mut samples = vec![(0.0, separation(sim) - REST)];
    for _ in 0..frames {
        sim.step_frame().expect("finite");
        samples.push((sim.time(), separation(sim) - REST));
    }
    samples
}

/// Times at which x crosses zero going upwards, linearly interpolated.
fn upward_crossings(samples: &[(f64, f32)]) -> Vec<f64> {
    samples
        .windows(2)
        .filter(|w| w[0].1 < 0.0 && w[1].1 >= 0.0)
        .map(|w| {
            let (t0, x0) = (w[0].0, w[0].1 as f64);
            let (t1, x1) = (w[1].0, w[1].1 as f64);
            t0 + (t1 - t0) * (-x0) / (x1 - x0)
        })
        .collect()
}

#[test]
fn undamped_period_matches_analytic_within_half_a_percent() {
    // A frame per sample, 40 substeps: dt = 4.2e-4 s, ω dt = 0.006.
    let mut sim = oscillator(0.0, 40);
    let samples = trace(&mut sim, 1200);
    let crossings = upward_crossings(&samples);
    assert!(crossings.len() >= 40, "only {} periods", crossings.len());
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let analytic = 2.0 * std::f64::consts::PI * (MASS as f64 / (2.0 * STIFFNESS as f64)).sqrt();
    let error = (measured - analytic).abs() / analytic;
    assert!(
        error < 0.005,
        "period {measured} s vs analytic {analytic} s: {:.3}% off",
        error * 100.0
    );
}

#[test]
fn damped_amplitude_decays_at_the_analytic_rate() {
    let damping = 0.5;
    let mut sim = oscillator(damping, 40);
    let samples = trace(&mut sim, 600);
    // Peak |x| within each half period, compared with the envelope exp(-(c/m) t).
    let period =
        2.0 * std::f64::consts::PI / ((2.0 * STIFFNESS / MASS) as f64 - ((damping / MASS) as f64).powi(2)).sqrt();
    let mut checked = 0;
    for cycle in 1..14 {
        let (start, end) = (cycle as f64 * period, (cycle as f64 + 1.0) * period);
        let peak = samples
            .iter()
            .filter(|(t, _)| *t >= start && *t < end)
            .map(|(_, x)| x.abs() as f64)
            .fold(0.0, f64::max);
        let expected = STRETCH as f64 * (-(damping / MASS) as f64 * (start + end) / 2.0).exp();
        // Sampled once a frame, the peak is found to within a frame of phase.
        let phase_tolerance = 1.0 - (std::f64::consts::PI * (1.0 / 60.0) / period).cos();
        let envelope_in_cycle = (-(damping / MASS) as f64 * period / 2.0).exp();
        assert!(
            peak <= expected / envelope_in_cycle * 1.01
                && peak >= expected * envelope_in_cycle * (1.0 - phase_tolerance) * 0.99,
            "cycle {cycle}: peak {peak}, envelope {expected}"
        );
        checked += 1;
    }
    assert_eq!(checked, 13);
    // And the decay over the whole run: ln(peak ratio) / time = c/m within 2%.
    let first = samples
        .iter()
        .filter(|(t, _)| *t < period)
        .map(|(_, x)| x.abs() as f64)
        .fold(0.0, f64::max);
    let late_start = 12.0 * period;
    let late = samples
        .iter()
        .filter(|(t, _)| *t >= late_start && *t < late_start + period)
        .map(|(_, x)| x.abs() as f64)
        .fold(0.0, f64::max);
    let rate = (first / late).ln() / late_start;
    let analytic = (damping / MASS) as f64;
    assert!(
        (rate - analytic).abs() / analytic < 0.02,
        "decay rate {rate} 1/s vs analytic {analytic} 1/s"
    );
}

#[test]
fn undamped_energy_does_not_drift_over_ten_thousand_steps() {
    // 50 substeps a frame, 200 frames = 10,000 steps.
    let mut sim = oscillator(0.0, 50);
    let energy = |sim: &Simulation| {
        let m = sim.metrics();
        m.kinetic_energy + m.spring_energy
    };
    let initial = energy(&sim);
    let expected = 0.5 * STIFFNESS as f64 * (STRETCH as f64).powi(2);
    assert!((initial - expected).abs() / expected < 1e-4);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        sim.step_frame().expect("finite");
        worst = worst.max((energy(&sim) - initial).abs() / initial);
    }
    assert_eq!(
        sim.world()
            .resource::<wobble_engine::ecs::resources::SimulationClock>()
            .step,
        10_000
    );
    assert!(
        worst < 0.01,
        "energy strayed {:.3}% from its initial value",
        worst * 100.0
    );
}
