//! `wobble run`: simulate a scene headless.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use wobble_engine::architectures::Arch;
use wobble_engine::ecs::{SimulationOptions, init_thread_pool};
use wobble_engine::scene::{self, DEFAULT_SCENE, SceneOrigin};

use crate::CliError;
use crate::report::{self, TraceWriter};

/// After this long a run shows a progress bar.
const PROGRESS_DELAY: Duration = Duration::from_millis(700);

/// Frames `wobble run` simulates unless told otherwise.
pub const DEFAULT_FRAMES: u64 = 300;
/// Most frames one run may simulate (the summary keeps 24 bytes per frame).
pub const MAX_FRAMES: u64 = 10_000_000;
/// Most worker threads one may ask for.
pub const MAX_THREADS: u64 = 256;

/// Arguments of `wobble run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// A scene file (.ron) or a built-in scene name (see `wobble scenes`); default: the default scene.
    pub scene: Option<String>,
    /// Frames to simulate.
    #[arg(long, default_value_t = DEFAULT_FRAMES, value_parser = clap::value_parser!(u64).range(1..=MAX_FRAMES))]
    pub frames: u64,
    /// Worker threads in the pool (default: one per core); the calling thread helps too.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_THREADS))]
    pub threads: Option<u64>,
    /// Architecture: oop (an object per point), oop-master (one object, an array of structs),
    /// ecs (an entity per point) or soa (an entity per body, packed arrays; the fastest). All give
    /// the same trajectories.
    #[arg(long, default_value_t = Arch::default(), value_parser = parse_arch)]
    pub arch: Arch,
    /// Run each stage's systems on Bevy's multi-threaded executor (side by side where they share
    /// no data) instead of one after another; results are identical, small scenes run slower.
    #[arg(long)]
    pub parallel_systems: bool,
    /// Write one CSV row per frame (frame 0 is the initial state).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// Write every point's final position and velocity, per body, as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub state_out: Option<PathBuf>,
}

pub fn parse_arch(s: &str) -> Result<Arch, String> {
    s.parse()
        .map_err(|e: wobble_engine::architectures::UnknownArch| e.to_string())
}

/// Runs the scene and prints the summary.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let origin = SceneOrigin::resolve(args.scene.as_deref().unwrap_or(DEFAULT_SCENE))?;
    let loaded = scene::load_scene(&origin)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let frames = args.frames;
    let threads = init_thread_pool(args.threads.map(|t| t as usize));
    let mut trace = args.trace.as_deref().map(TraceWriter::create).transpose()?;
    let model = &loaded.model;
    let mut sim = args.arch.build(
        model,
        SimulationOptions {
            parallel_systems: args.parallel_systems,
        },
    );
    if let Some(t) = trace.as_mut() {
        t.row(0, 0.0, &sim.metrics(), sim.spring_count(), 0)?;
    }

    let bar = ProgressBar::with_draw_target(Some(frames), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{spinner} frame {pos}/{len} [{bar:30}] {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let mut shown = false;
    let mut frame_times = Vec::new();
    let mut stage_times = Vec::new();
    let mut contacts = Vec::new();
    for _ in 0..frames {
        let t0 = Instant::now();
        let result = sim.step_frame();
        frame_times.push(report::millis(t0.elapsed()));
        let report = match result {
            Ok(r) => r,
            Err(e) => {
                bar.finish_and_clear();
                return Err(e.into());
            }
        };
        stage_times.push(report::stage_millis(&report.timings));
        contacts.push(report.contacts);
        if let Some(t) = trace.as_mut() {
            t.row(
                report.frame,
                report.time,
                &sim.metrics(),
                report.springs,
                report.contacts,
            )?;
        }
        if !shown && started.elapsed() > PROGRESS_DELAY {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            shown = true;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(t) = trace {
        t.finish()?;
    }
    if let Some(path) = &args.state_out {
        report::write_state(path, &model.name, &sim.state())?;
    }

    let (median, p95) = report::median_p95(&frame_times);
    let mean_contacts = if contacts.is_empty() {
        0.0
    } else {
        contacts.iter().map(|&c| c as f64).sum::<f64>() / contacts.len() as f64
    };
    let metrics = sim.metrics();
    println!("scene        {} ({})", model.name, origin.path().display());
    println!("points       {}", sim.point_count());
    println!("springs      {} (at the end)", sim.spring_count());
    println!(
        "frames       {frames} x {} substeps of {:.3e} s = {:.3} s simulated",
        model.substeps,
        model.step_time(),
        sim.time()
    );
    let executor = if args.parallel_systems {
        "multi-threaded"
    } else {
        "sequential"
    };
    match args.arch {
        Arch::Ecs | Arch::Soa => {
            println!(
                "architecture {} ({threads} threads in the pool, {executor} system executor)",
                args.arch
            )
        }
        Arch::Oop | Arch::OopMaster => println!("architecture {} (single-threaded)", args.arch),
    }
    println!("threads      {threads} in the pool");
    println!(
        "ms/frame     median {median:.3}, p95 {p95:.3} (wall clock {:.2} s)",
        started.elapsed().as_secs_f64()
    );
    let stages: Vec<String> = report::stage_medians(&stage_times)
        .iter()
        .map(|(s, ms)| format!("{} {ms:.3}", s.name()))
        .collect();
    println!("stage ms     {} (median per frame)", stages.join(", "));
    println!(
        "contacts     {mean_contacts:.1} per frame (mean, last step), max {}",
        contacts.iter().max().copied().unwrap_or(0)
    );
    let c = metrics.center_of_mass;
    println!(
        "final        centre of mass ({:.4}, {:.4}, {:.4}) m, min y {:.4} m, max speed {:.4} m/s",
        c.x, c.y, c.z, metrics.min_y, metrics.max_speed
    );
    println!("state hash   {}", sim.state().hash());
    if let Some(path) = &args.trace {
        println!("trace        {}", path.display());
    }
    if let Some(path) = &args.state_out {
        println!("state        {}", path.display());
    }
    Ok(())
}
