//! The input encoding of a [`NeuralSdf`](super::NeuralSdf): a stack of dense feature
//! grids at increasing resolution (instant-NGP's multiresolution encoding without the
//! hash), each read as a uniform cubic B-spline so that every feature is C² in x and the
//! network's ∇φ and Hessian exist everywhere (docs/math.md (M50)).
//!
//! Level l has n_l cells per axis over the domain box and (n_l + 3)³ coefficient nodes,
//! F features per node; cell c reads taps c … c + 3 with the weights of
//! [`crate::bspline`]. Positions outside the domain are clamped to it (the features are
//! constant outside, their derivatives zero). Because the B-spline weights are ≥ 0 and sum
//! to one, a feature over a box lies between the smallest and largest coefficient of the
//! taps the box reads, and its derivative along an axis between the smallest and largest
//! difference of neighbouring taps over h (the convex-hull property; docs/math.md (M52)).

use glam::DVec3;

use crate::aabb::Aabb;
use crate::bspline::{ddweights, dweights, weights};
use crate::interval::Interval;

/// Most encoded features (levels × features per level) a network may read.
pub const MAX_INPUT: usize = 32;

/// One feature grid of the encoding.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// Cells per axis.
    pub cells: usize,
    /// Offset of its first coefficient in the parameter vector.
    pub offset: usize,
}

impl Level {
    /// Coefficient nodes per axis.
    pub fn nodes(&self) -> usize {
        self.cells + 3
    }

    /// Number of coefficients (nodes³ × `features`).
    pub fn len(&self, features: usize) -> usize {
        self.nodes().pow(3) * features
    }
}

/// The encoded input at one point and, as asked, its first and second derivatives in
/// x (world units). `dd` holds the six distinct second derivatives in the order xx, yy,
/// zz, xy, xz, yz.
#[derive(Clone, Debug)]
pub struct Encoded {
    /// Features e_d(x).
    pub e: [f64; MAX_INPUT],
    /// ∂e_d/∂x_k, indexed `[k][d]`.
    pub d: [[f64; MAX_INPUT]; 3],
    /// ∂²e_d/∂x_k∂x_m, indexed `[pair][d]` (pairs xx, yy, zz, xy, xz, yz).
    pub dd: [[f64; MAX_INPUT]; 6],
}

impl Default for Encoded {
    fn default() -> Self {
        Encoded { e: [0.0; MAX_INPUT], d: [[0.0; MAX_INPUT]; 3], dd: [[0.0; MAX_INPUT]; 6] }
    }
}

/// The index pairs (k, m) of [`Encoded::dd`].
pub const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];

/// Where a point falls in a level: first tap per axis and fractional position in the
/// cell, after clamping to the domain.
#[inline]
pub fn locate(domain: &Aabb, cells: usize, x: DVec3) -> ([usize; 3], [f64; 3], [f64; 3]) {
    let size = domain.size();
    let mut first = [0usize; 3];
    let mut frac = [0.0; 3];
    let mut inv_h = [0.0; 3];
    for k in 0..3 {
        let h = size[k] / cells as f64;
        inv_h[k] = 1.0 / h;
        let u = ((x[k] - domain.min[k]) * inv_h[k]).clamp(0.0, cells as f64);
        let c = (u.floor() as usize).min(cells - 1);
        first[k] = c;
        frac[k] = u - c as f64;
    }
    (first, frac, inv_h)
}

/// The per-axis B-spline weights of a point in a level: its first tap per axis and the
/// four weights, first and second derivatives (world units) along each axis, `[axis][tap]`.
struct AxisWeights {
    first: [usize; 3],
    w: [[f64; 4]; 3],
    dw: [[f64; 4]; 3],
    ddw: [[f64; 4]; 3],
}

/// [`AxisWeights`] up to `order` (higher ones zero); derivatives are zero along an axis
/// where the point was clamped (outside the domain).
#[inline]
fn axis_weights(domain: &Aabb, cells: usize, x: DVec3, order: u8) -> AxisWeights {
    let (first, frac, inv_h) = locate(domain, cells, x);
    let mut a = AxisWeights { first, w: [[0.0; 4]; 3], dw: [[0.0; 4]; 3], ddw: [[0.0; 4]; 3] };
    for k in 0..3 {
        a.w[k] = weights(frac[k]);
        if order >= 1 && x[k] >= domain.min[k] && x[k] <= domain.max[k] {
            a.dw[k] = dweights(frac[k]).map(|v| v * inv_h[k]);
            if order >= 2 {
                a.ddw[k] = ddweights(frac[k]).map(|v| v * inv_h[k] * inv_h[k]);
            }
        }
    }
    a
}

/// The 64 taps of a level at a point: node index, weight, gradient and (with `order` 2)
/// the six second derivatives of the weight, passed to `f`. Derivatives are zero where
/// the point was clamped (outside the domain).
#[inline]
pub fn for_each_tap(domain: &Aabb, level: &Level, x: DVec3, order: u8, mut f: impl FnMut(usize, f64, [f64; 3], [f64; 6])) {
    let AxisWeights { first, w, dw, ddw } = axis_weights(domain, level.cells, x, order);
    let n = level.nodes();
    for c in 0..4 {
        for b in 0..4 {
            let row = ((first[2] + c) * n + first[1] + b) * n + first[0];
            let (wyz, dy, dz) = (w[1][b] * w[2][c], dw[1][b] * w[2][c], w[1][b] * dw[2][c]);
            for a in 0..4 {
                let weight = w[0][a] * wyz;
                let grad = if order >= 1 { [dw[0][a] * wyz, w[0][a] * dy, w[0][a] * dz] } else { [0.0; 3] };
                let hess = if order >= 2 {
                    [
                        ddw[0][a] * wyz,
                        w[0][a] * ddw[1][b] * w[2][c],
                        w[0][a] * w[1][b] * ddw[2][c],
                        dw[0][a] * dw[1][b] * w[2][c],
                        dw[0][a] * w[1][b] * dw[2][c],
                        w[0][a] * dw[1][b] * dw[2][c],
                    ]
                } else {
                    [0.0; 6]
                };
                f(row + a, weight, grad, hess);
            }
        }
    }
}

/// Encode `x` into `out` (entries `0..levels.len()·features`), with derivatives up to
/// `order` (0, 1 or 2; higher-order entries are left untouched).
pub fn encode(domain: &Aabb, levels: &[Level], features: usize, params: &[f32], x: DVec3, order: u8, out: &mut Encoded) {
    match order {
        0 => encode_separable::<0>(domain, levels, features, params, x, out),
        1 => encode_separable::<1>(domain, levels, features, params, x, out),
        _ => encode_separable::<2>(domain, levels, features, params, x, out),
    }
}

/// [`encode`] by contracting the 4×4×4 taps one axis at a time (x, then y, then z), the
/// derivatives alongside: about a third of the multiplications of a tap-by-tap sum.
fn encode_separable<const ORDER: u8>(domain: &Aabb, levels: &[Level], features: usize, params: &[f32], x: DVec3, out: &mut Encoded) {
    for (l, level) in levels.iter().enumerate() {
        let AxisWeights { first, w, dw, ddw } = axis_weights(domain, level.cells, x, ORDER);
        let coeffs = &params[level.offset..level.offset + level.len(features)];
        let n = level.nodes();
        for f in 0..features {
            // Sums over z of (value, ∂x, ∂y, ∂z, ∂xx, ∂yy, ∂zz, ∂xy, ∂xz, ∂yz).
            let mut acc = [0.0; 10];
            for c in 0..4 {
                // Over y of (v, x, y, xx, yy, xy).
                let mut sy = [0.0; 6];
                for b in 0..4 {
                    let row = (((first[2] + c) * n + first[1] + b) * n + first[0]) * features + f;
                    let t = [
                        coeffs[row] as f64,
                        coeffs[row + features] as f64,
                        coeffs[row + 2 * features] as f64,
                        coeffs[row + 3 * features] as f64,
                    ];
                    let r0 = w[0][0] * t[0] + w[0][1] * t[1] + w[0][2] * t[2] + w[0][3] * t[3];
                    sy[0] += w[1][b] * r0;
                    if ORDER >= 1 {
                        let r1 = dw[0][0] * t[0] + dw[0][1] * t[1] + dw[0][2] * t[2] + dw[0][3] * t[3];
                        sy[1] += w[1][b] * r1;
                        sy[2] += dw[1][b] * r0;
                        if ORDER >= 2 {
                            let r2 = ddw[0][0] * t[0] + ddw[0][1] * t[1] + ddw[0][2] * t[2] + ddw[0][3] * t[3];
                            sy[3] += w[1][b] * r2;
                            sy[4] += ddw[1][b] * r0;
                            sy[5] += dw[1][b] * r1;
                        }
                    }
                }
                let (wz, dwz, ddwz) = (w[2][c], dw[2][c], ddw[2][c]);
                acc[0] += wz * sy[0];
                if ORDER >= 1 {
                    acc[1] += wz * sy[1];
                    acc[2] += wz * sy[2];
                    acc[3] += dwz * sy[0];
                    if ORDER >= 2 {
                        acc[4] += wz * sy[3];
                        acc[5] += wz * sy[4];
                        acc[6] += ddwz * sy[0];
                        acc[7] += wz * sy[5];
                        acc[8] += dwz * sy[1];
                        acc[9] += dwz * sy[2];
                    }
                }
            }
            let d = l * features + f;
            out.e[d] = acc[0];
            if ORDER >= 1 {
                for k in 0..3 {
                    out.d[k][d] = acc[1 + k];
                }
                if ORDER >= 2 {
                    // Pair order xx, yy, zz, xy, xz, yz.
                    for p in 0..6 {
                        out.dd[p][d] = acc[4 + p];
                    }
                }
            }
        }
    }
}

/// Bounds over a box of every feature and of its three partial derivatives
/// (docs/math.md (M52)).
#[derive(Clone, Debug)]
pub struct FeatureBounds {
    /// Range of e_d.
    pub e: [Interval; MAX_INPUT],
    /// Range of ∂e_d/∂x_k, indexed `[k][d]`.
    pub d: [[Interval; MAX_INPUT]; 3],
}

/// Taps read per axis above which a box's bounds fall back to the level's global
/// coefficient range (still sound, cheaper for boxes spanning many fine cells).
const MAX_WINDOW: usize = 24;

/// [`FeatureBounds`] of the points of `b` (clamped to the domain).
pub fn feature_bounds(
    domain: &Aabb,
    levels: &[Level],
    features: usize,
    params: &[f32],
    global: &[FeatureBounds1],
    b: &Aabb,
) -> FeatureBounds {
    let empty = Interval::new(f64::INFINITY, f64::NEG_INFINITY);
    let mut out = FeatureBounds { e: [Interval::point(0.0); MAX_INPUT], d: [[Interval::point(0.0); MAX_INPUT]; 3] };
    for (l, level) in levels.iter().enumerate() {
        let (lo, _, inv_h) = locate(domain, level.cells, b.min);
        let (hi, _, _) = locate(domain, level.cells, b.max);
        let win = [0, 1, 2].map(|k| hi[k] + 4 - lo[k]);
        // Along an axis on which the box leaves the domain the features are clamped: their
        // derivative is zero there (`flat`: everywhere in the box, `out`: somewhere).
        let flat = [0, 1, 2].map(|k| b.max[k] < domain.min[k] || b.min[k] > domain.max[k]);
        let outside = [0, 1, 2].map(|k| b.min[k] < domain.min[k] || b.max[k] > domain.max[k]);
        let zero = Interval::point(0.0);
        let fix = |k: usize, iv: Interval| {
            if flat[k] {
                zero
            } else if outside[k] {
                iv.hull(&zero)
            } else {
                iv
            }
        };
        let base = l * features;
        if win.iter().any(|&w| w > MAX_WINDOW) {
            for f in 0..features {
                let g = &global[l];
                out.e[base + f] = g.e[f];
                for k in 0..3 {
                    out.d[k][base + f] = fix(k, g.d[k][f]);
                }
            }
            continue;
        }
        let coeffs = &params[level.offset..level.offset + level.len(features)];
        let n = level.nodes();
        let at = |i: usize, j: usize, k: usize, f: usize| coeffs[((k * n + j) * n + i) * features + f] as f64;
        for f in 0..features {
            let mut e = empty;
            let mut d = [empty; 3];
            for k in lo[2]..lo[2] + win[2] {
                for j in lo[1]..lo[1] + win[1] {
                    for i in lo[0]..lo[0] + win[0] {
                        let c = at(i, j, k, f);
                        e = e.hull(&Interval::point(c));
                        if i + 1 < lo[0] + win[0] {
                            d[0] = d[0].hull(&Interval::point(at(i + 1, j, k, f) - c));
                        }
                        if j + 1 < lo[1] + win[1] {
                            d[1] = d[1].hull(&Interval::point(at(i, j + 1, k, f) - c));
                        }
                        if k + 1 < lo[2] + win[2] {
                            d[2] = d[2].hull(&Interval::point(at(i, j, k + 1, f) - c));
                        }
                    }
                }
            }
            out.e[base + f] = e;
            for a in 0..3 {
                out.d[a][base + f] = fix(a, Interval::new(d[a].lo * inv_h[a], d[a].hi * inv_h[a]));
            }
        }
    }
    out
}

/// The range of every feature of one level over the whole domain, and of its
/// derivatives: the fallback of [`feature_bounds`] for wide boxes.
#[derive(Clone, Debug)]
pub struct FeatureBounds1 {
    /// Range of each feature's coefficients.
    pub e: Vec<Interval>,
    /// Range of each feature's derivative along each axis, indexed `[k][f]`.
    pub d: [Vec<Interval>; 3],
}

/// [`FeatureBounds1`] of every level.
pub fn global_bounds(domain: &Aabb, levels: &[Level], features: usize, params: &[f32]) -> Vec<FeatureBounds1> {
    let size = domain.size();
    levels
        .iter()
        .map(|level| {
            let coeffs = &params[level.offset..level.offset + level.len(features)];
            let n = level.nodes();
            let at = |i: usize, j: usize, k: usize, f: usize| coeffs[((k * n + j) * n + i) * features + f] as f64;
            let empty = Interval::new(f64::INFINITY, f64::NEG_INFINITY);
            let mut e = vec![empty; features];
            let mut d = [vec![empty; features], vec![empty; features], vec![empty; features]];
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        for f in 0..features {
                            let c = at(i, j, k, f);
                            e[f] = e[f].hull(&Interval::point(c));
                            let nb = [
                                (i + 1 < n).then(|| at(i + 1, j, k, f)),
                                (j + 1 < n).then(|| at(i, j + 1, k, f)),
                                (k + 1 < n).then(|| at(i, j, k + 1, f)),
                            ];
                            for a in 0..3 {
                                if let Some(v) = nb[a] {
                                    d[a][f] = d[a][f].hull(&Interval::point(v - c));
                                }
                            }
                        }
                    }
                }
            }
            for (a, da) in d.iter_mut().enumerate() {
                let inv_h = level.cells as f64 / size[a];
                for iv in da.iter_mut() {
                    *iv = Interval::new(iv.lo * inv_h, iv.hi * inv_h);
                }
            }
            FeatureBounds1 { e, d }
        })
        .collect()
}
