//! The GPU renderer: the plugin's own Bevy scene (skins, spheres, boxes, lights) drawn offscreen
//! into an image on the wgpu adapter, and read back after each frame.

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

use super::{CameraPose, Canvas, RenderError};
use crate::plugin::{SyncCost, WobbleControls, WobblePlugin, WobbleScene, WobbleSimulation};
use crate::scenery::{BACKGROUND, ambient_light, spawn_lights};

/// Updates to wait for one screenshot before giving up.
const MAX_UPDATES_PER_FRAME: u32 = 240;
/// Updates before the first capture, so meshes and pipelines are ready.
const WARM_UP_UPDATES: u32 = 4;

/// A headless Bevy app drawing into an image.
pub(super) struct GpuCanvas {
    app: App,
    camera: Entity,
    target: Handle<Image>,
    captured: Arc<Mutex<Option<Vec<u8>>>>,
}

impl GpuCanvas {
    /// Starts the app on the adapter and builds the scene in it.
    pub(super) fn new(scene: WobbleScene, width: u32, height: u32) -> Result<Self, RenderError> {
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
        let camera = app
            .world_mut()
            .spawn((Camera3d::default(), RenderTarget::Image(target.clone().into())))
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
        Ok(Self {
            app,
            camera,
            target,
            captured: Arc::default(),
        })
    }
}

impl Canvas for GpuCanvas {
    fn simulation(&mut self) -> &mut WobbleSimulation {
        self.app.world_mut().resource_mut::<WobbleSimulation>().into_inner()
    }

    fn draw(&mut self, camera: CameraPose, frame: u32) -> Result<(Vec<u8>, f64), RenderError> {
        if let Some(mut transform) = self.app.world_mut().entity_mut(self.camera).get_mut::<Transform>() {
            *transform = camera.transform();
        }
        let sink = self.captured.clone();
        self.app
            .world_mut()
            .spawn(Screenshot::image(self.target.clone()))
            .observe(move |ev: On<ScreenshotCaptured>| {
                *sink.lock().unwrap_or_else(|e| e.into_inner()) = ev.image.data.clone();
            });
        for _ in 0..MAX_UPDATES_PER_FRAME {
            self.app.update();
            if let Some(image) = self.captured.lock().unwrap_or_else(|e| e.into_inner()).take() {
                let remesh = self.app.world().resource::<SyncCost>().last.as_secs_f64();
                return Ok((image, remesh));
            }
        }
        Err(RenderError::NoImage {
            frame,
            updates: MAX_UPDATES_PER_FRAME,
        })
    }
}
