//! Who computes which views of an iteration, and how their gradients meet: the seam
//! between the optimizer and data-parallel execution (docs/architecture.md#beyond-one-machine).
//!
//! [`Optimizer::step_shared`](super::Optimizer::step_shared) asks a [`ViewShare`] which
//! positions of the iteration's batch this process computes, computes those views'
//! [`ViewGradient`]s, and hands them to [`ViewShare::share`], which returns every
//! position's result in batch order, the same on every process. The optimizer then sums
//! them in batch order, in f64: the sum, and so the Adam step, does not depend on how
//! many processes there are or which computed what. [`Alone`] is the single process.

/// One view's part of an iteration: its image loss, its gradient ∂Loss/∂θ (the view's
/// adjoint already divided by the batch size) as f64, and the derivative samples it
/// dropped as non-finite.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewGradient {
    /// The view's image loss at the parameters before the step.
    pub loss: f64,
    /// ∂Loss/∂θ of this view, one entry per grid value.
    pub gradient: Vec<f64>,
    /// Samples rejected for a non-finite derivative.
    pub rejected: u64,
}

/// How the views of an iteration are divided among processes and their results shared.
pub trait ViewShare {
    /// Whether this process computes the view at `position` of a batch of `batch_len`.
    fn owns(&self, position: usize, batch_len: usize) -> bool;

    /// Every position's result in batch order, given this process's own results as
    /// (position, result) pairs in increasing position. Every process must get the same
    /// list; an error (a lost peer, a size mismatch) stops the optimization.
    fn share(&self, batch_len: usize, mine: Vec<(usize, ViewGradient)>) -> Result<Vec<ViewGradient>, String>;
}

/// A single process: it computes every view and shares with nobody.
#[derive(Clone, Copy, Debug, Default)]
pub struct Alone;

impl ViewShare for Alone {
    fn owns(&self, _position: usize, _batch_len: usize) -> bool {
        true
    }

    fn share(&self, batch_len: usize, mine: Vec<(usize, ViewGradient)>) -> Result<Vec<ViewGradient>, String> {
        if mine.len() != batch_len || mine.iter().enumerate().any(|(k, (p, _))| *p != k) {
            return Err(format!("a single process must compute all {batch_len} views of the batch"));
        }
        Ok(mine.into_iter().map(|(_, g)| g).collect())
    }
}

/// The round-robin division of a batch among `size` processes: position k belongs to
/// process k mod size.
pub fn round_robin_owner(position: usize, size: usize) -> usize {
    position % size.max(1)
}
