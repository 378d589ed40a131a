//! The interior term for the bidirectional integrator (docs/math.md#bidirectional-interior-term, (M14)).
//!
//! Each BDPT sample is recorded by the render crate's own [`BdptIntegrator::trace`]: both
//! subpaths and every contributing strategy (s, t) with its detached MIS weight and
//! contribution C = w · f(x̄)/p(x̄). A strategy's path x̄ = c₀ c₁ … c_{t−1} l_{s−1} … l₀ is
//! replayed on the tape when it touches a moving implicit surface, and contributes
//!
//! ```text
//!   C · f(x̄(π)) / detach(f(x̄(π)))
//! ```
//!
//! whose value is C and whose derivative is C·∂f/f: the density p and the weight w are
//! detached, as the material form requires. f is the measurement contribution in the same
//! parameterisation as the path integrator's interior term: the first surface vertex (c₁,
//! or for light tracing t = 1 the light-subpath vertex seen by the camera) slides along
//! its fixed camera ray, so neither W_e nor G(c₀, c₁) enters f; every later surface vertex
//! is in material form with its area factor J; f collects the BSDFs, the geometry terms
//! G = |cos||cos|/r² (|cos| alone toward an environment direction, |cos|/r² toward a point
//! light), and a spot light's falloff f(θ) toward the vertex it lights. Factors that do not depend on π (W_e, the emitted radiance of static
//! emitters) cancel in the ratio and are left out. Strategies through delta lobes (f = 0
//! without them) keep their recorded value and carry no derivative. Appearance
//! parameters enter f the same way: a differentiated BSDF through its evaluation, a
//! differentiated emission as L/detach(L) (module [`crate::appearance`]).

use glam::DVec3;
use isopath_autodiff::{Real, Tape, Var, Vector3};
use isopath_render::integrator::{
    generate_camera_sample, BdptIntegrator, BdptRecord, BdptVertex, BdptVertexKind, SplatSink, StrategyEvent,
};
use isopath_render::math::to_local_frame;
use isopath_render::sampler::SampleStream;
use isopath_render::spectrum::Rgb;
use isopath_render::Scene;
use isopath_sdf::Stencil;
use smallvec::SmallVec;

use crate::appearance::{bsdf_eval, emission_of, touches_appearance};
use crate::attach::{attach_material_point, attach_ray_point, constant, AttachedVertex};
use crate::output::SampleOutput;
use crate::params::ParamSpace;
use crate::term::{Context, PreparedTerm};

/// The interior term prepared for a `bdpt` scene: one block per image row.
pub struct PreparedInteriorBdpt<'a> {
    ctx: &'a Context<'a>,
    integrator: BdptIntegrator,
    /// Camera samples per pixel on average ([`Context::pixel_spp`] or `spp`).
    mean_spp: f64,
}

impl<'a> PreparedInteriorBdpt<'a> {
    /// Prepare for `ctx` (the scene's integrator settings are used).
    pub fn new(ctx: &'a Context<'a>) -> Self {
        let mean_spp = match ctx.pixel_spp {
            Some(m) => m.iter().map(|&n| n.max(1) as f64).sum::<f64>() / m.len().max(1) as f64,
            None => ctx.spp.max(1) as f64,
        };
        PreparedInteriorBdpt { ctx, integrator: BdptIntegrator::from_settings(&ctx.scene.integrator), mean_spp }
    }
}

/// A vertex of a strategy's full path, camera first.
#[derive(Clone, Copy)]
struct PathPoint {
    v: BdptVertex,
}

fn moving_shape(v: &BdptVertex, space: &ParamSpace) -> Option<usize> {
    match v.kind {
        BdptVertexKind::Surface { shape, implicit: true, .. } if space.moves(shape as usize) => Some(shape as usize),
        _ => None,
    }
}

/// The vertices of strategy `e`, from the camera to the light end.
fn strategy_path(rec: &BdptRecord, e: &StrategyEvent) -> SmallVec<[PathPoint; 12]> {
    let (s, t) = (e.s as usize, e.t as usize);
    let mut path: SmallVec<[PathPoint; 12]> = SmallVec::new();
    for i in 0..t {
        let v = if i == 0 && t == 1 { e.sampled.unwrap_or(rec.camera[0]) } else { rec.camera[i] };
        path.push(PathPoint { v });
    }
    for j in (0..s).rev() {
        let v = if j == 0 && s == 1 { e.sampled.unwrap_or(rec.light[0]) } else { rec.light[j] };
        path.push(PathPoint { v });
    }
    path
}

/// Replay one strategy; `None` if nothing on it moves or f vanishes without delta lobes.
fn replay_strategy<'t>(
    tape: &'t Tape,
    scene: &Scene,
    space: &ParamSpace,
    rec: &BdptRecord,
    e: &StrategyEvent,
    scratch: &mut (Stencil, Stencil),
) -> Option<[Var<'t>; 3]> {
    let path = strategy_path(rec, e);
    let materials = path.iter().filter_map(|p| match p.v.kind {
        BdptVertexKind::Surface { bsdf, .. } => Some(bsdf),
        _ => None,
    });
    let source = path.last().and_then(|p| strategy_emitter(&p.v));
    if path.len() < 2 || !(path.iter().any(|p| moving_shape(&p.v, space).is_some()) || touches_appearance(space, materials, source)) {
        return None;
    }
    let camera = path[0].v.p;
    let m = path.len() - 1;
    let mut verts: SmallVec<[AttachedVertex<'t>; 12]> = SmallVec::new();
    for (k, pp) in path.iter().enumerate() {
        let v = &pp.v;
        let a = match (k, moving_shape(v, space)) {
            (0, _) | (_, None) => AttachedVertex::fixed_shaded(v.p, v.n, v.ns),
            (_, Some(shape)) => {
                let s = &scene.shapes[shape];
                let surface = s.implicit().expect("moving implicit");
                let (_, grad, hess) = surface.value_grad_hess(v.p);
                space.partials_at(shape, surface.as_ref(), v.p, grad, hess, &mut scratch.0, &mut scratch.1);
                let mut a = if k == 1 {
                    let d = (v.p - camera).normalize();
                    attach_ray_point(tape, camera, d, (v.p - camera).dot(d), grad, hess, &scratch.1)
                } else {
                    attach_material_point(tape, v.p, grad, hess, &scratch.1)
                };
                if s.flip_normals {
                    a.normal = -a.normal;
                    a.shading = a.normal;
                }
                a
            }
        };
        verts.push(a);
    }
    let one: Rgb<Var<'t>> = Rgb::splat(Var::constant(1.0));
    let mut f = one;
    // BSDFs at the interior vertices 1..m−1.
    for k in 1..m {
        let BdptVertexKind::Surface { bsdf, .. } = path[k].v.kind else { return None };
        let n = verts[k].shading;
        let x = verts[k].position;
        let toward = |j: usize| -> Vector3<Var<'t>> {
            if path[j].v.is_infinite_dir() {
                constant(path[j].v.dir_env)
            } else {
                (verts[j].position - x).normalize()
            }
        };
        let (wi, wo) = (toward(k - 1), toward(k + 1));
        let (wi, wo) = (to_local_frame(n, wi), to_local_frame(n, wo));
        f = f * bsdf_eval(tape, scene, space, bsdf, path[k].v.uv, path[k].v.p, x, wi, wo, path[k].v.mode);
    }
    // Geometry terms between consecutive vertices after the first surface vertex, and
    // area factors of the material-form vertices. Whatever the subpath's transport
    // mode, the measurement is that of a camera path (docs/math.md#shading-normals):
    // the cosine at the camera-side end of a segment is the shading one, at the
    // light-side end the geometric one.
    for k in 1..m {
        let (a, b) = (&verts[k], &verts[k + 1]);
        let g = if path[k + 1].v.is_infinite_dir() {
            a.shading.dot(constant(path[k + 1].v.dir_env)).abs()
        } else {
            let d = b.position - a.position;
            let r2 = d.length_squared();
            let w = d * r2.sqrt().recip();
            let cos_b = if path[k + 1].v.n == DVec3::ZERO { Var::constant(1.0) } else { b.normal.dot(w).abs() };
            a.shading.dot(w).abs() * cos_b / r2
        };
        f = f * g;
    }
    for v in verts.iter().skip(2) {
        f = f * v.jacobian;
    }
    // A spot's falloff (docs/math.md (M32)) toward the first vertex lit by it.
    if let BdptVertexKind::Light { emitter } = path[m].v.kind {
        if let isopath_render::emitter::Emitter::Spot(spot) = &scene.emitters[emitter as usize] {
            f = f * spot.falloff(verts[m - 1].position - constant(spot.position));
        }
    }
    // A differentiated emission enters as L/detach(L) per channel (M55); a channel
    // emitting nothing has C = 0 and no derivative here (the CLI refuses it for bdpt).
    if let Some(b) = source.and_then(|k| space.emission_block(k)) {
        if let Some(l) = emission_of(&scene.emitters[source.expect("has a block") as usize]) {
            let leaf = |c: f64, j: u32| if c != 0.0 { tape.param(1.0, &[(b.first + j, 1.0 / c)]) } else { Var::constant(1.0) };
            f = f * Rgb::new(leaf(l.r, 0), leaf(l.g, 1), leaf(l.b, 2));
        }
    }
    let fv = f.value();
    let c = e.contribution;
    let ratio = |fc: Var<'t>, fd: f64, cc: f64| if fd != 0.0 && fd.is_finite() { fc * (cc / fd) } else { Var::constant(cc) };
    Some([ratio(f.r, fv.r, c.r), ratio(f.g, fv.g, c.g), ratio(f.b, fv.b, c.b)])
}

/// The emitter at the light end of a strategy's path, if its last vertex is one.
fn strategy_emitter(v: &BdptVertex) -> Option<u32> {
    match v.kind {
        BdptVertexKind::Light { emitter } | BdptVertexKind::Environment { emitter } => Some(emitter),
        BdptVertexKind::Surface { emitter, .. } => emitter,
        BdptVertexKind::Camera => None,
    }
}

trait InfiniteDir {
    fn is_infinite_dir(&self) -> bool;
}

impl InfiniteDir for BdptVertex {
    /// An environment vertex or an infinite light sampled as a direction.
    fn is_infinite_dir(&self) -> bool {
        matches!(self.kind, BdptVertexKind::Environment { .. })
            || matches!(self.kind, BdptVertexKind::Light { .. }) && self.dir_env != DVec3::ZERO
    }
}

impl PreparedTerm for PreparedInteriorBdpt<'_> {
    fn blocks(&self) -> usize {
        self.ctx.scene.film.height
    }

    fn run_block(&self, y: usize, tape: &mut Tape, out: &mut SampleOutput<'_, '_>) {
        let scene = self.ctx.scene;
        let film = &scene.film;
        let w = film.width;
        // Light-tracing splats estimate the whole image from all camera samples: weight
        // 1/(mean spp); the camera strategies weight by their own pixel's count.
        let splat_inv = 1.0 / self.mean_spp;
        let mut rec = BdptRecord::default();
        let mut scratch = (Stencil::new(), Stencil::new());
        let mut pixels: SmallVec<[(usize, f64); 32]> = SmallVec::new();
        for x in 0..w {
            let pixel = y * w + x;
            let spp = self.ctx.pixel_spp.map_or(self.ctx.spp, |m| m[pixel]).max(1);
            let inv = 1.0 / spp as f64;
            for s in 0..spp {
                let mut stream = SampleStream::new(self.ctx.seed, pixel as u64, s as u64, 0);
                let cam = generate_camera_sample(scene, x as u32, y as u32, &mut stream);
                self.integrator.trace(scene, &cam, &mut stream, &mut SplatSink::none(film), &mut rec);
                for e in &rec.strategies {
                    tape.clear();
                    let Some(rgb) = replay_strategy(tape, scene, self.ctx.space, &rec, e, &mut scratch) else { continue };
                    pixels.clear();
                    match e.splat {
                        Some(pos) => film.footprint(pos, |j, fw| pixels.push((j, fw * splat_inv))),
                        None => pixels.push((pixel, cam.weight * inv)),
                    }
                    out.add(tape, &pixels, rgb);
                }
            }
        }
    }

    fn summary(&self) -> String {
        format!("bidirectional path replay, {} spp", self.ctx.spp)
    }
}
