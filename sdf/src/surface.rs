//! The one trait every implicit surface implements, and the small value types of its
//! API (rays, hits, parameter stencils).

use glam::{DMat3, DVec3};
use smallvec::SmallVec;

use crate::aabb::Aabb;
use crate::interval::Interval;
use crate::prefilter::Prefilter;
use crate::trace::{self, TraceParams};

/// A ray (or a whole line) `origin + t·dir`. `dir` need not be unit length: every
/// `t` the queries return is in units of `dir`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin (t = 0).
    pub origin: DVec3,
    /// Direction (any non-zero length).
    pub dir: DVec3,
}

impl Ray {
    /// The ray `origin + t·dir`.
    pub fn new(origin: DVec3, dir: DVec3) -> Self {
        Self { origin, dir }
    }

    /// The point at parameter `t`.
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.dir
    }
}

/// A crossing of φ = 0 along a ray: a sign change of φ, located to the surface's
/// [`TraceParams`] tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Ray parameter of the crossing.
    pub t: f64,
    /// `true` where φ goes from positive to negative along `dir` (the ray enters the
    /// solid), `false` where it leaves it.
    pub entering: bool,
}

/// One entry of a parameter stencil: for parameter `index` (a grid coefficient
/// θ_j), `weight` = ∂φ(x)/∂θ_j = w_j(x) and `grad` = ∂∇φ(x)/∂θ_j = ∇w_j(x) in world
/// units (docs/math.md (M2): φ(x; θ) = Σ_j θ_j w_j(x); used for V_j = −w_j/|∇φ|
/// and for the direct part of the normal's derivative, docs/math.md#material-form).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StencilEntry {
    /// Index into the surface's parameter vector (`0..param_count()`).
    pub index: usize,
    /// w_j(x).
    pub weight: f64,
    /// ∇w_j(x), world units.
    pub grad: DVec3,
}

/// Entries a [`Stencil`] holds without allocating: 64 taps of one tricubic grid, twice
/// over for a CSG node with a grid on each side. Surfaces with denser parameter
/// derivatives (a neural SDF: every network weight at every point) spill to the heap
/// once; a reused stencil keeps that capacity, so it allocates only on first use.
pub const MAX_STENCIL: usize = 128;

/// A buffer the caller owns and reuses, so that asking for the sparse parameter
/// derivative allocates nothing in a sample loop. Entries may repeat an index (taps
/// clamped at a grid border): consumers must accumulate (`+=`), never overwrite.
#[derive(Clone, Debug, Default)]
pub struct Stencil {
    entries: SmallVec<[StencilEntry; MAX_STENCIL]>,
}

impl Stencil {
    /// An empty stencil.
    pub fn new() -> Self {
        Self { entries: SmallVec::new() }
    }

    /// Remove all entries (keeping the capacity).
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    /// Append an entry.
    #[inline]
    pub fn push(&mut self, e: StencilEntry) {
        self.entries.push(e);
    }

    /// Append `n` zeroed entries and return them to be filled in.
    pub(crate) fn grow(&mut self, n: usize) -> &mut [StencilEntry] {
        let len = self.entries.len();
        self.entries.resize(len + n, StencilEntry::default());
        &mut self.entries[len..]
    }

    /// The entries written so far.
    pub fn as_slice(&self) -> &[StencilEntry] {
        &self.entries
    }

    /// Mutable access to the entries written so far (for scaling by a chain rule).
    pub fn as_mut_slice(&mut self) -> &mut [StencilEntry] {
        &mut self.entries
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are no entries.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// An implicit surface φ(x) = 0, inside φ < 0 (docs/math.md (M1)).
///
/// Contract for every method: no NaN or infinity is returned for finite input.
/// Where ∇φ is undefined (|∇φ| ≈ 0: a sphere's centre, a torus' core circle) an
/// implementation returns a zero gradient and Hessian and documents it; callers
/// dividing by |∇φ| must guard (docs/math.md#robustness-near-grazing-configurations).
pub trait ImplicitSurface: Send + Sync {
    /// φ(x).
    fn value(&self, x: DVec3) -> f64;

    /// (φ(x), ∇φ(x)).
    fn value_grad(&self, x: DVec3) -> (f64, DVec3);

    /// (φ(x), ∇φ(x), H(x) = ∇²φ(x)), all in world units.
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3);

    /// Number of the surface's own differentiable parameters θ (grid coefficients);
    /// analytic surfaces have none.
    fn param_count(&self) -> usize {
        0
    }

    /// For a grid, its resolution (x, y, z), whose coefficient (i, j, k) is parameter
    /// (k·ny + j)·nx + i; `None` for surfaces whose parameters are not a grid.
    fn grid_resolution(&self) -> Option<[usize; 3]> {
        None
    }

    /// The most entries [`ImplicitSurface::param_stencil`] ever writes (64 for a
    /// tricubic grid, 8 for trilinear, 0 for analytic surfaces).
    fn max_stencil_len(&self) -> usize {
        0
    }

    /// Write the sparse derivative of φ and ∇φ at `x` with respect to the
    /// parameters into `out` (cleared first): entries (j, w_j(x), ∇w_j(x)) such that
    /// ∂φ/∂θ_j = Σ w_j and ∂∇φ/∂θ_j = Σ ∇w_j over the entries with index j.
    fn param_stencil(&self, _x: DVec3, out: &mut Stencil) {
        out.clear();
    }

    /// The linear map c = P θ from the parameters θ to the coefficients c that
    /// [`ImplicitSurface::param_stencil`] indexes, where they differ: an interpolating
    /// cubic grid, whose parameters are the samples and whose coefficients are their
    /// prefilter (docs/math.md (M5a)). `None` (the default): the stencil's indices are
    /// the parameters. The estimators map directions through P and gradients through Pᵀ
    /// (docs/math.md (M5b)).
    fn param_prefilter(&self) -> Option<Prefilter> {
        None
    }

    /// Why derivatives with respect to this surface's motion or parameters cannot be
    /// estimated, if they cannot (a trilinear grid: most of its silhouette lies on the
    /// creases between cells, which the boundary terms do not sample); `None` (the
    /// default) when they can. Forward rendering is unaffected.
    fn derivative_limitation(&self) -> Option<&'static str> {
        None
    }

    /// This surface as a dense grid, if it is one, so that tools and bindings can read
    /// a grid's values, resolution and placement back from a scene (`None` for every
    /// other surface).
    fn as_grid(&self) -> Option<&crate::GridSdf> {
        None
    }

    /// A box containing the whole surface φ = 0 (and where ray queries search).
    fn bounding_box(&self) -> Aabb;

    /// An upper bound on |∇φ| over the box `b` (the Lipschitz constant that makes
    /// sphere tracing conservative).
    fn lipschitz_bound(&self, b: &Aabb) -> f64;

    /// An upper bound on the spectral norm of the Hessian over `b`, or infinity when
    /// none is known (then tracing uses first-order steps only).
    fn hessian_bound(&self, _b: &Aabb) -> f64 {
        f64::INFINITY
    }

    /// Range bound of φ over the box `b`: every φ(x), x ∈ b, lies in the interval.
    /// Default: the centred form φ(m) ± L·r (m the centre, r the half diagonal).
    fn value_bounds(&self, b: &Aabb) -> Interval {
        Interval::centered(self.value(b.center()), self.lipschitz_bound(b) * b.radius())
    }

    /// Range bound over `b` of the orientation function ψ_c(x) = ∇φ(x)·(c − x),
    /// whose zero set meets φ = 0 in the silhouette seen from `c`
    /// (docs/math.md (M17), (M7)). Default: the meet of the centred form
    /// ψ(m) ± (M·max|c − x| + L)·r (since ∇ψ = H(c − x) − ∇φ) and the interval
    /// product Σ_d [∇φ]_d·[c − x]_d with [∇φ]_d ⊂ ∇φ(m)_d ± M·r, clipped to ±L.
    fn orientation_bounds(&self, b: &Aabb, c: DVec3) -> Interval {
        default_orientation_bounds(self, b, c)
    }

    /// Tolerances of the ray queries (see [`TraceParams`]).
    fn trace_params(&self) -> TraceParams {
        TraceParams::for_scale(self.bounding_box().radius())
    }

    /// The first crossing of φ = 0 along `ray` with `t ∈ (tmin, tmax]`. A ray that
    /// starts on the surface (|φ| within tolerance at `tmin`) does not report its
    /// start point; the side it leaves to is read from the directional derivative.
    fn first_hit(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
        trace::generic_first_hit(self, ray, tmin, tmax)
    }

    /// Every crossing of φ = 0 along the whole line through `ray` (t from −∞ to ∞)
    /// inside the bounding box, in increasing t, written into `out` (cleared first;
    /// reuse it to avoid allocation). Needed by the proxy-surface sampler
    /// (docs/math.md#grazing-points).
    fn line_crossings(&self, ray: &Ray, out: &mut Vec<RayHit>) {
        trace::generic_line_crossings(self, ray, out)
    }
}

/// The default orientation bound of [`ImplicitSurface::orientation_bounds`], for
/// implementors that override other methods but want this one.
pub fn default_orientation_bounds<S: ImplicitSurface + ?Sized>(s: &S, b: &Aabb, c: DVec3) -> Interval {
    let m = b.center();
    let r = b.radius();
    let lip = s.lipschitz_bound(b);
    let hess = s.hessian_bound(b);
    let (_, g) = s.value_grad(m);
    let psi_m = g.dot(c - m);
    let far = b.max_distance(c);
    let centred = if hess.is_finite() { Interval::centered(psi_m, (hess * far + lip) * r) } else { Interval::EVERYTHING };
    let mut prod = Interval::point(0.0);
    for d in 0..3 {
        let gi =
            if hess.is_finite() { Interval::centered(g[d], hess * r).meet(&Interval::new(-lip, lip)) } else { Interval::new(-lip, lip) };
        prod = prod + gi * Interval::new(c[d] - b.max[d], c[d] - b.min[d]);
    }
    prod.meet(&centred)
}

/// Forwarding implementations so that boxed, shared and borrowed surfaces (e.g.
/// `Arc<dyn ImplicitSurface>` in a scene, `Box<dyn ImplicitSurface>` inside a
/// [`crate::SmoothCsg`]) are surfaces too.
macro_rules! forward_surface {
    ($($ptr:ty),*) => {$(
        impl<S: ImplicitSurface + ?Sized> ImplicitSurface for $ptr {
            fn value(&self, x: DVec3) -> f64 { (**self).value(x) }
            fn value_grad(&self, x: DVec3) -> (f64, DVec3) { (**self).value_grad(x) }
            fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) { (**self).value_grad_hess(x) }
            fn param_count(&self) -> usize { (**self).param_count() }
            fn grid_resolution(&self) -> Option<[usize; 3]> { (**self).grid_resolution() }
            fn max_stencil_len(&self) -> usize { (**self).max_stencil_len() }
            fn param_stencil(&self, x: DVec3, out: &mut Stencil) { (**self).param_stencil(x, out) }
            fn param_prefilter(&self) -> Option<Prefilter> { (**self).param_prefilter() }
            fn derivative_limitation(&self) -> Option<&'static str> { (**self).derivative_limitation() }
            fn as_grid(&self) -> Option<&crate::GridSdf> { (**self).as_grid() }
            fn bounding_box(&self) -> Aabb { (**self).bounding_box() }
            fn lipschitz_bound(&self, b: &Aabb) -> f64 { (**self).lipschitz_bound(b) }
            fn hessian_bound(&self, b: &Aabb) -> f64 { (**self).hessian_bound(b) }
            fn value_bounds(&self, b: &Aabb) -> Interval { (**self).value_bounds(b) }
            fn orientation_bounds(&self, b: &Aabb, c: DVec3) -> Interval { (**self).orientation_bounds(b, c) }
            fn trace_params(&self) -> TraceParams { (**self).trace_params() }
            fn first_hit(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> { (**self).first_hit(ray, tmin, tmax) }
            fn line_crossings(&self, ray: &Ray, out: &mut Vec<RayHit>) { (**self).line_crossings(ray, out) }
        }
    )*};
}

forward_surface!(Box<S>, std::sync::Arc<S>, &S);
