//! Questions asked of a running scene from outside the simulation: which body a ray meets
//! first (a mouse pick, a line of sight). Queries read a [`crate::model::SceneModel`] and a
//! [`crate::diagnostics::SceneState`] and change nothing, so they give the same answer for every
//! architecture.

mod ray;

pub use ray::{Ray, RayError, RayHit, ray_cast};

#[cfg(test)]
mod tests;
