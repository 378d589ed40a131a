//! Inverse rendering: Adam, regularizers, learning-rate schedules, checkpoints that make an
//! optimization resumable, image losses, view placement and batching, and the multi-view
//! loop over a grid SDF ([`inverse::Optimizer`]).

mod adam;
pub mod checkpoint;
pub mod inverse;
pub mod loss;
pub mod precondition;
pub mod regularize;
mod schedule;
pub mod share;
pub mod views;

pub use adam::Adam;
pub use inverse::{Optimizer, Settings, StepReport, View};
pub use schedule::LearningRate;
pub use share::{Alone, ViewGradient, ViewShare};
