//! `wobble bench lattice` and `wobble bench peers`: the standard speed workload (the built-in
//! `lattice` scene at any size) in Wobble, and the same workload in the peer engines of
//! `bench/peers/`, run side by side.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use clap::Args;
use serde::{Deserialize, Serialize};
use wobble_engine::architectures::Arch;
use wobble_engine::ecs::{SimulationOptions, init_thread_pool};
use wobble_engine::scene::{LATTICE_WORKLOAD_FLOOR, SceneOrigin, build_scene_file, lattice_workload, read_scene_file};

use crate::CliError;
use crate::measure::{frames_of_steps, json_line, median_of_rounds, time_frames, turn_order, wobble_exe};

/// Arguments of `wobble bench lattice`.
#[derive(Args, Debug, Clone)]
pub struct LatticeArgs {
    /// Points along each side of the cube (n = 32: 32,768 points, 398,908 springs).
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u32).range(2..=200))]
    pub n: u32,
    /// Worker threads (default: every core).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
    /// Timed steps, a multiple of the scene's 10 substeps.
    #[arg(long, default_value_t = 600, value_parser = clap::value_parser!(u32).range(1..))]
    pub steps: u32,
    /// Untimed steps first, a multiple of the scene's 10 substeps.
    #[arg(long, default_value_t = 10)]
    pub warmup: u32,
    /// Architecture.
    #[arg(long, value_parser = crate::args::parse_arch, default_value = "soa")]
    pub arch: Arch,
    /// Print one JSON line (the fields the peer scripts print) instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Add the built-in `stairs` scene's flight of stairs (lowered 0.3 m, so that its top step is
    /// under the cube) to the ground: the real-time target's colliders.
    #[arg(long)]
    pub stairs: bool,
}

/// How far the stairs are lowered under the workload's cube, metres.
const STAIRS_DROP: f32 = 0.3;

/// One run of the standard workload, by Wobble or a peer: the JSON line every engine prints.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WorkloadRun {
    /// Engine and version.
    pub engine: String,
    /// Points along each side.
    pub n: u32,
    #[serde(default)]
    pub points: u64,
    #[serde(default)]
    pub springs: u64,
    #[serde(default)]
    pub steps: u32,
    #[serde(default)]
    pub threads: u64,
    #[serde(default)]
    pub ms_per_step: f64,
    #[serde(default)]
    pub spring_updates_per_second: f64,
    /// Centre of mass height at the end, metres.
    #[serde(default)]
    pub com_y: f64,
    /// Lowest point at the end, metres.
    #[serde(default)]
    pub min_y: f64,
    /// Milliseconds per step in each stage, where the engine times them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage_ms_per_step: Option<Vec<(String, f64)>>,
    /// Bytes of simulation state (per-point arrays) and of topology (springs), where the engine
    /// reports them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_bytes: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub topology_bytes: Option<u64>,
    /// What differs from the workload.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Simulated time at the end, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulated_seconds: Option<f64>,
    /// Why it could not run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl WorkloadRun {
    /// The cube fell, landed, stayed finite and rests above the ground.
    pub fn physics_ok(&self) -> bool {
        let start = LATTICE_WORKLOAD_FLOOR as f64 + 0.5 * 0.05 * (self.n.saturating_sub(1)) as f64;
        self.error.is_none()
            && self.com_y.is_finite()
            && self.min_y.is_finite()
            && self.com_y > 0.0
            && self.com_y < start - 0.1
            && self.min_y > -0.01
    }
}

/// Runs the workload in this process.
pub fn measure_lattice(args: &LatticeArgs) -> Result<WorkloadRun, CliError> {
    let threads = init_thread_pool(args.threads.map(|t| t as usize));
    let mut file =
        lattice_workload(args.n).ok_or_else(|| CliError::Bench("the built-in lattice scene is missing".into()))?;
    let origin = SceneOrigin::builtin("lattice").ok_or_else(|| CliError::Bench("no built-in lattice scene".into()))?;
    if args.stairs {
        let stairs =
            SceneOrigin::builtin("stairs").ok_or_else(|| CliError::Bench("no built-in stairs scene".into()))?;
        for mut step in read_scene_file(&stairs)?.colliders {
            if step.name.as_deref() != Some("ground") {
                step.center.y -= STAIRS_DROP;
                file.colliders.push(step);
            }
        }
    }
    let model = build_scene_file(&file, &origin)?.model;
    let (warmup, frames) = frames_of_steps(args.steps, args.warmup, model.substeps)?;
    let mut sim = args.arch.build(&model, SimulationOptions::default());
    let timed = time_frames(sim.as_mut(), warmup, frames)?;
    let seconds = timed.seconds;
    let metrics = sim.metrics();
    let springs = sim.spring_count() as u64;
    let memory = sim.memory();
    Ok(WorkloadRun {
        engine: format!("wobble {} ({})", env!("CARGO_PKG_VERSION"), args.arch),
        n: args.n,
        points: sim.point_count() as u64,
        springs,
        steps: args.steps,
        threads: threads as u64,
        ms_per_step: 1e3 * seconds / args.steps as f64,
        spring_updates_per_second: springs as f64 * args.steps as f64 / seconds,
        com_y: metrics.center_of_mass.y as f64,
        min_y: metrics.min_y as f64,
        stage_ms_per_step: Some(timed.stage_ms_per_step(args.steps)),
        simulated_seconds: Some(sim.time()),
        state_bytes: Some(memory.state_bytes as u64),
        topology_bytes: Some(memory.topology_bytes as u64),
        note: Some(format!(
            "ground is a frictionless box whose contact is speculative (the step ends on the face) rather than a clamp after the step{}",
            if args.stairs { "; plus a flight of 5 stairs" } else { "" }
        )),
        error: None,
    })
}

/// `wobble bench lattice`.
pub fn run_lattice(args: &LatticeArgs) -> Result<(), CliError> {
    let run = measure_lattice(args)?;
    if args.json {
        println!("{}", json_line(&run)?);
        return Ok(());
    }
    let per = |bytes: Option<u64>, count: u64| bytes.unwrap_or(0) as f64 / count.max(1) as f64;
    println!(
        "lattice n = {}: {} points, {} springs, {} threads, {}{}",
        run.n,
        run.points,
        run.springs,
        run.threads,
        args.arch,
        if args.stairs { ", ground and stairs" } else { "" }
    );
    println!(
        "{:.4} ms per step, {:.3e} spring updates per second ({} steps after {} warm-up): {:.2} ms per 60 Hz frame of 10 steps",
        run.ms_per_step,
        run.spring_updates_per_second,
        run.steps,
        args.warmup,
        10.0 * run.ms_per_step
    );
    if let Some(stages) = &run.stage_ms_per_step {
        let parts: Vec<String> = stages.iter().map(|(name, ms)| format!("{name} {ms:.4}")).collect();
        println!("ms per step by stage: {}", parts.join(", "));
    }
    println!(
        "memory: state {:.1} bytes per point, topology {:.1} bytes per spring ({:.1} bytes per spring with the state)",
        per(run.state_bytes, run.points),
        per(run.topology_bytes, run.springs),
        per(run.state_bytes.zip(run.topology_bytes).map(|(s, t)| s + t), run.springs),
    );
    println!(
        "physics: centre of mass y = {:.4} m, lowest point y = {:.4} m after {:.3} s: {}",
        run.com_y,
        run.min_y,
        run.simulated_seconds.unwrap_or_default(),
        if run.physics_ok() {
            "fell, landed, finite"
        } else {
            "WRONG"
        }
    );
    Ok(())
}

/// The peer engines: name and script in `bench/peers/`.
const PEERS: [(&str, &str); 6] = [
    ("rapier", "rapier_bench.py"),
    ("newton", "newton_bench.py"),
    ("warp", "warp_bench.py"),
    ("taichi", "taichi_bench.py"),
    ("mujoco", "mujoco_bench.py"),
    ("pybullet", "pybullet_bench.py"),
];

/// Arguments of `wobble bench peers`.
#[derive(Args, Debug, Clone)]
pub struct PeersArgs {
    /// Cube sides to measure.
    #[arg(long, value_delimiter = ',', default_values_t = [10, 20, 32, 48])]
    pub sizes: Vec<u32>,
    /// Rounds; each engine's figure is the median of its rounds. Within a round the engines take
    /// turns at each size, in an order that rotates every round.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=20))]
    pub rounds: u32,
    /// Threads for every engine that can choose (default: every core).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
    /// Only these peers (default: all of rapier, newton, warp, taichi, mujoco, pybullet).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Folder of the peer scripts; their virtualenv is `.venv` inside it (made by `setup.sh`).
    #[arg(long, default_value = "bench/peers")]
    pub peers_dir: PathBuf,
    /// Seconds one run may take; a peer that runs out of time or fails is not run at larger sizes.
    #[arg(long, default_value_t = 600)]
    pub timeout: u64,
    /// Output folder.
    #[arg(long, default_value = "results/peers")]
    pub out: PathBuf,
}

/// One engine to run: its name and the command that prints its JSON line.
struct Contender {
    name: String,
    program: PathBuf,
    args: Vec<String>,
}

impl Contender {
    fn command(&self, n: u32, threads: Option<u64>) -> Command {
        let mut cmd = Command::new(&self.program);
        cmd.args(&self.args).args(["--n", &n.to_string()]);
        if let Some(t) = threads {
            cmd.args(["--threads", &t.to_string()]);
        }
        cmd
    }
}

/// The engines to run: Wobble, then every peer whose script and virtualenv are there. Prints why
/// a peer is left out.
fn contenders(args: &PeersArgs) -> Result<Vec<Contender>, CliError> {
    let mut all = vec![Contender {
        name: "wobble".into(),
        program: wobble_exe()?,
        args: vec!["bench".into(), "lattice".into(), "--json".into()],
    }];
    for wanted in &args.only {
        if !PEERS.iter().any(|(name, _)| name == wanted) {
            return Err(CliError::Bench(format!(
                "unknown peer `{wanted}`: choose from {}",
                PEERS.map(|(n, _)| n).join(", ")
            )));
        }
    }
    let python = args.peers_dir.join(".venv/bin/python");
    if !python.exists() {
        println!(
            "peers skipped: no virtualenv at {} (run `bash {}` to make it); measuring Wobble alone",
            args.peers_dir.join(".venv").display(),
            args.peers_dir.join("setup.sh").display()
        );
        return Ok(all);
    }
    for (name, script) in PEERS {
        if !args.only.is_empty() && !args.only.iter().any(|o| o == name) {
            continue;
        }
        let path = args.peers_dir.join(script);
        if !path.exists() {
            println!("{name} skipped: {} is missing", path.display());
            continue;
        }
        all.push(Contender {
            name: name.into(),
            program: python.clone(),
            args: vec![path.display().to_string()],
        });
    }
    Ok(all)
}

/// Runs one engine once, within `timeout`; its stdout and stderr go to `log`.
fn run_once(cmd: &mut Command, timeout: Duration, log: &Path) -> Result<WorkloadRun, String> {
    let out_path = log.with_extension("json");
    let stdout = fs::File::create(&out_path).map_err(|e| format!("{}: {e}", out_path.display()))?;
    let stderr = fs::File::create(log).map_err(|e| format!("{}: {e}", log.display()))?;
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .spawn()
        .map_err(|e| format!("cannot start: {e}"))?;
    let started = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if started.elapsed() > timeout => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("ran out of time ({} s)", timeout.as_secs()));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => return Err(format!("lost the process: {e}")),
        }
    };
    let text = fs::read_to_string(&out_path).unwrap_or_default();
    let line = text.lines().rev().find(|l| l.trim_start().starts_with('{'));
    match line.map(serde_json::from_str::<WorkloadRun>) {
        Some(Ok(run)) => match &run.error {
            Some(e) => Err(e.clone()),
            None => Ok(run),
        },
        Some(Err(e)) => Err(format!("unreadable result ({e}); see {}", log.display())),
        None => Err(format!(
            "printed no result (exit status {status}); see {}",
            log.display()
        )),
    }
}

/// The median run (by time) of an engine's rounds at one size.
fn median_run(runs: &[WorkloadRun]) -> Option<WorkloadRun> {
    let mut sorted = runs.to_vec();
    sorted.sort_by(|a, b| a.ms_per_step.total_cmp(&b.ms_per_step));
    let mut median = sorted.get(sorted.len().checked_sub(1)? / 2)?.clone();
    median.ms_per_step = median_of_rounds(&sorted.iter().map(|r| r.ms_per_step).collect::<Vec<_>>());
    median.spring_updates_per_second = median.springs as f64 * 1e3 / median.ms_per_step.max(f64::MIN_POSITIVE);
    Some(median)
}

/// One row of the table: an engine at one size, its median run or why it has none.
struct Row {
    engine: String,
    n: u32,
    result: Result<WorkloadRun, String>,
}

/// `wobble bench peers`.
pub fn run_peers(args: &PeersArgs) -> Result<(), CliError> {
    let engines = contenders(args)?;
    let logs = args.out.join("logs");
    fs::create_dir_all(&logs).map_err(|source| CliError::Output {
        path: logs.clone(),
        source,
    })?;
    let timeout = Duration::from_secs(args.timeout);
    let mut given_up: Vec<Option<String>> = vec![None; engines.len()];
    let mut rows = Vec::new();
    for &n in &args.sizes {
        let mut runs: Vec<Vec<WorkloadRun>> = vec![Vec::new(); engines.len()];
        let mut failures: Vec<Option<String>> = vec![None; engines.len()];
        for round in 0..args.rounds as usize {
            for which in turn_order(round, engines.len()) {
                let engine = &engines[which];
                if given_up[which].is_some() || failures[which].is_some() {
                    continue;
                }
                eprintln!("round {}/{}: {} n = {n}", round + 1, args.rounds, engine.name);
                let log = logs.join(format!("{}-{n}-{}.log", engine.name, round + 1));
                match run_once(&mut engine.command(n, args.threads), timeout, &log) {
                    Ok(run) => runs[which].push(run),
                    Err(why) => failures[which] = Some(why),
                }
            }
        }
        for (which, engine) in engines.iter().enumerate() {
            let result = match (&given_up[which], &failures[which]) {
                (Some(why), _) => Err(why.clone()),
                (None, Some(why)) => {
                    given_up[which] = Some(format!("not run: failed at n = {n}"));
                    Err(why.clone())
                }
                (None, None) => median_run(&runs[which]).ok_or_else(|| "no run".to_string()),
            };
            rows.push(Row {
                engine: engine.name.clone(),
                n,
                result,
            });
        }
    }
    let table = peers_table(&rows, args);
    print!("{table}");
    let write = |path: PathBuf, text: String| {
        fs::write(&path, text).map_err(|source| CliError::Output {
            path: path.clone(),
            source,
        })?;
        println!("wrote {}", path.display());
        Ok::<(), CliError>(())
    };
    write(args.out.join("table.md"), table)?;
    let mut jsonl = String::new();
    for row in &rows {
        if let Ok(run) = &row.result {
            let _ = writeln!(jsonl, "{}", serde_json::to_string(run).unwrap_or_default());
        }
    }
    write(args.out.join("runs.jsonl"), jsonl)
}

/// The Markdown table: every engine at every size, with its time relative to Wobble's.
fn peers_table(rows: &[Row], args: &PeersArgs) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Standard lattice workload, {} round(s), median per engine; `x wobble` = the engine's ms per step / Wobble's.\n",
        args.rounds
    );
    let _ = writeln!(
        s,
        "| engine | n | points | springs | threads | ms/step | spring updates/s | x wobble | com_y | min_y | physics | note |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in rows {
        let wobble = rows
            .iter()
            .find(|r| r.n == row.n && r.engine == "wobble")
            .and_then(|r| r.result.as_ref().ok());
        match &row.result {
            Ok(run) => {
                let ratio = wobble.map_or("-".to_string(), |w| format!("{:.1}", run.ms_per_step / w.ms_per_step));
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {:.4} | {:.3e} | {ratio} | {:.4} | {:.4} | {} | {} |",
                    run.engine,
                    row.n,
                    run.points,
                    run.springs,
                    run.threads,
                    run.ms_per_step,
                    run.spring_updates_per_second,
                    run.com_y,
                    run.min_y,
                    if run.physics_ok() { "ok" } else { "WRONG" },
                    run.note.as_deref().unwrap_or("").replace('|', "/"),
                );
            }
            Err(why) => {
                let _ = writeln!(
                    s,
                    "| {} | {} | | | | | | | | | | {} |",
                    row.engine,
                    row.n,
                    why.replace('|', "/")
                );
            }
        }
    }
    s
}
