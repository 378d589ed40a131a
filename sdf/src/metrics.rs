//! Reconstruction quality of a mesh against a target mesh: the metrics that
//! multi-view reconstruction papers report, beside Chamfer distance
//! (docs/math.md#reconstruction-metrics).
//!
//! From `n` area-uniform points on each mesh, each with its face normal, and the exact
//! closest point on the other mesh:
//! * **accuracy** (result → target) and **completeness** (target → result): the mean
//!   distances in each direction; their mean is [`crate::mesh_chamfer`];
//! * **normal consistency**: the mean of |n_p · n_q| over both directions, q the closest
//!   point of p on the other mesh (1 for identical surfaces; a lumpy surface lowers it
//!   even when it is close);
//! * **F-score** at a distance τ: the harmonic mean of precision (the share of result
//!   points within τ of the target) and recall (the share of target points within τ of
//!   the result);
//! * the **topology** of the result: connected components (triangles sharing a vertex
//!   position) and whether it is watertight (every edge shared by exactly two
//!   triangles).

use std::collections::HashMap;

/// Points sampled on each mesh when a reconstruction is measured (by `optimize` and the
/// Python helpers alike, so that their figures compare).
pub const METRIC_POINTS: usize = 10_000;
/// Their seed: every measurement of a result uses the same points.
pub const METRIC_SEED: u64 = 7;

/// The zero set of a grid as the mesh a reconstruction is measured on: marching
/// tetrahedra over max(n, 48)³ cells of its box, n its resolution along x (a coarse grid
/// is meshed finer than its own cells, so its spline surface, not the mesher, is measured).
pub fn grid_surface_mesh(g: &crate::GridSdf) -> TriMesh {
    let n = g.res()[0].max(48);
    crate::extract_mesh(g, &crate::ImplicitSurface::bounding_box(g), [n; 3])
}

/// Cells per axis of the mesh a surface other than a grid (a neural SDF) is measured on.
pub const SURFACE_MESH_CELLS: usize = 64;

/// The zero set of any surface as the mesh a reconstruction is measured on: a grid's by
/// [`grid_surface_mesh`], any other's by marching tetrahedra over
/// [`SURFACE_MESH_CELLS`]³ cells of its bounding box.
pub fn surface_mesh(s: &dyn crate::ImplicitSurface) -> TriMesh {
    match s.as_grid() {
        Some(g) => grid_surface_mesh(g),
        None => crate::extract_mesh(s, &s.bounding_box(), [SURFACE_MESH_CELLS; 3]),
    }
}

use glam::DVec3;
use rayon::prelude::*;

use crate::chamfer::{sample_surface_points_with_faces, TriangleGrid};
use crate::mesh::TriMesh;

/// Distances and normal agreement of a result mesh against a target mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceMetrics {
    /// Length of the target's bounding-box diagonal (the unit of the F-score thresholds).
    pub diagonal: f64,
    /// Mean distance from the result's surface to the target (accuracy).
    pub accuracy: f64,
    /// Mean distance from the target's surface to the result (completeness).
    pub completeness: f64,
    /// Normal consistency, in [0, 1].
    pub normal_consistency: f64,
    /// F-score at 0.5% of the diagonal.
    pub fscore_half_percent: f64,
    /// F-score at 1% of the diagonal.
    pub fscore_one_percent: f64,
    /// Connected components of the result.
    pub components: usize,
    /// Whether every edge of the result is shared by exactly two triangles.
    pub watertight: bool,
}

impl SurfaceMetrics {
    /// The symmetric Chamfer distance, ½·(accuracy + completeness).
    pub fn chamfer(&self) -> f64 {
        0.5 * (self.accuracy + self.completeness)
    }

    /// The metrics as `key value` lines, distances also as % of the diagonal.
    pub fn report(&self) -> String {
        let pct = |d: f64| 100.0 * d / self.diagonal;
        format!(
            "chamfer mean {:.5} ({:.3}% of the target diagonal)\n\
             chamfer result->target {:.5} ({:.3}%)\n\
             chamfer target->result {:.5} ({:.3}%)\n\
             normal consistency {:.4}\n\
             f-score@0.5% {:.4}\n\
             f-score@1% {:.4}\n\
             connected components {}\n\
             watertight {}\n",
            self.chamfer(),
            pct(self.chamfer()),
            self.accuracy,
            pct(self.accuracy),
            self.completeness,
            pct(self.completeness),
            self.normal_consistency,
            self.fscore_half_percent,
            self.fscore_one_percent,
            self.components,
            if self.watertight { "yes" } else { "no" },
        )
    }
}

/// Distances and normal agreements of `n` points sampled on `from` to the surface `to`.
fn one_direction(from: &TriMesh, to: &TriMesh, n: usize, seed: u64) -> Vec<(f64, f64)> {
    let grid = TriangleGrid::new(to);
    let from_normals = face_normals(from);
    let to_normals = face_normals(to);
    sample_surface_points_with_faces(from, n, seed)
        .par_iter()
        .map(|&(p, face)| match grid.nearest(p) {
            Some((d, t)) => (d, from_normals[face as usize].dot(to_normals[t as usize]).abs()),
            None => (f64::INFINITY, 0.0),
        })
        .collect()
}

/// Unit face normals (zero for degenerate triangles).
fn face_normals(m: &TriMesh) -> Vec<DVec3> {
    (0..m.triangles.len())
        .map(|t| {
            let [a, b, c] = m.triangle(t);
            (b - a).cross(c - a).normalize_or_zero()
        })
        .collect()
}

/// F-score at threshold `tau` from the two directions' distances.
fn fscore(result_to_target: &[(f64, f64)], target_to_result: &[(f64, f64)], tau: f64) -> f64 {
    let share = |v: &[(f64, f64)]| v.iter().filter(|(d, _)| *d <= tau).count() as f64 / v.len().max(1) as f64;
    let (precision, recall) = (share(result_to_target), share(target_to_result));
    if precision + recall > 0.0 {
        2.0 * precision * recall / (precision + recall)
    } else {
        0.0
    }
}

/// Compare `result` with `target` from `n` points on each (deterministic for a seed).
/// An empty result gets infinite distances, zero scores and no components.
pub fn surface_metrics(result: &TriMesh, target: &TriMesh, n: usize, seed: u64) -> SurfaceMetrics {
    let bbox = target.bounding_box();
    let diagonal = (bbox.max - bbox.min).length();
    let ab = one_direction(result, target, n, seed);
    let ba = one_direction(target, result, n, seed ^ 0x5eed);
    let mean = |v: &[(f64, f64)], f: fn(&(f64, f64)) -> f64| {
        if v.is_empty() {
            f64::INFINITY
        } else {
            v.iter().map(f).sum::<f64>() / v.len() as f64
        }
    };
    let normal_consistency = if ab.is_empty() || ba.is_empty() { 0.0 } else { 0.5 * (mean(&ab, |x| x.1) + mean(&ba, |x| x.1)) };
    let (components, watertight) = topology(result);
    SurfaceMetrics {
        diagonal,
        accuracy: mean(&ab, |x| x.0),
        completeness: mean(&ba, |x| x.0),
        normal_consistency,
        fscore_half_percent: fscore(&ab, &ba, 0.005 * diagonal),
        fscore_one_percent: fscore(&ab, &ba, 0.01 * diagonal),
        components,
        watertight: watertight && !result.triangles.is_empty(),
    }
}

/// Connected components (triangles joined through shared vertices) and whether every
/// edge belongs to exactly two triangles, judged on the mesh's indices as given (a mesh
/// from [`crate::extract_mesh`] shares the vertices of neighbouring triangles; welding by
/// position instead would join the distinct vertices that land on one lattice point where
/// φ is exactly 0 there, and make a closed surface look torn).
pub fn topology(m: &TriMesh) -> (usize, bool) {
    let mut parent: Vec<u32> = (0..m.vertices.len() as u32).collect();
    fn root(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * m.triangles.len() / 2 + 1);
    let mut components = 0;
    for t in &m.triangles {
        let v = *t;
        for k in 0..3 {
            let (a, b) = (v[k], v[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
            parent[ra as usize] = rb;
        }
    }
    let mut counted = vec![false; parent.len()];
    for t in &m.triangles {
        let r = root(&mut parent, t[0]);
        if !std::mem::replace(&mut counted[r as usize], true) {
            components += 1;
        }
    }
    (components, edges.values().all(|&c| c == 2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{extract_mesh, Aabb, Sphere};

    fn sphere(c: DVec3, r: f64) -> TriMesh {
        extract_mesh(&Sphere::new(c, r), &Aabb::new(c - DVec3::splat(1.2 * r), c + DVec3::splat(1.2 * r)), [24; 3])
    }

    #[test]
    fn identical_meshes_score_perfectly() {
        let a = sphere(DVec3::ZERO, 1.0);
        let m = surface_metrics(&a, &a, 4000, 1);
        assert!(m.chamfer() < 1e-9 && m.fscore_one_percent == 1.0 && m.normal_consistency > 0.999_999, "{m:?}");
        assert_eq!((m.components, m.watertight), (1, true));
    }

    #[test]
    fn offset_and_missing_parts_are_measured() {
        let target = sphere(DVec3::ZERO, 1.0);
        // A sphere 2% of the diagonal larger: within 1% of the diagonal nowhere.
        let diag = (target.bounding_box().max - target.bounding_box().min).length();
        let grown = sphere(DVec3::ZERO, 1.0 + 0.02 * diag);
        let m = surface_metrics(&grown, &target, 4000, 2);
        assert!(m.fscore_one_percent < 0.05 && (m.chamfer() / (0.02 * diag) - 1.0).abs() < 0.1, "{m:?}");
        assert!(m.normal_consistency > 0.99, "concentric spheres have parallel normals: {m:?}");
        // Two spheres, one far away: two components; precision halves, recall stays.
        let mut two = target.clone();
        let far = sphere(DVec3::new(10.0, 0.0, 0.0), 1.0);
        let off = two.vertices.len() as u32;
        two.vertices.extend(&far.vertices);
        two.triangles.extend(far.triangles.iter().map(|t| t.map(|i| i + off)));
        let m = surface_metrics(&two, &target, 1000, 3);
        assert_eq!((m.components, m.watertight), (2, true));
        assert!((m.fscore_one_percent - 2.0 * 0.5 / 1.5).abs() < 0.05, "{m:?}");
        assert!(m.completeness < 1e-9 && m.accuracy > 1.0, "{m:?}");
    }

    #[test]
    fn an_open_mesh_is_not_watertight() {
        let mut open = sphere(DVec3::ZERO, 1.0);
        open.triangles.pop();
        assert_eq!(topology(&open), (1, false));
        assert_eq!(topology(&TriMesh::default()), (0, true));
    }
}
