//! `wobble run`: simulate a scene headless.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use wobble_engine::architectures::{Arch, Architecture};
use wobble_engine::collision::ColliderContacts;
use wobble_engine::ecs::{SimulationOptions, init_thread_pool};
use wobble_engine::scene::{self, DEFAULT_SCENE, SceneOrigin};

use crate::CliError;
use crate::args::{MAX_FRAMES, MAX_THREADS, parse_arch};
use crate::measure::{median_p95, millis, stage_medians, stage_millis};
use crate::report::{self, TraceWriter};

/// After this long a run shows a progress bar.
const PROGRESS_DELAY: Duration = Duration::from_millis(700);

/// Frames `wobble run` simulates unless told otherwise.
pub const DEFAULT_FRAMES: u64 = 300;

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
    /// Leave out each collider's contacts (the summary's collider lines and the trace's collider
    /// columns), which cost a little on every contact: for timing runs.
    #[arg(long)]
    pub no_contact_reports: bool,
}

/// What a run measured for its summary: each frame's time, each frame's stage times and each
/// frame's contacts.
#[derive(Default)]
struct Samples {
    frame_ms: Vec<f32>,
    stage_ms: Vec<[f32; 4]>,
    contacts: Vec<u32>,
    /// Per collider (boxes, then shaped colliders): the sum of the frames' forces, N.
    collider_forces: Vec<glam::Vec3>,
}

impl Samples {
    fn add_collider_contacts(&mut self, colliders: &ColliderContacts) {
        let forces = colliders.boxes.iter().chain(&colliders.shapes).map(|c| c.force);
        self.collider_forces
            .resize(colliders.boxes.len() + colliders.shapes.len(), glam::Vec3::ZERO);
        for (sum, force) in self.collider_forces.iter_mut().zip(forces) {
            *sum += force;
        }
    }
}

/// Runs the scene and prints the summary.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let origin = SceneOrigin::resolve(args.scene.as_deref().unwrap_or(DEFAULT_SCENE))?;
    let loaded = scene::load_scene(&origin)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let threads = init_thread_pool(args.threads.map(|t| t as usize));
    let model = &loaded.model;
    let collider_names: Vec<String> = if args.no_contact_reports {
        Vec::new()
    } else {
        (model.colliders.iter().map(|c| c.name.clone()))
            .chain(model.shaped_colliders.iter().map(|c| c.name.clone()))
            .collect()
    };
    let mut trace = args
        .trace
        .as_deref()
        .map(|path| TraceWriter::create(path, &collider_names, model.colliders.len()))
        .transpose()?;
    let mut sim = args.arch.build(
        model,
        SimulationOptions {
            parallel_systems: args.parallel_systems,
        },
    );
    // Each collider's contacts go into the trace and the summary.
    sim.set_contact_reports(!collider_names.is_empty());
    if let Some(t) = trace.as_mut() {
        t.row(0, 0.0, &sim.metrics(), (sim.spring_count(), 0), None)?;
    }
    let started = Instant::now();
    let samples = simulate(sim.as_mut(), args.frames, trace.as_mut())?;
    if let Some(t) = trace {
        t.finish()?;
    }
    if let Some(path) = &args.state_out {
        report::write_state(path, &model.name, &sim.state())?;
    }
    println!("scene        {} ({})", model.name, origin.path().display());
    println!("points       {}", sim.point_count());
    println!("springs      {} (at the end)", sim.spring_count());
    println!(
        "frames       {} x {} substeps of {:.3e} s = {:.3} s simulated",
        args.frames,
        model.substeps,
        model.step_time(),
        sim.time()
    );
    print_summary(args, sim.as_ref(), threads, started, &samples);
    print_collider_contacts(sim.as_ref(), &collider_names, &samples);
    Ok(())
}

/// Most colliders the summary names one by one.
const SUMMARY_COLLIDERS: usize = 12;

/// A line per collider (the first [`SUMMARY_COLLIDERS`]): the points touching it in the last
/// step, the force on it in the last frame and its mean over the run.
fn print_collider_contacts(sim: &dyn Architecture, names: &[String], samples: &Samples) {
    let Some(last) = sim.collider_contacts() else {
        return;
    };
    let frames = samples.frame_ms.len().max(1) as f32;
    let last: Vec<_> = last.boxes.iter().chain(&last.shapes).collect();
    for (k, (name, contact)) in names.iter().zip(&last).take(SUMMARY_COLLIDERS).enumerate() {
        let (f, mean) = (
            contact.force,
            samples.collider_forces.get(k).copied().unwrap_or_default() / frames,
        );
        println!(
            "collider     {name}: {} points touching, force ({:.3}, {:.3}, {:.3}) N in the last frame, ({:.3}, {:.3}, {:.3}) N mean",
            contact.contacts, f.x, f.y, f.z, mean.x, mean.y, mean.z
        );
    }
    if names.len() > SUMMARY_COLLIDERS {
        println!(
            "collider     ... and {} more (every one in the trace)",
            names.len() - SUMMARY_COLLIDERS
        );
    }
}

/// Steps `frames` frames, writing each to the trace, with a progress bar once the run takes a
/// while.
fn simulate(sim: &mut dyn Architecture, frames: u64, mut trace: Option<&mut TraceWriter>) -> Result<Samples, CliError> {
    let bar = ProgressBar::with_draw_target(Some(frames), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{spinner} frame {pos}/{len} [{bar:30}] {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let mut shown = false;
    let mut samples = Samples::default();
    for _ in 0..frames {
        let t0 = Instant::now();
        let result = sim.step_frame();
        samples.frame_ms.push(millis(t0.elapsed()));
        let report = match result {
            Ok(r) => r,
            Err(e) => {
                bar.finish_and_clear();
                return Err(e.into());
            }
        };
        samples.stage_ms.push(stage_millis(&report.timings));
        samples.contacts.push(report.contacts);
        if let Some(colliders) = sim.collider_contacts() {
            samples.add_collider_contacts(colliders);
        }
        if let Some(t) = trace.as_mut() {
            let counts = (report.springs, report.contacts);
            t.row(
                report.frame,
                report.time,
                &sim.metrics(),
                counts,
                sim.collider_contacts(),
            )?;
        }
        if !shown && started.elapsed() > PROGRESS_DELAY {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            shown = true;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(samples)
}

/// The summary's lines from the architecture on: how it ran, how long the frames took and where
/// the scene ended.
fn print_summary(args: &RunArgs, sim: &dyn Architecture, threads: usize, started: Instant, samples: &Samples) {
    let (median, p95) = median_p95(&samples.frame_ms);
    let contacts = &samples.contacts;
    let mean_contacts = if contacts.is_empty() {
        0.0
    } else {
        contacts.iter().map(|&c| c as f64).sum::<f64>() / contacts.len() as f64
    };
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
    let stages: Vec<String> = stage_medians(&samples.stage_ms)
        .iter()
        .map(|(s, ms)| format!("{} {ms:.3}", s.name()))
        .collect();
    println!("stage ms     {} (median per frame)", stages.join(", "));
    println!(
        "contacts     {mean_contacts:.1} per frame (mean, last step), max {}",
        contacts.iter().max().copied().unwrap_or(0)
    );
    let metrics = sim.metrics();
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
}
