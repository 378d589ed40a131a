//! The pieces of inverse rendering that do not render: Adam, regularizers, learning-rate
//! schedules, and checkpoints that make an optimization resumable.

mod adam;
pub mod checkpoint;
pub mod regularize;
mod schedule;

pub use adam::Adam;
pub use schedule::LearningRate;
