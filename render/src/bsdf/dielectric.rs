//! Mitsuba's `dielectric` (a smooth interface between two indices of refraction: delta
//! reflection and refraction) and `roughdielectric` (the microfacet interface of
//! Walter et al. 2007), docs/math.md eqs. M38–M41.
//!
//! Both are transmissive: `wi` and `wo` may lie on either side (wi.z < 0: arriving
//! from inside, the side the normal points away from). The relative index is
//! η = int_ior/ext_ior. In radiance transport (camera paths) refraction scales by
//! (η_i/η_t)², the compression of solid angle across the interface; importance
//! transport (light paths) has no such factor, and its BSDF is the radiance BSDF with
//! the arguments swapped ([`TransportMode`]).

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

use super::fresnel::{fresnel_dielectric, fresnel_dielectric_refraction};
use super::microfacet::Microfacet;
use super::{BsdfSample, TransportMode};
use crate::math::to_vec;
use crate::spectrum::{Color, Rgb};

/// A smooth dielectric interface.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothDielectric {
    /// Relative index η = int_ior/ext_ior (Mitsuba defaults bk7 1.5046 / air 1.000277).
    pub eta: f64,
    /// Scale on the reflected part (Mitsuba `specular_reflectance`, default 1).
    pub specular_reflectance: Color,
    /// Scale on the refracted part (Mitsuba `specular_transmittance`, default 1).
    pub specular_transmittance: Color,
}

impl SmoothDielectric {
    /// Reflect with probability F, else refract (eq. M38).
    #[inline]
    pub fn sample(&self, wi: DVec3, u1: f64, mode: TransportMode) -> Option<BsdfSample> {
        let (f, cos_t, _eta_it, eta_ti) = fresnel_dielectric_refraction(wi.z, self.eta);
        if u1 <= f {
            let wo = DVec3::new(-wi.x, -wi.y, wi.z);
            return Some(BsdfSample { wo, weight: self.specular_reflectance, pdf: f, delta: true });
        }
        let wo = DVec3::new(-eta_ti * wi.x, -eta_ti * wi.y, cos_t);
        let factor = match mode {
            TransportMode::Radiance => eta_ti * eta_ti,
            TransportMode::Importance => 1.0,
        };
        Some(BsdfSample { wo, weight: self.specular_transmittance.scale(factor), pdf: 1.0 - f, delta: true })
    }
}

/// A rough dielectric interface.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughDielectric {
    /// Normal distribution and roughness.
    pub distribution: Microfacet,
    /// Relative index η = int_ior/ext_ior.
    pub eta: f64,
    /// Scale on the reflected part (Mitsuba `specular_reflectance`, default 1).
    pub specular_reflectance: Color,
    /// Scale on the refracted part (Mitsuba `specular_transmittance`, default 1).
    pub specular_transmittance: Color,
}

/// The generalized half vector of a pair of directions (eq. M39), oriented to +z:
/// (m, reflection?, η_w = η_t/η_i seen from `wi`). `None` for grazing directions.
#[inline]
fn half_vector<T: Real>(wi: Vector3<T>, wo: Vector3<T>, eta: f64) -> Option<(Vector3<T>, bool, f64)> {
    let (ci, co) = (wi.z.value(), wo.z.value());
    if ci == 0.0 || co == 0.0 {
        return None;
    }
    let reflect = ci * co > 0.0;
    let eta_w = if ci > 0.0 { eta } else { 1.0 / eta };
    let h = if reflect { wi + wo } else { wi + wo * T::from_f64(eta_w) };
    if h.length_squared().value() <= 0.0 {
        return None;
    }
    let m = h.normalize();
    Some((if m.z.value() < 0.0 { -m } else { m }, reflect, eta_w))
}

impl RoughDielectric {
    /// f_s(wi, wo) without the cosine (eq. M40), in transport mode `mode`.
    #[inline]
    pub fn eval<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>, mode: TransportMode) -> Rgb<T> {
        let Some((m, reflect, eta_w)) = half_vector(wi, wo, self.eta) else { return Rgb::zero() };
        let d = self.distribution.d(m);
        if d.value() == 0.0 {
            return Rgb::zero();
        }
        let g = self.distribution.g(wi, wo, m);
        if g.value() == 0.0 {
            return Rgb::zero();
        }
        let ci = wi.dot(m);
        let f = fresnel_dielectric(ci, self.eta);
        let cos = wi.z * wo.z;
        if reflect {
            return Rgb::constant(self.specular_reflectance).scale((f * d * g / (T::from_f64(4.0) * cos)).abs());
        }
        let co = wo.dot(m);
        let denom = ci + co * T::from_f64(eta_w);
        let scale = match mode {
            TransportMode::Radiance => 1.0,
            TransportMode::Importance => eta_w * eta_w,
        };
        let v = T::from_f64(scale) * (T::one() - f) * d * g * ci * co / (cos * denom * denom);
        Rgb::constant(self.specular_transmittance).scale(v.abs())
    }

    /// Density with which [`RoughDielectric::sample`] produces `wo` (eq. M41).
    #[inline]
    pub fn pdf<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> T {
        let Some((m, reflect, eta_w)) = half_vector(wi, wo, self.eta) else { return T::zero() };
        let ci = wi.dot(m);
        let co = wo.dot(m);
        // The sampled normal must see both directions from the sides they lie on.
        if ci.value() * wi.z.value() <= 0.0 || co.value() * wo.z.value() <= 0.0 {
            return T::zero();
        }
        let f = fresnel_dielectric(ci, self.eta);
        let pm = self.distribution.pdf(m);
        let (prob, jac) = if reflect {
            (f, (T::from_f64(4.0) * co).recip())
        } else {
            let denom = ci + co * T::from_f64(eta_w);
            (T::one() - f, T::from_f64(eta_w * eta_w) * co / (denom * denom))
        };
        (pm * prob * jac).abs()
    }

    /// Sample a microfacet normal, then reflect (probability F) or refract.
    #[inline]
    pub fn sample(&self, wi: DVec3, u1: f64, u2: DVec2, mode: TransportMode) -> Option<BsdfSample> {
        let m = self.distribution.sample(u2);
        let ci = wi.dot(m);
        let (f, cos_t, _eta_it, eta_ti) = fresnel_dielectric_refraction(ci, self.eta);
        let reflect = u1 <= f;
        let wo = if reflect { 2.0 * ci * m - wi } else { m * (ci * eta_ti + cos_t) - wi * eta_ti };
        // A lobe's sample on the other lobe's side is discarded (Mitsuba does the same).
        if (wo.z * wi.z > 0.0) != reflect {
            return None;
        }
        let (a, b) = (to_vec::<f64>(wi), to_vec::<f64>(wo.normalize()));
        let pdf = self.pdf(a, b);
        if !(pdf > 0.0) {
            return None;
        }
        let value = self.eval(a, b, mode);
        let wo = wo.normalize();
        Some(BsdfSample { wo, weight: value.scale(wo.z.abs() / pdf), pdf, delta: false })
    }
}

#[cfg(test)]
mod tests {
    use super::super::microfacet::MicrofacetKind;
    use super::*;

    const AIR_BK7: f64 = 1.5046 / 1.000277;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    /// Mitsuba 3.9's `dielectric` (defaults) sampled at θ_i = 0.5 rad from both sides:
    /// reflection probability and weights in both transport modes.
    #[test]
    fn smooth_matches_mitsuba() {
        let d = SmoothDielectric { eta: AIR_BK7, specular_reflectance: Color::splat(1.0), specular_transmittance: Color::splat(1.0) };
        let (s, c) = (0.5f64.sin(), 0.5f64.cos());
        for (wi, pr, w_rad, wo_t) in [
            (DVec3::new(s, 0.0, c), 0.041785266, 0.441976, DVec3::new(-0.318728, 0.0, -0.947846)),
            (DVec3::new(s, 0.0, -c), 0.052228134, 2.26257, DVec3::new(-0.721144, 0.0, 0.692785)),
        ] {
            let r = d.sample(wi, 0.01, TransportMode::Radiance).unwrap();
            assert!((r.pdf - pr).abs() < 1e-6 && r.weight.r == 1.0 && (r.wo - DVec3::new(-wi.x, 0.0, wi.z)).length() < 1e-12);
            let t = d.sample(wi, 0.9, TransportMode::Radiance).unwrap();
            assert!((t.pdf - (1.0 - pr)).abs() < 1e-6 && (t.weight.r - w_rad).abs() < 1e-5 && (t.wo - wo_t).length() < 1e-5, "{t:?}");
            let ti = d.sample(wi, 0.9, TransportMode::Importance).unwrap();
            assert_eq!(ti.weight.r, 1.0);
        }
    }

    /// Mitsuba 3.9's `roughdielectric` (GGX, α = 0.3): eval/|cos θ_o| for refraction and
    /// reflection from outside and refraction from inside. (The densities differ by
    /// design: Mitsuba without visible-normal sampling widens α by 1.2 − 0.2√|cos θ_i|
    /// to sample; the estimate's expectation is the same.)
    #[test]
    fn rough_matches_mitsuba() {
        let r = RoughDielectric {
            distribution: Microfacet { kind: MicrofacetKind::Ggx, alpha: 0.3 },
            eta: AIR_BK7,
            specular_reflectance: Color::splat(1.0),
            specular_transmittance: Color::splat(1.0),
        };
        let out = v(0.5f64.sin(), 0.0, 0.5f64.cos());
        let inside = v(0.2, 0.1, -0.974679);
        for (wi, wo, f_rad, f_imp) in [
            (out, v(-0.3, 0.1, -0.948683), 3.15252, 7.13279),
            (out, v(-0.4, 0.2, 0.894427), 0.0350798, 0.0350798),
            (inside, v(-0.3, 0.1, 0.948683), 2.18696, 0.966585),
        ] {
            let (a, b) = (r.eval(wi, wo, TransportMode::Radiance).r, r.eval(wi, wo, TransportMode::Importance).r);
            assert!((a / f_rad - 1.0).abs() < 2e-5 && (b / f_imp - 1.0).abs() < 2e-5, "{a} {b}");
            // Importance transport is radiance transport with the arguments swapped.
            let rev = r.eval(wo, wi, TransportMode::Radiance).r;
            assert!((rev / b - 1.0).abs() < 1e-4, "{rev} vs {b}");
        }
    }

    /// Sampling agrees with eval and pdf: E[weight] = ∫ f |cos θ_o| dω (uniform-sphere
    /// quadrature) from both sides.
    #[test]
    fn rough_sampling_is_consistent() {
        let r = RoughDielectric {
            distribution: Microfacet { kind: MicrofacetKind::Beckmann, alpha: 0.4 },
            eta: 1.4,
            specular_reflectance: Color::splat(1.0),
            specular_transmittance: Color::splat(1.0),
        };
        for wi in [DVec3::new(0.6, 0.0, 0.8), DVec3::new(0.3, 0.2, -0.932738)] {
            let n = 400;
            let (mut sampled, mut quad) = (0.0, 0.0);
            for i in 0..n {
                for j in 0..n {
                    let u = DVec2::new((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
                    if let Some(s) = r.sample(wi, u.x, DVec2::new(u.y, (i * 7 + j * 13) as f64 % 997.0 / 997.0), TransportMode::Radiance) {
                        sampled += s.weight.r;
                    }
                    let z = 1.0 - 2.0 * u.x;
                    let sr = (1.0 - z * z).max(0.0).sqrt();
                    let wo = DVec3::new(sr * (2.0 * std::f64::consts::PI * u.y).cos(), sr * (2.0 * std::f64::consts::PI * u.y).sin(), z);
                    quad += r.eval(to_vec::<f64>(wi), to_vec::<f64>(wo), TransportMode::Radiance).r * z.abs() * 4.0 * std::f64::consts::PI;
                }
            }
            let (sampled, quad) = (sampled / (n * n) as f64, quad / (n * n) as f64);
            assert!((sampled / quad - 1.0).abs() < 0.02, "wi {wi}: sampled {sampled}, quadrature {quad}");
        }
    }
}
