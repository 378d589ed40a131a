//! Fresnel reflectance, generic over [`Real`] (Mitsuba 3 `fresnel.h`).

use isopath_autodiff::Real;

/// Unpolarized Fresnel reflectance of a dielectric interface with relative index
/// `eta` = η_inside/η_outside for an incident cosine `cos_i` (negative: arriving from
/// inside). Total internal reflection gives 1; `eta` = 1 gives 0. (Mitsuba `fresnel`.)
#[inline]
pub fn fresnel_dielectric<T: Real>(cos_i: T, eta: f64) -> T {
    if eta == 1.0 {
        return T::zero();
    }
    let outside = cos_i.value() >= 0.0;
    let eta_it = if outside { eta } else { 1.0 / eta };
    let eta_ti = 1.0 / eta_it;
    let ci = cos_i.abs();
    let ct2 = T::one() - T::from_f64(eta_ti * eta_ti) * (T::one() - ci * ci);
    if ct2.value() <= 0.0 {
        return T::one();
    }
    if ci.value() == 0.0 {
        return T::one();
    }
    let ct = ct2.sqrt();
    let e = T::from_f64(eta_it);
    let a_s = (ci - e * ct) / (ci + e * ct);
    let a_p = (ct - e * ci) / (ct + e * ci);
    T::from_f64(0.5) * (a_s * a_s + a_p * a_p)
}

/// Unpolarized Fresnel reflectance of a conductor with complex index η + iκ for the
/// incident cosine `cos_i` ≥ 0 (Mitsuba `fresnel_conductor`; η = 0, κ = 1 gives 1:
/// the `none` material, a perfect mirror).
#[inline]
pub fn fresnel_conductor<T: Real>(cos_i: T, eta: f64, k: f64) -> T {
    let c2 = cos_i * cos_i;
    let s2 = T::one() - c2;
    let s4 = s2 * s2;
    let temp1 = T::from_f64(eta * eta - k * k) - s2;
    let a2pb2 = (temp1 * temp1 + T::from_f64(4.0 * k * k * eta * eta)).sqrt();
    let a = (T::from_f64(0.5) * (a2pb2 + temp1)).sqrt();
    let term1 = a2pb2 + c2;
    let term2 = T::from_f64(2.0) * cos_i * a;
    let denom_s = term1 + term2;
    let r_s = if denom_s.value() > 0.0 { (term1 - term2) / denom_s } else { T::one() };
    let term3 = a2pb2 * c2 + s4;
    let term4 = term2 * s2;
    let denom_p = term3 + term4;
    let r_p = if denom_p.value() > 0.0 { r_s * (term3 - term4) / denom_p } else { r_s };
    T::from_f64(0.5) * (r_s + r_p)
}

/// Hemispherical-cosine average of the dielectric Fresnel reflectance, the polynomial
/// fit Mitsuba's `fresnel_diffuse_reflectance` uses (d'Eon and Irving 2011).
pub fn fresnel_diffuse_reflectance(eta: f64) -> f64 {
    if eta < 1.0 {
        -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 / eta
    } else {
        let i = 1.0 / eta;
        let (i2, i3) = (i * i, i * i * i);
        let (i4, i5) = (i3 * i, i3 * i2);
        0.919317 - 3.4793 * i + 6.75335 * i2 - 7.80989 * i3 + 4.98554 * i4 - 1.36881 * i5
    }
}

/// The dielectric Fresnel term with the refraction it implies (Mitsuba `fresnel`):
/// (F, cos θ_t, η_it, η_ti) for incident cosine `cos_i` (negative: from inside) and
/// relative index `eta` = η_inside/η_outside. cos θ_t has the sign opposite to `cos_i`
/// (0 under total internal reflection); η_it = η_t/η_i, η_ti = 1/η_it.
#[inline]
pub fn fresnel_dielectric_refraction(cos_i: f64, eta: f64) -> (f64, f64, f64, f64) {
    let eta_it = if cos_i >= 0.0 { eta } else { 1.0 / eta };
    let eta_ti = 1.0 / eta_it;
    let ct2 = 1.0 - eta_ti * eta_ti * (1.0 - cos_i * cos_i);
    let f = fresnel_dielectric(cos_i, eta);
    let ct = if ct2 > 0.0 { ct2.sqrt() } else { 0.0 };
    (f, if cos_i >= 0.0 { -ct } else { ct }, eta_it, eta_ti)
}
