//! The primary boundary term: camera silhouettes of implicit surfaces.

pub mod silhouette;

pub use silhouette::{leaf_depth, Silhouette, SilhouetteBox, SilhouetteSample};
