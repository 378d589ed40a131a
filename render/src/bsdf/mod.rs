//! BSDFs: Mitsuba 3's `diffuse`, `roughconductor`, `plastic`, `roughplastic` and the
//! `twosided` adapter, with Mitsuba's parameter names and defaults.
//!
//! Conventions (all methods work in the local shading frame, normal = +z):
//! `wi` points from the surface toward the previous vertex (Mitsuba's `si.wi`), `wo`
//! toward the next one. [`Bsdf::eval`] returns f_s(wi, wo) **without** the cosine
//! factor (unlike Mitsuba's `eval`, which includes cos θ_o) so that the same function
//! serves camera and light subpaths. Without `twosided` a BSDF is one-sided, as in
//! Mitsuba: black unless both directions are on the +z side. [`Bsdf::eval`] and
//! [`Bsdf::pdf`] are generic over [`Real`] so the estimators can replay them on the
//! tape; sampling is plain `f64` (a sampled path is held fixed in material form).

mod conductor;
mod diffuse;
pub mod fresnel;
pub mod microfacet;
mod plastic;

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

pub use conductor::RoughConductor;
pub use diffuse::Diffuse;
pub use microfacet::{Microfacet, MicrofacetKind};
pub use plastic::{Plastic, RoughPlastic};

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

/// One scattering model.
#[derive(Clone, Debug, PartialEq)]
pub enum BsdfModel {
    /// `diffuse`.
    Diffuse(Diffuse),
    /// `roughconductor`.
    RoughConductor(RoughConductor),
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

    /// f_s(wi, wo) without the cosine factor, excluding delta lobes.
    #[inline]
    pub fn eval<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> Rgb<T> {
        let (wi, wo) = self.orient(wi, wo);
        if wi.z.value() <= 0.0 || wo.z.value() <= 0.0 {
            return Rgb::zero();
        }
        match &self.model {
            BsdfModel::Diffuse(m) => m.eval(wi, wo),
            BsdfModel::RoughConductor(m) => m.eval(wi, wo),
            BsdfModel::Plastic(m) => m.eval(wi, wo),
            BsdfModel::RoughPlastic(m) => m.eval(wi, wo),
        }
    }

    /// Solid-angle density with which [`Bsdf::sample`] produces `wo` from `wi`
    /// (non-delta part).
    #[inline]
    pub fn pdf<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> T {
        let (wi, wo) = self.orient(wi, wo);
        if wi.z.value() <= 0.0 || wo.z.value() <= 0.0 {
            return T::zero();
        }
        match &self.model {
            BsdfModel::Diffuse(m) => m.pdf(wi, wo),
            BsdfModel::RoughConductor(m) => m.pdf(wi, wo),
            BsdfModel::Plastic(m) => m.pdf(wi, wo),
            BsdfModel::RoughPlastic(m) => m.pdf(wi, wo),
        }
    }

    /// Plain-float shorthand for [`Bsdf::eval`] and [`Bsdf::pdf`] of world-frame-free
    /// local `DVec3` directions.
    #[inline]
    pub fn eval_pdf(&self, wi: DVec3, wo: DVec3) -> (Color, f64) {
        let (a, b) = (to_vec::<f64>(wi), to_vec::<f64>(wo));
        (self.eval(a, b), self.pdf(a, b))
    }

    /// Sample an outgoing direction for `wi` with one 1D and one 2D uniform number.
    #[inline]
    pub fn sample(&self, wi: DVec3, u1: f64, u2: DVec2) -> Option<BsdfSample> {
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
        matches!(self.model, BsdfModel::Plastic(_))
    }

    /// Whether every lobe is a delta (no vertex connection is possible). None of the
    /// supported models is purely specular; kept for the integrators' generality.
    pub fn is_pure_delta(&self) -> bool {
        false
    }
}
