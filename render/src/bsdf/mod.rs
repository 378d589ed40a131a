//! BSDFs: Mitsuba 3's `diffuse`, `conductor`, `roughconductor`, `dielectric`,
//! `roughdielectric`, `plastic`, `roughplastic` and the `twosided` adapter, with
//! Mitsuba's parameter names and defaults; textured parameters live in a
//! [`Material`], resolved at each hit into a constant [`Bsdf`].
//!
//! Conventions (all methods work in the local shading frame, normal = +z):
//! `wi` points from the surface toward the previous vertex (Mitsuba's `si.wi`), `wo`
//! toward the next one. [`Bsdf::eval`] returns f_s(wi, wo) **without** the cosine
//! factor (unlike Mitsuba's `eval`, which includes cos θ_o) so that the same function
//! serves camera and light subpaths. Without `twosided` a BSDF is one-sided, as in
//! Mitsuba: black unless both directions are on the +z side. The dielectrics are
//! transmissive: both sides are valid for either direction, and their transmission is
//! not symmetric, so [`Bsdf::eval_mode`] and [`Bsdf::sample_mode`] take the
//! [`TransportMode`] ([`Bsdf::eval`] and [`Bsdf::sample`] are radiance transport). [`Bsdf::eval`] and
//! [`Bsdf::pdf`] are generic over [`Real`] so the estimators can replay them on the
//! tape; sampling is plain `f64` (a sampled path is held fixed in material form).

mod conductor;
pub mod conductor_materials;
mod dielectric;
mod diffuse;
pub mod fresnel;
mod material;
pub mod microfacet;
mod params;
mod plastic;
mod smooth_conductor;

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

pub use conductor::RoughConductor;
pub use dielectric::{RoughDielectric, SmoothDielectric};
pub use diffuse::Diffuse;
pub use material::{BsdfTextures, Material};
pub use microfacet::{Microfacet, MicrofacetKind};
pub use params::{BsdfParam, BsdfParams};
pub use plastic::{Plastic, RoughPlastic};
pub use smooth_conductor::SmoothConductor;

use crate::math::to_vec;
use crate::spectrum::{Color, Rgb};

/// A sampled direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// Sampled local direction.
    pub wo: DVec3,
    /// f_s · |cos θ_o| / pdf (for a delta lobe: the lobe's value / its probability).
    pub weight: Color,
    /// Solid-angle density of `wo` (for a delta lobe: the discrete lobe probability).
    pub pdf: f64,
    /// Whether `wo` came from a delta (specular) lobe that [`Bsdf::eval`] excludes.
    pub delta: bool,
}

/// Which quantity a path carries: radiance (camera paths, the default) or importance
/// (light paths of `bdpt`). Only refraction tells them apart (docs/math.md eq. M40).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TransportMode {
    /// Radiance, carried from the lights toward the camera (`wi` toward the camera).
    #[default]
    Radiance,
    /// Importance, carried from the camera toward the lights (`wi` toward the light).
    Importance,
}

/// One scattering model.
#[derive(Clone, Debug, PartialEq)]
pub enum BsdfModel {
    /// `diffuse`.
    Diffuse(Diffuse),
    /// `roughconductor`.
    RoughConductor(RoughConductor),
    /// `conductor` (smooth: one delta lobe).
    Conductor(SmoothConductor),
    /// `dielectric` (smooth: delta reflection and refraction).
    Dielectric(SmoothDielectric),
    /// `roughdielectric`.
    RoughDielectric(RoughDielectric),
    /// `plastic` (smooth coating: a delta lobe plus a diffuse base).
    Plastic(Plastic),
    /// `roughplastic`.
    RoughPlastic(RoughPlastic),
}

/// A BSDF: a model, optionally made two-sided (Mitsuba `twosided`: the back side
/// mirrors the front by flipping both directions' z).
#[derive(Clone, Debug, PartialEq)]
pub struct Bsdf {
    /// The scattering model.
    pub model: BsdfModel,
    /// Whether the `twosided` adapter wraps it.
    pub two_sided: bool,
}

impl Bsdf {
    /// A one-sided BSDF.
    pub fn new(model: BsdfModel) -> Self {
        Bsdf { model, two_sided: false }
    }
    /// A two-sided BSDF.
    pub fn two_sided(model: BsdfModel) -> Self {
        Bsdf { model, two_sided: true }
    }
    /// A one-sided diffuse BSDF of the given reflectance (Mitsuba's default BSDF is
    /// diffuse with reflectance 0.5).
    pub fn diffuse(reflectance: Color) -> Self {
        Bsdf::new(BsdfModel::Diffuse(Diffuse { reflectance }))
    }

    #[inline]
    fn orient<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> (Vector3<T>, Vector3<T>) {
        if self.two_sided && wi.z.value() < 0.0 {
            (Vector3::new(wi.x, wi.y, -wi.z), Vector3::new(wo.x, wo.y, -wo.z))
        } else {
            (wi, wo)
        }
    }

    /// f_s(wi, wo) without the cosine factor, excluding delta lobes, for radiance
    /// transport.
    #[inline]
    pub fn eval<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> Rgb<T> {
        self.eval_mode(wi, wo, TransportMode::Radiance)
    }

    /// [`Bsdf::eval`] in transport mode `mode`.
    #[inline]
    pub fn eval_mode<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>, mode: TransportMode) -> Rgb<T> {
        self.eval_params(&self.params(), wi, wo, mode)
    }

    /// Solid-angle density with which [`Bsdf::sample`] produces `wo` from `wi`
    /// (non-delta part).
    #[inline]
    pub fn pdf<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> T {
        if let BsdfModel::RoughDielectric(m) = &self.model {
            return m.pdf(wi, wo);
        }
        let (wi, wo) = self.orient(wi, wo);
        if wi.z.value() <= 0.0 || wo.z.value() <= 0.0 {
            return T::zero();
        }
        match &self.model {
            BsdfModel::Diffuse(m) => m.pdf(wi, wo),
            BsdfModel::RoughConductor(m) => m.pdf(wi, wo),
            BsdfModel::Plastic(m) => m.pdf(wi, wo),
            BsdfModel::RoughPlastic(m) => m.pdf(wi, wo),
            BsdfModel::Conductor(_) | BsdfModel::Dielectric(_) | BsdfModel::RoughDielectric(_) => T::zero(),
        }
    }

    /// Plain-float shorthand for [`Bsdf::eval`] and [`Bsdf::pdf`] of world-frame-free
    /// local `DVec3` directions.
    #[inline]
    pub fn eval_pdf(&self, wi: DVec3, wo: DVec3) -> (Color, f64) {
        let (a, b) = (to_vec::<f64>(wi), to_vec::<f64>(wo));
        (self.eval(a, b), self.pdf(a, b))
    }

    /// Sample an outgoing direction for `wi` with one 1D and one 2D uniform number
    /// (radiance transport).
    #[inline]
    pub fn sample(&self, wi: DVec3, u1: f64, u2: DVec2) -> Option<BsdfSample> {
        self.sample_mode(wi, u1, u2, TransportMode::Radiance)
    }

    /// [`Bsdf::sample`] in transport mode `mode`.
    #[inline]
    pub fn sample_mode(&self, wi: DVec3, u1: f64, u2: DVec2, mode: TransportMode) -> Option<BsdfSample> {
        if self.is_transmissive() {
            if wi.z == 0.0 {
                return None;
            }
            let s = match &self.model {
                BsdfModel::Dielectric(m) => m.sample(wi, u1, mode),
                BsdfModel::RoughDielectric(m) => m.sample(wi, u1, u2, mode),
                _ => None,
            }?;
            let ok = s.pdf > 0.0 && s.weight.is_finite() && s.wo.z != 0.0 && s.wo.is_finite();
            return ok.then_some(s);
        }
        let flip = self.two_sided && wi.z < 0.0;
        let wi_l = if flip { DVec3::new(wi.x, wi.y, -wi.z) } else { wi };
        if wi_l.z <= 0.0 {
            return None;
        }
        let mut s = match &self.model {
            BsdfModel::Diffuse(m) => m.sample(wi_l, u2),
            BsdfModel::RoughConductor(m) => m.sample(wi_l, u2),
            BsdfModel::Plastic(m) => m.sample(wi_l, u1, u2),
            BsdfModel::RoughPlastic(m) => m.sample(wi_l, u1, u2),
            BsdfModel::Conductor(m) => m.sample(wi_l),
            BsdfModel::Dielectric(_) | BsdfModel::RoughDielectric(_) => None,
        }?;
        if s.pdf <= 0.0 || !s.weight.is_finite() || s.wo.z <= 0.0 {
            return None;
        }
        if flip {
            s.wo.z = -s.wo.z;
        }
        Some(s)
    }

    /// Whether any lobe is a delta (then NEE cannot reach that lobe).
    pub fn has_delta(&self) -> bool {
        matches!(self.model, BsdfModel::Plastic(_) | BsdfModel::Conductor(_) | BsdfModel::Dielectric(_))
    }

    /// Whether every lobe is a delta (no vertex connection is possible: NEE and
    /// bidirectional connections skip the vertex).
    pub fn is_pure_delta(&self) -> bool {
        matches!(self.model, BsdfModel::Conductor(_) | BsdfModel::Dielectric(_))
    }

    /// Whether light passes through the surface (directions on both sides are valid).
    pub fn is_transmissive(&self) -> bool {
        matches!(self.model, BsdfModel::Dielectric(_) | BsdfModel::RoughDielectric(_))
    }

    /// Mitsuba's plugin name of the model (for messages).
    pub fn plugin_name(&self) -> &'static str {
        match self.model {
            BsdfModel::Diffuse(_) => "diffuse",
            BsdfModel::RoughConductor(_) => "roughconductor",
            BsdfModel::Conductor(_) => "conductor",
            BsdfModel::Dielectric(_) => "dielectric",
            BsdfModel::RoughDielectric(_) => "roughdielectric",
            BsdfModel::Plastic(_) => "plastic",
            BsdfModel::RoughPlastic(_) => "roughplastic",
        }
    }
}
