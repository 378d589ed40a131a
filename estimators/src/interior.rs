//! The interior term for the unidirectional path integrator (docs/math.md#interior-term,
//! (M11)–(M13)).
//!
//! A path is sampled at the current parameters by the render crate's own
//! [`isopath_render::integrator::PathIntegrator::trace`] (same random streams as the forward render), recorded into a
//! [`PathRecord`], and replayed on the tape only if it depends on the parameters — a
//! vertex on a moving implicit surface, or a differentiated material, emitter or light
//! along it ([`depends_on_parameters`]):
//!
//! - the first vertex stays on its camera ray ([`attach_ray_point`]), which itself moves
//!   with the camera when the camera is differentiated ([`attach_camera_point`], on every
//!   kind of shape; docs/math.md "Camera motion"); later vertices on moving surfaces are
//!   re-attached in material form ([`attach_material_point`]); vertices on static
//!   geometry are constants;
//! - a BSDF-sampled segment x_{i−1} → x_i contributes f_s·G·J_i / (pdf_ω · detach(|cos θ_i|/r²)),
//!   whose value is the usual f_s·|cos θ_o|/pdf_ω but which carries the derivative;
//! - a next-event connection to a light point y contributes
//!   f_s·|cos θ|·L_e·(|cos θ_y|/r²) / (pdf_ω · detach(|cos θ_y|/r²)) (area lights; I/r² for
//!   point lights; direction-only for environment lights);
//! - sampling densities, MIS weights and Russian-roulette probabilities are detached.
//!
//! The replayed value equals the forward estimate (checked by the tests), so the
//! derivative is that of the very image the render produces.
//!
//! Delta (specular) lobes keep their recorded weight; a moving vertex reached through
//! one from a static vertex with a fixed incoming direction slides along the specular
//! ray (exact). Limitations, by design of the material form: a delta lobe whose
//! direction itself moves (at a moving vertex, or after one) is not re-derived.
//!
//! Appearance parameters (docs/math.md "Appearance parameters") enter the same replay as
//! parameter leaves: BSDF values through [`crate::appearance::bsdf_eval`], emission
//! through [`crate::appearance::emitted`]; a translated point or spot light
//! (docs/math.md "Light motion") through its position in the connections to it.

use glam::DVec3;
use isopath_autodiff::{Real, Tape, Var, Vector3};
use isopath_render::bsdf::TransportMode;
use isopath_render::emitter::{area_radiance, Emitter};
use isopath_render::integrator::{PathRecord, PathVertex};
use isopath_render::math::to_local_frame as to_local;
use isopath_render::scene::Scene;
use isopath_render::shape::Geometry;
use isopath_render::spectrum::{Color, Rgb};
use isopath_sdf::Stencil;
use smallvec::SmallVec;

use crate::appearance::{bsdf_eval, emission_factor, emitted, touches_appearance};
use crate::attach::{attach_camera_point, attach_material_point, attach_ray_point, constant, AttachedVertex, ImplicitAtHit};
use crate::camera_motion::{camera_ray, mesh_shading_normal};
use crate::forward::ForwardPaths;
use crate::params::ParamSpace;

/// Buffers reused between samples (no allocation once warm).
#[derive(Default)]
pub struct InteriorScratch {
    partials: Stencil,
    stencil: Stencil,
}

fn rgb_const<'t>(c: Color) -> Rgb<Var<'t>> {
    Rgb::constant(c)
}

/// Whether any vertex of the record lies on a surface the parameters move.
pub fn touches_moving_surface(rec: &PathRecord, space: &ParamSpace) -> bool {
    rec.vertices.iter().any(|v| v.implicit && space.moves(v.shape as usize))
}

/// Whether the record depends on the parameters at all: a moving camera, a vertex on a
/// moving surface, or a differentiated material or emitter along it.
pub fn depends_on_parameters(rec: &PathRecord, space: &ParamSpace) -> bool {
    space.moves_camera()
        || touches_moving_surface(rec, space)
        || space.moves_any_light() && rec.connections.iter().any(|c| space.motions_of_light(c.emitter).next().is_some())
        || touches_appearance(
            space,
            rec.vertices.iter().map(|v| v.bsdf),
            rec.emissions.iter().map(|e| e.emitter).chain(rec.connections.iter().map(|c| c.emitter)),
        )
}

/// Whether the vertex is static in the replay (not on a surface the parameters move).
fn is_static(scene: &Scene, space: &ParamSpace, v: &PathVertex) -> bool {
    !(scene.shapes[v.shape as usize].is_implicit() && space.moves(v.shape as usize))
}

/// The fixed ray a vertex lies on, if any: the camera ray for the first vertex; for a
/// vertex reached through a delta lobe of a static vertex whose own incoming
/// direction is fixed (its predecessor static too, or the camera), the specular ray
/// leaving it — the vertex then slides along that ray, as the first one does along
/// the camera ray (docs/math.md "Textured BSDFs and new materials in the estimators").
fn fixed_ray(scene: &Scene, space: &ParamSpace, vertices: &[PathVertex], index: usize, camera: (DVec3, DVec3)) -> Option<(DVec3, DVec3)> {
    if index == 0 {
        return Some(camera);
    }
    let (v, prev) = (&vertices[index], &vertices[index - 1]);
    let chain_fixed = is_static(scene, space, prev) && (index == 1 || is_static(scene, space, &vertices[index - 2]));
    (v.delta_in && chain_fixed).then_some((prev.p, -v.wi))
}

/// The moving camera ray of a sample: the recorded one and the same on the tape.
struct CameraRay<'t> {
    recorded: (DVec3, DVec3),
    origin: Vector3<Var<'t>>,
    dir: Vector3<Var<'t>>,
}

/// The first vertex on its moving camera ray (M58), on any kind of shape.
fn attach_on_moving_ray<'t>(
    tape: &'t Tape,
    scene: &Scene,
    space: &ParamSpace,
    v: &PathVertex,
    ray: &CameraRay<'t>,
    scratch: &mut InteriorScratch,
) -> AttachedVertex<'t> {
    let shape = &scene.shapes[v.shape as usize];
    match &shape.geometry {
        Geometry::Implicit { surface, .. } => {
            let (_, grad, hess) = surface.value_grad_hess(v.p);
            if space.moves(v.shape as usize) {
                space.partials_at(v.shape as usize, surface.as_ref(), v.p, grad, hess, &mut scratch.stencil, &mut scratch.partials);
            } else {
                scratch.partials.clear();
            }
            let at = ImplicitAtHit { grad, hess, partials: &scratch.partials };
            let mut a = attach_camera_point(tape, ray.origin, ray.dir, v.p, v.n, Some(at));
            if shape.flip_normals {
                a.normal = -a.normal;
            }
            a.shading = a.normal;
            a
        }
        Geometry::Mesh(mesh) if mesh.has_vertex_normals() => {
            let mut a = attach_camera_point(tape, ray.origin, ray.dir, v.p, v.n, None);
            a.shading = constant(v.ns);
            // The triangle under the recorded point, found again along the recorded ray.
            let (o, d) = ray.recorded;
            let t = (v.p - o).dot(d);
            let window = 1e-6 * t.abs().max(1.0);
            let tri = mesh.intersect(o, d, d.recip(), t - window, t + window).map(|h| h.tri);
            if let Some(ns) = tri.and_then(|tri| mesh_shading_normal(mesh, tri, a.position)) {
                a.shading = if ns.dot(constant(v.ns)).value() < 0.0 { -ns } else { ns };
            }
            a
        }
        _ => attach_camera_point(tape, ray.origin, ray.dir, v.p, v.n, None),
    }
}

fn attach_vertex<'t>(
    tape: &'t Tape,
    scene: &Scene,
    space: &ParamSpace,
    index: usize,
    vertices: &[PathVertex],
    ray: &CameraRay<'t>,
    scratch: &mut InteriorScratch,
) -> AttachedVertex<'t> {
    let camera = ray.recorded;
    let v = &vertices[index];
    if index == 0 && space.moves_camera() {
        return attach_on_moving_ray(tape, scene, space, v, ray, scratch);
    }
    let shape = &scene.shapes[v.shape as usize];
    let surface = match shape.implicit() {
        Some(s) if space.moves(v.shape as usize) => s,
        _ => return AttachedVertex::fixed_shaded(v.p, v.n, v.ns),
    };
    let (_, grad, hess) = surface.value_grad_hess(v.p);
    space.partials_at(v.shape as usize, surface.as_ref(), v.p, grad, hess, &mut scratch.stencil, &mut scratch.partials);
    let mut a = match fixed_ray(scene, space, vertices, index, camera) {
        Some((o, d)) => attach_ray_point(tape, o, d, (v.p - o).dot(d), grad, hess, &scratch.partials),
        None => attach_material_point(tape, v.p, grad, hess, &scratch.partials),
    };
    if shape.flip_normals {
        a.normal = -a.normal;
        a.shading = a.normal;
    }
    a
}

/// |cos θ at `n` toward `w`| / r² for the segment `d` = w·r (the "area" factor).
fn cos_over_r2<'t>(n: Vector3<Var<'t>>, d: Vector3<Var<'t>>) -> Var<'t> {
    let r2 = d.length_squared();
    n.dot(d).abs() / (r2 * r2.sqrt())
}

/// Replay `rec` on `tape`; returns the RGB contribution (radiance estimate, before the
/// camera filter weight), or `None` when the path does not depend on the parameters
/// (nothing to differentiate).
pub fn replay_path<'t>(
    tape: &'t Tape,
    scene: &Scene,
    space: &ParamSpace,
    rec: &PathRecord,
    scratch: &mut InteriorScratch,
) -> Option<[Var<'t>; 3]> {
    if !depends_on_parameters(rec, space) {
        return None;
    }
    let cam = rec.camera.as_ref()?;
    let (origin, dir) = camera_ray(tape, space, cam.origin, cam.dir);
    let ray = CameraRay { recorded: (cam.origin, cam.dir), origin, dir };
    let verts: SmallVec<[AttachedVertex<'t>; 8]> =
        (0..rec.vertices.len()).map(|i| attach_vertex(tape, scene, space, i, &rec.vertices, &ray, scratch)).collect();
    let pos = |i: isize| if i < 0 { origin } else { verts[i as usize].position };

    // Throughput arriving at each vertex, on the tape.
    let mut throughput: SmallVec<[Rgb<Var<'t>>; 8]> = SmallVec::new();
    for (i, v) in rec.vertices.iter().enumerate() {
        let t = if i == 0 {
            rgb_const(v.throughput)
        } else {
            let prev = &rec.vertices[i - 1];
            if v.delta_in || prev.throughput.is_black() {
                // Delta lobe: the recorded weight, held fixed.
                let ratio = Color::new(
                    ratio(v.throughput.r, prev.throughput.r),
                    ratio(v.throughput.g, prev.throughput.g),
                    ratio(v.throughput.b, prev.throughput.b),
                );
                throughput[i - 1] * rgb_const(ratio)
            } else {
                let (xa, xb) = (pos(i as isize - 1), pos(i as isize));
                let d = xb - xa;
                let wo = d.normalize();
                let wi = (pos(i as isize - 2) - xa).normalize();
                let na = verts[i - 1].shading;
                let (wi_local, wo_local) = (to_local(na, wi), to_local(na, wo));
                let f = bsdf_eval(tape, scene, space, prev.bsdf, prev.uv, prev.p, xa, wi_local, wo_local, TransportMode::Radiance);
                let cos_a = na.dot(wo).abs();
                let area = cos_over_r2(verts[i].normal, d);
                let weight = cos_a * area * verts[i].jacobian / (area.detach() * v.pdf_dir * prev.rr_continue);
                throughput[i - 1] * f * weight
            }
        };
        throughput.push(t);
    }

    let mut total: Rgb<Var<'t>> = Rgb::zero();
    for e in &rec.emissions {
        match e.vertex {
            Some(k) => {
                let k = k as usize;
                let wi = (pos(k as isize - 1) - pos(k as isize)).normalize();
                let mut le = area_radiance(e.radiance, verts[k].normal, wi);
                if !le.value().is_black() {
                    le = emitted(tape, scene, space, e.emitter, e.radiance, 1.0, e.dir);
                }
                total += throughput[k] * le * Var::constant(e.mis_weight);
            }
            None => {
                // Escape to the environment after the last vertex: direction measure, the
                // direction is the integration variable and stays fixed. A camera ray
                // that escapes at once sees the environment itself.
                let Some(m) = rec.vertices.len().checked_sub(1) else {
                    let seen = emitted(tape, scene, space, e.emitter, e.radiance, 1.0, e.dir) * seen_environment(scene, e.emitter, dir);
                    total += seen * Var::constant(e.mis_weight);
                    continue;
                };
                let last = &rec.vertices[m];
                let wi = (pos(m as isize - 1) - pos(m as isize)).normalize();
                let n = verts[m].shading;
                let wo = constant(e.dir);
                let bsdf = scene.bsdf(last.bsdf, last.uv, last.p);
                let n0 = Vector3::<f64>::from_f64(last.ns.to_array());
                let pdf = bsdf.pdf(to_local(n0, Vector3::from_f64(last.wi.to_array())), to_local(n0, Vector3::from_f64(e.dir.to_array())));
                if pdf <= 0.0 {
                    continue;
                }
                let (x, wi_local, wo_local) = (pos(m as isize), to_local(n, wi), to_local(n, wo));
                let f = bsdf_eval(tape, scene, space, last.bsdf, last.uv, last.p, x, wi_local, wo_local, TransportMode::Radiance);
                let w = n.dot(wo).abs() * Var::constant(e.mis_weight / (pdf * last.rr_continue));
                total += throughput[m] * f * emitted(tape, scene, space, e.emitter, e.radiance, 1.0, e.dir) * w;
            }
        }
    }
    for c in &rec.connections {
        let k = c.vertex as usize;
        let x = pos(k as isize);
        let n = verts[k].shading;
        let wi = (pos(k as isize - 1) - x).normalize();
        let vk = &rec.vertices[k];
        let (wo, geometric) = if c.dist.is_finite() {
            // A translated point or spot light: its position on the tape, y + Σ τ_k e_k.
            let mut light = constant(c.p);
            for m in space.motions_of_light(c.emitter).filter(|m| !m.rotation) {
                light = light + constant(m.axis) * tape.param(0.0, &[(m.first, 1.0)]);
            }
            let d = light - x;
            let wo = d.normalize();
            let g = match &scene.emitters[c.emitter as usize] {
                Emitter::Point { .. } => {
                    let r2 = d.length_squared();
                    r2.detach() / r2
                }
                Emitter::Spot(spot) => {
                    // The recorded value is I f(θ)/r² at the recorded point: scale by the
                    // ratio of f/r² at the moving point to its detached value.
                    // A rotated spot: its cone axis on the tape, a + Σ α_k (e_k × a).
                    let mut axis = constant(spot.frame.n);
                    for m in space.motions_of_light(c.emitter).filter(|m| m.rotation) {
                        axis = axis + constant(m.axis.cross(spot.frame.n)) * tape.param(0.0, &[(m.first, 1.0)]);
                    }
                    let r2 = d.length_squared();
                    let g = spot.falloff_about(axis, -d) / r2;
                    if g.value() <= 0.0 {
                        continue;
                    }
                    g / g.detach()
                }
                _ => {
                    let area = cos_over_r2(constant(c.n), d);
                    area / area.detach()
                }
            };
            (wo, g)
        } else {
            (constant(c.wi), Var::constant(1.0))
        };
        let f = bsdf_eval(tape, scene, space, vk.bsdf, vk.uv, vk.p, x, to_local(n, wi), to_local(n, wo), TransportMode::Radiance);
        let w = n.dot(wo).abs() * geometric * Var::constant(c.mis_weight / c.pdf_emitter);
        let g = emission_factor(&scene.emitters[c.emitter as usize], vk.p, c.dist);
        total += throughput[k] * f * emitted(tape, scene, space, c.emitter, c.value, g, c.wi) * w;
    }
    Some([total.r, total.g, total.b])
}

/// The environment map seen straight along the (rotating) camera ray `dir`, relative to
/// its recorded value: 1 per channel with the derivative of the map's lookup; exactly 1
/// for other emitters (uniform, or not seen along a camera ray) and when the camera does
/// not rotate (`dir` then carries no derivative).
fn seen_environment<'t>(scene: &Scene, emitter: u32, dir: Vector3<Var<'t>>) -> Rgb<Var<'t>> {
    let one = Var::constant(1.0);
    let Emitter::EnvMap(map) = &scene.emitters[emitter as usize] else { return Rgb::new(one, one, one) };
    let seen = map.eval(dir.normalize());
    let relative = |c: Var<'t>| if c.value() > 0.0 { c / c.value() } else { one };
    Rgb::new(relative(seen.r), relative(seen.g), relative(seen.b))
}

fn ratio(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        0.0
    } else {
        a / b
    }
}

/// The interior term of the path integrator, as a [`DerivativeTerm`](crate::term::DerivativeTerm).
///
/// When the context carries the forward render's record ([`crate::Context::forward`]) and
/// it matches the context (same seed, spp, film and moving shapes), only the samples that
/// touched a moving surface are traced and replayed; the others contribute nothing to the
/// derivative, so the result is the same.
#[derive(Clone, Copy, Debug, Default)]
pub struct InteriorTerm;

/// The interior term prepared for one scene: one block per image row.
pub struct PreparedInterior<'a> {
    ctx: &'a crate::term::Context<'a>,
    integrator: isopath_render::integrator::PathIntegrator,
    forward: Option<&'a ForwardPaths>,
}

impl crate::term::DerivativeTerm for InteriorTerm {
    fn name(&self) -> &str {
        "interior"
    }

    fn honours_pixel_spp(&self) -> bool {
        true
    }

    fn prepare<'a>(&self, ctx: &'a crate::term::Context<'a>) -> Option<Box<dyn crate::term::PreparedTerm + 'a>> {
        let moves_implicit = ctx.scene.shapes.iter().enumerate().any(|(i, s)| s.is_implicit() && ctx.space.moves(i));
        if !moves_implicit && !ctx.space.has_appearance() && !ctx.space.moves_any_light() && !ctx.space.moves_camera() {
            return None;
        }
        if ctx.scene.integrator.kind == isopath_render::scene::IntegratorKind::Bdpt {
            return Some(Box::new(crate::interior_bdpt::PreparedInteriorBdpt::new(ctx)));
        }
        let integrator = isopath_render::integrator::PathIntegrator::from_settings(&ctx.scene.integrator);
        // The record holds `spp` paths per pixel: it cannot serve a per-pixel budget.
        let forward = ctx.forward.filter(|f| ctx.pixel_spp.is_none() && f.matches(ctx.scene, ctx.space, ctx.spp, ctx.seed));
        Some(Box::new(PreparedInterior { ctx, integrator, forward }))
    }
}

impl crate::term::PreparedTerm for PreparedInterior<'_> {
    fn blocks(&self) -> usize {
        self.ctx.scene.film.height
    }

    fn run_block(&self, y: usize, tape: &mut Tape, out: &mut crate::output::SampleOutput<'_, '_>) {
        use isopath_render::integrator::generate_camera_sample;
        use isopath_render::sampler::SampleStream;
        let scene = self.ctx.scene;
        let w = scene.film.width;
        let mut rec = PathRecord::new();
        let mut scratch = InteriorScratch::default();
        for x in 0..w {
            let pixel = y * w + x;
            let spp = self.ctx.pixel_spp.map_or(self.ctx.spp, |m| m[pixel]).max(1);
            for s in 0..spp {
                if self.forward.as_ref().is_some_and(|f| !f.touches(pixel, s)) {
                    continue;
                }
                let mut stream = SampleStream::new(self.ctx.seed, pixel as u64, s as u64, 0);
                let cam = generate_camera_sample(scene, x as u32, y as u32, &mut stream);
                self.integrator.trace(scene, &cam, &mut stream, &mut rec);
                tape.clear();
                if let Some(rgb) = replay_path(tape, scene, self.ctx.space, &rec, &mut scratch) {
                    out.add(tape, &[(pixel, cam.weight / spp as f64)], rgb);
                }
            }
        }
    }

    fn summary(&self) -> String {
        match &self.forward {
            Some(f) => format!("path replay, {} spp, {} of {} forward paths retraced", self.ctx.spp, f.flagged(), f.samples()),
            None if self.ctx.pixel_spp.is_some() => "path replay, spp per pixel".to_string(),
            None => format!("path replay, {} spp", self.ctx.spp),
        }
    }
}
