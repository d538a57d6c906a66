//! The ECS systems, one module per stage of the pipeline.

pub mod collision;
pub mod forces;
pub mod integration;
pub mod topology;
