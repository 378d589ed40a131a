//! The edges of meshes and of Mitsuba's primitives as occluders of the secondary term
//! (docs/math.md "Edges as occluders", (M60)–(M61)).
//!
//! A polyhedral occluder's visibility boundaries are the lines that graze one of its
//! convex edges (two faces, both on one side of the plane the line spans with the edge),
//! or any of its boundary edges (an open sheet's rim). Rounding such an edge into a
//! cylinder of radius ρ → 0 turns the implicit estimator's variables (p_B, θ) into the
//! edge's arc length ℓ, the angle ψ of the fillet normal n_B in the wedge between the two
//! faces' normals (of width Ψ: the exterior angle of a convex edge, π for a rim), and the
//! angle θ of ω in the plane ⊥ n_B: κ_n(ω) dA dθ = sin²θ dℓ dψ dθ with sin θ = |ω × t|
//! (M60). [`OccluderEdges::sample_point`] draws (ℓ, ψ) with density 1/Σ len·Ψ; the
//! tangent sampler of the implicit term draws θ about n_B.
//!
//! For a point, spot or directional light the plane through a straight edge and the
//! light is the same all along the edge: the edge is on the light's terminator when that
//! plane's normal lies in the edge's wedge, and the delta light's part is the arc-length
//! integral of (M34) along it (M61) ([`EdgeTerminators`]).

use glam::DVec3;
use isopath_render::math::Transform;
use isopath_render::mesh::Mesh;
use isopath_render::sampler::SampleStream;
use isopath_render::scene::EmitterSelection;
use isopath_render::shape::{self, rectangle_corners, Geometry};
use isopath_render::Scene;

use super::delta::{delta_light_places, delta_light_radiance, CurveSample, Place};

/// One occluding edge.
#[derive(Clone, Copy, Debug)]
enum Curve {
    /// A straight edge from `a` to `b` with its first face's normal `n1` and the unit
    /// vector `q` ⊥ t toward which the fillet normal turns from `n1`.
    Straight { a: DVec3, b: DVec3, n1: DVec3, q: DVec3 },
    /// The rim of a disk (the unit circle of z = 0 placed by the transform).
    Rim(Transform),
}

#[derive(Clone, Copy, Debug)]
struct Edge {
    shape: usize,
    curve: Curve,
    /// The wedge angle Ψ of fillet normals.
    wedge: f64,
}

/// A point drawn on an occluding edge with its wedge of fillet normals.
#[derive(Clone, Copy, Debug)]
pub struct EdgePoint {
    /// The edge's shape.
    pub shape: usize,
    /// The point.
    pub p: DVec3,
    /// Unit tangent.
    pub t: DVec3,
    /// The first face's normal (the wedge starts there).
    pub n1: DVec3,
    /// The unit vector ⊥ t, n1 toward which the wedge turns.
    pub q: DVec3,
    /// The wedge angle Ψ.
    pub wedge: f64,
    /// Arc length per sample over the pick probability, times Ψ: with ψ uniform on the
    /// wedge, Σ f·weight / N estimates ∫∫ f dℓ dψ.
    pub weight: f64,
}

impl EdgePoint {
    /// The fillet normal at angle ψ of the wedge.
    pub fn normal(&self, psi: f64) -> DVec3 {
        let (s, c) = psi.sin_cos();
        self.n1 * c + self.q * s
    }

    /// Whether the unit vector `m` (⊥ t) is a fillet normal of the wedge.
    pub fn in_wedge(&self, m: DVec3) -> bool {
        in_wedge(self.n1, self.q, self.wedge, m)
    }
}

/// Whether the unit vector `m` (⊥ the edge) is a fillet normal of the wedge that turns
/// from `n1` toward `q` by `wedge`.
fn in_wedge(n1: DVec3, q: DVec3, wedge: f64, m: DVec3) -> bool {
    let psi = m.dot(q).atan2(m.dot(n1));
    (0.0..=wedge).contains(&psi)
}

/// The fillet normal of the wedge (`n1`, `q`, `wedge`) of an edge with tangent `t` that
/// is ⊥ the direction `toward` a light: the normal of the plane through the edge and the
/// light, ±(t × toward), whichever lies in the wedge; `None` when neither does (the edge
/// is not on that light's terminator) or the plane is undefined.
fn terminator_normal(t: DVec3, toward: DVec3, n1: DVec3, q: DVec3, wedge: f64) -> Option<DVec3> {
    let m = t.cross(toward).normalize_or_zero();
    if m == DVec3::ZERO {
        None
    } else if in_wedge(n1, q, wedge, m) {
        Some(m)
    } else {
        in_wedge(n1, q, wedge, -m).then_some(-m)
    }
}

/// Every occluding edge of the scene's meshes and primitives.
#[derive(Clone, Debug)]
pub struct OccluderEdges {
    edges: Vec<Edge>,
    /// Cumulative len·Ψ.
    cdf: Vec<f64>,
}

impl OccluderEdges {
    /// The convex and boundary edges of every shape of `scene` that is not implicit;
    /// `None` when there is none.
    pub fn find(scene: &Scene) -> Option<OccluderEdges> {
        let mut edges = Vec::new();
        for (shape, s) in scene.shapes.iter().enumerate() {
            let mut push = |curve: Curve, wedge: f64| edges.push(Edge { shape, curve, wedge });
            match &s.geometry {
                Geometry::Implicit { .. } => {}
                Geometry::Rectangle(t) => {
                    let c = rectangle_corners(t);
                    let n = t.normal(DVec3::Z).normalize();
                    let centre = t.point(DVec3::ZERO);
                    for k in 0..4 {
                        let (a, b) = (c[k], c[(k + 1) % 4]);
                        push(rim_segment(a, b, n, centre), std::f64::consts::PI);
                    }
                }
                Geometry::Disk(t) => push(Curve::Rim(*t), std::f64::consts::PI),
                Geometry::Cube(t) => cube_edges(t, &mut push),
                Geometry::Mesh(m) => mesh_edges(m, &mut push),
            }
        }
        let mut acc = 0.0;
        let cdf: Vec<f64> = edges
            .iter()
            .map(|e| {
                acc += length(&e.curve) * e.wedge;
                acc
            })
            .collect();
        (acc > 0.0).then_some(OccluderEdges { edges, cdf })
    }

    /// The number of edges.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// Whether there is no edge.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// A point on an edge, by len·Ψ, then uniformly along it.
    pub fn sample_point(&self, u: [f64; 2]) -> Option<EdgePoint> {
        let total = *self.cdf.last()?;
        let i = self.cdf.partition_point(|&c| c <= u[0] * total).min(self.edges.len() - 1);
        let pick = (self.cdf[i] - if i == 0 { 0.0 } else { self.cdf[i - 1] }) / total;
        if pick <= 0.0 {
            return None;
        }
        let e = &self.edges[i];
        let (p, t, n1, q, speed) = point_on(&e.curve, u[1])?;
        Some(EdgePoint { shape: e.shape, p, t, n1, q, wedge: e.wedge, weight: speed * e.wedge / pick })
    }
}

/// The point at u ∈ [0, 1) of a curve: position, unit tangent, n1, q, |dp/du|.
fn point_on(curve: &Curve, u: f64) -> Option<(DVec3, DVec3, DVec3, DVec3, f64)> {
    let (p, dp, n1, q) = match *curve {
        Curve::Straight { a, b, n1, q } => (a + (b - a) * u, b - a, n1, q),
        Curve::Rim(t) => {
            let angle = std::f64::consts::TAU * u;
            let (s, c) = angle.sin_cos();
            let n = t.normal(DVec3::Z).normalize();
            let dp = t.vector(DVec3::new(-s, c, 0.0)) * std::f64::consts::TAU;
            let radial = t.vector(DVec3::new(c, s, 0.0));
            let q = (radial - n * n.dot(radial)).normalize_or_zero();
            (t.point(DVec3::new(c, s, 0.0)), dp, n, q)
        }
    };
    let speed = dp.length();
    (speed > 0.0 && speed.is_finite() && q != DVec3::ZERO).then(|| (p, dp / speed, n1, q, speed))
}

fn length(curve: &Curve) -> f64 {
    match *curve {
        Curve::Straight { a, b, .. } => (b - a).length(),
        Curve::Rim(t) => std::f64::consts::PI * (t.vector(DVec3::X).length() + t.vector(DVec3::Y).length()),
    }
}

/// A sheet's rim segment a → b: the wedge runs from the face normal `n` over the rim to
/// −n, through the in-plane direction pointing away from the face (`inside` a point of it).
fn rim_segment(a: DVec3, b: DVec3, n: DVec3, inside: DVec3) -> Curve {
    let t = (b - a).normalize_or_zero();
    let mut q = t.cross(n);
    if q.dot(inside - a) > 0.0 {
        q = -q;
    }
    Curve::Straight { a, b, n1: n, q }
}

/// A convex edge a → b between faces with outward normals n1, n2 (the wedge from n1 to
/// n2, the short way); `None` for a flat or a folded-back pair.
fn convex_edge(a: DVec3, b: DVec3, n1: DVec3, n2: DVec3) -> Option<(Curve, f64)> {
    let q = n2 - n1 * n1.dot(n2);
    let ql = q.length();
    if ql < 1e-9 {
        return None;
    }
    let wedge = n1.dot(n2).clamp(-1.0, 1.0).acos();
    Some((Curve::Straight { a, b, n1, q: q / ql }, wedge))
}

fn cube_edges(t: &Transform, push: &mut impl FnMut(Curve, f64)) {
    for e in shape::cube_edges(t) {
        if let Some((curve, wedge)) = convex_edge(e.a, e.b, e.normals[0], e.normals[1]) {
            push(curve, wedge);
        }
    }
}

fn mesh_edges(m: &Mesh, push: &mut impl FnMut(Curve, f64)) {
    for e in m.edges().iter() {
        let n1 = m.face_normal(e.first);
        // A degenerate face (zero area, no normal) occludes nothing.
        if n1 == DVec3::ZERO || (e.faces == 2 && m.face_normal(e.second) == DVec3::ZERO) {
            continue;
        }
        if e.faces != 2 {
            // A rim, or each face's rim where the surface is not a manifold.
            push(rim_segment(e.a, e.b, n1, e.opposite), std::f64::consts::PI);
            continue;
        }
        // Convex: the second face's corner off the edge lies behind the first face's plane.
        let far = m
            .triangle(e.second)
            .into_iter()
            .max_by(|x, y| (x - e.a).cross(e.b - e.a).length_squared().total_cmp(&(y - e.a).cross(e.b - e.a).length_squared()));
        let convex = far.is_some_and(|f| m.face_normal(e.first).dot(f - e.a) < -1e-12 * (e.b - e.a).length_squared());
        if convex {
            if let Some((curve, wedge)) = convex_edge(e.a, e.b, n1, m.face_normal(e.second)) {
                push(curve, wedge);
            }
        }
    }
}

/// The edges on the terminators of the scene's point, spot and directional lights.
pub struct EdgeTerminators {
    /// (light, edge, fillet normal of a straight edge's terminator plane or `None` for a
    /// rim, which is on every terminator).
    entries: Vec<(usize, Place, usize, Option<DVec3>)>,
    pick: EmitterSelection,
}

impl EdgeTerminators {
    /// The terminator edges of every delta light over `edges`; `None` when there is none.
    /// With `direct_only` (paths of two segments) a light at the pinhole is left out: the
    /// camera sees none of its shadows (each hides behind what casts it).
    pub fn new(scene: &Scene, edges: &OccluderEdges, direct_only: bool) -> Option<EdgeTerminators> {
        let mut entries = Vec::new();
        let mut weights = Vec::new();
        for (k, place, power) in delta_light_places(scene, direct_only) {
            for (i, edge) in edges.edges.iter().enumerate() {
                // A straight edge's plane toward the light is the same all along it; a
                // rim's is found per point (it is on every terminator).
                let normal = match edge.curve {
                    Curve::Straight { a, b, n1, q } => {
                        let Some(n) = terminator_normal((b - a).normalize_or_zero(), place.toward(a), n1, q, edge.wedge) else { continue };
                        Some(n)
                    }
                    Curve::Rim(_) => None,
                };
                entries.push((k, place, i, normal));
                weights.push(power * length(&edge.curve));
            }
        }
        (!entries.is_empty()).then(|| EdgeTerminators { entries, pick: EmitterSelection::from_weights(&weights) })
    }

    /// The number of terminator edges.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// A point on a terminator edge toward its light, as a terminator-curve sample
    /// (weight |t × u| ds / pdf, (M61)).
    pub fn sample(&self, scene: &Scene, edges: &OccluderEdges, stream: &mut SampleStream) -> Option<CurveSample> {
        let i = self.pick.pick(stream.next_1d())? as usize;
        let (emitter, place, edge, normal) = self.entries[i];
        let e = &edges.edges[edge];
        let (p, t, n1, q, speed) = point_on(&e.curve, stream.next_1d())?;
        let (u, dist) = match place {
            Place::At(y) => {
                let d = y - p;
                let r = d.length();
                (d / r, r)
            }
            Place::Toward(u) => (u, f64::INFINITY),
        };
        let n = match normal {
            Some(n) => n,
            None => terminator_normal(t, u, n1, q, e.wedge)?,
        };
        let radiance = delta_light_radiance(&scene.emitters[emitter], p, dist)?;
        let weight = t.cross(u).length() * speed / self.pick.pdf(i as u32);
        weight.is_finite().then_some(CurveSample { emitter, shape: e.shape, p, n, u, dist, radiance, weight })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use glam::{DAffine3, DQuat};
    use isopath_render::bsdf::Bsdf;
    use isopath_render::emitter::Emitter;
    use isopath_render::scene::SceneBuilder;
    use isopath_render::Color;

    /// A unit cube ([−1, 1]³ turned about y, three faces toward the camera) and a square
    /// of half-size 2 under it, a point light above and beside (also the primary edges'
    /// test scene).
    pub(crate) fn scene() -> Scene {
        let mut b = SceneBuilder::new();
        b.look_at(DVec3::new(0.0, 3.0, 6.0), DVec3::ZERO, DVec3::Y, 40.0);
        let grey = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        let cube = Transform::new(DAffine3::from_rotation_translation(DQuat::from_rotation_y(0.3), DVec3::new(0.0, 1.5, 0.0))).unwrap();
        b.add_shape(Geometry::Cube(cube), grey);
        b.add_horizontal_square(0.0, 2.0, true, grey);
        b.add_emitter(Emitter::Point { position: DVec3::new(3.0, 6.0, 2.0), intensity: Color::splat(1.0) });
        b.build().unwrap()
    }

    #[test]
    fn a_cube_has_twelve_right_angled_edges_and_a_square_four_rims() {
        let edges = OccluderEdges::find(&scene()).unwrap();
        assert_eq!(edges.len(), 16);
        let right = edges.edges.iter().filter(|e| (e.wedge - std::f64::consts::FRAC_PI_2).abs() < 1e-12).count();
        let rims = edges.edges.iter().filter(|e| e.wedge == std::f64::consts::PI).count();
        assert_eq!((right, rims), (12, 4));
        // Σ len·Ψ: 12 edges of length 2 at π/2, 4 sides of length 4 at π.
        let total = 12.0 * 2.0 * std::f64::consts::FRAC_PI_2 + 4.0 * 4.0 * std::f64::consts::PI;
        assert!((edges.cdf.last().unwrap() - total).abs() < 1e-9 * total);
    }

    /// Every fillet normal of a sampled point is ⊥ the edge and between its faces' normals,
    /// and the weights average to Σ len·Ψ.
    #[test]
    fn sampled_wedges_are_between_the_faces() {
        let edges = OccluderEdges::find(&scene()).unwrap();
        let mut next = super::super::test_uniforms(7);
        let n = 4000;
        let mut mean = 0.0;
        for _ in 0..n {
            let e = edges.sample_point([next(), next()]).unwrap();
            mean += e.weight / n as f64;
            let m = e.normal(next() * e.wedge);
            assert!(m.dot(e.t).abs() < 1e-12 && (m.length() - 1.0).abs() < 1e-12);
            assert!(e.in_wedge(m));
        }
        let total = *edges.cdf.last().unwrap();
        assert!((mean - total).abs() < 1e-9 * total, "{mean} vs {total}");
    }

    /// A point light sees three faces of the cube: the six edges between a lit and an
    /// unlit face are on its terminator, and the square's four rims (a sheet's rim is on
    /// every terminator).
    #[test]
    fn the_terminator_edges_of_a_point_light() {
        let s = scene();
        let edges = OccluderEdges::find(&s).unwrap();
        let t = EdgeTerminators::new(&s, &edges, false).unwrap();
        assert_eq!(t.len(), 10);
    }
}
