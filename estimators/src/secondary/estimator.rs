//! The secondary boundary term, unidirectional (paper §4.2 and §5.2;
//! docs/math.md#secondary-boundary-term, (M22)–(M28)).
//!
//! A sample is a grazing point p_B on a moving implicit surface and a unit tangent ω at
//! it. The line through p_B along ω is a visibility boundary when κ_n(ω) > 0; along it
//! p_S (first hit toward +ω, the source side) and p_D (first hit toward −ω, the detector
//! side). The contribution is
//!
//! ```text
//!   −W(p_D → camera) · L_bg · κ_n(ω) · V_eff / (pdf_A(p_B) · pdf_θ(ω)),
//!   V_eff = V_B − (d/(s+d)) n_B·ẋ_S − (s/(s+d)) n_B·ẋ_D,
//! ```
//!
//! with s = |p_S − p_B|, d = |p_D − p_B|, ẋ_S = V_S n_S (material form) and ẋ_D the
//! camera-ray motion of p_D (it is the first vertex of the camera path, attached on its
//! ray by the interior term: ẋ_D = ṫ·d_c, ṫ = −∂φ/(∇φ·d_c)), zero on static geometry.
//! L_bg is the radiance arriving at p_B from p_S (path tracing from the source side):
//! the jump is that of the visibility between p_D and p_S. The occluder's own radiance
//! toward p_D adds no jump: in area measure its contribution carries |cos θ| at the
//! occluder, which vanishes at p_B where the line grazes it (docs/math.md (M25)). No
//! cosine or 1/r² factor multiplies this: they cancel in the change of variables.
//!
//! Occluders are all implicit surfaces of the scene (a static one still bounds a moving
//! receiver's shadow). Boundaries cast by the edges of non-implicit primitives
//! (rectangles, cubes) are not sampled: they are mesh edges, outside this term.
//!
//! Sampling: p_B by the proxy surface (a face of the shape's box, all crossings of the
//! line through it, three axes combined by MIS: pdf_A = Σ_a ⅓ |n_a| / |F_a|); ω by
//! [`TangentSampler`] (uniform and NEE to area lights, MIS); optionally the face
//! points by a guide built from a pilot pass ([`super::guide`]), the density of every
//! axis then evaluated at p's projections. Detection: the subpath from p_D by light
//! tracing, every vertex connected to the camera ([`super::detect`]); the radiance
//! difference by path length, so that each detector vertex gets the part of it that fits
//! in the scene's `max_depth` ([`super::source`]). In `bdpt` scenes both sides are
//! bidirectional: the source radiance by BDPT along the segment, the detection by every
//! split of the detector side between a subpath from p_D and a camera subpath, balance
//! heuristic ([`super::bidir`]).

use std::sync::Arc;

use glam::{DVec2, DVec3};
use isopath_autodiff::{Tape, Var};
use isopath_render::integrator::{BdptIntegrator, PathIntegrator};
use isopath_render::sampler::SampleStream;
use isopath_render::scene::{IntegratorKind, IntegratorSettings};
use isopath_render::shape::Hit;
use isopath_sdf::{Aabb, ImplicitSurface, Ray, RayHit, Stencil};
use rayon::prelude::*;

use super::bidir::{BidirDetector, BidirScratch};
use super::delta::{CurveSample, DeltaCurves};
use super::detect::{Detection, DetectorWalk};
use super::edges::{EdgeTerminators, OccluderEdges};
use super::env_table::EnvTable;
use super::guide::{cell_of, point_density, Guiding, SecondaryGuide};
use super::light_cut::CutLight;
use super::source::{DepthRadiance, SourceTracer};
use super::tangent::TangentSampler;
use crate::output::SampleOutput;
use crate::term::{Budget, Context, DerivativeTerm, PreparedTerm};

/// Most detector vertices when the scene's depth is unbounded.
const MAX_DETECTOR_VERTICES: usize = 32;

/// Proxy lines per block of work.
const BLOCK: usize = 512;

/// Random-stream tag of this term.
const STREAM_TAG: u64 = 0x5345_434f_0000_0000; // "SECO"
/// Random-stream tag of the delta-light curves.
const CURVE_TAG: u64 = 0x5345_434f_4445_4c54; // "SECODELT"
/// Random-stream tag of the lines through mesh and primitive edges.
const EDGE_TAG: u64 = 0x5345_434f_4544_4745; // "SECOEDGE"
/// Random-stream tag of the delta-light terminators on edges.
const EDGE_CURVE_TAG: u64 = 0x5345_434f_4543_5256; // "SECOECRV"
/// Random-stream tag of the pilot pass (independent of the estimate's streams).
const PILOT_TAG: u64 = 0x5345_434f_5049_4c54; // "SECOPILT"

/// The secondary boundary term (unidirectional).
#[derive(Clone, Debug)]
pub struct SecondaryTerm {
    /// Proxy lines per image pixel (each line yields every crossing of the surface). A
    /// pilot pass takes its share out of this budget.
    pub budget: Budget,
    /// Fraction of tangent directions drawn by NEE toward area lights (0: uniform θ).
    pub nee_fraction: f64,
    /// Guiding of the grazing points (see [`super::guide`]).
    pub guiding: Guiding,
    /// Continue the detector subpath from p_D by path tracing (indirect detection); off:
    /// p_D connected to the camera only.
    pub indirect_detection: bool,
    /// Include the motion of the segment's endpoints (source and detector) in V_eff
    /// (docs/math.md (M24)). Off, V_eff = V_B: the estimator then misses the lever-arm
    /// terms, which only a test that shows the FD harness catching it should want.
    pub endpoint_velocities: bool,
    /// Sample the boundary segments that end on point, spot and directional lights along
    /// the occluders' terminator curves (docs/math.md (M34)); off, the estimator misses
    /// the direct shadows of delta lights (for the tests that show it).
    pub delta_lights: bool,
}

impl Default for SecondaryTerm {
    /// As many proxy lines per pixel as the interior's spp, NEE for half the tangents,
    /// guiding by a pilot pass of 10% of the lines, indirect detection.
    fn default() -> Self {
        SecondaryTerm {
            budget: Budget::PerSpp(1.0),
            nee_fraction: 0.5,
            guiding: Guiding::pilot(),
            indirect_detection: true,
            endpoint_velocities: true,
            delta_lights: true,
        }
    }
}

struct Occluder {
    shape: usize,
    bbox: Aabb,
    /// Areas of the faces orthogonal to x, y, z.
    face_area: [f64; 3],
}

/// The term prepared for one scene.
pub struct PreparedSecondary<'a> {
    ctx: &'a Context<'a>,
    occluders: Vec<Occluder>,
    lights: Vec<CutLight>,
    /// Plane–sphere table of the environment map, if the scene has one.
    env: Option<EnvTable>,
    /// Proxy lines of the estimate (the pilot's are extra, counted in `pilot_lines`).
    samples: usize,
    nee_fraction: f64,
    /// Tracer of the radiance on either side of the segment (the scene's integrator;
    /// depth counts the camera → p_D segment as used).
    side: SourceTracer,
    /// The detector subpath (unidirectional).
    detector: DetectorWalk,
    /// Bidirectional detection, for `bdpt` scenes.
    bidir: Option<BidirDetector>,
    guide: Option<Arc<SecondaryGuide>>,
    pilot_lines: usize,
    /// [`SecondaryTerm::endpoint_velocities`].
    endpoint_velocities: bool,
    /// Terminator curves from the delta lights, and how many samples they get.
    curves: Option<(DeltaCurves, usize)>,
    /// The occluding edges of meshes and primitives ([`super::edges`]).
    edges: Option<OccluderEdges>,
    /// Per shape that is an area light, the lights but its own (for the NEE of lines
    /// through its edges; empty when there are no edge lines).
    lights_but: Vec<Option<Vec<CutLight>>>,
    /// Samples of boundary lines through those edges (0 when they cannot contribute).
    edge_lines: usize,
    /// The edges on delta lights' terminators, and how many samples they get.
    edge_curves: Option<(EdgeTerminators, usize)>,
}

/// One boundary segment that reaches the camera, before its velocity (its detections
/// are in the [`Scratch`]).
struct Segment {
    n: DVec3,
    det: Hit,
    source: Option<Hit>,
    /// s = |p_S − p_B| (∞ when the source ray escapes or ends on a directional light).
    source_dist: f64,
}

/// One detection of a segment.
struct Conn {
    /// Its pixels in [`Scratch::pixels`] (weights: filter × W·H · κ / (pdfs · lines)).
    range: (usize, usize),
    /// Detector weight times −L_bg (up to the path length it has room for), per channel.
    rgb: [f64; 3],
    /// Whether p_D is not the camera path's first vertex (ẋ_D then in material form).
    indirect: bool,
    /// Vertices between p_D and the pinhole ([`Detection::vertex`]).
    vertex: usize,
}

/// Per-worker buffers, reused across samples.
#[derive(Default)]
struct Scratch {
    crossings: Vec<RayHit>,
    stencils: (Stencil, Stencil),
    pairs: Vec<(u32, [f64; 2])>,
    detections: Vec<Detection>,
    bg: DepthRadiance,
    conns: Vec<Conn>,
    pixels: Vec<(usize, f64)>,
    bidir: BidirScratch,
}

impl DerivativeTerm for SecondaryTerm {
    fn name(&self) -> &str {
        "secondary"
    }

    fn prepare<'a>(&self, ctx: &'a Context<'a>) -> Option<Box<dyn PreparedTerm + 'a>> {
        self.prepare_secondary(ctx).map(|p| Box::new(p) as Box<dyn PreparedTerm + 'a>)
    }
}

impl SecondaryTerm {
    /// The term prepared for `ctx` (with its pilot pass, when guiding asks for one), or
    /// `None` when it cannot contribute.
    pub fn prepare_secondary<'a>(&self, ctx: &'a Context<'a>) -> Option<PreparedSecondary<'a>> {
        let scene = ctx.scene;
        let max_depth = scene.integrator.path_max_depth();
        // A boundary segment needs a detector vertex and a segment beyond it: depth ≥ 2.
        if (0..2).contains(&max_depth) || scene.emitters.is_empty() {
            return None;
        }
        // Every implicit surface can carry a boundary once anything moves: a static
        // occluder still moves relative to a moving receiver or source (V_S, V_D terms).
        let moves_light = ctx.space.translates_any_light();
        let moves_camera = ctx.space.moves_camera();
        // A surface moves relative to the camera: a shape, or every shape when the camera moves.
        let moves_surface = (0..scene.shapes.len()).any(|i| ctx.space.moves(i)) || moves_camera;
        if !moves_surface && !moves_light {
            return None;
        }
        let occluders: Vec<Occluder> = scene
            .shapes
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_implicit())
            .map(|(i, s)| {
                let b = s.implicit().expect("implicit").bounding_box();
                let e = b.size();
                Occluder { shape: i, bbox: b, face_area: [e.y * e.z, e.x * e.z, e.x * e.y] }
            })
            .collect();
        let edges = OccluderEdges::find(scene);
        if occluders.is_empty() && edges.is_none() {
            return None;
        }
        let pixels = scene.film.pixel_count() as f64;
        let spp = self.budget.samples_per_pixel(ctx.spp);
        let total = ((pixels * spp).ceil() as usize).max(BLOCK);
        let settings = IntegratorSettings { hide_emitters: false, ..scene.integrator };
        let n_occ = occluders.len();
        let detector = DetectorWalk::new(max_depth, settings.rr_depth, self.indirect_detection, MAX_DETECTOR_VERTICES);
        let (side, bidir) = match settings.kind {
            IntegratorKind::Bdpt => (
                SourceTracer::Bdpt(BdptIntegrator::from_settings(&IntegratorSettings {
                    max_depth: if max_depth < 0 { -1 } else { max_depth - 1 },
                    ..settings
                })),
                Some(BidirDetector { max_intermediate: detector.max_vertices.saturating_sub(1), rr_depth: settings.rr_depth }),
            ),
            _ => (SourceTracer::Path(PathIntegrator::from_settings(&settings)), None),
        };
        let curves = if self.delta_lights && !occluders.is_empty() {
            let shapes: Vec<usize> = occluders.iter().map(|o| o.shape).collect();
            DeltaCurves::new(scene, &shapes, max_depth == 2).map(|c| (c, total))
        } else {
            None
        };
        let edge_curves = match &edges {
            Some(e) if self.delta_lights => EdgeTerminators::new(scene, e, max_depth == 2).map(|c| (c, total)),
            _ => None,
        };
        // With delta lights only and two segments, the source side has room for the
        // boundary segment alone, which no path can close on a delta light: the proxy
        // lines can contribute nothing, only the terminator curves can.
        // A moving light alone (no moving surface) is a point or spot light: only the
        // curves of its terminators carry its shadows' motion.
        let lines_contribute = moves_surface && (max_depth != 2 || scene.emitters.iter().any(|e| !e.is_delta()));
        if !lines_contribute && curves.is_none() && edge_curves.is_none() {
            return None;
        }
        let edge_lines = if lines_contribute && edges.is_some() { total } else { 0 };
        let mut prepared = PreparedSecondary {
            curves,
            ctx,
            occluders,
            lights: CutLight::all(scene),
            env: EnvTable::for_scene(scene),
            samples: total,
            nee_fraction: self.nee_fraction,
            side,
            detector,
            bidir,
            guide: None,
            pilot_lines: 0,
            endpoint_velocities: self.endpoint_velocities,
            lights_but: if edge_lines > 0 {
                scene.shapes.iter().enumerate().map(|(i, s)| s.emitter.map(|_| CutLight::all_but(scene, Some(i)))).collect()
            } else {
                Vec::new()
            },
            edges,
            edge_lines,
            edge_curves,
        };
        if !lines_contribute || prepared.occluders.is_empty() {
            prepared.samples = 0;
            return Some(prepared);
        }
        match &self.guiding {
            Guiding::Off => {}
            Guiding::Fixed(g) => prepared.guide = (g.occluders() == n_occ && g.resolution() > 0).then(|| g.clone()),
            &Guiding::Pilot { fraction, resolution, floor } => {
                let pilot = ((fraction.clamp(0.0, 0.9) * total as f64).round() as usize).max(64);
                prepared.samples = total.saturating_sub(pilot).max(BLOCK);
                prepared.pilot_lines = pilot;
                prepared.guide = Some(Arc::new(prepared.pilot(pilot, resolution.max(1), floor)));
            }
        }
        Some(prepared)
    }

    /// A guide for `ctx` from a pilot pass with this term's settings (fraction and
    /// resolution of [`Guiding::Pilot`], or the defaults), to be passed back in as
    /// [`Guiding::Fixed`] while the shape changes little.
    pub fn build_guide(&self, ctx: &Context<'_>) -> Option<Arc<SecondaryGuide>> {
        let guiding = match self.guiding {
            Guiding::Pilot { .. } => self.guiding.clone(),
            _ => Guiding::pilot(),
        };
        let term = SecondaryTerm { guiding, ..self.clone() };
        term.prepare_secondary(ctx).and_then(|p| p.guide)
    }
}

/// Newton steps along the gradient onto φ = 0 (crossings come to the tracer's tolerance;
/// curvature and normal are evaluated at the refined point, docs/math.md#robustness-near-grazing-configurations).
fn project(surface: &dyn ImplicitSurface, mut p: DVec3) -> DVec3 {
    for _ in 0..3 {
        let (f, g) = surface.value_grad(p);
        let g2 = g.length_squared();
        if g2 < 1e-24 {
            break;
        }
        p -= g * (f / g2);
    }
    p
}

impl PreparedSecondary<'_> {
    /// Parameter partials of the normal velocity at a hit on a moving implicit surface,
    /// scaled by `factor(gradient)` (one factor per velocity variant), appended to `pairs`.
    fn velocity_pairs(
        &self,
        shape: usize,
        p: DVec3,
        factor: impl Fn(DVec3) -> [f64; 2],
        stencils: &mut (Stencil, Stencil),
        pairs: &mut Vec<(u32, [f64; 2])>,
    ) {
        let scene = self.ctx.scene;
        if !self.ctx.space.moves(shape) {
            return;
        }
        let Some(surface) = scene.shapes[shape].implicit() else { return };
        let (_, g, h) = surface.value_grad_hess(p);
        let k = factor(g);
        if k == [0.0; 2] || !k.iter().all(|x| x.is_finite()) {
            return;
        }
        self.ctx.space.partials_at(shape, surface.as_ref(), p, g, h, &mut stencils.0, &mut stencils.1);
        pairs.extend(stencils.1.as_slice().iter().map(|e| (e.index as u32, [k[0] * e.weight, k[1] * e.weight])));
    }

    /// The boundary segment at grazing point `p` of occluder `occ`, weighted by
    /// `inv_pdf_point` = 1/(pdf_A · P(occluder)), if it has a detected, non-zero jump;
    /// its detections go to `scratch.conns` / `scratch.pixels`.
    fn segment(&self, occ: &Occluder, p: DVec3, inv_pdf_point: f64, stream: &mut SampleStream, scratch: &mut Scratch) -> Option<Segment> {
        let scene = self.ctx.scene;
        let surface = scene.shapes[occ.shape].implicit().expect("implicit");
        let (_, g, h) = surface.value_grad_hess(p);
        let gl = g.length();
        if gl < crate::attach::MIN_GRADIENT_NORM {
            return None;
        }
        let n = g / gl;
        let sampler = TangentSampler::new(&self.lights, self.env.as_ref(), p, n, self.nee_fraction);
        let u = [stream.next_1d(), stream.next_1d(), stream.next_1d()];
        let (w, pdf_theta) = sampler.sample(u)?;
        let kappa = w.dot(h * w) / gl;
        if kappa <= 0.0 {
            return None;
        }
        self.segment_along(p, n, w, kappa * inv_pdf_point / (pdf_theta * self.samples as f64), stream, scratch)
    }

    /// The boundary segment through grazing point `p` (outward normal `n`) along `w`,
    /// with `weight` the sample's measure over its density and sample count (κ_n/(pdf_A
    /// pdf_θ N) on an implicit occluder, sin²θ/(pdf_ℓψ pdf_θ N) on an edge), if it has a
    /// detected, non-zero jump; its detections go to `scratch.conns` / `scratch.pixels`.
    fn segment_along(
        &self,
        p: DVec3,
        n: DVec3,
        w: DVec3,
        weight: f64,
        stream: &mut SampleStream,
        scratch: &mut Scratch,
    ) -> Option<Segment> {
        let scene = self.ctx.scene;
        let eps = scene.ray_epsilon(p);
        let o = p + n * eps;
        let det = scene.intersect(o, -w, f64::INFINITY)?;
        // Detection: the subpath from p_D, every vertex connected to the camera
        // (W = β · f_s · |cos θ| · W_e / r² per unit film area, times W·H per unit pixel).
        match &self.bidir {
            Some(b) => b.detect(scene, &det, w, stream, &mut scratch.bidir, &mut scratch.detections),
            None => self.detector.walk(scene, &det, w, stream, &mut scratch.detections),
        }
        let film = &scene.film;
        let weight = (film.width * film.height) as f64 * weight;
        scratch.pixels.clear();
        scratch.conns.clear();
        for d in &scratch.detections {
            let start = scratch.pixels.len();
            film.footprint(d.film, |j, fw| scratch.pixels.push((j, fw * weight)));
            if scratch.pixels.len() > start {
                scratch.conns.push(Conn {
                    range: (start, scratch.pixels.len()),
                    rgb: d.weight.to_array(),
                    indirect: d.vertex > 0,
                    vertex: d.vertex,
                });
            }
        }
        if scratch.conns.is_empty() {
            return None;
        }
        // The radiance the line brings from the source side, by path length.
        let source = scene.intersect(o, w, f64::INFINITY);
        scratch.bg.trace(&self.side, scene, o, w, Some(source), stream);
        let max_depth = scene.integrator.path_max_depth();
        let bg = &scratch.bg;
        scratch.conns.retain_mut(|c| {
            let room = (max_depth >= 0).then(|| (max_depth as usize).saturating_sub(1 + c.vertex));
            let b = bg.up_to(room);
            for ch in 0..3 {
                c.rgb[ch] *= -b[ch];
            }
            c.rgb != [0.0; 3]
        });
        if scratch.conns.is_empty() {
            return None;
        }
        let source_dist = source.map_or(f64::INFINITY, |h| (h.p - p).length());
        Some(Segment { n, det, source, source_dist })
    }

    /// The boundary segment from terminator point `c` toward its delta light, if the
    /// light is unoccluded and the segment's other end is detected: its detections carry
    /// the jump −L_y (docs/math.md (M34)), weighted per unit arc length.
    fn curve_segment(&self, c: &CurveSample, samples: usize, stream: &mut SampleStream, scratch: &mut Scratch) -> Option<Segment> {
        let scene = self.ctx.scene;
        let o = c.p + c.n * scene.ray_epsilon(c.p);
        if scene.occluded(o, c.u, if c.dist.is_finite() { c.dist * (1.0 - 1e-7) } else { f64::INFINITY }) {
            return None;
        }
        let det = scene.intersect(o, -c.u, f64::INFINITY)?;
        match &self.bidir {
            Some(b) => b.detect(scene, &det, c.u, stream, &mut scratch.bidir, &mut scratch.detections),
            None => self.detector.walk(scene, &det, c.u, stream, &mut scratch.detections),
        }
        let film = &scene.film;
        let weight = (film.width * film.height) as f64 * c.weight / samples as f64;
        let max_depth = scene.integrator.path_max_depth();
        let jump = c.radiance.to_array();
        scratch.pixels.clear();
        scratch.conns.clear();
        for d in &scratch.detections {
            // The light's own segment needs one segment of room after the detector side.
            if max_depth >= 0 && (max_depth as usize) < d.vertex + 2 {
                continue;
            }
            let start = scratch.pixels.len();
            film.footprint(d.film, |j, fw| scratch.pixels.push((j, fw * weight)));
            if scratch.pixels.len() > start {
                let w = d.weight.to_array();
                scratch.conns.push(Conn {
                    range: (start, scratch.pixels.len()),
                    rgb: std::array::from_fn(|ch| -w[ch] * jump[ch]),
                    indirect: d.vertex > 0,
                    vertex: d.vertex,
                });
            }
        }
        scratch.conns.retain(|c| c.rgb != [0.0; 3]);
        if scratch.conns.is_empty() {
            return None;
        }
        Some(Segment { n: c.n, det, source: None, source_dist: c.dist })
    }

    /// Curve sample `k`: a terminator point, its segment and its scatter.
    fn curve(&self, k: usize, tape: &mut Tape, out: &mut SampleOutput<'_, '_>, scratch: &mut Scratch) {
        let Some((curves, samples)) = &self.curves else { return };
        let mut stream = SampleStream::new(self.ctx.seed, CURVE_TAG, k as u64, 2);
        let Some(c) = curves.sample(self.ctx.scene, &mut stream) else { return };
        let Some(seg) = self.curve_segment(&c, *samples, &mut stream, scratch) else { return };
        self.emit_from(c.shape, c.p, &seg, Some(c.emitter as u32), tape, out, scratch);
    }

    /// Edge line `k`: a point on an occluding edge, a fillet normal in its wedge, a
    /// direction about it (M60), its segment and its scatter.
    fn edge_line(&self, k: usize, tape: &mut Tape, out: &mut SampleOutput<'_, '_>, scratch: &mut Scratch) {
        let Some(edges) = &self.edges else { return };
        let mut stream = SampleStream::new(self.ctx.seed, EDGE_TAG, k as u64, 2);
        let Some(e) = edges.sample_point(stream.next_2d().to_array()) else { return };
        let n = e.normal(stream.next_1d() * e.wedge);
        let lights = self.lights_but[e.shape].as_deref().unwrap_or(&self.lights);
        let sampler = TangentSampler::new(lights, self.env.as_ref(), e.p, n, self.nee_fraction);
        let u = [stream.next_1d(), stream.next_1d(), stream.next_1d()];
        let Some((w, pdf_theta)) = sampler.sample(u) else { return };
        let sin_theta = w.cross(e.t).length();
        let weight = sin_theta * sin_theta * e.weight / (pdf_theta * self.edge_lines as f64);
        let Some(seg) = self.segment_along(e.p, n, w, weight, &mut stream, scratch) else { return };
        self.emit(e.shape, e.p, &seg, tape, out, scratch);
    }

    /// Edge terminator sample `k`: a point on an edge on a delta light's terminator (M61).
    fn edge_curve(&self, k: usize, tape: &mut Tape, out: &mut SampleOutput<'_, '_>, scratch: &mut Scratch) {
        let (Some(edges), Some((curves, samples))) = (&self.edges, &self.edge_curves) else { return };
        let mut stream = SampleStream::new(self.ctx.seed, EDGE_CURVE_TAG, k as u64, 2);
        let Some(c) = curves.sample(self.ctx.scene, edges, &mut stream) else { return };
        let Some(seg) = self.curve_segment(&c, *samples, &mut stream, scratch) else { return };
        self.emit_from(c.shape, c.p, &seg, Some(c.emitter as u32), tape, out, scratch);
    }

    /// Scatter a segment with its velocity V_eff = V_B − (d/(s+d)) n_B·ẋ_S − (s/(s+d)) n_B·ẋ_D,
    /// ẋ_D in the camera-ray form for direct detection (p_D is the camera path's first
    /// vertex) and in material form for indirect detection (as the interior term moves it).
    fn emit(&self, shape: usize, p: DVec3, seg: &Segment, tape: &mut Tape, out: &mut SampleOutput<'_, '_>, scratch: &mut Scratch) {
        self.emit_from(shape, p, seg, None, tape, out, scratch);
    }

    /// [`Self::emit`] for a segment ending on delta light `light` (a terminator-curve
    /// sample): a translated light moves the segment's source endpoint, ẋ_S = e, whose
    /// term of V_eff is −(d/(s+d)) n_B·e.
    #[allow(clippy::too_many_arguments)]
    fn emit_from(
        &self,
        shape: usize,
        p: DVec3,
        seg: &Segment,
        light: Option<u32>,
        tape: &mut Tape,
        out: &mut SampleOutput<'_, '_>,
        scratch: &mut Scratch,
    ) {
        let pairs = &mut scratch.pairs;
        let stencils = &mut scratch.stencils;
        pairs.clear();
        self.velocity_pairs(shape, p, |g| [-1.0 / g.length(); 2], stencils, pairs);
        if self.endpoint_velocities {
            self.endpoint_velocity_pairs(p, seg, &scratch.conns, stencils, pairs);
            if let Some(k) = light.filter(|_| seg.source_dist.is_finite()) {
                let d = (seg.det.p - p).length();
                let coef_s = d / (seg.source_dist + d);
                for m in self.ctx.space.motions_of_light(k).filter(|m| !m.rotation) {
                    let w = -coef_s * seg.n.dot(m.axis);
                    pairs.push((m.first, [w, w]));
                }
            }
        }
        if pairs.is_empty() {
            return;
        }
        tape.clear();
        let v = [tape.input(0.0), tape.input(0.0)];
        tape.add_param_partials(v, pairs.iter().copied());
        for c in &scratch.conns {
            let v = v[c.indirect as usize];
            let rgb: [Var<'_>; 3] = std::array::from_fn(|ch| v * c.rgb[ch]);
            out.add(tape, &scratch.pixels[c.range.0..c.range.1], rgb);
        }
    }

    /// The endpoints' terms of V_eff, −(d/(s+d)) n_B·ẋ_S − (s/(s+d)) n_B·ẋ_D, as parameter
    /// partials of the two velocity inputs (camera-ray form, material form of ẋ_D).
    fn endpoint_velocity_pairs(
        &self,
        p: DVec3,
        seg: &Segment,
        conns: &[Conn],
        stencils: &mut (Stencil, Stencil),
        pairs: &mut Vec<(u32, [f64; 2])>,
    ) {
        let n = seg.n;
        let det = &seg.det;
        let d = (det.p - p).length();
        let s = seg.source_dist;
        let (coef_s, coef_d) = if s.is_finite() { (d / (s + d), s / (s + d)) } else { (0.0, 1.0) };
        if let Some(src) = &seg.source {
            let Hit { shape, p: ps, .. } = *src;
            // ẋ_S = V_S n_S with V_S = −∂φ/|∇φ|: n_B·ẋ_S = −∂φ (n_S·n_B)/|∇φ|.
            self.velocity_pairs(shape as usize, ps, |g| [coef_s * g.normalize().dot(n) / g.length(); 2], stencils, pairs);
        }
        let dc = (det.p - self.ctx.scene.camera.position()).normalize();
        let (direct, indirect) = (conns.iter().any(|c| !c.indirect), conns.iter().any(|c| c.indirect));
        // Camera-ray form: ẋ_D = ṫ d_c with ṫ = −∂φ/(∇φ·d_c), n_B·ẋ_D = −∂φ (n_B·d_c)/(∇φ·d_c);
        // material form: n_B·ẋ_D = −∂φ (n_D·n_B)/|∇φ|.
        let factor = |g: DVec3| {
            [
                if direct { coef_d * n.dot(dc) / g.dot(dc) } else { 0.0 },
                if indirect { coef_d * g.normalize().dot(n) / g.length() } else { 0.0 },
            ]
        };
        self.velocity_pairs(det.shape as usize, det.p, factor, stencils, pairs);
        // A moving camera moves a directly detected p_D along its moving ray (M58):
        // ẋ_D = w − d_c (n_D·w)/(n_D·d_c), w = ȯ + t ḋ (e for a translation, a × (p_D − c)
        // for a rotation, (M57) with the opposite sign), on any kind of surface.
        if direct && self.ctx.space.moves_camera() {
            let c = self.ctx.scene.camera.position();
            let slope = det.n.dot(dc);
            if slope.abs() > crate::attach::MIN_GRADIENT_NORM {
                for m in self.ctx.space.camera_motions() {
                    let w = -m.relative_velocity(c, det.p);
                    let x_d = w - dc * (det.n.dot(w) / slope);
                    pairs.push((m.first, [-coef_d * n.dot(x_d), 0.0]));
                }
            }
        }
    }

    /// Grazing-point density of `p` (unit normal `n`) on occluder `oi`: the 3-axis MIS of
    /// the (guided) face densities at p's projections.
    fn pdf_point(&self, oi: usize, p: DVec3, n: DVec3) -> f64 {
        let occ = &self.occluders[oi];
        point_density(self.guide.as_ref().map(|g| &g.faces[oi]), &occ.bbox, &occ.face_area, p, n)
    }

    /// Trace proxy line `k` of the stream `tag` (with the guide when `guided`): every
    /// crossing becomes a boundary sample, scattered into `emit` when given. Returns the
    /// line's start (occluder, axis, face coordinates) and its pilot importance.
    #[allow(clippy::too_many_arguments)]
    fn line(
        &self,
        k: usize,
        tag: u64,
        guided: bool,
        scratch: &mut Scratch,
        mut emit: Option<(&mut Tape, &mut SampleOutput<'_, '_>)>,
    ) -> (usize, usize, DVec2, f64) {
        let scene = self.ctx.scene;
        let n_occ = self.occluders.len();
        let mut stream = SampleStream::new(self.ctx.seed, tag, k as u64, 2);
        let oi = ((stream.next_1d() * n_occ as f64) as usize).min(n_occ - 1);
        let occ = &self.occluders[oi];
        let surface = scene.shapes[occ.shape].implicit().expect("implicit");
        let axis = ((stream.next_1d() * 3.0) as usize).min(2);
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        let u2 = stream.next_2d();
        let uv = match (&self.guide, guided) {
            (Some(g), true) => g.faces[oi][axis].sample(u2),
            _ => u2,
        };
        let mut q = occ.bbox.min;
        q[a1] += uv.x * (occ.bbox.max[a1] - occ.bbox.min[a1]);
        q[a2] += uv.y * (occ.bbox.max[a2] - occ.bbox.min[a2]);
        let mut dir = DVec3::ZERO;
        dir[axis] = 1.0;
        let mut crossings = std::mem::take(&mut scratch.crossings);
        surface.line_crossings(&Ray::new(q, dir), &mut crossings);
        let mut importance = 0.0;
        for hit in crossings.iter() {
            let p = project(surface.as_ref(), q + dir * hit.t);
            let (_, g) = surface.value_grad(p);
            let n = g.normalize();
            let pdf_a = if guided { self.pdf_point(oi, p, n) } else { point_density(None, &occ.bbox, &occ.face_area, p, n) };
            if !(pdf_a > 0.0 && pdf_a.is_finite()) {
                continue;
            }
            let Some(seg) = self.segment(occ, p, n_occ as f64 / pdf_a, &mut stream, scratch) else { continue };
            match emit.as_mut() {
                Some((tape, out)) => self.emit(occ.shape, p, &seg, tape, out, scratch),
                None => {
                    for c in &scratch.conns {
                        let jump: f64 = c.rgb.iter().map(|x| x.abs()).sum();
                        importance += jump * scratch.pixels[c.range.0..c.range.1].iter().map(|(_, w)| w.abs()).sum::<f64>();
                    }
                }
            }
        }
        scratch.crossings = crossings;
        (oi, axis, uv, importance)
    }

    /// The pilot pass: `lines` uniform proxy lines, their mean importance per face cell.
    fn pilot(&self, lines: usize, res: usize, floor: f64) -> SecondaryGuide {
        let chunks = lines.div_ceil(BLOCK);
        let records: Vec<Vec<(usize, usize, usize, f64)>> = (0..chunks)
            .into_par_iter()
            .map(|c| {
                let mut scratch = Scratch::default();
                (c * BLOCK..((c + 1) * BLOCK).min(lines))
                    .map(|k| {
                        let (oi, axis, uv, imp) = self.line(k, PILOT_TAG, false, &mut scratch, None);
                        (oi, axis, cell_of(res, uv), if imp.is_finite() { imp } else { 0.0 })
                    })
                    .collect()
            })
            .collect();
        let cells = res * res;
        let mut sum: Vec<[Vec<f64>; 3]> = (0..self.occluders.len()).map(|_| std::array::from_fn(|_| vec![0.0; cells])).collect();
        let mut count: Vec<[Vec<f64>; 3]> = sum.clone();
        for (oi, axis, cell, imp) in records.into_iter().flatten() {
            sum[oi][axis][cell] += imp;
            count[oi][axis][cell] += 1.0;
        }
        for (s, c) in sum.iter_mut().zip(&count) {
            for a in 0..3 {
                for (v, &k) in s[a].iter_mut().zip(&c[a]) {
                    *v = if k > 0.0 { *v / k } else { 0.0 };
                }
            }
        }
        SecondaryGuide::from_weights(res, &sum, floor, lines)
    }

    /// The guide in use (built by the pilot pass or passed in), for reuse at later calls.
    pub fn guide(&self) -> Option<Arc<SecondaryGuide>> {
        self.guide.clone()
    }
}

impl PreparedSecondary<'_> {
    /// Samples of each kind of work: proxy lines, terminator curves, edge lines, edge
    /// terminators.
    fn work(&self) -> [usize; 4] {
        [self.samples, self.curves.as_ref().map_or(0, |(_, n)| *n), self.edge_lines, self.edge_curves.as_ref().map_or(0, |(_, n)| *n)]
    }
}

impl PreparedTerm for PreparedSecondary<'_> {
    fn blocks(&self) -> usize {
        self.work().iter().map(|n| n.div_ceil(BLOCK)).sum()
    }

    fn run_block(&self, block: usize, tape: &mut Tape, out: &mut SampleOutput<'_, '_>) {
        let mut scratch = Scratch::default();
        // Blocks of proxy lines, then of terminator curves, edge lines, edge terminators.
        let work = self.work();
        let mut first_block = 0;
        let mut part = 0;
        while part < work.len() && block >= first_block + work[part].div_ceil(BLOCK) {
            first_block += work[part].div_ceil(BLOCK);
            part += 1;
        }
        if part > 0 {
            let first = (block - first_block) * BLOCK;
            for k in first..(first + BLOCK).min(work[part]) {
                match part {
                    1 => self.curve(k, tape, out, &mut scratch),
                    2 => self.edge_line(k, tape, out, &mut scratch),
                    _ => self.edge_curve(k, tape, out, &mut scratch),
                }
            }
            return;
        }
        let first = block * BLOCK;
        let guided = self.guide.is_some();
        for k in first..(first + BLOCK).min(self.samples) {
            self.line(k, STREAM_TAG, guided, &mut scratch, Some((&mut *tape, &mut *out)));
        }
    }

    fn summary(&self) -> String {
        let guide = match &self.guide {
            Some(g) if self.pilot_lines > 0 => {
                format!(", guided ({}² cells per face, pilot of {} lines)", g.resolution(), self.pilot_lines)
            }
            Some(g) => format!(", guided by a given guide ({}² cells per face)", g.resolution()),
            None => String::new(),
        };
        let curves = match &self.curves {
            Some((c, n)) => format!(", {n} samples on {} terminator curve(s) of delta lights", c.len()),
            None => String::new(),
        };
        let edges = match (&self.edges, self.edge_lines, &self.edge_curves) {
            (Some(e), lines, curves) if lines > 0 || curves.is_some() => {
                let on = curves.as_ref().map_or(String::new(), |(c, n)| format!(", {n} samples on {} terminator edge(s)", c.len()));
                format!(", {lines} lines through {} mesh and primitive edge(s){on}", e.len())
            }
            _ => String::new(),
        };
        let caveat = crate::spec::delta_lobe_blind_spot(self.ctx.scene).map_or(String::new(), |w| format!("; warning: {w}"));
        format!(
            "{} proxy lines on {} implicit occluder(s){edges}, {} area light piece(s) for NEE{guide}{curves}{caveat}",
            self.samples,
            self.occluders.len(),
            self.lights.len()
        )
    }
}
