//! Where the tangent plane of a grazing point cuts an area light (paper §5.2.2;
//! docs/math.md#tangent-directions, (M27) and (M35)): the directions in that plane that
//! reach the light, for the NEE strategy of [`super::tangent::TangentSampler`].
//!
//! Flat pieces of a light (rectangles, disks, cube faces, triangles) are cut in a chord
//! [a, b]; a direction toward a point y uniform on it has angle density
//! |y − p| / (ℓ sin β) (M27). A sphere light is cut in a circle; the directions toward
//! its disk form an angular interval of half-width α, sampled uniformly (M35). A triangle
//! mesh light is cut one triangle at a time ([`cut_triangle`]), among the triangles its
//! hierarchy finds near the plane ([`Mesh::for_each_near_plane`]), so mesh lights of any
//! size take part.

use std::sync::Arc;

use glam::DVec3;
use isopath_render::emitter::Emitter;
use isopath_render::math::Frame;
use isopath_render::mesh::Mesh;
use isopath_render::shape::Geometry;
use isopath_render::Scene;

/// A light shape the tangent plane can cut.
#[derive(Clone, Debug)]
pub enum CutLight {
    /// A parallelogram: centre c, half-axis vectors u, v (points c + a u + b v, |a|, |b| ≤ 1).
    Rect {
        /// Centre.
        centre: DVec3,
        /// First half axis.
        u: DVec3,
        /// Second half axis.
        v: DVec3,
    },
    /// An ellipse: points c + a u + b v with a² + b² ≤ 1 (Mitsuba's `disk` under its
    /// transform).
    Disk {
        /// Centre.
        centre: DVec3,
        /// First half axis.
        u: DVec3,
        /// Second half axis.
        v: DVec3,
    },
    /// A sphere.
    Sphere {
        /// Centre.
        centre: DVec3,
        /// Radius.
        radius: f64,
    },
    /// A triangle.
    Triangle([DVec3; 3]),
    /// A triangle mesh, cut triangle by triangle.
    Mesh(Arc<Mesh>),
}

/// The part of a light that one tangent plane cuts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CutPiece {
    /// A chord [a, b] of a flat piece, in the plane.
    Chord {
        /// One end.
        a: DVec3,
        /// The other end.
        b: DVec3,
    },
    /// The directions within `half_angle` of `axis` (unit, in the plane): toward the disk
    /// in which the plane cuts a sphere.
    Cone {
        /// Central direction.
        axis: DVec3,
        /// Half-width α of the interval.
        half_angle: f64,
    },
}

impl CutLight {
    /// The area lights of a scene that can be cut (rectangles, disks, cubes as six
    /// rectangles, analytic spheres, triangle meshes); other emitters are reached by the
    /// other strategies.
    pub fn all(scene: &Scene) -> Vec<CutLight> {
        Self::all_but(scene, None)
    }

    /// [`CutLight::all`] without the light on shape `skip`: a line through a light's own
    /// edge cuts that light only along the edge, in directions that carry no weight.
    pub fn all_but(scene: &Scene, skip: Option<usize>) -> Vec<CutLight> {
        let mut out = Vec::new();
        for e in &scene.emitters {
            let Emitter::Area { shape, .. } = e else { continue };
            if skip == Some(*shape as usize) {
                continue;
            }
            match &scene.shapes[*shape as usize].geometry {
                Geometry::Rectangle(t) => {
                    out.push(CutLight::Rect { centre: t.point(DVec3::ZERO), u: t.vector(DVec3::X), v: t.vector(DVec3::Y) })
                }
                Geometry::Disk(t) => {
                    out.push(CutLight::Disk { centre: t.point(DVec3::ZERO), u: t.vector(DVec3::X), v: t.vector(DVec3::Y) })
                }
                Geometry::Cube(t) => {
                    for axis in 0..3 {
                        let (mut e0, mut e1, mut e2) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
                        e0[axis] = 1.0;
                        e1[(axis + 1) % 3] = 1.0;
                        e2[(axis + 2) % 3] = 1.0;
                        for sign in [-1.0, 1.0] {
                            out.push(CutLight::Rect { centre: t.point(e0 * sign), u: t.vector(e1), v: t.vector(e2) });
                        }
                    }
                }
                Geometry::Implicit { sphere: Some((centre, radius)), .. } => {
                    out.push(CutLight::Sphere { centre: *centre, radius: *radius })
                }
                Geometry::Mesh(m) => out.push(CutLight::Mesh(m.clone())),
                Geometry::Implicit { sphere: None, .. } => {}
            }
        }
        out
    }

    /// Each piece that the plane through `p` with unit normal `n` cuts of the light (one
    /// for every shape but a mesh, one per cut triangle of a mesh), seen from `p`.
    pub fn cut_pieces(&self, p: DVec3, n: DVec3, mut push: impl FnMut(CutPiece)) {
        match self {
            CutLight::Mesh(m) => m.for_each_near_plane(p, n, |t| {
                if let Some((a, b)) = cut_triangle(m.triangle(t), p, n) {
                    push(CutPiece::Chord { a, b });
                }
            }),
            single => {
                if let Some(piece) = single.cut(p, n) {
                    push(piece);
                }
            }
        }
    }

    /// What the plane through `p` with unit normal `n` cuts of the light, seen from `p`;
    /// `None` for a mesh (see [`CutLight::cut_pieces`]).
    pub fn cut(&self, p: DVec3, n: DVec3) -> Option<CutPiece> {
        match *self {
            CutLight::Rect { centre, u, v } => cut_parallelogram(centre, u, v, p, n),
            CutLight::Disk { centre, u, v } => cut_ellipse(centre, u, v, p, n),
            CutLight::Sphere { centre, radius } => {
                let h = n.dot(centre - p);
                let rho2 = radius * radius - h * h;
                if rho2 <= 0.0 {
                    return None;
                }
                let to = centre - n * h - p;
                let dist = to.length();
                let rho = rho2.sqrt();
                // From inside the cut circle every direction reaches the light: leave it to
                // the uniform strategy.
                if dist <= rho * (1.0 + 1e-9) {
                    return None;
                }
                Some(CutPiece::Cone { axis: to / dist, half_angle: (rho / dist).asin() })
            }
            CutLight::Triangle(tri) => cut_triangle(tri, p, n).map(|(a, b)| CutPiece::Chord { a, b }),
            CutLight::Mesh(_) => None,
        }
    }
}

impl CutPiece {
    /// A direction in the plane (frame `frame` around its normal, origin `p`) from one
    /// uniform number.
    pub fn sample(&self, p: DVec3, frame: &Frame, u: f64) -> Option<DVec3> {
        let n = frame.n;
        let w = match *self {
            CutPiece::Chord { a, b } => {
                let d = a + (b - a) * u - p;
                let l = d.length();
                if l <= 0.0 {
                    return None;
                }
                d / l
            }
            CutPiece::Cone { axis, half_angle } => {
                let phi = half_angle * (2.0 * u - 1.0);
                axis * phi.cos() + n.cross(axis) * phi.sin()
            }
        };
        // Re-project onto the tangent plane (the cut is in it up to rounding).
        let w = (w - n * n.dot(w)).normalize();
        w.is_finite().then_some(w)
    }

    /// Angle density of [`CutPiece::sample`] for the in-plane unit direction `w` from
    /// `p` (plane normal `n`): (M27) for a chord, 1/(2α) inside a cone (M35).
    pub fn pdf(&self, p: DVec3, n: DVec3, w: DVec3) -> f64 {
        match *self {
            CutPiece::Chord { a, b } => {
                let e = b - a;
                let len = e.length();
                let denom = n.dot(w.cross(e));
                if len <= 0.0 || denom.abs() < 1e-15 * len {
                    return 0.0;
                }
                // p + t w = a + s e in the plane.
                let t = n.dot((a - p).cross(e)) / denom;
                let s = n.dot((a - p).cross(w)) / denom;
                if t <= 0.0 || !(0.0..=1.0).contains(&s) {
                    return 0.0;
                }
                let sin_beta = denom.abs() / len;
                if sin_beta > 1e-9 {
                    t / (len * sin_beta)
                } else {
                    0.0
                }
            }
            CutPiece::Cone { axis, half_angle } => {
                if w.dot(axis) >= half_angle.cos() {
                    0.5 / half_angle
                } else {
                    0.0
                }
            }
        }
    }
}

/// The segment where the plane through `p` with normal `n` cuts the parallelogram
/// c + a u + b v, |a|, |b| ≤ 1.
fn cut_parallelogram(centre: DVec3, u: DVec3, v: DVec3, p: DVec3, n: DVec3) -> Option<CutPiece> {
    let (k0, ka, kb) = (n.dot(centre - p), n.dot(u), n.dot(v));
    let (swap, ka, kb) = if kb.abs() >= ka.abs() { (false, ka, kb) } else { (true, kb, ka) };
    if kb.abs() < 1e-12 {
        return None;
    }
    // b(a) = −(k0 + ka·a)/kb; keep the a ∈ [−1, 1] where |b(a)| ≤ 1.
    let (mut lo, mut hi) = (-1.0f64, 1.0f64);
    if ka == 0.0 {
        if (k0 / kb).abs() > 1.0 {
            return None;
        }
    } else {
        let (a1, a2) = ((-kb - k0) / ka, (kb - k0) / ka);
        lo = lo.max(a1.min(a2));
        hi = hi.min(a1.max(a2));
    }
    if lo >= hi {
        return None;
    }
    let point = |a: f64| {
        let b = -(k0 + ka * a) / kb;
        let (aa, bb) = if swap { (b, a) } else { (a, b) };
        centre + u * aa + v * bb
    };
    Some(CutPiece::Chord { a: point(lo), b: point(hi) })
}

/// The chord where the plane through `p` with normal `n` cuts the ellipse c + a u + b v,
/// a² + b² ≤ 1: the line k0 + ka a + kb b = 0 in (a, b) at distance |k0|/|k| from 0.
fn cut_ellipse(centre: DVec3, u: DVec3, v: DVec3, p: DVec3, n: DVec3) -> Option<CutPiece> {
    let (k0, ka, kb) = (n.dot(centre - p), n.dot(u), n.dot(v));
    let k2 = ka * ka + kb * kb;
    if k2 < 1e-24 {
        return None;
    }
    let foot = (-k0 / k2) * glam::DVec2::new(ka, kb);
    let h2 = 1.0 - foot.length_squared();
    if h2 <= 0.0 {
        return None;
    }
    let dir = glam::DVec2::new(-kb, ka) * (h2 / k2).sqrt();
    let world = |q: glam::DVec2| centre + u * q.x + v * q.y;
    Some(CutPiece::Chord { a: world(foot - dir), b: world(foot + dir) })
}

/// The segment where the plane through `p` with unit normal `n` cuts the triangle `tri`,
/// if it does: the crossings of the two edges whose ends lie on opposite sides (a vertex
/// in the plane counts on the positive side). `None` when the triangle lies on one side
/// or in the plane.
pub fn cut_triangle(tri: [DVec3; 3], p: DVec3, n: DVec3) -> Option<(DVec3, DVec3)> {
    let d = tri.map(|v| n.dot(v - p));
    let mut ends = [DVec3::ZERO; 2];
    let mut k = 0;
    for i in 0..3 {
        let j = (i + 1) % 3;
        if (d[i] >= 0.0) != (d[j] >= 0.0) {
            let t = d[i] / (d[i] - d[j]);
            ends[k] = tri[i] + (tri[j] - tri[i]) * t;
            k += 1;
        }
    }
    (k == 2 && ends[0] != ends[1]).then_some((ends[0], ends[1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_cut_lies_in_the_plane_on_the_triangle() {
        let tri = [DVec3::new(0.0, 0.0, 2.0), DVec3::new(1.0, 0.0, 2.5), DVec3::new(0.2, 1.0, 1.5)];
        let n = DVec3::new(0.1, 1.0, 0.3).normalize();
        let p = DVec3::new(0.3, 0.9, 0.0);
        let (a, b) = cut_triangle(tri, p, n).expect("the plane crosses the triangle");
        let normal = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        for y in [a, b] {
            assert!(n.dot(y - p).abs() < 1e-12, "in the tangent plane");
            assert!(normal.dot(y - tri[0]).abs() < 1e-12, "in the triangle's plane");
            // Barycentric coordinates in [0, 1].
            let (e1, e2, q) = (tri[1] - tri[0], tri[2] - tri[0], y - tri[0]);
            let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
            let det = d11 * d22 - d12 * d12;
            let (s, t) = ((d22 * q.dot(e1) - d12 * q.dot(e2)) / det, (d11 * q.dot(e2) - d12 * q.dot(e1)) / det);
            assert!(s >= -1e-12 && t >= -1e-12 && s + t <= 1.0 + 1e-12, "on the triangle: {s} {t}");
        }
        // A plane that misses it.
        assert!(cut_triangle(tri, DVec3::new(0.0, 5.0, 0.0), DVec3::Y).is_none());
    }

    /// Each light's NEE density integrates over the circle to 1 and its samples reach
    /// the light (for the chord pieces, the chord is the plane ∩ light).
    #[test]
    fn cut_densities_are_normalized_for_every_shape() {
        let p = DVec3::new(0.2, 0.1, 0.0);
        let n = DVec3::new(0.3, 0.1, 0.05).normalize();
        let frame = Frame::from_normal(n);
        let lights = [
            CutLight::Rect { centre: DVec3::new(0.0, 0.0, 2.0), u: DVec3::X * 0.5, v: DVec3::Y * 0.3 },
            CutLight::Disk { centre: DVec3::new(0.0, 0.0, 2.0), u: DVec3::X * 0.5, v: DVec3::new(0.0, 0.3, 0.1) },
            CutLight::Sphere { centre: DVec3::new(0.1, -0.2, 2.0), radius: 0.4 },
            CutLight::Triangle([DVec3::new(-0.5, -0.5, 2.0), DVec3::new(0.6, -0.2, 2.2), DVec3::new(0.0, 0.6, 1.8)]),
        ];
        for l in lights {
            let piece = l.cut(p, n).unwrap_or_else(|| panic!("{l:?} must be cut"));
            let m = 100_000;
            let total: f64 = (0..m)
                .map(|i| {
                    let th = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / m as f64;
                    piece.pdf(p, n, frame.s * th.cos() + frame.t * th.sin())
                })
                .sum::<f64>()
                * 2.0
                * std::f64::consts::PI
                / m as f64;
            assert!((total - 1.0).abs() < 2e-3, "{l:?}: ∫ pdf dθ = {total}");
            for i in 0..50 {
                let w = piece.sample(p, &frame, (i as f64 + 0.5) / 50.0).unwrap();
                assert!(w.dot(n).abs() < 1e-12 && piece.pdf(p, n, w) > 0.0, "{l:?}");
            }
        }
    }
}
