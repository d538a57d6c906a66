//! `wobble view` end to end: the viewer under Xvfb driven through every control on every
//! built-in scene by its autopilot, a screenshot of its window checked for what a person would
//! see, and the fallbacks of the README's run command without a display or a graphics adapter.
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

/// `wobble ARGS` in `dir`, each variable of `env` set (or, where `None`, removed), to the end or
/// for at most `limit`.
fn wobble_with(args: &[&str], dir: &Path, env: &[(&str, Option<&str>)], limit: Duration) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_wobble"));
    command.args(args).current_dir(dir);
    for &(name, value) in env {
        match value {
            Some(value) => command.env(name, value),
            None => command.env_remove(name),
        };
    }
    run_with_limit(command, limit)
}

/// What removes the display.
const NO_DISPLAY: [(&str, Option<&str>); 2] = [("DISPLAY", None), ("WAYLAND_DISPLAY", None)];

fn wobble_without_display(args: &[&str], dir: &Path) -> Output {
    wobble_with(args, dir, &NO_DISPLAY, Duration::from_secs(600))
}

#[test]
fn bare_wobble_without_a_display_says_so_and_renders_the_default_scene_to_a_gif() {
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
fn without_a_display_or_an_adapter_the_cpu_renderer_draws_the_gif() {
    let dir = tempfile::tempdir().unwrap();
    let hidden = [NO_DISPLAY[0], NO_DISPLAY[1], ("WOBBLE_HIDE_ADAPTERS", Some("1"))];
    let o = wobble_with(&[], dir.path(), &hidden, Duration::from_secs(600));
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{stdout}\n{stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert!(lines[0].starts_with("no display (DISPLAY is not set)"), "{stdout}");
    assert_eq!(
        lines[1],
        "drawing with the CPU renderer, because there is no graphics adapter (WOBBLE_HIDE_ADAPTERS hides them)",
        "{stdout}"
    );
    let gif = std::fs::read(dir.path().join("results/view/stairs.gif")).expect("the GIF was written");
    assert_eq!(&gif[..6], b"GIF89a");
    assert!(
        stdout.contains("wrote results/view/stairs.gif (90 frames, 640x360"),
        "{stdout}"
    );
}

#[test]
fn the_cpu_renderer_draws_where_the_vulkan_loader_finds_no_driver() {
    // The Vulkan loader looks for drivers only in these files, which do not exist: wgpu then
    // finds no adapter at all, as on a machine without a driver.
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-driver.json");
    let missing = missing.to_str();
    let o = wobble_with(
        &["render", "stairs", "--frames", "2", "--out", "x.gif"],
        dir.path(),
        &[
            ("VK_ICD_FILENAMES", missing),
            ("VK_DRIVER_FILES", missing),
            ("WOBBLE_HIDE_ADAPTERS", None),
        ],
        Duration::from_secs(120),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.starts_with(
            "drawing with the CPU renderer, because there is no graphics adapter (No suitable graphics adapter found"
        ),
        "{stdout}"
    );
    assert!(dir.path().join("x.gif").is_file());
}

#[test]
fn render_with_the_gpu_renderer_and_no_adapter_says_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let hidden = [("WOBBLE_HIDE_ADAPTERS", Some("1"))];
    let limit = Duration::from_secs(120);
    let render = ["render", "stairs", "--frames", "2", "--out", "x.gif"];
    let o = wobble_with(
        &[&render[..], &["--renderer", "gpu"]].concat(),
        dir.path(),
        &hidden,
        limit,
    );
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("no graphics adapter found (WOBBLE_HIDE_ADAPTERS hides them); install a Vulkan driver"),
        "{stderr}"
    );
    assert!(!dir.path().join("x.gif").exists());
    // Auto, the default, draws on the CPU instead.
    let o = wobble_with(&render, dir.path(), &hidden, limit);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("drawing with the CPU renderer, because"));
    assert!(dir.path().join("x.gif").is_file());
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
    let o = wobble_with(
        &["view", "--autopilot", "stairs"],
        dir.path(),
        &[("DISPLAY", Some(":4711"))],
        Duration::from_secs(60),
    );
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
    if !can_use_xvfb() || !can_render() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let o = wobble_on_xvfb(
        &["view", "stairs", "--size", "960x540", "--autopilot", "all"],
        dir.path(),
        &[],
        Duration::from_secs(1500),
    );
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

/// Whether the viewer's tests under Xvfb can run here (they must where `WOBBLE_VIEW_TESTS` says).
fn can_use_xvfb() -> bool {
    if !on_path("xvfb-run") {
        assert!(
            !required("WOBBLE_VIEW_TESTS"),
            "WOBBLE_VIEW_TESTS=required but xvfb-run is not installed (apt-get install xvfb xauth)"
        );
        eprintln!("skipped: no xvfb-run (install xvfb and xauth, or set WOBBLE_VIEW_TESTS=required)");
        return false;
    }
    true
}

/// `wobble ARGS` on a fresh 1280x720 X screen of Xvfb, in `dir`, with `env` set.
fn wobble_on_xvfb(args: &[&str], dir: &Path, env: &[(&str, &str)], limit: Duration) -> Output {
    let mut command = Command::new("xvfb-run");
    command
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .arg(env!("CARGO_BIN_EXE_wobble"))
        .args(args)
        .current_dir(dir);
    for (k, v) in env {
        command.env(k, v);
    }
    run_with_limit(command, limit)
}

#[test]
fn with_a_display_but_no_adapter_the_viewer_says_so_and_draws_the_gif_on_the_cpu() {
    if !can_use_xvfb() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let o = wobble_on_xvfb(
        &["view", "cloth"],
        dir.path(),
        &[("WOBBLE_HIDE_ADAPTERS", "1")],
        Duration::from_secs(600),
    );
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{stdout}\n{stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines[0],
        "no graphics adapter for a window (WOBBLE_HIDE_ADAPTERS hides them), so no window: rendering cloth to \
         results/view/cloth.gif instead",
        "{stdout}"
    );
    assert!(
        lines[1].starts_with("drawing with the CPU renderer, because"),
        "{stdout}"
    );
    assert!(dir.path().join("results/view/cloth.gif").is_file());
}

/// An RGB screenshot.
struct Screenshot {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Screenshot {
    fn read(path: &Path) -> Self {
        let decoder = png::Decoder::new(std::io::BufReader::new(
            std::fs::File::open(path).expect("the screenshot exists"),
        ));
        let mut reader = decoder.read_info().expect("a PNG");
        let mut buffer = vec![0; reader.output_buffer_size().expect("a size")];
        let info = reader.next_frame(&mut buffer).expect("one frame");
        let channels = info.color_type.samples();
        assert!(channels >= 3, "{:?}", info.color_type);
        let rgb = buffer[..info.buffer_size()]
            .chunks_exact(channels)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        Self {
            width: info.width as usize,
            height: info.height as usize,
            rgb,
        }
    }

    fn at(&self, x: usize, y: usize) -> [i32; 3] {
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]].map(i32::from)
    }

    /// The share of a column's pixels that are egui's dark panel grey (the dark theme's panels
    /// are near-black, neutral; the scene's background is near-white).
    fn panel_share(&self, x: usize) -> f64 {
        let dark = (0..self.height)
            .filter(|&y| {
                let [r, g, b] = self.at(x, y);
                r.max(g).max(b) < 70 && (r - g).abs() < 8 && (g - b).abs() < 8
            })
            .count();
        dark as f64 / self.height as f64
    }
}

#[test]
fn under_xvfb_the_window_shows_the_panels_at_its_edges_and_the_scene_between_them() {
    if !can_use_xvfb() || !can_render() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    const FRAMES: u64 = 30;
    let frames = FRAMES.to_string();
    let o = wobble_on_xvfb(
        &[
            "view",
            "stairs",
            "--screenshot",
            "shot.png",
            "--screenshot-frame",
            &frames,
        ],
        dir.path(),
        &[],
        Duration::from_secs(600),
    );
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "the viewer failed:\n{stdout}\n{stderr}");
    let shot = Screenshot::read(&dir.path().join("shot.png"));
    assert_eq!((shot.width, shot.height), (1280, 720), "the default window size");
    // The control panel from the left edge, the statistics panel to the right edge.
    let panel = |x: usize| shot.panel_share(x) > 0.6;
    assert!((0..4).all(panel), "the control panel does not start at the left edge");
    assert!(
        (shot.width - 4..shot.width).all(panel),
        "the statistics panel does not end at the right edge"
    );
    let left = (0..shot.width).find(|&x| !panel(x)).unwrap_or(shot.width);
    let right = (0..shot.width).rev().find(|&x| !panel(x)).map_or(0, |x| x + 1);
    assert!(
        right > left && right - left >= shot.width / 2,
        "the scene shows in only {left}..{right} of {} columns",
        shot.width
    );
    // Between the panels the scene: hardly any panel grey.
    let between = (left..right).map(|x| shot.panel_share(x)).sum::<f64>() / (right - left) as f64;
    assert!(
        between < 0.1,
        "{:.0}% of the view between the panels is panel grey",
        between * 100.0
    );
    // The body shows where its points project through the viewer's camera, in the viewport
    // between the panels, after the frames it stepped.
    let model = wobble_view::WobbleScene::builtin("stairs").unwrap().model;
    let mut sim = wobble_engine::architectures::Arch::default().build(&model, Default::default());
    for _ in 0..FRAMES {
        sim.step_frame().unwrap();
    }
    let camera = wobble_view::CameraPose::framing(&model);
    let (view_width, view_height) = ((right - left) as u32, shot.height as u32);
    let points = &sim.state().bodies[0].positions;
    let mut on_body = 0;
    for p in points {
        let at = camera
            .project(
                wobble_view::bevy::prelude::Vec3::from_array(*p),
                view_width,
                view_height,
            )
            .expect("in front of the camera");
        let (x, y) = (left as i64 + at.x as i64, at.y as i64);
        let near = (-2..=2).flat_map(|dy| (-2..=2).map(move |dx| (x + dx, y + dy)));
        if near
            .filter(|&(x, y)| (left as i64..right as i64).contains(&x) && (0..shot.height as i64).contains(&y))
            .any(|(x, y)| {
                let [r, g, b] = shot.at(x as usize, y as usize);
                r > g + 40 && r > b + 40
            })
        {
            on_body += 1;
        }
    }
    assert!(
        on_body * 100 >= points.len() * 90,
        "only {on_body} of {} of the body's points project onto its colour",
        points.len()
    );
}
