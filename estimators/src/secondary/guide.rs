//! Guiding of the grazing-point sampling (paper §7; docs/math.md#guiding).
//!
//! The proxy sample space of one occluder is (axis a, face coordinates (u, v) ∈ [0, 1]²
//! on the face of its bounding box orthogonal to a). A [`SecondaryGuide`] holds, per
//! occluder and axis, a regular `res × res` grid of cell probabilities over (u, v),
//! filled by a pilot pass with the mean |contribution| of the proxy lines that started in
//! each cell, mixed with a uniform floor so that no cell has zero density (the estimator
//! stays unbiased wherever the pilot saw nothing). The axis is still chosen with
//! probability ⅓, so the density of a grazing point p with unit normal n is exactly
//!
//! ```text
//!   pdf_A(p) = Σ_a ⅓ |n_a| · g_a(u_a(p), v_a(p)) / |F_a|,
//! ```
//!
//! g_a the guided density on the unit square of axis a (1 when unguided), evaluated at the
//! projection of p onto each of the three faces.
//!
//! Reuse: the grid lives in face coordinates normalised to each occluder's current box, so
//! it stays a valid (exactly evaluated) density when the shape moves or deforms; it only
//! loses efficiency as the shape drifts from the one the pilot saw. Build it once with
//! [`super::SecondaryTerm::build_guide`] and pass it in as [`Guiding::Fixed`] for later
//! optimisation iterations; a guide whose occluder count does not match the scene is
//! ignored (uniform sampling).
//!
//! The pilot importance of a line is Σ over its crossings of |W · L_bg| · κ_n /
//! (pdf_A · pdf_θ) summed over pixels and channels, i.e. the contribution without the
//! velocity factor: it does not depend on the parameters, so one guide serves the
//! derivative image of any direction and the gradient of all parameters.

use std::sync::Arc;

use glam::{DVec2, DVec3};
use isopath_sdf::Aabb;

/// How the secondary term samples its grazing points.
#[derive(Clone, Debug)]
pub enum Guiding {
    /// Uniform points on the box faces.
    Off,
    /// Build a guide for every evaluation from a pilot pass using `fraction` of the line
    /// budget (those samples are not part of the estimate).
    Pilot {
        /// Share of the proxy lines spent on the pilot pass.
        fraction: f64,
        /// Cells per face side.
        resolution: usize,
        /// Probability mass spread uniformly over the cells (0 < floor ≤ 1).
        floor: f64,
    },
    /// Use this guide (built earlier, e.g. at a previous optimisation iteration).
    Fixed(Arc<SecondaryGuide>),
}

impl Guiding {
    /// The default pilot settings: 10% of the budget, 8×8 cells per face, 20% floor.
    pub fn pilot() -> Self {
        Guiding::Pilot { fraction: 0.1, resolution: 8, floor: 0.2 }
    }
}

/// A piecewise-constant density over the unit square.
#[derive(Clone, Debug)]
pub(crate) struct FaceDist {
    res: usize,
    prob: Vec<f64>,
    cdf: Vec<f64>,
}

impl FaceDist {
    fn from_weights(res: usize, weights: &[f64], floor: f64) -> Self {
        let cells = res * res;
        let total: f64 = weights.iter().sum();
        let floor = if total > 0.0 && total.is_finite() { floor.clamp(1e-6, 1.0) } else { 1.0 };
        let prob: Vec<f64> = (0..cells)
            .map(|i| {
                let w = if floor < 1.0 { weights[i] / total } else { 0.0 };
                (1.0 - floor) * w + floor / cells as f64
            })
            .collect();
        let mut cdf = Vec::with_capacity(cells);
        let mut acc = 0.0;
        for p in &prob {
            acc += p;
            cdf.push(acc);
        }
        let last = acc;
        for c in cdf.iter_mut() {
            *c /= last;
        }
        let prob = prob.iter().map(|p| p / last).collect();
        FaceDist { res, prob, cdf }
    }

    fn cell(&self, uv: DVec2) -> usize {
        let r = self.res;
        let ix = ((uv.x * r as f64) as usize).min(r - 1);
        let iy = ((uv.y * r as f64) as usize).min(r - 1);
        iy * r + ix
    }

    /// Density on the unit square at `uv` (0 outside it).
    pub(crate) fn density(&self, uv: DVec2) -> f64 {
        if !(0.0..=1.0).contains(&uv.x) || !(0.0..=1.0).contains(&uv.y) {
            return 0.0;
        }
        self.prob[self.cell(uv)] * (self.res * self.res) as f64
    }

    /// A point of the unit square from two uniform numbers.
    pub(crate) fn sample(&self, u: DVec2) -> DVec2 {
        let i = self.cdf.partition_point(|&c| c <= u.x).min(self.prob.len() - 1);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let fx = ((u.x - lo) / self.prob[i]).clamp(0.0, 1.0 - 1e-12);
        let r = self.res as f64;
        DVec2::new(((i % self.res) as f64 + fx) / r, ((i / self.res) as f64 + u.y) / r)
    }
}

/// Guided grazing-point densities for the occluders of one scene (see the module docs).
#[derive(Clone, Debug)]
pub struct SecondaryGuide {
    /// Per occluder (in scene order of the implicit shapes), per axis.
    pub(crate) faces: Vec<[FaceDist; 3]>,
    /// Proxy lines the pilot pass traced.
    pub pilot_lines: usize,
}

impl SecondaryGuide {
    /// A guide from per-cell mean importances: `weights[occluder][axis]` has `res²` entries.
    pub(crate) fn from_weights(res: usize, weights: &[[Vec<f64>; 3]], floor: f64, pilot_lines: usize) -> Self {
        let faces = weights.iter().map(|w| std::array::from_fn(|a| FaceDist::from_weights(res, &w[a], floor))).collect();
        SecondaryGuide { faces, pilot_lines }
    }

    /// Number of occluders the guide was built for.
    pub fn occluders(&self) -> usize {
        self.faces.len()
    }

    /// Cells per face side.
    pub fn resolution(&self) -> usize {
        self.faces.first().map_or(0, |f| f[0].res)
    }
}

/// Face coordinates of `p` on the face of `bbox` orthogonal to `axis`.
pub(crate) fn face_uv(bbox: &Aabb, axis: usize, p: DVec3) -> DVec2 {
    let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
    let e = bbox.size();
    DVec2::new((p[a1] - bbox.min[a1]) / e[a1], (p[a2] - bbox.min[a2]) / e[a2])
}

/// The grazing-point density of a point `p` with unit normal `n` on a surface inside
/// `bbox` (face areas `face_area`, orthogonal to x, y, z): the 3-axis MIS of the face
/// densities, guided by `faces` when given (the module docs' formula).
pub(crate) fn point_density(faces: Option<&[FaceDist; 3]>, bbox: &Aabb, face_area: &[f64; 3], p: DVec3, n: DVec3) -> f64 {
    (0..3)
        .map(|b| {
            let g = faces.map_or(1.0, |f| f[b].density(face_uv(bbox, b, p)));
            n[b].abs() * g / (3.0 * face_area[b])
        })
        .sum()
}

/// Cell index of face coordinates at resolution `res`.
pub(crate) fn cell_of(res: usize, uv: DVec2) -> usize {
    let ix = ((uv.x * res as f64) as usize).min(res - 1);
    let iy = ((uv.y * res as f64) as usize).min(res - 1);
    iy * res + ix
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_density_integrates_to_one_and_matches_the_samples() {
        let res = 4;
        let w: Vec<f64> = (0..res * res).map(|i| if i % 5 == 0 { 3.0 } else { 0.0 }).collect();
        let d = FaceDist::from_weights(res, &w, 0.1);
        // ∫ density = Σ prob = 1, and every cell has at least floor/cells.
        let m = 200;
        let integral: f64 =
            (0..m * m).map(|k| d.density(DVec2::new(((k % m) as f64 + 0.5) / m as f64, ((k / m) as f64 + 0.5) / m as f64))).sum::<f64>()
                / (m * m) as f64;
        assert!((integral - 1.0).abs() < 1e-9, "∫ g = {integral}");
        assert!(d.prob.iter().all(|&p| p >= 0.1 / 16.0 - 1e-12));
        // Histogram of samples against the cell probabilities.
        let n = 64_000;
        let mut hist = vec![0usize; res * res];
        for k in 0..n {
            let u = DVec2::new((k as f64 + 0.5) / n as f64, ((k * 7919) % n) as f64 / n as f64);
            let uv = d.sample(u);
            assert!((0.0..1.0).contains(&uv.x) && (0.0..1.0).contains(&uv.y));
            hist[d.cell(uv)] += 1;
        }
        for (c, &h) in hist.iter().enumerate() {
            let expect = d.prob[c] * n as f64;
            assert!((h as f64 - expect).abs() < 4.0 * expect.sqrt() + 2.0, "cell {c}: {h} samples, expected {expect}");
        }
    }

    /// The density must be exact: over proxy lines drawn from the guided faces, Σ over the
    /// crossings of a sphere of 1/pdf_A has expectation the sphere's area.
    #[test]
    fn guided_point_density_is_exact_on_a_sphere() {
        let (c, r) = (DVec3::new(0.1, -0.2, 0.3), 0.7);
        let bbox = Aabb::new(c - DVec3::splat(0.8), c + DVec3::splat(0.9));
        let e = bbox.size();
        let area = [e.y * e.z, e.x * e.z, e.x * e.y];
        let res = 6;
        // Strongly non-uniform weights, some cells empty (the floor keeps them reachable).
        let faces: [FaceDist; 3] = std::array::from_fn(|a| {
            let w: Vec<f64> = (0..res * res).map(|i| if (i + a) % 4 == 0 { 0.0 } else { ((i * 37 + a * 11) % 17) as f64 }).collect();
            FaceDist::from_weights(res, &w, 0.2)
        });
        for guided in [false, true] {
            let f = guided.then_some(&faces);
            let lines = 400_000;
            let mut sum = 0.0;
            let mut next = crate::secondary::test_uniforms(0x2545_f491_4f6c_dd1d);
            for _ in 0..lines {
                let axis = ((next() * 3.0) as usize).min(2);
                let u2 = DVec2::new(next(), next());
                let uv = if guided { faces[axis].sample(u2) } else { u2 };
                let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
                let mut q = bbox.min;
                q[a1] += uv.x * e[a1];
                q[a2] += uv.y * e[a2];
                // Crossings of the line q + t e_axis with the sphere.
                let d = q - c;
                let off2 = d.length_squared() - d[axis] * d[axis];
                if off2 >= r * r {
                    continue;
                }
                let half = (r * r - off2).sqrt();
                for t in [-d[axis] - half, -d[axis] + half] {
                    let mut p = q;
                    p[axis] += t;
                    let n = (p - c) / r;
                    sum += 1.0 / point_density(f, &bbox, &area, p, n);
                }
            }
            let estimate = sum / lines as f64;
            let truth = 4.0 * std::f64::consts::PI * r * r;
            assert!((estimate / truth - 1.0).abs() < 0.01, "guided {guided}: area {estimate} vs {truth}");
        }
    }

    #[test]
    fn all_zero_weights_give_the_uniform_density() {
        let d = FaceDist::from_weights(3, &[0.0; 9], 0.2);
        assert!(d.prob.iter().all(|&p| (p - 1.0 / 9.0).abs() < 1e-12));
        assert!((d.density(DVec2::new(0.3, 0.9)) - 1.0).abs() < 1e-12);
    }
}
