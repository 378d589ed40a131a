//! The interface every derivative term implements, and the vocabulary of the planner.
//!
//! A term is a value: any type implementing [`DerivativeTerm`] can be put in a
//! [`TermList`] and handed to the drivers ([`crate::derivative_image`],
//! [`crate::gradient`], [`crate::gradient_after_forward`]), the optimizer
//! ([`crate::optim::Settings::terms`]) and the finite-difference harness. The built-in
//! terms are registered in [`crate::TermRegistry`] the same way a program registers its
//! own (docs/architecture.md, "How to add an estimator"). The driver runs every prepared
//! term over its work blocks with a deterministic static schedule, and the samples of all
//! terms land in the same derivative image or gradient buffer through [`SampleOutput`].

use std::fmt;
use std::sync::Arc;

use isopath_autodiff::Tape;
use isopath_render::Scene;

use crate::forward::ForwardPaths;
use crate::output::SampleOutput;
use crate::params::ParamSpace;

/// What one evaluation needs: the scene, the active parameters, the sample budget.
#[derive(Clone, Copy)]
pub struct Context<'a> {
    /// The scene at the current parameters.
    pub scene: &'a Scene,
    /// The parameters differentiated.
    pub space: &'a ParamSpace,
    /// Samples per pixel for pixel-driven terms (interior); boundary terms derive their
    /// own budgets from it (see [`Budget`]).
    pub spp: u32,
    /// Seed of every random stream (keyed further by pixel, sample and term).
    pub seed: u64,
    /// The forward render's record of which paths touched a moving surface
    /// ([`crate::forward::render_recording`]), when the image being differentiated was
    /// rendered with this context's seed and spp: terms that re-trace camera paths may
    /// skip the others (their derivative is zero). `None`: trace everything.
    pub forward: Option<&'a ForwardPaths>,
    /// Samples per pixel, pixel by pixel (row-major, ≥ 1 each), for the terms that honour
    /// it ([`DerivativeTerm::honours_pixel_spp`]) in place of `spp`: adaptive sampling
    /// ([`crate::allocate`]). `None`: `spp` everywhere.
    pub pixel_spp: Option<&'a [u32]>,
}

impl<'a> Context<'a> {
    /// A context without a forward record.
    pub fn new(scene: &'a Scene, space: &'a ParamSpace, spp: u32, seed: u64) -> Context<'a> {
        Context { scene, space, spp, seed, forward: None, pixel_spp: None }
    }
}

/// How many samples a boundary term draws, per pixel of the image.
///
/// Boundary samples cost two or three path traces each, so how many of them to draw
/// beside the interior's spp is a policy of the caller, set per term (see
/// [`crate::TermOptions`] for the presets used by derivative images and gradients).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// This many samples per pixel for every sample per pixel of the context.
    PerSpp(f64),
    /// A fixed number of samples per pixel, whatever the context's spp.
    PerPixel(f64),
}

impl Budget {
    /// Samples per pixel under this budget for a context with `spp` samples per pixel.
    pub fn samples_per_pixel(self, spp: u32) -> f64 {
        match self {
            Budget::PerSpp(k) => k * spp.max(1) as f64,
            Budget::PerPixel(n) => n,
        }
    }
}

/// A derivative term, before it has looked at a scene.
pub trait DerivativeTerm: Send + Sync {
    /// Short name for reports and for `--terms` lists ("interior", "primary", ...).
    fn name(&self) -> &str;
    /// Precompute what the term needs for this scene and these parameters, or `None` when
    /// the term cannot contribute (the planner: no silhouette on screen, nothing moves…).
    fn prepare<'a>(&self, ctx: &'a Context<'a>) -> Option<Box<dyn PreparedTerm + 'a>>;
    /// Whether the term draws [`Context::pixel_spp`] samples in each pixel when given
    /// (pixel-driven terms such as the interior): the budget allocation then spreads its
    /// samples over pixels by their variance. Terms that ignore the map say `false`.
    fn honours_pixel_spp(&self) -> bool {
        false
    }
}

impl fmt::Debug for dyn DerivativeTerm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.name())
    }
}

/// An ordered list of terms: what every driver, the optimizer and the FD harness take.
/// Shared pointers, so settings holding a list stay cheap to clone.
pub type TermList = Vec<Arc<dyn DerivativeTerm>>;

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

/// A term with its output multiplied by a constant: a deliberately wrong estimator for
/// showing that a validation catches a scale error, or a weight when blending two
/// estimators of the same quantity.
pub struct Scaled<T> {
    /// The scaled term.
    pub term: T,
    /// The factor.
    pub factor: f64,
}

impl<T: DerivativeTerm> DerivativeTerm for Scaled<T> {
    fn name(&self) -> &str {
        self.term.name()
    }

    fn honours_pixel_spp(&self) -> bool {
        self.term.honours_pixel_spp()
    }

    fn prepare<'a>(&self, ctx: &'a Context<'a>) -> Option<Box<dyn PreparedTerm + 'a>> {
        let inner = self.term.prepare(ctx)?;
        Some(Box::new(PreparedScaled { inner, factor: self.factor }))
    }
}

struct PreparedScaled<'a> {
    inner: Box<dyn PreparedTerm + 'a>,
    factor: f64,
}

impl PreparedTerm for PreparedScaled<'_> {
    fn blocks(&self) -> usize {
        self.inner.blocks()
    }

    fn run_block(&self, block: usize, tape: &mut Tape, out: &mut SampleOutput<'_, '_>) {
        out.scaled(self.factor, |out| self.inner.run_block(block, tape, out));
    }

    fn summary(&self) -> String {
        format!("{} (scaled by {})", self.inner.summary(), self.factor)
    }
}
