//! Robust root search along a line: the engine behind every ray query.
//!
//! Sphere tracing made conservative and fast (docs/math.md#robustness-near-grazing-configurations,
//! docs/architecture.md#isopath-sdf), on a segment where the caller knows a bound `L` on |dφ/dt| and
//! (optionally) a bound `M` on |d²φ/dt²|. Every step evaluates φ and dφ/dt
//! together (for a grid they cost about one memory pass either way). With
//! f = σφ > 0 (σ the sign of φ on the current side) and f′ = σ dφ/dt:
//!
//! 1. the safe step is the larger of the first-order distance f/L and the
//!    second-order one, the positive root of f + f′s − ½Ms² = 0: no root of φ can
//!    be closer. The second one makes a ray that leaves the surface tangentially
//!    (f ≈ 0, f′ ≈ 0⁺) grow its steps geometrically instead of crawling with
//!    ≈ 2/(κ t₀) first-order steps (docs/math.md#robustness-near-grazing-configurations);
//! 2. when approaching (f′ < 0), first try the Newton point t + f/|f′| overshot
//!    by 2% (and at most [`TraceParams::newton_reach`] ahead): a sign change there
//!    brackets the root at once; otherwise the point is accepted as the next
//!    position only if the safe reach forward from t plus the safe reach backward
//!    from t_N (same first- and second-order bounds) cover [t, t_N], proving it
//!    root-free (this accepts the undershooting Newton steps of convex surfaces),
//!    else the safe step is taken;
//! 3. a bracket is refined by safeguarded Newton (bisection when Newton leaves
//!    the bracket) to |φ| ≤ [`TraceParams::tol_value`] or a bracket shorter than
//!    [`TraceParams::tol_len`].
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
    /// Longest Newton jump tried (it may reach past the current brick to find a
    /// sign change).
    pub newton_reach: f64,
    /// Most steps per query; a query that runs out reports no (further) hit.
    pub max_steps: u32,
}

impl TraceParams {
    /// Tolerances relative to a length scale `s` (an analytic surface's size):
    /// tol_value = 1e-10 s, tol_len = 1e-11 s, min_step = 1e-6 s, newton_reach = 0.25 s.
    pub fn for_scale(s: f64) -> Self {
        Self { tol_value: 1e-10 * s, tol_len: 1e-11 * s, min_step: 1e-6 * s, newton_reach: 0.25 * s, max_steps: 4000 }
    }

    /// Tolerances relative to a grid's voxel size `h` (world units):
    /// tol_value = 1e-7 h, tol_len = 1e-9 h, min_step = 1e-4 h, newton_reach = 8 h (one brick: Newton tries stay in the
    /// neighbourhood whose curvature bound the grid tracer supplies).
    pub fn for_voxel(h: f64) -> Self {
        Self { tol_value: 1e-7 * h, tol_len: 1e-9 * h, min_step: 1e-4 * h, newton_reach: 8.0 * h, max_steps: 2000 }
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
    /// f ≤ 0 at `last_pos` (the search is moving along a region where φ = 0 exactly:
    /// a zero plateau is one crossing in and one out, not one per step).
    last_zero: bool,
    /// Started on the surface and not yet left its tolerance band.
    pub on_surface: bool,
    steps: u32,
    cache: [(f64, f64, f64); 2],
    /// Last exact evaluation (t, f, f′) on the current side, and the largest
    /// bounds L, M met since: everything up to its safe reach is root-free.
    anchor: (f64, f64, f64),
    acc_l: f64,
    acc_m: f64,
    tol_value: f64,
    /// tol_len in ray parameter units.
    pub tol_t: f64,
    /// min_step in ray parameter units.
    pub min_step_t: f64,
    reach_t: f64,
    max_steps: u32,
}

impl Searcher {
    /// Resume at `t0` on a side already known (after empty bricks were skipped
    /// from the ray's start): no on-surface treatment.
    pub fn with_side<F: LineFn>(p: &TraceParams, lf: &F, t0: f64, dir_len: f64, sigma: f64) -> Self {
        let mut s = Self::new(p, lf, t0, dir_len);
        s.sigma = sigma;
        s.on_surface = false;
        s
    }

    /// Start at `t0`; `dir_len` = |dir| converts world lengths to parameters.
    pub fn new<F: LineFn>(p: &TraceParams, lf: &F, t0: f64, dir_len: f64) -> Self {
        let inv = if dir_len > 0.0 { 1.0 / dir_len } else { 0.0 };
        let (phi, d) = lf.fd(t0);
        let on_surface = phi.abs() <= p.tol_value;
        let sigma = if on_surface {
            // On the surface: the ray belongs to the side it leaves to, read from the
            // directional derivative when the ray is clearly transversal, else
            // (tangential: the curvature decides) from probes a few min_steps ahead.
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
            last_zero: false,
            on_surface,
            steps: 0,
            cache: [(t0, phi, d), (f64::NAN, 0.0, 0.0)],
            anchor: (t0, f64::NAN, 0.0),
            acc_l: 0.0,
            acc_m: 0.0,
            tol_value: p.tol_value,
            tol_t: p.tol_len * inv,
            min_step_t: p.min_step * inv,
            reach_t: p.newton_reach * inv,
            max_steps: p.max_steps,
        }
    }

    #[inline]
    fn eval<F: LineFn>(&mut self, lf: &F, t: f64) -> (f64, f64) {
        if self.cache[0].0 == t {
            return (self.cache[0].1, self.cache[0].2);
        }
        if self.cache[1].0 != t {
            let (v, d) = lf.fd(t);
            self.cache[1] = (t, v, d);
        }
        self.cache.swap(0, 1);
        (self.cache[0].1, self.cache[0].2)
    }

    /// Move to `t` without searching (an empty brick was skipped: the bound proved
    /// φ keeps its sign there); `lip_t`, `hess_t` are that brick's bounds.
    pub fn skip_to(&mut self, t: f64, lip_t: f64, hess_t: f64) {
        self.t = self.t.max(t);
        self.last_pos = self.t;
        self.last_zero = false;
        self.acc_l = self.acc_l.max(lip_t);
        self.acc_m = self.acc_m.max(hess_t);
    }

    /// Before searching a segment ending at `t_end` with bounds `lip_t`, `hess_t`:
    /// move as far as the last exact evaluation proves root-free (with the largest
    /// bounds met since it). Returns true when that covers the whole segment, which
    /// then needs no evaluation at all.
    pub fn skip_proven(&mut self, t_end: f64, lip_t: f64, hess_t: f64) -> bool {
        let (ta, f, fp) = self.anchor;
        if self.on_surface || f.is_nan() {
            return false;
        }
        self.acc_l = self.acc_l.max(lip_t);
        self.acc_m = self.acc_m.max(hess_t);
        let s1 = if self.acc_l > 0.0 { f / self.acc_l } else { f64::INFINITY };
        let reach = ta + s1.max(safe_reach(f, fp, self.acc_m));
        if reach > self.t {
            self.t = reach.min(t_end);
            self.last_pos = self.t;
        }
        reach >= t_end
    }

    /// Search `[t, t_end]`, where `lip_t` bounds |dφ/dt| and `hess_t` bounds
    /// |d²φ/dt²| (infinity: unknown) there; `wide.1` bounds |d²φ/dt²| on
    /// [t, min(t + reach, wide.0)] beyond the segment (a brick's neighbourhood), where
    /// Newton tries may look for a sign change.
    ///
    /// A sign change found by a Newton try is returned as a bracket only when φ is
    /// provably monotone on it ((t_N − t)·M < |f′(t)| + |f′(t_N)| with both slopes
    /// downhill: a single root, so refinement finds the first one); otherwise the
    /// search goes on with safe steps. With no curvature bound at all (M infinite)
    /// the bracket is accepted unproven.
    pub fn advance<F: LineFn>(&mut self, lf: &F, t_end: f64, wide: (f64, f64), lip_t: f64, hess_t: f64) -> Advance {
        let (t_max, hess_wide) = wide;
        let mut newton_failed = false;
        let mut tried_beyond = false;
        loop {
            let (phi, dphi) = self.eval(lf, self.t);
            let f = self.sigma * phi;
            if self.on_surface {
                // A ray that starts on the surface: no crossing is reported until it
                // has left the surface's tolerance band.
                self.on_surface = f <= self.tol_value;
            } else if (f < 0.0 || (f == 0.0 && !self.last_zero)) && self.t > self.last_pos {
                return Advance::Bracket(self.last_pos, self.t);
            }
            let f = f.max(0.0);
            let fp = self.sigma * dphi;
            self.last_pos = self.t;
            self.last_zero = f == 0.0;
            if !self.on_surface {
                self.anchor = (self.t, f, fp);
                self.acc_l = lip_t;
                self.acc_m = hess_t;
            }
            if self.t >= t_end {
                return Advance::End;
            }
            if self.steps >= self.max_steps {
                return Advance::GaveUp;
            }
            self.steps += 1;
            let s1 = if lip_t > 0.0 { f / lip_t } else { f64::INFINITY };
            let s2 = safe_reach(f, fp, hess_t);
            let safe = s1.max(s2);
            if fp < 0.0 && !self.on_surface && !newton_failed {
                let tn = f / -fp;
                if tn < self.reach_t && tn * 1.02 > safe {
                    let free = self.t + tn * 1.02 + 10.0 * self.tol_t;
                    // φ′ stays below min(f′ + M(s − t), f′_N + M(t_N − s)) < 0 on [t, t_N]
                    // when (t_N − t)·M < |f′| + |f′_N| (both slopes downhill).
                    let monotone = |len: f64, m: f64, fp2: f64| !m.is_finite() || len * m < -fp - fp2.min(0.0);
                    if free > t_end && free <= t_max && !tried_beyond && monotone(free - self.t, hess_wide, 0.0) {
                        // Past the segment, with the neighbourhood's curvature bound.
                        tried_beyond = true;
                        let (pb, db) = self.eval(lf, free);
                        if self.sigma * pb <= 0.0 && monotone(free - self.t, hess_wide, self.sigma * db) {
                            return Advance::Bracket(self.t, free);
                        }
                    }
                    let tt = free.min(t_end);
                    let (p2, d2) = self.eval(lf, tt);
                    let (f2, fp2) = (self.sigma * p2, self.sigma * d2);
                    if f2 <= 0.0 {
                        if monotone(tt - self.t, hess_t, fp2) {
                            return Advance::Bracket(self.t, tt);
                        }
                        newton_failed = true;
                        self.t = (self.t + safe.max(self.min_step_t)).min(tt);
                        continue;
                    }
                    // Root-free backward reach from tt (same bounds, reversed).
                    let b1 = if lip_t > 0.0 { f2 / lip_t } else { f64::INFINITY };
                    let b2 = safe_reach(f2, -fp2, hess_t);
                    if safe + b1.max(b2) >= tt - self.t {
                        self.t = tt;
                        continue;
                    }
                    newton_failed = true;
                }
            } else {
                newton_failed = false;
            }
            self.t = (self.t + safe.max(self.min_step_t)).min(t_end);
        }
    }

    /// Locate the root in the bracket `[a, b]`. Returns (hit, far): `hit` with
    /// |φ| ≤ tol_value or within tol_len of the root, `far` ≥ hit a point where φ
    /// already has the new sign (where the search resumes after [`Searcher::cross`]).
    ///
    /// `hess_t` (a bound on |d²φ/dt²| over the bracket, or infinity) lets the last
    /// Newton step go unevaluated when Taylor's bound ½·M·δ² (δ the step) already
    /// certifies |φ| ≤ tol_value at its end.
    pub fn refine<F: LineFn>(&mut self, lf: &F, a: f64, b: f64, hess_t: f64) -> (f64, f64) {
        let s = self.sigma;
        let (mut a, mut b) = (a, b);
        let (pa, da) = self.eval(lf, a);
        let (pb, db) = self.eval(lf, b);
        let (fa, fb) = (s * pa, s * pb);
        // Start Newton from the end with the smaller |f|.
        let (mut x, mut fx, mut dx) = if fa.abs() < fb.abs() { (a, fa, s * da) } else { (b, fb, s * db) };
        for _ in 0..100 {
            if fx.abs() <= self.tol_value {
                return (x, if fx <= 0.0 { x } else { b });
            }
            if b - a <= self.tol_t {
                break;
            }
            let mut xn = if dx != 0.0 { x - fx / dx } else { f64::NAN };
            let step = xn - x;
            if xn > a && xn < b && 0.5 * hess_t * step * step <= self.tol_value {
                return (xn, if fx <= 0.0 { x } else { b });
            }
            if !(xn > a && xn < b) {
                xn = 0.5 * (a + b);
            }
            let (p, d) = self.eval(lf, xn);
            (x, fx, dx) = (xn, s * p, s * d);
            if fx > 0.0 {
                a = x;
            } else {
                b = x;
            }
        }
        let (pa, _) = self.eval(lf, a);
        let (pb, _) = self.eval(lf, b);
        (if pa.abs() < pb.abs() { a } else { b }, b)
    }

    /// Record a crossing resolved at `far`: continue on the other side.
    pub fn cross(&mut self, far: f64) {
        self.anchor.1 = f64::NAN;
        self.sigma = -self.sigma;
        self.t = far;
        self.last_pos = far;
        self.last_zero = false;
    }

    /// The hit record for a crossing refined at `t` from the current side.
    pub fn hit(&self, t: f64) -> RayHit {
        RayHit { t, entering: self.sigma > 0.0 }
    }
}

/// Second-order root-free reach: the positive root of f + f′s − ½Ms² (f ≥ 0),
/// within which φ cannot vanish when |φ″| ≤ M; 0 when M is unknown (infinite).
#[inline]
fn safe_reach(f: f64, fp: f64, m: f64) -> f64 {
    if m.is_finite() && m > 0.0 {
        (fp + (fp * fp + 2.0 * m * f).sqrt()) / m
    } else if m == 0.0 {
        if fp < 0.0 {
            f / -fp
        } else {
            f64::INFINITY
        }
    } else {
        0.0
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
    let (t0, t1) = search_box(s).clip_ray(ray.origin, ray.dir, tmin, tmax)?;
    let (lip, hess) = segment_bounds(s, ray, t0, t1);
    let lf = SurfaceLine { s, ray: *ray };
    let mut se = Searcher::new(&s.trace_params(), &lf, t0, ray.dir.length());
    match se.advance(&lf, t1, (t1, hess), lip, hess) {
        Advance::Bracket(a, b) => {
            let t = se.refine(&lf, a, b, hess).0;
            Some(se.hit(t))
        }
        _ => None,
    }
}

/// The box the generic ray queries search: the bounding box grown by four minimum steps.
/// A surface may lie on its bounding box (a box's faces are its box's): clipped to the
/// box itself, a ray would start on the surface, or a rounding error inside it, and miss
/// the face it enters through; from a little outside it sees the crossing.
fn search_box<S: ImplicitSurface + ?Sized>(s: &S) -> Aabb {
    s.bounding_box().grown(4.0 * s.trace_params().min_step)
}

/// [`ImplicitSurface::line_crossings`] for any surface (see [`generic_first_hit`]).
pub fn generic_line_crossings<S: ImplicitSurface + ?Sized>(s: &S, ray: &Ray, out: &mut Vec<RayHit>) {
    out.clear();
    let Some((t0, t1)) = search_box(s).clip_ray(ray.origin, ray.dir, f64::NEG_INFINITY, f64::INFINITY) else {
        return;
    };
    let (lip, hess) = segment_bounds(s, ray, t0, t1);
    let lf = SurfaceLine { s, ray: *ray };
    let mut se = Searcher::new(&s.trace_params(), &lf, t0, ray.dir.length());
    while let Advance::Bracket(a, b) = se.advance(&lf, t1, (t1, hess), lip, hess) {
        let (hit, far) = se.refine(&lf, a, b, hess);
        out.push(se.hit(hit));
        se.cross(far);
    }
}
