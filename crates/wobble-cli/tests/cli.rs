//! The `wobble` binary end to end: outputs, determinism across thread counts, and every kind of
//! bad input (clear message naming file and field, exit status 2, no panic).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn wobble(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wobble"))
        .args(args)
        .output()
        .expect("the wobble binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn write_scene(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn run_prints_a_summary_and_writes_trace_and_state() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    let state = dir.path().join("state.json");
    let o = wobble(&[
        "run",
        "pusher",
        "--frames",
        "20",
        "--trace",
        trace.to_str().unwrap(),
        "--state-out",
        state.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for key in [
        "points",
        "springs",
        "frames",
        "ms/frame",
        "median",
        "p95",
        "stage ms",
        "topology",
        "forces",
        "collisions",
        "integration",
        "contacts",
    ] {
        assert!(out.contains(key), "summary lacks `{key}`:\n{out}");
    }
    let csv = std::fs::read_to_string(&trace).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    // The frame's columns, then four for each of the pusher's two colliders.
    assert_eq!(
        lines[0],
        "frame,time,com_x,com_y,com_z,momentum_x,momentum_y,momentum_z,kinetic_energy,spring_energy,gravity_energy,min_y,max_speed,springs,contacts,\
         ground.contacts,ground.force_x,ground.force_y,ground.force_z,plate.contacts,plate.force_x,plate.force_y,plate.force_z"
    );
    assert_eq!(lines.len(), 1 + 21, "header, the initial state and one row per frame");
    assert!(lines.iter().skip(1).all(|l| l.split(',').count() == 15 + 8));
    // The body lands on the ground in the first frames: its contacts and a downward force.
    let last: Vec<f64> = lines[21].split(',').map(|v| v.parse().unwrap()).collect();
    assert!(last[15] > 0.0 && last[17] < 0.0, "ground: {:?}", &last[15..19]);
    assert!(
        out.contains("collider     ground:") && out.contains("points touching"),
        "{out}"
    );
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap();
    assert_eq!(json["frame"], 20);
    let body = &json["bodies"][0];
    assert_eq!(body["positions"].as_array().unwrap().len(), 216);
    assert_eq!(body["velocities"].as_array().unwrap().len(), 216);
}

#[test]
fn one_thread_and_two_threads_give_bit_identical_state() {
    let dir = tempfile::tempdir().unwrap();
    // Two interleaved bodies of 2,331 points: every system, soft-soft contact included, has
    // enough points to run in parallel (small scenes run their systems on one thread).
    let interleaved = write_scene(
        dir.path(),
        "interleaved.ron",
        "Scene(gravity: (0.0, 0.0, 0.0), bodies: [
            Body(name: \"a\", shape: Lattice(counts: (11, 11, 11), spacing: 0.1), radius: 0.05),
            Body(name: \"b\", shape: Lattice(counts: (10, 10, 10), spacing: 0.1), radius: 0.05, velocity: (0.2, 0.0, 0.0))])",
    );
    let scenes = [
        "large_body",
        "viscosity",
        "two_bodies",
        "layers",
        "nearest_update",
        "cloth",
        "stairs",
        interleaved.to_str().unwrap(),
    ];
    // The two parallel architectures: the entity-per-point ECS and the packed default.
    for arch in ["ecs", "soa"] {
        for scene in scenes {
            let mut states = Vec::new();
            for threads in ["1", "2"] {
                for parallel_systems in [false, true] {
                    let path = dir.path().join(format!(
                        "state-{arch}-{}-{threads}-{parallel_systems}.json",
                        states.len()
                    ));
                    let mut args = vec![
                        "run",
                        scene,
                        "--arch",
                        arch,
                        "--frames",
                        "60",
                        "--threads",
                        threads,
                        "--state-out",
                        path.to_str().unwrap(),
                    ];
                    if parallel_systems {
                        args.push("--parallel-systems");
                    }
                    let o = wobble(&args);
                    assert!(o.status.success(), "{arch} {scene}: {}", stderr(&o));
                    let out = stdout(&o);
                    assert!(
                        out.contains(&format!("threads      {threads} in the pool")),
                        "{arch} {scene}: ran on another thread count"
                    );
                    assert!(out.contains(&format!("architecture {arch}")), "{out}");
                    states.push(std::fs::read(&path).unwrap());
                }
            }
            assert!(
                states.iter().all(|s| *s == states[0]),
                "{arch} {scene}: state differs between thread counts or executors"
            );
        }
    }
}

#[test]
fn check_prints_what_it_would_build() {
    let o = wobble(&["check", "viscosity"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("body \"blob\": 216 points"), "{out}");
    assert!(out.contains("closest points"), "{out}");
    assert!(out.contains("total: 864 points"), "{out}");
}

#[test]
fn scene_files_on_disk_and_their_meshes_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for entry in std::fs::read_dir(&root).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            let o = wobble(&["check", path.to_str().unwrap()]);
            assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
        }
    }
}

/// Runs `wobble check` on a scene text and returns its error output, asserting exit status 2.
fn rejected(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = write_scene(dir.path(), "bad.ron", text);
    let o = wobble(&["check", path.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "expected exit status 2 for:\n{text}\ngot {:?}, stderr:\n{err}",
        o.status
    );
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{err}");
    assert!(err.contains("bad.ron"), "the message names the file: {err}");
    // `run` rejects it the same way.
    let o = wobble(&["run", path.to_str().unwrap(), "--frames", "1"]);
    assert_eq!(o.status.code(), Some(2));
    err
}

const GROUND: &str = "colliders: [Collider(center: (0.0, -0.5, 0.0), half_extents: (5.0, 0.5, 5.0))]";

fn body(fields: &str) -> String {
    format!("Scene(bodies: [Body(shape: Lattice(counts: (3, 3, 3), spacing: 0.1), {fields})], {GROUND})")
}

fn assert_mentions(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "message lacks `{p}`:\n{err}");
    }
}

#[test]
fn unreadable_file_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    // A folder cannot be read as a file.
    let o = wobble(&["check", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(&stderr(&o), &["cannot read the scene file"]);
    let o = wobble(&["run", "no_such_scene_anywhere"]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(&stderr(&o), &["no_such_scene_anywhere", "built-in scenes: stairs"]);
}

#[test]
fn malformed_file_is_reported_with_its_position() {
    let err = rejected("Scene(bodies: [Body(shape: Lattice(counts: (3, 3, 3), spacing: 0.1)]");
    assert_mentions(&err, &["bad.ron:1:"]);
}

#[test]
fn unknown_field_is_reported() {
    assert_mentions(&rejected(&body("stifness: 10.0")), &["stifness", "stiffness"]);
    assert_mentions(&rejected("Scene(gravty: (0.0, 0.0, 0.0), bodies: [])"), &["gravty"]);
}

#[test]
fn nan_and_infinite_numbers_are_rejected() {
    assert_mentions(&rejected(&body("stiffness: NaN")), &["bodies[0].stiffness", "finite"]);
    assert_mentions(
        &rejected(&body("position: (0.0, inf, 0.0)")),
        &["bodies[0].position", "finite"],
    );
    assert_mentions(
        &rejected(
            "Scene(gravity: (0.0, -inf, 0.0), bodies: [Body(shape: Points([(0.0, 0.0, 0.0)]), springs: Explicit([]))])",
        ),
        &["gravity", "finite"],
    );
}

#[test]
fn zero_or_negative_mass_is_rejected() {
    assert_mentions(&rejected(&body("mass: 0.0")), &["bodies[0].mass", "greater than zero"]);
    assert_mentions(&rejected(&body("mass: -1.0")), &["bodies[0].mass", "greater than zero"]);
}

#[test]
fn negative_stiffness_or_damping_is_rejected() {
    assert_mentions(
        &rejected(&body("stiffness: -5.0")),
        &["bodies[0].stiffness", "zero or more"],
    );
    assert_mentions(
        &rejected(&body("damping: -0.1")),
        &["bodies[0].damping", "zero or more"],
    );
}

#[test]
fn non_positive_frame_time_or_substeps_is_rejected() {
    let scene = |top: &str| format!("Scene({top}, bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1))])");
    assert_mentions(
        &rejected(&scene("frame_time: 0.0")),
        &["frame_time", "greater than zero"],
    );
    assert_mentions(
        &rejected(&scene("frame_time: -0.01")),
        &["frame_time", "greater than zero"],
    );
    assert_mentions(&rejected(&scene("substeps: 0")), &["substeps", "from 1"]);
    assert_mentions(&rejected(&scene("substeps: -3")), &["substeps", "from 1"]);
}

#[test]
fn k_larger_than_the_points_minus_one_is_rejected() {
    // 27 points: K may be at most 26.
    assert_mentions(
        &rejected(&body("springs: NearestNeighbours(k: 27)")),
        &["bodies[0].springs.k", "26"],
    );
    assert_mentions(
        &rejected(&body("springs: FixedNearest(k: 40)")),
        &["bodies[0].springs.k", "26"],
    );
    assert_mentions(
        &rejected(&body("springs: FixedNearest(k: 0)")),
        &["bodies[0].springs.k", "between 1 and 64"],
    );
}

#[test]
fn empty_body_is_rejected() {
    let err = rejected("Scene(bodies: [Body(shape: Points([]), springs: Explicit([]))])");
    assert_mentions(&err, &["bodies[0].shape", "empty"]);
    assert_mentions(
        &rejected("Scene(bodies: [Body(shape: Lattice(counts: (0, 3, 3), spacing: 0.1))])"),
        &["empty"],
    );
}

#[test]
fn spring_indices_out_of_range_are_rejected() {
    let err = rejected(&body("springs: Explicit([(0, 1), (3, 27)])"));
    assert_mentions(&err, &["bodies[0].springs[1]", "27", "27 points"]);
    assert_mentions(
        &rejected(&body("pinned: [100]")),
        &["bodies[0].pinned[0]", "out of range"],
    );
}

#[test]
fn missing_obj_file_is_reported() {
    let err = rejected("Scene(bodies: [Body(shape: Mesh(path: \"meshes/not_there.obj\"))])");
    assert_mentions(&err, &["bodies[0].shape.path", "not_there.obj", "cannot read OBJ"]);
}

#[test]
fn a_step_beyond_the_stability_bound_warns_and_divergence_stops_with_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_scene(
        dir.path(),
        "stiff.ron",
        "Scene(gravity: (0.0, 0.0, 0.0), substeps: 1, bodies: [Body(name: \"rock\", shape: Lattice(counts: (3, 3, 3), spacing: 0.1),
         velocity: (0.0, 0.0, 0.0), stiffness: 50000.0, rest_length: Constant(0.12))])",
    );
    let o = wobble(&["check", path.to_str().unwrap()]);
    assert!(o.status.success());
    assert_mentions(&stderr(&o), &["warning", "\"rock\"", "stability bound", "substeps >="]);
    let o = wobble(&["run", path.to_str().unwrap(), "--frames", "200"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_mentions(&stderr(&o), &["body \"rock\", point", "during frame", "diverged"]);
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn unwritable_output_is_reported() {
    let o = wobble(&[
        "run",
        "pusher",
        "--frames",
        "1",
        "--trace",
        "/nonexistent-dir/trace.csv",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(&stderr(&o), &["/nonexistent-dir/trace.csv", "cannot write"]);
}

#[test]
fn run_without_a_scene_runs_the_default_scene_for_300_frames() {
    let o = wobble(&["run"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("scene        stairs"), "{out}");
    assert!(out.contains("frames       300 x 10 substeps"), "{out}");
}

#[test]
fn out_of_range_flags_are_rejected_without_a_panic() {
    for args in [
        ["run", "pusher", "--threads", "100000000"],
        ["run", "pusher", "--threads", "0"],
        ["run", "pusher", "--frames", "18446744073709551615"],
        ["run", "pusher", "--frames", "0"],
    ] {
        let o = wobble(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("invalid value"), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn scenes_too_large_to_build_are_refused_before_building() {
    // A radius reaching every one of 216,000 points: refused after counting a bounded number.
    let err = rejected(
        "Scene(bodies: [Body(shape: Lattice(counts: (60, 60, 60), spacing: 0.05), springs: FixedRadius(radius: 100.0))])",
    );
    assert_mentions(
        &err,
        &["bodies[0].springs", "radius 100 m joins more than 50000000 pairs"],
    );
    // A clump of 1,500 points 0.1 mm apart: every point reaches all the others.
    let clump = (0..1500)
        .map(|i| format!("({}, 0.0, 0.0)", 1e-4 * i as f32))
        .collect::<Vec<_>>();
    let err = rejected(&format!(
        "Scene(bodies: [Body(shape: Points([{}]), springs: FixedRadius(radius: 0.2))])",
        clump.join(", ")
    ));
    assert_mentions(
        &err,
        &["bodies[0].springs", "radius 0.2 m reaches more than 1024 points"],
    );
    // A flat sheet with a radius wider than it is thick is fine (about 225 points in reach).
    let dir = tempfile::tempdir().unwrap();
    let flat = write_scene(
        dir.path(),
        "flat.ron",
        "Scene(bodies: [Body(shape: Lattice(counts: (40, 40, 2), spacing: 0.05), springs: ClosestPoints(radius: 0.3))])",
    );
    let o = wobble(&["check", flat.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A closest-points body of a million points could make 64 million springs once it bunches up.
    let err = rejected(
        "Scene(bodies: [Body(shape: Lattice(counts: (100, 100, 100), spacing: 0.05), springs: ClosestPoints(radius: 0.06))])",
    );
    assert_mentions(&err, &["bodies[0].springs", "rebuilt every frame", "128 per point"]);
    // 2.2 million points with K = 64 make at least 70 million springs.
    let err = rejected(
        "Scene(bodies: [Body(shape: Lattice(counts: (130, 130, 130), spacing: 0.05), springs: FixedNearest(k: 64))])",
    );
    assert_mentions(&err, &["bodies[0].springs", "K = 64 make at least", "50000000"]);
    let err = rejected("Scene(bodies: [Body(shape: Lattice(counts: (3000, 3000, 3000), spacing: 0.05))])");
    assert_mentions(&err, &["bodies[0].shape.counts", "10000000"]);
    let two = "Body(shape: Lattice(counts: (200, 200, 200), spacing: 0.05), springs: Explicit([]))";
    assert_mentions(
        &rejected(&format!("Scene(bodies: [{two}, {two}])")),
        &["bodies[1].shape", "10000000 points a scene"],
    );
}

#[test]
fn values_that_overflow_once_combined_are_rejected() {
    assert_mentions(
        &rejected("Scene(bodies: [Body(shape: Lattice(counts: (10, 1, 1), spacing: 1e38))])"),
        &["bodies[0].shape", "not a finite number once placed"],
    );
    assert_mentions(
        &rejected("Scene(frame_time: 1e-40, bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1))])"),
        &["frame_time", "shortest step"],
    );
    assert_mentions(
        &rejected(
            "Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1))], colliders: [Collider(center: (0.0, 0.0, 0.0), half_extents: (1.0, 1.0, 1.0), motion: Oscillate(amplitude: (1.0, 0.0, 0.0), period: 1e-30))])",
        ),
        &["colliders[0].motion.period", "at least 1e-6"],
    );
}

#[test]
fn bad_obj_files_are_reported_with_their_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.obj"), "v 0 0 0\nv nan 1 0\nv 1 1 0\nf 1 2 3\n").unwrap();
    let path = write_scene(
        dir.path(),
        "bad.ron",
        "Scene(bodies: [Body(shape: Mesh(path: \"bad.obj\"))])",
    );
    let o = wobble(&["check", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(&stderr(&o), &["bodies[0].shape.path", "bad.obj", "line 2"]);
}

#[test]
fn a_hull_from_an_obj_file_holds_a_body_up() {
    let dir = tempfile::tempdir().unwrap();
    // A tetrahedron with a flat top at y = 0 and its apex below, and a point inside it that the
    // hull drops; faces are ignored.
    std::fs::write(
        dir.path().join("rock.obj"),
        "v -1 0 -1\nv 1 0 -1\nv 0 0 1\nv 0 -1 0\nv 0 -0.2 -0.2\nf 1 2 3\n",
    )
    .unwrap();
    let path = write_scene(
        dir.path(),
        "rock.ron",
        "Scene(bodies: [Body(shape: Lattice(counts: (3, 3, 3), spacing: 0.05), position: (0.0, 0.3, -0.1))], \
         shaped_colliders: [ShapedCollider(shape: Hull(path: \"rock.obj\", scale: 0.5))])",
    );
    let state = dir.path().join("state.json");
    let o = wobble(&[
        "run",
        path.to_str().unwrap(),
        "--frames",
        "120",
        "--state-out",
        state.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The rock's top is at y = 0: the body rests on it, neither in it nor fallen off it.
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap();
    let lowest = json["bodies"][0]["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p[1].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(lowest > 0.0 && lowest < 0.05, "the body's lowest point is at {lowest}");
}

#[test]
fn every_architecture_runs_from_the_command_line_with_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let mut states = Vec::new();
    for arch in ["oop", "oop-master", "ecs", "soa"] {
        let path = dir.path().join(format!("{arch}.json"));
        let o = wobble(&[
            "run",
            "viscosity",
            "--frames",
            "60",
            "--arch",
            arch,
            "--state-out",
            path.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{arch}: {}", stderr(&o));
        assert!(
            stdout(&o).contains(&format!("architecture {arch}")),
            "{arch}: {}",
            stdout(&o)
        );
        states.push(std::fs::read(&path).unwrap());
    }
    assert!(states.iter().all(|s| *s == states[0]), "architectures disagree");
    let o = wobble(&["run", "pusher", "--arch", "objects"]);
    assert_eq!(o.status.code(), Some(2));
    assert_mentions(
        &stderr(&o),
        &["unknown architecture `objects`", "oop, oop-master, ecs or soa"],
    );
}

#[test]
fn quick_benchmarks_write_their_measurements_and_plots() {
    for experiment in ["fig5-1", "fig5-3"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().to_str().unwrap();
        // fig5-3 measures every cell twice, interleaved; the CSV says so.
        let rounds = if experiment == "fig5-3" { "2" } else { "1" };
        let o = wobble(&["bench", experiment, "--quick", "--rounds", rounds, "--out", out]);
        assert!(o.status.success(), "{experiment}: {}", stderr(&o));
        let csv = std::fs::read_to_string(dir.path().join("measurements.csv")).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            "experiment,arch,threads,points,k,springs,warmup_frames,frames,rounds,ms_per_frame,ms_fastest_round,ms_slowest_round,fps,topology_ms,forces_ms,collisions_ms,integration_ms"
        );
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        for arch in ["oop", "oop-master", "ecs", "soa"] {
            assert!(
                rows.iter().any(|r| r[1] == arch && r[3] == "4096"),
                "{experiment}: no {arch} row at 4096 points"
            );
        }
        for r in &rows {
            assert_eq!(r[0], experiment);
            let ms: f64 = r[9].parse().unwrap();
            assert!(ms > 0.0 && ms.is_finite(), "{r:?}");
            let (fastest, slowest): (f64, f64) = (r[10].parse().unwrap(), r[11].parse().unwrap());
            assert!(fastest <= ms && ms <= slowest, "{r:?}");
            assert_eq!(r[8], rounds, "{r:?}");
            let springs: usize = r[5].parse().unwrap();
            let (points, k): (usize, usize) = (r[3].parse().unwrap(), r[4].parse().unwrap());
            // Symmetrised K-nearest: between n·K/2 and n·K springs.
            assert!(springs >= points * k / 2 && springs <= points * k, "{r:?}");
        }
        for plot in [
            "fps_vs_springs.svg",
            "fps_vs_springs.png",
            "stage_time.svg",
            "stage_time.png",
        ] {
            let size = std::fs::metadata(dir.path().join(plot)).map(|m| m.len()).unwrap_or(0);
            assert!(size > 1000, "{experiment}: {plot} missing or empty");
        }
        let summary = std::fs::read_to_string(dir.path().join("summary.md")).unwrap();
        assert!(
            summary.contains("| points | K | springs | oop 1t | oop-master 1t | ecs 1t | soa 1t |"),
            "{summary}"
        );
        // One table row per size and K, and the per-stage table at 4,096 points, K = 48.
        assert_eq!(
            summary
                .lines()
                .filter(|l| l.starts_with("| 1000 | ") || l.starts_with("| 4096 | "))
                .count(),
            6
        );
        assert!(summary.contains("at 4096 points, K = 48"), "{summary}");
        // --replot redraws the plots from the CSV alone, without measuring.
        for plot in ["fps_vs_springs.png", "stage_time.svg"] {
            std::fs::remove_file(dir.path().join(plot)).unwrap();
        }
        let o = wobble(&["bench", experiment, "--replot", "--out", out]);
        assert!(o.status.success(), "{experiment} --replot: {}", stderr(&o));
        // Quick: 2 sizes x 3 K x (one thread, and all threads where there are several) rows of soa.
        let thread_counts = if std::thread::available_parallelism().map_or(1, |n| n.get()) > 1 {
            2
        } else {
            1
        };
        let soa_rows = rows.iter().filter(|r| r[1] == "soa").count();
        assert_eq!(soa_rows, 6 * thread_counts);
        assert_eq!(stdout(&o).lines().filter(|l| l.starts_with("soa ")).count(), soa_rows);
        for plot in ["fps_vs_springs.png", "stage_time.svg"] {
            assert!(
                dir.path().join(plot).exists(),
                "{experiment}: --replot did not redraw {plot}"
            );
        }
    }
}

#[test]
fn replot_of_a_missing_or_damaged_csv_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = wobble(&["bench", "fig5-3", "--replot", "--out", out]);
    assert!(!o.status.success());
    assert_mentions(&stderr(&o), &["measurements.csv"]);
    let csv = dir.path().join("measurements.csv");
    std::fs::write(
        &csv,
        "experiment,arch,threads,points,k,springs,warmup_frames,frames,rounds,ms_per_frame,ms_fastest_round,ms_slowest_round,fps,topology_ms,forces_ms,collisions_ms,integration_ms\n\
         fig5-3,soa,1,1000,48,27000,2,5,1,fast,2.0,2.0,500.0,0.0,1.9,0.1,0.0\n",
    )
    .unwrap();
    let o = wobble(&["bench", "fig5-3", "--replot", "--out", out]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_mentions(&stderr(&o), &["measurements.csv:2", "`fast` is not a number"]);
}

#[test]
fn bad_meshes_hulls_heightfields_and_restitutions_are_rejected_naming_the_field() {
    let scene = |shape: &str| {
        format!(
            "Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1))], shaped_colliders: [ShapedCollider(shape: {shape})])"
        )
    };
    // Corners on a line: no normal.
    assert_mentions(
        &rejected(&scene(
            "Mesh(vertices: [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (2.0, 0.0, 0.0)], triangles: [(0, 1, 2)])",
        )),
        &["shaped_colliders[0].shape.triangles[0]", "degenerate"],
    );
    assert_mentions(
        &rejected(&scene("Mesh(vertices: [(0.0, 0.0, 0.0)], triangles: [(0, 1, 2)])")),
        &["shaped_colliders[0].shape.triangles[0]", "vertex 1", "1 vertices"],
    );
    assert_mentions(
        &rejected(&scene("Mesh()")),
        &["shaped_colliders[0].shape.triangles", "no triangles"],
    );
    assert_mentions(
        &rejected(&scene(
            "Mesh(vertices: [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)], triangles: [(0, 2, 1)], sides: Both(thickness: -0.1))",
        )),
        &["shaped_colliders[0].shape.sides.thickness"],
    );
    assert_mentions(
        &rejected(&scene(
            "Heightfield(heights: [0.0, 0.1], columns: 2, spacing: (0.1, 0.1))",
        )),
        &["shaped_colliders[0].shape.heights", "no cells"],
    );
    assert_mentions(
        &rejected(&scene(
            "Heightfield(heights: [0.0, 0.1, 0.2, 0.3], columns: 2, spacing: (0.0, 0.1))",
        )),
        &["shaped_colliders[0].shape.spacing.0"],
    );
    assert_mentions(
        &rejected(
            "Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1))], shaped_colliders: [ShapedCollider(shape: Sphere(radius: 0.1), restitution: 1.5)])",
        ),
        &["shaped_colliders[0].restitution", "between 0 and 1"],
    );
    assert_mentions(
        &rejected(
            "Scene(bodies: [Body(shape: Cloth(counts: (3, 3), spacing: 0.1), pinned: [0], attachment: Spring(stiffness: 10.0, damping: 0.1))])",
        ),
        &["bodies[0].attachment", "attached_to"],
    );
    assert_mentions(
        &rejected(
            "Scene(wind: Wind(velocity: (1.0, 0.0, 0.0), gust: 1.5), bodies: [Body(shape: Cloth(counts: (3, 3), spacing: 0.1))])",
        ),
        &["wind.gust", "between 0 and 1"],
    );
    assert_mentions(
        &rejected(&scene("Hull(points: [])")),
        &["shaped_colliders[0].shape.points", "at least 4 points"],
    );
    assert_mentions(
        &rejected(&scene(
            "Hull(points: [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 1.0), (0.5, 0.0, 0.3)])",
        )),
        &["shaped_colliders[0].shape.points", "flat"],
    );
    assert_mentions(
        &rejected(&scene("Hull(path: \"no_such.obj\")")),
        &["shaped_colliders[0].shape.path", "no_such.obj"],
    );
    assert_mentions(
        &rejected(&scene("Mesh(path: \"no_such.obj\")")),
        &["shaped_colliders[0].shape.path", "no_such.obj", "cannot read OBJ"],
    );
}

#[test]
fn bad_layer_names_are_rejected_naming_the_field() {
    assert_mentions(
        &rejected(
            "Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1))], shaped_colliders: [ShapedCollider(shape: Plane(normal: (0.0, 1.0, 0.0), offset: 0.0), layers: [\"\"])])",
        ),
        &["shaped_colliders[0].layers", "empty"],
    );
    let many: Vec<String> = (0..33).map(|i| format!("\"l{i}\"")).collect();
    assert_mentions(
        &rejected(&format!(
            "Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1), layers: [{}])])",
            many.join(", ")
        )),
        &["bodies[0].layers", "l32", "32 distinct layer names"],
    );
}
