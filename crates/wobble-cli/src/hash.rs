//! `wobble hash`: the hash of each scene's state after a number of frames, one line per scene in
//! the format of the committed `crates/wobble-engine/tests/state_hashes.txt`, so a run on any
//! machine, architecture or thread count can be compared with the pinned results.

use clap::Args;
use wobble_engine::architectures::Arch;
use wobble_engine::ecs::{SimulationOptions, init_thread_pool};
use wobble_engine::scene::{self, BUILTIN_SCENES, SceneOrigin};

use crate::CliError;
use crate::args::{MAX_FRAMES, MAX_THREADS, parse_arch};

/// Frames each scene runs before its state is hashed: the frames of the committed hashes.
pub const HASH_FRAMES: u64 = 120;

/// Arguments of `wobble hash`.
#[derive(Args, Debug)]
pub struct HashArgs {
    /// Scene files (.ron) or built-in scene names; default: every built-in scene.
    pub scenes: Vec<String>,
    /// Frames to simulate before hashing.
    #[arg(long, default_value_t = HASH_FRAMES, value_parser = clap::value_parser!(u64).range(0..=MAX_FRAMES))]
    pub frames: u64,
    /// Worker threads in the pool (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_THREADS))]
    pub threads: Option<u64>,
    /// Architecture that simulates the scenes (every one gives the same hash).
    #[arg(long, default_value_t = Arch::default(), value_parser = parse_arch)]
    pub arch: Arch,
}

/// Prints `NAME FRAMES HASH` for each scene.
pub fn run(args: &HashArgs) -> Result<(), CliError> {
    init_thread_pool(args.threads.map(|t| t as usize));
    let origins: Vec<SceneOrigin> = if args.scenes.is_empty() {
        BUILTIN_SCENES.iter().map(SceneOrigin::Builtin).collect()
    } else {
        args.scenes
            .iter()
            .map(|s| SceneOrigin::resolve(s))
            .collect::<Result<_, _>>()?
    };
    for origin in &origins {
        let model = scene::load_scene(origin)?.model;
        let mut sim = args.arch.build(&model, SimulationOptions::default());
        for _ in 0..args.frames {
            sim.step_frame()?;
        }
        let name = match origin {
            SceneOrigin::Builtin(b) => b.name.to_string(),
            other => other.path().display().to_string(),
        };
        println!("{name} {} {}", args.frames, sim.state().hash());
    }
    Ok(())
}
