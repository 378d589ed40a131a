//! Running the terms: derivative images (contracted with a direction) and gradients
//! (contracted with pixel adjoints), both with the deterministic static schedule of
//! [`GradBuffer::run_blocks`]: block b runs on shard b mod S, shards are reduced in order,
//! so results depend on the shard count only, never on thread timing.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use isopath_autodiff::{GradBuffer, Tape};
use rayon::prelude::*;

use crate::coefficients;
use crate::forward::ForwardPaths;
use crate::output::SampleOutput;
use crate::term::{Context, DerivativeTerm, PreparedTerm};

/// Shards used by the drivers (fixed, so results do not depend on the machine).
pub const SHARDS: usize = 8;

/// What one term did.
#[derive(Clone, Debug)]
pub struct TermReport {
    /// The term's name.
    pub name: String,
    /// Whether the planner ran it.
    pub ran: bool,
    /// Its own summary line.
    pub summary: String,
    /// Wall time.
    pub time: Duration,
    /// Samples rejected for a non-finite derivative.
    pub rejected: u64,
}

/// Prepare every term of `terms` in order and hand those the planner keeps to `run`, which
/// evaluates one and returns its count of rejected samples; one report per term.
fn run_terms(
    ctx: &Context<'_>,
    terms: &[Arc<dyn DerivativeTerm>],
    mut run: impl FnMut(&dyn DerivativeTerm, &dyn PreparedTerm) -> u64,
) -> Vec<TermReport> {
    let mut reports = Vec::new();
    for term in terms {
        let start = Instant::now();
        let name = term.name().to_string();
        let report = match term.prepare(ctx) {
            None => TermReport { name, ran: false, summary: "skipped by the planner".into(), time: start.elapsed(), rejected: 0 },
            Some(prepared) => {
                let rejected = run(term.as_ref(), prepared.as_ref());
                TermReport { name, ran: true, summary: prepared.summary(), time: start.elapsed(), rejected }
            }
        };
        reports.push(report);
    }
    reports
}

/// `total += image`, pixel by pixel and channel by channel.
pub(crate) fn add_image(total: &mut [[f64; 3]], image: &[[f64; 3]]) {
    for (t, p) in total.iter_mut().zip(image) {
        for c in 0..3 {
            t[c] += p[c];
        }
    }
}

/// A derivative image: Σ_j ∂I/∂π_j δπ_j per pixel, RGB, row-major.
#[derive(Clone, Debug)]
pub struct DerivativeImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The image (sum of all terms).
    pub pixels: Vec<[f64; 3]>,
    /// One image per term that ran, in report order.
    pub per_term: Vec<(String, Vec<[f64; 3]>)>,
    /// What each term did.
    pub reports: Vec<TermReport>,
}

/// Evaluate the derivative image of `ctx.scene` along the direction `direction` in
/// `ctx.space` with the terms `terms`, in order (docs/architecture.md, "One gradient end
/// to end": the same samples, contracted with a direction).
/// Directions over the samples of interpolating grids are mapped onto their coefficients
/// first ([`crate::coefficients`], docs/math.md (M5a)).
pub fn derivative_image(ctx: &Context<'_>, terms: &[Arc<dyn DerivativeTerm>], direction: &(dyn Fn(u32) -> f64 + Sync)) -> DerivativeImage {
    coefficients::with_coefficient_direction(ctx, direction, |d| derivative_image_of(ctx, terms, d))
}

fn derivative_image_of(ctx: &Context<'_>, terms: &[Arc<dyn DerivativeTerm>], direction: &(dyn Fn(u32) -> f64 + Sync)) -> DerivativeImage {
    let (w, h) = (ctx.scene.film.width, ctx.scene.film.height);
    let mut total = vec![[0.0f64; 3]; w * h];
    let mut per_term = Vec::new();
    let reports = run_terms(ctx, terms, |term, prepared| {
        let (img, rejected) = run_image(prepared, w * h, direction);
        add_image(&mut total, &img);
        per_term.push((term.name().to_string(), img));
        rejected
    });
    DerivativeImage { width: w, height: h, pixels: total, per_term, reports }
}

pub(crate) fn run_image(term: &dyn PreparedTerm, pixels: usize, direction: &(dyn Fn(u32) -> f64 + Sync)) -> (Vec<[f64; 3]>, u64) {
    let blocks = term.blocks();
    let shards: Vec<(Vec<[f64; 3]>, u64)> = (0..SHARDS)
        .into_par_iter()
        .map(|s| {
            let mut img = vec![[0.0f64; 3]; pixels];
            let mut rejected = 0u64;
            let mut tape = Tape::with_capacity(1024, 1024);
            let mut out = SampleOutput::image(direction, &mut img, &mut rejected);
            let mut b = s;
            while b < blocks {
                term.run_block(b, &mut tape, &mut out);
                b += SHARDS;
            }
            (img, rejected)
        })
        .collect();
    let mut total = vec![[0.0f64; 3]; pixels];
    let mut rejected = 0;
    for (img, r) in shards {
        rejected += r;
        add_image(&mut total, &img);
    }
    (total, rejected)
}

/// Accumulate ∂Loss/∂π into `grad` (which must have `ctx.space.len()` entries) with the
/// terms `terms`, given the per-pixel adjoints ∂Loss/∂I. Returns what each term did.
/// The gradient of an interpolating grid's samples is its coefficient gradient pulled
/// back by Pᵀ ([`crate::coefficients`], docs/math.md (M5b)).
pub fn gradient(ctx: &Context<'_>, terms: &[Arc<dyn DerivativeTerm>], adjoint: &[[f32; 3]], grad: &mut GradBuffer<f32>) -> Vec<TermReport> {
    assert_eq!(grad.len(), ctx.space.len(), "gradient buffer does not match the parameter space");
    assert_eq!(adjoint.len(), ctx.scene.film.width * ctx.scene.film.height, "adjoint image has the wrong size");
    let blocks = coefficients::prefiltered_blocks(ctx);
    if blocks.is_empty() {
        return coefficient_gradient(ctx, terms, adjoint, grad);
    }
    // Pᵀ acts on this call's gradient only: `grad` may hold earlier accumulations.
    let mut coef = GradBuffer::new(grad.len(), grad.shard_count());
    let reports = coefficient_gradient(ctx, terms, adjoint, &mut coef);
    coefficients::add_pulled_back(&coef, &blocks, grad);
    reports
}

fn coefficient_gradient(
    ctx: &Context<'_>,
    terms: &[Arc<dyn DerivativeTerm>],
    adjoint: &[[f32; 3]],
    grad: &mut GradBuffer<f32>,
) -> Vec<TermReport> {
    run_terms(ctx, terms, |_, prepared| {
        let rejected = AtomicU64::new(0);
        grad.run_blocks(prepared.blocks(), |b, shard| {
            let mut tape = Tape::with_capacity(1024, 1024);
            let mut r = 0u64;
            prepared.run_block(b, &mut tape, &mut SampleOutput::gradient(adjoint, shard, &mut r));
            rejected.fetch_add(r, Ordering::Relaxed);
        });
        rejected.into_inner()
    })
}

/// [`gradient`] of the image that [`crate::forward::render_recording`] rendered with the
/// context's seed and spp: terms that re-trace camera paths (the interior term) trace only
/// the forward paths that touched a moving surface, through [`Context::forward`]; the
/// result is the same as [`gradient`]'s with that seed. A record that does not match the
/// context (another seed, spp or parameter space) is ignored.
pub fn gradient_after_forward(
    ctx: &Context<'_>,
    terms: &[Arc<dyn DerivativeTerm>],
    forward: &ForwardPaths,
    adjoint: &[[f32; 3]],
    grad: &mut GradBuffer<f32>,
) -> Vec<TermReport> {
    let ctx = Context { forward: Some(forward), ..*ctx };
    gradient(&ctx, terms, adjoint, grad)
}
