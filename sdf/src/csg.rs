//! Smooth constructive solid geometry: union, intersection and difference of two
//! implicit surfaces through a C² cubic smooth minimum, with exact gradients,
//! Hessians and parameter stencils by the chain rule.
//!
//! smin_k(a, b) = min(a, b) − k h³/6, h = max(k − |a − b|, 0)/k (k = 0: the sharp
//! min). Its partials g_a, g_b lie in [0, 1] and sum to 1, so the result is as
//! Lipschitz as the worse child and is never more than k/6 below min(a, b).

use glam::{DMat3, DVec3};

use crate::aabb::Aabb;
use crate::interval::Interval;
use crate::surface::{ImplicitSurface, Stencil, StencilEntry};

/// Which Boolean operation a [`SmoothCsg`] performs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsgOp {
    /// a ∪ b: smin(a, b).
    Union,
    /// a ∩ b: −smin(−a, −b).
    Intersection,
    /// a ∖ b: −smin(−a, b).
    Difference,
}

impl CsgOp {
    /// (s_r, s_a, s_b) with result = s_r·smin(s_a·a, s_b·b).
    fn signs(self) -> (f64, f64, f64) {
        match self {
            CsgOp::Union => (1.0, 1.0, 1.0),
            CsgOp::Intersection => (-1.0, -1.0, -1.0),
            CsgOp::Difference => (-1.0, -1.0, 1.0),
        }
    }
}

/// Smooth Boolean combination of two surfaces. The parameters are those of `a`
/// (indices `0..a.param_count()`) followed by those of `b`.
#[derive(Clone, Debug)]
pub struct SmoothCsg<A, B> {
    /// First operand.
    pub a: A,
    /// Second operand.
    pub b: B,
    /// Blend radius k ≥ 0 (world units; 0 = sharp).
    pub k: f64,
    /// The operation.
    pub op: CsgOp,
}

/// Value and partials of r(a, b) = s_r·smin(s_a a, s_b b):
/// (r, r_a, r_b, r_aa, r_ab, r_bb).
fn blend(op: CsgOp, k: f64, a: f64, b: f64) -> [f64; 6] {
    let (sr, sa, sb) = op.signs();
    let (x, y) = (sa * a, sb * b);
    let h = if k > 0.0 { (k - (x - y).abs()).max(0.0) / k } else { 0.0 };
    let m = x.min(y) - k * h * h * h / 6.0;
    let (gx, gy) = if x < y { (1.0 - 0.5 * h * h, 0.5 * h * h) } else { (0.5 * h * h, 1.0 - 0.5 * h * h) };
    let c = if k > 0.0 { h / k } else { 0.0 };
    [sr * m, sr * sa * gx, sr * sb * gy, -sr * c, sr * sa * sb * c, -sr * c]
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

impl<A: ImplicitSurface, B: ImplicitSurface> SmoothCsg<A, B> {
    /// Combine `a` and `b` with blend radius `k`.
    pub fn new(a: A, b: B, k: f64, op: CsgOp) -> Self {
        assert!(k >= 0.0 && k.is_finite(), "blend radius must be finite and ≥ 0");
        Self { a, b, k, op }
    }
}

impl<A: ImplicitSurface, B: ImplicitSurface> ImplicitSurface for SmoothCsg<A, B> {
    fn value(&self, x: DVec3) -> f64 {
        blend(self.op, self.k, self.a.value(x), self.b.value(x))[0]
    }
    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        let (va, ga) = self.a.value_grad(x);
        let (vb, gb) = self.b.value_grad(x);
        let r = blend(self.op, self.k, va, vb);
        (r[0], ga * r[1] + gb * r[2])
    }
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        let (va, ga, ha) = self.a.value_grad_hess(x);
        let (vb, gb, hb) = self.b.value_grad_hess(x);
        let r = blend(self.op, self.k, va, vb);
        let h = ha * r[1] + hb * r[2] + outer(ga, ga) * r[3] + (outer(ga, gb) + outer(gb, ga)) * r[4] + outer(gb, gb) * r[5];
        (r[0], ga * r[1] + gb * r[2], h)
    }
    fn param_count(&self) -> usize {
        self.a.param_count() + self.b.param_count()
    }
    fn max_stencil_len(&self) -> usize {
        self.a.max_stencil_len() + self.b.max_stencil_len()
    }
    fn derivative_limitation(&self) -> Option<&'static str> {
        self.a.derivative_limitation().or(self.b.derivative_limitation())
    }
    /// ∂r/∂θ_j = r_a w_j, ∂∇r/∂θ_j = r_a ∇w_j + (r_aa ∇a + r_ab ∇b) w_j for a
    /// parameter of `a` (symmetrically for `b`).
    fn param_stencil(&self, x: DVec3, out: &mut Stencil) {
        out.clear();
        if self.max_stencil_len() == 0 {
            return;
        }
        let (va, ga) = self.a.value_grad(x);
        let (vb, gb) = self.b.value_grad(x);
        let r = blend(self.op, self.k, va, vb);
        self.a.param_stencil(x, out);
        let da = ga * r[3] + gb * r[4];
        for e in out.as_mut_slice() {
            e.grad = e.grad * r[1] + da * e.weight;
            e.weight *= r[1];
        }
        if self.b.max_stencil_len() > 0 {
            let mut tmp = Stencil::new();
            self.b.param_stencil(x, &mut tmp);
            let off = self.a.param_count();
            let db = ga * r[4] + gb * r[5];
            for e in tmp.as_slice() {
                out.push(StencilEntry { index: e.index + off, weight: e.weight * r[2], grad: e.grad * r[2] + db * e.weight });
            }
        }
    }
    /// Union: both boxes grown by k (the blend adds at most k/6 of material,
    /// assuming distance-like children); intersection: their intersection;
    /// difference: the box of `a`.
    fn bounding_box(&self) -> Aabb {
        let (ba, bb) = (self.a.bounding_box(), self.b.bounding_box());
        match self.op {
            CsgOp::Union => ba.union(&bb).grown(self.k),
            CsgOp::Intersection => ba.intersection(&bb),
            CsgOp::Difference => ba,
        }
    }
    fn lipschitz_bound(&self, b: &Aabb) -> f64 {
        self.a.lipschitz_bound(b).max(self.b.lipschitz_bound(b))
    }
    /// max(M_a, M_b) + (L_a + L_b)²/k (the blend's own curvature term).
    fn hessian_bound(&self, b: &Aabb) -> f64 {
        if self.k == 0.0 {
            return f64::INFINITY;
        }
        let l = self.a.lipschitz_bound(b) + self.b.lipschitz_bound(b);
        self.a.hessian_bound(b).max(self.b.hessian_bound(b)) + l * l / self.k
    }
    /// smin(x, y) ∈ [min(x, y) − k/6, min(x, y)] applied to the children's bounds.
    fn value_bounds(&self, b: &Aabb) -> Interval {
        let (sr, sa, sb) = self.op.signs();
        let (ia, ib) = (self.a.value_bounds(b), self.b.value_bounds(b));
        let (x, y) = (scale(ia, sa), scale(ib, sb));
        let m = Interval::new(x.lo.min(y.lo) - self.k / 6.0, x.hi.min(y.hi));
        scale(m, sr)
    }
    /// ψ_r = s_r(g_a s_a ψ_a + g_b s_b ψ_b) with g_a, g_b ≥ 0 summing to 1: inside
    /// the hull of the children's (signed) bounds.
    fn orientation_bounds(&self, b: &Aabb, c: DVec3) -> Interval {
        let (sr, sa, sb) = self.op.signs();
        let pa = scale(self.a.orientation_bounds(b, c), sr * sa);
        let pb = scale(self.b.orientation_bounds(b, c), sr * sb);
        pa.hull(&pb)
    }
}

fn scale(i: Interval, s: f64) -> Interval {
    if s >= 0.0 {
        Interval::new(s * i.lo, s * i.hi)
    } else {
        Interval::new(s * i.hi, s * i.lo)
    }
}
