//! The interface every derivative term implements, and the planner's vocabulary.
//!
//! A researcher adds an estimator by writing one file with a type implementing
//! [`DerivativeTerm`] and listing it in [`crate::driver::terms_for`]. The driver runs
//! every prepared term over its work blocks with a deterministic static schedule, and the
//! samples of all terms land in the same derivative image or gradient buffer through
//! [`SampleOutput`].

use isopath_autodiff::Tape;
use isopath_render::Scene;

use crate::output::SampleOutput;
use crate::params::ParamSpace;

/// Which terms to evaluate (all by default; the planner still skips those a scene cannot
/// have).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Terms {
    /// Interior (material-form) term.
    pub interior: bool,
    /// Primary boundary (camera silhouettes).
    pub primary: bool,
    /// Secondary boundary (shadows and indirect visibility).
    pub secondary: bool,
}

impl Default for Terms {
    fn default() -> Self {
        Terms { interior: true, primary: true, secondary: true }
    }
}

impl Terms {
    /// Parse a comma-separated list such as `interior,primary` (or `all`).
    pub fn parse(list: &str) -> Result<Terms, String> {
        let mut t = Terms { interior: false, primary: false, secondary: false };
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            match name {
                "all" => t = Terms::default(),
                "interior" => t.interior = true,
                "primary" => t.primary = true,
                "secondary" => t.secondary = true,
                other => return Err(format!("unknown term '{other}' (expected interior, primary, secondary or all)")),
            }
        }
        Ok(t)
    }
}

/// What one evaluation needs: the scene, the active parameters, the sample budget.
pub struct Context<'a> {
    /// The scene at the current parameters.
    pub scene: &'a Scene,
    /// The parameters differentiated.
    pub space: &'a ParamSpace,
    /// Samples per pixel for pixel-driven terms (interior); boundary terms derive their
    /// own budgets from it.
    pub spp: u32,
    /// Seed of every random stream (keyed further by pixel, sample and term).
    pub seed: u64,
}

/// A derivative term, before it has looked at a scene.
pub trait DerivativeTerm: Sync {
    /// Short name for reports ("interior", "primary", ...).
    fn name(&self) -> &'static str;
    /// Precompute what the term needs for this scene and these parameters, or `None` when
    /// the term cannot contribute (the planner: no silhouette on screen, nothing moves…).
    fn prepare<'a>(&self, ctx: &'a Context<'a>) -> Option<Box<dyn PreparedTerm + 'a>>;
}

/// A term ready to run: a number of independent work blocks.
pub trait PreparedTerm: Sync {
    /// Number of work blocks (each block's random streams depend only on its index).
    fn blocks(&self) -> usize;
    /// Evaluate block `block`, adding every sample to `out`. `tape` is the worker's,
    /// cleared by the term between samples.
    fn run_block(&self, block: usize, tape: &mut Tape, out: &mut SampleOutput<'_, '_>);
    /// A line about what was prepared (boxes found, samples planned), for reports.
    fn summary(&self) -> String {
        String::new()
    }
}
