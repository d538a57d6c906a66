//! `wobble hash` at one and two threads, in the packed and the entity-per-point architectures,
//! gives the committed hash of every built-in scene (`wobble-engine/tests/state_hashes.txt`,
//! which the engine's test checks in every architecture in one process).

use std::process::Command;

/// The committed `NAME FRAMES HASH` lines, comments left out.
fn committed() -> Vec<String> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../wobble-engine/tests/state_hashes.txt");
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(str::to_string)
        .collect()
}

#[test]
fn every_thread_count_gives_the_committed_state_hashes() {
    let want = committed();
    assert!(want.len() >= 9, "the committed file lists every built-in scene");
    for arch in ["soa", "ecs"] {
        for threads in ["1", "2"] {
            let o = Command::new(env!("CARGO_BIN_EXE_wobble"))
                .args(["hash", "--arch", arch, "--threads", threads])
                .output()
                .expect("the wobble binary runs");
            let stdout = String::from_utf8_lossy(&o.stdout);
            assert!(
                o.status.success(),
                "{arch} {threads}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let got: Vec<&str> = stdout.lines().collect();
            assert_eq!(
                got, want,
                "{arch} at {threads} thread(s) ends in other states than the committed ones"
            );
        }
    }
}

#[test]
fn a_scene_file_is_hashed_under_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("drop.ron");
    std::fs::write(
        &path,
        "Scene(bodies: [Body(shape: Lattice(counts: (3, 3, 3), spacing: 0.05))])",
    )
    .unwrap();
    let run = |frames: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_wobble"))
            .args(["hash", path.to_str().unwrap(), "--frames", frames])
            .output()
            .expect("the wobble binary runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let (ten, twenty) = (run("10"), run("20"));
    assert!(ten.starts_with(&format!("{} 10 ", path.display())), "{ten}");
    let hash = |line: &str| line.split_whitespace().last().unwrap_or("").to_string();
    assert_eq!(hash(&ten).len(), 16, "{ten}");
    assert_ne!(hash(&ten), hash(&twenty), "the state moves between frames 10 and 20");
    assert_eq!(run("10"), ten, "the same run gives the same hash");
}
