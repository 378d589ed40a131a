//! Redistancing: bring a grid back to |∇φ| ≈ 1 without moving its zero set by
//! more than a small fraction of a voxel (docs/math.md#shape-optimization), and the
//! fast-sweeping Eikonal solver it and [`crate::mesh_to_sdf()`] share.
//!
//! Steps: (1) at nodes next to a sign change of φ (evaluated with the grid's own
//! interpolation at the nodes) set d = φ/|∇φ|, the first-order distance to the zero
//! set, and freeze them; (2) solve |∇d| = 1 elsewhere by fast sweeping (Zhao 2005:
//! Gauss–Seidel with the Godunov upwind update, 8 sweep orders, repeated until no
//! change); (3) for a cubic grid, turn the node values into B-spline coefficients
//! that interpolate them ([`crate::Prefilter`]), so that the new zero set is the zero set
//! of an interpolant of distances, not shifted by the smoothing of the spline.
//!
//! Spacing: the world length of one index step per axis (assumes the placement's
//! axes are orthogonal: scale, rotation, translation; not shear).

use rayon::prelude::*;

use crate::grid::{GridSdf, Interp};
use crate::prefilter::Prefilter;
use crate::surface::ImplicitSurface;

/// Solve |∇d| = 1 for unsigned distances `d` (x fastest, resolution `res`, world
/// spacing `h` per axis). Entries with `frozen[i]` keep their value; the others
/// start at infinity or at an upper bound and only decrease.
pub fn fast_sweep(res: [usize; 3], h: [f64; 3], d: &mut [f64], frozen: &[bool]) {
    let [nx, ny, nz] = res;
    let idx = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
    for _round in 0..4 {
        let mut changed = false;
        for dir in 0..8 {
            let xs: Vec<usize> = if dir & 1 == 0 { (0..nx).collect() } else { (0..nx).rev().collect() };
            let ys: Vec<usize> = if dir & 2 == 0 { (0..ny).collect() } else { (0..ny).rev().collect() };
            let zs: Vec<usize> = if dir & 4 == 0 { (0..nz).collect() } else { (0..nz).rev().collect() };
            for &k in &zs {
                for &j in &ys {
                    for &i in &xs {
                        let id = idx(i, j, k);
                        if frozen[id] {
                            continue;
                        }
                        let (sy, sz) = (nx, nx * ny);
                        let lo_hi = |a: usize, n: usize, st: usize| {
                            let lo = if a > 0 { d[id - st] } else { f64::INFINITY };
                            let hi = if a + 1 < n { d[id + st] } else { f64::INFINITY };
                            lo.min(hi)
                        };
                        let a = [lo_hi(i, nx, 1), lo_hi(j, ny, sy), lo_hi(k, nz, sz)];
                        // u > min_d a_d: nothing to gain when that is already ≥ d.
                        if a[0].min(a[1]).min(a[2]) >= d[id] {
                            continue;
                        }
                        let u = godunov(a, h);
                        if u < d[id] {
                            if d[id] - u > 1e-12 * u.max(1e-30) {
                                changed = true;
                            }
                            d[id] = u;
                        }
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
}

/// The Godunov upwind solution u of Σ_d ((u − a_d)⁺/h_d)² = 1 given the smallest
/// neighbour values a_d per axis.
fn godunov(a: [f64; 3], h: [f64; 3]) -> f64 {
    // Neighbours sorted by value (no allocation: this runs per node per sweep).
    let mut p = [(a[0], h[0]), (a[1], h[1]), (a[2], h[2])];
    if p[0].0 > p[1].0 {
        p.swap(0, 1);
    }
    if p[1].0 > p[2].0 {
        p.swap(1, 2);
    }
    if p[0].0 > p[1].0 {
        p.swap(0, 1);
    }
    let finite = p.iter().filter(|x| x.0.is_finite()).count();
    if finite == 0 {
        return f64::INFINITY;
    }
    // One-sided update, valid when it does not exceed the next neighbour.
    let u1 = p[0].0 + p[0].1;
    if finite == 1 || u1 <= p[1].0 {
        return u1;
    }
    let mut u = f64::INFINITY;
    // Use the m smallest neighbours while the solution exceeds the next one.
    let (mut sa, mut sb, mut sc) = (0.0, 0.0, -1.0);
    for m in 1..=finite {
        let (v, hd) = p[m - 1];
        let w = 1.0 / (hd * hd);
        sa += w;
        sb += -2.0 * v * w;
        sc += v * v * w;
        let disc = sb * sb - 4.0 * sa * sc;
        if disc < 0.0 {
            break;
        }
        u = (-sb + disc.sqrt()) / (2.0 * sa);
        if m == finite || u <= p[m].0 {
            break;
        }
    }
    u
}

/// World spacing of one index step per axis, from the world-to-index map.
pub(crate) fn spacing(to_index: &glam::DAffine3) -> [f64; 3] {
    let m = to_index.inverse().matrix3;
    [m.x_axis.length(), m.y_axis.length(), m.z_axis.length()]
}

/// A redistanced copy of `g` (same resolution, placement and mode).
pub fn redistance(g: &GridSdf) -> GridSdf {
    let res = g.res();
    let [nx, ny, _] = res;
    let n = g.data().len();
    let node = |id: usize| (id % nx, (id / nx) % ny, id / (nx * ny));
    // (φ, |∇φ|) at every node: 16 bytes a node.
    let vals: Vec<(f64, f64)> = (0..n)
        .into_par_iter()
        .map(|id| {
            let (i, j, k) = node(id);
            let (v, gr) = g.value_grad(g.node_position(i, j, k));
            (v, gr.length())
        })
        .collect();
    let mut d = vec![f64::INFINITY; n];
    let mut frozen = vec![false; n];
    let idx = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
    let h = spacing(&g.to_index());
    let voxel = h[0].max(h[1]).max(h[2]);
    for id in 0..n {
        let (i, j, k) = node(id);
        let (v, gl) = vals[id];
        let s = v < 0.0;
        // Per axis, the distance to the nearest sign change on an edge from this node
        // (linear interpolation of φ along the edge): ∞ where neither edge changes sign.
        let mut edge = [f64::INFINITY; 3];
        for (axis, (di, dj, dk)) in
            [(0, (1i64, 0i64, 0i64)), (0, (-1, 0, 0)), (1, (0, 1, 0)), (1, (0, -1, 0)), (2, (0, 0, 1)), (2, (0, 0, -1))]
        {
            let (a, b, c) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
            if a < 0 || b < 0 || c < 0 || a >= res[0] as i64 || b >= res[1] as i64 || c >= res[2] as i64 {
                continue;
            }
            let w = vals[idx(a as usize, b as usize, c as usize)].0;
            if (w < 0.0) != s {
                edge[axis] = edge[axis].min(h[axis] * v.abs() / (v - w).abs().max(f64::MIN_POSITIVE));
            }
        }
        if edge.iter().any(|e| e.is_finite()) {
            // A crossing on an edge is (to first order) a point of the zero set, less
            // than a voxel away. φ/|∇φ| can exceed a voxel by any factor where |∇φ| ≈ 0
            // at a node next to the surface (a spline that rings after a prefilter), and
            // repeated passes fed such values back into the prefilter and grew without
            // bound: there the distance to the plane through the crossings found
            // replaces it.
            let first_order = if gl > 1e-12 { v.abs() / gl } else { f64::INFINITY };
            d[id] = if first_order <= voxel { first_order } else { 1.0 / edge.iter().map(|e| 1.0 / (e * e)).sum::<f64>().sqrt() };
            frozen[id] = true;
        }
    }
    fast_sweep(res, h, &mut d, &frozen);
    let far = h.iter().zip(res).map(|(h, n)| h * n as f64).sum::<f64>();
    let mut out: Vec<f64> = (0..n)
        .map(|id| {
            let u = if d[id].is_finite() { d[id] } else { far };
            if vals[id].0 < 0.0 {
                -u
            } else {
                u
            }
        })
        .collect();
    if g.interp() == Interp::Cubic {
        Prefilter { res }.apply(&mut out);
    }
    let mut r = g.clone();
    r.set_data(out.into_iter().map(|v| v as f32).collect());
    r
}

/// A grid of resolution `res` representing the same surface (same placement and
/// mode): the old grid is evaluated at the new nodes and, for a cubic grid,
/// prefiltered so that the new spline interpolates the old one there (for
/// coarse-to-fine optimization, docs/math.md#shape-optimization).
pub fn upsample(g: &GridSdf, res: [usize; 3]) -> GridSdf {
    let from_index = GridSdf::world_to_index(res, g.interp(), g.to_world()).inverse();
    let n = res[0] * res[1] * res[2];
    let mut v: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|id| {
            let (i, j, k) = (id % res[0], (id / res[0]) % res[1], id / (res[0] * res[1]));
            g.value(from_index.transform_point3(glam::DVec3::new(i as f64, j as f64, k as f64)))
        })
        .collect();
    if g.interp() == Interp::Cubic {
        Prefilter { res }.apply(&mut v);
    }
    let mut out = GridSdf::new(res, v.into_iter().map(|x| x as f32).collect(), g.interp(), g.to_world());
    out.copy_settings_from(g);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn godunov_one_and_two_sided() {
        assert!((godunov([1.0, f64::INFINITY, f64::INFINITY], [0.5; 3]) - 1.5).abs() < 1e-15);
        let u = godunov([0.0, 0.0, f64::INFINITY], [1.0; 3]);
        assert!((u - 0.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn prefilter_interpolates() {
        let res = [5, 4, 3];
        let v0: Vec<f64> = (0..60).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let mut c = v0.clone();
        Prefilter { res }.apply(&mut c);
        let g = GridSdf::new(res, c.iter().map(|&x| x as f32).collect(), Interp::Cubic, glam::DAffine3::IDENTITY);
        for k in 0..3 {
            for j in 0..4 {
                for i in 0..5 {
                    let v = g.value(g.node_position(i, j, k));
                    assert!((v - v0[(k * 4 + j) * 5 + i]).abs() < 1e-5, "{v}");
                }
            }
        }
    }
}
