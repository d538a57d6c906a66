//! `wobble view`: the interactive viewer, or, where there is no display or no graphics adapter,
//! the same scene rendered to a GIF (on the CPU where there is no adapter).

use std::path::PathBuf;

use clap::Args;
use wobble_engine::architectures::Arch;
use wobble_engine::scene::{BUILTIN_SCENES, DEFAULT_SCENE, SceneOrigin};
use wobble_view::{RendererChoice, ViewerError, ViewerOptions, run_viewer};

use crate::CliError;
use crate::args::parse_size;
use crate::offscreen::{self, Offscreen};

/// Arguments of `wobble view`.
#[derive(Args, Debug, Clone)]
pub struct ViewArgs {
    /// A scene file (.ron) or the name of a built-in scene.
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    /// Architecture to start in (switchable in the panel; oop cannot run inside Bevy).
    #[arg(long, default_value_t = Arch::default(), value_parser = crate::args::parse_arch)]
    pub arch: Arch,
    /// Window size, WIDTHxHEIGHT logical pixels.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// A self-test: drive every control (grab, camera, pause, step, slow motion, stiffness,
    /// damping, substeps, topology and K, architecture, reset) on these scenes, comma-separated
    /// or `all`, check that each works, print what was checked and exit.
    #[arg(long, value_name = "SCENES")]
    pub autopilot: Option<String>,
    /// Where the no-display fallback writes its GIF.
    #[arg(long, default_value = "results/view")]
    pub fallback_dir: PathBuf,
    /// Save a screenshot of the window to this PNG after `--screenshot-frame` scene frames, and
    /// close (needs a display and a graphics adapter).
    #[arg(long, value_name = "FILE.png")]
    pub screenshot: Option<PathBuf>,
    /// Scene frames simulated before the screenshot (the scene is held still otherwise).
    #[arg(long, default_value_t = 0, requires = "screenshot")]
    pub screenshot_frame: u64,
}

impl Default for ViewArgs {
    fn default() -> Self {
        Self {
            scene: DEFAULT_SCENE.into(),
            arch: Arch::default(),
            size: (1280, 720),
            autopilot: None,
            fallback_dir: PathBuf::from("results/view"),
            screenshot: None,
            screenshot_frame: 0,
        }
    }
}

/// Opens the viewer; without a display or a graphics adapter, renders the scene to a GIF instead
/// and says where.
pub fn run(args: &ViewArgs) -> Result<(), CliError> {
    let autopilot: Option<Vec<String>> = args.autopilot.as_deref().map(|list| {
        if list == "all" {
            BUILTIN_SCENES.iter().map(|b| b.name.to_string()).collect()
        } else {
            list.split(',')
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
                .collect()
        }
    });
    if let Some(scenes) = &autopilot {
        for scene in scenes {
            SceneOrigin::resolve(scene)?;
        }
    }
    let options = ViewerOptions {
        scene: args.scene.clone(),
        arch: args.arch,
        width: args.size.0,
        height: args.size.1,
        autopilot: autopilot.clone(),
        screenshot: args.screenshot.clone().map(|path| (path, args.screenshot_frame)),
    };
    let fallback = |why: String| -> Result<(), CliError> {
        let name = SceneOrigin::resolve(&args.scene)?
            .path()
            .file_stem()
            .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
        let out = args.fallback_dir.join(format!("{name}.gif"));
        std::fs::create_dir_all(&args.fallback_dir).map_err(|source| CliError::Output {
            path: args.fallback_dir.clone(),
            source,
        })?;
        println!(
            "{why}, so no window: rendering {} to {} instead",
            args.scene,
            out.display()
        );
        offscreen::render(&Offscreen {
            scene: &args.scene,
            frames: 90,
            step: 2,
            size: (640, 360),
            out: &out,
            follow: true,
            arch: args.arch,
            renderer: RendererChoice::Auto,
        })
    };
    // The autopilot and the screenshot test the window itself: without one they fail.
    let interactive = autopilot.is_none() && args.screenshot.is_none();
    match run_viewer(&options) {
        Err(ViewerError::NoDisplay(why)) if interactive => fallback(format!("no display ({why})")),
        Err(ViewerError::NoAdapter(e)) if interactive => {
            fallback(format!("no graphics adapter for a window ({})", e.reason))
        }
        Err(e) => Err(CliError::View(e)),
        Ok(()) => Ok(()),
    }
}
