//! Neural implicit surfaces: φ(x) = φ_base(x) + y(e(x); w), a fixed base surface plus a
//! network residual whose weights w are the surface's parameters (docs/math.md (M50)–(M52),
//! docs/architecture.md#neural-implicit-surfaces).
//!
//! * e(x): a multiresolution stack of dense feature grids read as C² cubic B-splines
//!   ([`encoding`]); y: a softplus MLP ([`mlp`]). Both are smooth, so ∇φ and the Hessian
//!   exist everywhere, as the boundary terms and the interior replay require.
//! * The parameter derivatives ∂φ/∂w and ∂∇φ/∂w at a point come from one reverse pass
//!   carrying a 4-vector adjoint ([`mlp::Mlp::backward_stencil`]) and go out as a
//!   [`Stencil`] like a grid's: every weight of the network and the 64 taps × F features
//!   of each level. The estimators need nothing else: the same interior replay, primary
//!   and secondary terms run unchanged and scatter into the same gradient buffer.
//! * Range bounds over a box: interval arithmetic through the network from the feature
//!   grids' convex-hull bounds ([`encoding::feature_bounds`], [`mlp::Mlp::bounds`]) for φ
//!   and for each component of ∇φ; the value bound is met with the centred form
//!   φ(m) ± L·r, ψ_c = ∇φ·(c − x) is bounded by the interval dot product, and ray queries
//!   walk bricks with per-brick φ and |∇φ| bounds ([`trace`]). All are sound (property
//!   tests in `sdf/tests/neural.rs`); no curvature bound is claimed.
//!
//! Weights are stored as f32 (one flat vector: the feature levels, then each layer's
//! weights and biases), arithmetic is f64.

pub mod encoding;
pub mod mlp;
pub mod trace;

use std::sync::Arc;

use glam::{DMat3, DVec3};

use self::encoding::{encode, feature_bounds, for_each_tap, global_bounds, Encoded, FeatureBounds1, Level, MAX_INPUT, PAIRS};
use self::mlp::{Layer, Mlp, Trace, MAX_HIDDEN, MAX_WIDTH};
use self::trace::Bricks;
use crate::aabb::Aabb;
use crate::interval::Interval;
use crate::rng::SplitMix64;
use crate::surface::{ImplicitSurface, Ray, RayHit, Stencil, StencilEntry};
use crate::trace::TraceParams;

/// The architecture of a [`NeuralSdf`] and the seed of its initial weights.
#[derive(Clone, Debug, PartialEq)]
pub struct NeuralConfig {
    /// Cells per axis of each feature grid, coarse to fine (e.g. 4, 8, 16, 32).
    pub levels: Vec<usize>,
    /// Features per grid node.
    pub features: usize,
    /// Widths of the hidden layers.
    pub hidden: Vec<usize>,
    /// Softplus sharpness β of the hidden layers.
    pub beta: f64,
    /// Initial features are uniform in ±`feature_init`.
    pub feature_init: f64,
    /// Seed of the initial weights.
    pub seed: u64,
    /// Bricks per axis of the ray-query bounds (0: automatic, half the finest level's cells,
    /// 4 to 32). More bricks give tighter bounds and fewer evaluations per ray, at the cost
    /// of one interval pass per brick whenever the weights change.
    pub bricks: usize,
}

impl Default for NeuralConfig {
    /// Four levels of 4…32 cells with 2 features, two hidden layers of 32, β = 8.
    fn default() -> Self {
        NeuralConfig { levels: vec![4, 8, 16, 32], features: 2, hidden: vec![32, 32], beta: 8.0, feature_init: 0.1, seed: 1, bricks: 0 }
    }
}

impl NeuralConfig {
    /// Why this architecture cannot be built, if it cannot.
    pub fn check(&self) -> Result<(), String> {
        if self.levels.is_empty() || self.levels.contains(&0) {
            return Err("neural SDF: every level needs at least one cell".into());
        }
        if self.features == 0 || self.levels.len() * self.features > MAX_INPUT {
            return Err(format!("neural SDF: levels × features must be 1 to {MAX_INPUT}"));
        }
        if self.hidden.is_empty() || self.hidden.len() > MAX_HIDDEN || self.hidden.iter().any(|&w| w == 0 || w > MAX_WIDTH) {
            return Err(format!("neural SDF: 1 to {MAX_HIDDEN} hidden layers of 1 to {MAX_WIDTH} units"));
        }
        if self.bricks > 256 {
            return Err("neural SDF: at most 256 bricks per axis".into());
        }
        if !(self.beta > 0.0 && self.beta.is_finite()) || !(self.feature_init >= 0.0 && self.feature_init.is_finite()) {
            return Err("neural SDF: beta must be positive and feature_init non-negative".into());
        }
        Ok(())
    }

    /// Number of parameters of this architecture.
    pub fn param_count(&self) -> usize {
        layout(self).2
    }
}

/// A neural implicit surface (see the module docs).
#[derive(Clone)]
pub struct NeuralSdf {
    domain: Aabb,
    base: Arc<dyn ImplicitSurface>,
    config: NeuralConfig,
    levels: Vec<Level>,
    mlp: Mlp,
    params: Vec<f32>,
    global: Vec<FeatureBounds1>,
    /// Upper bounds of each layer's spectral norm (for the gradient bound).
    spectral: Vec<f64>,
    bricks: Bricks,
    trace: TraceParams,
}

impl std::fmt::Debug for NeuralSdf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NeuralSdf").field("domain", &self.domain).field("config", &self.config).field("params", &self.params.len()).finish()
    }
}

impl NeuralSdf {
    /// A network over `domain` on top of `base`, with initial weights drawn from
    /// `config.seed`: features uniform in ±`feature_init`, hidden weights uniform in
    /// ±√(6/(fan_in + fan_out)) (Glorot), biases zero and the output layer zero, so that
    /// the initial surface is exactly the base.
    pub fn new(domain: Aabb, base: Arc<dyn ImplicitSurface>, config: NeuralConfig) -> Result<NeuralSdf, String> {
        config.check()?;
        let (levels, mlp, len) = layout(&config);
        let mut rng = SplitMix64::new(config.seed);
        let mut params = vec![0.0f32; len];
        let feat_end = mlp.layers[0].offset;
        for p in &mut params[..feat_end] {
            *p = rng.range(-config.feature_init, config.feature_init) as f32;
        }
        for layer in &mlp.layers[..mlp.hidden()] {
            let limit = (6.0 / (layer.inputs + layer.outputs) as f64).sqrt();
            for p in &mut params[layer.offset..layer.offset + layer.inputs * layer.outputs] {
                *p = rng.range(-limit, limit) as f32;
            }
        }
        Self::assemble(domain, base, config, levels, mlp, params)
    }

    /// The same architecture, domain and base with the weights `params`; refused if the
    /// length is wrong or a weight is not finite.
    pub fn with_params(&self, params: Vec<f32>) -> Result<NeuralSdf, String> {
        if params.len() != self.params.len() {
            return Err(format!("neural SDF: {} weights given, the network has {}", params.len(), self.params.len()));
        }
        Self::assemble(self.domain, self.base.clone(), self.config.clone(), self.levels.clone(), self.mlp.clone(), params)
    }

    fn assemble(
        domain: Aabb,
        base: Arc<dyn ImplicitSurface>,
        config: NeuralConfig,
        levels: Vec<Level>,
        mlp: Mlp,
        params: Vec<f32>,
    ) -> Result<NeuralSdf, String> {
        if domain.is_empty() || !domain.size().is_finite() || domain.size().min_element() <= 0.0 {
            return Err("neural SDF: the domain box must have a positive, finite size".into());
        }
        if let Some(i) = params.iter().position(|p| !p.is_finite()) {
            return Err(format!("neural SDF: weight {i} is not finite"));
        }
        let global = global_bounds(&domain, &levels, config.features, &params);
        let spectral = mlp.spectral_bounds(&params);
        let finest = *config.levels.iter().max().expect("levels");
        let h = domain.size().max_element() / finest as f64;
        let mut s = NeuralSdf {
            domain,
            base,
            config,
            levels,
            mlp,
            params,
            global,
            spectral,
            bricks: Bricks { n: 0, info: Vec::new() },
            trace: TraceParams::for_voxel(h),
        };
        let n = if s.config.bricks == 0 { (finest / 2).clamp(4, 32) } else { s.config.bricks };
        s.bricks = Bricks::build(&s, n);
        Ok(s)
    }

    /// The box the network is defined on (its bounding box).
    pub fn domain(&self) -> Aabb {
        self.domain
    }

    /// The architecture.
    pub fn config(&self) -> &NeuralConfig {
        &self.config
    }

    /// The weights, in parameter order (levels, then each layer's weights and biases).
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// The range of the parameter vector holding the feature grids (the rest are the
    /// MLP's weights and biases).
    pub fn feature_params(&self) -> std::ops::Range<usize> {
        0..self.mlp.layers[0].offset
    }

    /// The base surface the network is a residual of.
    pub fn base(&self) -> &Arc<dyn ImplicitSurface> {
        &self.base
    }

    pub(crate) fn bricks(&self) -> &Bricks {
        &self.bricks
    }

    fn evaluate<const ORDER: u8>(&self, x: DVec3) -> mlp::Output {
        #[cfg(feature = "count-evals")]
        crate::grid_trace::EVALS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        SCRATCH.with(|cell| {
            let (enc, tr) = &mut *cell.borrow_mut();
            encode(&self.domain, &self.levels, self.config.features, &self.params, x, ORDER, enc);
            self.mlp.forward::<ORDER>(&self.params, enc, tr)
        })
    }

    /// φ and gradient bounds over the box `b`, from one pass of
    /// [`NeuralSdf::residual_bounds`]: `value_bounds` (the interval form met with the
    /// centred form φ(m) ± L·r), `lipschitz_bound`, and the residual's per-axis bounds the
    /// bricks trace with.
    pub(crate) fn brick_bounds(&self, b: &Aabb) -> trace::BrickBounds {
        let (y, d) = self.residual_bounds(b);
        let base_lip = self.base.lipschitz_bound(b);
        let residual = d.map(|i| i.mag());
        let lip = base_lip + DVec3::from(residual).length();
        let centred = Interval::centered(self.value(b.center()), lip * b.radius() * (1.0 + 1e-12));
        let v = (self.base.value_bounds(b) + y).meet(&centred);
        trace::BrickBounds { vmin: v.lo, vmax: v.hi, lip, base_lip, residual }
    }

    /// Ranges over `b` of the residual y and of its gradient components.
    fn residual_bounds(&self, b: &Aabb) -> (Interval, [Interval; 3]) {
        let fb = feature_bounds(&self.domain, &self.levels, self.config.features, &self.params, &self.global, b);
        self.mlp.bounds(&self.params, &fb, &self.spectral)
    }
}

thread_local! {
    /// Per-thread encoding and forward trace of every evaluation and stencil: reused, so
    /// neither allocates nor clears kilobytes of stack.
    static SCRATCH: std::cell::RefCell<(Encoded, Trace)> = std::cell::RefCell::new((Encoded::default(), Trace::default()));
}

fn layout(config: &NeuralConfig) -> (Vec<Level>, Mlp, usize) {
    let mut offset = 0;
    let mut levels = Vec::new();
    for &cells in &config.levels {
        let level = Level { cells, offset };
        offset += level.len(config.features);
        levels.push(level);
    }
    let mut layers = Vec::new();
    let mut inputs = config.levels.len() * config.features;
    for &outputs in config.hidden.iter().chain(std::iter::once(&1)) {
        let layer = Layer { inputs, outputs, offset };
        offset += layer.len();
        layers.push(layer);
        inputs = outputs;
    }
    (levels, Mlp { layers, beta: config.beta }, offset)
}

fn hessian(dd: [f64; 6]) -> DMat3 {
    let mut m = [[0.0; 3]; 3];
    for (p, &(k, l)) in PAIRS.iter().enumerate() {
        m[k][l] = dd[p];
        m[l][k] = dd[p];
    }
    DMat3::from_cols_array_2d(&m)
}

impl ImplicitSurface for NeuralSdf {
    fn value(&self, x: DVec3) -> f64 {
        self.base.value(x) + self.evaluate::<0>(x).y
    }

    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        let (v, g) = self.base.value_grad(x);
        let o = self.evaluate::<1>(x);
        (v + o.y, g + DVec3::from(o.d))
    }

    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        let (v, g, h) = self.base.value_grad_hess(x);
        let o = self.evaluate::<2>(x);
        (v + o.y, g + DVec3::from(o.d), h + hessian(o.dd))
    }

    fn param_count(&self) -> usize {
        self.params.len()
    }

    fn max_stencil_len(&self) -> usize {
        self.levels.len() * 64 * self.config.features + self.mlp.len()
    }

    /// Every MLP weight and bias, then per level the 64 taps × F features, with
    /// (∂φ/∂w, ∂∇φ/∂w) (docs/math.md (M51)).
    fn param_stencil(&self, x: DVec3, out: &mut Stencil) {
        out.clear();
        let (fa, fg) = SCRATCH.with(|cell| {
            let (enc, tr) = &mut *cell.borrow_mut();
            encode(&self.domain, &self.levels, self.config.features, &self.params, x, 1, enc);
            self.mlp.forward::<1>(&self.params, enc, tr);
            self.mlp.backward_stencil(&self.params, tr, |index, d| {
                out.push(StencilEntry { index, weight: d[0], grad: DVec3::new(d[1], d[2], d[3]) })
            })
        });
        let features = self.config.features;
        for (l, level) in self.levels.iter().enumerate() {
            for_each_tap(&self.domain, level, x, 1, |node, w, g, _| {
                for f in 0..features {
                    let d = l * features + f;
                    let (a, gg) = (fa[d], fg[d]);
                    out.push(StencilEntry {
                        index: level.offset + node * features + f,
                        weight: a[0] * w,
                        grad: DVec3::new(a[1] * w + gg[0] * g[0], a[2] * w + gg[1] * g[1], a[3] * w + gg[2] * g[2]),
                    });
                }
            });
        }
    }

    fn bounding_box(&self) -> Aabb {
        self.domain
    }

    fn lipschitz_bound(&self, b: &Aabb) -> f64 {
        let (_, d) = self.residual_bounds(b);
        self.base.lipschitz_bound(b) + DVec3::from(d.map(|i| i.mag())).length()
    }

    fn value_bounds(&self, b: &Aabb) -> Interval {
        let bb = self.brick_bounds(b);
        Interval::new(bb.vmin, bb.vmax)
    }

    /// ψ_c = ψ_base + ∇y·(c − x), the second bounded by Σ_d [∂_d y]·[c_d − x_d].
    fn orientation_bounds(&self, b: &Aabb, c: DVec3) -> Interval {
        let (_, d) = self.residual_bounds(b);
        let mut psi = self.base.orientation_bounds(b, c);
        for k in 0..3 {
            psi = psi + d[k] * Interval::new(c[k] - b.max[k], c[k] - b.min[k]);
        }
        psi
    }

    fn trace_params(&self) -> TraceParams {
        self.trace
    }

    fn first_hit(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
        let mut hit = None;
        trace::walk(self, ray, tmin, tmax, |h| {
            hit = Some(h);
            false
        });
        hit
    }

    fn line_crossings(&self, ray: &Ray, out: &mut Vec<RayHit>) {
        out.clear();
        trace::walk(self, ray, f64::NEG_INFINITY, f64::INFINITY, |h| {
            out.push(h);
            true
        });
    }
}
