//! Isotropic microfacet distributions (Beckmann and GGX) with Smith shadowing, the
//! `distribution` of Mitsuba's rough BSDFs (`microfacet.h`). Local frame: normal +z.
//! Sampling draws normals from D(m) cos θ_m (`sample_visible` = false in Mitsuba's
//! terms; the expected value is the same, only the variance differs).

use std::f64::consts::PI;

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

/// Which normal distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetKind {
    /// Beckmann (Mitsuba's default for `roughconductor` and `roughplastic`).
    Beckmann,
    /// Trowbridge–Reitz / GGX.
    Ggx,
}

/// An isotropic microfacet distribution with roughness α.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet {
    /// Which distribution.
    pub kind: MicrofacetKind,
    /// Roughness α (Mitsuba `alpha`, default 0.1).
    pub alpha: f64,
}

impl Microfacet {
    /// D(m): density of microfacet normals per unit projected area.
    #[inline]
    pub fn d<T: Real>(&self, m: Vector3<T>) -> T {
        self.d_alpha(T::from_f64(self.alpha), m)
    }

    /// D(m) at roughness `alpha` in place of the distribution's own (a differentiated
    /// roughness on the tape).
    #[inline]
    pub fn d_alpha<T: Real>(&self, alpha: T, m: Vector3<T>) -> T {
        let cos = m.z;
        if cos.value() <= 0.0 {
            return T::zero();
        }
        let c2 = cos * cos;
        let a2 = alpha * alpha;
        let tan2_a = (m.x * m.x + m.y * m.y) / (c2 * a2);
        let denom = T::from_f64(PI) * a2 * c2 * c2;
        let r = match self.kind {
            MicrofacetKind::Beckmann => (-tan2_a).exp() / denom,
            MicrofacetKind::Ggx => {
                let k = T::one() + tan2_a;
                T::one() / (denom * k * k)
            }
        };
        if r.value() * c2.value() > 1e-20 {
            r
        } else {
            T::zero()
        }
    }

    /// Smith's one-directional shadowing G1(v, m) (Beckmann: Walter et al.'s rational
    /// fit, as Mitsuba).
    #[inline]
    pub fn g1<T: Real>(&self, v: Vector3<T>, m: Vector3<T>) -> T {
        self.g1_alpha(T::from_f64(self.alpha), v, m)
    }

    /// G1(v, m) at roughness `alpha`.
    #[inline]
    pub fn g1_alpha<T: Real>(&self, alpha: T, v: Vector3<T>, m: Vector3<T>) -> T {
        if v.dot(m).value() * v.z.value() <= 0.0 {
            return T::zero();
        }
        let xy = (v.x * v.x + v.y * v.y) * (alpha * alpha);
        if xy.value() == 0.0 {
            return T::one();
        }
        let tan2_a = xy / (v.z * v.z);
        match self.kind {
            MicrofacetKind::Beckmann => {
                let a = tan2_a.sqrt().recip();
                if a.value() >= 1.6 {
                    T::one()
                } else {
                    let a2 = a * a;
                    (T::from_f64(3.535) * a + T::from_f64(2.181) * a2) / (T::one() + T::from_f64(2.276) * a + T::from_f64(2.577) * a2)
                }
            }
            MicrofacetKind::Ggx => T::from_f64(2.0) / (T::one() + (T::one() + tan2_a).sqrt()),
        }
    }

    /// G(wi, wo, m) = G1(wi, m) G1(wo, m).
    #[inline]
    pub fn g<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>, m: Vector3<T>) -> T {
        self.g1(wi, m) * self.g1(wo, m)
    }

    /// G(wi, wo, m) at roughness `alpha`.
    #[inline]
    pub fn g_alpha<T: Real>(&self, alpha: T, wi: Vector3<T>, wo: Vector3<T>, m: Vector3<T>) -> T {
        self.g1_alpha(alpha, wi, m) * self.g1_alpha(alpha, wo, m)
    }

    /// Draw a normal m with density D(m) cos θ_m.
    #[inline]
    pub fn sample(&self, u: DVec2) -> DVec3 {
        let a2 = self.alpha * self.alpha;
        let tan2 = match self.kind {
            MicrofacetKind::Beckmann => -a2 * (1.0 - u.x).max(1e-300).ln(),
            MicrofacetKind::Ggx => a2 * u.x / (1.0 - u.x).max(1e-300),
        };
        let cos = 1.0 / (1.0 + tan2).sqrt();
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        DVec3::new(sin * phi.cos(), sin * phi.sin(), cos)
    }

    /// Density of [`Microfacet::sample`] in normal space: D(m) cos θ_m.
    #[inline]
    pub fn pdf<T: Real>(&self, m: Vector3<T>) -> T {
        self.d(m) * m.z
    }
}
