//! A vertex of a bidirectional subpath and the quantities between two vertices that
//! bidirectional estimators are built from (Veach 1997 §10.2, pbrt-v3 `bdpt.h`): the
//! solid-angle → area density conversion, the BSDF density and value toward another
//! vertex, the geometry term, the unweighted inner connection, and one scattering step
//! of a subpath's random walk. [`super::BdptIntegrator`] and the estimators' detector
//! subpaths share them.

use glam::{DVec2, DVec3};

use crate::bsdf::TransportMode;

use super::roulette::russian_roulette;
use crate::math::{to_vec, Frame};
use crate::sampler::SampleStream;
use crate::scene::Scene;
use crate::shape::Hit;
use crate::spectrum::Color;

/// What a subpath vertex is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BdptVertexKind {
    /// The pinhole (first vertex of the camera subpath).
    Camera,
    /// A light endpoint: an emitter (area, point or infinite).
    Light {
        /// Emitter index.
        emitter: u32,
    },
    /// A surface vertex (possibly on an area emitter).
    Surface {
        /// Shape hit.
        shape: u32,
        /// Its BSDF index.
        bsdf: u32,
        /// Its area emitter, if any.
        emitter: Option<u32>,
        /// Whether the shape is an implicit surface (moved by the estimators).
        implicit: bool,
    },
    /// An escaped camera ray (infinite emitter `emitter`).
    Environment {
        /// Emitter index.
        emitter: u32,
    },
}

/// One vertex of a camera or light subpath, with pbrt-style forward and reverse area
/// densities (detached; used for the MIS weights).
#[derive(Clone, Copy, Debug)]
pub struct BdptVertex {
    /// What the vertex is.
    pub kind: BdptVertexKind,
    /// Position (for an environment vertex: a point along the escaping ray).
    pub p: DVec3,
    /// Geometric surface normal; zero when the vertex is not on a surface (camera,
    /// point light, environment).
    pub n: DVec3,
    /// Shading normal, the BSDF frame's (equal to `n` except on smooth-shaded meshes).
    pub ns: DVec3,
    /// Toward the previous vertex of the same subpath (surface vertices).
    pub wi: DVec3,
    /// Surface coordinates (where a textured BSDF is resolved; zero off surfaces).
    pub uv: DVec2,
    /// What the subpath carries: radiance on the camera subpath, importance on the
    /// light subpath (refraction tells them apart).
    pub mode: TransportMode,
    /// Direction pointing away from the scene toward an infinite emitter.
    pub dir_env: DVec3,
    /// Subpath throughput up to and including this vertex's arrival.
    pub beta: Color,
    /// Density of this vertex sampled from its predecessor (area measure; solid angle
    /// for infinite emitters).
    pub pdf_fwd: f64,
    /// Density of this vertex sampled from its successor (reverse direction).
    pub pdf_rev: f64,
    /// Whether the direction leaving this vertex came from a delta lobe.
    pub delta: bool,
}

impl BdptVertex {
    /// A vertex of kind `kind` at `p` (normal `n`, zero off surfaces) with throughput
    /// `beta` and forward density `pdf_fwd`; no incoming direction, reverse density 0.
    pub fn new(kind: BdptVertexKind, p: DVec3, n: DVec3, beta: Color, pdf_fwd: f64) -> Self {
        BdptVertex {
            kind,
            p,
            n,
            ns: n,
            wi: DVec3::ZERO,
            uv: DVec2::ZERO,
            mode: TransportMode::Radiance,
            dir_env: DVec3::ZERO,
            beta,
            pdf_fwd,
            pdf_rev: 0.0,
            delta: false,
        }
    }
    /// The surface vertex at `hit`, reached from world direction `wi` (pointing toward
    /// the previous vertex) with throughput `beta`; densities 0 until the caller sets
    /// them; radiance transport until the caller sets `mode`.
    pub fn surface(scene: &Scene, hit: &Hit, wi: DVec3, beta: Color) -> Self {
        let shape = &scene.shapes[hit.shape as usize];
        let kind = BdptVertexKind::Surface { shape: hit.shape, bsdf: shape.bsdf, emitter: shape.emitter, implicit: shape.is_implicit() };
        let mut v = BdptVertex::new(kind, hit.p, hit.n, beta, 0.0);
        v.ns = hit.ns;
        v.wi = wi;
        v.uv = hit.uv;
        v
    }
    /// Whether the vertex lies at infinity (environment, or a light endpoint on an
    /// infinite emitter).
    pub fn is_infinite(&self) -> bool {
        matches!(self.kind, BdptVertexKind::Environment { .. })
            || matches!(self.kind, BdptVertexKind::Light { .. }) && self.dir_env != DVec3::ZERO
    }
    /// Whether the vertex has a surface normal (densities toward it carry |cos θ|).
    pub fn on_surface(&self) -> bool {
        self.n != DVec3::ZERO
    }
    /// The emitter this vertex can act as (light endpoint or emissive surface).
    pub fn emitter(&self) -> Option<u32> {
        match self.kind {
            BdptVertexKind::Light { emitter } | BdptVertexKind::Environment { emitter } => Some(emitter),
            BdptVertexKind::Surface { emitter, .. } => emitter,
            BdptVertexKind::Camera => None,
        }
    }
    /// Unit direction from this vertex toward `other` (`other.dir_env` when `other` is
    /// at infinity).
    pub fn direction_to(&self, other: &BdptVertex) -> DVec3 {
        if other.is_infinite() {
            other.dir_env
        } else {
            (other.p - self.p).normalize()
        }
    }
    /// Solid-angle density with which this surface vertex's BSDF samples the world
    /// direction `wo` when light or importance arrived from `wi` (0 off surfaces).
    pub fn bsdf_pdf(&self, scene: &Scene, wi: DVec3, wo: DVec3) -> f64 {
        match self.kind {
            BdptVertexKind::Surface { bsdf, .. } => {
                let f = Frame::from_normal(self.ns);
                scene.bsdf(bsdf, self.uv, self.p).pdf(to_vec::<f64>(f.to_local(wi)), to_vec::<f64>(f.to_local(wo)))
            }
            _ => 0.0,
        }
    }
    /// p_A(next): the density, in the measure of `next`, with which this surface vertex
    /// samples `next` by its BSDF when arrived at from world direction `wi` — the
    /// forward or reverse vertex density of Veach 1997 §10.2 (pbrt-v3 `Vertex::Pdf` for
    /// a surface vertex). 0 off surfaces.
    pub fn pdf_scatter(&self, scene: &Scene, wi: DVec3, next: &BdptVertex) -> f64 {
        convert_density(self.bsdf_pdf(scene, wi, self.direction_to(next)), self, next)
    }
    /// f_s(wi → this vertex → `next`): the BSDF value from the vertex's own incoming
    /// direction toward `next`, without the cosine, in the vertex's transport mode (0
    /// off surfaces); in importance transport times [`shading_correction`].
    pub fn f(&self, scene: &Scene, next: &BdptVertex) -> Color {
        match self.kind {
            BdptVertexKind::Surface { bsdf, .. } => {
                let frame = Frame::from_normal(self.ns);
                let wo = (next.p - self.p).normalize();
                let (a, b) = (frame.to_local(self.wi), frame.to_local(wo));
                let f = scene.bsdf(bsdf, self.uv, self.p).eval_mode(to_vec::<f64>(a), to_vec::<f64>(b), self.mode);
                if self.mode == TransportMode::Importance {
                    f.scale(shading_correction(self.n, self.ns, self.wi, wo))
                } else {
                    f
                }
            }
            _ => Color::zero(),
        }
    }
}

/// The adjoint factor that shading normals put on importance transport (Veach 1997
/// §5.3.2, docs/math.md#shading-normals): |ω_prev·n_s| |ω_next·n_g| / (|ω_prev·n_g|
/// |ω_next·n_s|) at a vertex with geometric normal `ng` and shading normal `ns`,
/// reached from `prev` (toward the light side) and left toward `next`. With it, a
/// light subpath weighs each vertex as a camera path does, so that every bidirectional
/// strategy estimates the same image. Exactly 1 where the normals agree; 0 for a
/// direction tangent to the geometric surface.
#[inline]
pub fn shading_correction(ng: DVec3, ns: DVec3, prev: DVec3, next: DVec3) -> f64 {
    if ng == ns {
        return 1.0;
    }
    let den = prev.dot(ng).abs() * next.dot(ns).abs();
    if den == 0.0 {
        return 0.0;
    }
    prev.dot(ns).abs() * next.dot(ng).abs() / den
}

impl BdptVertex {
    /// |cos θ| between `w` and the normal this vertex's BSDF cosine uses: the shading
    /// normal on surfaces, 1 off them (camera, point lights, the environment).
    #[inline]
    pub fn shading_cos(&self, w: DVec3) -> f64 {
        if self.on_surface() {
            self.ns.dot(w).abs()
        } else {
            1.0
        }
    }
}

/// p_A = p_ω |cos θ_to| / r²: a solid-angle density at `from` toward `to` converted
/// into the measure of `to` (area; no cosine when `to` is not on a surface; unchanged
/// when `to` is at infinity, whose measure is solid angle) — pbrt-v3
/// `Vertex::ConvertDensity`. 0 when the vertices coincide.
#[inline]
pub fn convert_density(pdf: f64, from: &BdptVertex, to: &BdptVertex) -> f64 {
    if to.is_infinite() {
        return pdf;
    }
    let w = to.p - from.p;
    let d2 = w.length_squared();
    if d2 == 0.0 {
        return 0.0;
    }
    let mut p = pdf / d2;
    if to.on_surface() {
        p *= to.n.dot(w).abs() / d2.sqrt();
    }
    p
}

/// G(a ↔ b) = |cos θ_a| |cos θ_b| / r² times the visibility V(a ↔ b) (a cosine only
/// for a vertex on a surface, taken at its shading normal: with [`BdptVertex::f`]'s
/// importance factor this weighs a connection as a camera path weighs the same path)
/// — the geometry term of the path integral (Veach 1997 §8.2) that every connection
/// strategy evaluates.
pub fn geometry(scene: &Scene, a: &BdptVertex, b: &BdptVertex) -> f64 {
    let d = b.p - a.p;
    let d2 = d.length_squared();
    if d2 == 0.0 {
        return 0.0;
    }
    let w = d / d2.sqrt();
    let g = a.shading_cos(w) * b.shading_cos(w) / d2;
    if g == 0.0 || !scene.visible(a.p, a.n, b.p, b.n) {
        return 0.0;
    }
    g
}

/// The unweighted contribution of connecting surface vertex `q` (end of one subpath)
/// to surface vertex `p` (end of the other): β_q · f_s(→ q → p) · G(q ↔ p) ·
/// f_s(q → p →) · β_p, Veach 1997 §10.2's α^L_s c_{s,t} α^E_t for s, t ≥ 2. `None` when
/// either is not a surface vertex, either BSDF sends nothing along the edge, or the
/// edge is occluded. The vertices' delta flags do not matter: the edge is evaluated,
/// not sampled.
pub fn connect_vertices(scene: &Scene, q: &BdptVertex, p: &BdptVertex) -> Option<Color> {
    if !matches!(q.kind, BdptVertexKind::Surface { .. }) || !matches!(p.kind, BdptVertexKind::Surface { .. }) {
        return None;
    }
    let fq = q.f(scene, p);
    let fp = p.f(scene, q);
    if fq.is_black() || fp.is_black() {
        return None;
    }
    let g = geometry(scene, q, p);
    if g == 0.0 {
        return None;
    }
    Some(q.beta * fq * fp * p.beta.scale(g))
}

/// Where a subpath goes after [`scatter`].
#[derive(Clone, Copy, Debug)]
pub struct Scattered {
    /// World direction leaving the vertex.
    pub dir: DVec3,
    /// Subpath throughput along it (BSDF weight and roulette applied).
    pub beta: Color,
    /// Solid-angle density of `dir` (0 for a delta lobe: pbrt's remapping).
    pub pdf_fwd: f64,
}

/// One step of a subpath's random walk (pbrt-v3 `RandomWalk`) from its last vertex
/// `path[len − 1]` (a surface vertex), which is the walk's `bounces`-th scattering:
/// samples its BSDF (two numbers), marks the vertex `delta` when the lobe is one (then
/// both densities of the step are 0), sets the predecessor's (if any) reverse area
/// density `pdf_rev`, and plays [`russian_roulette`] (one number from `rr_depth` on).
/// `None` when the walk ends. The caller traces `dir` and sets the next vertex's
/// `pdf_fwd` with [`convert_density`].
pub fn scatter(scene: &Scene, path: &mut [BdptVertex], bounces: i32, rr_depth: i32, stream: &mut SampleStream) -> Option<Scattered> {
    let n = path.len();
    let v = path[n - 1];
    let BdptVertexKind::Surface { bsdf, .. } = v.kind else { return None };
    let bsdf = scene.bsdf(bsdf, v.uv, v.p);
    let frame = Frame::from_normal(v.ns);
    let wi = frame.to_local(v.wi);
    let u1 = stream.next_1d();
    let u2 = stream.next_2d();
    let bs = bsdf.sample_mode(wi, u1, u2, v.mode)?;
    let mut beta = v.beta * bs.weight;
    if v.mode == TransportMode::Importance {
        beta = beta.scale(shading_correction(v.n, v.ns, v.wi, frame.to_world(bs.wo)));
    }
    let mut pdf_rev = bsdf.pdf(to_vec::<f64>(bs.wo), to_vec::<f64>(wi));
    let mut pdf_fwd = bs.pdf;
    if bs.delta {
        path[n - 1].delta = true;
        pdf_rev = 0.0;
        pdf_fwd = 0.0;
    }
    if n >= 2 {
        path[n - 2].pdf_rev = convert_density(pdf_rev, &v, &path[n - 2]);
    }
    let beta = russian_roulette(beta, bounces, rr_depth, stream)?.0;
    Some(Scattered { dir: frame.to_world(bs.wo), beta, pdf_fwd })
}
