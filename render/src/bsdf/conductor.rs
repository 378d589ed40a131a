//! Mitsuba's `roughconductor`: Torrance–Sparrow microfacet reflection
//! f = F(wi·m) D(m) G(wi, wo, m) / (4 cos θ_i cos θ_o) · specular_reflectance, m the half vector,
//! with the exact conductor Fresnel term of complex index η + iκ per channel.

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

use super::fresnel::fresnel_conductor;
use super::microfacet::Microfacet;
use super::BsdfSample;
use crate::math::to_vec;
use crate::spectrum::{Color, Rgb};

/// A rough conductor.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughConductor {
    /// Normal distribution and roughness.
    pub distribution: Microfacet,
    /// Real part η of the index (per channel); Mitsuba's `none` material is η = 0.
    pub eta: Color,
    /// Imaginary part κ (per channel); `none` is κ = 1.
    pub k: Color,
    /// Scale on the reflectance (Mitsuba `specular_reflectance`, default 1).
    pub specular_reflectance: Color,
}

impl RoughConductor {
    /// f_s (directions on the front side).
    #[inline]
    pub fn eval<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> Rgb<T> {
        self.eval_with(Rgb::constant(self.specular_reflectance), T::from_f64(self.distribution.alpha), wi, wo)
    }
    /// f_s with `specular_reflectance` and roughness `alpha` given as values of `T` (the
    /// estimators' differentiated appearance parameters).
    #[inline]
    pub fn eval_with<T: Real>(&self, specular_reflectance: Rgb<T>, alpha: T, wi: Vector3<T>, wo: Vector3<T>) -> Rgb<T> {
        let m = (wi + wo).normalize();
        let d = self.distribution.d_alpha(alpha, m);
        if d.value() == 0.0 {
            return Rgb::zero();
        }
        let g = self.distribution.g_alpha(alpha, wi, wo, m);
        let c = wi.dot(m);
        let f = Rgb::new(
            fresnel_conductor(c, self.eta.r, self.k.r),
            fresnel_conductor(c, self.eta.g, self.k.g),
            fresnel_conductor(c, self.eta.b, self.k.b),
        );
        let s = d * g / (T::from_f64(4.0) * wi.z * wo.z);
        (f * specular_reflectance).scale(s)
    }
    /// D(m) cos θ_m / (4 |wo·m|).
    #[inline]
    pub fn pdf<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> T {
        let m = (wi + wo).normalize();
        let womd = wo.dot(m);
        if womd.value() <= 0.0 {
            return T::zero();
        }
        self.distribution.pdf(m) / (T::from_f64(4.0) * womd)
    }
    /// Sample a microfacet normal and reflect.
    #[inline]
    pub fn sample(&self, wi: DVec3, u: DVec2) -> Option<BsdfSample> {
        let m = self.distribution.sample(u);
        let wo = 2.0 * wi.dot(m) * m - wi;
        if wo.z <= 0.0 || wi.dot(m) <= 0.0 {
            return None;
        }
        let (a, b) = (to_vec::<f64>(wi), to_vec::<f64>(wo));
        let pdf = self.pdf(a, b);
        if pdf <= 0.0 {
            return None;
        }
        let f = self.eval(a, b);
        Some(BsdfSample { wo, weight: f.scale(wo.z / pdf), pdf, delta: false })
    }
}
