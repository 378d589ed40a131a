//! Finding and sampling the camera silhouette of an implicit surface (paper §5.1,
//! docs/math.md#finding-the-silhouette, (M17)–(M20)).
//!
//! The silhouette seen from the camera centre c is the curve S = {φ = 0, ψ = 0} with
//! ψ(x) = ∇φ(x)·(c − x). [`Silhouette::find`] subdivides the surface's bounding box as an
//! octree and discards every box whose range bound of φ or of ψ (from the surface's own
//! [`ImplicitSurface::value_bounds`] / [`ImplicitSurface::orientation_bounds`]) excludes 0.
//! Each surviving leaf box gets a proxy segment along the axis e most aligned with the
//! curve's tangent at the box centre; [`Silhouette::sample`] picks a box in proportion to
//! its projected size, a point u uniformly along its proxy segment, and maps u onto S by
//! Newton's method on (φ, ψ) in the plane x_e = u. The arc-length Jacobian is
//! ds/du = 1/|t_S·e| ≤ √3.
//!
//! **Assumption (one-to-one map):** within a leaf box, S crosses each plane x_e = u at most
//! once, and a Newton solution is accepted only inside its own box, so no piece of S is
//! counted twice. Leaf boxes are a fraction of a B-spline cell (see [`leaf_depth`]), where
//! φ and ψ are low-degree polynomials and S is close to a straight segment; a fold of S
//! inside one leaf box would be missed (a bias), which the tests bound on curved shapes.

use glam::DVec3;
use isopath_sdf::{Aabb, ImplicitSurface};
use rayon::prelude::*;

/// One leaf box of the octree that may contain silhouette points.
#[derive(Clone, Copy, Debug)]
pub struct SilhouetteBox {
    /// The box.
    pub bounds: Aabb,
    /// The proxy axis e (0, 1, 2): the one most aligned with t_S at the box centre.
    pub axis: usize,
}

/// A point sampled on the silhouette curve.
#[derive(Clone, Copy, Debug)]
pub struct SilhouetteSample {
    /// The point p_B on S.
    pub point: DVec3,
    /// ∇φ(p_B).
    pub grad: DVec3,
    /// Unit tangent of S at p_B (∝ ∇φ × ∇ψ).
    pub tangent: DVec3,
    /// Arc length per sample: (ds/du) / pdf(u), so that Σ f(p_B)·weight / N estimates ∫_S f ds.
    pub weight: f64,
}

/// The silhouette of one surface from one camera centre, ready for sampling.
#[derive(Clone, Debug)]
pub struct Silhouette {
    camera: DVec3,
    boxes: Vec<SilhouetteBox>,
    /// Cumulative selection weights (un-normalised), one per box.
    cdf: Vec<f64>,
    /// How many boxes were tested by range bounds (for the pruning statistics).
    pub boxes_tested: usize,
}

/// Octree depth for a surface whose finest feature is `cell` wide inside a box of size
/// `extent`: leaves of about a quarter cell (at least depth 6, at most 14, the paper's
/// 2⁻¹⁴). Deeper leaves would only add boxes: inside a quarter of a cubic B-spline cell
/// Newton on (φ, ψ) converges in a few steps from the box centre.
pub fn leaf_depth(extent: f64, cell: f64) -> u32 {
    let ratio = (extent / cell.max(1e-12)).max(1.0);
    ((ratio.log2() + 2.0).ceil() as u32).clamp(6, 14)
}

/// Gradient of ψ(x) = ∇φ·(c − x): H (c − x) − ∇φ.
fn psi_and_grad(surface: &dyn ImplicitSurface, x: DVec3, c: DVec3) -> (f64, DVec3, f64, DVec3) {
    let (f, g, h) = surface.value_grad_hess(x);
    let psi = g.dot(c - x);
    (f, g, psi, h * (c - x) - g)
}

impl Silhouette {
    /// Subdivide `surface`'s bounding box to `depth` levels, keeping the leaves whose
    /// bounds admit φ = 0 and ψ = 0. Level by level, each level's boxes tested in
    /// parallel; the leaves come out in a fixed order (children in octant order after
    /// their parent's predecessors), independent of the thread count.
    pub fn find(surface: &dyn ImplicitSurface, camera: DVec3, depth: u32) -> Self {
        let admits = |b: &Aabb| surface.value_bounds(b).contains_zero() && surface.orientation_bounds(b, camera).contains_zero();
        let mut frontier = vec![surface.bounding_box()];
        let mut tested = 0;
        for level in 0..=depth {
            tested += frontier.len();
            let kept: Vec<Aabb> = frontier.par_iter().with_min_len(16).filter(|b| admits(b)).copied().collect();
            if level == depth {
                frontier = kept;
            } else {
                frontier = kept.iter().flat_map(|b| b.octants()).collect();
            }
        }
        Self::from_boxes(surface, camera, &frontier, tested)
    }

    /// The sampling structure over given leaf `boxes` (proxy axis and selection weight
    /// per box), `tested` counting the range-bound tests that produced them.
    fn from_boxes(surface: &dyn ImplicitSurface, camera: DVec3, leaves: &[Aabb], tested: usize) -> Self {
        let boxes: Vec<SilhouetteBox> =
            leaves.par_iter().with_min_len(16).map(|&b| SilhouetteBox { bounds: b, axis: proxy_axis(surface, &b, camera) }).collect();
        let mut acc = 0.0;
        let cdf = boxes
            .iter()
            .map(|b| {
                acc += selection_weight(b, camera);
                acc
            })
            .collect();
        Silhouette { camera, boxes, cdf, boxes_tested: tested }
    }

    /// The surviving leaf boxes.
    pub fn boxes(&self) -> &[SilhouetteBox] {
        &self.boxes
    }

    /// The sum of the boxes' selection weights, their projected sizes: about the angle
    /// the silhouette subtends at the camera (how the primary term shares its samples
    /// between surfaces and edges).
    pub fn angular_mass(&self) -> f64 {
        self.cdf.last().copied().unwrap_or(0.0)
    }

    /// Whether no box can contain a silhouette point (the primary term can be skipped).
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    /// Sample a point on S from two uniform numbers; `None` where the proxy segment of
    /// the chosen box has no silhouette point at u (a zero-valued sample, not a retry:
    /// retrying would bias the estimate).
    pub fn sample(&self, surface: &dyn ImplicitSurface, u: [f64; 2]) -> Option<SilhouetteSample> {
        let total = *self.cdf.last()?;
        let target = u[0] * total;
        let i = self.cdf.partition_point(|&c| c <= target).min(self.boxes.len() - 1);
        let b = &self.boxes[i];
        let p_box = (self.cdf[i] - if i == 0 { 0.0 } else { self.cdf[i - 1] }) / total;
        let e = b.axis;
        let (lo, hi) = (b.bounds.min[e], b.bounds.max[e]);
        let x_e = lo + (hi - lo) * u[1];
        let point = solve_in_plane(surface, &b.bounds, e, x_e, self.camera)?;
        let (_, grad, _, gpsi) = psi_and_grad(surface, point, self.camera);
        let t = grad.cross(gpsi);
        let tl = t.length();
        if tl == 0.0 || !tl.is_finite() {
            return None;
        }
        let tangent = t / tl;
        let cos_e = tangent[e].abs();
        if cos_e < 1e-6 {
            return None;
        }
        Some(SilhouetteSample { point, grad, tangent, weight: (hi - lo) / (cos_e * p_box) })
    }
}

/// Projected size of a box as seen from the camera: its largest extent over its distance.
fn selection_weight(b: &SilhouetteBox, camera: DVec3) -> f64 {
    let size = b.bounds.size().max_element();
    size / (b.bounds.center() - camera).length().max(1e-3 * size)
}

/// The axis most aligned with t_S ∝ ∇φ × ∇ψ at the box centre (deterministic per box, so
/// it adds no bias; docs/math.md (M20)).
fn proxy_axis(surface: &dyn ImplicitSurface, b: &Aabb, camera: DVec3) -> usize {
    let (_, g, _, gpsi) = psi_and_grad(surface, b.center(), camera);
    let t = g.cross(gpsi).abs();
    if t.x >= t.y && t.x >= t.z {
        0
    } else if t.y >= t.z {
        1
    } else {
        2
    }
}

/// Newton's method on (φ, ψ) = 0 over the two coordinates other than `e`, with x_e fixed;
/// returns the root if it converges inside the (half-open) box.
fn solve_in_plane(surface: &dyn ImplicitSurface, b: &Aabb, e: usize, x_e: f64, camera: DVec3) -> Option<DVec3> {
    let (a1, a2) = ((e + 1) % 3, (e + 2) % 3);
    let mut x = b.center();
    x[e] = x_e;
    let size = b.size().max_element();
    let scale = (b.center() - camera).length();
    for _ in 0..16 {
        let (f, g, psi, gpsi) = psi_and_grad(surface, x, camera);
        let (j11, j12, j21, j22) = (g[a1], g[a2], gpsi[a1], gpsi[a2]);
        let det = j11 * j22 - j12 * j21;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let d1 = (f * j22 - psi * j12) / det;
        let d2 = (psi * j11 - f * j21) / det;
        x[a1] -= d1;
        x[a2] -= d2;
        // Far outside the box: this box's piece of S is not on the plane x_e = u.
        if (x - b.center()).abs().max_element() > 2.0 * size {
            return None;
        }
        let step = d1.abs().max(d2.abs());
        if step < 1e-12 * size.max(1e-9) {
            let (f, g, psi, _) = psi_and_grad(surface, x, camera);
            let gl = g.length();
            let converged = f.abs() <= 1e-9 * size.max(1e-9) * gl.max(1e-12) && psi.abs() <= 1e-9 * scale * gl.max(1e-12);
            let inside = (0..3).all(|k| x[k] >= b.min[k] && x[k] < b.max[k]);
            return (converged && inside).then_some(x);
        }
    }
    None
}
