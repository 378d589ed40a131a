//! The primary boundary term: camera silhouettes of implicit surfaces.

mod estimator;
pub mod silhouette;

pub(crate) use estimator::feature_size;
pub use estimator::{PreparedPrimary, PrimaryTerm};
pub use silhouette::{leaf_depth, Silhouette, SilhouetteBox, SilhouetteSample};
