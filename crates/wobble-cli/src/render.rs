//! `wobble render`: a scene drawn offscreen, frame by frame, into a GIF or a folder of PNGs.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use wobble_engine::architectures::Arch;
use wobble_engine::scene::{SceneOrigin, load_scene};
use wobble_view::{
    RenderOptions, Renderer, RendererChoice, WobbleScene, median_ms, render_frames, write_gif, write_pngs,
};

use crate::CliError;

/// Arguments of `wobble render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A scene file (.ron) or the name of a built-in scene.
    pub scene: String,
    /// Frames to write; the first shows the scene before it moves.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub frames: u32,
    /// Simulation frames between two written frames.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=1_000))]
    pub step: u32,
    /// Image size, WIDTHxHEIGHT pixels.
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Where to write: FILE.gif for an animated GIF, anything else is a folder of PNGs.
    #[arg(long)]
    pub out: PathBuf,
    /// Keep the camera still instead of following the bodies.
    #[arg(long)]
    pub fixed_camera: bool,
    /// Architecture that simulates the scene (oop cannot run inside Bevy).
    #[arg(long, default_value_t = Arch::default(), value_parser = crate::run::parse_arch)]
    pub arch: Arch,
    /// Which renderer draws: gpu (Bevy on a wgpu adapter, software ones too), cpu (the CPU
    /// rasteriser, no driver needed), or auto (gpu where an adapter exists, else cpu).
    #[arg(long, value_enum, default_value_t = RendererArg::Auto)]
    pub renderer: RendererArg,
}

/// `--renderer`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RendererArg {
    Auto,
    Gpu,
    Cpu,
}

impl From<RendererArg> for RendererChoice {
    fn from(arg: RendererArg) -> Self {
        match arg {
            RendererArg::Auto => RendererChoice::Auto,
            RendererArg::Gpu => RendererChoice::Gpu,
            RendererArg::Cpu => RendererChoice::Cpu,
        }
    }
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("`{s}` is not a size: write WIDTHxHEIGHT, for example 640x360");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) {
        return Err(format!("{w}x{h}: each side must be 16 to 4096 pixels"));
    }
    Ok((w, h))
}

/// Renders the scene and writes the GIF or PNGs.
pub fn run(args: &RenderArgs) -> Result<(), CliError> {
    let loaded = load_scene(&SceneOrigin::resolve(&args.scene)?)?;
    let scene = WobbleScene {
        model: loaded.model,
        arch: args.arch,
    };
    let frame_time = scene.model.frame_time;
    let options = RenderOptions {
        frames: args.frames,
        step: args.step,
        width: args.size.0,
        height: args.size.1,
        follow: !args.fixed_camera,
    };
    let renderer = Renderer::choose(args.renderer.into())?;
    println!("drawing with the {renderer}");
    let bar = ProgressBar::new(u64::from(args.frames));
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
    let gif = args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("gif"));
    if gif {
        // Play at the simulated speed (GIF delays are whole hundredths of a second).
        let delay = (f64::from(frame_time) * f64::from(args.step) * 100.0)
            .round()
            .clamp(2.0, 1000.0) as u16;
        write_gif(&frames, &args.out, delay)?;
        println!(
            "wrote {} ({} frames, {}x{}, {:.2} s simulated)",
            args.out.display(),
            frames.images.len(),
            frames.width,
            frames.height,
            frames.times.last().copied().unwrap_or(0.0)
        );
    } else {
        let files = write_pngs(&frames, &args.out)?;
        println!(
            "wrote {} PNG frames ({}x{}) into {}",
            files.len(),
            frames.width,
            frames.height,
            args.out.display()
        );
    }
    Ok(())
}
