//! Ray queries on a [`GridSdf`]: a 3D-DDA walk over bricks in index space
//! (where the ray stays a line with the same parameter t), skipping bricks whose
//! bounds exclude φ = 0 and searching the others with the brick's own bounds on
//! |dφ/dt| and |d²φ/dt²| along the ray (see [`crate::trace`]).
//!
//! Hit tolerance ([`crate::TraceParams::for_voxel`], h = voxel size): |φ(hit)| ≤ 1e-7·h or
//! the root is bracketed within 1e-9·h; crossings closer together than 1e-4·h may
//! be missed (no tunnelling through anything thicker). The second-order step is
//! used for the cubic mode only (the trilinear gradient jumps across cell faces).

use glam::DVec3;

use crate::aabb::Aabb;
use crate::bricks::BRICK;
use crate::grid::{GridSdf, Interp};
use crate::surface::{ImplicitSurface, Ray, RayHit};
use crate::trace::{Advance, LineFn, Searcher};

/// Number of grid evaluations made by ray queries (feature `count-evals`, for
/// profiling the tracer).
#[cfg(feature = "count-evals")]
pub static EVALS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

struct IndexLine<'a> {
    g: &'a GridSdf,
    so: DVec3,
    sd: DVec3,
}

impl LineFn for IndexLine<'_> {
    #[inline]
    fn f(&self, t: f64) -> f64 {
        self.g.value_index(self.so + t * self.sd)
    }
    #[inline]
    fn fd(&self, t: f64) -> (f64, f64) {
        #[cfg(feature = "count-evals")]
        EVALS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let (v, g) = self.g.value_grad_index(self.so + t * self.sd);
        (v, g.dot(self.sd))
    }
}

/// Walk the crossings of `ray` with t in [t0, t1], calling `on_hit` for each in
/// order until it returns `false`.
fn walk(g: &GridSdf, ray: &Ray, t0: f64, t1: f64, mut on_hit: impl FnMut(RayHit) -> bool) {
    let m = g.to_index();
    let so = m.transform_point3(ray.origin);
    let sd = m.transform_vector3(ray.dir);
    let (lo, hi) = g.domain();
    let Some((ta, tb)) = Aabb::new(lo, hi).clip_ray(so, sd, t0, t1) else {
        return;
    };
    let lf = IndexLine { g, so, sd };
    let params = g.trace_params();
    let dir_len = ray.dir.length();
    // Created lazily: a ray that only crosses empty bricks never evaluates φ.
    let mut searcher: Option<Searcher> = None;
    let mut skipped_sign = 0.0;
    let mut t_cur = ta;
    let bricks = &g.bricks;
    let bs = BRICK as f64;
    let o = bricks.origin;
    let start = bricks.brick_of((so + sd * ta).to_array());
    let mut b = start.map(|v| v as isize);
    let mut step = [0isize; 3];
    let mut tnext = [f64::INFINITY; 3];
    let mut tdelta = [f64::INFINITY; 3];
    for d in 0..3 {
        if sd[d] > 0.0 {
            step[d] = 1;
            tnext[d] = (o + (b[d] + 1) as f64 * bs - so[d]) / sd[d];
            tdelta[d] = bs / sd[d];
        } else if sd[d] < 0.0 {
            step[d] = -1;
            tnext[d] = (o + b[d] as f64 * bs - so[d]) / sd[d];
            tdelta[d] = -bs / sd[d];
        }
    }
    let sdv = sd.to_array();
    let cubic = g.interp() == Interp::Cubic;
    loop {
        let t_exit = tnext[0].min(tnext[1]).min(tnext[2]).min(tb);
        let info = bricks.get([b[0] as usize, b[1] as usize, b[2] as usize]);
        let brick_sign = if info.vmin > 0.0 { 1.0 } else { -1.0 };
        let skip = g.skip_empty
            && info.excludes_zero()
            && match &searcher {
                Some(se) => brick_sign == se.sigma,
                None => skipped_sign == 0.0 || skipped_sign == brick_sign,
            };
        let lip = info.lip_along(sdv);
        let hess = if cubic { info.hess_along(sdv) } else { f64::INFINITY };
        if skip {
            match &mut searcher {
                Some(se) => se.skip_to(t_exit, lip, hess),
                None => skipped_sign = brick_sign,
            }
            t_cur = t_cur.max(t_exit);
        } else if searcher.as_mut().is_some_and(|se| se.skip_proven(t_exit, lip, hess)) {
            // The last evaluation already proves this brick root-free along the ray.
        } else {
            let se = searcher.get_or_insert_with(|| {
                if skipped_sign == 0.0 {
                    Searcher::new(&params, &lf, t_cur, dir_len)
                } else {
                    Searcher::with_side(&params, &lf, t_cur, dir_len, skipped_sign)
                }
            });
            loop {
                match se.advance(&lf, t_exit, tb, lip, hess) {
                    Advance::Bracket(a, c) => {
                        // The brick's curvature bound holds only inside the brick.
                        let (hit, far) = se.refine(&lf, a, c, if c <= t_exit { hess } else { f64::INFINITY });
                        if !on_hit(se.hit(hit)) {
                            return;
                        }
                        se.cross(far);
                    }
                    Advance::End => break,
                    Advance::GaveUp => return,
                }
            }
        }
        if t_exit >= tb {
            return;
        }
        let d = if tnext[0] <= tnext[1] && tnext[0] <= tnext[2] {
            0
        } else if tnext[1] <= tnext[2] {
            1
        } else {
            2
        };
        b[d] += step[d];
        if b[d] < 0 || b[d] >= bricks.nb[d] as isize {
            return;
        }
        tnext[d] += tdelta[d];
    }
}

/// First crossing with t ∈ (tmin, tmax] (see [`ImplicitSurface::first_hit`]).
pub fn first_hit(g: &GridSdf, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
    let mut out = None;
    walk(g, ray, tmin, tmax, |h| {
        out = Some(h);
        false
    });
    out
}

/// Every crossing along the whole line (see [`ImplicitSurface::line_crossings`]).
pub fn line_crossings(g: &GridSdf, ray: &Ray, out: &mut Vec<RayHit>) {
    out.clear();
    walk(g, ray, f64::NEG_INFINITY, f64::INFINITY, |h| {
        out.push(h);
        true
    });
}
