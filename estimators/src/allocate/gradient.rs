//! Automatic budgets for gradients: the split of (M53) over terms, with the squared error
//! of the gradient vector Σ_j Var(g_j) in place of an image's.
//!
//! Each term's gradient comes from batches with their own random numbers, as for
//! derivative images ([`super::derivative_image_auto`]); their spread gives σ_i² (summed
//! over parameters, per sample per pixel) and their times c_i. There is no per-pixel
//! split: a pixel's share of a gradient's error depends on the adjoint and on every
//! parameter its samples touch. Memory: two f64 vectors of the parameters' length per term.

use std::sync::Arc;
use std::time::Instant;

use isopath_autodiff::{GradBuffer, GradSink};

use super::{batch_seed, next_batch, round_targets, signal_less_noise, Allocation, AllocationSettings, TermPlan, ROUNDS};
use crate::driver::{gradient, SHARDS};
use crate::term::{Context, DerivativeTerm};

/// One term's gradient batches as sums weighted by their samples per pixel.
struct VectorBatches {
    /// Σ_b n_b g_b per parameter.
    weighted: Vec<f64>,
    /// Σ_b n_b g_b² per parameter.
    weighted_squares: Vec<f64>,
    spp: u32,
    count: u32,
    seconds: f64,
}

impl VectorBatches {
    fn add(&mut self, g: &[f64], spp: u32, seconds: f64) {
        let n = spp as f64;
        for ((w, q), v) in self.weighted.iter_mut().zip(&mut self.weighted_squares).zip(g) {
            *w += n * v;
            *q += n * v * v;
        }
        self.spp += spp;
        self.count += 1;
        self.seconds += seconds;
    }

    /// σ² per sample per pixel, summed over parameters (as `Batches::pixel_variances`,
    /// one parameter in place of one pixel).
    fn variance_per_spp(&self) -> f64 {
        if self.count < 2 {
            return 0.0;
        }
        let n = self.spp as f64;
        let spread: f64 = self.weighted.iter().zip(&self.weighted_squares).map(|(w, q)| (q - w * w / n).max(0.0)).sum();
        spread / (self.count - 1) as f64
    }

    fn plan(&self, name: &str) -> TermPlan {
        TermPlan {
            name: name.to_string(),
            ran: true,
            adaptive: false,
            prepare_seconds: 0.0,
            seconds_per_spp: self.seconds / self.spp.max(1) as f64,
            variance_per_spp: self.variance_per_spp(),
            pilot_spp: 0,
            spp: self.spp as f64,
        }
    }
}

/// The gradient of [`crate::gradient`] (∂Loss/∂π for the pixel adjoints `adjoint`, added
/// to `grad`), with each term's samples per pixel chosen from batches of it to meet
/// `settings.goal` — a time for the whole call, or a relative error ‖g − g_true‖/‖g_true‖
/// — instead of the context's spp. `settings.adaptive_pixels` has no effect here.
/// Returns the split.
pub fn gradient_auto(
    ctx: &Context<'_>,
    terms: &[Arc<dyn DerivativeTerm>],
    adjoint: &[[f32; 3]],
    grad: &mut GradBuffer<f32>,
    settings: &AllocationSettings,
) -> Allocation {
    let start = Instant::now();
    let n = ctx.space.len();
    let ctx = Context { forward: None, pixel_spp: None, ..*ctx };
    let pilot_batches = settings.pilot_batches.max(2);
    let pilot_spp = settings.pilot_spp.max(1);
    let mut next_seed = 0u32;
    // One batch of `term` at `spp`: its gradient and seconds, or None when it is skipped.
    let mut run_batch = |term: &Arc<dyn DerivativeTerm>, spp: u32| {
        next_seed += 1;
        let batch_ctx = Context { spp, seed: batch_seed(ctx.seed, next_seed), ..ctx };
        let t0 = Instant::now();
        let mut buf = GradBuffer::<f32>::new(n, SHARDS);
        let reports = gradient(&batch_ctx, std::slice::from_ref(term), adjoint, &mut buf);
        reports.iter().any(|r| r.ran).then(|| (buf.reduce(), t0.elapsed().as_secs_f64()))
    };

    let mut states: Vec<Option<VectorBatches>> = Vec::new();
    for term in terms {
        let mut b = VectorBatches { weighted: vec![0.0; n], weighted_squares: vec![0.0; n], spp: 0, count: 0, seconds: 0.0 };
        for _ in 0..pilot_batches {
            match run_batch(term, pilot_spp) {
                Some((g, secs)) => b.add(&g, pilot_spp, secs),
                None => break,
            }
        }
        states.push((b.count == pilot_batches).then_some(b));
    }
    let pilot_seconds = start.elapsed().as_secs_f64();
    let plans_of = |states: &[Option<VectorBatches>]| -> Vec<TermPlan> {
        terms
            .iter()
            .zip(states)
            .map(|(t, s)| match s {
                Some(b) => b.plan(t.name()),
                None => TermPlan::skipped(t.name()),
            })
            .collect()
    };
    // ‖g‖² from the terms' means, less their noise.
    let signal_of = |states: &[Option<VectorBatches>], plans: &[TermPlan]| {
        let mut total = vec![0.0f64; n];
        for b in states.iter().flatten() {
            let inv = 1.0 / b.spp.max(1) as f64;
            total.iter_mut().zip(&b.weighted).for_each(|(t, w)| *t += w * inv);
        }
        let raw: f64 = total.iter().map(|v| v * v).sum();
        signal_less_noise(raw, plans.iter().map(TermPlan::predicted_variance).sum())
    };

    for round in 0..ROUNDS {
        let plans = plans_of(&states);
        let signal = signal_of(&states, &plans);
        let target = round_targets(&plans, settings, signal, start.elapsed().as_secs_f64());
        let last = round + 1 == ROUNDS;
        let mut ran_any = false;
        for ((term, st), (plan, want)) in terms.iter().zip(states.iter_mut()).zip(plans.iter().zip(&target)) {
            let Some(b) = st else { continue };
            let Some(spp) = next_batch(*want, plan.spp, last, pilot_spp) else { continue };
            if let Some((g, secs)) = run_batch(term, spp) {
                b.add(&g, spp, secs);
                ran_any = true;
            }
        }
        if !ran_any {
            break;
        }
    }

    let mut plans = plans_of(&states);
    plans.iter_mut().filter(|p| p.ran).for_each(|p| p.pilot_spp = pilot_spp * pilot_batches);
    let signal = signal_of(&states, &plans);
    let mut shard = grad.shard(0);
    for b in states.iter().flatten() {
        let inv = 1.0 / b.spp.max(1) as f64;
        for (j, w) in b.weighted.iter().enumerate() {
            if *w != 0.0 {
                shard.add(j as u32, w * inv);
            }
        }
    }
    let predicted: f64 = plans.iter().map(TermPlan::predicted_variance).sum();
    Allocation { terms: plans, signal, predicted_error: (predicted / signal).sqrt(), pilot_seconds }
}
