//! The ECS systems, one module per stage of the pipeline.

/// Runs a closure over every item of a per-point query: with `par_iter` over all threads when
/// the query holds at least [`PARALLEL_THRESHOLD`] points, on the calling thread otherwise (a
/// parallel pass costs a few microseconds of task hand-out, which small bodies cannot repay).
/// Each point's work is independent, so both paths give the same result to the bit.
macro_rules! for_each_point {
    ($query:expr, |$item:pat_param| $body:block) => {{
        if $query.iter().len() >= $crate::ecs::systems::PARALLEL_THRESHOLD {
            $query
                .par_iter_mut()
                .batching_strategy($crate::ecs::systems::piece_batching())
                .for_each(|$item| $body);
        } else {
            $query.iter_mut().for_each(|$item| $body);
        }
    }};
}

pub mod collision;
pub mod forces;
pub mod integration;
pub mod topology;

use bevy_ecs::batching::BatchingStrategy;

pub use crate::parallel::{MIN_POINTS_PER_PIECE, PARALLEL_THRESHOLD};

/// The batching every per-point system uses.
pub fn piece_batching() -> BatchingStrategy {
    BatchingStrategy::new().min_batch_size(MIN_POINTS_PER_PIECE)
}
