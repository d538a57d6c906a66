//! `wobble`: run, check and trace soft-body scenes from the command line.

mod args;
mod bench;
mod collisions;
mod hash;
mod measure;
mod offscreen;
mod plots;
mod render;
mod report;
mod run;
mod speed;
mod view;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use measure::Experiment;
use wobble_engine::ecs::SimulationError;
use wobble_engine::scene::{self, BUILTIN_SCENES, DEFAULT_SCENE, SceneError, SceneOrigin};

/// Wobble: a real-time spring/mass soft-body engine.
#[derive(Parser, Debug)]
#[command(name = "wobble", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Opens the interactive viewer (the default command); without a display or a graphics
    /// adapter, renders the scene to a GIF instead.
    View(view::ViewArgs),
    /// Runs a scene headless and prints a summary.
    Run(run::RunArgs),
    /// Validates a scene file and prints what it would build.
    Check {
        /// A scene file (.ron) or the name of a built-in scene.
        scene: String,
    },
    /// Lists the built-in scenes.
    Scenes,
    /// Prints the hash of each scene's state after a number of frames (default: every built-in
    /// scene after the frames of the committed hashes), to compare runs to the bit.
    Hash(hash::HashArgs),
    /// Benchmarks: the dissertation's experiments (fig5-1, fig5-3) for every architecture, the
    /// standard speed workload (lattice) and the peer engines beside it (peers).
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Renders a scene offscreen into a GIF or a folder of PNGs (on any wgpu adapter, software ones
    /// too, or on the CPU where there is none).
    Render(render::RenderArgs),
    /// One measurement of a benchmark sweep (run by `wobble bench` in a process of its own).
    #[command(name = "bench-cell", hide = true)]
    SweepPoint(measure::SweepPoint),
}

/// What `wobble bench` measures.
#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// Figure 5-1: K nearest neighbours rebuilt every frame, every architecture.
    #[command(name = "fig5-1")]
    Fig5_1(bench::SweepArgs),
    /// Figure 5-3: K nearest neighbours fixed at creation, every architecture.
    #[command(name = "fig5-3")]
    Fig5_3(bench::SweepArgs),
    /// The standard speed workload (the `lattice` scene) at one size.
    Lattice(speed::LatticeArgs),
    /// Wobble and every installed peer engine on the standard workload, side by side.
    Peers(speed::PeersArgs),
    /// Soft bodies among a field of static boxes, touching each other: one size, or the scaling
    /// curve over the point count.
    Collisions(collisions::CollisionsArgs),
}

/// Why a command failed; each kind has its own exit status.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The scene could not be loaded (exit status 2).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An output file could not be written (exit status 2).
    #[error("{}: cannot write: {source}", path.display())]
    Output { path: PathBuf, source: std::io::Error },
    /// A benchmark could not run (exit status 1).
    #[error("benchmark: {0}")]
    Bench(String),
    /// The simulation diverged (exit status 1).
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// Rendering failed (exit status 1).
    #[error("render: {0}")]
    Render(#[from] wobble_view::RenderError),
    /// The viewer could not run, or its autopilot found a control that does not work (exit
    /// status 1).
    #[error("view: {0}")]
    View(#[from] wobble_view::ViewerError),
}

impl CliError {
    fn exit_code(&self) -> u8 {
        match self {
            CliError::Scene(_) | CliError::Output { .. } => 2,
            CliError::Simulation(_) | CliError::Bench(_) | CliError::Render(_) | CliError::View(_) => 1,
        }
    }
}

/// Where `XDG_RUNTIME_DIR` is unset, points it at a private folder of our own: the Vulkan
/// loader's window-system code loads libwayland, which otherwise prints "error: XDG_RUNTIME_DIR is
/// invalid or not set" (harmless, but it reads like a failure of ours) every time an adapter opens.
fn quiet_missing_runtime_dir() {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir()) {
        return;
    }
    let uid = std::fs::metadata("/proc/self").map(|m| m.uid()).unwrap_or(0);
    let dir = std::env::temp_dir().join(format!("wobble-runtime-{uid}"));
    let made = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    let ours = std::fs::metadata(&dir).is_ok_and(|m| m.is_dir() && m.uid() == uid && m.mode() & 0o077 == 0);
    if made.is_ok() || ours {
        // SAFETY: called first thing in `main`, before any other thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

fn main() -> ExitCode {
    quiet_missing_runtime_dir();
    let cli = Cli::parse();
    let result = match cli.command.unwrap_or(Command::View(view::ViewArgs::default())) {
        Command::View(args) => view::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Check { scene } => check(&scene),
        Command::Bench { what } => run_bench(&what),
        Command::SweepPoint(point) => bench::run_point(&point),
        Command::Render(args) => render::run(&args),
        Command::Hash(args) => hash::run(&args),
        Command::Scenes => {
            for b in BUILTIN_SCENES {
                let default = if b.name == DEFAULT_SCENE { " (default)" } else { "" };
                println!("{:<16} {}{default}", b.name, b.summary);
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Runs a `wobble bench` command.
fn run_bench(command: &BenchCommand) -> Result<(), CliError> {
    match command {
        BenchCommand::Fig5_1(args) => bench::run_sweep(Experiment::Fig5_1, args),
        BenchCommand::Fig5_3(args) => bench::run_sweep(Experiment::Fig5_3, args),
        BenchCommand::Lattice(args) => speed::run_lattice(args),
        BenchCommand::Peers(args) => speed::run_peers(args),
        BenchCommand::Collisions(args) => collisions::run_collisions(args),
    }
}

fn check(arg: &str) -> Result<(), CliError> {
    let origin = SceneOrigin::resolve(arg)?;
    let loaded = scene::load_scene(&origin)?;
    let model = &loaded.model;
    println!("{}: scene \"{}\" is valid", origin.path().display(), model.name);
    println!(
        "  step {:.4e} s ({} substeps of a {:.4} s frame), gravity ({}, {}, {}) m/s², drag {} 1/s",
        model.step_time(),
        model.substeps,
        model.frame_time,
        model.gravity.x,
        model.gravity.y,
        model.gravity.z,
        model.drag
    );
    for body in &model.bodies {
        let pinned = body.pinned.iter().filter(|&&p| p).count();
        println!(
            "  body \"{}\": {} points, {} springs, {}{}",
            body.name,
            body.point_count(),
            body.springs.spring_count(),
            body.settings.topology.label(),
            if pinned > 0 {
                format!(", {pinned} pinned")
            } else {
                String::new()
            }
        );
    }
    for c in &model.colliders {
        let kind = if matches!(c.motion, wobble_engine::collision::ColliderMotion::Static) {
            "static"
        } else {
            "kinematic"
        };
        println!(
            "  collider \"{}\": {kind} box, half extents ({}, {}, {})",
            c.name, c.half_extents.x, c.half_extents.y, c.half_extents.z
        );
    }
    println!(
        "  total: {} points, {} springs",
        model.point_count(),
        model.spring_count()
    );
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}
