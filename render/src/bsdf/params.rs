//! The appearance parameters of a BSDF that can be differentiated, evaluated with
//! values of any [`Real`] (docs/math.md "Appearance parameters").
//!
//! The estimators replay a sampled path on the tape with the directions *and* these
//! parameters as variables: [`Bsdf::params`] gives the BSDF's own values, the caller
//! replaces the differentiated ones, and [`Bsdf::eval_params`] evaluates f_s with them.
//! Sampling and densities keep the BSDF's plain values: a sampling density is a choice
//! of the estimator, detached in the interior term.

use isopath_autodiff::{Real, Vector3};

use super::{Bsdf, BsdfModel, Diffuse, TransportMode};
use crate::spectrum::{Color, Rgb};

/// Which appearance parameter of a BSDF (Mitsuba's property names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BsdfParam {
    /// `reflectance` of `diffuse`, `diffuse_reflectance` of `plastic` and `roughplastic`.
    Reflectance,
    /// `specular_reflectance` of `roughconductor` and `roughplastic` (the lobes
    /// [`Bsdf::eval`] includes; a delta lobe's scale is not followed by the replay).
    SpecularReflectance,
    /// `alpha` of `roughconductor` (`roughplastic` tabulates its coating for one α).
    Alpha,
}

impl BsdfParam {
    /// Number of values: 3 for a colour, 1 for the roughness.
    pub fn len(self) -> usize {
        match self {
            BsdfParam::Alpha => 1,
            _ => 3,
        }
    }

    /// Mitsuba's property name (for messages).
    pub fn property(self) -> &'static str {
        match self {
            BsdfParam::Reflectance => "reflectance",
            BsdfParam::SpecularReflectance => "specular_reflectance",
            BsdfParam::Alpha => "alpha",
        }
    }
}

/// The differentiable parameters of a BSDF as values of `T`. A field the model does
/// not have is zero and ignored.
#[derive(Clone, Copy, Debug)]
pub struct BsdfParams<T> {
    /// [`BsdfParam::Reflectance`].
    pub reflectance: Rgb<T>,
    /// [`BsdfParam::SpecularReflectance`].
    pub specular_reflectance: Rgb<T>,
    /// [`BsdfParam::Alpha`].
    pub alpha: T,
}

impl Bsdf {
    /// Whether the model has `param` in a form the replay can differentiate; else why not.
    pub fn supports_param(&self, param: BsdfParam) -> Result<(), String> {
        let ok = match param {
            BsdfParam::Reflectance => matches!(self.model, BsdfModel::Diffuse(_) | BsdfModel::Plastic(_) | BsdfModel::RoughPlastic(_)),
            BsdfParam::SpecularReflectance => matches!(self.model, BsdfModel::RoughConductor(_) | BsdfModel::RoughPlastic(_)),
            BsdfParam::Alpha => matches!(self.model, BsdfModel::RoughConductor(_)),
        };
        if ok {
            return Ok(());
        }
        let why = match (param, &self.model) {
            (BsdfParam::Alpha, BsdfModel::RoughPlastic(_)) => "its coating's transmittance is tabulated for one roughness",
            (BsdfParam::Alpha, BsdfModel::RoughDielectric(_)) | (_, BsdfModel::Dielectric(_)) => {
                "refraction is not replayed with parameters"
            }
            (BsdfParam::SpecularReflectance, BsdfModel::Plastic(_) | BsdfModel::Conductor(_)) => "the lobe it scales is a delta lobe",
            _ => "the model has no such parameter",
        };
        Err(format!("{}: '{}' cannot be differentiated ({why})", self.plugin_name(), param.property()))
    }

    /// The model's own parameter values, as constants of `T`.
    pub fn params<T: Real>(&self) -> BsdfParams<T> {
        let c = Rgb::constant;
        let zero = Color::splat(0.0);
        let (reflectance, specular, alpha) = match &self.model {
            BsdfModel::Diffuse(m) => (m.reflectance, zero, 0.0),
            BsdfModel::Plastic(m) => (m.diffuse_reflectance, m.specular_reflectance, 0.0),
            BsdfModel::RoughPlastic(m) => (m.diffuse_reflectance, m.specular_reflectance, m.distribution.alpha),
            BsdfModel::RoughConductor(m) => (zero, m.specular_reflectance, m.distribution.alpha),
            BsdfModel::Conductor(_) | BsdfModel::Dielectric(_) | BsdfModel::RoughDielectric(_) => (zero, zero, 0.0),
        };
        BsdfParams { reflectance: c(reflectance), specular_reflectance: c(specular), alpha: T::from_f64(alpha) }
    }

    /// [`Bsdf::eval_mode`] with the differentiable parameters taken from `p` (models
    /// without parameters evaluate as usual).
    #[inline]
    pub fn eval_params<T: Real>(&self, p: &BsdfParams<T>, wi: Vector3<T>, wo: Vector3<T>, mode: TransportMode) -> Rgb<T> {
        if let BsdfModel::RoughDielectric(m) = &self.model {
            return m.eval(wi, wo, mode);
        }
        let (wi, wo) = self.orient(wi, wo);
        if wi.z.value() <= 0.0 || wo.z.value() <= 0.0 {
            return Rgb::zero();
        }
        match &self.model {
            BsdfModel::Diffuse(_) => Diffuse::eval_with(p.reflectance),
            BsdfModel::RoughConductor(m) => m.eval_with(p.specular_reflectance, p.alpha, wi, wo),
            BsdfModel::Plastic(m) => m.eval_with(p.reflectance, wi, wo),
            BsdfModel::RoughPlastic(m) => m.eval_with(p.reflectance, p.specular_reflectance, wi, wo),
            BsdfModel::Conductor(_) | BsdfModel::Dielectric(_) | BsdfModel::RoughDielectric(_) => Rgb::zero(),
        }
    }

    /// This BSDF with `param` changed by `amount` in the channels `channels` (all three:
    /// `0..3`; the roughness has channel 0 only): the scene of a finite-difference
    /// reference. Sampling choices that depend on the values (plastic's lobe-selection
    /// weight) stay those of `self`: they change the estimator, not its expectation, and
    /// keeping them keeps the random decisions of two renders with the same seed equal,
    /// so that their difference has no noise from diverging samples. No derived value of
    /// the BSDF itself depends on a colour here (the coating tables depend on α and η).
    pub fn perturbed(&self, param: BsdfParam, channels: std::ops::Range<usize>, amount: f64) -> Result<Bsdf, String> {
        self.supports_param(param)?;
        let bump = |c: &mut Color| *c = c.with_added(channels.clone(), amount);
        let mut out = self.clone();
        match (&mut out.model, param) {
            (BsdfModel::Diffuse(m), BsdfParam::Reflectance) => bump(&mut m.reflectance),
            (BsdfModel::Plastic(m), BsdfParam::Reflectance) => bump(&mut m.diffuse_reflectance),
            (BsdfModel::RoughPlastic(m), BsdfParam::Reflectance) => bump(&mut m.diffuse_reflectance),
            (BsdfModel::RoughPlastic(m), BsdfParam::SpecularReflectance) => bump(&mut m.specular_reflectance),
            (BsdfModel::RoughConductor(m), BsdfParam::SpecularReflectance) => bump(&mut m.specular_reflectance),
            (BsdfModel::RoughConductor(m), BsdfParam::Alpha) => m.distribution.alpha += amount,
            _ => unreachable!("checked by supports_param"),
        }
        Ok(out)
    }
}
