//! Wobble on Bevy: [`WobblePlugin`] runs a Wobble scene inside any Bevy app and draws each soft
//! body as a smooth skin re-meshed from its mass points every frame; [`viewer`] is the
//! interactive viewer (`wobble view`); [`render`] draws a scene offscreen to frames, a GIF or
//! PNGs, on any wgpu adapter (Mesa's lavapipe included), or on the CPU where there is none.
//!
//! Bevy stays out of the engine crate: only this crate builds it.

pub mod adapter;
pub mod plugin;
pub mod render;
mod scenery;
pub mod skin;
pub mod viewer;

pub use adapter::{AdapterSummary, NoAdapter, find_adapter};
pub use bevy;
pub use plugin::{
    BodySkin, ColliderBox, ColliderContactsMessage, ColliderShapeVisual, PointSphere, ShapedCollider, SimulatedBody,
    SimulatedCollider, SoftBody, SpringLinesDrawn, SyncCost, WobbleControls, WobbleDisplay, WobblePlugin, WobbleScene,
    WobbleSimulation, WobbleWorld,
};
pub use render::{
    CameraPose, CpuReason, Frames, RenderError, RenderOptions, Renderer, RendererChoice, median_ms, render_frames,
    write_gif, write_pngs,
};
pub use skin::Skin;
pub use viewer::{ViewerError, ViewerOptions, display_available, run_viewer};
