//! `bdpt`: bidirectional path tracing (Veach 1997 ch. 10; the structure of pbrt-v3's
//! `bdpt.cpp`): a camera subpath and a light subpath per sample, every connection
//! strategy (s, t) with s + t − 1 ≤ `max_depth` segments — s = 0 (camera path hits an
//! emitter), s = 1 (next-event estimation), t = 1 (light tracing, splatted onto the
//! film) and all inner connections — weighted by the balance heuristic computed from
//! forward and reverse area densities. Densities of delta lobes are remapped to 1 and
//! such strategies excluded, as in pbrt.
//!
//! Subpaths live in fixed-size stack arrays (no allocation per sample); with an
//! unbounded `max_depth` each subpath is capped at [`MAX_VERTICES`] vertices and
//! Russian roulette starts at `rr_depth`.

use std::f64::consts::PI;

use glam::DVec3;

use super::connect::connect_to_camera;
use super::mis::{balance_weight, MisVertex};
use super::path::NoRecord;
use super::render::{CameraSample, SplatSink};
use super::vertex::{connect_vertices, convert_density, scatter, BdptVertex, BdptVertexKind};
use super::Integrator;
use crate::bsdf::TransportMode;
use crate::emitter::Emitter;
use crate::math::{to_vec, UNIFORM_SPHERE_PDF};
use crate::sampler::SampleStream;
use crate::scene::{IntegratorSettings, Scene};
use crate::spectrum::Color;

/// Most vertices in one subpath (camera or light vertex included).
pub const MAX_VERTICES: usize = 34;

/// One connection strategy's contribution, as reported to a [`BdptRecorder`].
#[derive(Clone, Copy, Debug)]
pub struct StrategyEvent {
    /// Light-subpath vertices used.
    pub s: u32,
    /// Camera-subpath vertices used.
    pub t: u32,
    /// The endpoint sampled for this strategy (s = 1: the light sample; t = 1: the
    /// camera), which replaces vertex 0 of the corresponding subpath.
    pub sampled: Option<BdptVertex>,
    /// Detached balance-heuristic weight.
    pub mis_weight: f64,
    /// Weighted contribution (detached).
    pub contribution: Color,
    /// Film position for light-tracing strategies (t = 1), which are splatted.
    pub splat: Option<[f64; 2]>,
}

/// Hooks through which [`BdptIntegrator::trace`] reports a sample.
pub trait BdptRecorder {
    /// Both subpaths, once generated.
    #[inline(always)]
    fn subpaths(&mut self, _camera: &[BdptVertex], _light: &[BdptVertex]) {}
    /// A strategy with a non-zero contribution.
    #[inline(always)]
    fn strategy(&mut self, _e: StrategyEvent) {}
}

impl BdptRecorder for NoRecord {}

/// A reusable record of one BDPT sample (no allocation once warm).
#[derive(Clone, Debug, Default)]
pub struct BdptRecord {
    /// Camera subpath (vertex 0: the camera).
    pub camera: Vec<BdptVertex>,
    /// Light subpath (vertex 0: the light).
    pub light: Vec<BdptVertex>,
    /// Contributing strategies.
    pub strategies: Vec<StrategyEvent>,
}

impl BdptRecorder for BdptRecord {
    fn subpaths(&mut self, camera: &[BdptVertex], light: &[BdptVertex]) {
        self.camera.clear();
        self.camera.extend_from_slice(camera);
        self.light.clear();
        self.light.extend_from_slice(light);
        self.strategies.clear();
    }
    fn strategy(&mut self, e: StrategyEvent) {
        self.strategies.push(e);
    }
}

/// The `bdpt` integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BdptIntegrator {
    /// Mitsuba-style `max_depth` in segments (−1: unbounded, capped by MAX_VERTICES).
    pub max_depth: i32,
    /// Depth at which Russian roulette starts on each subpath.
    pub rr_depth: i32,
    /// Hide directly visible emitters.
    pub hide_emitters: bool,
}

struct Ctx<'a> {
    scene: &'a Scene,
}

impl Ctx<'_> {
    /// Density (in the measure of `next`) that `v` samples `next`, given `prev`.
    fn pdf(&self, v: &BdptVertex, prev: Option<&BdptVertex>, next: &BdptVertex) -> f64 {
        if let BdptVertexKind::Light { .. } = v.kind {
            return self.pdf_light(v, next);
        }
        match v.kind {
            BdptVertexKind::Camera => convert_density(self.scene.camera.pdf_direction(v.direction_to(next)), v, next),
            BdptVertexKind::Surface { .. } => prev.map_or(0.0, |prev| v.pdf_scatter(self.scene, v.direction_to(prev), next)),
            _ => 0.0,
        }
    }
    /// Density (measure of `next`) with which light vertex `v` emits toward `next`.
    fn pdf_light(&self, v: &BdptVertex, next: &BdptVertex) -> f64 {
        let Some(ei) = v.emitter() else { return 0.0 };
        let em = &self.scene.emitters[ei as usize];
        if v.is_infinite() {
            let r = self.scene.radius;
            let mut pdf = 1.0 / (PI * r * r);
            if next.on_surface() {
                pdf *= next.n.dot(v.dir_env).abs();
            }
            return pdf;
        }
        let w = next.p - v.p;
        let d2 = w.length_squared();
        if d2 == 0.0 {
            return 0.0;
        }
        let w = w / d2.sqrt();
        let pdf_dir = match em {
            Emitter::Point { .. } => UNIFORM_SPHERE_PDF,
            Emitter::Spot(spot) => spot.cone_pdf(w),
            _ => {
                let c = v.n.dot(w);
                if c > 0.0 {
                    c / PI
                } else {
                    0.0
                }
            }
        };
        let mut pdf = pdf_dir / d2;
        if next.on_surface() {
            pdf *= next.n.dot(w).abs();
        }
        pdf
    }
    /// Density of `v` as the origin of a light subpath (selection included; for an
    /// emitter at infinity the density of its direction, 0 for a directional light's
    /// delta direction, as pbrt-v3's `InfiniteLightDensity`).
    fn pdf_light_origin(&self, v: &BdptVertex) -> f64 {
        let Some(ei) = v.emitter() else { return 0.0 };
        let em = &self.scene.emitters[ei as usize];
        let pick = self.scene.emitter_pick_pdf(ei);
        match em {
            Emitter::Area { shape, .. } => pick / self.scene.shapes[*shape as usize].area(),
            Emitter::Point { .. } | Emitter::Spot(_) => pick,
            _ => pick * em.pdf_direct(&self.scene.shapes, v.p, v.p, DVec3::ZERO, v.dir_env),
        }
    }
    /// Radiance emitted by camera-subpath vertex `v` toward `prev`.
    fn le(&self, v: &BdptVertex, prev: &BdptVertex) -> Color {
        match v.kind {
            BdptVertexKind::Environment { emitter } => {
                self.scene.emitters[emitter as usize].eval_environment(to_vec::<f64>(v.dir_env)).value()
            }
            BdptVertexKind::Surface { emitter: Some(e), .. } => match &self.scene.emitters[e as usize] {
                Emitter::Area { radiance, .. } if v.n.dot(prev.p - v.p) > 0.0 => *radiance,
                _ => Color::zero(),
            },
            _ => Color::zero(),
        }
    }
}

impl BdptIntegrator {
    /// From scene settings.
    pub fn from_settings(s: &IntegratorSettings) -> Self {
        BdptIntegrator { max_depth: s.max_depth, rr_depth: s.rr_depth, hide_emitters: s.hide_emitters }
    }

    fn max_vertices(&self) -> usize {
        if self.max_depth < 0 {
            MAX_VERTICES - 1
        } else {
            (self.max_depth as usize).min(MAX_VERTICES - 1)
        }
    }

    /// Extend `path[..n]` by a random walk; returns the new length.
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &self,
        ctx: &Ctx,
        mut o: DVec3,
        mut d: DVec3,
        mut tmax: f64,
        mut beta: Color,
        mut pdf_fwd: f64,
        path: &mut [BdptVertex; MAX_VERTICES],
        mut n: usize,
        limit: usize,
        radiance: bool,
        stream: &mut SampleStream,
    ) -> usize {
        let scene = ctx.scene;
        let mut bounces = 0i32;
        while n < limit {
            let Some(hit) = scene.intersect(o, d, tmax) else {
                if radiance {
                    if let Some(e) = scene.environment {
                        let mut v = BdptVertex::new(BdptVertexKind::Environment { emitter: e }, o + d, DVec3::ZERO, beta, pdf_fwd);
                        v.dir_env = d;
                        path[n] = v;
                        n += 1;
                    }
                }
                break;
            };
            let mut v = BdptVertex::surface(scene, &hit, -d, beta);
            v.pdf_fwd = convert_density(pdf_fwd, &path[n - 1], &v);
            if !radiance {
                v.mode = TransportMode::Importance;
            }
            path[n] = v;
            n += 1;
            if n >= limit {
                break;
            }
            bounces += 1;
            let Some(next) = scatter(scene, &mut path[..n], bounces, self.rr_depth, stream) else { break };
            (d, beta, pdf_fwd) = (next.dir, next.beta, next.pdf_fwd);
            o = scene.offset_origin(hit.p, hit.n, d);
            tmax = f64::INFINITY;
        }
        n
    }

    /// The balance-heuristic weight of strategy (s, t) (pbrt-v3 `MISWeight`) among the
    /// strategies that keep at least `min_t` camera-subpath vertices (1: all of them; 2:
    /// those consistent with a fixed first segment, [`BdptIntegrator::radiance_along`]).
    #[allow(clippy::too_many_arguments)]
    fn mis_weight(
        &self,
        ctx: &Ctx,
        light: &[BdptVertex],
        camera: &[BdptVertex],
        sampled: Option<BdptVertex>,
        s: usize,
        t: usize,
        min_t: usize,
    ) -> f64 {
        if s + t == 2 {
            return 1.0;
        }
        // Only the densities and delta flags of the two subpaths enter the ratios: copy
        // those (not whole vertices), with vertex 0 replaced by the strategy's sampled
        // endpoint (s = 1: the light sample, t = 1: the camera).
        let lv_at = |i: usize| if s == 1 && i == 0 { sampled.unwrap_or(light[0]) } else { light[i] };
        let cv_at = |i: usize| if t == 1 && i == 0 { sampled.unwrap_or(camera[0]) } else { camera[i] };
        let mut l_mis = [MisVertex::default(); MAX_VERTICES];
        let mut c_mis = [MisVertex::default(); MAX_VERTICES];
        for i in 0..s {
            l_mis[i] = MisVertex::from(&lv_at(i));
        }
        for i in 0..t {
            c_mis[i] = MisVertex::from(&cv_at(i));
        }
        // Reverse densities of the connection vertices and their predecessors.
        if t > 0 {
            let pt = cv_at(t - 1);
            c_mis[t - 1].rev = if s > 0 {
                let qs_minus = if s > 1 { Some(lv_at(s - 2)) } else { None };
                ctx.pdf(&lv_at(s - 1), qs_minus.as_ref(), &pt)
            } else {
                ctx.pdf_light_origin(&pt)
            };
            if t > 1 {
                let pm = cv_at(t - 2);
                c_mis[t - 2].rev = if s > 0 { ctx.pdf(&pt, Some(&lv_at(s - 1)), &pm) } else { ctx.pdf_light(&pt, &pm) };
            }
        }
        if s > 0 {
            let qs = lv_at(s - 1);
            let pt_minus = if t > 1 { Some(cv_at(t - 2)) } else { None };
            l_mis[s - 1].rev = ctx.pdf(&cv_at(t - 1), pt_minus.as_ref(), &qs);
            if s > 1 {
                let qm = lv_at(s - 2);
                l_mis[s - 2].rev = ctx.pdf(&qs, Some(&cv_at(t - 1)), &qm);
            }
        }
        let origin_delta = s > 0 && lv_at(0).emitter().is_some_and(|e| ctx.scene.emitters[e as usize].is_delta());
        balance_weight(&l_mis[..s], &c_mis[..t], min_t, origin_delta)
    }
}

impl Integrator for BdptIntegrator {
    fn needs_splats(&self) -> bool {
        true
    }

    fn sample(&self, scene: &Scene, cam: &CameraSample, stream: &mut SampleStream, splats: &mut SplatSink) -> Color {
        self.trace(scene, cam, stream, splats, &mut NoRecord)
    }
}

impl BdptIntegrator {
    /// One BDPT sample: returns the camera-side estimate (t ≥ 2 strategies) and splats
    /// the light-tracing ones (t = 1); reports subpaths and strategies to `rec`
    /// ([`NoRecord`] for the plain forward render, [`BdptRecord`] to replay).
    pub fn trace<R: BdptRecorder>(
        &self,
        scene: &Scene,
        cam: &CameraSample,
        stream: &mut SampleStream,
        splats: &mut SplatSink,
        rec: &mut R,
    ) -> Color {
        self.trace_strategies(scene, cam, stream, splats, rec, 1)
    }

    /// The radiance arriving at `ray.origin` along the fixed ray `ray` (a boundary
    /// term's L on either side of an edge, docs/math.md (M21) and (M25); no film, no
    /// pixel filter). The ray is the camera subpath's first segment, given rather than
    /// sampled, so only strategies that keep it on the camera side are estimators of
    /// this radiance: t ≥ 2 (light subpaths connected to the camera subpath's vertices
    /// from the first hit on, s = 0 emission and s = 1 next-event included), and the
    /// balance heuristic runs over exactly those — the light-tracing strategy t = 1,
    /// which would have to sample the first hit from the light side, is neither
    /// evaluated nor counted in the weights, so the weights of every path still sum to
    /// one and the estimate is unbiased. `ray.origin` acts as the camera vertex (any
    /// point: the camera, or a point on a surface), `max_depth` counts from the ray's
    /// first segment. Strategies are reported to `rec` as by [`BdptIntegrator::trace`].
    pub fn radiance_along<R: BdptRecorder>(&self, scene: &Scene, ray: &CameraSample, stream: &mut SampleStream, rec: &mut R) -> Color {
        self.trace_strategies(scene, ray, stream, &mut SplatSink::none(&scene.film), rec, 2)
    }

    /// [`BdptIntegrator::trace`] over the strategies with at least `min_t` camera
    /// vertices.
    fn trace_strategies<R: BdptRecorder>(
        &self,
        scene: &Scene,
        cam: &CameraSample,
        stream: &mut SampleStream,
        splats: &mut SplatSink,
        rec: &mut R,
        min_t: usize,
    ) -> Color {
        let ctx = Ctx { scene };
        let limit = self.max_vertices();
        let max_segments = if self.max_depth < 0 { usize::MAX } else { self.max_depth as usize };
        if limit == 0 {
            return Color::zero();
        }
        // Camera subpath.
        let blank = BdptVertex::new(BdptVertexKind::Camera, cam.origin, DVec3::ZERO, Color::splat(1.0), 1.0);
        let mut cpath = [blank; MAX_VERTICES];
        let pdf_cam = scene.camera.pdf_direction(cam.dir);
        let nc = self.walk(
            &ctx,
            cam.origin + cam.dir * cam.tmin,
            cam.dir,
            cam.tmax - cam.tmin,
            Color::splat(1.0),
            pdf_cam,
            &mut cpath,
            1,
            limit + 1,
            true,
            stream,
        );
        // Light subpath.
        let mut lpath = [blank; MAX_VERTICES];
        let mut nl = 0;
        if let Some(k) = scene.selection.pick(stream.next_1d()) {
            let pick = scene.emitter_pick_pdf(k);
            let (up, ud) = (stream.next_2d(), stream.next_2d());
            let em = &scene.emitters[k as usize];
            if let Some(es) = em.sample_emission(&scene.shapes, scene.center, scene.radius, up, ud) {
                if es.pdf_pos > 0.0 && es.pdf_dir > 0.0 && !es.le.is_black() {
                    let mut v0 = BdptVertex::new(
                        BdptVertexKind::Light { emitter: k },
                        es.p,
                        if es.infinite || es.delta_pos { DVec3::ZERO } else { es.n },
                        es.le,
                        pick * es.pdf_pos,
                    );
                    let cos = if es.infinite || es.delta_pos { 1.0 } else { es.n.dot(es.dir).abs() };
                    if es.infinite {
                        v0.dir_env = -es.dir;
                        v0.pdf_fwd = ctx.pdf_light_origin(&v0);
                    }
                    lpath[0] = v0;
                    let beta = es.le.scale(cos / (pick * es.pdf_pos * es.pdf_dir));
                    let o = if v0.on_surface() { ctx.scene.offset_origin(es.p, es.n, es.dir) } else { es.p };
                    nl = self.walk(&ctx, o, es.dir, f64::INFINITY, beta, es.pdf_dir, &mut lpath, 1, limit, false, stream);
                    if es.infinite && nl > 1 {
                        let mut p = es.pdf_pos;
                        if lpath[1].on_surface() {
                            p *= lpath[1].n.dot(es.dir).abs();
                        }
                        lpath[1].pdf_fwd = p;
                    }
                }
            }
        }
        rec.subpaths(&cpath[..nc], &lpath[..nl]);
        let mut result = Color::zero();
        for t in min_t.max(1)..=nc {
            for s in 0..=nl {
                if (s == 1 && t == 1) || s + t < 2 || s + t - 1 > max_segments {
                    continue;
                }
                if s == 0 && t == 2 && self.hide_emitters {
                    continue;
                }
                let pt = cpath[t - 1];
                let mut sampled: Option<BdptVertex> = None;
                let mut splat_pos: Option<[f64; 2]> = None;
                let l = if s == 0 {
                    if t < 2 {
                        continue;
                    }
                    let le = ctx.le(&pt, &cpath[t - 2]);
                    if le.is_black() {
                        continue;
                    }
                    pt.beta * le
                } else if t == 1 {
                    let qs = lpath[s - 1];
                    let BdptVertexKind::Surface { bsdf, .. } = qs.kind else { continue };
                    let Some(cc) = connect_to_camera(scene, qs.p, qs.n, qs.ns, bsdf, qs.uv, qs.wi) else { continue };
                    sampled = Some(BdptVertex::new(BdptVertexKind::Camera, cam.origin, DVec3::ZERO, Color::splat(1.0), 0.0));
                    splat_pos = Some(cc.film);
                    qs.beta * cc.weight
                } else if s == 1 {
                    if !matches!(pt.kind, BdptVertexKind::Surface { .. }) {
                        continue;
                    }
                    let Some((k, ds)) = scene.sample_emitter_direct(pt.p, stream) else { continue };
                    let mut lv = BdptVertex::new(
                        BdptVertexKind::Light { emitter: k },
                        if ds.dist.is_finite() { ds.p } else { pt.p + ds.wi },
                        ds.n,
                        ds.value.scale(1.0 / (ds.pdf * scene.emitter_pick_pdf(k))),
                        0.0,
                    );
                    if !ds.dist.is_finite() {
                        lv.dir_env = ds.wi;
                    }
                    lv.pdf_fwd = ctx.pdf_light_origin(&lv);
                    let f = pt.f(scene, &lv);
                    if f.is_black() {
                        continue;
                    }
                    let vis = scene.light_visible(pt.p, pt.n, &ds);
                    if !vis {
                        continue;
                    }
                    sampled = Some(lv);
                    pt.beta * f * lv.beta.scale(pt.ns.dot(ds.wi).abs())
                } else {
                    let Some(c) = connect_vertices(scene, &lpath[s - 1], &pt) else { continue };
                    c
                };
                if l.is_black() {
                    continue;
                }
                let w = self.mis_weight(&ctx, &lpath[..nl.max(1)], &cpath[..nc], sampled, s, t, min_t);
                let c = l.scale(w);
                rec.strategy(StrategyEvent { s: s as u32, t: t as u32, sampled, mis_weight: w, contribution: c, splat: splat_pos });
                match splat_pos {
                    Some(fp) => splats.splat(fp, c),
                    None => result += c,
                }
            }
        }
        result
    }
}
