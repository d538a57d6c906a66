//! `wobble view`: the interactive viewer. An orbit camera; pause, single step, reset and slow
//! motion; grabbing a mass point with the mouse; switching scene, topology, stiffness, damping,
//! K, substeps and architecture live from an egui panel; and a statistics panel with each stage's
//! time over the last seconds. Edits carry the running scene over instead of restarting it.

pub mod autopilot;
pub mod camera;
pub mod controls;
pub mod grab;
pub mod panel;
pub mod screenshot;
pub mod session;
pub mod stats;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use bevy::log::LogPlugin;
use bevy::prelude::*;
use bevy::window::{PresentMode, WindowResolution};
use bevy_egui::{EguiPlugin, EguiPrimaryContextPass};
use wobble_engine::architectures::Arch;
use wobble_engine::scene::SceneError;

use self::autopilot::{Autopilot, AutopilotReport, run_autopilot};
use self::camera::{Reframe, orbit_camera, spawn_camera};
use self::controls::{ViewerCommand, apply_commands, keyboard_shortcuts};
use self::grab::{Grab, Pointer, draw_grab, grab_points, read_mouse};
use self::panel::{PanelEdits, draw_panels};
use self::screenshot::{ScreenshotPlan, take_screenshot};
use self::session::ViewerSession;
use self::stats::{RenderRate, measure_render_rate};
use crate::adapter::{NoAdapter, find_adapter};
use crate::plugin::WobblePlugin;
use crate::scenery::{BACKGROUND, ambient_light, spawn_lights};

/// How to open the viewer.
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    /// A scene file or the name of a built-in scene.
    pub scene: String,
    /// The architecture to start in.
    pub arch: Arch,
    /// Window size in logical pixels.
    pub width: u32,
    pub height: u32,
    /// Drive every control on these scenes (the first is opened), check each, and exit.
    pub autopilot: Option<Vec<String>>,
    /// Save a screenshot of the window to this PNG after this many scene frames, and exit.
    pub screenshot: Option<(PathBuf, u64)>,
}

impl Default for ViewerOptions {
    fn default() -> Self {
        Self {
            scene: wobble_engine::scene::DEFAULT_SCENE.into(),
            arch: Arch::default(),
            width: 1280,
            height: 720,
            autopilot: None,
            screenshot: None,
        }
    }
}

/// Why the viewer could not run.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// There is no display to open a window on.
    #[error("no display: {0}")]
    NoDisplay(String),
    /// There is no graphics adapter.
    #[error(transparent)]
    NoAdapter(#[from] NoAdapter),
    /// The scene could not be loaded.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The architecture cannot run inside Bevy.
    #[error(
        "the {0} architecture cannot run inside Bevy (its objects cannot leave their thread); choose soa, ecs or oop-master"
    )]
    Architecture(Arch),
    /// A check of the autopilot failed.
    #[error("autopilot: {0}")]
    Autopilot(String),
    /// The app stopped with an error status.
    #[error("the viewer stopped with status {0}")]
    Exit(u8),
    /// The screenshot asked for was not written.
    #[error("the screenshot {} was not written (see the messages above)", .0.display())]
    Screenshot(PathBuf),
}

/// Whether a window can be opened here: an X display that answers (this build of Bevy has X11
/// but not Wayland; Wayland desktops run X programs through Xwayland, which sets `DISPLAY`).
pub fn display_available() -> Result<(), ViewerError> {
    let Some(display) = std::env::var_os("DISPLAY").filter(|d| !d.is_empty()) else {
        let wayland = std::env::var_os("WAYLAND_DISPLAY").is_some();
        return Err(ViewerError::NoDisplay(if wayland {
            "DISPLAY is not set (Wayland without Xwayland is not supported)".into()
        } else {
            "DISPLAY is not set".into()
        }));
    };
    let display = display.to_string_lossy().into_owned();
    // A local display ":N" listens on /tmp/.X11-unix/XN; remote ones ("host:N") are trusted.
    if let Some(number) = display.strip_prefix(':') {
        let number = number.split('.').next().unwrap_or("");
        let socket = Path::new("/tmp/.X11-unix").join(format!("X{number}"));
        if std::os::unix::net::UnixStream::connect(&socket).is_err() {
            return Err(ViewerError::NoDisplay(format!(
                "DISPLAY is {display} but no X server answers on {}",
                socket.display()
            )));
        }
    }
    Ok(())
}

/// The viewer's systems on top of [`WobblePlugin`] and egui.
pub struct ViewerPlugin;

impl Plugin for ViewerPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<ViewerCommand>()
            .init_resource::<Pointer>()
            .init_resource::<Grab>()
            .init_resource::<Reframe>()
            .init_resource::<RenderRate>()
            .init_resource::<PanelEdits>()
            .insert_resource(BACKGROUND)
            .insert_resource(ambient_light())
            .add_systems(
                Startup,
                (spawn_camera, |mut commands: Commands| spawn_lights(&mut commands)),
            )
            .add_systems(EguiPrimaryContextPass, draw_panels)
            .add_systems(
                Update,
                (
                    run_autopilot.run_if(resource_exists::<Autopilot>),
                    keyboard_shortcuts,
                    apply_commands,
                    read_mouse,
                    grab_points,
                    orbit_camera,
                    draw_grab,
                    measure_render_rate,
                )
                    .chain(),
            );
    }
}

/// Opens the viewer and runs it until its window closes (or the autopilot finishes).
pub fn run_viewer(options: &ViewerOptions) -> Result<(), ViewerError> {
    if options.arch == Arch::Oop {
        return Err(ViewerError::Architecture(options.arch));
    }
    display_available()?;
    find_adapter()?;
    let (session, scene) = ViewerSession::open(&options.scene, options.arch)?;
    let report: Arc<Mutex<AutopilotReport>> = Arc::default();
    let title = format!("Wobble: {}", session.name());
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: Some(Window {
                    title,
                    resolution: WindowResolution::new(options.width, options.height),
                    present_mode: PresentMode::AutoVsync,
                    ..default()
                }),
                ..default()
            })
            .set(LogPlugin {
                filter: "warn,wgpu=error,naga=error,bevy_render=error,bevy_winit=error,winit=error,bevy_egui=error"
                    .into(),
                ..default()
            }),
    )
    .add_plugins((WobblePlugin, EguiPlugin::default(), ViewerPlugin));
    if let Some(scenes) = &options.autopilot {
        let mut scenes = scenes.clone();
        scenes.insert(0, session.name());
        scenes.dedup();
        app.insert_resource(Autopilot::new(scenes, report.clone()));
    }
    if let Some((path, frames)) = &options.screenshot {
        // A stale file must not pass for this run's screenshot.
        let _ = std::fs::remove_file(path);
        app.insert_resource(ScreenshotPlan::new(path.clone(), *frames))
            .add_systems(Update, take_screenshot.run_if(resource_exists::<ScreenshotPlan>));
    }
    app.insert_resource(scene).insert_resource(session);
    let exit = app.run();
    if let Some((path, _)) = &options.screenshot
        && !path.is_file()
    {
        return Err(ViewerError::Screenshot(path.clone()));
    }
    let report = report.lock().unwrap_or_else(|e| e.into_inner()).clone();
    if let Some(failure) = report.failure {
        return Err(ViewerError::Autopilot(failure));
    }
    if options.autopilot.is_some() && !report.finished {
        return Err(ViewerError::Autopilot(
            "the viewer closed before every check had run".into(),
        ));
    }
    match exit {
        AppExit::Success => Ok(()),
        AppExit::Error(code) => Err(ViewerError::Exit(code.get())),
    }
}
