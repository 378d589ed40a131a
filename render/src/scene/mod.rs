//! The scene: camera, film, sampler and integrator settings, shapes, BSDFs and
//! emitters; ray queries against all shapes. Built by [`SceneBuilder`] or loaded from
//! Mitsuba 3 XML ([`crate::xml`]).

mod accel;
mod builder;
mod selection;

use glam::{DVec2, DVec3};

pub use accel::ShapeAccel;
pub use builder::{look_at, SceneBuilder};
pub use selection::EmitterSelection;

use std::borrow::Cow;

use crate::bsdf::{Bsdf, Material};
use crate::camera::PerspectiveCamera;
use crate::emitter::{DirectSample, Emitter};
use crate::film::Film;
use crate::sampler::SampleStream;
use crate::shape::{Hit, Shape, ShapeId};

/// Which integrator renders the scene (Mitsuba's `integrator` plugin names).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    /// `path`: unidirectional path tracing with NEE, MIS and Russian roulette.
    Path,
    /// `direct`: direct illumination only (emitter and BSDF sampling, MIS).
    Direct,
    /// `bdpt`: bidirectional path tracing, all strategies, MIS.
    Bdpt,
}

impl IntegratorKind {
    /// The kind of Mitsuba plugin name `name` (`path`, `direct`, `bdpt`), as the scene
    /// files and the `--integrator` option of the example binaries spell it.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "path" => Some(IntegratorKind::Path),
            "direct" => Some(IntegratorKind::Direct),
            "bdpt" => Some(IntegratorKind::Bdpt),
            _ => None,
        }
    }

    /// The Mitsuba plugin name of this kind.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Path => "path",
            IntegratorKind::Direct => "direct",
            IntegratorKind::Bdpt => "bdpt",
        }
    }
}

/// Integrator parameters (Mitsuba names and defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorSettings {
    /// Which integrator.
    pub kind: IntegratorKind,
    /// Longest path in segments, −1 for unbounded (Mitsuba `max_depth`, default −1):
    /// 1 renders only directly visible emitters, 2 adds direct illumination.
    pub max_depth: i32,
    /// Depth at which Russian roulette starts (Mitsuba `rr_depth`, default 5).
    pub rr_depth: i32,
    /// Hide directly visible emitters (Mitsuba `hide_emitters`, default false).
    pub hide_emitters: bool,
    /// `direct` only: emitter samples per shading point (`emitter_samples`, 1).
    pub emitter_samples: u32,
    /// `direct` only: BSDF samples per shading point (`bsdf_samples`, 1).
    pub bsdf_samples: u32,
}

impl IntegratorSettings {
    /// The longest path, in segments (−1 unbounded), of the image these settings render,
    /// whatever the integrator: `direct` renders emission plus direct light, the paths of
    /// at most 2 segments. What a path-space estimator must bound its paths by.
    pub fn path_max_depth(&self) -> i32 {
        if self.kind == IntegratorKind::Direct {
            2
        } else {
            self.max_depth
        }
    }
}

impl Default for IntegratorSettings {
    fn default() -> Self {
        IntegratorSettings {
            kind: IntegratorKind::Path,
            max_depth: -1,
            rr_depth: 5,
            hide_emitters: false,
            emitter_samples: 1,
            bsdf_samples: 1,
        }
    }
}

/// Sampler parameters (`independent`: `sample_count` 4, `seed` 0 in Mitsuba).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SamplerSettings {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of every random stream.
    pub seed: u64,
}

impl Default for SamplerSettings {
    fn default() -> Self {
        SamplerSettings { spp: 4, seed: 0 }
    }
}

/// A complete scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The sensor.
    pub camera: PerspectiveCamera,
    /// The film.
    pub film: Film,
    /// Sampler settings.
    pub sampler: SamplerSettings,
    /// Integrator settings.
    pub integrator: IntegratorSettings,
    /// Shapes (index = [`ShapeId`]).
    pub shapes: Vec<Shape>,
    /// Materials: BSDFs with their textures (indexed by [`Shape::bsdf`]; look one up
    /// at a hit with [`Scene::bsdf`]).
    pub materials: Vec<Material>,
    /// Emitters (indexed by [`Shape::emitter`]).
    pub emitters: Vec<Emitter>,
    /// The `id` of each emitter in the scene file, or "" (area emitters are named by
    /// their shape's id): how parameters name an emitter.
    pub emitter_names: Vec<String>,
    /// The infinite emitter, if any (at most one).
    pub environment: Option<u32>,
    /// How NEE and light subpaths pick an emitter (by power, docs/math.md (M33)).
    pub selection: EmitterSelection,
    /// Centre of a sphere bounding all finite geometry.
    pub center: DVec3,
    /// Radius of that sphere.
    pub radius: f64,
    /// The hierarchy over [`Scene::shapes`] that [`Scene::intersect`] and
    /// [`Scene::occluded`] descend: after replacing a shape's geometry call
    /// [`Scene::rebuild_accel`] (shapes pushed later are found without it, one by one).
    pub accel: ShapeAccel,
}

/// Relative offset of spawned rays from a surface (in units of the scene's size, see
/// [`Scene::ray_epsilon`]).
pub const RAY_EPSILON: f64 = 1e-5;

impl Scene {
    /// How far a ray spawned at `p` starts off its surface: RAY_EPSILON·(r + |p|∞), with r
    /// the radius of the sphere bounding the scene's geometry. Proportional to the scene's
    /// size, so that a scene scaled by any factor renders the same image (an absolute
    /// floor of 1e-5 world units offset a scene of size 1e-3 by 1% of its size and made it
    /// visibly darker, tests/tests/stress_scale.rs); the |p|∞ part keeps the offset above
    /// the rounding of coordinates far from the origin.
    #[inline]
    pub fn ray_epsilon(&self, p: DVec3) -> f64 {
        RAY_EPSILON * (self.radius + p.abs().max_element())
    }

    /// `p` moved off its surface (unit normal `n`) by [`Scene::ray_epsilon`], toward the
    /// side `d` points to.
    #[inline]
    pub fn offset_origin(&self, p: DVec3, n: DVec3, d: DVec3) -> DVec3 {
        let eps = self.ray_epsilon(p);
        if n.dot(d) >= 0.0 {
            p + n * eps
        } else {
            p - n * eps
        }
    }

    /// Render (and differentiate: the estimators follow `self.integrator.kind`) with
    /// `kind` in place of the integrator the scene asked for, keeping its depth,
    /// roulette and `hide_emitters` settings — the choice between `path` and `bdpt`,
    /// which estimate the same integral. Replacing `direct` by a global integrator
    /// sets `max_depth` to 2 (emission plus direct illumination, what `direct`
    /// computes) so the image stays the same one.
    pub fn set_integrator(&mut self, kind: IntegratorKind) {
        let s = &mut self.integrator;
        if kind != IntegratorKind::Direct {
            s.max_depth = s.path_max_depth();
        }
        s.kind = kind;
    }

    /// Rebuild [`Scene::accel`] over the current shapes (after a shape's geometry, and
    /// so its bounding box, changed).
    pub fn rebuild_accel(&mut self) {
        self.accel = ShapeAccel::build(&self.shapes);
    }

    /// Nearest intersection along o + t d, t ∈ (0, tmax], d unit. A ray with a
    /// non-finite origin or direction hits nothing (a NaN passes every slab test, so
    /// it would otherwise visit the whole hierarchy).
    #[inline]
    pub fn intersect(&self, o: DVec3, d: DVec3, tmax: f64) -> Option<Hit> {
        if !(o.is_finite() && d.is_finite()) {
            return None;
        }
        self.accel.nearest(&self.shapes, o, d, tmax).map(|(h, i)| {
            let s = &self.shapes[i];
            let sign = if s.flip_normals { -1.0 } else { 1.0 };
            let p = o + d * h.t;
            let n = sign * h.n;
            Hit { t: h.t, p, n, ns: h.shading.map_or(n, |ns| sign * ns), shape: i as ShapeId, uv: h.uv.unwrap_or_else(|| s.uv(p)) }
        })
    }

    /// Whether anything blocks o + t d for t ∈ (0, tmax); a ray with a non-finite origin
    /// or direction counts as blocked (it carries no light).
    #[inline]
    pub fn occluded(&self, o: DVec3, d: DVec3, tmax: f64) -> bool {
        if !(o.is_finite() && d.is_finite()) {
            return true;
        }
        self.accel.any(&self.shapes, o, d, tmax)
    }

    /// Mutual visibility of two surface points (normals `na`, `nb`; zero normal for a
    /// point light or the camera).
    #[inline]
    pub fn visible(&self, a: DVec3, na: DVec3, b: DVec3, nb: DVec3) -> bool {
        let d = b - a;
        let dist = d.length();
        if dist <= 0.0 {
            return false;
        }
        let dir = d / dist;
        let oa = if na == DVec3::ZERO { a } else { self.offset_origin(a, na, dir) };
        let ob = if nb == DVec3::ZERO { b } else { self.offset_origin(b, nb, -dir) };
        let d2 = ob - oa;
        let l2 = d2.length();
        if l2 <= 0.0 {
            return true;
        }
        !self.occluded(oa, d2 / l2, l2 * (1.0 - 1e-7))
    }

    /// Whether a ray from surface point `p` (normal `n`) in direction `d` escapes.
    #[inline]
    pub fn escapes(&self, p: DVec3, n: DVec3, d: DVec3) -> bool {
        let o = if n == DVec3::ZERO { p } else { self.offset_origin(p, n, d) };
        !self.occluded(o, d, f64::INFINITY)
    }

    /// Probability of choosing emitter `k` for NEE or a light subpath (proportional to
    /// its power, [`Scene::selection`]).
    #[inline]
    pub fn emitter_pick_pdf(&self, k: u32) -> f64 {
        self.selection.pdf(k)
    }

    /// Pick an emitter by [`Scene::selection`] (one number) and draw a NEE sample of it
    /// toward `p` (two numbers): (emitter index, sample), the sample's density not yet
    /// multiplied by the selection probability [`Scene::emitter_pick_pdf`].
    #[inline]
    pub fn sample_emitter_direct(&self, p: DVec3, stream: &mut SampleStream) -> Option<(u32, DirectSample)> {
        let k = self.selection.pick(stream.next_1d())?;
        let u = stream.next_2d();
        self.emitters[k as usize].sample_direct(&self.shapes, p, u).map(|ds| (k, ds))
    }

    /// Pick emitters uniformly instead of by power (Mitsuba 3's choice), e.g. to compare
    /// noise or images with it.
    pub fn select_emitters_uniformly(&mut self) {
        self.selection = EmitterSelection::uniform(self.emitters.len());
    }

    /// Whether the light sample `ds` is unoccluded from surface point `p` (normal `n`).
    #[inline]
    pub fn light_visible(&self, p: DVec3, n: DVec3, ds: &DirectSample) -> bool {
        if ds.dist.is_finite() {
            self.visible(p, n, ds.p, ds.n)
        } else {
            self.escapes(p, n, ds.wi)
        }
    }

    /// The BSDF of material `index` at a hit with surface coordinates `uv` and world
    /// position `p` (a borrow unless the material is textured; docs/math.md eq. M42).
    #[inline]
    pub fn bsdf(&self, index: u32, uv: DVec2, p: DVec3) -> Cow<'_, Bsdf> {
        self.materials[index as usize].resolve(uv, p)
    }

    /// The emitter on shape `shape`, if it is an area light.
    #[inline]
    pub fn shape_emitter(&self, shape: ShapeId) -> Option<(u32, &Emitter)> {
        self.shapes[shape as usize].emitter.map(|e| (e, &self.emitters[e as usize]))
    }
}
