//! `wobble view` end to end: the viewer under Xvfb driven through every control on every
//! built-in scene by its autopilot, and the no-display fallback of the README's run command.
//!
//! `.ci/run` installs Xvfb and lavapipe and sets `WOBBLE_VIEW_TESTS=required` and
//! `WOBBLE_RENDER_TESTS=required`, so there nothing is skipped; elsewhere a machine without
//! `xvfb-run` or without a Vulkan driver skips the tests that need them, saying so.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn required(var: &str) -> bool {
    std::env::var(var).is_ok_and(|v| v == "required")
}

fn can_render() -> bool {
    if !required("WOBBLE_RENDER_TESTS") && !wobble_view::adapter::vulkan_driver_installed() {
        eprintln!("skipped: no Vulkan driver (install mesa-vulkan-drivers, or set WOBBLE_RENDER_TESTS=required)");
        return false;
    }
    true
}

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join(program).is_file()))
}

/// Runs `command` to the end, or kills it after `limit`.
fn run_with_limit(mut command: Command, limit: Duration) -> Output {
    let mut child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the command starts");
    let (mut out, mut err) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let out_reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        out.read_to_end(&mut s).ok();
        s
    });
    let err_reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        err.read_to_end(&mut s).ok();
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("waiting works") {
            break status;
        }
        if start.elapsed() > limit {
            child.kill().ok();
            let stdout = String::from_utf8_lossy(&out_reader.join().unwrap()).into_owned();
            panic!("still running after {limit:?}; its output so far:\n{stdout}");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    Output {
        status,
        stdout: out_reader.join().unwrap(),
        stderr: err_reader.join().unwrap(),
    }
}

fn wobble_without_display(args: &[&str], dir: &Path) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_wobble"));
    command
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY");
    run_with_limit(command, Duration::from_secs(600))
}

#[test]
fn bare_wobble_without_a_display_says_so_and_renders_the_default_scene_to_a_gif() {
    if !can_render() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let o = wobble_without_display(&[], dir.path());
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{stdout}\n{stderr}");
    let first = stdout.lines().next().unwrap_or_default();
    assert!(
        first.starts_with("no display (DISPLAY is not set)") && first.contains("results/view/stairs.gif"),
        "{stdout}"
    );
    let gif = std::fs::read(dir.path().join("results/view/stairs.gif")).expect("the GIF was written");
    assert_eq!(&gif[..6], b"GIF89a");
    assert!(gif.len() > 20_000, "a 90-frame GIF of {} bytes", gif.len());
    assert!(stdout.contains("wrote results/view/stairs.gif (90 frames"), "{stdout}");
}

#[test]
fn the_autopilot_needs_a_display_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let o = wobble_without_display(&["view", "--autopilot", "stairs"], dir.path());
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("no display: DISPLAY is not set"), "{stderr}");
    let o = wobble_without_display(&["view", "--autopilot", "no_such_scene"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_dead_display_is_reported_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut command = Command::new(env!("CARGO_BIN_EXE_wobble"));
    command
        .args(["view", "--autopilot", "stairs"])
        .current_dir(dir.path())
        .env("DISPLAY", ":4711");
    let o = run_with_limit(command, Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("no X server answers on /tmp/.X11-unix/X4711"),
        "{stderr}"
    );
}

#[test]
fn the_viewer_refuses_the_oop_architecture() {
    let dir = tempfile::tempdir().unwrap();
    let o = wobble_without_display(&["view", "--arch", "oop"], dir.path());
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot run inside Bevy"));
}

#[test]
fn under_xvfb_the_viewer_runs_every_builtin_scene_and_every_control_works() {
    if !on_path("xvfb-run") {
        assert!(
            !required("WOBBLE_VIEW_TESTS"),
            "WOBBLE_VIEW_TESTS=required but xvfb-run is not installed (apt-get install xvfb xauth)"
        );
        eprintln!("skipped: no xvfb-run (install xvfb and xauth, or set WOBBLE_VIEW_TESTS=required)");
        return;
    }
    if !can_render() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut command = Command::new("xvfb-run");
    command
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .arg(env!("CARGO_BIN_EXE_wobble"))
        .args(["view", "stairs", "--size", "960x540", "--autopilot", "all"])
        .current_dir(dir.path());
    let o = run_with_limit(command, Duration::from_secs(1500));
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "the viewer failed:\n{stdout}\n{stderr}");
    for scene in wobble_engine::scene::BUILTIN_SCENES {
        for check in [
            "loaded",
            "grab: dragged",
            "grab released",
            "camera: turned",
            "pause: held",
            "step: frame",
            "slow motion:",
            "stiffness ->",
            "damping ->",
            "substeps ->",
            "topology -> nearest neighbours (K = 8",
            "topology -> nearest neighbours (K = 5",
            "architecture: ecs, oop-master and soa ran; oop was refused",
            "reset:",
            "display:",
        ] {
            let line = format!("autopilot: {}: {check}", scene.name);
            assert!(stdout.contains(&line), "missing `{line}` in:\n{stdout}\n{stderr}");
        }
    }
}
