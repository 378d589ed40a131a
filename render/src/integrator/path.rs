//! `path`: unidirectional path tracing with next-event estimation, multiple importance
//! sampling (power heuristic) and Russian roulette, following Mitsuba 3's `path.cpp`
//! (`max_depth` counts segments: 1 = visible emitters only; `rr_depth` default 5,
//! continuation probability min(max throughput, 0.95)).
//!
//! Path replay for the estimators: [`PathIntegrator::trace`] takes a
//! [`PathRecorder`]. With [`NoRecord`] (what [`Integrator::sample`] uses) every hook
//! is an empty inline function and the forward loop carries no bookkeeping; with a
//! [`PathRecord`] (a reusable buffer owned by the caller) it stores every vertex and
//! every contribution with its detached densities and MIS weight.

use glam::{DVec2, DVec3};

use super::render::{CameraSample, SplatSink};
use super::roulette::russian_roulette;
use super::Integrator;
use crate::math::{mis_power, solid_angle_to_area, Frame};
use crate::sampler::SampleStream;
use crate::scene::{IntegratorSettings, Scene};
use crate::shape::ShapeId;
use crate::spectrum::Color;

/// One recorded surface vertex of a camera path (vertex 0 is the first hit after the
/// camera).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathVertex {
    /// World position.
    pub p: DVec3,
    /// Unit geometric normal (∇φ/|∇φ| on an implicit surface; after `flip_normals`).
    pub n: DVec3,
    /// Unit shading normal, the BSDF frame's ([`Hit::ns`](crate::shape::Hit::ns)).
    pub ns: DVec3,
    /// Surface coordinates of the hit, where a textured BSDF is resolved
    /// ([`Scene::bsdf`]).
    pub uv: DVec2,
    /// Shape hit.
    pub shape: ShapeId,
    /// Material index of that shape ([`Scene::materials`]).
    pub bsdf: u32,
    /// Area emitter on that shape, if any.
    pub emitter: Option<u32>,
    /// Whether the shape is an implicit surface (a vertex the estimators move in
    /// material form).
    pub implicit: bool,
    /// Unit direction toward the previous vertex (the camera for vertex 0).
    pub wi: DVec3,
    /// Detached solid-angle density of the direction that reached this vertex (from
    /// the camera: 1; else the BSDF sampling density at the previous vertex, or the
    /// discrete lobe probability for a delta lobe).
    pub pdf_dir: f64,
    /// The same converted to area measure at this vertex (0 when `pdf_dir` is a delta
    /// probability or the vertex is the first one).
    pub pdf_area: f64,
    /// Whether the direction that reached this vertex was a delta lobe.
    pub delta_in: bool,
    /// Detached path throughput arriving at this vertex (camera weight included,
    /// Russian-roulette divisions included).
    pub throughput: Color,
    /// Probability with which the path continued after this vertex (1 if no roulette).
    pub rr_continue: f64,
}

/// Emission reached by a BSDF-sampled (or camera) ray: contribution
/// `throughput · radiance · mis_weight`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmissionEvent {
    /// Index of the vertex on the emitter, or `None` when the ray escaped to the
    /// environment.
    pub vertex: Option<u32>,
    /// Direction of the escaping ray (for the environment; else the ray direction).
    pub dir: DVec3,
    /// Which emitter.
    pub emitter: u32,
    /// Emitted radiance.
    pub radiance: Color,
    /// Detached density NEE would have had for this point (solid angle, with the
    /// emitter selection probability), used in the MIS weight.
    pub pdf_emitter: f64,
    /// Detached MIS weight.
    pub mis_weight: f64,
    /// The added contribution (detached).
    pub contribution: Color,
}

/// A next-event connection from vertex `vertex` to a light sample: contribution
/// `throughput · f_s · |cos| · value · mis_weight / pdf_emitter`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConnectionEvent {
    /// The shading vertex.
    pub vertex: u32,
    /// Which emitter.
    pub emitter: u32,
    /// Light point (for infinite emitters: the shading point).
    pub p: DVec3,
    /// Light normal (zero for point and infinite emitters).
    pub n: DVec3,
    /// Unit direction from the vertex toward the light.
    pub wi: DVec3,
    /// Distance (infinite for environment lights).
    pub dist: f64,
    /// Emitted value toward the vertex (radiance, or I/r² for a point light).
    pub value: Color,
    /// Detached solid-angle density of the light sample, selection included (for a
    /// point light: the selection probability).
    pub pdf_emitter: f64,
    /// Detached BSDF density of the same direction (for MIS).
    pub pdf_bsdf: f64,
    /// Detached MIS weight.
    pub mis_weight: f64,
    /// The added contribution (detached).
    pub contribution: Color,
}

/// Hooks through which [`PathIntegrator::trace`] reports a path.
pub trait PathRecorder {
    /// A new path starts along the camera ray.
    #[inline(always)]
    fn begin(&mut self, _cam: &CameraSample) {}
    /// A surface vertex was reached; returns its index.
    #[inline(always)]
    fn vertex(&mut self, _v: PathVertex) -> u32 {
        0
    }
    /// The path continued after the last vertex with this probability.
    #[inline(always)]
    fn roulette(&mut self, _q: f64) {}
    /// An emitter was hit.
    #[inline(always)]
    fn emission(&mut self, _e: EmissionEvent) {}
    /// A light connection succeeded.
    #[inline(always)]
    fn connection(&mut self, _c: ConnectionEvent) {}
}

/// The recorder that records nothing (the plain forward path).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoRecord;

impl PathRecorder for NoRecord {}

/// A reusable record of one path: clear-and-refill, no allocation once warm.
#[derive(Clone, Debug, Default)]
pub struct PathRecord {
    /// The camera sample that started the path.
    pub camera: Option<CameraSample>,
    /// Surface vertices in order.
    pub vertices: Vec<PathVertex>,
    /// Emission contributions.
    pub emissions: Vec<EmissionEvent>,
    /// NEE contributions.
    pub connections: Vec<ConnectionEvent>,
}

impl PathRecord {
    /// An empty record.
    pub fn new() -> Self {
        Self::default()
    }
    /// Forget the previous path (keeps capacity).
    pub fn clear(&mut self) {
        self.camera = None;
        self.vertices.clear();
        self.emissions.clear();
        self.connections.clear();
    }
    /// Sum of all recorded contributions (equals the radiance estimate).
    pub fn total(&self) -> Color {
        let mut c = Color::zero();
        for e in &self.emissions {
            c += e.contribution;
        }
        for e in &self.connections {
            c += e.contribution;
        }
        c
    }
}

impl PathRecorder for PathRecord {
    fn begin(&mut self, cam: &CameraSample) {
        self.clear();
        self.camera = Some(*cam);
    }
    fn vertex(&mut self, v: PathVertex) -> u32 {
        self.vertices.push(v);
        (self.vertices.len() - 1) as u32
    }
    fn roulette(&mut self, q: f64) {
        if let Some(v) = self.vertices.last_mut() {
            v.rr_continue = q;
        }
    }
    fn emission(&mut self, e: EmissionEvent) {
        self.emissions.push(e);
    }
    fn connection(&mut self, c: ConnectionEvent) {
        self.connections.push(c);
    }
}

/// The start of a path traced by [`PathIntegrator::trace_from`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathStart {
    /// Ray origin (already offset off any surface it leaves).
    pub origin: DVec3,
    /// Unit direction.
    pub dir: DVec3,
    /// Farthest hit distance.
    pub tmax: f64,
    /// Segments already used (0 for a camera ray).
    pub depth: u32,
    /// Solid-angle density with which `dir` was sampled (MIS of the first emitter hit).
    pub pdf_dir: f64,
    /// Whether `dir` is deterministic or a delta sample (the first emitter hit then
    /// counts with weight 1).
    pub delta: bool,
    /// Throughput the path starts with.
    pub throughput: Color,
}

/// The `path` integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathIntegrator {
    /// Mitsuba `max_depth` (−1: unbounded).
    pub max_depth: i32,
    /// Mitsuba `rr_depth`.
    pub rr_depth: i32,
    /// Mitsuba `hide_emitters`.
    pub hide_emitters: bool,
}

impl PathIntegrator {
    /// From scene settings. A `direct` scene's settings give the path integrator that
    /// estimates the image `direct` renders (`IntegratorSettings::path_max_depth`), so
    /// that what traces paths for such a scene (the estimators' replays and radiance
    /// differences) differentiates that image and not a global-illumination one.
    pub fn from_settings(s: &IntegratorSettings) -> Self {
        PathIntegrator { max_depth: s.path_max_depth(), rr_depth: s.rr_depth, hide_emitters: s.hide_emitters }
    }

    /// Trace one camera path, reporting to `rec`; returns the radiance estimate (not
    /// yet multiplied by the camera sample's filter weight).
    #[inline]
    pub fn trace<R: PathRecorder>(&self, scene: &Scene, cam: &CameraSample, stream: &mut SampleStream, rec: &mut R) -> Color {
        rec.begin(cam);
        let start = PathStart {
            origin: cam.origin + cam.dir * cam.tmin,
            dir: cam.dir,
            tmax: cam.tmax - cam.tmin,
            depth: 0,
            pdf_dir: 1.0,
            delta: true,
            throughput: Color::splat(1.0),
        };
        self.trace_from(scene, &start, stream, rec)
    }

    /// Continue (or start) a path along an arbitrary ray, e.g. the estimators'
    /// background radiance L_bg along a boundary segment. `start.depth` segments count
    /// as already used against `max_depth`; `pdf_dir`/`delta` describe how the ray's
    /// direction was sampled (for the MIS weight of an emitter it hits; `delta = true`
    /// gives that emission full weight). The first recorded vertex is the first hit;
    /// `rec.begin` is not called.
    #[inline]
    pub fn trace_from<R: PathRecorder>(&self, scene: &Scene, start: &PathStart, stream: &mut SampleStream, rec: &mut R) -> Color {
        self.trace_from_known(scene, start, None, stream, rec)
    }

    /// [`PathIntegrator::trace_from`] when the caller has already traced the start ray:
    /// `first` is `Some(scene.intersect(start.origin, start.dir, start.tmax))`, used in
    /// place of that trace (the same path, one ray query fewer); `None` traces it.
    #[inline]
    pub fn trace_from_known<R: PathRecorder>(
        &self,
        scene: &Scene,
        start: &PathStart,
        first: Option<Option<crate::shape::Hit>>,
        stream: &mut SampleStream,
        rec: &mut R,
    ) -> Color {
        let mut first = first;
        let max_depth = if self.max_depth < 0 { u32::MAX } else { self.max_depth as u32 };
        let mut result = Color::zero();
        let mut throughput = start.throughput;
        let mut o = start.origin;
        let mut d = start.dir;
        let mut tmax = start.tmax;
        let mut depth: u32 = start.depth;
        let first_depth = start.depth;
        let mut prev_p = start.origin;
        let mut prev_pdf = start.pdf_dir;
        let mut prev_delta = start.delta;
        if depth >= max_depth {
            return result;
        }
        loop {
            let hit = match first.take() {
                Some(known) => known,
                None => scene.intersect(o, d, tmax),
            };
            let Some(hit) = hit else {
                if let Some(ei) = scene.environment {
                    if !(self.hide_emitters && depth == 0) {
                        let em = &scene.emitters[ei as usize];
                        let le = em.eval_environment(crate::math::to_vec::<f64>(d)).value();
                        let pdf_em = if prev_delta {
                            0.0
                        } else {
                            scene.emitter_pick_pdf(ei) * em.pdf_direct(&scene.shapes, prev_p, prev_p, DVec3::ZERO, d)
                        };
                        let w = if prev_delta { 1.0 } else { mis_power(prev_pdf, pdf_em) };
                        let c = throughput * le.scale(w);
                        result += c;
                        rec.emission(EmissionEvent {
                            vertex: None,
                            dir: d,
                            emitter: ei,
                            radiance: le,
                            pdf_emitter: pdf_em,
                            mis_weight: w,
                            contribution: c,
                        });
                    }
                }
                break;
            };
            let shape = &scene.shapes[hit.shape as usize];
            let wi_world = -d;
            let vi = rec.vertex(PathVertex {
                p: hit.p,
                n: hit.n,
                ns: hit.ns,
                uv: hit.uv,
                shape: hit.shape,
                bsdf: shape.bsdf,
                emitter: shape.emitter,
                implicit: shape.is_implicit(),
                wi: wi_world,
                pdf_dir: prev_pdf,
                pdf_area: if prev_delta { 0.0 } else { solid_angle_to_area(prev_pdf, prev_p, hit.p, hit.n) },
                delta_in: prev_delta && depth > first_depth,
                throughput,
                rr_continue: 1.0,
            });
            // Emission from an area light that the ray hit.
            if let Some(ei) = shape.emitter {
                if !(self.hide_emitters && depth == 0) && hit.n.dot(wi_world) > 0.0 {
                    let em = &scene.emitters[ei as usize];
                    if let crate::emitter::Emitter::Area { radiance, .. } = em {
                        let pdf_em = if prev_delta {
                            0.0
                        } else {
                            scene.emitter_pick_pdf(ei) * em.pdf_direct(&scene.shapes, prev_p, hit.p, hit.n, d)
                        };
                        let w = if prev_delta { 1.0 } else { mis_power(prev_pdf, pdf_em) };
                        let c = throughput * radiance.scale(w);
                        result += c;
                        rec.emission(EmissionEvent {
                            vertex: Some(vi),
                            dir: d,
                            emitter: ei,
                            radiance: *radiance,
                            pdf_emitter: pdf_em,
                            mis_weight: w,
                            contribution: c,
                        });
                    }
                }
            }
            if depth + 1 >= max_depth {
                break;
            }
            let bsdf = scene.bsdf(shape.bsdf, hit.uv, hit.p);
            let frame = Frame::from_normal(hit.ns);
            let wi = frame.to_local(wi_world);
            // Next-event estimation.
            if !scene.emitters.is_empty() && !bsdf.is_pure_delta() {
                if let Some((k, ds)) = scene.sample_emitter_direct(hit.p, stream) {
                    let wo = frame.to_local(ds.wi);
                    let (f, pdf_b) = bsdf.eval_pdf(wi, wo);
                    if !f.is_black() {
                        let vis = scene.light_visible(hit.p, hit.n, &ds);
                        if vis {
                            let pdf_l = ds.pdf * scene.emitter_pick_pdf(k);
                            let w = if ds.delta { 1.0 } else { mis_power(pdf_l, pdf_b) };
                            let c = throughput * f * ds.value.scale(wo.z.abs() * w / pdf_l);
                            result += c;
                            rec.connection(ConnectionEvent {
                                vertex: vi,
                                emitter: k,
                                p: ds.p,
                                n: ds.n,
                                wi: ds.wi,
                                dist: ds.dist,
                                value: ds.value,
                                pdf_emitter: pdf_l,
                                pdf_bsdf: pdf_b,
                                mis_weight: w,
                                contribution: c,
                            });
                        }
                    }
                }
            }
            // BSDF sampling.
            let u1 = stream.next_1d();
            let u2 = stream.next_2d();
            let Some(bs) = bsdf.sample(wi, u1, u2) else { break };
            throughput *= bs.weight;
            prev_pdf = bs.pdf;
            prev_delta = bs.delta;
            prev_p = hit.p;
            depth += 1;
            let Some((t, q)) = russian_roulette(throughput, depth as i32, self.rr_depth, stream) else { break };
            throughput = t;
            if q < 1.0 {
                rec.roulette(q);
            }
            d = frame.to_world(bs.wo);
            o = scene.offset_origin(hit.p, hit.n, d);
            tmax = f64::INFINITY;
        }
        result
    }
}

impl Integrator for PathIntegrator {
    fn sample(&self, scene: &Scene, cam: &CameraSample, stream: &mut SampleStream, _splats: &mut SplatSink) -> Color {
        self.trace(scene, cam, stream, &mut NoRecord)
    }
}
