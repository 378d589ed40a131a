//! [`Occupancy`]: a 16³ bit grid over an implicit surface's bounding box marking the
//! cells whose conservative range bound of φ contains 0. A ray that crosses no marked
//! cell cannot meet the surface, so the renderer skips the (much costlier) sphere
//! tracing for it: on the target scene ~70% of the tracer calls were such misses.

use glam::DVec3;
use isopath_sdf::{Aabb, ImplicitSurface};

/// Cells per axis (2⁴: the octree depth used to build it).
pub const OCC_RES: usize = 16;
const DEPTH: u32 = 4;

/// A coarse occupancy grid of a surface's zero set.
#[derive(Clone, Debug, PartialEq)]
pub struct Occupancy {
    /// The box the grid covers (the surface's declared bounding box).
    pub bbox: Aabb,
    bits: [u64; OCC_RES * OCC_RES * OCC_RES / 64],
    /// The union of the marked cells (a tight box of the zero set).
    pub tight: Aabb,
}

impl Occupancy {
    /// Build by octree subdivision with [`ImplicitSurface::value_bounds`], pruning
    /// boxes whose bound excludes 0. The 64 subtrees below level 2 are searched in
    /// parallel (a shape is rebuilt for every new surface of an optimization); their
    /// marks are OR-ed and their tight boxes joined, so the result does not depend on
    /// the thread count.
    pub fn build(s: &dyn ImplicitSurface) -> Self {
        use rayon::prelude::*;
        const TOP: u32 = 2;
        let bbox = s.bounding_box();
        // Bounds are taken on boxes grown by 1e-3 of a leaf cell, so rounding in the
        // DDA (a crossing a hair outside the visited cell) cannot skip the surface.
        let eps = 1e-3 * (bbox.max - bbox.min).max_element() / OCC_RES as f64;
        let mut top = vec![(bbox, [0usize; 3])];
        for _ in 0..TOP {
            top = top.iter().filter(|(b, _)| admits(s, b, eps)).flat_map(|(b, cell)| children(b, *cell)).collect();
        }
        let empty = || Occupancy { bbox, bits: [0; OCC_RES * OCC_RES * OCC_RES / 64], tight: bbox };
        let parts: Vec<(Occupancy, Option<Aabb>)> = top
            .par_iter()
            .map(|(b, cell)| {
                let (mut part, mut tight) = (empty(), None);
                part.rec(s, b, *cell, DEPTH - TOP, eps, &mut tight);
                (part, tight)
            })
            .collect();
        let mut occ = empty();
        let mut tight: Option<Aabb> = None;
        for (part, t) in parts {
            for (a, b) in occ.bits.iter_mut().zip(part.bits) {
                *a |= b;
            }
            if let Some(t) = t {
                tight = Some(tight.map_or(t, |a| a.union(&t)));
            }
        }
        occ.tight = match tight {
            Some(t) => t.intersection(&bbox),
            None => Aabb::new(bbox.center(), bbox.center()),
        };
        occ
    }

    fn rec(&mut self, s: &dyn ImplicitSurface, b: &Aabb, cell: [usize; 3], depth: u32, eps: f64, tight: &mut Option<Aabb>) {
        if !admits(s, b, eps) {
            return;
        }
        if depth == 0 {
            let i = (cell[2] * OCC_RES + cell[1]) * OCC_RES + cell[0];
            self.bits[i / 64] |= 1 << (i % 64);
            let g = b.grown(eps);
            *tight = Some(match tight {
                Some(a) => a.union(&g),
                None => g,
            });
            return;
        }
        for (child, index) in children(b, cell) {
            self.rec(s, &child, index, depth - 1, eps, tight);
        }
    }

    #[inline]
    fn get(&self, x: usize, y: usize, z: usize) -> bool {
        let i = (z * OCC_RES + y) * OCC_RES + x;
        self.bits[i / 64] >> (i % 64) & 1 == 1
    }

    /// Number of marked cells.
    pub fn count(&self) -> usize {
        self.bits.iter().map(|b| b.count_ones() as usize).sum()
    }

    /// Whether the segment o + t d, t ∈ \[t0, t1\] (already clipped to `bbox`), crosses
    /// a marked cell.
    #[inline]
    pub fn crosses(&self, o: DVec3, d: DVec3, inv_d: DVec3, t0: f64, t1: f64) -> bool {
        self.span(o, d, inv_d, t0, t1, true).is_some()
    }

    /// The parameter span \[first entry, last exit\] of the marked cells the segment
    /// o + t d, t ∈ \[t0, t1\] crosses (3D DDA, Amanatides and Woo 1987; cells are closed
    /// boxes), or `None` when it crosses none. Every crossing of the surface on the
    /// segment lies inside the span, and the segment points just outside it are in
    /// unmarked (grown) cells, where |φ| is bounded away from 0. With `first_only` the
    /// walk stops at the first marked cell (the span is then not complete).
    #[inline]
    pub fn span(&self, o: DVec3, d: DVec3, inv_d: DVec3, t0: f64, t1: f64, first_only: bool) -> Option<(f64, f64)> {
        let size = self.bbox.max - self.bbox.min;
        let cell = size / OCC_RES as f64;
        let p = o + d * t0;
        let rel = (p - self.bbox.min) / cell;
        let mut idx = [0i64; 3];
        let mut step = [0i64; 3];
        let mut tnext = [f64::INFINITY; 3];
        let mut tdelta = [f64::INFINITY; 3];
        for a in 0..3 {
            idx[a] = (rel[a].floor() as i64).clamp(0, OCC_RES as i64 - 1);
            if d[a] > 0.0 {
                step[a] = 1;
                tnext[a] = t0 + ((idx[a] + 1) as f64 * cell[a] + self.bbox.min[a] - p[a]) * inv_d[a];
                tdelta[a] = cell[a] * inv_d[a];
            } else if d[a] < 0.0 {
                step[a] = -1;
                tnext[a] = t0 + (idx[a] as f64 * cell[a] + self.bbox.min[a] - p[a]) * inv_d[a];
                tdelta[a] = -cell[a] * inv_d[a];
            }
        }
        let mut t_enter = t0;
        let mut span: Option<(f64, f64)> = None;
        loop {
            let a = if tnext[0] < tnext[1] {
                if tnext[0] < tnext[2] {
                    0
                } else {
                    2
                }
            } else if tnext[1] < tnext[2] {
                1
            } else {
                2
            };
            let t_exit = tnext[a].min(t1);
            if self.get(idx[0] as usize, idx[1] as usize, idx[2] as usize) {
                span = Some((span.map_or(t_enter, |s| s.0), t_exit));
                if first_only {
                    return span;
                }
            }
            if tnext[a] > t1 {
                return span;
            }
            idx[a] += step[a];
            if idx[a] < 0 || idx[a] >= OCC_RES as i64 {
                return span;
            }
            t_enter = tnext[a];
            tnext[a] += tdelta[a];
        }
    }
}

/// Whether the bound of φ over `b` grown by `eps` admits 0.
fn admits(s: &dyn ImplicitSurface, b: &Aabb, eps: f64) -> bool {
    let r = s.value_bounds(&b.grown(eps));
    r.lo <= 0.0 && r.hi >= 0.0
}

/// The eight octants of `b` with their cell indices one level down.
fn children(b: &Aabb, cell: [usize; 3]) -> [(Aabb, [usize; 3]); 8] {
    let c = b.center();
    std::array::from_fn(|k| {
        let pick = |axis: usize| (k >> axis) & 1;
        let lo = DVec3::new(
            if pick(0) == 0 { b.min.x } else { c.x },
            if pick(1) == 0 { b.min.y } else { c.y },
            if pick(2) == 0 { b.min.z } else { c.z },
        );
        let hi = DVec3::new(
            if pick(0) == 0 { c.x } else { b.max.x },
            if pick(1) == 0 { c.y } else { b.max.y },
            if pick(2) == 0 { c.z } else { b.max.z },
        );
        (Aabb::new(lo, hi), [cell[0] * 2 + pick(0), cell[1] * 2 + pick(1), cell[2] * 2 + pick(2)])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::SampleStream;
    use glam::DAffine3;
    use isopath_sdf::{GridSdf, Interp, Ray, Torus};

    /// Conservative: every ray the surface's own tracer hits crosses a marked cell, the
    /// first crossing lies in the span and is found again when only the span is
    /// searched, and the grid rejects a good share of the rays through the box.
    #[test]
    fn occupancy_never_rejects_a_hit() {
        let c = DVec3::splat(0.5);
        let grid = GridSdf::from_fn([32; 3], Interp::Cubic, DAffine3::IDENTITY, |x| (x - c).length() - 0.3);
        let torus = Torus::new(DVec3::new(0.1, 0.2, -0.1), 0.6, 0.15);
        let surfaces: [&dyn ImplicitSurface; 2] = [&grid, &torus];
        for s in surfaces {
            let occ = Occupancy::build(s);
            assert!(occ.count() > 0 && occ.count() < OCC_RES * OCC_RES * OCC_RES, "marked {} of 4096, box {:?}", occ.count(), occ.bbox);
            let b = occ.bbox;
            let mut rng = SampleStream::new(3, 1, 4, 1);
            let (mut hits, mut rejected) = (0, 0);
            for _ in 0..20_000 {
                let p = b.min + (b.max - b.min) * DVec3::new(rng.next_1d(), rng.next_1d(), rng.next_1d());
                let z = 2.0 * rng.next_1d() - 1.0;
                let phi = std::f64::consts::TAU * rng.next_1d();
                let r = (1.0 - z * z).sqrt();
                let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
                let o = p - d * 3.0 * b.radius();
                let inv = d.recip();
                let Some((t0, t1)) = crate::shape::ray_box(&b, o, inv, f64::INFINITY) else { continue };
                let full = s.first_hit(&Ray::new(o, d), t0, t1);
                let hit = full.is_some();
                let crosses = occ.crosses(o, d, inv, t0, t1);
                assert!(!hit || crosses, "occupancy rejected a ray that hits the surface");
                if let Some(h) = full {
                    // Searching only the span finds the same first crossing.
                    let (a, b) = occ.span(o, d, inv, t0, t1, false).unwrap();
                    assert!(a <= h.t && h.t <= b, "hit {} outside the span [{a}, {b}]", h.t);
                    let again = s.first_hit(&Ray::new(o, d), a, b).expect("hit lost in the span");
                    assert!((again.t - h.t).abs() < 1e-6, "{} vs {}", again.t, h.t);
                }
                hits += hit as u32;
                rejected += !crosses as u32;
            }
            assert!(hits > 1000 && rejected > 1000, "hits {hits}, rejected {rejected}");
        }
    }
}
