//! The secondary boundary term: visibility boundaries that do not involve the camera
//! (shadows, indirect occlusion), sampled by grazing points and tangent directions.

pub mod bidir;
pub mod delta;
pub mod detect;
pub mod edges;
mod env_table;
mod estimator;
pub mod guide;
pub mod light_cut;
pub mod source;
pub mod tangent;

pub use env_table::EnvTable;
pub use estimator::{PreparedSecondary, SecondaryTerm};
pub use guide::{Guiding, SecondaryGuide};

/// A xorshift64 stream of uniform numbers in [0, 1) for the sampling unit tests of this
/// module (deterministic, no dependency).
#[cfg(test)]
pub(crate) fn test_uniforms(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}
