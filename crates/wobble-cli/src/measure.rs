//! The measuring the subcommands share: frame times and their medians, frames timed in this
//! process, the median over rounds and the order in which the rounds take turns, and the record of
//! one point of a `wobble bench fig5-1` or `fig5-3` sweep, which the sweep writes and its plots
//! read.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use serde::{Deserialize, Serialize};
use wobble_engine::architectures::{Arch, Architecture};
use wobble_engine::diagnostics::{Stage, StageTimings};

use crate::CliError;

/// Milliseconds, kept as `f32` so that a long run's samples stay small (4 bytes a sample).
pub fn millis(d: Duration) -> f32 {
    (d.as_secs_f64() * 1e3) as f32
}

/// Median and 95th percentile of samples in milliseconds.
pub fn median_p95(samples_ms: &[f32]) -> (f64, f64) {
    if samples_ms.is_empty() {
        return (0.0, 0.0);
    }
    let mut ms = samples_ms.to_vec();
    ms.sort_by(f32::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize] as f64;
    (at(0.5), at(0.95))
}

/// Per-stage milliseconds of one frame, in [`Stage::ALL`] order.
pub fn stage_millis(t: &StageTimings) -> [f32; 4] {
    Stage::ALL.map(|s| millis(t.get(s)))
}

/// Median time of each stage over the frames, in milliseconds.
pub fn stage_medians(frames: &[[f32; 4]]) -> Vec<(Stage, f64)> {
    Stage::ALL
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let samples: Vec<f32> = frames.iter().map(|t| t[k]).collect();
            (s, median_p95(&samples).0)
        })
        .collect()
}

/// The median of the rounds of one measurement (the mean of the middle two for an even count).
pub fn median_of_rounds(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The order in which `len` contenders take their turns in round `round`: it rotates by one each
/// round, so that a slow spell of a shared machine falls on all of them.
pub fn turn_order(round: usize, len: usize) -> impl Iterator<Item = usize> {
    (0..len).map(move |turn| (turn + round) % len)
}

/// Frames per second of a frame time in milliseconds (infinite for a frame that took no time).
pub fn fps(ms_per_frame: f64) -> f64 {
    if ms_per_frame > 0.0 {
        1000.0 / ms_per_frame
    } else {
        f64::INFINITY
    }
}

/// The untimed and the timed frames of `warmup` and `steps` steps, each of which must be a
/// multiple of the scene's `substeps` per frame.
pub fn frames_of_steps(steps: u32, warmup: u32, substeps: u32) -> Result<(u32, u32), CliError> {
    for (flag, value) in [("--steps", steps), ("--warmup", warmup)] {
        if !value.is_multiple_of(substeps) {
            return Err(CliError::Bench(format!(
                "{flag} {value} is not a multiple of the scene's {substeps} substeps per frame"
            )));
        }
    }
    Ok((warmup / substeps, steps / substeps))
}

/// What [`time_frames`] measured.
pub struct Timed {
    /// Wall-clock seconds of the timed frames.
    pub seconds: f64,
    /// Milliseconds in each stage, summed over the timed frames.
    pub stages: [f64; 4],
    /// Contacts of each timed frame's last step, summed.
    pub contacts: u64,
}

impl Timed {
    /// Milliseconds per step in each stage, by stage name, over `steps` timed steps.
    pub fn stage_ms_per_step(&self, steps: u32) -> Vec<(String, f64)> {
        Stage::ALL
            .map(|s| (s.name().to_string(), self.stages[s as usize] / steps as f64))
            .to_vec()
    }
}

/// Runs `warmup` frames untimed, then times `frames` frames.
pub fn time_frames(sim: &mut dyn Architecture, warmup: u32, frames: u32) -> Result<Timed, CliError> {
    for _ in 0..warmup {
        sim.step_frame()?;
    }
    let start = Instant::now();
    let (mut stages, mut contacts) = ([0.0f64; 4], 0);
    for _ in 0..frames {
        let report = sim.step_frame()?;
        for (total, ms) in stages.iter_mut().zip(stage_millis(&report.timings)) {
            *total += ms as f64;
        }
        contacts += report.contacts as u64;
    }
    Ok(Timed {
        seconds: start.elapsed().as_secs_f64(),
        stages,
        contacts,
    })
}

/// A measurement as the one JSON line a benchmark prints.
pub fn json_line<T: Serialize>(value: &T) -> Result<String, CliError> {
    serde_json::to_string(value).map_err(|e| CliError::Bench(e.to_string()))
}

/// The running `wobble` binary, which the benchmarks start again to measure in a fresh process.
pub fn wobble_exe() -> Result<PathBuf, CliError> {
    std::env::current_exe().map_err(|e| CliError::Bench(format!("cannot find the wobble binary: {e}")))
}

/// The experiment to reproduce.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
pub enum Experiment {
    /// Figure 5-1: K nearest neighbours rebuilt every frame.
    #[value(name = "fig5-1")]
    #[serde(rename = "fig5-1")]
    Fig5_1,
    /// Figure 5-3: K nearest neighbours fixed at creation.
    #[value(name = "fig5-3")]
    #[serde(rename = "fig5-3")]
    Fig5_3,
}

impl Experiment {
    /// The name on the command line, in the CSV and in the output folder.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::Fig5_1 => "fig5-1",
            Experiment::Fig5_3 => "fig5-3",
        }
    }
}

/// One point of a sweep: what one measurement runs, in a process of its own.
#[derive(Args, Debug, Clone, Serialize, Deserialize)]
pub struct SweepPoint {
    #[arg(long)]
    pub experiment: Experiment,
    #[arg(long, value_parser = crate::args::parse_arch)]
    #[serde(with = "arch_name")]
    pub arch: Arch,
    /// Points along each side of the cube.
    #[arg(long)]
    pub side: u32,
    /// K, the neighbours each point picks.
    #[arg(long)]
    pub k: u32,
    #[arg(long)]
    pub threads: u64,
    #[arg(long)]
    pub warmup: u32,
    #[arg(long)]
    pub frames: u32,
}

/// An architecture (de)serialised by its name, as the command line writes it.
mod arch_name {
    use serde::{Deserialize, Deserializer, Serializer};
    use wobble_engine::architectures::Arch;

    pub fn serialize<S: Serializer>(arch: &Arch, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(arch.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Arch, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

/// One point of a sweep, measured: the JSON line `wobble bench-cell` prints, a row of the sweep's
/// CSV and what its plots draw.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Measurement {
    /// What was measured.
    #[serde(flatten)]
    pub point: SweepPoint,
    /// Mass points.
    pub points: usize,
    /// Springs.
    pub springs: usize,
    /// Median milliseconds per frame.
    pub ms_per_frame: f64,
    /// Frames per second of that median.
    pub fps: f64,
    /// Median milliseconds per frame in each stage, in [`Stage::ALL`] order.
    pub stage_ms: [f64; 4],
    /// Wall-clock seconds the measurement took (its slowest round's, over rounds; 0 where read
    /// back from a CSV).
    pub wall_s: f64,
    /// The rounds this measurement's median is taken over.
    #[serde(default = "one_round")]
    pub rounds: u32,
    /// The fastest and the slowest round's ms per frame.
    #[serde(default)]
    pub ms_range: (f64, f64),
}

/// The rounds of a measurement written before it counted them.
fn one_round() -> u32 {
    1
}

impl Measurement {
    /// One round: the medians of the timed frames' times, `frame_ms`, and of their stages'.
    pub fn of_frames(
        point: SweepPoint,
        (points, springs): (usize, usize),
        frame_ms: &[f32],
        stage_ms: &[[f32; 4]],
        wall_s: f64,
    ) -> Measurement {
        let (median, _) = median_p95(frame_ms);
        let stage_ms = std::array::from_fn(|s| median_p95(&stage_ms.iter().map(|t| t[s]).collect::<Vec<_>>()).0);
        Measurement {
            point,
            points,
            springs,
            ms_per_frame: median,
            fps: fps(median),
            stage_ms,
            wall_s,
            rounds: 1,
            ms_range: (median, median),
        }
    }

    /// One measurement from its rounds (all of the same sweep point): the median of each time.
    pub fn median_of(rounds: &[Measurement]) -> Measurement {
        let ms: Vec<f64> = rounds.iter().map(|m| m.ms_per_frame).collect();
        let median = median_of_rounds(&ms);
        let stage_ms =
            std::array::from_fn(|s| median_of_rounds(&rounds.iter().map(|m| m.stage_ms[s]).collect::<Vec<_>>()));
        let first = &rounds[0];
        Measurement {
            point: first.point.clone(),
            points: first.points,
            springs: first.springs,
            ms_per_frame: median,
            fps: fps(median),
            stage_ms,
            wall_s: rounds.iter().map(|m| m.wall_s).fold(0.0, f64::max),
            rounds: rounds.len() as u32,
            ms_range: (
                ms.iter().copied().fold(f64::INFINITY, f64::min),
                ms.iter().copied().fold(0.0, f64::max),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_p95_of_a_known_set() {
        let samples: Vec<f32> = (1..=100).map(|ms| millis(Duration::from_millis(ms))).collect();
        let (median, p95) = median_p95(&samples);
        assert!((median - 50.0).abs() <= 1.0);
        assert!((p95 - 95.0).abs() <= 1.0);
    }

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median_of_rounds(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median_of_rounds(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median_of_rounds(&[]), 0.0);
    }

    #[test]
    fn the_turns_rotate_by_one_each_round() {
        assert_eq!(turn_order(0, 3).collect::<Vec<_>>(), [0, 1, 2]);
        assert_eq!(turn_order(1, 3).collect::<Vec<_>>(), [1, 2, 0]);
        assert_eq!(turn_order(4, 3).collect::<Vec<_>>(), [1, 2, 0]);
    }
}
