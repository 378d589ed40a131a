//! Mitsuba's `conductor`: a perfectly smooth metal, one delta reflection lobe of
//! weight F_c(cos θ_i; η + iκ) · specular_reflectance (docs/math.md eq. M37).

use glam::DVec3;

use super::fresnel::fresnel_conductor;
use super::BsdfSample;
use crate::spectrum::Color;

/// A smooth conductor.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothConductor {
    /// Real part η of the index (per channel).
    pub eta: Color,
    /// Imaginary part κ (per channel).
    pub k: Color,
    /// Scale on the reflectance (Mitsuba `specular_reflectance`, default 1).
    pub specular_reflectance: Color,
}

impl SmoothConductor {
    /// The Fresnel reflectance at incident cosine `cos_i` (per channel).
    #[inline]
    pub fn reflectance(&self, cos_i: f64) -> Color {
        Color::new(
            fresnel_conductor(cos_i, self.eta.r, self.k.r),
            fresnel_conductor(cos_i, self.eta.g, self.k.g),
            fresnel_conductor(cos_i, self.eta.b, self.k.b),
        ) * self.specular_reflectance
    }
    /// The mirror direction, weighted by the reflectance.
    #[inline]
    pub fn sample(&self, wi: DVec3) -> Option<BsdfSample> {
        let wo = DVec3::new(-wi.x, -wi.y, wi.z);
        Some(BsdfSample { wo, weight: self.reflectance(wi.z), pdf: 1.0, delta: true })
    }
}

#[cfg(test)]
mod tests {
    use super::super::conductor_materials::conductor_ior;
    use super::*;

    /// Mitsuba 3.9's `conductor` material="Au" sampled at normal incidence and at 1 rad.
    #[test]
    fn gold_matches_mitsuba() {
        let (e, k) = conductor_ior("Au").unwrap();
        let c =
            SmoothConductor { eta: Color::new(e[0], e[1], e[2]), k: Color::new(k[0], k[1], k[2]), specular_reflectance: Color::splat(1.0) };
        for (cos, want) in [(1.0f64, [0.966679, 0.80201, 0.324121]), (1.0f64.cos(), [0.962951, 0.802766, 0.361269])] {
            let wi = DVec3::new((1.0 - cos * cos).sqrt(), 0.0, cos);
            let s = c.sample(wi).unwrap();
            let got = [s.weight.r, s.weight.g, s.weight.b];
            assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 2e-5), "{got:?} vs Mitsuba {want:?}");
            assert!(s.delta && (s.wo - DVec3::new(-wi.x, 0.0, wi.z)).length() < 1e-12);
        }
        assert!(conductor_ior("Unobtainium").is_none());
    }
}
