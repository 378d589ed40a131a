//! Mitsuba's `diffuse`: Lambertian reflection f = ρ/π, cosine-weighted sampling.

use std::f64::consts::FRAC_1_PI;

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

use super::BsdfSample;
use crate::math::{cosine_hemisphere_pdf, square_to_cosine_hemisphere};
use crate::spectrum::{Color, Rgb};

/// Lambertian reflector.
#[derive(Clone, Debug, PartialEq)]
pub struct Diffuse {
    /// Albedo ρ (Mitsuba `reflectance`, default 0.5).
    pub reflectance: Color,
}

impl Diffuse {
    /// ρ/π (directions already checked to be on the front side).
    #[inline]
    pub fn eval<T: Real>(&self, _wi: Vector3<T>, _wo: Vector3<T>) -> Rgb<T> {
        Self::eval_with(Rgb::constant(self.reflectance))
    }
    /// ρ/π for a reflectance given as a value of `T` (a differentiated albedo).
    #[inline]
    pub fn eval_with<T: Real>(reflectance: Rgb<T>) -> Rgb<T> {
        reflectance.scale(T::from_f64(FRAC_1_PI))
    }
    /// cos θ_o / π.
    #[inline]
    pub fn pdf<T: Real>(&self, _wi: Vector3<T>, wo: Vector3<T>) -> T {
        wo.z * T::from_f64(FRAC_1_PI)
    }
    /// Cosine-weighted sample; weight ρ.
    #[inline]
    pub fn sample(&self, _wi: DVec3, u: DVec2) -> Option<BsdfSample> {
        let wo = square_to_cosine_hemisphere(u);
        Some(BsdfSample { wo, weight: self.reflectance, pdf: cosine_hemisphere_pdf(wo), delta: false })
    }
}
