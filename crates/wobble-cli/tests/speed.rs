//! `wobble bench lattice` and `wobble bench peers`: the standard workload's JSON line, its physics
//! check, and the peer table when no peer is installed.

use std::process::{Command, Output};

fn wobble(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wobble"))
        .args(args)
        .output()
        .expect("wobble runs")
}

/// Springs of the 26-neighbour lattice of side n: axis, face-diagonal and body-diagonal pairs.
fn lattice_springs(n: u64) -> u64 {
    3 * n * n * (n - 1) + 6 * n * (n - 1) * (n - 1) + 4 * (n - 1).pow(3)
}

#[test]
fn the_spring_count_formula_gives_the_issue_figure() {
    assert_eq!(lattice_springs(32), 398_908);
}

#[test]
fn bench_lattice_prints_one_json_line_with_the_workload_and_its_physics() {
    // 610 steps: the cube falls 0.5 m, lands and settles, as at full size.
    let out = wobble(&["bench", "lattice", "--n", "6", "--json", "--threads", "1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "{text}");
    let run: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    for field in [
        "engine",
        "n",
        "points",
        "springs",
        "steps",
        "threads",
        "ms_per_step",
        "spring_updates_per_second",
        "com_y",
        "min_y",
    ] {
        assert!(run.get(field).is_some(), "{field} missing from {text}");
    }
    assert_eq!(run["n"], 6);
    assert_eq!(run["points"], 216);
    assert_eq!(run["springs"].as_u64(), Some(lattice_springs(6)));
    assert_eq!(run["steps"], 600);
    assert_eq!(run["threads"], 1);
    let ms = run["ms_per_step"].as_f64().unwrap();
    let rate = run["spring_updates_per_second"].as_f64().unwrap();
    assert!(ms > 0.0);
    let expected = lattice_springs(6) as f64 / (ms * 1e-3);
    assert!((rate / expected - 1.0).abs() < 1e-6, "{rate} vs {expected}");
    // Fell from a centre at 0.625 m and landed (this small cube is bouncing after 1 s); no point
    // below the ground.
    let (com, min) = (run["com_y"].as_f64().unwrap(), run["min_y"].as_f64().unwrap());
    assert!(com > 0.05 && com < 0.4, "com_y {com}");
    assert!(min > -1e-3 && min < 0.3, "min_y {min}");
    let memory = run["state_bytes"].as_u64().unwrap() + run["topology_bytes"].as_u64().unwrap();
    assert!(memory > 0);
}

#[test]
fn bench_lattice_summary_reports_speed_stages_memory_and_physics() {
    let out = wobble(&["bench", "lattice", "--n", "5", "--steps", "100"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    for expected in [
        "lattice n = 5: 125 points",
        "ms per step",
        "spring updates per second",
        "by stage: topology",
        "bytes per point",
        "bytes per spring",
        "centre of mass y",
    ] {
        assert!(text.contains(expected), "`{expected}` missing from:\n{text}");
    }
}

#[test]
fn bench_lattice_refuses_steps_that_are_not_whole_frames() {
    let out = wobble(&["bench", "lattice", "--n", "4", "--steps", "65"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--steps 65 is not a multiple of the scene's 10 substeps"),
        "{err}"
    );
}

#[test]
fn bench_peers_without_their_virtualenv_measures_wobble_alone_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let out = wobble(&[
        "bench",
        "peers",
        "--sizes",
        "4,5",
        "--rounds",
        "1",
        "--peers-dir",
        dir.path().to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("peers skipped: no virtualenv at"), "{text}");
    assert!(text.contains("setup.sh"), "{text}");
    let table = std::fs::read_to_string(out_dir.join("table.md")).unwrap();
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| wobble")).collect();
    assert_eq!(rows.len(), 2, "{table}");
    assert!(rows.iter().all(|r| r.contains("| ok |")), "{table}");
    let runs = std::fs::read_to_string(out_dir.join("runs.jsonl")).unwrap();
    assert_eq!(runs.lines().count(), 2);
}

#[test]
fn bench_peers_refuses_an_unknown_peer() {
    let out = wobble(&["bench", "peers", "--only", "havok"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown peer `havok`"), "{err}");
}

#[test]
fn bench_collisions_measures_bodies_among_boxes_and_checks_them() {
    // Two bodies of 12,500 points stacked over 100 pillars, 300 steps: the lower body lands on
    // the pillars and the upper one on it.
    let out = wobble(&[
        "bench",
        "collisions",
        "--points",
        "25000",
        "--boxes",
        "100",
        "--steps",
        "300",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "{text}");
    let run: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(run["points"], 25_000);
    assert_eq!(run["bodies"], 2);
    assert_eq!(run["boxes"], 101, "100 pillars and the ground");
    assert_eq!(run["steps"], 300);
    assert_eq!(run["physics_ok"], true, "{text}");
    assert!(run["contacts_per_step"].as_f64().unwrap() > 500.0, "{text}");
    let (total, collisions) = (
        run["ms_per_step"].as_f64().unwrap(),
        run["collision_ms_per_step"].as_f64().unwrap(),
    );
    assert!(collisions > 0.0 && collisions < total, "{text}");
}

#[test]
fn bench_collisions_with_shapes_measures_bodies_among_shaped_colliders() {
    // The same bodies over 100 turned boxes, balls and capsules on a ground plane.
    let out = wobble(&[
        "bench",
        "collisions",
        "--shapes",
        "--points",
        "25000",
        "--boxes",
        "100",
        "--steps",
        "300",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let run: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(run["boxes"], 0, "{text}");
    assert_eq!(run["shapes"], 101, "100 pillars and the ground plane");
    assert_eq!(run["physics_ok"], true, "{text}");
    assert!(run["contacts_per_step"].as_f64().unwrap() > 500.0, "{text}");
    // Nothing sank into the ground: the lowest point is at least its radius above it.
    assert!(run["min_y"].as_f64().unwrap() > 0.019, "{text}");
}

#[test]
fn bench_collisions_on_a_mesh_measures_bodies_resting_on_triangles() {
    // The same bodies dropped onto rolling ground of about 5,000 triangles.
    let out = wobble(&[
        "bench",
        "collisions",
        "--mesh",
        "--triangles",
        "5000",
        "--points",
        "12500",
        "--steps",
        "600",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let run: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(run["shapes"], 1, "{text}");
    assert_eq!(run["triangles"], 5000, "50 x 50 cells, two triangles each: {text}");
    assert_eq!(run["physics_ok"], true, "{text}");
    // The bottom layer (625 points) lands about a third of the way in and rests on the ground,
    // none of it below the lowest ground (3 cm down) by more than its radius.
    assert!(run["contacts_per_step"].as_f64().unwrap() > 200.0, "{text}");
    assert!(run["min_y"].as_f64().unwrap() > -0.011, "{text}");
}

#[test]
fn bench_collisions_refuses_steps_that_are_not_whole_frames() {
    let out = wobble(&["bench", "collisions", "--points", "12500", "--steps", "15"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a multiple"));
}
