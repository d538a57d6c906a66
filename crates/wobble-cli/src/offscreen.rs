//! A scene drawn offscreen, frame by frame, into a GIF or a folder of PNGs: what `wobble render`
//! does, and what `wobble view` does where it cannot open a window.

use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};
use wobble_engine::architectures::Arch;
use wobble_engine::scene::{SceneOrigin, load_scene};
use wobble_view::{
    RenderOptions, Renderer, RendererChoice, WobbleScene, median_ms, render_frames, write_gif, write_pngs,
};

use crate::CliError;

/// What to render, and where.
pub struct Offscreen<'a> {
    /// A scene file (.ron) or the name of a built-in scene.
    pub scene: &'a str,
    /// Frames to write; the first shows the scene before it moves.
    pub frames: u32,
    /// Simulation frames between two written frames.
    pub step: u32,
    /// Image size, width and height in pixels.
    pub size: (u32, u32),
    /// FILE.gif for an animated GIF, anything else is a folder of PNGs.
    pub out: &'a Path,
    /// The camera follows the bodies (else it stays still).
    pub follow: bool,
    /// Architecture that simulates the scene.
    pub arch: Arch,
    /// Which renderer draws.
    pub renderer: RendererChoice,
}

/// Renders the scene, writes the GIF or PNGs and says what it wrote.
pub fn render(job: &Offscreen) -> Result<(), CliError> {
    let loaded = load_scene(&SceneOrigin::resolve(job.scene)?)?;
    let scene = WobbleScene {
        model: loaded.model,
        arch: job.arch,
    };
    let frame_time = scene.model.frame_time;
    let options = RenderOptions {
        frames: job.frames,
        step: job.step,
        width: job.size.0,
        height: job.size.1,
        follow: job.follow,
    };
    let renderer = Renderer::choose(job.renderer)?;
    println!("drawing with the {renderer}");
    let bar = ProgressBar::new(u64::from(job.frames));
    bar.set_style(
        ProgressStyle::with_template("rendering [{bar:30}] {pos}/{len} frames, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let frames = render_frames(scene, &options, &renderer, |n| bar.set_position(u64::from(n)))?;
    bar.finish_and_clear();
    if let Some(draw) = median_ms(&frames.draw_seconds) {
        let simulate = median_ms(&frames.simulate_seconds)
            .map_or_else(|| "not measured (one frame)".into(), |s| format!("{s:.2} ms"));
        let remesh = median_ms(&frames.remesh_seconds).unwrap_or(0.0);
        println!(
            "median per frame: drawing {draw:.2} ms ({remesh:.2} ms of it preparing the skins and boxes), \
             simulating {simulate}"
        );
    }
    let gif = job.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("gif"));
    if gif {
        // Play at the simulated speed (GIF delays are whole hundredths of a second).
        let delay = (f64::from(frame_time) * f64::from(job.step) * 100.0)
            .round()
            .clamp(2.0, 1000.0) as u16;
        write_gif(&frames, job.out, delay)?;
        println!(
            "wrote {} ({} frames, {}x{}, {:.2} s simulated)",
            job.out.display(),
            frames.images.len(),
            frames.width,
            frames.height,
            frames.times.last().copied().unwrap_or(0.0)
        );
    } else {
        let files = write_pngs(&frames, job.out)?;
        println!(
            "wrote {} PNG frames ({}x{}) into {}",
            files.len(),
            frames.width,
            frames.height,
            job.out.display()
        );
    }
    Ok(())
}
