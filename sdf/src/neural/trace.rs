//! Ray queries on a [`NeuralSdf`]: the domain is cut into bricks, each
//! with sound bounds on φ and on |∇φ| from the network's interval pass (computed once per
//! set of weights); a 3D-DDA walk skips the bricks whose φ bound excludes zero and sphere
//! traces the others with the brick's own Lipschitz bound (the conservative search of
//! [`crate::trace`], first-order steps: no curvature bound is known).

use glam::DVec3;
use rayon::prelude::*;

use super::NeuralSdf;
use crate::aabb::Aabb;
use crate::surface::{ImplicitSurface, Ray, RayHit};
use crate::trace::{Advance, LineFn, Searcher};

/// Bounds of one brick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrickBounds {
    /// Lower bound of φ.
    pub vmin: f64,
    /// Upper bound of φ.
    pub vmax: f64,
    /// Upper bound of |∇φ|.
    pub lip: f64,
    /// Upper bound of |∇φ_base| (part of `lip`).
    pub base_lip: f64,
    /// Upper bounds of the residual's |∂y/∂x_k|.
    pub residual: [f64; 3],
}

impl BrickBounds {
    /// A bound on |dφ/dt| along direction `d`: the smaller of |d|·L and
    /// |d|·L_base + Σ_k |d_k|·max|∂y/∂x_k|.
    pub fn lip_along(&self, d: DVec3) -> f64 {
        let per_axis =
            d.length() * self.base_lip + d.x.abs() * self.residual[0] + d.y.abs() * self.residual[1] + d.z.abs() * self.residual[2];
        per_axis.min(d.length() * self.lip)
    }
}

/// The bricks of a neural SDF's domain.
#[derive(Clone, Debug, PartialEq)]
pub struct Bricks {
    /// Bricks per axis.
    pub n: usize,
    /// Bounds, x fastest.
    pub info: Vec<BrickBounds>,
}

impl Bricks {
    /// Bounds of the n³ bricks of `s`'s domain. Bricks are bounded coarse first (a
    /// quarter of the resolution, when that divides it): a fine brick inside a coarse one
    /// whose φ bound excludes zero takes the coarse bounds (they hold on every part of the
    /// box), so only the bricks near the surface pay for an interval pass of their own.
    pub fn build(s: &NeuralSdf, n: usize) -> Bricks {
        let coarse = if n >= 16 && n % 4 == 0 { Some(Self::uniform(s, n / 4, None)) } else { None };
        Self::uniform(s, n, coarse.as_ref())
    }

    fn uniform(s: &NeuralSdf, n: usize, coarse: Option<&Bricks>) -> Bricks {
        let d = s.domain();
        let step = d.size() / n as f64;
        let info = (0..n * n * n)
            .into_par_iter()
            .map(|id| {
                let (i, j, k) = (id % n, (id / n) % n, id / (n * n));
                if let Some(c) = coarse {
                    let r = n / c.n;
                    let parent = c.info[((k / r) * c.n + j / r) * c.n + i / r];
                    if parent.vmin > 0.0 || parent.vmax < 0.0 {
                        return parent;
                    }
                }
                let lo = d.min + step * DVec3::new(i as f64, j as f64, k as f64);
                let b = Aabb::new(lo, lo + step);
                s.brick_bounds(&b)
            })
            .collect();
        Bricks { n, info }
    }
}

struct Line<'a> {
    s: &'a NeuralSdf,
    ray: Ray,
}

impl LineFn for Line<'_> {
    fn f(&self, t: f64) -> f64 {
        self.s.value(self.ray.at(t))
    }
    fn fd(&self, t: f64) -> (f64, f64) {
        let (v, g) = self.s.value_grad(self.ray.at(t));
        (v, g.dot(self.ray.dir))
    }
}

/// Walk the crossings of `ray` with t in [t0, t1], calling `on_hit` for each in order
/// until it returns `false`.
pub(crate) fn walk(s: &NeuralSdf, ray: &Ray, t0: f64, t1: f64, mut on_hit: impl FnMut(RayHit) -> bool) {
    let domain = s.domain();
    let Some((ta, tb)) = domain.clip_ray(ray.origin, ray.dir, t0, t1) else {
        return;
    };
    let bricks = s.bricks();
    let n = bricks.n;
    let size = domain.size() / n as f64;
    let (o, d) = (ray.origin, ray.dir);
    let dir_len = d.length();
    let params = s.trace_params();
    let lf = Line { s, ray: *ray };
    let p = ray.at(ta);
    let mut b = [0isize; 3];
    let mut step = [0isize; 3];
    let mut tnext = [f64::INFINITY; 3];
    let mut tdelta = [f64::INFINITY; 3];
    for k in 0..3 {
        b[k] = (((p[k] - domain.min[k]) / size[k]).floor() as isize).clamp(0, n as isize - 1);
        if d[k] > 0.0 {
            step[k] = 1;
            tnext[k] = (domain.min[k] + (b[k] + 1) as f64 * size[k] - o[k]) / d[k];
            tdelta[k] = size[k] / d[k];
        } else if d[k] < 0.0 {
            step[k] = -1;
            tnext[k] = (domain.min[k] + b[k] as f64 * size[k] - o[k]) / d[k];
            tdelta[k] = -size[k] / d[k];
        }
    }
    let mut searcher: Option<Searcher> = None;
    let mut skipped_sign = 0.0;
    let mut t_cur = ta;
    loop {
        let t_exit = tnext[0].min(tnext[1]).min(tnext[2]).min(tb).max(t_cur);
        let info = bricks.info[(b[2] as usize * n + b[1] as usize) * n + b[0] as usize];
        let lip = info.lip_along(d);
        let excludes = info.vmin > 0.0 || info.vmax < 0.0;
        let sign = if info.vmin > 0.0 { 1.0 } else { -1.0 };
        let skip = excludes
            && match &searcher {
                Some(se) => sign == se.sigma,
                None => skipped_sign == 0.0 || skipped_sign == sign,
            };
        if skip {
            match &mut searcher {
                Some(se) => se.skip_to(t_exit, lip, f64::INFINITY),
                None => skipped_sign = sign,
            }
        } else if searcher.as_mut().is_some_and(|se| se.skip_proven(t_exit, lip, f64::INFINITY)) {
        } else {
            let se = searcher.get_or_insert_with(|| {
                if skipped_sign == 0.0 {
                    Searcher::new(&params, &lf, t_cur, dir_len)
                } else {
                    Searcher::with_side(&params, &lf, t_cur, dir_len, skipped_sign)
                }
            });
            loop {
                match se.advance(&lf, t_exit, (t_exit, f64::INFINITY), lip, f64::INFINITY) {
                    Advance::Bracket(a, c) => {
                        let (hit, far) = se.refine(&lf, a, c, f64::INFINITY);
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
        t_cur = t_exit;
        if t_exit >= tb {
            return;
        }
        let k = if tnext[0] <= tnext[1] && tnext[0] <= tnext[2] {
            0
        } else if tnext[1] <= tnext[2] {
            1
        } else {
            2
        };
        b[k] += step[k];
        if b[k] < 0 || b[k] >= n as isize {
            return;
        }
        tnext[k] += tdelta[k];
    }
}
