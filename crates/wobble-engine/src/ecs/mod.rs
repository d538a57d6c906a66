//! The ECS architecture: a `bevy_ecs` world with an entity per mass point (dissertation
//! Figure 4-2) and systems that declare their reads and writes, so that the scheduler and
//! `par_iter` run them in parallel.

pub mod components;
pub mod resources;
pub(crate) mod simulation;
pub mod systems;

pub use simulation::{
    CollisionStage, ForceStage, IntegrationStage, Simulation, SimulationOptions, TopologyStage, init_thread_pool,
};

pub use crate::diagnostics::SimulationError;
