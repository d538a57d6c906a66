//! `wobble view --screenshot FILE`: the viewer steps its scene a given number of frames, waits
//! for the panels and the 3D view to settle, saves a screenshot of its window (Bevy's
//! `Screenshot` of the primary window) and closes. What a person would see, reproducibly: the
//! README's picture of the viewer and the test of the window's layout both come from it.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured, save_to_disk};

use crate::plugin::{WobbleControls, WobbleSimulation};

/// Updates to wait after the last frame is stepped before the screenshot: egui lays out its
/// panels, and the 3D view's viewport follows their widths one update later.
const SETTLE_UPDATES: u32 = 5;

/// A screenshot to take, and how far the viewer has got.
#[derive(Resource, Debug)]
pub struct ScreenshotPlan {
    /// Where to write it (PNG).
    pub path: PathBuf,
    /// Scene frames to simulate first.
    pub frames: u64,
    stage: Stage,
}

#[derive(Debug, PartialEq, Eq)]
enum Stage {
    /// Not started: the run controls are not set yet.
    Start,
    /// Waiting for the frames to be stepped, then for the view to settle (updates so far).
    Stepping { settled: u32 },
    /// Asked for; the app closes when it is saved.
    Requested,
}

impl ScreenshotPlan {
    /// A screenshot after `frames` scene frames, written to `path`.
    pub fn new(path: PathBuf, frames: u64) -> Self {
        Self {
            path,
            frames,
            stage: Stage::Start,
        }
    }
}

/// Holds the scene paused while it steps exactly the planned frames, then takes the screenshot
/// and closes the app once it is saved.
pub fn take_screenshot(
    mut commands: Commands,
    mut plan: ResMut<ScreenshotPlan>,
    mut controls: ResMut<WobbleControls>,
    simulation: Option<Res<WobbleSimulation>>,
) {
    let Some(simulation) = simulation else {
        return;
    };
    let frame = simulation.last_report.map_or(0, |r| r.frame);
    match plan.stage {
        Stage::Start => {
            controls.paused = true;
            controls.pending_steps = u32::try_from(plan.frames.saturating_sub(frame)).unwrap_or(u32::MAX);
            plan.stage = Stage::Stepping { settled: 0 };
        }
        Stage::Stepping { settled } if frame >= plan.frames && controls.pending_steps == 0 => {
            if settled < SETTLE_UPDATES {
                plan.stage = Stage::Stepping { settled: settled + 1 };
                return;
            }
            let mut save = save_to_disk(plan.path.clone());
            commands.spawn(Screenshot::primary_window()).observe(
                move |captured: On<ScreenshotCaptured>, mut exit: MessageWriter<AppExit>| {
                    save(captured);
                    exit.write(AppExit::Success);
                },
            );
            plan.stage = Stage::Requested;
        }
        Stage::Stepping { .. } | Stage::Requested => {}
    }
}
