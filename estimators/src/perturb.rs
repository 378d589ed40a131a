//! Surfaces at perturbed parameters, for finite-difference references: the same
//! motions the estimators differentiate (docs/math.md#parameter-space, the table in [`crate::ParamKind`]), applied
//! for real.
//!
//! [`Perturbed`] wraps any implicit surface as φ'(x) = φ(y) + δ·w_j(y) − r with
//! y = R⁻¹(x − p − τ) + p: a rigid motion (rotation R about pivot p, translation τ), an
//! offset r, and a change δ of one of the surface's own parameters j (a grid value,
//! through its stencil). Value and gradient are exact; the Hessian omits the O(δ) term
//! ∂H/∂θ_j (stencils carry no second derivatives), which only the estimators read, never
//! the forward renderer.

use std::sync::Arc;

use glam::{DMat3, DQuat, DVec3};
use isopath_sdf::trace::{generic_first_hit, generic_line_crossings, TraceParams};
use isopath_sdf::{Aabb, ImplicitSurface, Interval, Prefilter, Ray, RayHit, Stencil};

use crate::params::ParamKind;

/// The coefficients a parameter step changes: one (the parameter is a coefficient), or
/// all of them (a sample of an interpolating grid: δc = P δs, docs/math.md (M5a)).
enum CoefficientStep {
    One(usize, f64),
    Dense(Vec<f64>),
}

/// A surface moved, offset and/or with one parameter changed.
pub struct Perturbed {
    inner: Arc<dyn ImplicitSurface>,
    rotation: DQuat,
    pivot: DVec3,
    translation: DVec3,
    offset: f64,
    /// The coefficient step of a parameter change, and its largest magnitude.
    param: Option<(CoefficientStep, f64)>,
    /// max |∇w_j| over space, bounding the Lipschitz change of a parameter step.
    param_lipschitz: f64,
}

impl Perturbed {
    /// The surface moved by `amount` along a scalar parameter kind (translation, rotation
    /// in radians, offset).
    pub fn along(inner: Arc<dyn ImplicitSurface>, kind: ParamKind, amount: f64) -> Self {
        let mut p = Perturbed {
            inner,
            rotation: DQuat::IDENTITY,
            pivot: DVec3::ZERO,
            translation: DVec3::ZERO,
            offset: 0.0,
            param: None,
            param_lipschitz: 0.0,
        };
        match kind {
            ParamKind::Translate(e) => p.translation = e * amount,
            ParamKind::Rotate { axis, centre } => {
                p.rotation = DQuat::from_axis_angle(axis, amount);
                p.pivot = centre;
            }
            ParamKind::Offset => p.offset = amount,
            ParamKind::GridValues => panic!("Perturbed::along: use Perturbed::param for grid values"),
        }
        p
    }

    /// The surface with its own parameter `index` changed by `delta` (for an
    /// interpolating grid a sample: every coefficient changes, by P e_index·delta).
    pub fn param(inner: Arc<dyn ImplicitSurface>, index: usize, delta: f64) -> Self {
        // A cubic B-spline weight has |dw/da| ≤ 1/2 per index unit along each axis (and the
        // other two factors ≤ 1), so |∇w_j| ≤ √3/(2h) with h the voxel size: √3/h is safe;
        // for a dense step the weights' derivatives sum to at most 1 per axis, so
        // |∇δφ| ≤ √3/h·max|δc| (and |δφ| ≤ max|δc|: the weights are convex).
        let b = inner.bounding_box();
        let n = (inner.param_count() as f64).cbrt().max(2.0);
        let h = b.size().min_element() / n;
        let step = match inner.param_prefilter() {
            None => (CoefficientStep::One(index, delta), delta.abs()),
            Some(p) => {
                let mut dc = vec![0.0; inner.param_count()];
                dc[index] = delta;
                p.apply(&mut dc);
                let max = dc.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                (CoefficientStep::Dense(dc), max)
            }
        };
        let size = step.1;
        Perturbed {
            inner,
            rotation: DQuat::IDENTITY,
            pivot: DVec3::ZERO,
            translation: DVec3::ZERO,
            offset: 0.0,
            param: Some(step),
            param_lipschitz: 3f64.sqrt() / h.max(1e-12) * size,
        }
    }

    #[inline]
    fn to_inner(&self, x: DVec3) -> DVec3 {
        self.rotation.inverse() * (x - self.pivot - self.translation) + self.pivot
    }

    fn is_rigid_only(&self) -> bool {
        self.offset == 0.0 && self.param.is_none()
    }

    fn inner_box(&self, b: &Aabb) -> Aabb {
        Aabb::from_points(b.corners().map(|c| self.to_inner(c)))
    }

    fn param_terms(&self, y: DVec3) -> (f64, DVec3) {
        let Some((step, _)) = &self.param else { return (0.0, DVec3::ZERO) };
        let mut s = Stencil::new();
        self.inner.param_stencil(y, &mut s);
        let (mut v, mut g) = (0.0, DVec3::ZERO);
        for e in s.as_slice() {
            let d = match step {
                CoefficientStep::One(j, delta) => (e.index == *j) as u8 as f64 * delta,
                CoefficientStep::Dense(dc) => dc[e.index],
            };
            v += d * e.weight;
            g += d * e.grad;
        }
        (v, g)
    }
}

impl ImplicitSurface for Perturbed {
    fn value(&self, x: DVec3) -> f64 {
        let y = self.to_inner(x);
        self.inner.value(y) + self.param_terms(y).0 - self.offset
    }

    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        let y = self.to_inner(x);
        let (f, g) = self.inner.value_grad(y);
        let (dv, dg) = self.param_terms(y);
        (f + dv - self.offset, self.rotation * (g + dg))
    }

    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        let y = self.to_inner(x);
        let (f, g, h) = self.inner.value_grad_hess(y);
        let (dv, dg) = self.param_terms(y);
        let r = DMat3::from_quat(self.rotation);
        (f + dv - self.offset, r * (g + dg), r * h * r.transpose())
    }

    fn param_count(&self) -> usize {
        self.inner.param_count()
    }

    fn grid_resolution(&self) -> Option<[usize; 3]> {
        self.inner.grid_resolution()
    }

    fn max_stencil_len(&self) -> usize {
        self.inner.max_stencil_len()
    }

    fn param_stencil(&self, x: DVec3, out: &mut Stencil) {
        self.inner.param_stencil(self.to_inner(x), out);
        for e in out.as_mut_slice() {
            e.grad = self.rotation * e.grad;
        }
    }

    fn param_prefilter(&self) -> Option<Prefilter> {
        self.inner.param_prefilter()
    }

    fn derivative_limitation(&self) -> Option<&'static str> {
        self.inner.derivative_limitation()
    }

    fn bounding_box(&self) -> Aabb {
        let b = self.inner.bounding_box();
        let moved = Aabb::from_points(b.corners().map(|c| self.rotation * (c - self.pivot) + self.pivot + self.translation));
        moved.grown(2.0 * self.offset.abs() + self.param.as_ref().map_or(0.0, |(_, d)| 2.0 * d))
    }

    fn lipschitz_bound(&self, b: &Aabb) -> f64 {
        self.inner.lipschitz_bound(&self.inner_box(b)) + self.param_lipschitz
    }

    fn hessian_bound(&self, b: &Aabb) -> f64 {
        if self.param.is_some() {
            f64::INFINITY
        } else {
            self.inner.hessian_bound(&self.inner_box(b))
        }
    }

    fn value_bounds(&self, b: &Aabb) -> Interval {
        let i = self.inner.value_bounds(&self.inner_box(b));
        let d = self.param.as_ref().map_or(0.0, |(_, d)| *d);
        Interval::new(i.lo - self.offset - d, i.hi - self.offset + d)
    }

    fn trace_params(&self) -> TraceParams {
        self.inner.trace_params()
    }

    fn first_hit(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
        if self.is_rigid_only() {
            let r = Ray::new(self.to_inner(ray.origin), self.rotation.inverse() * ray.dir);
            return self.inner.first_hit(&r, tmin, tmax);
        }
        generic_first_hit(self, ray, tmin, tmax)
    }

    fn line_crossings(&self, ray: &Ray, out: &mut Vec<RayHit>) {
        if self.is_rigid_only() {
            let r = Ray::new(self.to_inner(ray.origin), self.rotation.inverse() * ray.dir);
            return self.inner.line_crossings(&r, out);
        }
        generic_line_crossings(self, ray, out)
    }
}
