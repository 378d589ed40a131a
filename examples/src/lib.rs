//! Support code for the example binaries in `src/bin/`: plots and pictures, the
//! reference albedo and lighting of joint shape and appearance jobs, and the relaxed
//! boundary term of the
//! `relaxed_boundary` example (a derivative term defined outside the estimators crate).
//! The `cli` module holds the argument types their command lines share.

#![deny(missing_docs)]

pub mod albedo;
pub mod cli;
pub mod cluster;
pub mod lighting;
pub mod plot;
pub mod relaxed;
