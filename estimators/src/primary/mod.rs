//! The primary boundary term: camera silhouettes of implicit surfaces, and under camera
//! motion the silhouettes and creases of meshes and primitives too.

mod edges;
mod estimator;
pub mod silhouette;

pub use edges::{EdgeSample, EdgeSet};
pub(crate) use estimator::feature_size;
pub use estimator::{PreparedPrimary, PrimaryTerm};
pub use silhouette::{leaf_depth, Silhouette, SilhouetteBox, SilhouetteSample};
