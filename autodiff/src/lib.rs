//! # isopath-autodiff: tape-based reverse-mode automatic differentiation
//!
//! Built to record one light path per sample and push its gradient into millions of
//! grid parameters:
//!
//! - [`Tape`]: a reusable arena (struct of arrays, cleared without freeing) on which
//!   [`Var`] arithmetic records one node per operation with its partials.
//! - **Parameter leaves** ([`Tape::param`], [`Tape::node`]): one node whose partials point
//!   into the global parameter vector θ (64 pairs for a tricubic lookup), not into the
//!   tape, so a path's tape holds a few hundred nodes whatever the grid size.
//! - Backward: [`Tape::backward`] walks the tape once and scatters into any [`GradSink`]
//!   (the sharded, deterministic [`GradBuffer`], or a [`DirectionalSink`] contracting with a
//!   direction for derivative images); [`Tape::directional_k`] does K outputs in one walk,
//!   and [`Tape::tangent_k`] the same by one forward (tangent) sweep, a scalar per node.
//! - [`Real`], implemented by `f32`, `f64`, [`Var`] and the forward-mode [`Dual`], so the
//!   same generic code runs plain (fast) or recorded; [`Vector3`] on top of it.
//!
//! Domain edges (sqrt at 0, acos at ±1, normalize of a tiny vector, division by a tiny
//! number) have defined, finite behaviour: see [`domain`] and [`Vector3::normalize`].
//!
//! ```
//! use isopath_autodiff::{Real, Tape, Vector3};
//! let tape = Tape::new();
//! // A grid value at a point: depends on parameters 7 and 8 with weights 0.25 and 0.75.
//! let phi = tape.param(0.4, &[(7, 0.25), (8, 0.75)]);
//! let y = (phi * phi).sqrt() + Vector3::new(phi, phi, phi).length();
//! let mut grad = vec![0.0; 16];
//! tape.backward(&[(y, 1.0)], &mut grad).unwrap();
//! assert!((grad[7] - 0.25 * (1.0 + 3f64.sqrt())).abs() < 1e-12);
//! ```

#![deny(missing_docs)]

pub mod domain;
mod dual;
mod grad;
mod real;
mod tape;
mod var;
mod vector;

pub use dual::Dual;
pub use grad::{DirectionalSink, GradBuffer, GradScalar, GradShard, GradSink};
pub use real::Real;
pub use tape::{NonFiniteGradient, Tape, MAX_ROW_NODES};
pub use var::Var;
pub use vector::Vector3;
