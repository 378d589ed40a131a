//! Robust root search along a line: the engine behind every ray query.
//!
//! Sphere tracing made conservative and fast (RESEARCH.md §4.8, ARCHITECTURE.md
//! "sdf"), on a segment where the caller knows a bound `L` on |dφ/dt| and
//! (optionally) a bound `M` on |d²φ/dt²|:
//!
//! 1. far from the surface, step by the first-order safe distance f/L (f = σφ > 0,
//!    σ the sign of φ on the current side): no root can be closer;
//! 2. near it (f/L below [`TraceParams::near`]), also use the second-order safe
//!    distance, the positive root of f + f′s − ½Ms² = 0: a ray leaving the surface
//!    tangentially (f ≈ 0, f′ ≈ 0⁺) then grows its step geometrically instead of
//!    crawling with ≈ 2/(κ t₀) first-order steps (RESEARCH.md §4.8);
//! 3. when approaching (f′ < 0) try the Newton point slightly overshot: a sign
//!    change there brackets the root at once;
//! 4. refine a bracket by the Illinois variant of regula falsi to |φ| ≤
//!    [`TraceParams::tol_value`] or a bracket shorter than [`TraceParams::tol_len`].
//!
//! Steps never fall below [`TraceParams::min_step`]: that is the only place where a
//! root can be stepped over, and only inside a feature thinner than `min_step`
//! along the ray (two crossings closer than that). A crossing is a sign change:
//! a ray that only touches the surface tangentially reports no hit.

use crate::aabb::Aabb;
use crate::surface::{ImplicitSurface, Ray, RayHit};

/// Tolerances of the ray queries, in world lengths (converted to ray parameters
/// by the ray's direction length).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceParams {
    /// A refined hit has |φ| ≤ `tol_value` (or a bracket shorter than `tol_len`);
    /// a ray starting with |φ| ≤ `tol_value` is considered to start on the surface.
    pub tol_value: f64,
    /// Refinement stops when the bracket is shorter than this.
    pub tol_len: f64,
    /// Smallest step taken (features thinner than this along the ray may be missed).
    pub min_step: f64,
    /// Below this first-order step length the second-order and Newton steps are used.
    pub near: f64,
    /// Most steps per query; a query that runs out reports no (further) hit.
    pub max_steps: u32,
}

impl TraceParams {
    /// Tolerances relative to a length scale `s` (an analytic surface's size):
    /// tol_value = 1e-10 s, tol_len = 1e-11 s, min_step = 1e-6 s, near = 0.05 s.
    pub fn for_scale(s: f64) -> Self {
        Self { tol_value: 1e-10 * s, tol_len: 1e-11 * s, min_step: 1e-6 * s, near: 0.05 * s, max_steps: 4000 }
    }

    /// Tolerances relative to a grid's voxel size `h` (world units):
    /// tol_value = 1e-7 h, tol_len = 1e-9 h, min_step = 1e-4 h, near = h.
    pub fn for_voxel(h: f64) -> Self {
        Self { tol_value: 1e-7 * h, tol_len: 1e-9 * h, min_step: 1e-4 * h, near: h, max_steps: 2000 }
    }
}

/// φ restricted to a line, as a function of the ray parameter.
pub(crate) trait LineFn {
    /// φ(t).
    fn f(&self, t: f64) -> f64;
    /// (φ(t), dφ/dt).
    fn fd(&self, t: f64) -> (f64, f64);
}

/// Outcome of [`Searcher::advance`].
pub(crate) enum Advance {
    /// A sign change lies in `[a, b]` (and no root before `a` was skipped).
    Bracket(f64, f64),
    /// Reached the end of the segment without a sign change.
    End,
    /// Ran out of steps.
    GaveUp,
}

/// State of a root search that may span several segments (bricks).
pub(crate) struct Searcher {
    /// Current parameter.
    pub t: f64,
    /// Sign of φ on the current side (+1 outside, −1 inside).
    pub sigma: f64,
    last_pos: f64,
    on_surface: bool,
    steps: u32,
    tol_value: f64,
    tol_t: f64,
    min_step_t: f64,
    near_t: f64,
    max_steps: u32,
}

impl Searcher {
    /// Start at `t0`; `dir_len` = |dir| converts world lengths to parameters.
    pub fn new<F: LineFn>(p: &TraceParams, lf: &F, t0: f64, dir_len: f64) -> Self {
        let inv = if dir_len > 0.0 { 1.0 / dir_len } else { 0.0 };
        let phi = lf.f(t0);
        let on_surface = phi.abs() <= p.tol_value;
        let sigma = if on_surface {
            // On the surface: the ray belongs to the side it leaves to, read from the
            // directional derivative when the ray is clearly transversal, else
            // (tangential: the curvature decides) from probes a few min_steps ahead.
            let d = lf.fd(t0).1;
            let mut side = if d < 0.0 { -1.0 } else { 1.0 };
            if (d * p.min_step * inv).abs() <= p.tol_value {
                for k in 0..4 {
                    let v = lf.f(t0 + p.min_step * inv * 10f64.powi(k));
                    if v.abs() > p.tol_value {
                        side = v.signum();
                        break;
                    }
                }
            }
            side
        } else if phi < 0.0 {
            -1.0
        } else {
            1.0
        };
        Self {
            t: t0,
            sigma,
            last_pos: t0,
            on_surface,
            steps: 0,
            tol_value: p.tol_value,
            tol_t: p.tol_len * inv,
            min_step_t: p.min_step * inv,
            near_t: p.near * inv,
            max_steps: p.max_steps,
        }
    }

    /// Move to `t` without searching (an empty brick was skipped: the bound proved
    /// φ keeps its sign there).
    pub fn skip_to(&mut self, t: f64) {
        self.t = self.t.max(t);
        self.last_pos = self.t;
    }

    /// Search `[t, t_end]`, where `lip_t` bounds |dφ/dt| and `hess_t` bounds
    /// |d²φ/dt²| (infinity: unknown).
    pub fn advance<F: LineFn>(&mut self, lf: &F, t_end: f64, lip_t: f64, hess_t: f64) -> Advance {
        loop {
            let f = self.sigma * lf.f(self.t);
            if self.on_surface {
                // A ray that starts on the surface: no crossing is reported until it
                // has left the surface's tolerance band.
                self.on_surface = f <= self.tol_value;
            } else if f <= 0.0 && self.t > self.last_pos {
                return Advance::Bracket(self.last_pos, self.t);
            }
            let f = f.max(0.0);
            self.last_pos = self.t;
            if self.t >= t_end {
                return Advance::End;
            }
            if self.steps >= self.max_steps {
                return Advance::GaveUp;
            }
            self.steps += 1;
            let mut step = if lip_t > 0.0 { f / lip_t } else { f64::INFINITY };
            if step < self.near_t {
                let fp = self.sigma * lf.fd(self.t).1;
                if fp < 0.0 && !self.on_surface {
                    let tn = f / -fp;
                    if tn < self.near_t {
                        let tt = (self.t + tn * 1.02 + 10.0 * self.tol_t).min(t_end);
                        if self.sigma * lf.f(tt) <= 0.0 {
                            return Advance::Bracket(self.t, tt);
                        }
                    }
                }
                let s2 = if hess_t.is_finite() && hess_t > 0.0 {
                    (fp + (fp * fp + 2.0 * hess_t * f).sqrt()) / hess_t
                } else if hess_t == 0.0 {
                    if fp < 0.0 { f / -fp } else { f64::INFINITY }
                } else {
                    0.0
                };
                step = step.max(s2);
            }
            step = step.max(self.min_step_t);
            self.t = (self.t + step).min(t_end);
        }
    }

    /// Locate the root in the bracket `[a, b]`. Returns (hit, far): `hit` with
    /// |φ| ≤ tol_value or within tol_len of the root, `far` ≥ hit a point where φ
    /// already has the new sign (where the search resumes after [`Searcher::cross`]).
    pub fn refine<F: LineFn>(&self, lf: &F, a: f64, b: f64) -> (f64, f64) {
        let s = self.sigma;
        let (mut a, mut b) = (a, b);
        let (mut fa, mut fb) = (s * lf.f(a), s * lf.f(b));
        let mut side = 0i8;
        for _ in 0..200 {
            if b - a <= self.tol_t {
                break;
            }
            let mut m = if fa - fb > 0.0 { a + (b - a) * fa / (fa - fb) } else { 0.5 * (a + b) };
            if !(m > a && m < b) {
                m = 0.5 * (a + b);
            }
            let fm = s * lf.f(m);
            if fm.abs() <= self.tol_value {
                return (m, if fm <= 0.0 { m } else { b });
            }
            if fm > 0.0 {
                a = m;
                fa = fm;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            } else {
                b = m;
                fb = fm;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            }
        }
        (if fa.abs() < fb.abs() { a } else { b }, b)
    }

    /// Record a crossing resolved at `far`: continue on the other side.
    pub fn cross(&mut self, far: f64) {
        self.sigma = -self.sigma;
        self.t = far;
        self.last_pos = far;
    }

    /// The hit record for a crossing refined at `t` from the current side.
    pub fn hit(&self, t: f64) -> RayHit {
        RayHit { t, entering: self.sigma > 0.0 }
    }
}

/// φ of a surface along a ray.
pub(crate) struct SurfaceLine<'a, S: ?Sized> {
    pub s: &'a S,
    pub ray: Ray,
}

impl<S: ImplicitSurface + ?Sized> LineFn for SurfaceLine<'_, S> {
    fn f(&self, t: f64) -> f64 {
        self.s.value(self.ray.at(t))
    }
    fn fd(&self, t: f64) -> (f64, f64) {
        let (v, g) = self.s.value_grad(self.ray.at(t));
        (v, g.dot(self.ray.dir))
    }
}

fn segment_bounds<S: ImplicitSurface + ?Sized>(s: &S, ray: &Ray, t0: f64, t1: f64) -> (f64, f64) {
    let seg = Aabb::from_points([ray.at(t0), ray.at(t1)]);
    let dl = ray.dir.length();
    (s.lipschitz_bound(&seg) * dl, s.hessian_bound(&seg) * dl * dl)
}

/// [`ImplicitSurface::first_hit`] for any surface, from its global
/// [`ImplicitSurface::lipschitz_bound`] and [`ImplicitSurface::hessian_bound`]
/// over the bounding box of the clipped segment.
pub fn generic_first_hit<S: ImplicitSurface + ?Sized>(s: &S, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
    let (t0, t1) = s.bounding_box().clip_ray(ray.origin, ray.dir, tmin, tmax)?;
    let (lip, hess) = segment_bounds(s, ray, t0, t1);
    let lf = SurfaceLine { s, ray: *ray };
    let mut se = Searcher::new(&s.trace_params(), &lf, t0, ray.dir.length());
    match se.advance(&lf, t1, lip, hess) {
        Advance::Bracket(a, b) => Some(se.hit(se.refine(&lf, a, b).0)),
        _ => None,
    }
}

/// [`ImplicitSurface::line_crossings`] for any surface (see [`generic_first_hit`]).
pub fn generic_line_crossings<S: ImplicitSurface + ?Sized>(s: &S, ray: &Ray, out: &mut Vec<RayHit>) {
    out.clear();
    let Some((t0, t1)) = s.bounding_box().clip_ray(ray.origin, ray.dir, f64::NEG_INFINITY, f64::INFINITY) else {
        return;
    };
    let (lip, hess) = segment_bounds(s, ray, t0, t1);
    let lf = SurfaceLine { s, ray: *ray };
    let mut se = Searcher::new(&s.trace_params(), &lf, t0, ray.dir.length());
    while let Advance::Bracket(a, b) = se.advance(&lf, t1, lip, hess) {
        let (hit, far) = se.refine(&lf, a, b);
        out.push(se.hit(hit));
        se.cross(far);
    }
}
