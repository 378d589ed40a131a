//! The discontinuity edges of meshes and of Mitsuba's primitives seen from a camera
//! (docs/math.md "Camera motion", (M59)): the curves across which the image jumps and
//! which move across the film when the camera moves.
//!
//! - a triangle mesh: its boundary edges, its silhouette edges (one adjacent face toward
//!   the camera, the other away), and its creases where the shading jumps even though
//!   both faces may be seen: every crease of a flat-shaded mesh, and the creases of a
//!   smooth-shaded one that lie on a point, spot or directional light's terminator (one
//!   face lit, the other in its own shadow); creases whose faces both look away on a
//!   closed mesh are hidden and left out. Not sampled: on a smooth-shaded mesh the curves
//!   inside faces where the interpolated normal turns away from the camera (the BSDF
//!   goes black there), and the self-shadowing of creases under area lights; both
//!   narrow as the mesh is refined;
//! - `rectangle`: its four sides; `disk`: its rim circle; `cube`: its twelve edges
//!   (silhouettes or creases), those between two faces turned away left out.
//!
//! Smooth implicit surfaces have no crease: their silhouettes are found by range analysis
//! ([`super::Silhouette`]). Curves where two shapes interpenetrate are not found (a
//! documented limitation). [`EdgeSet::sample`] picks an edge in proportion to the angle it
//! subtends at the camera and a point uniformly along it.

use glam::DVec3;
use isopath_render::math::Transform;
use isopath_render::mesh::Mesh;
use isopath_render::shape::{self, rectangle_corners, Geometry};
use isopath_render::Scene;

use crate::secondary::delta::Place;

/// One curve of an [`EdgeSet`].
#[derive(Clone, Copy, Debug)]
enum Curve {
    /// The straight segment from `a` to `b`.
    Segment { a: DVec3, b: DVec3 },
    /// The unit circle of the z = 0 plane placed by a transform (a disk's rim).
    Circle(Transform),
}

#[derive(Clone, Copy, Debug)]
struct Edge {
    shape: usize,
    curve: Curve,
}

/// A point drawn on an edge.
#[derive(Clone, Copy, Debug)]
pub struct EdgeSample {
    /// The shape the edge belongs to.
    pub shape: usize,
    /// The point.
    pub point: DVec3,
    /// Unit tangent of the edge there.
    pub tangent: DVec3,
    /// Length per sample, (ds/du)/pdf, so that Σ f·weight / N estimates ∫ f ds over every edge.
    pub weight: f64,
}

/// The discontinuity edges of every mesh and primitive of a scene seen from one camera
/// position, ready for sampling.
#[derive(Clone, Debug, Default)]
pub struct EdgeSet {
    edges: Vec<Edge>,
    /// Cumulative selection weights (angles subtended at the camera).
    cdf: Vec<f64>,
}

impl EdgeSet {
    /// The edges of every shape of `scene` that is not an implicit surface, seen from
    /// `camera`.
    pub fn find(scene: &Scene, camera: DVec3) -> EdgeSet {
        let lights: Vec<Place> = scene.emitters.iter().filter_map(Place::of).collect();
        let mut edges = Vec::new();
        for (shape, s) in scene.shapes.iter().enumerate() {
            let mut push = |curve| edges.push(Edge { shape, curve });
            match &s.geometry {
                Geometry::Implicit { .. } => {}
                Geometry::Rectangle(t) => {
                    let c = rectangle_corners(t);
                    for k in 0..4 {
                        push(Curve::Segment { a: c[k], b: c[(k + 1) % 4] });
                    }
                }
                Geometry::Disk(t) => push(Curve::Circle(*t)),
                Geometry::Cube(t) => cube_edges(t, camera, &mut push),
                Geometry::Mesh(m) => mesh_edges(m, camera, &lights, &mut push),
            }
        }
        let mut acc = 0.0;
        let cdf = edges
            .iter()
            .map(|e| {
                acc += subtended(&e.curve, camera);
                acc
            })
            .collect();
        EdgeSet { edges, cdf }
    }

    /// Whether there is no edge.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty() || self.angular_mass() <= 0.0
    }

    /// The number of edges.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// The sum of the angles the edges subtend at the camera (their share of samples
    /// beside the implicit silhouettes').
    pub fn angular_mass(&self) -> f64 {
        self.cdf.last().copied().unwrap_or(0.0)
    }

    /// A point on an edge from two uniform numbers.
    pub fn sample(&self, u: [f64; 2]) -> Option<EdgeSample> {
        let total = self.angular_mass();
        if total <= 0.0 {
            return None;
        }
        let i = self.cdf.partition_point(|&c| c <= u[0] * total).min(self.edges.len() - 1);
        let pick = (self.cdf[i] - if i == 0 { 0.0 } else { self.cdf[i - 1] }) / total;
        if pick <= 0.0 {
            return None;
        }
        let e = &self.edges[i];
        let (point, velocity) = match e.curve {
            Curve::Segment { a, b } => (a + (b - a) * u[1], b - a),
            Curve::Circle(t) => {
                let angle = std::f64::consts::TAU * u[1];
                let (s, c) = angle.sin_cos();
                (t.point(DVec3::new(c, s, 0.0)), t.vector(DVec3::new(-s, c, 0.0)) * std::f64::consts::TAU)
            }
        };
        let speed = velocity.length();
        if speed <= 0.0 || !speed.is_finite() {
            return None;
        }
        Some(EdgeSample { shape: e.shape, point, tangent: velocity / speed, weight: speed / pick })
    }
}

/// The angle a curve subtends at `camera`, roughly: a segment's between its ends, a
/// circle's as its circumference over its centre's distance.
fn subtended(curve: &Curve, camera: DVec3) -> f64 {
    match *curve {
        Curve::Segment { a, b } => {
            let (da, db) = ((a - camera).normalize_or_zero(), (b - camera).normalize_or_zero());
            da.angle_between(db).max(1e-9 * (b - a).length() / (a - camera).length().max(1e-12))
        }
        Curve::Circle(t) => {
            let r = 0.5 * (t.vector(DVec3::X).length() + t.vector(DVec3::Y).length());
            std::f64::consts::TAU * r / (t.point(DVec3::ZERO) - camera).length().max(1e-9 * r)
        }
    }
}

/// Whether the face with outward normal `n` through `p` is turned toward `camera`.
fn faces(camera: DVec3, p: DVec3, n: DVec3) -> bool {
    n.dot(camera - p) > 0.0
}

fn cube_edges(t: &Transform, camera: DVec3, push: &mut impl FnMut(Curve)) {
    for e in shape::cube_edges(t) {
        if e.normals.iter().any(|&n| faces(camera, e.a, n)) {
            push(Curve::Segment { a: e.a, b: e.b });
        }
    }
}

fn mesh_edges(m: &Mesh, camera: DVec3, lights: &[Place], push: &mut impl FnMut(Curve)) {
    let edges = m.edges();
    let closed = edges.iter().all(|e| e.faces == 2);
    let smooth = m.has_vertex_normals();
    for e in edges.iter() {
        let include = if e.faces != 2 {
            true
        } else {
            let (n1, n2) = (m.face_normal(e.first), m.face_normal(e.second));
            let (f1, f2) = (faces(camera, e.a, n1), faces(camera, e.a, n2));
            let seen = f1 || f2 || !closed;
            // A smooth mesh's shading is continuous across a crease, except where the
            // crease is on a delta light's terminator: one face is lit, the other in its
            // own shadow.
            let lit = |l: &Place, n: DVec3| n.dot(l.toward(e.a)) > 0.0;
            let terminator = || lights.iter().any(|l| lit(l, n1) != lit(l, n2));
            let crease = n1.dot(n2) < 1.0 - 1e-12 && seen && (!smooth || terminator());
            f1 != f2 || crease
        };
        if include {
            push(Curve::Segment { a: e.a, b: e.b });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cube's nine edges beside its three faces in view, and the square's four sides.
    #[test]
    fn the_edges_of_the_faces_in_view_and_the_rims() {
        let scene = crate::secondary::edges::tests::scene();
        let edges = EdgeSet::find(&scene, scene.camera.position());
        assert_eq!(edges.len(), 9 + 4);
        // Σ f·weight/N estimates ∫ f ds: with f = 1 the total length, 9·2 + 4·4.
        let n = 20000;
        let mut next = crate::secondary::test_uniforms(0x9e37_79b9_7f4a_7c15);
        let total: f64 = (0..n).map(|_| edges.sample([next(), next()]).map_or(0.0, |s| s.weight)).sum::<f64>() / n as f64;
        assert!((total - 34.0).abs() < 0.5, "{total}");
        assert!(EdgeSet::default().is_empty());
    }
}
