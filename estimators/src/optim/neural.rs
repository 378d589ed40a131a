//! Multi-view inverse rendering of a neural SDF ([`NeuralSdf`]): the loop of
//! [`super::inverse`] with the network's weights in place of grid values
//! (docs/reconstruction.md#neural-representation).
//!
//! Each iteration renders a batch of views, forms the (pyramid) L2 adjoint, and runs the
//! same derivative terms as for a grid: the interior replay, the primary and the
//! secondary term scatter ∂Loss/∂w for every weight into one gradient buffer, through the
//! network's parameter stencil. An eikonal regularizer on random points of the domain
//! keeps |∇φ| near one ([`eikonal_term`]); Adam steps the feature grids and the MLP with
//! their own rates. There is no coarse-to-fine schedule and no redistancing: the
//! multiresolution encoding is the coarse-to-fine, and the eikonal term replaces the
//! redistance. Streams are keyed by (seed, iteration, view, purpose) as in the grid loop,
//! and a [`Checkpoint`] holds the whole state, so a resumed run repeats the uninterrupted
//! one bit for bit.

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use isopath_render::sampler::mix64;
use isopath_render::shape::{Geometry, Shape};
use isopath_render::Image;
use isopath_sdf::rng::SplitMix64;
use isopath_sdf::{Aabb, ImplicitSurface, NeuralSdf, Stencil};

use super::checkpoint::Checkpoint;
use super::inverse::{batch_gradient, render_against_target, stream_seed};
use super::share::{Alone, ViewShare};
use super::{views, Adam, Settings, StepReport, View};

/// What steers a neural optimization beyond the shared [`Settings`] (of which it reads
/// `iterations`, `batch`, `spp`, `render_spp`, `seed`, `lr.decay`, `warmup`, `terms`,
/// `clip` and `loss_levels`; the grid's stages, rates per resolution, redistancing,
/// Laplacian, smoothing and box margin do not apply).
#[derive(Clone, Debug)]
pub struct NeuralSettings {
    /// Learning rate of the MLP's weights at iteration 0 (decays as 1/(1 + decay·i)).
    pub lr: f64,
    /// Learning rate of the feature grids, relative to `lr`.
    pub feature_lr_scale: f64,
    /// Weight of the eikonal regularizer w·mean((|∇φ| − 1)²) (0: off).
    pub eikonal: f64,
    /// Random points of the domain the eikonal term is evaluated at, per iteration.
    pub eikonal_points: usize,
}

impl Default for NeuralSettings {
    fn default() -> Self {
        NeuralSettings { lr: 5e-3, feature_lr_scale: 4.0, eikonal: 0.1, eikonal_points: 512 }
    }
}

impl NeuralSettings {
    /// Check the settings; the message says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.lr > 0.0 && self.lr.is_finite() && self.feature_lr_scale > 0.0 && self.feature_lr_scale.is_finite()) {
            return Err("the neural learning rates must be positive".into());
        }
        if !(self.eikonal >= 0.0 && self.eikonal.is_finite()) {
            return Err("the eikonal weight must be non-negative".into());
        }
        Ok(())
    }
}

/// The eikonal regularizer w·(1/N) Σ_i (|∇φ(x_i)| − 1)² over `points` uniform points of
/// the domain drawn from `seed`, and its gradient with respect to the weights added to
/// `grad`: ∂/∂w_j = (2w/N) Σ_i (|∇φ| − 1) n_i·∂∇φ(x_i)/∂w_j, from the parameter stencil.
/// Returns the regularizer's value.
pub fn eikonal_term(net: &NeuralSdf, weight: f64, points: usize, seed: u64, grad: &mut [f64]) -> f64 {
    if weight == 0.0 || points == 0 {
        return 0.0;
    }
    let d = net.domain();
    let mut rng = SplitMix64::new(seed);
    let mut st = Stencil::new();
    let mut total = 0.0;
    let scale = weight / points as f64;
    for _ in 0..points {
        let x = d.min + DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * d.size();
        let (_, g) = net.value_grad(x);
        let len = g.length();
        if len < 1e-12 {
            continue;
        }
        total += (len - 1.0).powi(2) * scale;
        let k = 2.0 * scale * (len - 1.0) / len;
        net.param_stencil(x, &mut st);
        for e in st.as_slice() {
            grad[e.index] += k * g.dot(e.grad);
        }
    }
    total
}

/// A running neural optimization.
pub struct NeuralOptimizer {
    views: Vec<View>,
    shape: usize,
    settings: Settings,
    neural: NeuralSettings,
    net: NeuralSdf,
    /// Adam of the feature grids and of the MLP (they step together).
    adam: (Adam, Adam),
    iteration: usize,
    losses: Vec<f64>,
}

/// The neural layout of a [`Checkpoint`]: resolution (weights, 1, 1), the domain's
/// corners in the first six placement entries.
fn domain_array(d: &Aabb) -> [f64; 12] {
    let mut p = [0.0; 12];
    p[..3].copy_from_slice(&d.min.to_array());
    p[3..6].copy_from_slice(&d.max.to_array());
    p
}

impl NeuralOptimizer {
    /// Start from `initial`; shape `shape` of every view's scene is the one optimized.
    pub fn new(views: Vec<View>, shape: usize, initial: NeuralSdf, settings: Settings, neural: NeuralSettings) -> Result<Self, String> {
        super::inverse::check_views(&views, shape, &settings)?;
        neural.validate()?;
        if settings.albedo.is_some() || settings.environment.is_some() || !settings.params.is_empty() {
            return Err("an albedo grid, an environment map or named parameters are optimized with grid shapes only".into());
        }
        let split = initial.feature_params().end;
        let adam = Self::fresh_adam(&settings, split, initial.param_count() - split);
        Ok(NeuralOptimizer { views, shape, settings, neural, net: initial, adam, iteration: 0, losses: Vec::new() })
    }

    fn fresh_adam(settings: &Settings, features: usize, mlp: usize) -> (Adam, Adam) {
        let mut a = (Adam::new(features), Adam::new(mlp));
        a.0.clip = settings.clip;
        a.1.clip = settings.clip;
        a
    }

    /// Resume from a checkpoint written by [`NeuralOptimizer::checkpoint`] of a network of
    /// the same architecture and domain as `like` (whose weights are replaced).
    pub fn resume(
        views: Vec<View>,
        shape: usize,
        like: NeuralSdf,
        settings: Settings,
        neural: NeuralSettings,
        ckpt: Checkpoint,
    ) -> Result<Self, String> {
        let n = like.param_count();
        if ckpt.res != [n, 1, 1] || ckpt.placement != domain_array(&like.domain()) {
            return Err(format!(
                "the checkpoint holds another network (resolution {:?}, expected [{n}, 1, 1] and the same domain)",
                ckpt.res
            ));
        }
        if ckpt.seed != settings.seed {
            return Err(format!("the checkpoint was written with seed {}, not {}", ckpt.seed, settings.seed));
        }
        if ckpt.losses.len() != ckpt.iteration as usize {
            return Err("the checkpoint's loss history does not match its iteration count".into());
        }
        let mut opt = Self::new(views, shape, like.with_params(ckpt.values)?, settings, neural)?;
        let split = opt.net.feature_params().end;
        let (m, v) = (ckpt.adam_m, ckpt.adam_v);
        opt.adam.0.restore(m[..split].to_vec(), v[..split].to_vec(), ckpt.adam_step);
        opt.adam.1.restore(m[split..].to_vec(), v[split..].to_vec(), ckpt.adam_step);
        opt.iteration = ckpt.iteration as usize;
        opt.losses = ckpt.losses;
        Ok(opt)
    }

    /// The whole state.
    pub fn checkpoint(&self) -> Checkpoint {
        let (m0, v0) = self.adam.0.moments();
        let (m1, v1) = self.adam.1.moments();
        Checkpoint {
            iteration: self.iteration as u64,
            seed: self.settings.seed,
            res: [self.net.param_count(), 1, 1],
            placement: domain_array(&self.net.domain()),
            values: self.net.params().to_vec(),
            adam_m: [m0, m1].concat(),
            adam_v: [v0, v1].concat(),
            adam_step: self.adam.1.steps(),
            losses: self.losses.clone(),
            groups: Vec::new(),
        }
    }

    /// The current network.
    pub fn network(&self) -> &NeuralSdf {
        &self.net
    }

    /// Iterations completed.
    pub fn iteration(&self) -> usize {
        self.iteration
    }

    /// Whether all iterations are done.
    pub fn done(&self) -> bool {
        self.iteration >= self.settings.iterations
    }

    /// Loss per completed iteration.
    pub fn losses(&self) -> &[f64] {
        &self.losses
    }

    /// The views.
    pub fn views(&self) -> &[View] {
        &self.views
    }

    /// The learning rate of the MLP at iteration `i` (decay and warm-up of the settings).
    pub fn lr_at(&self, i: usize) -> f64 {
        let s = &self.settings;
        let ramp = if s.warmup == 0 { 1.0 } else { ((i + 1) as f64 / s.warmup as f64).min(1.0) };
        self.neural.lr / (1.0 + s.lr.decay * i as f64) * ramp
    }

    fn current_shape(&self) -> Shape {
        Shape::new(Geometry::Implicit { surface: Arc::new(self.net.clone()), sphere: None }, 0)
    }

    /// Render every view at the current network (`spp` samples, fixed seeds) with its L2
    /// loss.
    pub fn render_views(&self, spp: u32) -> Vec<(Image, f64)> {
        let built = self.current_shape();
        (0..self.views.len())
            .map(|v| render_against_target(&self.views, self.shape, &built, Default::default(), self.settings.seed, v, spp))
            .collect()
    }

    /// Mean L2 loss over all views.
    pub fn full_loss(&self, spp: u32) -> f64 {
        self.render_views(spp).iter().map(|r| r.1).sum::<f64>() / self.views.len() as f64
    }

    /// One iteration in this process alone.
    pub fn step(&mut self) -> StepReport {
        self.step_shared(&Alone).expect("a single process shares nothing")
    }

    /// One iteration whose views are divided among processes by `share` (as
    /// [`super::Optimizer::step_shared`]).
    pub fn step_shared(&mut self, share: &dyn ViewShare) -> Result<StepReport, String> {
        let start = Instant::now();
        let s = &self.settings;
        let i = self.iteration;
        let batch = views::batch(self.views.len(), s.batch, i, s.seed);
        let surface: Arc<dyn ImplicitSurface> = Arc::new(self.net.clone());
        let (mut g, loss_sum, rejected) = batch_gradient(&self.views, self.shape, surface, Default::default(), s, i, &batch, share)?;
        let eik_seed = mix64(stream_seed(s.seed, i, usize::MAX, 4));
        let regularizer = eikonal_term(&self.net, self.neural.eikonal, self.neural.eikonal_points, eik_seed, &mut g);
        let lr = self.lr_at(i);
        let split = self.net.feature_params().end;
        let mut params = self.net.params().to_vec();
        let (features, mlp) = params.split_at_mut(split);
        self.adam.0.step(features, &g[..split], lr * self.neural.feature_lr_scale);
        self.adam.1.step(mlp, &g[split..], lr);
        self.net = self.net.with_params(params)?;
        let loss = loss_sum / batch.len() as f64;
        self.losses.push(loss);
        self.iteration += 1;
        Ok(StepReport {
            iteration: i,
            loss,
            regularizer,
            lr,
            res: 0,
            views: batch,
            upsampled: false,
            redistanced: false,
            rejected,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}
