//! [`DynSurface`]: a shared trait object that is itself an [`ImplicitSurface`], so that
//! surfaces chosen at run time (from a scene file) can be combined by
//! `isopath_sdf::SmoothCsg`, which is generic over its operands.

use std::sync::Arc;

use glam::{DMat3, DVec3};
use isopath_sdf::trace::TraceParams;
use isopath_sdf::{Aabb, ImplicitSurface, Interval, Prefilter, Ray, RayHit, Stencil};

/// A shared implicit surface behind a pointer; every method forwards.
#[derive(Clone)]
pub struct DynSurface(pub Arc<dyn ImplicitSurface>);

impl ImplicitSurface for DynSurface {
    fn value(&self, x: DVec3) -> f64 {
        self.0.value(x)
    }
    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        self.0.value_grad(x)
    }
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        self.0.value_grad_hess(x)
    }
    fn param_count(&self) -> usize {
        self.0.param_count()
    }
    fn grid_resolution(&self) -> Option<[usize; 3]> {
        self.0.grid_resolution()
    }
    fn max_stencil_len(&self) -> usize {
        self.0.max_stencil_len()
    }
    fn param_stencil(&self, x: DVec3, out: &mut Stencil) {
        self.0.param_stencil(x, out)
    }
    fn param_prefilter(&self) -> Option<Prefilter> {
        self.0.param_prefilter()
    }
    fn derivative_limitation(&self) -> Option<&'static str> {
        self.0.derivative_limitation()
    }
    fn bounding_box(&self) -> Aabb {
        self.0.bounding_box()
    }
    fn lipschitz_bound(&self, b: &Aabb) -> f64 {
        self.0.lipschitz_bound(b)
    }
    fn hessian_bound(&self, b: &Aabb) -> f64 {
        self.0.hessian_bound(b)
    }
    fn value_bounds(&self, b: &Aabb) -> Interval {
        self.0.value_bounds(b)
    }
    fn orientation_bounds(&self, b: &Aabb, c: DVec3) -> Interval {
        self.0.orientation_bounds(b, c)
    }
    fn trace_params(&self) -> TraceParams {
        self.0.trace_params()
    }
    fn first_hit(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
        self.0.first_hit(ray, tmin, tmax)
    }
    fn line_crossings(&self, ray: &Ray, out: &mut Vec<RayHit>) {
        self.0.line_crossings(ray, out)
    }
}
