//! Running the terms: derivative images (contracted with a direction) and gradients
//! (contracted with pixel adjoints), both with the deterministic static schedule of
//! [`GradBuffer::run_blocks`]: block b runs on shard b mod S, shards are reduced in order,
//! so results depend on the shard count only, never on thread timing.

use std::sync::Arc;
use std::time::{Duration, Instant};

use isopath_autodiff::{GradBuffer, Tape};
use rayon::prelude::*;

use crate::forward::ForwardPaths;
use crate::interior::InteriorTerm;
use crate::output::SampleOutput;
use crate::primary::PrimaryTerm;
use crate::secondary::SecondaryTerm;
use crate::term::{Context, DerivativeTerm, PreparedTerm, Terms};

/// Shards used by the drivers (fixed, so results do not depend on the machine).
pub const SHARDS: usize = 8;

/// Boundary samples per pixel per interior sample per pixel, for derivative images
/// (validation: boundary terms get a budget comparable to the interior's).
pub const IMAGE_BOUNDARY_SCALE: f64 = 1.0;

/// The same for gradients (optimization): a boundary sample costs two or three path
/// traces, so gradients spend 1/8 of the interior's sample count on each boundary term
/// (measured on the brief's scene: the boundary terms at full budget cost 3.6× and 8.7×
/// a forward render; see the README's performance section).
pub const GRADIENT_BOUNDARY_SCALE: f64 = 0.125;

/// The terms the `terms` selection asks for, in evaluation order, with boundary budgets
/// `boundary_scale` × the context's spp (primary: half of that).
pub fn terms_for(terms: Terms, boundary_scale: f64, spp: u32) -> Vec<Box<dyn DerivativeTerm>> {
    terms_after(terms, boundary_scale, spp, None)
}

/// [`terms_for`] with the interior term told which paths of the forward render touched a
/// moving surface (see [`crate::forward`]).
fn terms_after(terms: Terms, boundary_scale: f64, spp: u32, forward: Option<Arc<ForwardPaths>>) -> Vec<Box<dyn DerivativeTerm>> {
    let spp = spp.max(1) as f64 * boundary_scale;
    let mut v: Vec<Box<dyn DerivativeTerm>> = Vec::new();
    if terms.interior {
        v.push(Box::new(InteriorTerm { forward }));
    }
    if terms.primary {
        v.push(Box::new(PrimaryTerm { samples_per_pixel: Some(0.5 * spp) }));
    }
    if terms.secondary {
        v.push(Box::new(SecondaryTerm { samples_per_pixel: Some(spp), ..SecondaryTerm::default() }));
    }
    v
}

/// What one term did.
#[derive(Clone, Debug)]
pub struct TermReport {
    /// The term's name.
    pub name: &'static str,
    /// Whether the planner ran it.
    pub ran: bool,
    /// Its own summary line.
    pub summary: String,
    /// Wall time.
    pub time: Duration,
    /// Samples rejected for a non-finite derivative.
    pub rejected: u64,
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
    pub per_term: Vec<(&'static str, Vec<[f64; 3]>)>,
    /// What each term did.
    pub reports: Vec<TermReport>,
}

/// Evaluate the derivative image of `ctx.scene` along the direction `direction` in
/// `ctx.space`, with the selected terms.
pub fn derivative_image(ctx: &Context<'_>, terms: Terms, direction: &(dyn Fn(u32) -> f64 + Sync)) -> DerivativeImage {
    derivative_image_with(ctx, &terms_for(terms, IMAGE_BOUNDARY_SCALE, ctx.spp), direction)
}

/// [`derivative_image`] with explicitly configured terms (e.g. a `SecondaryTerm` with
/// other sampling options than its default).
pub fn derivative_image_with(ctx: &Context<'_>, terms: &[Box<dyn DerivativeTerm>], direction: &(dyn Fn(u32) -> f64 + Sync)) -> DerivativeImage {
    let (w, h) = (ctx.scene.film.width, ctx.scene.film.height);
    let mut total = vec![[0.0f64; 3]; w * h];
    let mut per_term = Vec::new();
    let mut reports = Vec::new();
    for term in terms {
        let start = Instant::now();
        let Some(prepared) = term.prepare(ctx) else {
            reports.push(TermReport { name: term.name(), ran: false, summary: "skipped by the planner".into(), time: start.elapsed(), rejected: 0 });
            continue;
        };
        let (img, rejected) = run_image(prepared.as_ref(), w * h, direction);
        for (t, p) in total.iter_mut().zip(&img) {
            for c in 0..3 {
                t[c] += p[c];
            }
        }
        reports.push(TermReport { name: term.name(), ran: true, summary: prepared.summary(), time: start.elapsed(), rejected });
        per_term.push((term.name(), img));
    }
    DerivativeImage { width: w, height: h, pixels: total, per_term, reports }
}

fn run_image(term: &dyn PreparedTerm, pixels: usize, direction: &(dyn Fn(u32) -> f64 + Sync)) -> (Vec<[f64; 3]>, u64) {
    let blocks = term.blocks();
    let shards: Vec<(Vec<[f64; 3]>, u64)> = (0..SHARDS)
        .into_par_iter()
        .map(|s| {
            let mut img = vec![[0.0f64; 3]; pixels];
            let mut rejected = 0u64;
            let mut tape = Tape::with_capacity(1024, 1024);
            let mut out = SampleOutput::Image { direction, image: &mut img, rejected: &mut rejected };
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
        for (t, p) in total.iter_mut().zip(&img) {
            for c in 0..3 {
                t[c] += p[c];
            }
        }
    }
    (total, rejected)
}

/// Accumulate ∂Loss/∂π into `grad` (which must have `ctx.space.len()` entries), given the
/// per-pixel adjoints ∂Loss/∂I, with boundary budgets [`GRADIENT_BOUNDARY_SCALE`].
/// Returns what each term did.
pub fn gradient(ctx: &Context<'_>, terms: Terms, adjoint: &[[f32; 3]], grad: &mut GradBuffer<f32>) -> Vec<TermReport> {
    gradient_with(ctx, terms, GRADIENT_BOUNDARY_SCALE, adjoint, grad)
}

/// [`gradient`] with an explicit boundary budget (boundary samples per pixel per spp).
pub fn gradient_with(
    ctx: &Context<'_>,
    terms: Terms,
    boundary_scale: f64,
    adjoint: &[[f32; 3]],
    grad: &mut GradBuffer<f32>,
) -> Vec<TermReport> {
    run_gradient(ctx, &terms_for(terms, boundary_scale, ctx.spp), adjoint, grad)
}

/// [`gradient`] of the image that [`crate::forward::render_recording`] rendered with the
/// context's seed and spp: the interior term traces only the forward paths that touched
/// a moving surface (the result is the same as [`gradient`]'s with that seed). Paths that
/// do not match the context (another seed, spp or parameter space) are ignored.
pub fn gradient_after_forward(
    ctx: &Context<'_>,
    terms: Terms,
    forward: &Arc<ForwardPaths>,
    adjoint: &[[f32; 3]],
    grad: &mut GradBuffer<f32>,
) -> Vec<TermReport> {
    run_gradient(ctx, &terms_after(terms, GRADIENT_BOUNDARY_SCALE, ctx.spp, Some(forward.clone())), adjoint, grad)
}

fn run_gradient(ctx: &Context<'_>, terms: &[Box<dyn DerivativeTerm>], adjoint: &[[f32; 3]], grad: &mut GradBuffer<f32>) -> Vec<TermReport> {
    assert_eq!(grad.len(), ctx.space.len(), "gradient buffer does not match the parameter space");
    assert_eq!(adjoint.len(), ctx.scene.film.width * ctx.scene.film.height, "adjoint image has the wrong size");
    let mut reports = Vec::new();
    for term in terms {
        let start = Instant::now();
        let Some(prepared) = term.prepare(ctx) else {
            reports.push(TermReport { name: term.name(), ran: false, summary: "skipped by the planner".into(), time: start.elapsed(), rejected: 0 });
            continue;
        };
        let rejected = std::sync::atomic::AtomicU64::new(0);
        grad.run_blocks(prepared.blocks(), |b, shard| {
            let mut tape = Tape::with_capacity(1024, 1024);
            let mut r = 0u64;
            let mut out = SampleOutput::Gradient { adjoint, shard, rejected: &mut r };
            prepared.run_block(b, &mut tape, &mut out);
            rejected.fetch_add(r, std::sync::atomic::Ordering::Relaxed);
        });
        reports.push(TermReport {
            name: term.name(),
            ran: true,
            summary: prepared.summary(),
            time: start.elapsed(),
            rejected: rejected.into_inner(),
        });
    }
    reports
}
