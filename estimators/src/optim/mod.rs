//! Inverse rendering: Adam, regularizers, learning-rate schedules, checkpoints that make an
//! optimization resumable, image losses, view placement and batching, and the multi-view
//! loop over a grid SDF ([`inverse::Optimizer`], optionally with a volumetric albedo,
//! [`albedo`], and the environment map, [`environment`]) or over the weights of a neural
//! SDF ([`neural::NeuralOptimizer`]).

mod adam;
pub mod albedo;
pub mod checkpoint;
pub mod environment;
pub mod groups;
pub mod inverse;
pub mod loss;
pub mod neural;
pub mod precondition;
pub mod reconstruction;
pub mod regularize;
mod schedule;
pub mod share;
pub mod views;

pub use adam::Adam;
pub use albedo::{AlbedoGrid, AlbedoSettings};
pub use environment::{EnvironmentMap, EnvironmentSettings};
pub use groups::{ParamGroup, ParamGroupSettings};
pub use inverse::{Optimizer, Settings, StepReport, View};
pub use neural::{NeuralOptimizer, NeuralSettings};
pub use reconstruction::Reconstruction;
pub use schedule::LearningRate;
pub use share::{Alone, ViewGradient, ViewShare};
