//! Mitsuba's `plastic` (smooth dielectric coating over a diffuse base) and
//! `roughplastic` (the same with a microfacet coating).
//!
//! Diffuse part (both): ρ' (1 − F_i)(1 − F_o) cos θ_o / (π η²) with
//! ρ' = ρ / (1 − R_int) (or ρ / (1 − ρ R_int) when `nonlinear`), R_int the internal
//! diffuse reflectance of the coating. For `plastic`, F is the smooth Fresnel term and
//! R_int = `fresnel_diffuse_reflectance(1/η)`; for `roughplastic`, 1 − F is replaced by
//! the rough coating's directional transmittance and R_int is its internal reflectance,
//! both tabulated at construction by quadrature exactly as Mitsuba defines them.
//! Lobe selection follows Mitsuba: specular weight s̄/(s̄ + d̄) scaled by F_i.

use std::f64::consts::FRAC_1_PI;

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

use super::fresnel::{fresnel_dielectric, fresnel_diffuse_reflectance};
use super::microfacet::Microfacet;
use super::BsdfSample;
use crate::math::{cosine_hemisphere_pdf, square_to_cosine_hemisphere, to_vec};
use crate::spectrum::{Color, Rgb};

/// Probability of choosing the specular lobe given F_i and the sampling weight.
#[inline]
fn specular_probability(f_i: f64, w: f64) -> f64 {
    let ps = f_i * w;
    let pd = (1.0 - f_i) * (1.0 - w);
    if ps + pd > 0.0 {
        ps / (ps + pd)
    } else {
        0.0
    }
}

/// Diffuse base radiance factor ρ' / (π η²) shared by both plastics.
#[inline]
fn diffuse_base<T: Real>(rho: Rgb<T>, internal: f64, nonlinear: bool, eta: f64) -> Rgb<T> {
    let d =
        if nonlinear { rho.map(|c| c / (T::one() - c * T::from_f64(internal))) } else { rho.scale(T::from_f64(1.0 / (1.0 - internal))) };
    d.scale(T::from_f64(FRAC_1_PI / (eta * eta)))
}

/// Smooth plastic.
#[derive(Clone, Debug, PartialEq)]
pub struct Plastic {
    /// Base colour ρ (Mitsuba `diffuse_reflectance`, default 0.5).
    pub diffuse_reflectance: Color,
    /// Coating reflectance scale (Mitsuba `specular_reflectance`, default 1).
    pub specular_reflectance: Color,
    /// Relative index η = int_ior/ext_ior (defaults polypropylene 1.49 / air 1.000277).
    pub eta: f64,
    /// Mitsuba `nonlinear` (default false).
    pub nonlinear: bool,
    specular_weight: f64,
    fdr_int: f64,
}

impl Plastic {
    /// A smooth plastic.
    pub fn new(diffuse_reflectance: Color, specular_reflectance: Color, eta: f64, nonlinear: bool) -> Self {
        let (d, s) = (diffuse_reflectance.mean_value(), specular_reflectance.mean_value());
        Plastic {
            diffuse_reflectance,
            specular_reflectance,
            eta,
            nonlinear,
            specular_weight: s / (d + s).max(1e-12),
            fdr_int: fresnel_diffuse_reflectance(1.0 / eta),
        }
    }
    /// Diffuse part only (the coating's reflection is a delta lobe).
    #[inline]
    pub fn eval<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> Rgb<T> {
        self.eval_with(Rgb::constant(self.diffuse_reflectance), wi, wo)
    }
    /// The diffuse part with ρ given as a value of `T` (a differentiated base colour).
    #[inline]
    pub fn eval_with<T: Real>(&self, diffuse_reflectance: Rgb<T>, wi: Vector3<T>, wo: Vector3<T>) -> Rgb<T> {
        let ti = T::one() - fresnel_dielectric(wi.z, self.eta);
        let to = T::one() - fresnel_dielectric(wo.z, self.eta);
        diffuse_base(diffuse_reflectance, self.fdr_int, self.nonlinear, self.eta).scale(ti * to)
    }
    /// Density of the diffuse lobe (times its selection probability).
    #[inline]
    pub fn pdf<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> T {
        let ps = specular_probability(fresnel_dielectric(wi.z.value(), self.eta), self.specular_weight);
        wo.z * T::from_f64((1.0 - ps) * FRAC_1_PI)
    }
    /// Choose the delta reflection or the diffuse base.
    #[inline]
    pub fn sample(&self, wi: DVec3, u1: f64, u2: DVec2) -> Option<BsdfSample> {
        let fi = fresnel_dielectric(wi.z, self.eta);
        let ps = specular_probability(fi, self.specular_weight);
        if u1 < ps {
            let wo = DVec3::new(-wi.x, -wi.y, wi.z);
            return Some(BsdfSample { wo, weight: self.specular_reflectance.scale(fi / ps), pdf: ps, delta: true });
        }
        let wo = square_to_cosine_hemisphere(u2);
        let pdf = (1.0 - ps) * cosine_hemisphere_pdf(wo);
        let f = self.eval(to_vec::<f64>(wi), to_vec::<f64>(wo));
        Some(BsdfSample { wo, weight: f.scale(wo.z / pdf), pdf, delta: false })
    }
}

/// Entries of the rough coating's tables over cos θ = linspace(0, 1) (Mitsuba's
/// `MI_ROUGH_TRANSMITTANCE_RES`).
const TABLE_RES: usize = 64;
/// Stratified samples per table entry (per axis).
const TABLE_STRATA: usize = 32;

/// Directional albedos (reflected, transmitted) of a rough dielectric interface of
/// relative index `eta` lit at cos θ_i = `mu` from the outside, by stratified
/// quadrature of D(m) cos θ_m sampling: E[F G |wi·m| / (cos θ_i cos θ_m)] for the
/// reflection and E[(1 − F) G |wi·m| / (cos θ_i cos θ_m)] for the refraction (Walter
/// et al. 2007). R + T < 1: shadowing–masking loses energy, which is why Mitsuba
/// tabulates T itself (`eval_transmittance`) rather than 1 − R.
fn rough_albedos(dist: &Microfacet, eta: f64, mu: f64) -> (f64, f64) {
    let mu = mu.max(1e-6);
    let wi = DVec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let n = TABLE_STRATA;
    let (mut r, mut t) = (0.0, 0.0);
    for a in 0..n {
        for b in 0..n {
            let u = DVec2::new((a as f64 + 0.5) / n as f64, (b as f64 + 0.5) / n as f64);
            let m = dist.sample(u);
            let c = wi.dot(m);
            if c <= 0.0 {
                continue;
            }
            let f = fresnel_dielectric(c, eta);
            let (vi, vm) = (to_vec::<f64>(wi), to_vec::<f64>(m));
            let jac = c / (mu * m.z);
            let wo = 2.0 * c * m - wi;
            if wo.z > 0.0 {
                r += f * dist.g(vi, to_vec::<f64>(wo), vm) * jac;
            }
            let sin2_t = (1.0 - c * c) / (eta * eta);
            if sin2_t < 1.0 {
                let wt = -wi / eta + (c / eta - (1.0 - sin2_t).sqrt()) * m;
                if wt.z < 0.0 {
                    t += (1.0 - f) * dist.g(vi, to_vec::<f64>(wt), vm) * jac;
                }
            }
        }
    }
    let k = (n * n) as f64;
    ((r / k).clamp(0.0, 1.0), (t / k).clamp(0.0, 1.0))
}

/// Rough plastic.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughPlastic {
    /// Coating roughness (Mitsuba `alpha` 0.1, `distribution` beckmann by default).
    pub distribution: Microfacet,
    /// Base colour ρ (Mitsuba `diffuse_reflectance`, default 0.5).
    pub diffuse_reflectance: Color,
    /// Coating reflectance scale (Mitsuba `specular_reflectance`, default 1).
    pub specular_reflectance: Color,
    /// Relative index η = int_ior/ext_ior.
    pub eta: f64,
    /// Mitsuba `nonlinear` (default false).
    pub nonlinear: bool,
    specular_weight: f64,
    /// External transmittance of the coating over cos θ (TABLE_RES entries).
    ext_transmittance: [f64; TABLE_RES],
    internal_reflectance: f64,
}

impl RoughPlastic {
    /// A rough plastic; tabulates the coating's transmittance (a few ms).
    pub fn new(distribution: Microfacet, diffuse_reflectance: Color, specular_reflectance: Color, eta: f64, nonlinear: bool) -> Self {
        let (d, s) = (diffuse_reflectance.mean_value(), specular_reflectance.mean_value());
        let mus: Vec<f64> = (0..TABLE_RES).map(|i| i as f64 / (TABLE_RES - 1) as f64).collect();
        let ext: [f64; TABLE_RES] = std::array::from_fn(|i| rough_albedos(&distribution, eta, mus[i]).1);
        // R_int = 2·mean(R_int(μ) μ) over the same points, exactly Mitsuba's rule.
        let internal_reflectance =
            2.0 * mus.iter().map(|&mu| rough_albedos(&distribution, 1.0 / eta, mu).0 * mu.max(1e-6)).sum::<f64>() / TABLE_RES as f64;
        RoughPlastic {
            distribution,
            diffuse_reflectance,
            specular_reflectance,
            eta,
            nonlinear,
            specular_weight: s / (d + s).max(1e-12),
            ext_transmittance: ext,
            internal_reflectance,
        }
    }

    /// Linear interpolation of the external transmittance at cos θ.
    #[inline]
    fn transmittance<T: Real>(&self, cos: T) -> T {
        let x = cos.clamp(0.0, 1.0) * T::from_f64((TABLE_RES - 1) as f64);
        let i = (x.value().floor() as usize).min(TABLE_RES - 2);
        let f = x - T::from_f64(i as f64);
        let (a, b) = (self.ext_transmittance[i], self.ext_transmittance[i + 1]);
        T::from_f64(a) + f * T::from_f64(b - a)
    }

    #[inline]
    fn spec_prob(&self, cos_i: f64) -> f64 {
        specular_probability(1.0 - self.transmittance(cos_i), self.specular_weight)
    }

    /// Coating reflection plus diffuse base.
    #[inline]
    pub fn eval<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> Rgb<T> {
        self.eval_with(Rgb::constant(self.diffuse_reflectance), Rgb::constant(self.specular_reflectance), wi, wo)
    }
    /// Coating reflection plus diffuse base, with ρ and the coating's reflectance scale
    /// given as values of `T` (differentiated appearance parameters; the roughness stays
    /// fixed: the coating's tables are tabulated for it).
    #[inline]
    pub fn eval_with<T: Real>(&self, diffuse_reflectance: Rgb<T>, specular_reflectance: Rgb<T>, wi: Vector3<T>, wo: Vector3<T>) -> Rgb<T> {
        let m = (wi + wo).normalize();
        let d = self.distribution.d(m);
        let spec = if d.value() > 0.0 {
            let f = fresnel_dielectric(wi.dot(m), self.eta);
            let g = self.distribution.g(wi, wo, m);
            specular_reflectance.scale(f * d * g / (T::from_f64(4.0) * wi.z * wo.z))
        } else {
            Rgb::zero()
        };
        let base = diffuse_base(diffuse_reflectance, self.internal_reflectance, self.nonlinear, self.eta);
        spec + base.scale(self.transmittance(wi.z) * self.transmittance(wo.z))
    }
    /// Mixture density of the two lobes.
    #[inline]
    pub fn pdf<T: Real>(&self, wi: Vector3<T>, wo: Vector3<T>) -> T {
        let ps = self.spec_prob(wi.z.value());
        let m = (wi + wo).normalize();
        let womd = wo.dot(m);
        let spec = if womd.value() > 0.0 { self.distribution.pdf(m) / (T::from_f64(4.0) * womd) } else { T::zero() };
        spec * T::from_f64(ps) + wo.z * T::from_f64((1.0 - ps) * FRAC_1_PI)
    }
    /// Choose a lobe with Mitsuba's probabilities, then sample it.
    #[inline]
    pub fn sample(&self, wi: DVec3, u1: f64, u2: DVec2) -> Option<BsdfSample> {
        let ps = self.spec_prob(wi.z);
        let wo = if u1 < ps {
            let m = self.distribution.sample(u2);
            2.0 * wi.dot(m) * m - wi
        } else {
            square_to_cosine_hemisphere(u2)
        };
        if wo.z <= 0.0 {
            return None;
        }
        let (a, b) = (to_vec::<f64>(wi), to_vec::<f64>(wo));
        let pdf = self.pdf(a, b);
        if pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample { wo, weight: self.eval(a, b).scale(wo.z / pdf), pdf, delta: false })
    }
}
