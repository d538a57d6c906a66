//! Drawing a scene offscreen, frame by frame, to RGBA images, a GIF or PNGs. Two renderers draw
//! the same scene from the same camera: the GPU one is the plugin's own Bevy scene on any wgpu
//! adapter (Mesa's lavapipe included); the CPU one (`cpu`) rasterises the same skins, spheres
//! and boxes with a z-buffer and the same lights where there is no adapter at all.

mod cpu;
mod gpu;
mod output;

use std::fmt;

use bevy::prelude::*;
use wobble_engine::diagnostics::SimulationError;
use wobble_engine::model::SceneModel;

use crate::adapter::{AdapterSummary, NoAdapter, find_adapter};
use crate::plugin::{WobbleScene, WobbleSimulation};
use crate::scenery::{bodies_centre, framing};

pub use output::{write_gif, write_pngs};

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

/// Which renderer to draw with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RendererChoice {
    /// The GPU renderer where a graphics adapter exists, else the CPU one.
    #[default]
    Auto,
    /// The GPU renderer (Bevy on wgpu); an error where there is no adapter.
    Gpu,
    /// The CPU renderer, whatever adapters there are.
    Cpu,
}

/// The renderer chosen, and why.
#[derive(Clone, Debug)]
pub enum Renderer {
    /// Bevy on this wgpu adapter.
    Gpu(AdapterSummary),
    /// The CPU rasteriser; the reason it was chosen.
    Cpu(CpuReason),
}

/// Why the CPU renderer draws.
#[derive(Clone, Debug)]
pub enum CpuReason {
    /// It was asked for.
    Asked,
    /// There is no graphics adapter.
    NoAdapter(NoAdapter),
}

impl Renderer {
    /// Picks the renderer for `choice`: asks wgpu for an adapter unless the CPU one was asked for.
    pub fn choose(choice: RendererChoice) -> Result<Self, RenderError> {
        match choice {
            RendererChoice::Cpu => Ok(Renderer::Cpu(CpuReason::Asked)),
            RendererChoice::Gpu => Ok(Renderer::Gpu(find_adapter()?)),
            RendererChoice::Auto => Ok(match find_adapter() {
                Ok(adapter) => Renderer::Gpu(adapter),
                Err(no_adapter) => Renderer::Cpu(CpuReason::NoAdapter(no_adapter)),
            }),
        }
    }
}

/// One line: which renderer draws, and why.
impl fmt::Display for Renderer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Renderer::Gpu(a) => write!(
                f,
                "GPU renderer (Bevy) on {} ({}{})",
                a.name,
                a.backend,
                if a.software { ", a software adapter" } else { "" }
            ),
            Renderer::Cpu(CpuReason::Asked) => write!(f, "CPU renderer, as asked"),
            Renderer::Cpu(CpuReason::NoAdapter(e)) => {
                write!(f, "CPU renderer, because there is no graphics adapter ({})", e.reason)
            }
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
    /// Where the camera stood for each frame.
    pub cameras: Vec<CameraPose>,
    /// Wall-clock seconds of drawing one frame (for the GPU renderer an app update, re-meshing
    /// and read-back included), per written frame.
    pub draw_seconds: Vec<f64>,
    /// Wall-clock seconds of one simulation frame, per written frame after the first.
    pub simulate_seconds: Vec<f64>,
    /// Wall-clock seconds spent re-meshing skins and moving spheres, per written frame (the part
    /// of `draw_seconds` that prepares the geometry).
    pub remesh_seconds: Vec<f64>,
}

/// The median of per-frame times in seconds, in milliseconds; `None` when nothing was measured.
pub fn median_ms(seconds: &[f64]) -> Option<f64> {
    let mut sorted = seconds.to_vec();
    sorted.sort_by(f64::total_cmp);
    (!sorted.is_empty()).then(|| sorted[sorted.len() / 2] * 1e3)
}

/// A camera standing at `eye` looking at `look_at` (up is +y), with Bevy's default perspective:
/// a 45-degree vertical field of view and a near plane 0.1 m away. Both renderers draw through it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    pub eye: Vec3,
    pub look_at: Vec3,
}

impl CameraPose {
    /// Vertical field of view, radians (Bevy's `PerspectiveProjection` default).
    pub const FOV_Y: f32 = std::f32::consts::FRAC_PI_4;
    /// Distance to the near plane, metres (Bevy's default).
    pub const NEAR: f32 = 0.1;

    /// Where the renderers and the viewer start for `model`: the bodies' starting bounds seen
    /// from the front, a little above, far enough to keep them and their path in view.
    pub fn framing(model: &SceneModel) -> Self {
        let (eye, look_at) = framing(model);
        Self { eye, look_at }
    }

    /// The camera's transform in the world.
    pub fn transform(&self) -> Transform {
        Transform::from_translation(self.eye).looking_at(self.look_at, Vec3::Y)
    }

    /// World to clip space for an image `aspect` (width / height) wide: Bevy's infinite
    /// reverse-z perspective, so clip `w` is the distance in front of the camera.
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let projection = Mat4::perspective_infinite_reverse_rh(Self::FOV_Y, aspect, Self::NEAR);
        projection * self.transform().to_matrix().inverse()
    }

    /// Where `point` shows in a `width` x `height` image, in pixels from the top left; `None`
    /// behind the near plane.
    pub fn project(&self, point: Vec3, width: u32, height: u32) -> Option<Vec2> {
        let clip = self.clip_from_world(width as f32 / height as f32) * point.extend(1.0);
        (clip.w >= Self::NEAR).then(|| {
            let ndc = clip.truncate().truncate() / clip.w;
            Vec2::new((ndc.x + 1.0) * 0.5 * width as f32, (1.0 - ndc.y) * 0.5 * height as f32)
        })
    }
}

/// Why rendering failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "the {0} architecture cannot run inside Bevy (its objects cannot leave their thread); choose soa, ecs or oop-master"
    )]
    Architecture(wobble_engine::architectures::Arch),
    #[error(transparent)]
    NoAdapter(#[from] NoAdapter),
    #[error("the simulation diverged: {0}")]
    Simulation(#[from] SimulationError),
    #[error("frame {frame} was not captured after {updates} updates: the renderer produced no image")]
    NoImage { frame: u32, updates: u32 },
    #[error("image size {width}x{height} is out of range: each side must be 16 to 4096 pixels")]
    Size { width: u32, height: u32 },
    #[error("cannot write {path}: {source}")]
    Write {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("cannot encode {path}: {reason}")]
    Encode { path: std::path::PathBuf, reason: String },
}

/// A renderer's drawing side, behind the frame loop every renderer shares.
trait Canvas {
    /// The simulation being drawn.
    fn simulation(&mut self) -> &mut WobbleSimulation;
    /// Draws the simulation's current state from `camera`: the image and the seconds spent
    /// re-meshing.
    fn draw(&mut self, camera: CameraPose, frame: u32) -> Result<(Vec<u8>, f64), RenderError>;
}

/// Renders the scene offscreen with `renderer`; `progress` is called with each frame written.
pub fn render_frames(
    scene: WobbleScene,
    options: &RenderOptions,
    renderer: &Renderer,
    progress: impl FnMut(u32),
) -> Result<Frames, RenderError> {
    let (width, height) = (options.width, options.height);
    if !(16..=4096).contains(&width) || !(16..=4096).contains(&height) {
        return Err(RenderError::Size { width, height });
    }
    let model = scene.model.clone();
    match renderer {
        Renderer::Gpu(_) => record(
            &mut gpu::GpuCanvas::new(scene, width, height)?,
            &model,
            options,
            progress,
        ),
        Renderer::Cpu(_) => record(
            &mut cpu::CpuCanvas::new(scene, width, height)?,
            &model,
            options,
            progress,
        ),
    }
}

/// The frame loop: steps the simulation `options.step` frames between images, keeps the camera
/// on the bodies if asked, and times each part.
fn record(
    canvas: &mut impl Canvas,
    model: &SceneModel,
    options: &RenderOptions,
    mut progress: impl FnMut(u32),
) -> Result<Frames, RenderError> {
    let start = CameraPose::framing(model);
    let start_centre = bodies_centre(model.bodies.iter().flat_map(|b| b.positions.iter().copied()));
    let mut frames = Frames {
        width: options.width,
        height: options.height,
        times: Vec::new(),
        images: Vec::new(),
        cameras: Vec::new(),
        draw_seconds: Vec::new(),
        simulate_seconds: Vec::new(),
        remesh_seconds: Vec::new(),
    };
    let mut camera = start;
    for frame in 0..options.frames {
        let simulation = canvas.simulation();
        if frame > 0 {
            let started = std::time::Instant::now();
            for _ in 0..options.step {
                simulation.step_frame()?;
            }
            frames
                .simulate_seconds
                .push(started.elapsed().as_secs_f64() / f64::from(options.step));
            if options.follow
                && let Some(centre) = start_centre
            {
                let state = simulation.state();
                let positions = state
                    .bodies
                    .iter()
                    .flat_map(|b| b.positions.iter().map(|p| Vec3::from_array(*p)));
                if let Some(now) = bodies_centre(positions) {
                    let shift = now - centre;
                    camera = CameraPose {
                        eye: start.eye + shift,
                        look_at: start.look_at + shift,
                    };
                }
            }
        }
        let time = canvas.simulation().with(|sim| sim.time());
        let drawing = std::time::Instant::now();
        let (image, remesh) = canvas.draw(camera, frame)?;
        frames.draw_seconds.push(drawing.elapsed().as_secs_f64());
        frames.remesh_seconds.push(remesh);
        frames.times.push(time);
        frames.images.push(image);
        frames.cameras.push(camera);
        progress(frame + 1);
    }
    Ok(frames)
}
