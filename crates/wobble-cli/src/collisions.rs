//! `wobble bench collisions`: the collision workload (soft bodies in stacks dropped onto a field
//! of static boxes, of shaped colliders or onto a triangle mesh, touching each other), one size or a scaling curve
//! over the point count.

use std::fmt::Write as _;

use clap::Args;
use serde::Serialize;
use wobble_engine::architectures::Arch;
use wobble_engine::collision::Shape;
use wobble_engine::diagnostics::Stage;
use wobble_engine::ecs::{SimulationOptions, init_thread_pool};
use wobble_engine::scene::{
    COLLISION_WORKLOAD_BODY, MeshGround, SceneOrigin, build_scene_file, collision_workload, collision_workload_on_mesh,
    collision_workload_with_shapes,
};

use crate::CliError;
use crate::measure::{frames_of_steps, json_line, time_frames};

/// Arguments of `wobble bench collisions`.
#[derive(Args, Debug, Clone)]
pub struct CollisionsArgs {
    /// Mass points in all, rounded to whole bodies of 12,500.
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u32).range(1..=4_000_000))]
    pub points: u32,
    /// Static pillars besides the ground.
    #[arg(long, default_value_t = 1_000, value_parser = clap::value_parser!(u32).range(0..=1_000_000))]
    pub boxes: u32,
    /// Make the pillars shaped colliders (by turns a box at any orientation, a ball and a lying
    /// capsule) and the ground a plane, instead of axis-aligned boxes.
    #[arg(long, conflicts_with = "mesh")]
    pub shapes: bool,
    /// Drop the bodies onto rolling ground made of `--triangles` triangles (a heightfield, met
    /// as a triangle mesh) instead of among pillars.
    #[arg(long)]
    pub mesh: bool,
    /// Give the `--mesh` ground as plain triangles, which a tree finds (as for a mesh read
    /// from a file), instead of as a heightfield, whose cells find them.
    #[arg(long, requires = "mesh")]
    pub as_triangles: bool,
    /// Triangles of the `--mesh` ground, about.
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u32).range(2..=4_000_000))]
    pub triangles: u32,
    /// Worker threads (default: every core).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
    /// Timed steps, a multiple of the scene's 10 substeps.
    #[arg(long, default_value_t = 600, value_parser = clap::value_parser!(u32).range(10..))]
    pub steps: u32,
    /// Untimed steps first, a multiple of the scene's 10 substeps.
    #[arg(long, default_value_t = 10)]
    pub warmup: u32,
    /// Architecture.
    #[arg(long, value_parser = crate::args::parse_arch, default_value = "soa")]
    pub arch: Arch,
    /// Measure the scaling curve instead: 1, 2, 4, 8 and 16 bodies (12,500 to 200,000 points)
    /// among the same boxes, each size once, smallest first.
    #[arg(long)]
    pub scaling: bool,
    /// Print one JSON line per size instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Report each collider's contacts every frame (`Architecture::set_contact_reports`), to
    /// measure what the reports cost.
    #[arg(long)]
    pub contact_reports: bool,
}

/// One size of the collision workload, measured.
#[derive(Clone, Debug, Serialize)]
pub struct CollisionRun {
    /// Mass points.
    pub points: u64,
    /// Soft bodies.
    pub bodies: u64,
    /// Scene boxes, the ground included.
    pub boxes: u64,
    /// Shaped colliders, the ground included.
    pub shapes: u64,
    /// Triangles of the mesh colliders.
    pub triangles: u64,
    /// Springs.
    pub springs: u64,
    /// Timed steps.
    pub steps: u32,
    /// Threads.
    pub threads: u64,
    /// Wall-clock milliseconds per step, every stage.
    pub ms_per_step: f64,
    /// Milliseconds per step in the collision stage (soft-soft then scene contacts).
    pub collision_ms_per_step: f64,
    /// Milliseconds per step in each stage.
    pub stage_ms_per_step: Vec<(String, f64)>,
    /// Points in contact in a frame's last step, averaged over the timed frames.
    pub contacts_per_step: f64,
    /// Lowest point at the end, metres (nothing falls through the ground).
    pub min_y: f64,
    /// Every point finite and above the ground at the end.
    pub physics_ok: bool,
}

/// Measures the workload with `points` points.
fn measure(args: &CollisionsArgs, points: u32) -> Result<CollisionRun, CliError> {
    let threads = init_thread_pool(args.threads.map(|t| t as usize));
    let file = if args.shapes {
        collision_workload_with_shapes(points, args.boxes)
    } else if args.mesh {
        let ground = if args.as_triangles {
            MeshGround::Triangles
        } else {
            MeshGround::Heightfield
        };
        collision_workload_on_mesh(points, args.triangles, ground)
    } else {
        collision_workload(points, args.boxes)
    }
    .ok_or_else(|| CliError::Bench("the built-in lattice scene is missing".into()))?;
    let origin = SceneOrigin::builtin("lattice").ok_or_else(|| CliError::Bench("no built-in lattice scene".into()))?;
    let model = build_scene_file(&file, &origin)?.model;
    let (warmup, frames) = frames_of_steps(args.steps, args.warmup, model.substeps)?;
    let (bodies, boxes, shapes) = (
        model.bodies.len() as u64,
        model.colliders.len() as u64,
        model.shaped_colliders.len() as u64,
    );
    let triangles = model
        .shaped_colliders
        .iter()
        .map(|c| match &c.shape {
            Shape::Mesh(mesh) => mesh.triangles().len() as u64,
            _ => 0,
        })
        .sum();
    let mut sim = args.arch.build(&model, SimulationOptions::default());
    sim.set_contact_reports(args.contact_reports);
    let timed = time_frames(sim.as_mut(), warmup, frames)?;
    let metrics = sim.metrics();
    let steps = args.steps as f64;
    let min_y = metrics.min_y as f64;
    Ok(CollisionRun {
        points: sim.point_count() as u64,
        bodies,
        boxes,
        shapes,
        triangles,
        springs: sim.spring_count() as u64,
        steps: args.steps,
        threads: threads as u64,
        ms_per_step: 1e3 * timed.seconds / steps,
        collision_ms_per_step: timed.stages[Stage::Collisions as usize] / steps,
        stage_ms_per_step: timed.stage_ms_per_step(args.steps),
        contacts_per_step: timed.contacts as f64 / frames as f64,
        min_y,
        // The step's own finite check has passed (it fails the run otherwise).
        physics_ok: min_y.is_finite() && min_y > -0.01,
    })
}

/// `wobble bench collisions`.
pub fn run_collisions(args: &CollisionsArgs) -> Result<(), CliError> {
    let body = COLLISION_WORKLOAD_BODY.0 * COLLISION_WORKLOAD_BODY.1 * COLLISION_WORKLOAD_BODY.2;
    let sizes: Vec<u32> = if args.scaling {
        [1, 2, 4, 8, 16].map(|bodies| bodies * body).to_vec()
    } else {
        vec![args.points]
    };
    let mut runs: Vec<CollisionRun> = Vec::new();
    for &points in &sizes {
        let run = measure(args, points)?;
        if args.json {
            println!("{}", json_line(&run)?);
        }
        runs.push(run);
    }
    if !args.json {
        print!("{}", table(&runs, args.arch));
    }
    Ok(())
}

/// The runs as a Markdown table, with each size's collision time against the size before.
fn table(runs: &[CollisionRun], arch: Arch) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| points | bodies | boxes | shapes | triangles | springs | threads | ms/step ({arch}) | collisions ms/step | x previous size | contacts/step | forces ms/step | physics |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (k, run) in runs.iter().enumerate() {
        let ratio = k
            .checked_sub(1)
            .map(|p| format!("{:.2}", run.collision_ms_per_step / runs[p].collision_ms_per_step))
            .unwrap_or_default();
        let forces = run
            .stage_ms_per_step
            .iter()
            .find(|(name, _)| name == Stage::Forces.name())
            .map_or(0.0, |(_, ms)| *ms);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {} | {:.0} | {:.3} | {} |",
            run.points,
            run.bodies,
            run.boxes,
            run.shapes,
            run.triangles,
            run.springs,
            run.threads,
            run.ms_per_step,
            run.collision_ms_per_step,
            ratio,
            run.contacts_per_step,
            forces,
            if run.physics_ok { "ok" } else { "WRONG" }
        );
    }
    out
}
