//! Chamfer distance between surfaces, from point samples: the metric the paper
//! reports for inverse rendering (docs/math.md#shape-optimization).
//!
//! Units: world lengths (not squared). chamfer(A, B) = ½·(mean over a ∈ A of
//! d(a, B) + mean over b ∈ B of d(b, A)), symmetric. Two versions:
//! * [`mesh_chamfer`]: points sampled by area on each mesh, distance to the other
//!   mesh's triangles (exact point–triangle distance): unbiased, only Monte Carlo
//!   noise; use this one;
//! * [`chamfer_distance`]: point set to point set, as many papers compute it; it is
//!   biased upward by the sampling density (two samplings of the same surface with
//!   n points on area A give about 0.4·√(A/n)).

use glam::DVec3;
use rayon::prelude::*;

use crate::aabb::Aabb;
use crate::mesh::{closest_point_on_triangle, tri_area, TriMesh};
use crate::rng::SplitMix64;

/// `n` points uniformly distributed by area on `mesh` (deterministic for a seed).
pub fn sample_surface_points(mesh: &TriMesh, n: usize, seed: u64) -> Vec<DVec3> {
    sample_surface_points_with_faces(mesh, n, seed).into_iter().map(|(p, _)| p).collect()
}

/// [`sample_surface_points`] with the triangle each point lies on.
pub fn sample_surface_points_with_faces(mesh: &TriMesh, n: usize, seed: u64) -> Vec<(DVec3, u32)> {
    let mut cdf = Vec::with_capacity(mesh.triangles.len());
    let mut acc = 0.0;
    for t in 0..mesh.triangles.len() {
        acc += tri_area(mesh.triangle(t));
        cdf.push(acc);
    }
    if acc <= 0.0 {
        return Vec::new();
    }
    let mut r = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let u = r.next_f64() * acc;
            let t = cdf.partition_point(|&c| c < u).min(cdf.len() - 1);
            let [a, b, c] = mesh.triangle(t);
            let (mut s, mut q) = (r.next_f64(), r.next_f64());
            if s + q > 1.0 {
                s = 1.0 - s;
                q = 1.0 - q;
            }
            (a + (b - a) * s + (c - a) * q, t as u32)
        })
        .collect()
}

/// A uniform grid of buckets over a box, with a ring search for nearest queries
/// (shared by [`PointGrid`] and [`TriangleGrid`]).
struct Buckets {
    bbox: Aabb,
    cell: f64,
    dims: [usize; 3],
}

impl Buckets {
    /// About `items / per_cell` cells over `bbox`, at most 256 per axis.
    fn new(bbox: Aabb, items: usize, per_cell: f64) -> Self {
        let s = bbox.size();
        let vol = s.x.max(1e-9) * s.y.max(1e-9) * s.z.max(1e-9);
        let cell = (per_cell * vol / items.max(1) as f64).cbrt().max(s.max_element() / 256.0);
        let dims = (s / cell).ceil().to_array().map(|d| (d as usize).clamp(1, 256));
        Self { bbox, cell, dims }
    }

    fn count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Cell coordinates of `p` (clamped).
    fn coord(&self, p: DVec3) -> [usize; 3] {
        let c = ((p - self.bbox.min) / self.cell).floor();
        std::array::from_fn(|d| (c[d].max(0.0) as usize).min(self.dims[d] - 1))
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Visit buckets in rings of growing Chebyshev radius around `p`'s cell until
    /// no closer item can remain; `visit(bucket, best)` returns the updated best
    /// distance.
    fn nearest(&self, p: DVec3, mut visit: impl FnMut(usize, f64) -> f64) -> f64 {
        let c = self.coord(p).map(|v| v as i64);
        let mut best = f64::INFINITY;
        let maxr = *self.dims.iter().max().unwrap_or(&1) as i64;
        let outside = self.bbox.distance(p);
        for r in 0..=maxr {
            // Items in rings ≥ r are at least (r − 1)·cell away (beyond the box distance).
            if best.is_finite() && ((r - 1).max(0) as f64) * self.cell > best + outside {
                break;
            }
            for dz in -r..=r {
                for dy in -r..=r {
                    for dx in -r..=r {
                        if dx.abs().max(dy.abs()).max(dz.abs()) != r {
                            continue;
                        }
                        let q = [c[0] + dx, c[1] + dy, c[2] + dz];
                        if (0..3).any(|d| q[d] < 0 || q[d] >= self.dims[d] as i64) {
                            continue;
                        }
                        best = visit(self.index(q.map(|v| v as usize)), best);
                    }
                }
            }
        }
        best
    }
}

/// A uniform bucket grid over points for nearest-neighbour distance queries.
pub struct PointGrid {
    grid: Buckets,
    start: Vec<usize>,
    points: Vec<DVec3>,
}

impl PointGrid {
    /// Index `points` (about 2 points per bucket).
    pub fn new(points: &[DVec3]) -> Self {
        let grid = Buckets::new(Aabb::from_points(points.iter().copied()).grown(1e-9), points.len(), 2.0);
        let n = grid.count();
        let mut start = vec![0usize; n + 1];
        for &p in points {
            start[grid.index(grid.coord(p)) + 1] += 1;
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut sorted = vec![DVec3::ZERO; points.len()];
        for &p in points {
            let k = grid.index(grid.coord(p));
            sorted[fill[k]] = p;
            fill[k] += 1;
        }
        Self { grid, start, points: sorted }
    }

    /// Distance from `p` to the nearest indexed point (infinity if none).
    pub fn nearest_distance(&self, p: DVec3) -> f64 {
        if self.points.is_empty() {
            return f64::INFINITY;
        }
        self.grid.nearest(p, |k, best| self.points[self.start[k]..self.start[k + 1]].iter().fold(best, |b, q| b.min((*q - p).length())))
    }
}

/// A uniform bucket grid over the triangles of a mesh for point-to-mesh distance.
pub struct TriangleGrid<'a> {
    mesh: &'a TriMesh,
    grid: Buckets,
    buckets: Vec<Vec<u32>>,
}

impl<'a> TriangleGrid<'a> {
    /// Bucket every triangle into the cells its bounding box meets.
    pub fn new(mesh: &'a TriMesh) -> Self {
        let grid = Buckets::new(mesh.bounding_box().grown(1e-9), mesh.triangles.len(), 1.0);
        let mut buckets = vec![Vec::new(); grid.count()];
        for t in 0..mesh.triangles.len() {
            let tb = Aabb::from_points(mesh.triangle(t));
            let (lo, hi) = (grid.coord(tb.min), grid.coord(tb.max));
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        buckets[grid.index([x, y, z])].push(t as u32);
                    }
                }
            }
        }
        Self { mesh, grid, buckets }
    }

    /// Distance from `p` to the nearest triangle (infinity for an empty mesh).
    pub fn distance(&self, p: DVec3) -> f64 {
        self.nearest(p).map_or(f64::INFINITY, |(d, _)| d)
    }

    /// Distance from `p` to the nearest triangle and that triangle's index (None for
    /// an empty mesh).
    pub fn nearest(&self, p: DVec3) -> Option<(f64, u32)> {
        if self.mesh.triangles.is_empty() {
            return None;
        }
        let mut nearest_triangle = 0;
        let d = self.grid.nearest(p, |k, best| {
            self.buckets[k].iter().fold(best, |b, &t| {
                let d = (closest_point_on_triangle(p, self.mesh.triangle(t as usize)) - p).length();
                if d < b {
                    nearest_triangle = t;
                    d
                } else {
                    b
                }
            })
        });
        Some((d, nearest_triangle))
    }
}

/// Mean over `a` of the distance to the nearest point of `b` (one-sided).
pub fn one_sided_distance(a: &[DVec3], b: &[DVec3]) -> f64 {
    let g = PointGrid::new(b);
    a.par_iter().map(|&p| g.nearest_distance(p)).sum::<f64>() / a.len().max(1) as f64
}

/// Symmetric Chamfer distance between two point sets (see the module docs).
pub fn chamfer_distance(a: &[DVec3], b: &[DVec3]) -> f64 {
    0.5 * (one_sided_distance(a, b) + one_sided_distance(b, a))
}

/// Symmetric Chamfer distance between two meshes: `n` area-uniform points on each
/// (seeded), exact distance to the other mesh, ½·(mean_A + mean_B).
pub fn mesh_chamfer(a: &TriMesh, b: &TriMesh, n: usize, seed: u64) -> f64 {
    let one = |from: &TriMesh, to: &TriMesh, s: u64| {
        let g = TriangleGrid::new(to);
        let pts = sample_surface_points(from, n, s);
        pts.par_iter().map(|&p| g.distance(p)).sum::<f64>() / pts.len().max(1) as f64
    };
    0.5 * (one(a, b, seed) + one(b, a, seed ^ 0x5eed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_matches_brute_force() {
        let mut r = SplitMix64::new(5);
        let pts: Vec<DVec3> = (0..500).map(|_| DVec3::new(r.next_f64(), r.next_f64() * 0.1, r.next_f64())).collect();
        let g = PointGrid::new(&pts);
        for _ in 0..200 {
            let p = DVec3::new(r.range(-1.0, 2.0), r.range(-1.0, 2.0), r.range(-1.0, 2.0));
            let brute = pts.iter().map(|q| (*q - p).length()).fold(f64::INFINITY, f64::min);
            assert!((g.nearest_distance(p) - brute).abs() < 1e-12);
        }
        assert_eq!(chamfer_distance(&pts, &pts), 0.0);
    }

    #[test]
    fn mesh_chamfer_of_offset_planes() {
        let quad = |z: f64| TriMesh {
            vertices: vec![DVec3::new(0.0, 0.0, z), DVec3::new(1.0, 0.0, z), DVec3::new(1.0, 1.0, z), DVec3::new(0.0, 1.0, z)],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        assert!((mesh_chamfer(&quad(0.0), &quad(0.01), 1000, 1) - 0.01).abs() < 1e-12);
        assert!(mesh_chamfer(&quad(0.0), &quad(0.0), 1000, 1) < 1e-15);
    }
}
