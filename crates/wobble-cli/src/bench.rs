//! `wobble bench fig5-1` and `fig5-3`: the dissertation's experiments (its Figures 5-1 and 5-3)
//! for every architecture: frame time against the number of mass points and springs per point.
//!
//! Each point of a sweep is measured in a process of its own (`wobble bench-cell`), because the
//! thread pool is global to a process and each thread count needs a fresh one.
//!
//! What the user reads (`--help`, the progress bar, summary.md) calls a measurement a "cell", the
//! word docs/results.md quotes.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use wobble_engine::architectures::Arch;
use wobble_engine::diagnostics::Stage;
use wobble_engine::ecs::{SimulationOptions, init_thread_pool};
use wobble_engine::scene::format::{BodyDesc, ColliderDesc, SceneFile, ShapeDesc, SpringsDesc};
use wobble_engine::scene::{SceneOrigin, build_scene};

use crate::CliError;
use crate::measure::{Experiment, Measurement, SweepPoint, json_line, millis, stage_millis, turn_order, wobble_exe};

/// Springs per point, as in the dissertation's figures.
const SPRINGS_PER_POINT: [u32; 6] = [48, 40, 32, 24, 16, 8];
/// Cube sides: 1,000, 4,096, 8,000, 32,768 and 64,000 points (the last only while every
/// measurement of the one before took under a minute).
const FULL_SIDES: [u32; 5] = [10, 16, 20, 32, 40];
/// A full sweep stops growing once the slowest measurement of a size took this long.
const MAX_MEASUREMENT_TIME: Duration = Duration::from_secs(60);

/// Arguments of a `wobble bench fig5-1` or `fig5-3` sweep.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// A small sweep that runs in under a minute.
    #[arg(long)]
    pub quick: bool,
    /// Output folder (default: results/<experiment>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Rounds of every cell (default 3, quick 1). Within a round the architectures of one size, K
    /// and thread count run one after another, in an order that rotates each round, so that a slow
    /// spell of this shared machine falls on all of them; a cell reports the median of its rounds.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=20))]
    pub rounds: Option<u32>,
    /// Redraw the plots and reprint the table from the output folder's measurements.csv
    /// instead of measuring.
    #[arg(long)]
    pub replot: bool,
}

/// The scene of one sweep point: a cube lattice on the ground, springs to each point's K nearest.
fn point_scene(experiment: Experiment, side: u32, k: u32) -> SceneFile {
    let spacing = 0.05;
    let springs = match experiment {
        Experiment::Fig5_1 => SpringsDesc::NearestNeighbours { k: k as i64 },
        Experiment::Fig5_3 => SpringsDesc::FixedNearest { k: k as i64 },
    };
    SceneFile {
        name: Some(format!("{}-{side}-{k}", experiment.name())),
        substeps: 10,
        bodies: vec![BodyDesc {
            name: Some("body".into()),
            position: glam::Vec3::new(0.0, 0.1 + 0.5 * spacing * side as f32, 0.0),
            // The same total stiffness per point whatever K, so every sweep point is stable.
            stiffness: 960.0 / k as f32,
            damping: 0.05,
            springs: Some(springs),
            ..BodyDesc::new(ShapeDesc::Lattice {
                counts: (side, side, side),
                spacing,
            })
        }],
        colliders: vec![ColliderDesc {
            name: Some("ground".into()),
            friction: 0.5,
            ..ColliderDesc::new(glam::Vec3::new(0.0, -0.5, 0.0), glam::Vec3::new(50.0, 0.5, 50.0))
        }],
        ..SceneFile::empty()
    }
}

/// `wobble bench-cell`: measures one sweep point in this process and prints it as one JSON line.
pub fn run_point(point: &SweepPoint) -> Result<(), CliError> {
    let started = Instant::now();
    init_thread_pool(Some(point.threads as usize));
    let origin = SceneOrigin::File(PathBuf::from(format!("bench-{}.ron", point.experiment.name())));
    let scene = point_scene(point.experiment, point.side, point.k);
    let (model, _) = build_scene(&scene, &origin).map_err(|problems| wobble_engine::scene::SceneError::Invalid {
        path: origin.path(),
        problems,
    })?;
    let mut sim = point.arch.build(&model, SimulationOptions::default());
    for _ in 0..point.warmup {
        sim.step_frame()?;
    }
    let (mut frames, mut stages) = (Vec::new(), Vec::new());
    for _ in 0..point.frames {
        let t0 = Instant::now();
        let report = sim.step_frame()?;
        frames.push(millis(t0.elapsed()));
        stages.push(stage_millis(&report.timings));
    }
    let size = (sim.point_count(), sim.spring_count());
    let measurement = Measurement::of_frames(point.clone(), size, &frames, &stages, started.elapsed().as_secs_f64());
    println!("{}", json_line(&measurement)?);
    Ok(())
}

/// Measures one sweep point in a `wobble bench-cell` process of its own.
fn measure_in_child(point: &SweepPoint) -> Result<Measurement, CliError> {
    let mut cmd = Command::new(wobble_exe()?);
    cmd.args([
        "bench-cell",
        "--experiment",
        point.experiment.name(),
        "--arch",
        point.arch.name(),
    ]);
    for (flag, value) in [
        ("--side", point.side.to_string()),
        ("--k", point.k.to_string()),
        ("--threads", point.threads.to_string()),
        ("--warmup", point.warmup.to_string()),
        ("--frames", point.frames.to_string()),
    ] {
        cmd.args([flag, &value]);
    }
    let out = cmd
        .output()
        .map_err(|e| CliError::Bench(format!("cannot run a measurement: {e}")))?;
    if !out.status.success() {
        return Err(CliError::Bench(format!(
            "measurement {} {}^3 points K={} on {} threads failed: {}",
            point.arch,
            point.side,
            point.k,
            point.threads,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    let line = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(line.trim())
        .map_err(|e| CliError::Bench(format!("unreadable measurement `{}`: {e}", line.trim())))
}

/// What a sweep measures: its sizes and K, the frames of each measurement, the rounds and the
/// architectures at each thread count.
struct Plan {
    experiment: Experiment,
    sides: &'static [u32],
    ks: &'static [u32],
    warmup: u32,
    frames: u32,
    rounds: usize,
    /// Every architecture at every thread count, in the order of a round's first turn.
    columns: Vec<(Arch, u64)>,
}

impl Plan {
    fn new(experiment: Experiment, args: &SweepArgs) -> Plan {
        let all_threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
        let thread_counts: Vec<u64> = if all_threads > 1 { vec![1, all_threads] } else { vec![1] };
        let (sides, ks, warmup, frames): (&[u32], &[u32], u32, u32) = if args.quick {
            (&[10, 16], &[48, 24, 8], 2, 5)
        } else {
            (&FULL_SIDES, &SPRINGS_PER_POINT, 3, 15)
        };
        // Single-threaded architectures are measured once, at one thread.
        let columns = thread_counts
            .iter()
            .flat_map(|&t| {
                Arch::ALL
                    .into_iter()
                    .filter(move |a| t == 1 || matches!(a, Arch::Ecs | Arch::Soa))
                    .map(move |a| (a, t))
            })
            .collect();
        Plan {
            experiment,
            sides,
            ks,
            warmup,
            frames,
            rounds: args.rounds.unwrap_or(if args.quick { 1 } else { 3 }) as usize,
            columns,
        }
    }

    /// The measurements of the whole sweep, rounds included.
    fn runs(&self) -> usize {
        self.columns.len() * self.ks.len() * self.sides.len() * self.rounds
    }

    /// Every column at one size and K, `rounds` times in rotating order: the median of each
    /// column's rounds, and the wall time of the slowest round.
    fn measure(&self, side: u32, k: u32, bar: &ProgressBar) -> Result<(Vec<Measurement>, Duration), CliError> {
        let mut slowest = Duration::ZERO;
        let mut measured: Vec<Vec<Measurement>> = vec![Vec::new(); self.columns.len()];
        for round in 0..self.rounds {
            for which in turn_order(round, self.columns.len()) {
                let (arch, threads) = self.columns[which];
                bar.set_message(format!("{arch} {} points K={k} {threads}t", side * side * side));
                let measurement = measure_in_child(&SweepPoint {
                    experiment: self.experiment,
                    arch,
                    side,
                    k,
                    threads,
                    warmup: self.warmup,
                    frames: self.frames,
                })?;
                slowest = slowest.max(Duration::from_secs_f64(measurement.wall_s));
                measured[which].push(measurement);
                bar.inc(1);
            }
        }
        Ok((measured.iter().map(|r| Measurement::median_of(r)).collect(), slowest))
    }
}

/// `wobble bench fig5-1` and `fig5-3`: runs the sweep (or reads it back with `--replot`), writes
/// its CSV, plots and summary.
pub fn run_sweep(experiment: Experiment, args: &SweepArgs) -> Result<(), CliError> {
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(experiment.name()));
    fs::create_dir_all(&out_dir).map_err(|source| CliError::Output {
        path: out_dir.clone(),
        source,
    })?;
    let csv = out_dir.join("measurements.csv");
    if args.replot {
        let measurements = read_csv(&csv)?;
        return finish(&measurements, &csv, &out_dir, experiment);
    }
    let plan = Plan::new(experiment, args);
    let bar = ProgressBar::new(plan.runs() as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg:<36} [{bar:30}] {pos}/{len} cells, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut measurements = Vec::new();
    for &side in plan.sides {
        let mut slowest = Duration::ZERO;
        for &k in plan.ks {
            let (medians, slowest_round) = plan.measure(side, k, &bar)?;
            measurements.extend(medians);
            slowest = slowest.max(slowest_round);
        }
        if !args.quick && slowest > MAX_MEASUREMENT_TIME {
            break;
        }
    }
    bar.finish_and_clear();
    write_csv(&csv, &measurements)?;
    finish(&measurements, &csv, &out_dir, experiment)
}

/// Draws the plots, writes the Markdown summary and prints the table of a sweep's measurements.
fn finish(measurements: &[Measurement], csv: &Path, out_dir: &Path, experiment: Experiment) -> Result<(), CliError> {
    let plots = crate::plots::write_plots(measurements, out_dir, experiment.name())?;
    let summary = out_dir.join("summary.md");
    fs::write(&summary, markdown_summary(measurements, experiment)).map_err(|source| CliError::Output {
        path: summary.clone(),
        source,
    })?;
    print_table(measurements);
    println!("wrote {}", csv.display());
    println!("wrote {}", summary.display());
    for p in plots {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn write_csv(path: &Path, measurements: &[Measurement]) -> Result<(), CliError> {
    let err = |source| CliError::Output {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::io::BufWriter::new(fs::File::create(path).map_err(err)?);
    let stages: Vec<String> = Stage::ALL.iter().map(|s| format!("{}_ms", s.name())).collect();
    writeln!(f, "{CSV_HEADER},{}", stages.join(",")).map_err(err)?;
    for m in measurements {
        let p = &m.point;
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.2},{:.4},{:.4},{:.4},{:.4}",
            p.experiment.name(),
            p.arch,
            p.threads,
            m.points,
            p.k,
            m.springs,
            p.warmup,
            p.frames,
            m.rounds,
            m.ms_per_frame,
            m.ms_range.0,
            m.ms_range.1,
            m.fps,
            m.stage_ms[0],
            m.stage_ms[1],
            m.stage_ms[2],
            m.stage_ms[3]
        )
        .map_err(err)?;
    }
    f.flush().map_err(err)
}

/// The CSV's columns before the per-stage ones.
const CSV_HEADER: &str = "experiment,arch,threads,points,k,springs,warmup_frames,frames,rounds,ms_per_frame,ms_fastest_round,ms_slowest_round,fps";

/// Reads back a CSV written by [`write_csv`].
fn read_csv(path: &Path) -> Result<Vec<Measurement>, CliError> {
    let text = fs::read_to_string(path).map_err(|source| CliError::Output {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |line: usize, why: String| {
        CliError::Bench(format!(
            "{}:{line}: {why}; rerun the sweep without --replot to write it again",
            path.display()
        ))
    };
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, header)) if header.starts_with(CSV_HEADER) => {}
        _ => return Err(bad(1, format!("the header is not `{CSV_HEADER},...`"))),
    }
    let mut measurements = Vec::new();
    for (i, line) in lines.filter(|(_, l)| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 17 {
            return Err(bad(i + 1, format!("{} fields where 17 were expected", f.len())));
        }
        let num = |j: usize| -> Result<f64, CliError> {
            f[j].trim()
                .parse::<f64>()
                .map_err(|_| bad(i + 1, format!("field {} `{}` is not a number", j + 1, f[j])))
        };
        let experiment = Experiment::from_str(f[0], false).map_err(|e| bad(i + 1, e))?;
        let arch: Arch = f[1].parse().map_err(|e| bad(i + 1, format!("{e}")))?;
        measurements.push(Measurement {
            point: SweepPoint {
                experiment,
                arch,
                threads: num(2)? as u64,
                side: (num(3)?).cbrt().round() as u32,
                k: num(4)? as u32,
                warmup: num(6)? as u32,
                frames: num(7)? as u32,
            },
            points: num(3)? as usize,
            springs: num(5)? as usize,
            rounds: num(8)? as u32,
            ms_per_frame: num(9)?,
            ms_range: (num(10)?, num(11)?),
            fps: num(12)?,
            stage_ms: [num(13)?, num(14)?, num(15)?, num(16)?],
            wall_s: 0.0,
        });
    }
    Ok(measurements)
}

/// A sweep's measurements laid out as the summary's tables: a column per architecture and
/// thread count, a row per size and K.
struct Grid<'a> {
    measurements: &'a [Measurement],
    /// Architecture and thread count, by thread count then architecture.
    columns: Vec<(Arch, u64)>,
    /// Points and K, by size then K from the largest.
    rows: Vec<(usize, u32)>,
}

impl<'a> Grid<'a> {
    fn new(measurements: &'a [Measurement]) -> Self {
        let mut columns: Vec<(Arch, u64)> = measurements.iter().map(|m| (m.point.arch, m.point.threads)).collect();
        columns.sort_by_key(|&(a, t)| (t, Arch::ALL.iter().position(|&b| b == a)));
        columns.dedup();
        let mut rows: Vec<(usize, u32)> = measurements.iter().map(|m| (m.points, m.point.k)).collect();
        rows.sort_by_key(|&(p, k)| (p, std::cmp::Reverse(k)));
        rows.dedup();
        Grid {
            measurements,
            columns,
            rows,
        }
    }

    fn find(&self, points: usize, k: u32, (arch, threads): (Arch, u64)) -> Option<&'a Measurement> {
        self.measurements
            .iter()
            .find(|m| m.points == points && m.point.k == k && m.point.arch == arch && m.point.threads == threads)
    }
}

/// A column's heading: architecture and thread count.
fn label((arch, threads): (Arch, u64)) -> String {
    format!("{arch} {threads}t")
}

/// The sweep as Markdown, as docs/results.md shows it: frames per second for every size, K,
/// architecture and thread count, with the fastest; the time per stage at the largest size and K;
/// and how far the rounds of a measurement spread.
fn markdown_summary(measurements: &[Measurement], experiment: Experiment) -> String {
    let grid = Grid::new(measurements);
    let mut md = fps_table(&grid, experiment);
    md.push_str(&stage_table(&grid));
    md.push_str(&round_spread(measurements));
    md
}

/// Frames per second of every measurement, with the fastest column of each row.
fn fps_table(grid: &Grid, experiment: Experiment) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "**{}**: frames per second (median of each cell's rounds); `1t` one thread, `{}t` all threads\n",
        experiment.name(),
        grid.columns.iter().map(|c| c.1).max().unwrap_or(1)
    );
    let _ = writeln!(
        md,
        "| points | K | springs | {} | fastest |",
        grid.columns.iter().map(|&c| label(c)).collect::<Vec<_>>().join(" | ")
    );
    let _ = writeln!(md, "|---|---|---|{}---|", "---|".repeat(grid.columns.len()));
    for &(points, k) in &grid.rows {
        let measured: Vec<Option<&Measurement>> = grid.columns.iter().map(|&c| grid.find(points, k, c)).collect();
        let springs = measured.iter().flatten().map(|m| m.springs).next().unwrap_or(0);
        let fastest = grid
            .columns
            .iter()
            .zip(&measured)
            .filter_map(|(&col, m)| m.map(|m| (col, m.fps)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or_else(String::new, |(col, _)| label(col));
        let fps: Vec<String> = measured
            .iter()
            .map(|m| m.map_or_else(|| "-".to_string(), |m| format!("{:.1}", m.fps)))
            .collect();
        let _ = writeln!(md, "| {points} | {k} | {springs} | {} | {fastest} |", fps.join(" | "));
    }
    md
}

/// The time per stage of every column at the largest size and its largest K.
fn stage_table(grid: &Grid) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let Some(&(points, _)) = grid.rows.last() else {
        return md;
    };
    let k = grid
        .rows
        .iter()
        .filter(|r| r.0 == points)
        .map(|r| r.1)
        .max()
        .unwrap_or(0);
    let _ = writeln!(md, "\nMedian ms per frame at {points} points, K = {k}:\n");
    let stages: Vec<&str> = Stage::ALL.iter().map(|s| s.name()).collect();
    let _ = writeln!(
        md,
        "| arch | threads | ms/frame | fastest-slowest round | {} |",
        stages.join(" | ")
    );
    let _ = writeln!(md, "|---|---|---|---|{}", "---|".repeat(stages.len()));
    for &col in &grid.columns {
        if let Some(m) = grid.find(points, k, col) {
            let split: Vec<String> = m.stage_ms.iter().map(|ms| format!("{ms:.2}")).collect();
            let _ = writeln!(
                md,
                "| {} | {} | {:.1} | {:.1}-{:.1} | {} |",
                col.0,
                col.1,
                m.ms_per_frame,
                m.ms_range.0,
                m.ms_range.1,
                split.join(" | ")
            );
        }
    }
    md
}

/// How far the rounds of the measurements of more than one round spread; empty where none has.
fn round_spread(measurements: &[Measurement]) -> String {
    let mut spreads: Vec<f64> = measurements
        .iter()
        .filter(|m| m.rounds > 1 && m.ms_range.0 > 0.0)
        .map(|m| m.ms_range.1 / m.ms_range.0 - 1.0)
        .collect();
    if spreads.is_empty() {
        return String::new();
    }
    spreads.sort_by(f64::total_cmp);
    format!(
        "\nSpread of the rounds (slowest over fastest round, minus one) over {} cells: median {:.0}%, \
         90th percentile {:.0}%, largest {:.0}%.\n",
        spreads.len(),
        100.0 * spreads[spreads.len() / 2],
        100.0 * spreads[(spreads.len() - 1) * 9 / 10],
        100.0 * spreads[spreads.len() - 1]
    )
}

fn print_table(measurements: &[Measurement]) {
    println!(
        "{:<11} {:>7} {:>8} {:>4} {:>9} {:>11} {:>9}",
        "arch", "threads", "points", "K", "springs", "ms/frame", "fps"
    );
    for m in measurements {
        println!(
            "{:<11} {:>7} {:>8} {:>4} {:>9} {:>11.3} {:>9.1}",
            m.point.arch.name(),
            m.point.threads,
            m.points,
            m.point.k,
            m.springs,
            m.ms_per_frame,
            m.fps
        );
    }
}
