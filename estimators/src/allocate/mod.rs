//! Automatic sample budgets across terms and pixels (docs/math.md, "Budget allocation",
//! (M53)).
//!
//! The terms of a derivative are independent estimators whose errors add: term i at n_i
//! samples per pixel has a squared error σ_i²/n_i (summed over pixels and channels) and
//! costs f_i + c_i n_i seconds (f_i its preparation: silhouette search, guiding). A short
//! pilot measures σ_i and c_i on this scene and this direction, and the budget is split
//! to minimise the total squared error at the total time (or the time at the error):
//! n_i ∝ σ_i/√c_i. Rounds follow: each draws half of what the current estimate still asks
//! for and re-estimates σ_i from every batch so far, since heavy tails make a small pilot
//! underestimate σ_i; the last draws the rest. A term's image is the sample-weighted
//! mean of its batches, each with its own random numbers.
//!
//! Within a pixel-driven term that honours [`Context::pixel_spp`] (the interior), the
//! same rule holds across pixels: pixel k gets n̄ s_k samples with the shape s_k ∝ σ_k
//! (the pilot's per-pixel spread, smoothed over 5×5 pixels and floored), which on a
//! translated sphere puts the samples where the shading derivative is large: near the
//! silhouette and on the lit side. The shape is fixed from the pilot, whose samples then
//! serve only the estimate of σ (a pixel's weight must not depend on its own samples).
//!
//! A term's budget is set through the context's spp ([`Context::spp`]): the interior term
//! traces spp paths per pixel, the boundary terms scale theirs by [`crate::Budget::PerSpp`].
//! A term whose budget ignores spp (a [`crate::Budget::PerPixel`]) gains nothing from more.
//! The split depends on measured times, so two runs with one seed may split differently.

mod gradient;

use std::sync::Arc;
use std::time::{Duration, Instant};

pub use gradient::gradient_auto;

use crate::coefficients;
use crate::driver::{add_image, run_image, DerivativeImage, TermReport};
use crate::term::{Context, DerivativeTerm};

/// What the allocation aims for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Goal {
    /// The whole call (pilot, preparations, samples) should take about this many seconds.
    Seconds(f64),
    /// The derivative image's relative RMSE (‖D − D_true‖ / ‖D_true‖ over all pixels and
    /// channels, as [`crate::validate::relative_rmse`] measures it against a reference)
    /// should be about this, as predicted from the batches' spread.
    RelativeError(f64),
}

/// Settings of [`derivative_image_auto`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllocationSettings {
    /// What to aim for.
    pub goal: Goal,
    /// Samples per pixel of each pilot batch, per term.
    pub pilot_spp: u32,
    /// Independent pilot batches per term (at least 2: their spread is the variance).
    pub pilot_batches: u32,
    /// No term gets more samples per pixel (on average over the pixels) than this.
    pub max_spp: u32,
    /// Spread the samples of terms that honour [`Context::pixel_spp`] over pixels by
    /// their variance.
    pub adaptive_pixels: bool,
}

impl Default for AllocationSettings {
    /// A relative error of 0.05 from four pilot batches of 2 spp each, adaptive over pixels.
    fn default() -> Self {
        AllocationSettings { goal: Goal::RelativeError(0.05), pilot_spp: 2, pilot_batches: 4, max_spp: 1 << 16, adaptive_pixels: true }
    }
}

/// One term's figures and its share of the budget.
#[derive(Clone, Debug, PartialEq)]
pub struct TermPlan {
    /// The term's name.
    pub name: String,
    /// Whether the planner prepared it (a skipped term has no samples and no error).
    pub ran: bool,
    /// Whether its samples were spread over pixels by their variance.
    pub adaptive: bool,
    /// Seconds of one preparation (f_i).
    pub prepare_seconds: f64,
    /// Seconds per sample per pixel (c_i).
    pub seconds_per_spp: f64,
    /// Squared error of the term's image at one sample per pixel on average, summed over
    /// pixels and channels (σ_i²); at n samples per pixel it is this over n.
    pub variance_per_spp: f64,
    /// Samples per pixel the pilot drew (all batches).
    pub pilot_spp: u32,
    /// Samples per pixel (mean over the pixels) in the term's image.
    pub spp: f64,
}

impl TermPlan {
    /// The plan of a term the planner skipped: no samples, no error.
    pub(crate) fn skipped(name: &str) -> TermPlan {
        TermPlan {
            name: name.to_string(),
            ran: false,
            adaptive: false,
            prepare_seconds: 0.0,
            seconds_per_spp: 0.0,
            variance_per_spp: 0.0,
            pilot_spp: 0,
            spp: 0.0,
        }
    }

    /// The term's predicted squared error at its allocated spp.
    pub fn predicted_variance(&self) -> f64 {
        if self.ran && self.spp > 0.0 {
            self.variance_per_spp / self.spp
        } else {
            0.0
        }
    }
}

/// The split chosen by [`derivative_image_auto`], with the figures behind it.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    /// One plan per term, in the order of the term list.
    pub terms: Vec<TermPlan>,
    /// Estimated Σ |D_true|² over pixels and channels (the denominator of the relative
    /// error), from the terms' images with their noise subtracted.
    pub signal: f64,
    /// The relative error the batches' spread predicts for the result.
    pub predicted_error: f64,
    /// Wall time of the pilot (all terms, all batches).
    pub pilot_seconds: f64,
}

impl Allocation {
    /// One line per term for reports: spp, its share of the predicted error and its cost.
    pub fn lines(&self) -> Vec<String> {
        let total: f64 = self.terms.iter().map(TermPlan::predicted_variance).sum();
        self.terms
            .iter()
            .map(|t| {
                if !t.ran {
                    return format!("{:<10} skipped by the planner", t.name);
                }
                let share = if total > 0.0 { t.predicted_variance() / total } else { 0.0 };
                format!(
                    "{:<10} {:>7.1} spp{} ({:>3.0}% of the error², {:.2e} s/spp, σ² {:.3e}, prepare {:.3} s)",
                    t.name,
                    t.spp,
                    if t.adaptive { " mean, adaptive per pixel" } else { "" },
                    100.0 * share,
                    t.seconds_per_spp,
                    t.variance_per_spp,
                    t.prepare_seconds
                )
            })
            .collect()
    }
}

/// The seed of batch `batch` (every batch has its own random numbers).
pub(crate) fn batch_seed(seed: u64, batch: u32) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(batch as u64 + 1).rotate_left(17)
}

/// What one run of one term produced.
struct Run {
    image: Vec<[f64; 3]>,
    prepare: Duration,
    sampling: Duration,
    rejected: u64,
    summary: String,
}

/// Prepare `term` in `ctx` and evaluate its image, or `None` when the planner skips it.
fn run_term(ctx: &Context<'_>, term: &dyn DerivativeTerm, pixels: usize, direction: &(dyn Fn(u32) -> f64 + Sync)) -> Option<Run> {
    let start = Instant::now();
    let prepared = term.prepare(ctx)?;
    let prepare = start.elapsed();
    let (image, rejected) = run_image(prepared.as_ref(), pixels, direction);
    Some(Run { image, prepare, sampling: start.elapsed() - prepare, rejected, summary: prepared.summary() })
}

/// One term's batches, as sums weighted by each pixel's sample count (batches may differ
/// in size, and adaptive ones from pixel to pixel).
struct Batches {
    /// Σ_b n_bk D_bk per pixel k and channel.
    weighted: Vec<[f64; 3]>,
    /// Σ_b n_bk D_bk² per pixel and channel.
    weighted_squares: Vec<[f64; 3]>,
    /// Σ_b n_bk per pixel.
    samples: Vec<f64>,
    /// Number of batches.
    count: u32,
    /// Time of the batches kept and of any dropped (the pilot of an adaptive term).
    prepare: Duration,
    prepares: u32,
    sampling: Duration,
    sampled_spp: f64,
    rejected: u64,
    summary: String,
}

impl Batches {
    fn new(pixels: usize) -> Batches {
        Batches {
            weighted: vec![[0.0; 3]; pixels],
            weighted_squares: vec![[0.0; 3]; pixels],
            samples: vec![0.0; pixels],
            count: 0,
            prepare: Duration::ZERO,
            prepares: 0,
            sampling: Duration::ZERO,
            sampled_spp: 0.0,
            rejected: 0,
            summary: String::new(),
        }
    }

    /// Add a batch drawn with `map[k]` samples in pixel k, or `spp` everywhere.
    fn add(&mut self, run: Run, spp: u32, map: Option<&[u32]>) {
        for (k, d) in run.image.iter().enumerate() {
            let n = map.map_or(spp, |m| m[k]) as f64;
            for c in 0..3 {
                self.weighted[k][c] += n * d[c];
                self.weighted_squares[k][c] += n * d[c] * d[c];
            }
            self.samples[k] += n;
        }
        let mean = map.map_or(spp as f64, |m| m.iter().map(|&n| n as f64).sum::<f64>() / m.len().max(1) as f64);
        self.count += 1;
        self.prepare += run.prepare;
        self.prepares += 1;
        self.sampling += run.sampling;
        self.sampled_spp += mean;
        self.rejected += run.rejected;
        self.summary = run.summary;
    }

    /// Drop the images, keeping the times (they stay in the cost figures).
    fn forget_images(&mut self) {
        let pixels = self.samples.len();
        self.weighted = vec![[0.0; 3]; pixels];
        self.weighted_squares = vec![[0.0; 3]; pixels];
        self.samples = vec![0.0; pixels];
        self.count = 0;
    }

    /// Mean samples per pixel of the images kept.
    fn spp(&self) -> f64 {
        self.samples.iter().sum::<f64>() / self.samples.len().max(1) as f64
    }

    /// The sample-weighted mean of the batches: the term's image.
    fn mean(&self) -> Vec<[f64; 3]> {
        self.weighted.iter().zip(&self.samples).map(|(w, &n)| if n > 0.0 { w.map(|v| v / n) } else { [0.0; 3] }).collect()
    }

    /// σ_k² per pixel (channels summed): the variance of a one-sample estimate in pixel
    /// k. With batch values D_bk of n_bk samples (variance σ_k²/n_bk) about their
    /// weighted mean D̄_k, E Σ_b n_bk (D_bk − D̄_k)² = σ_k² (B − 1), and
    /// Σ_b n_bk (D_bk − D̄_k)² = Σ_b n_bk D_bk² − N_k D̄_k².
    fn pixel_variances(&self) -> Vec<f64> {
        let b = self.count.max(2) as f64 - 1.0;
        self.weighted
            .iter()
            .zip(&self.weighted_squares)
            .zip(&self.samples)
            .map(|((w, q), &n)| if n > 0.0 { (0..3).map(|c| (q[c] - w[c] * w[c] / n).max(0.0)).sum::<f64>() / b } else { 0.0 })
            .collect()
    }

    /// σ² of the term at one sample per pixel on average, for samples spread by `shape`
    /// (mean 1; `None`: uniform): Σ_k σ_k² / s_k.
    fn variance_per_spp(&self, shape: Option<&[f64]>) -> f64 {
        if self.count < 2 {
            return 0.0;
        }
        let v = self.pixel_variances();
        match shape {
            Some(s) => v.iter().zip(s).map(|(v, s)| v / s).sum(),
            None => v.iter().sum(),
        }
    }
}

/// The per-pixel shape s_k ∝ σ_k (mean 1) from per-pixel variances: averaged over
/// (2 [`SHAPE_RADIUS`] + 1)² pixels (a few batches see a rare large sample in one pixel
/// only, and its neighbours are as likely to have one) and floored at [`SHAPE_FLOOR`] of
/// the mean σ, so that no pixel is starved.
fn pixel_shape(variances: &[f64], width: usize, height: usize) -> Vec<f64> {
    let mut smooth = vec![0.0; variances.len()];
    for y in 0..height {
        for x in 0..width {
            let (mut sum, mut n) = (0.0, 0.0);
            for yy in y.saturating_sub(SHAPE_RADIUS)..(y + SHAPE_RADIUS + 1).min(height) {
                for xx in x.saturating_sub(SHAPE_RADIUS)..(x + SHAPE_RADIUS + 1).min(width) {
                    sum += variances[yy * width + xx];
                    n += 1.0;
                }
            }
            smooth[y * width + x] = (sum / n).sqrt();
        }
    }
    let mean = smooth.iter().sum::<f64>() / smooth.len().max(1) as f64;
    if !(mean > 0.0 && mean.is_finite()) {
        return vec![1.0; variances.len()];
    }
    let floored: Vec<f64> = smooth.iter().map(|s| s.max(SHAPE_FLOOR * mean)).collect();
    let norm = floored.iter().sum::<f64>() / floored.len() as f64;
    floored.iter().map(|s| s / norm).collect()
}

/// The least σ a pixel's shape assumes, as a fraction of the mean: a pixel whose pilot saw
/// no large sample still gets about this share of the mean budget, which bounds what a
/// rare large sample there costs. On the translated grid sphere (4 seeds each, FD
/// reference), floors of 0.1 / 0.15 / 0.25 took 2.1–8.4 / 2.1–4.9 / 2.2–3.8 s for the
/// same error: lower floors win on average and lose badly when the pilot misses a tail.
const SHAPE_FLOOR: f64 = 0.25;

/// Half-width in pixels of the window the per-pixel variances are averaged over.
const SHAPE_RADIUS: usize = 2;

/// Samples per pixel for `mean_spp` on average spread by `shape` (≥ 1 each).
fn pixel_map(shape: &[f64], mean_spp: u32) -> Vec<u32> {
    shape.iter().map(|s| ((s * mean_spp as f64).round() as u32).max(1)).collect()
}

/// Samples per pixel per term minimising Σ σ_i²/n_i under the goal (M53), with every
/// n_i at least what it has drawn (those samples are spent) and at most `max_spp`.
/// `sampling_seconds` is the time for samples when the goal is a time (samples drawn so
/// far included, overheads excluded).
fn split(plans: &[TermPlan], goal: Goal, signal: f64, sampling_seconds: f64, max_spp: u32) -> Vec<f64> {
    let active: Vec<usize> = (0..plans.len()).filter(|&i| plans[i].ran && plans[i].variance_per_spp > 0.0).collect();
    let mut fixed = vec![false; plans.len()];
    let mut n: Vec<f64> = plans.iter().map(|p| p.spp).collect();
    loop {
        let free: Vec<usize> = active.iter().copied().filter(|&i| !fixed[i]).collect();
        if free.is_empty() {
            break;
        }
        let weight = |i: usize| plans[i].variance_per_spp.sqrt() * plans[i].seconds_per_spp.max(1e-12).sqrt();
        let sum_weight: f64 = free.iter().map(|&i| weight(i)).sum();
        // Time for the free terms' samples: from the goal, less what the fixed ones take.
        let free_seconds = match goal {
            Goal::Seconds(_) => {
                sampling_seconds - active.iter().filter(|&&i| fixed[i]).map(|&i| plans[i].seconds_per_spp * n[i]).sum::<f64>()
            }
            Goal::RelativeError(e) => {
                let left = e * e * signal - active.iter().filter(|&&i| fixed[i]).map(|&i| plans[i].variance_per_spp / n[i]).sum::<f64>();
                if left <= 0.0 {
                    f64::INFINITY
                } else {
                    sum_weight * sum_weight / left
                }
            }
        };
        let mut changed = false;
        for &i in &free {
            let ideal =
                free_seconds.max(0.0) * plans[i].variance_per_spp.sqrt() / (plans[i].seconds_per_spp.max(1e-12).sqrt() * sum_weight);
            let floor = plans[i].spp;
            let ceiling = (max_spp as f64).max(plans[i].spp);
            n[i] = ideal.clamp(floor, ceiling);
            if ideal <= floor || ideal >= ceiling {
                fixed[i] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    n
}

/// The samples per pixel each term should reach, by (M53), after `elapsed` seconds of the
/// call: for a time goal, what is left of it goes to samples (the samples drawn so far count,
/// the overheads and one more preparation per term that still samples do not).
pub(crate) fn round_targets(plans: &[TermPlan], settings: &AllocationSettings, signal: f64, elapsed: f64) -> Vec<f64> {
    let sampling_seconds = match settings.goal {
        Goal::Seconds(t) => {
            let drawn: f64 = plans.iter().map(|p| p.seconds_per_spp * p.spp).sum();
            let prepares: f64 = plans.iter().filter(|p| p.ran && p.variance_per_spp > 0.0).map(|p| p.prepare_seconds).sum();
            t - (elapsed - drawn) - prepares
        }
        Goal::RelativeError(_) => 0.0,
    };
    split(plans, settings.goal, signal, sampling_seconds, settings.max_spp)
}

/// The size of a term's next batch in a round: half of what it still misses (at least
/// `pilot_spp`), all of it in the last round, or `None` when the remainder is not worth
/// another preparation and another round.
pub(crate) fn next_batch(target: f64, drawn: f64, last: bool, pilot_spp: u32) -> Option<u32> {
    let missing = (target - drawn).max(0.0);
    if missing < 0.5 || (!last && missing < drawn / 8.0) {
        return None;
    }
    Some(if last { missing.round() as u32 } else { ((missing / 2.0).ceil() as u32).max(pilot_spp) }.max(1))
}

/// Σ |D_true|² from the squared norm `raw` of the estimated mean and the mean's own noise
/// (kept at least a tenth of `raw`, so a noisy pilot cannot make it vanish).
pub(crate) fn signal_less_noise(raw: f64, noise: f64) -> f64 {
    (raw - noise).max(0.1 * raw)
}

/// Rounds after the pilot (see the module docs).
pub(crate) const ROUNDS: u32 = 3;

/// The derivative image of [`crate::derivative_image`], with each term's samples per pixel
/// (and, for terms that honour [`Context::pixel_spp`], each pixel's) chosen from batches
/// of the term to meet `settings.goal` at the least time, or the least error in the
/// time, instead of the context's spp. Returns the image (its reports sum all batches)
/// and the allocation.
pub fn derivative_image_auto(
    ctx: &Context<'_>,
    terms: &[Arc<dyn DerivativeTerm>],
    direction: &(dyn Fn(u32) -> f64 + Sync),
    settings: &AllocationSettings,
) -> (DerivativeImage, Allocation) {
    coefficients::with_coefficient_direction(ctx, direction, |d| derivative_image_auto_of(ctx, terms, d, settings))
}

/// A term's batches and, for an adaptive term, its pixel shape and the pilot's σ².
struct TermState {
    batches: Batches,
    shape: Option<Vec<f64>>,
    pilot_variance: f64,
}

impl TermState {
    fn plan(&self, name: &str) -> TermPlan {
        let b = &self.batches;
        let variance = if b.count >= 2 { b.variance_per_spp(self.shape.as_deref()) } else { self.pilot_variance };
        TermPlan {
            name: name.to_string(),
            ran: true,
            adaptive: self.shape.is_some(),
            prepare_seconds: b.prepare.as_secs_f64() / b.prepares.max(1) as f64,
            seconds_per_spp: b.sampling.as_secs_f64() / b.sampled_spp.max(1e-9),
            variance_per_spp: variance,
            pilot_spp: 0,
            spp: b.spp(),
        }
    }
}

fn plans_of(terms: &[Arc<dyn DerivativeTerm>], states: &[Option<TermState>]) -> Vec<TermPlan> {
    terms
        .iter()
        .zip(states)
        .map(|(term, st)| match st {
            Some(st) => st.plan(term.name()),
            None => TermPlan::skipped(term.name()),
        })
        .collect()
}

/// Σ |D_true|² estimated from the terms' current means, less their own noise (terms with
/// no image yet are left out).
fn signal_of(states: &[Option<TermState>], plans: &[TermPlan], pixels: usize, pilot_means: &[Option<Vec<[f64; 3]>>]) -> f64 {
    let mut total = vec![[0.0f64; 3]; pixels];
    let mut noise = 0.0;
    for ((st, plan), pilot) in states.iter().zip(plans).zip(pilot_means) {
        let Some(st) = st else { continue };
        if st.batches.count > 0 {
            add_image(&mut total, &st.batches.mean());
            noise += plan.predicted_variance();
        } else if let Some(m) = pilot {
            add_image(&mut total, m);
            noise += st.pilot_variance / st.batches.sampled_spp.max(1e-9);
        }
    }
    let raw: f64 = total.iter().map(|p| p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sum();
    signal_less_noise(raw, noise)
}

fn derivative_image_auto_of(
    ctx: &Context<'_>,
    terms: &[Arc<dyn DerivativeTerm>],
    direction: &(dyn Fn(u32) -> f64 + Sync),
    settings: &AllocationSettings,
) -> (DerivativeImage, Allocation) {
    let start = Instant::now();
    let (w, h) = (ctx.scene.film.width, ctx.scene.film.height);
    let pixels = w * h;
    let pilot_batches = settings.pilot_batches.max(2);
    let pilot_spp = settings.pilot_spp.max(1);
    let ctx = Context { forward: None, pixel_spp: None, ..*ctx };
    let mut next_seed = 0u32;
    let mut run_batch = |term: &dyn DerivativeTerm, spp: u32, map: Option<&[u32]>| {
        next_seed += 1;
        let batch_ctx = Context { spp, seed: batch_seed(ctx.seed, next_seed), pixel_spp: map, ..ctx };
        run_term(&batch_ctx, term, pixels, direction)
    };

    // Pilot: every term, `pilot_batches` independent images at `pilot_spp`. An adaptive
    // term keeps only the pilot's times, σ² and shape; its image starts afresh.
    let mut states: Vec<Option<TermState>> = Vec::new();
    let mut pilot_means: Vec<Option<Vec<[f64; 3]>>> = Vec::new();
    for term in terms {
        let mut b = Batches::new(pixels);
        for _ in 0..pilot_batches {
            match run_batch(term.as_ref(), pilot_spp, None) {
                Some(run) => b.add(run, pilot_spp, None),
                None => break,
            }
        }
        if b.count < pilot_batches {
            states.push(None);
            pilot_means.push(None);
            continue;
        }
        if settings.adaptive_pixels && term.honours_pixel_spp() && pixels > 1 {
            let shape = pixel_shape(&b.pixel_variances(), w, h);
            let pilot_variance = b.variance_per_spp(Some(&shape));
            pilot_means.push(Some(b.mean()));
            b.forget_images();
            states.push(Some(TermState { batches: b, shape: Some(shape), pilot_variance }));
        } else {
            pilot_means.push(None);
            states.push(Some(TermState { batches: b, shape: None, pilot_variance: 0.0 }));
        }
    }
    let pilot_seconds = start.elapsed().as_secs_f64();

    for round in 0..ROUNDS {
        let plans = plans_of(terms, &states);
        let signal = signal_of(&states, &plans, pixels, &pilot_means);
        let target = round_targets(&plans, settings, signal, start.elapsed().as_secs_f64());
        let last = round + 1 == ROUNDS;
        let mut ran_any = false;
        for ((term, st), (plan, n)) in terms.iter().zip(states.iter_mut()).zip(plans.iter().zip(&target)) {
            let Some(st) = st else { continue };
            let Some(spp) = next_batch(*n, plan.spp, last, pilot_spp) else { continue };
            let map = st.shape.as_ref().map(|s| pixel_map(s, spp));
            if let Some(run) = run_batch(term.as_ref(), spp, map.as_deref()) {
                st.batches.add(run, spp, map.as_deref());
                ran_any = true;
            }
        }
        if !ran_any {
            break;
        }
    }

    let mut plans = plans_of(terms, &states);
    plans.iter_mut().filter(|p| p.ran).for_each(|p| p.pilot_spp = pilot_spp * pilot_batches);
    let signal = signal_of(&states, &plans, pixels, &pilot_means);
    let mut total = vec![[0.0f64; 3]; pixels];
    let mut per_term = Vec::new();
    let mut reports = Vec::new();
    for ((plan, st), pilot) in plans.iter().zip(&states).zip(pilot_means) {
        let Some(st) = st else {
            reports.push(TermReport {
                name: plan.name.clone(),
                ran: false,
                summary: "skipped by the planner".into(),
                time: Duration::ZERO,
                rejected: 0,
            });
            continue;
        };
        let b = &st.batches;
        // An adaptive term that never ran past its pilot keeps the pilot's image.
        let image = if b.count == 0 { pilot.unwrap_or_else(|| vec![[0.0; 3]; pixels]) } else { b.mean() };
        add_image(&mut total, &image);
        reports.push(TermReport {
            name: plan.name.clone(),
            ran: true,
            summary: format!(
                "{:.1} spp in {} batches{}: {}",
                b.spp(),
                b.count,
                if st.shape.is_some() { " adaptive per pixel" } else { "" },
                b.summary
            ),
            time: b.prepare + b.sampling,
            rejected: b.rejected,
        });
        per_term.push((plan.name.clone(), image));
    }
    let predicted: f64 = plans.iter().map(TermPlan::predicted_variance).sum();
    let allocation = Allocation { terms: plans, signal, predicted_error: (predicted / signal).sqrt(), pilot_seconds };
    (DerivativeImage { width: w, height: h, pixels: total, per_term, reports }, allocation)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(name: &str, variance: f64, cost: f64, pilot: u32) -> TermPlan {
        TermPlan {
            name: name.into(),
            ran: true,
            adaptive: false,
            prepare_seconds: 0.0,
            seconds_per_spp: cost,
            variance_per_spp: variance,
            pilot_spp: pilot,
            spp: pilot as f64,
        }
    }

    #[test]
    fn the_split_is_proportional_to_sigma_over_root_cost() {
        // σ = 4, 1 and c = 1, 4: n ∝ 4 and 0.5, i.e. 8 : 1.
        let plans = [plan("a", 16.0, 1.0, 1), plan("b", 1.0, 4.0, 1)];
        let n = split(&plans, Goal::Seconds(0.0), 1.0, 1200.0, 1 << 20);
        // Σ c n = 1200: 8k + 4k = 1200 → k = 100.
        assert_eq!(n.iter().map(|v| v.round() as u32).collect::<Vec<_>>(), vec![800, 100]);
        // Error goal: E² = (Σ σ√c)²/T → T = (4 + 2)² / (e² S).
        let n = split(&plans, Goal::RelativeError(0.1), 36.0 / 1200.0 * 100.0, 0.0, 1 << 20);
        assert_eq!(n.iter().map(|v| v.round() as u32).collect::<Vec<_>>(), vec![800, 100]);
    }

    #[test]
    fn terms_below_their_pilot_keep_it_and_the_rest_share_the_remainder() {
        // b alone would get 100 spp but has drawn 150 already (600 s): a gets the other 600.
        let plans = [plan("a", 16.0, 1.0, 1), plan("b", 1.0, 4.0, 150)];
        let n = split(&plans, Goal::Seconds(0.0), 1.0, 1200.0, 1 << 20);
        assert_eq!(n.iter().map(|v| v.round() as u32).collect::<Vec<_>>(), vec![600, 150]);
        // A term without variance stays at its pilot.
        let plans = [plan("a", 16.0, 1.0, 1), plan("b", 0.0, 4.0, 8)];
        assert_eq!(split(&plans, Goal::Seconds(0.0), 1.0, 100.0, 1 << 20)[1], 8.0);
        // The ceiling holds.
        assert_eq!(split(&plans, Goal::Seconds(0.0), 1.0, 1e9, 64)[0], 64.0);
    }
}
