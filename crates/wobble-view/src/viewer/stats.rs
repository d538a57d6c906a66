//! Live statistics: frames per second drawn and simulated, the scene's size, and where each
//! frame's time goes by stage, over the last seconds (the dissertation's Entity Debugger, live).

use std::time::{Duration, Instant};

use bevy::prelude::*;
use wobble_engine::diagnostics::Stage;

use crate::plugin::WobbleSimulation;

/// Rendered frames per second, smoothed.
#[derive(Resource, Default, Debug)]
pub struct RenderRate {
    /// Frames per second.
    pub fps: f32,
}

/// Smooths the rendered frame rate (an exponential average over about half a second).
pub fn measure_render_rate(time: Res<Time<Real>>, mut rate: ResMut<RenderRate>) {
    let dt = time.delta_secs();
    if dt <= 0.0 {
        return;
    }
    let fps = 1.0 / dt;
    let weight = (dt / 0.5).min(1.0);
    rate.fps = if rate.fps == 0.0 {
        fps
    } else {
        rate.fps + (fps - rate.fps) * weight
    };
}

/// A summary of the simulation's recent frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimulationStats {
    /// Simulation frames finished in the last second of wall time.
    pub frames_per_second: f32,
    /// Milliseconds per stage, averaged over those frames (the last frame's while paused), in
    /// [`Stage::ALL`] order.
    pub stage_ms: [f32; 4],
    /// Contacts in the last step of the last frame.
    pub contacts: u32,
    /// Springs now.
    pub springs: usize,
    /// Simulated time, seconds.
    pub time: f64,
}

impl SimulationStats {
    /// Sums the frames of the last second of `simulation`'s history.
    pub fn of(simulation: &WobbleSimulation, now: Instant) -> Self {
        let window = Duration::from_secs(1);
        let recent: Vec<_> = simulation
            .history
            .iter()
            .rev()
            .take_while(|(at, _)| now.saturating_duration_since(*at) <= window)
            .map(|(_, r)| r)
            .collect();
        let mut stage_ms = [0.0; 4];
        for report in &recent {
            for stage in Stage::ALL {
                stage_ms[stage as usize] += report.timings.get(stage).as_secs_f32() * 1e3;
            }
        }
        let last = simulation.last_report;
        if !recent.is_empty() {
            for ms in &mut stage_ms {
                *ms /= recent.len() as f32;
            }
        } else if let Some(report) = last {
            // Paused: what the last frame cost.
            for stage in Stage::ALL {
                stage_ms[stage as usize] = report.timings.get(stage).as_secs_f32() * 1e3;
            }
        }
        Self {
            frames_per_second: recent.len() as f32,
            stage_ms,
            contacts: last.map_or(0, |r| r.contacts),
            springs: last.map_or_else(|| simulation.with(|s| s.spring_count()), |r| r.springs),
            time: simulation.with(|s| s.time()),
        }
    }
}

/// The colour each stage is drawn in.
pub fn stage_colour(stage: Stage) -> [u8; 3] {
    match stage {
        Stage::Topology => [200, 120, 40],
        Stage::Forces => [60, 120, 220],
        Stage::Collisions => [200, 60, 60],
        Stage::Integration => [60, 160, 80],
    }
}
