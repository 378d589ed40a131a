//! The secondary boundary term: visibility boundaries that do not involve the camera
//! (shadows, indirect occlusion), sampled by grazing points and tangent directions.

pub mod bidir;
pub mod detect;
mod estimator;
pub mod guide;
pub mod source;
pub mod tangent;

pub use estimator::{PreparedSecondary, SecondaryTerm};
pub use guide::{Guiding, SecondaryGuide};
