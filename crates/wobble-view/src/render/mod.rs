//! Headless rendering: the scene drawn offscreen by the same plugin, on any wgpu adapter (a
//! software Vulkan driver such as Mesa's lavapipe included), to RGBA frames, a GIF or PNGs.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use bevy::app::PluginsState;
use bevy::camera::RenderTarget;
use bevy::log::LogPlugin;
use bevy::prelude::*;
use bevy::render::RenderPlugin;
use bevy::render::pipelined_rendering::PipelinedRenderingPlugin;
use bevy::render::render_resource::{TextureFormat, TextureUsages};
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::ExitCondition;
use bevy::winit::WinitPlugin;
use wobble_engine::diagnostics::SimulationError;

use crate::plugin::{WobbleControls, WobblePlugin, WobbleScene, WobbleSimulation};
use crate::scenery::{BACKGROUND, ambient_light, bodies_centre, framing, spawn_lights};

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Frames to write (the first shows the scene before any step).
    pub frames: u32,
    /// Simulation frames between two written frames.
    pub step: u32,
    /// Image size in pixels.
    pub width: u32,
    pub height: u32,
    /// Keep the camera on the bodies as they move (the same offset from their centre as at the
    /// start) instead of standing still.
    pub follow: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            frames: 60,
            step: 2,
            width: 640,
            height: 360,
            follow: true,
        }
    }
}

/// Rendered frames, RGBA with 8 bits per channel (sRGB), row by row from the top.
#[derive(Clone, Debug)]
pub struct Frames {
    pub width: u32,
    pub height: u32,
    /// Simulated time of each frame, seconds.
    pub times: Vec<f64>,
    pub images: Vec<Vec<u8>>,
    /// Wall-clock seconds of one app update (re-meshing, drawing, and for a captured frame its
    /// read-back), per written frame: the cost of drawing the scene once.
    pub draw_seconds: Vec<f64>,
    /// Wall-clock seconds of one simulation frame, per written frame after the first.
    pub simulate_seconds: Vec<f64>,
    /// Wall-clock seconds the plugin spent re-meshing skins and moving spheres, per written frame
    /// (the CPU side of drawing, part of `draw_seconds`).
    pub remesh_seconds: Vec<f64>,
}

/// The median of per-frame times in seconds, in milliseconds; `None` when nothing was measured.
pub fn median_ms(seconds: &[f64]) -> Option<f64> {
    let mut sorted = seconds.to_vec();
    sorted.sort_by(f64::total_cmp);
    (!sorted.is_empty()).then(|| sorted[sorted.len() / 2] * 1e3)
}

/// Why rendering failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "the {0} architecture cannot run inside Bevy (its objects cannot leave their thread); choose soa, ecs or oop-master"
    )]
    Architecture(wobble_engine::architectures::Arch),
    #[error(transparent)]
    NoAdapter(#[from] crate::adapter::NoAdapter),
    #[error("the simulation diverged: {0}")]
    Simulation(#[from] SimulationError),
    #[error("frame {frame} was not captured after {updates} updates: the renderer produced no image")]
    NoImage { frame: u32, updates: u32 },
    #[error("image size {width}x{height} is out of range: each side must be 16 to 4096 pixels")]
    Size { width: u32, height: u32 },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("cannot encode {path}: {reason}")]
    Encode { path: PathBuf, reason: String },
}

/// Updates to wait for one screenshot before giving up.
const MAX_UPDATES_PER_FRAME: u32 = 240;
/// Updates before the first capture, so meshes and pipelines are ready.
const WARM_UP_UPDATES: u32 = 4;

/// Renders the scene offscreen; `progress` is called with each frame written.
pub fn render_frames(
    scene: WobbleScene,
    options: &RenderOptions,
    mut progress: impl FnMut(u32),
) -> Result<Frames, RenderError> {
    let (width, height) = (options.width, options.height);
    if !(16..=4096).contains(&width) || !(16..=4096).contains(&height) {
        return Err(RenderError::Size { width, height });
    }
    crate::adapter::find_adapter()?;
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: None,
                exit_condition: ExitCondition::DontExit,
                ..default()
            })
            .set(RenderPlugin {
                synchronous_pipeline_compilation: true,
                ..default()
            })
            .set(LogPlugin {
                filter: "warn,wgpu=error,naga=error,bevy_render=error".into(),
                ..default()
            })
            .disable::<WinitPlugin>()
            // One frame in, one frame out: the capture belongs to the state just stepped.
            .disable::<PipelinedRenderingPlugin>(),
    )
    .add_plugins(WobblePlugin)
    // Headless frames are stepped explicitly, not by the wall clock.
    .insert_resource(WobbleControls {
        paused: true,
        pending_steps: 0,
    })
    .insert_resource(BACKGROUND)
    .insert_resource(ambient_light());
    while app.plugins_state() == PluginsState::Adding {
        bevy::tasks::tick_global_task_pools_on_main_thread();
    }
    app.finish();
    app.cleanup();

    let target = {
        let mut image = Image::new_target_texture(width, height, TextureFormat::Rgba8UnormSrgb, None);
        image.texture_descriptor.usage |= TextureUsages::COPY_SRC;
        app.world_mut().resource_mut::<Assets<Image>>().add(image)
    };
    let (eye, look_at) = framing(&scene.model);
    let start_centre = bodies_centre(scene.model.bodies.iter().flat_map(|b| b.positions.iter().copied()));
    let camera = app
        .world_mut()
        .spawn((
            Camera3d::default(),
            RenderTarget::Image(target.clone().into()),
            Transform::from_translation(eye).looking_at(look_at, Vec3::Y),
        ))
        .id();
    spawn_lights(&mut app.world_mut().commands());
    app.world_mut().flush();
    let arch = scene.arch;
    app.insert_resource(scene);
    for _ in 0..WARM_UP_UPDATES {
        app.update();
    }
    // The plugin builds the simulation when the scene arrives, unless the architecture cannot run here.
    if !app.world().contains_resource::<WobbleSimulation>() {
        return Err(RenderError::Architecture(arch));
    }

    let captured: Arc<Mutex<Option<Vec<u8>>>> = Arc::default();
    let mut frames = Frames {
        width,
        height,
        times: Vec::new(),
        images: Vec::new(),
        draw_seconds: Vec::new(),
        simulate_seconds: Vec::new(),
        remesh_seconds: Vec::new(),
    };
    for frame in 0..options.frames {
        if frame > 0 {
            let mut simulation = app.world_mut().resource_mut::<WobbleSimulation>();
            let started = std::time::Instant::now();
            for _ in 0..options.step {
                simulation.step_frame()?;
            }
            frames
                .simulate_seconds
                .push(started.elapsed().as_secs_f64() / f64::from(options.step));
            if options.follow
                && let Some(start) = start_centre
            {
                let state = simulation.with(|sim| sim.state());
                let positions = state
                    .bodies
                    .iter()
                    .flat_map(|b| b.positions.iter().map(|p| Vec3::from_array(*p)));
                if let Some(now) = bodies_centre(positions) {
                    let shift = now - start;
                    let mut camera = app.world_mut().entity_mut(camera);
                    if let Some(mut transform) = camera.get_mut::<Transform>() {
                        *transform = Transform::from_translation(eye + shift).looking_at(look_at + shift, Vec3::Y);
                    }
                }
            }
        }
        let sink = captured.clone();
        app.world_mut()
            .spawn(Screenshot::image(target.clone()))
            .observe(move |ev: On<ScreenshotCaptured>| {
                *sink.lock().unwrap_or_else(|e| e.into_inner()) = ev.image.data.clone();
            });
        let mut updates = 0;
        let drawing = std::time::Instant::now();
        let image = loop {
            app.update();
            updates += 1;
            if let Some(image) = captured.lock().unwrap_or_else(|e| e.into_inner()).take() {
                break image;
            }
            if updates >= MAX_UPDATES_PER_FRAME {
                return Err(RenderError::NoImage { frame, updates });
            }
        };
        frames
            .draw_seconds
            .push(drawing.elapsed().as_secs_f64() / f64::from(updates));
        frames
            .remesh_seconds
            .push(app.world().resource::<crate::plugin::SyncCost>().last.as_secs_f64());
        let time = app.world().resource::<WobbleSimulation>().with(|sim| sim.time());
        frames.times.push(time);
        frames.images.push(image);
        progress(frame + 1);
    }
    Ok(frames)
}

/// Writes the frames as an animated GIF, `delay_cs` hundredths of a second apart, looping.
pub fn write_gif(frames: &Frames, path: &Path, delay_cs: u16) -> Result<(), RenderError> {
    let (file, encode) = (create(path)?, encode_error(path));
    let (w, h) = (frames.width as u16, frames.height as u16);
    let mut encoder = gif::Encoder::new(file, w, h, &[]).map_err(|e| encode(e.to_string()))?;
    encoder
        .set_repeat(gif::Repeat::Infinite)
        .map_err(|e| encode(e.to_string()))?;
    for image in &frames.images {
        let mut rgba = image.clone();
        let mut frame = gif::Frame::from_rgba_speed(w, h, &mut rgba, 10);
        frame.delay = delay_cs;
        encoder.write_frame(&frame).map_err(|e| encode(e.to_string()))?;
    }
    Ok(())
}

/// Writes the frames as `frame-00000.png`, ... into `dir` (created if missing); returns the files.
pub fn write_pngs(frames: &Frames, dir: &Path) -> Result<Vec<PathBuf>, RenderError> {
    fs::create_dir_all(dir).map_err(|source| RenderError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    for (i, image) in frames.images.iter().enumerate() {
        let path = dir.join(format!("frame-{i:05}.png"));
        write_png(&path, frames.width, frames.height, image)?;
        written.push(path);
    }
    Ok(written)
}

fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<(), RenderError> {
    let (file, encode) = (create(path)?, encode_error(path));
    let mut encoder = png::Encoder::new(file, width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| encode(e.to_string()))?;
    writer.write_image_data(rgba).map_err(|e| encode(e.to_string()))?;
    writer.finish().map_err(|e| encode(e.to_string()))
}

/// Creates an output file, buffered.
fn create(path: &Path) -> Result<std::io::BufWriter<fs::File>, RenderError> {
    fs::File::create(path)
        .map(std::io::BufWriter::new)
        .map_err(|source| RenderError::Write {
            path: path.to_path_buf(),
            source,
        })
}

/// The error for an encoder failing on `path`.
fn encode_error(path: &Path) -> impl Fn(String) -> RenderError + '_ {
    move |reason| RenderError::Encode {
        path: path.to_path_buf(),
        reason,
    }
}
