//! The multilayer perceptron of a [`NeuralSdf`](super::NeuralSdf): hidden layers with the
//! softplus activation σ(z) = ln(1 + e^{βz})/β (smooth, so the network's ∇φ and Hessian
//! exist), then a linear output (docs/math.md (M50)).
//!
//! Three passes over the same weights (f32 storage, f64 arithmetic):
//! * [`Mlp::forward`]: y, and by forward-mode differentiation ∂y/∂x_k (three tangents)
//!   and ∂²y/∂x_k∂x_m (six), from the encoding and its x-derivatives;
//! * [`Mlp::backward_stencil`]: the derivatives of the four outputs (y, ∂y/∂x_k) with
//!   respect to every weight and every encoded feature — one reverse pass carrying a
//!   4-vector adjoint (docs/math.md (M51)); that is what the estimators need, ∂φ/∂w and
//!   ∂∇φ/∂w for V = −(∂φ/∂w)/|∇φ| and the interior term's normal;
//! * [`Mlp::bounds`]: interval arithmetic through the network for the ranges of y and of
//!   ∂y/∂x_k over a box, from the feature ranges (docs/math.md (M52)).

use super::encoding::{Encoded, FeatureBounds, MAX_INPUT, PAIRS};
use crate::interval::Interval;

/// Widest layer (inputs included).
pub const MAX_WIDTH: usize = 64;
/// Most hidden layers.
pub const MAX_HIDDEN: usize = 4;

/// One affine layer: `outputs × inputs` weights (row-major) at `offset` of the parameter
/// vector, then `outputs` biases.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Offset of its first weight.
    pub offset: usize,
}

impl Layer {
    /// Number of parameters (weights and biases).
    pub fn len(&self) -> usize {
        self.outputs * (self.inputs + 1)
    }
}

/// Hidden layers with softplus, then one linear output unit.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// Hidden layers, then the output layer (one output).
    pub layers: Vec<Layer>,
    /// Softplus sharpness β.
    pub beta: f64,
}

/// Intermediate values of a forward pass, kept for the stencil's reverse pass. About
/// 20 kB: callers keep one per thread and reuse it (it is never read before written, so
/// never cleared).
pub struct Trace {
    /// Activations: `act[0]` the encoding, `act[l + 1]` the output of hidden layer l.
    act: [[f64; MAX_WIDTH]; MAX_HIDDEN + 1],
    /// Their x-derivatives, `[layer][k][unit]`.
    dact: [[[f64; MAX_WIDTH]; 3]; MAX_HIDDEN + 1],
    /// Pre-activation x-derivatives of hidden layers, `[layer][k][unit]`.
    dz: [[[f64; MAX_WIDTH]; 3]; MAX_HIDDEN],
    /// σ′(z) and σ″(z) of hidden layers.
    s1: [[f64; MAX_WIDTH]; MAX_HIDDEN],
    s2: [[f64; MAX_WIDTH]; MAX_HIDDEN],
    /// Second x-derivatives of the activations of two consecutive layers (alternating),
    /// `[slot][pair][unit]`.
    dd: [[[f64; MAX_WIDTH]; 6]; 2],
}

impl Default for Trace {
    fn default() -> Self {
        Trace {
            act: [[0.0; MAX_WIDTH]; MAX_HIDDEN + 1],
            dact: [[[0.0; MAX_WIDTH]; 3]; MAX_HIDDEN + 1],
            dz: [[[0.0; MAX_WIDTH]; 3]; MAX_HIDDEN],
            s1: [[0.0; MAX_WIDTH]; MAX_HIDDEN],
            s2: [[0.0; MAX_WIDTH]; MAX_HIDDEN],
            dd: [[[0.0; MAX_WIDTH]; 6]; 2],
        }
    }
}

/// y and its x-derivatives from a forward pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Output {
    /// y.
    pub y: f64,
    /// ∂y/∂x_k.
    pub d: [f64; 3],
    /// ∂²y/∂x_k∂x_m in the pair order of [`PAIRS`].
    pub dd: [f64; 6],
}

/// σ(z) = ln(1 + e^{βz})/β = max(z, 0) + ln(1 + e^{−β|z|})/β, without overflow.
#[inline]
fn softplus_value(z: f64, beta: f64) -> f64 {
    z.max(0.0) + (1.0 + (-beta * z.abs()).exp()).ln() / beta
}

/// (σ, σ′ = logistic(βz), σ″ = β σ′(1 − σ′)) from one exponential.
#[inline]
fn softplus(z: f64, beta: f64) -> (f64, f64, f64) {
    let e = (-beta * z.abs()).exp();
    let v = z.max(0.0) + (1.0 + e).ln() / beta;
    let r = 1.0 / (1.0 + e);
    let s = if z >= 0.0 { r } else { e * r };
    (v, s, beta * s * (1.0 - s))
}

impl Mlp {
    /// Number of hidden layers.
    pub fn hidden(&self) -> usize {
        self.layers.len() - 1
    }

    /// Total parameters of all layers.
    pub fn len(&self) -> usize {
        self.layers.iter().map(Layer::len).sum()
    }

    /// Forward pass from `enc` (its first `layers[0].inputs` entries) with x-derivatives up
    /// to `ORDER` (0, 1 or 2), recording in `tr` what [`Mlp::backward_stencil`] needs
    /// (which needs `ORDER` ≥ 1).
    pub fn forward<const ORDER: u8>(&self, params: &[f32], enc: &Encoded, tr: &mut Trace) -> Output {
        let d_in = self.layers[0].inputs;
        tr.act[0][..d_in].copy_from_slice(&enc.e[..d_in]);
        if ORDER >= 1 {
            for k in 0..3 {
                tr.dact[0][k][..d_in].copy_from_slice(&enc.d[k][..d_in]);
            }
        }
        if ORDER >= 2 {
            for p in 0..6 {
                tr.dd[0][p][..d_in].copy_from_slice(&enc.dd[p][..d_in]);
            }
        }
        let beta = self.beta;
        let hidden = self.hidden();
        for l in 0..hidden {
            let layer = &self.layers[l];
            let (ni, no) = (layer.inputs, layer.outputs);
            let w = &params[layer.offset..layer.offset + ni * no];
            let b = &params[layer.offset + ni * no..layer.offset + no * (ni + 1)];
            let (prev, next) = tr.act.split_at_mut(l + 1);
            let (dprev, dnext) = tr.dact.split_at_mut(l + 1);
            let (a_in, a_out) = (&prev[l], &mut next[0]);
            let (da_in, da_out) = (&dprev[l], &mut dnext[0]);
            let (dd_lo, dd_hi) = tr.dd.split_at_mut(1);
            let (dd_in, dd_out) = if l % 2 == 0 { (&dd_lo[0], &mut dd_hi[0]) } else { (&dd_hi[0], &mut dd_lo[0]) };
            for i in 0..no {
                let row = &w[i * ni..(i + 1) * ni];
                let mut z = b[i] as f64;
                let mut dz = [0.0; 3];
                let mut ddz = [0.0; 6];
                for j in 0..ni {
                    let wij = row[j] as f64;
                    z += wij * a_in[j];
                    if ORDER >= 1 {
                        for k in 0..3 {
                            dz[k] += wij * da_in[k][j];
                        }
                    }
                    if ORDER >= 2 {
                        for p in 0..6 {
                            ddz[p] += wij * dd_in[p][j];
                        }
                    }
                }
                if ORDER == 0 {
                    a_out[i] = softplus_value(z, beta);
                    continue;
                }
                let (v, s1, s2) = softplus(z, beta);
                a_out[i] = v;
                tr.s1[l][i] = s1;
                tr.s2[l][i] = s2;
                for k in 0..3 {
                    tr.dz[l][k][i] = dz[k];
                    da_out[k][i] = s1 * dz[k];
                }
                if ORDER >= 2 {
                    for (p, &(k, m)) in PAIRS.iter().enumerate() {
                        dd_out[p][i] = s2 * dz[k] * dz[m] + s1 * ddz[p];
                    }
                }
            }
        }
        let out = &self.layers[hidden];
        let ni = out.inputs;
        let w = &params[out.offset..out.offset + ni];
        let dd_last = &tr.dd[hidden % 2];
        let mut o = Output { y: params[out.offset + ni] as f64, ..Default::default() };
        for j in 0..ni {
            let wj = w[j] as f64;
            o.y += wj * tr.act[hidden][j];
            if ORDER >= 1 {
                for k in 0..3 {
                    o.d[k] += wj * tr.dact[hidden][k][j];
                }
            }
            if ORDER >= 2 {
                for p in 0..6 {
                    o.dd[p] += wj * dd_last[p][j];
                }
            }
        }
        o
    }

    /// After a [`Mlp::forward`] of order ≥ 1 into `tr`: call `emit(index, [∂y, ∂y_x, ∂y_y,
    /// ∂y_z]/∂w)` for every weight and bias, and return, per encoded feature d, the
    /// adjoints `a[d]` = ∂(y, y_x, y_y, y_z)/∂e_d and `g[d][k]` = ∂y_k/∂(∂e_d/∂x_k), from
    /// which the feature coefficients' derivatives follow (docs/math.md (M51)).
    pub fn backward_stencil(
        &self,
        params: &[f32],
        tr: &Trace,
        mut emit: impl FnMut(usize, [f64; 4]),
    ) -> ([[f64; 4]; MAX_INPUT], [[f64; 3]; MAX_INPUT]) {
        let hidden = self.hidden();
        // Adjoints of the current layer's output units: A[i] = ∂Y/∂a_i (4-vector), G[i][k] =
        // ∂y_k/∂(∂a_i/∂x_k).
        let mut a_adj = [[0.0; 4]; MAX_WIDTH];
        let mut g_adj = [[0.0; 3]; MAX_WIDTH];
        let out = &self.layers[hidden];
        let ni = out.inputs;
        for j in 0..ni {
            let wj = params[out.offset + j] as f64;
            emit(out.offset + j, [tr.act[hidden][j], tr.dact[hidden][0][j], tr.dact[hidden][1][j], tr.dact[hidden][2][j]]);
            a_adj[j] = [wj, 0.0, 0.0, 0.0];
            g_adj[j] = [wj; 3];
        }
        emit(out.offset + ni, [1.0, 0.0, 0.0, 0.0]);
        for l in (0..hidden).rev() {
            let layer = &self.layers[l];
            let (ni, no) = (layer.inputs, layer.outputs);
            let w = &params[layer.offset..layer.offset + ni * no];
            let mut zbar = [[0.0; 4]; MAX_WIDTH];
            let mut zdot = [[0.0; 3]; MAX_WIDTH];
            for i in 0..no {
                let (s1, s2) = (tr.s1[l][i], tr.s2[l][i]);
                zbar[i][0] = a_adj[i][0] * s1;
                for k in 0..3 {
                    zbar[i][1 + k] = a_adj[i][1 + k] * s1 + g_adj[i][k] * s2 * tr.dz[l][k][i];
                    zdot[i][k] = g_adj[i][k] * s1;
                }
            }
            let (a_in, da_in) = (&tr.act[l], &tr.dact[l]);
            for i in 0..no {
                let zb = zbar[i];
                let zd = zdot[i];
                let base = layer.offset + i * ni;
                for j in 0..ni {
                    let a = a_in[j];
                    emit(
                        base + j,
                        [zb[0] * a, zb[1] * a + zd[0] * da_in[0][j], zb[2] * a + zd[1] * da_in[1][j], zb[3] * a + zd[2] * da_in[2][j]],
                    );
                }
                emit(layer.offset + ni * no + i, zb);
            }
            let mut next_a = [[0.0; 4]; MAX_WIDTH];
            let mut next_g = [[0.0; 3]; MAX_WIDTH];
            for i in 0..no {
                let row = &w[i * ni..(i + 1) * ni];
                for j in 0..ni {
                    let wij = row[j] as f64;
                    for o in 0..4 {
                        next_a[j][o] += wij * zbar[i][o];
                    }
                    for k in 0..3 {
                        next_g[j][k] += wij * zdot[i][k];
                    }
                }
            }
            a_adj = next_a;
            g_adj = next_g;
        }
        let mut fa = [[0.0; 4]; MAX_INPUT];
        let mut fg = [[0.0; 3]; MAX_INPUT];
        let d_in = self.layers[0].inputs;
        fa[..d_in].copy_from_slice(&a_adj[..d_in]);
        fg[..d_in].copy_from_slice(&g_adj[..d_in]);
        (fa, fg)
    }

    /// Ranges of y and of ∂y/∂x_k over a box whose features lie in `fb` (interval
    /// arithmetic in centre–radius form through each affine layer; σ and σ′ are
    /// increasing, so an interval maps to the interval of its ends).
    pub fn bounds(&self, params: &[f32], fb: &FeatureBounds, spectral: &[f64]) -> (Interval, [Interval; 3]) {
        let d_in = self.layers[0].inputs;
        let mut a = [Interval::point(0.0); MAX_WIDTH];
        let mut da = [[Interval::point(0.0); MAX_WIDTH]; 3];
        a[..d_in].copy_from_slice(&fb.e[..d_in]);
        for k in 0..3 {
            da[k][..d_in].copy_from_slice(&fb.d[k][..d_in]);
        }
        // A second bound on the tangents, by norms: ‖∂a/∂x_k‖₂ after each layer. Interval
        // sums of |w| ignore that the inputs move together; norms do not, and the meet of
        // both is kept (docs/math.md (M52)).
        let norm = |xs: &[Interval]| xs.iter().map(|x| x.mag().powi(2)).sum::<f64>().sqrt();
        let mut nk = [0, 1, 2].map(|k| norm(&da[k][..d_in]));
        let beta = self.beta;
        let affine = |row: &[f32], xs: &[Interval], bias: f64| -> Interval {
            let (mut c, mut r) = (bias, 0.0);
            for (w, x) in row.iter().zip(xs) {
                let w = *w as f64;
                c += w * 0.5 * (x.lo + x.hi);
                r += w.abs() * 0.5 * (x.hi - x.lo);
            }
            // Outward by a few ulps of the magnitudes summed.
            let pad = 1e-12 * (c.abs() + r);
            Interval::centered(c, r + pad)
        };
        let pad = 1.0 + 1e-12;
        let hidden = self.hidden();
        for l in 0..hidden {
            let layer = &self.layers[l];
            let (ni, no) = (layer.inputs, layer.outputs);
            let w = &params[layer.offset..layer.offset + ni * no];
            let b = &params[layer.offset + ni * no..layer.offset + no * (ni + 1)];
            let mut na = [Interval::point(0.0); MAX_WIDTH];
            let mut nda = [[Interval::point(0.0); MAX_WIDTH]; 3];
            let mut s1max: f64 = 0.0;
            for i in 0..no {
                let row = &w[i * ni..(i + 1) * ni];
                let z = affine(row, &a[..ni], b[i] as f64);
                let (lo, hi) = (softplus(z.lo, beta), softplus(z.hi, beta));
                na[i] = Interval::new(lo.0, hi.0);
                let s1 = Interval::new(lo.1, hi.1);
                s1max = s1max.max(hi.1);
                let row_norm = row.iter().map(|&v| (v as f64).powi(2)).sum::<f64>().sqrt() * pad;
                for k in 0..3 {
                    let m = row_norm * nk[k];
                    nda[k][i] = s1 * affine(row, &da[k][..ni], 0.0).meet(&Interval::new(-m, m));
                }
            }
            for k in 0..3 {
                nk[k] = norm(&nda[k][..no]).min(s1max * spectral[l] * nk[k]) * pad;
            }
            a = na;
            da = nda;
        }
        let out = &self.layers[hidden];
        let ni = out.inputs;
        let w = &params[out.offset..out.offset + ni];
        let w_norm = w.iter().map(|&v| (v as f64).powi(2)).sum::<f64>().sqrt() * pad;
        let y = affine(w, &a[..ni], params[out.offset + ni] as f64);
        let dy = [0, 1, 2].map(|k| affine(w, &da[k][..ni], 0.0).meet(&Interval::new(-w_norm * nk[k], w_norm * nk[k])));
        (y, dy)
    }

    /// Upper bounds of the spectral norm ‖W‖₂ of every layer's weight matrix: with
    /// A = WᵀW, ‖W‖₂² = λ_max(A) ≤ ‖A⁸‖_∞^{1/8} (the spectral radius is below every
    /// induced norm, and A⁸ is formed by three squarings).
    pub fn spectral_bounds(&self, params: &[f32]) -> Vec<f64> {
        self.layers
            .iter()
            .map(|layer| {
                let (ni, no) = (layer.inputs, layer.outputs);
                let w = &params[layer.offset..layer.offset + ni * no];
                let mut a = vec![0.0f64; ni * ni];
                for r in 0..no {
                    let row = &w[r * ni..(r + 1) * ni];
                    for i in 0..ni {
                        for j in 0..ni {
                            a[i * ni + j] += row[i] as f64 * row[j] as f64;
                        }
                    }
                }
                let inf_norm =
                    |m: &[f64]| (0..ni).map(|i| m[i * ni..(i + 1) * ni].iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
                let scale = inf_norm(&a);
                if scale == 0.0 {
                    return 0.0;
                }
                a.iter_mut().for_each(|v| *v /= scale);
                for _ in 0..3 {
                    let mut sq = vec![0.0f64; ni * ni];
                    for i in 0..ni {
                        for k in 0..ni {
                            let aik = a[i * ni + k];
                            for j in 0..ni {
                                sq[i * ni + j] += aik * a[k * ni + j];
                            }
                        }
                    }
                    a = sq;
                }
                (scale * inf_norm(&a).powf(0.125)).sqrt() * (1.0 + 1e-9)
            })
            .collect()
    }
}
