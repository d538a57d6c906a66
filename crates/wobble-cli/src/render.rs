//! `wobble render`: a scene drawn offscreen, frame by frame, into a GIF or a folder of PNGs.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use wobble_engine::architectures::Arch;
use wobble_view::RendererChoice;

use crate::CliError;
use crate::args::parse_size;
use crate::offscreen::{self, Offscreen};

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
    #[arg(long, default_value_t = Arch::default(), value_parser = crate::args::parse_arch)]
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

/// Renders the scene and writes the GIF or PNGs.
pub fn run(args: &RenderArgs) -> Result<(), CliError> {
    offscreen::render(&Offscreen {
        scene: &args.scene,
        frames: args.frames,
        step: args.step,
        size: args.size,
        out: &args.out,
        follow: !args.fixed_camera,
        arch: args.arch,
        renderer: args.renderer.into(),
    })
}
