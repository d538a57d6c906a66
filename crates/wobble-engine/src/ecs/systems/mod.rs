//! The ECS systems, one module per stage of the pipeline.

pub mod collision;
pub mod forces;
pub mod integration;
pub mod topology;

use bevy_ecs::batching::BatchingStrategy;

/// How `par_iter` splits points into tasks: never fewer than this many per task, so that small
/// bodies are not cut into tasks that cost more to hand out than to run.
pub const MIN_POINTS_PER_TASK: usize = 256;

/// The batching every per-point system uses.
pub fn point_batches() -> BatchingStrategy {
    BatchingStrategy::new().min_batch_size(MIN_POINTS_PER_TASK)
}
