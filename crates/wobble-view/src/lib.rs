//! Wobble on Bevy: [`WobblePlugin`] runs a Wobble scene inside any Bevy app and draws each soft
//! body as a smooth skin re-meshed from its mass points every frame; [`render`] draws a scene
//! offscreen to frames, a GIF or PNGs, on any wgpu adapter (Mesa's lavapipe included).
//!
//! Bevy stays out of the engine crate: only this crate builds it.

pub mod plugin;
pub mod render;
pub mod skin;

pub use bevy;
pub use plugin::{BodySkin, ColliderBox, PointSphere, WobbleControls, WobblePlugin, WobbleScene, WobbleSimulation};
pub use render::{Frames, RenderError, RenderOptions, render_frames, write_gif, write_pngs};
pub use skin::Skin;
