//! `wobble bench`: the dissertation's experiments (its Figures 5-1 and 5-3) for every
//! architecture: frame time against the number of mass points and springs per point.
//!
//! Each measurement ("cell") runs in a process of its own (`wobble bench-cell`), because the
//! thread pool is global to a process and each thread count needs a fresh one.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use wobble_engine::architectures::Arch;
use wobble_engine::diagnostics::Stage;
use wobble_engine::ecs::{SimulationOptions, init_thread_pool};
use wobble_engine::scene::format::{
    BodyDesc, ColliderDesc, MotionDesc, RestLengthDesc, SceneFile, ShapeDesc, SpringsDesc,
};
use wobble_engine::scene::{SceneOrigin, build_scene};

use crate::CliError;
use crate::report::{median_p95, millis, stage_millis};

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
    fn name(self) -> &'static str {
        match self {
            Experiment::Fig5_1 => "fig5-1",
            Experiment::Fig5_3 => "fig5-3",
        }
    }
}

/// Springs per point, as in the dissertation's figures.
const SPRINGS_PER_POINT: [u32; 6] = [48, 40, 32, 24, 16, 8];
/// Cube sides: 1,000, 4,096, 8,000, 32,768 and 64,000 points (the last only while every cell of
/// the one before took under a minute).
const FULL_SIDES: [u32; 5] = [10, 16, 20, 32, 40];
/// A full sweep stops growing once the slowest cell of a size took this long.
const MAX_CELL_TIME: Duration = Duration::from_secs(60);

/// What `wobble bench` measures.
#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Figure 5-1: K nearest neighbours rebuilt every frame, every architecture.
    #[command(name = "fig5-1")]
    Fig5_1(SweepArgs),
    /// Figure 5-3: K nearest neighbours fixed at creation, every architecture.
    #[command(name = "fig5-3")]
    Fig5_3(SweepArgs),
    /// The standard speed workload (the `lattice` scene) at one size.
    Lattice(crate::speed::LatticeArgs),
    /// Wobble and every installed peer engine on the standard workload, side by side.
    Peers(crate::speed::PeersArgs),
    /// Soft bodies among a field of static boxes, touching each other: one size, or the scaling
    /// curve over the point count.
    Collisions(crate::collisions::CollisionsArgs),
}

/// Runs a `wobble bench` command.
pub fn run(command: &BenchCommand) -> Result<(), CliError> {
    match command {
        BenchCommand::Fig5_1(args) => run_sweep(Experiment::Fig5_1, args),
        BenchCommand::Fig5_3(args) => run_sweep(Experiment::Fig5_3, args),
        BenchCommand::Lattice(args) => crate::speed::run_lattice(args),
        BenchCommand::Peers(args) => crate::speed::run_peers(args),
        BenchCommand::Collisions(args) => crate::collisions::run_collisions(args),
    }
}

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

/// Arguments of one measurement, run in its own process.
#[derive(Args, Debug, Clone, Serialize, Deserialize)]
pub struct CellArgs {
    #[arg(long)]
    pub experiment: Experiment,
    #[arg(long, value_parser = crate::run::parse_arch)]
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

/// One measurement.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cell {
    #[serde(flatten)]
    pub args: CellArgs,
    pub points: usize,
    pub springs: usize,
    pub ms_per_frame: f64,
    pub fps: f64,
    pub stage_ms: [f64; 4],
    pub wall_s: f64,
    /// The rounds this cell's median is taken over, and the fastest and slowest round's ms per frame.
    #[serde(default = "one_round")]
    pub rounds: u32,
    #[serde(default)]
    pub ms_range: (f64, f64),
}

/// The median (the mean of the middle two for an even count).
pub(crate) fn median_of_rounds(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

fn one_round() -> u32 {
    1
}

impl Cell {
    /// One cell from its rounds (all run with the same arguments): the median of each time.
    fn median_of(rounds: &[Cell]) -> Cell {
        let ms: Vec<f64> = rounds.iter().map(|c| c.ms_per_frame).collect();
        let median = median_of_rounds(&ms);
        let stage_ms =
            std::array::from_fn(|s| median_of_rounds(&rounds.iter().map(|c| c.stage_ms[s]).collect::<Vec<_>>()));
        let first = &rounds[0];
        Cell {
            args: first.args.clone(),
            points: first.points,
            springs: first.springs,
            ms_per_frame: median,
            fps: if median > 0.0 { 1000.0 / median } else { f64::INFINITY },
            stage_ms,
            wall_s: rounds.iter().map(|c| c.wall_s).fold(0.0, f64::max),
            rounds: rounds.len() as u32,
            ms_range: (
                ms.iter().copied().fold(f64::INFINITY, f64::min),
                ms.iter().copied().fold(0.0, f64::max),
            ),
        }
    }
}

/// The scene of one cell: a cube lattice on the ground, springs to each point's K nearest.
fn cell_scene(experiment: Experiment, side: u32, k: u32) -> SceneFile {
    let spacing = 0.05;
    let springs = match experiment {
        Experiment::Fig5_1 => SpringsDesc::NearestNeighbours { k: k as i64 },
        Experiment::Fig5_3 => SpringsDesc::FixedNearest { k: k as i64 },
    };
    SceneFile {
        name: Some(format!("{}-{side}-{k}", experiment.name())),
        gravity: glam::Vec3::new(0.0, -9.81, 0.0),
        drag: 0.0,
        frame_time: 1.0 / 60.0,
        substeps: 10,
        bodies: vec![BodyDesc {
            name: Some("body".into()),
            shape: ShapeDesc::Lattice {
                counts: (side, side, side),
                spacing,
            },
            position: glam::Vec3::new(0.0, 0.1 + 0.5 * spacing * side as f32, 0.0),
            velocity: glam::Vec3::ZERO,
            mass: 0.01,
            radius: None,
            // The same total stiffness per point whatever K, so every cell is stable.
            stiffness: 960.0 / k as f32,
            damping: 0.05,
            springs: Some(springs),
            rest_length: RestLengthDesc::Initial,
            friction: 0.5,
            pinned: Vec::new(),
            pinned_region: None,
            collide_with_bodies: true,
        }],
        colliders: vec![ColliderDesc {
            name: Some("ground".into()),
            center: glam::Vec3::new(0.0, -0.5, 0.0),
            half_extents: glam::Vec3::new(50.0, 0.5, 50.0),
            friction: 0.5,
            motion: MotionDesc::Static,
        }],
    }
}

/// Runs one cell in this process and prints it as one JSON line.
pub fn run_cell(args: &CellArgs) -> Result<(), CliError> {
    let started = Instant::now();
    init_thread_pool(Some(args.threads as usize));
    let origin = SceneOrigin::File(PathBuf::from(format!("bench-{}.ron", args.experiment.name())));
    let (model, _) = build_scene(&cell_scene(args.experiment, args.side, args.k), &origin).map_err(|problems| {
        wobble_engine::scene::SceneError::Invalid {
            path: origin.path(),
            problems,
        }
    })?;
    let mut sim = args.arch.build(&model, SimulationOptions::default());
    for _ in 0..args.warmup {
        sim.step_frame()?;
    }
    let (mut frames, mut stages) = (Vec::new(), Vec::new());
    for _ in 0..args.frames {
        let t0 = Instant::now();
        let report = sim.step_frame()?;
        frames.push(millis(t0.elapsed()));
        stages.push(stage_millis(&report.timings));
    }
    let (median, _) = median_p95(&frames);
    let stage_ms = std::array::from_fn(|s| median_p95(&stages.iter().map(|t| t[s]).collect::<Vec<_>>()).0);
    let cell = Cell {
        args: args.clone(),
        points: sim.point_count(),
        springs: sim.spring_count(),
        ms_per_frame: median,
        fps: if median > 0.0 { 1000.0 / median } else { f64::INFINITY },
        stage_ms,
        wall_s: started.elapsed().as_secs_f64(),
        rounds: 1,
        ms_range: (median, median),
    };
    println!(
        "{}",
        serde_json::to_string(&cell).map_err(|e| CliError::Bench(e.to_string()))?
    );
    Ok(())
}

fn measure(args: &CellArgs) -> Result<Cell, CliError> {
    let exe = std::env::current_exe().map_err(|e| CliError::Bench(format!("cannot find the wobble binary: {e}")))?;
    let mut cmd = Command::new(exe);
    cmd.args([
        "bench-cell",
        "--experiment",
        args.experiment.name(),
        "--arch",
        args.arch.name(),
    ]);
    for (flag, value) in [
        ("--side", args.side.to_string()),
        ("--k", args.k.to_string()),
        ("--threads", args.threads.to_string()),
        ("--warmup", args.warmup.to_string()),
        ("--frames", args.frames.to_string()),
    ] {
        cmd.args([flag, &value]);
    }
    let out = cmd
        .output()
        .map_err(|e| CliError::Bench(format!("cannot run a measurement: {e}")))?;
    if !out.status.success() {
        return Err(CliError::Bench(format!(
            "measurement {} {}^3 points K={} on {} threads failed: {}",
            args.arch,
            args.side,
            args.k,
            args.threads,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    let line = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(line.trim())
        .map_err(|e| CliError::Bench(format!("unreadable measurement `{}`: {e}", line.trim())))
}

/// Runs the sweep and writes its CSV.
fn run_sweep(experiment: Experiment, args: &SweepArgs) -> Result<(), CliError> {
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
        let cells = read_csv(&csv)?;
        return finish(&cells, &csv, &out_dir, experiment);
    }
    let all_threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
    let thread_counts: Vec<u64> = if all_threads > 1 { vec![1, all_threads] } else { vec![1] };
    let (sides, ks, warmup, frames): (&[u32], &[u32], u32, u32) = if args.quick {
        (&[10, 16], &[48, 24, 8], 2, 5)
    } else {
        (&FULL_SIDES, &SPRINGS_PER_POINT, 3, 15)
    };
    let rounds = args.rounds.unwrap_or(if args.quick { 1 } else { 3 }) as usize;
    // Single-threaded architectures are measured once, at one thread.
    let plan_for = |threads: u64| -> Vec<Arch> {
        Arch::ALL
            .into_iter()
            .filter(|a| threads == 1 || matches!(a, Arch::Ecs | Arch::Soa))
            .collect()
    };
    let total: usize = thread_counts
        .iter()
        .map(|&t| plan_for(t).len() * ks.len() * sides.len() * rounds)
        .sum();
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg:<36} [{bar:30}] {pos}/{len} cells, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut cells = Vec::new();
    'sizes: for &side in sides {
        let mut slowest = Duration::ZERO;
        for &k in ks {
            // Every architecture at every thread count of this size and K, side by side.
            let plan: Vec<(Arch, u64)> = thread_counts
                .iter()
                .flat_map(|&t| plan_for(t).into_iter().map(move |a| (a, t)))
                .collect();
            let mut measured: Vec<Vec<Cell>> = vec![Vec::new(); plan.len()];
            for round in 0..rounds {
                for turn in 0..plan.len() {
                    let which = (turn + round) % plan.len();
                    let (arch, threads) = plan[which];
                    bar.set_message(format!("{arch} {} points K={k} {threads}t", side * side * side));
                    let cell = measure(&CellArgs {
                        experiment,
                        arch,
                        side,
                        k,
                        threads,
                        warmup,
                        frames,
                    })?;
                    slowest = slowest.max(Duration::from_secs_f64(cell.wall_s));
                    measured[which].push(cell);
                    bar.inc(1);
                }
            }
            cells.extend(measured.iter().map(|r| Cell::median_of(r)));
        }
        if !args.quick && slowest > MAX_CELL_TIME {
            break 'sizes;
        }
    }
    bar.finish_and_clear();
    write_csv(&csv, &cells)?;
    finish(&cells, &csv, &out_dir, experiment)
}

/// Draws the plots, writes the Markdown summary and prints the table of a sweep's cells.
fn finish(cells: &[Cell], csv: &Path, out_dir: &Path, experiment: Experiment) -> Result<(), CliError> {
    let plots = crate::plots::write_plots(cells, out_dir, experiment.name())?;
    let summary = out_dir.join("summary.md");
    fs::write(&summary, markdown_summary(cells, experiment)).map_err(|source| CliError::Output {
        path: summary.clone(),
        source,
    })?;
    print_table(cells);
    println!("wrote {}", csv.display());
    println!("wrote {}", summary.display());
    for p in plots {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn write_csv(path: &Path, cells: &[Cell]) -> Result<(), CliError> {
    let err = |source| CliError::Output {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::io::BufWriter::new(fs::File::create(path).map_err(err)?);
    let stages: Vec<String> = Stage::ALL.iter().map(|s| format!("{}_ms", s.name())).collect();
    writeln!(f, "{CSV_HEADER},{}", stages.join(",")).map_err(err)?;
    for c in cells {
        let a = &c.args;
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.2},{:.4},{:.4},{:.4},{:.4}",
            a.experiment.name(),
            a.arch,
            a.threads,
            c.points,
            a.k,
            c.springs,
            a.warmup,
            a.frames,
            c.rounds,
            c.ms_per_frame,
            c.ms_range.0,
            c.ms_range.1,
            c.fps,
            c.stage_ms[0],
            c.stage_ms[1],
            c.stage_ms[2],
            c.stage_ms[3]
        )
        .map_err(err)?;
    }
    f.flush().map_err(err)
}

/// The CSV's columns before the per-stage ones.
const CSV_HEADER: &str = "experiment,arch,threads,points,k,springs,warmup_frames,frames,rounds,ms_per_frame,ms_fastest_round,ms_slowest_round,fps";

/// Reads back a CSV written by [`write_csv`].
fn read_csv(path: &Path) -> Result<Vec<Cell>, CliError> {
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
    let mut cells = Vec::new();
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
        cells.push(Cell {
            args: CellArgs {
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
    Ok(cells)
}

/// The sweep as Markdown, as docs/results.md shows it: frames per second for every size, K,
/// architecture and thread count, with the fastest; the time per stage at the largest size and K;
/// and how far the rounds of a cell spread.
fn markdown_summary(cells: &[Cell], experiment: Experiment) -> String {
    use std::fmt::Write as _;
    let mut columns: Vec<(Arch, u64)> = cells.iter().map(|c| (c.args.arch, c.args.threads)).collect();
    columns.sort_by_key(|&(a, t)| (t, Arch::ALL.iter().position(|&b| b == a)));
    columns.dedup();
    let mut rows: Vec<(usize, u32)> = cells.iter().map(|c| (c.points, c.args.k)).collect();
    rows.sort_by_key(|&(p, k)| (p, std::cmp::Reverse(k)));
    rows.dedup();
    let find = |points: usize, k: u32, (arch, threads): (Arch, u64)| {
        cells
            .iter()
            .find(|c| c.points == points && c.args.k == k && c.args.arch == arch && c.args.threads == threads)
    };
    let mut md = String::new();
    let label = |(arch, threads): (Arch, u64)| format!("{arch} {threads}t");
    let _ = writeln!(
        md,
        "**{}**: frames per second (median of each cell's rounds); `1t` one thread, `{}t` all threads\n",
        experiment.name(),
        columns.iter().map(|c| c.1).max().unwrap_or(1)
    );
    let _ = writeln!(
        md,
        "| points | K | springs | {} | fastest |",
        columns.iter().map(|&c| label(c)).collect::<Vec<_>>().join(" | ")
    );
    let _ = writeln!(md, "|---|---|---|{}---|", "---|".repeat(columns.len()));
    for &(points, k) in &rows {
        let measured: Vec<Option<&Cell>> = columns.iter().map(|&c| find(points, k, c)).collect();
        let springs = measured.iter().flatten().map(|c| c.springs).next().unwrap_or(0);
        let fastest = columns
            .iter()
            .zip(&measured)
            .filter_map(|(&col, c)| c.map(|c| (col, c.fps)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or_else(String::new, |(col, _)| label(col));
        let fps: Vec<String> = measured
            .iter()
            .map(|c| c.map_or_else(|| "-".to_string(), |c| format!("{:.1}", c.fps)))
            .collect();
        let _ = writeln!(md, "| {points} | {k} | {springs} | {} | {fastest} |", fps.join(" | "));
    }
    if let Some(&(points, _)) = rows.last() {
        let k = rows.iter().filter(|r| r.0 == points).map(|r| r.1).max().unwrap_or(0);
        let _ = writeln!(md, "\nMedian ms per frame at {points} points, K = {k}:\n");
        let stages: Vec<&str> = Stage::ALL.iter().map(|s| s.name()).collect();
        let _ = writeln!(
            md,
            "| arch | threads | ms/frame | fastest-slowest round | {} |",
            stages.join(" | ")
        );
        let _ = writeln!(md, "|---|---|---|---|{}", "---|".repeat(stages.len()));
        for &col in &columns {
            if let Some(c) = find(points, k, col) {
                let split: Vec<String> = c.stage_ms.iter().map(|ms| format!("{ms:.2}")).collect();
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.1} | {:.1}-{:.1} | {} |",
                    col.0,
                    col.1,
                    c.ms_per_frame,
                    c.ms_range.0,
                    c.ms_range.1,
                    split.join(" | ")
                );
            }
        }
    }
    let mut spreads: Vec<f64> = cells
        .iter()
        .filter(|c| c.rounds > 1 && c.ms_range.0 > 0.0)
        .map(|c| c.ms_range.1 / c.ms_range.0 - 1.0)
        .collect();
    if !spreads.is_empty() {
        spreads.sort_by(f64::total_cmp);
        let _ = writeln!(
            md,
            "\nSpread of the rounds (slowest over fastest round, minus one) over {} cells: median {:.0}%, \
             90th percentile {:.0}%, largest {:.0}%.",
            spreads.len(),
            100.0 * spreads[spreads.len() / 2],
            100.0 * spreads[(spreads.len() - 1) * 9 / 10],
            100.0 * spreads[spreads.len() - 1]
        );
    }
    md
}

fn print_table(cells: &[Cell]) {
    println!(
        "{:<11} {:>7} {:>8} {:>4} {:>9} {:>11} {:>9}",
        "arch", "threads", "points", "K", "springs", "ms/frame", "fps"
    );
    for c in cells {
        println!(
            "{:<11} {:>7} {:>8} {:>4} {:>9} {:>11.3} {:>9.1}",
            c.args.arch.name(),
            c.args.threads,
            c.points,
            c.args.k,
            c.springs,
            c.ms_per_frame,
            c.fps
        );
    }
}
