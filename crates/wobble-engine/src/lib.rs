//! # Wobble
//!
//! A real-time spring/mass soft-body engine on an entity component system.
//!
//! The pipeline reads as the physics does, one module per stage:
//! [`topology`] (which points are joined by springs) → [`forces`] (Hooke's law with damping,
//! gravity, drag) → [`collision`] (scene boxes, soft-soft contact) → [`integration`]
//! (semi-implicit Euler). Each formula lives in one function that every architecture calls.
//!
//! [`scene`] loads RON scene files into a [`model::SceneModel`]; [`ecs::Simulation`] runs it on a
//! `bevy_ecs` world; [`diagnostics`] holds per-stage timings and physical bookkeeping;
//! [`queries`] asks a running scene from outside which body a ray meets first.
//!
//! ```
//! use wobble_engine::{ecs::Simulation, scene};
//! let loaded = scene::load_scene(&scene::SceneOrigin::builtin("pusher").unwrap()).unwrap();
//! let mut sim = Simulation::new(&loaded.model);
//! let report = sim.step_frame().unwrap();
//! assert_eq!(report.frame, 1);
//! ```

pub mod architectures;
pub mod collision;
pub mod diagnostics;
pub mod ecs;
pub mod forces;
pub mod integration;
pub mod lanes;
pub mod model;
pub mod parallel;
pub mod queries;
pub mod scene;
pub mod topology;
