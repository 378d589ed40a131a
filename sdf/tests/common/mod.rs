//! Helpers shared by the integration tests.
#![allow(dead_code)]

use isopath_sdf::{DAffine3, DMat3, DVec3, GridSdf, ImplicitSurface, Interp, Sphere};

/// Central-difference gradient of φ and Hessian (from the analytic gradient).
pub fn fd_grad_hess(s: &dyn ImplicitSurface, x: DVec3, h: f64) -> (DVec3, DMat3) {
    let mut g = DVec3::ZERO;
    let mut cols = [DVec3::ZERO; 3];
    for d in 0..3 {
        let mut e = DVec3::ZERO;
        e[d] = h;
        g[d] = (s.value(x + e) - s.value(x - e)) / (2.0 * h);
        cols[d] = (s.value_grad(x + e).1 - s.value_grad(x - e).1) / (2.0 * h);
    }
    (g, DMat3::from_cols(cols[0], cols[1], cols[2]))
}

/// Max absolute entry difference of two matrices.
pub fn mat_diff(a: &DMat3, b: &DMat3) -> f64 {
    (0..3).map(|c| (a.col(c) - b.col(c)).abs().max_element()).fold(0.0, f64::max)
}

/// Max absolute entry.
pub fn mat_max(a: &DMat3) -> f64 {
    (0..3).map(|c| a.col(c).abs().max_element()).fold(0.0, f64::max)
}

/// Check value_grad / value_grad_hess of `s` against FD at `x`; tolerance relative
/// to max(1, |analytic|).
pub fn check_fd(s: &dyn ImplicitSurface, x: DVec3, h: f64, tol_g: f64, tol_h: f64) {
    let (v, g, hm) = s.value_grad_hess(x);
    let (v2, g2) = s.value_grad(x);
    assert_eq!(v, s.value(x));
    assert_eq!(v, v2);
    assert!((g - g2).abs().max_element() < 1e-12, "value_grad and value_grad_hess disagree at {x}");
    let (fg, fh) = fd_grad_hess(s, x, h);
    let eg = (fg - g).abs().max_element() / g.abs().max_element().max(1.0);
    let eh = mat_diff(&fh, &hm) / mat_max(&hm).max(1.0);
    assert!(eg < tol_g, "gradient at {x}: analytic {g} fd {fg} (rel err {eg})");
    assert!(eh < tol_h, "Hessian at {x}: analytic {hm} fd {fh} (rel err {eh})");
}

/// A sphere of radius r at the centre of a grid placed on [lo, lo + size]³.
pub fn sphere_grid(n: usize, r: f64, interp: Interp, lo: f64, size: f64) -> (GridSdf, Sphere) {
    let c = DVec3::splat(lo + 0.5 * size);
    let sph = Sphere::new(c, r);
    let m = DAffine3::from_translation(DVec3::splat(lo)) * DAffine3::from_scale(DVec3::splat(size));
    (GridSdf::from_fn([n, n, n], interp, m, |x| sph.value(x)), sph)
}

/// Deterministic pseudo-random numbers for tests.
pub fn rng(seed: u64) -> isopath_sdf::rng::SplitMix64 {
    isopath_sdf::rng::SplitMix64::new(seed)
}

/// A uniformly random unit vector.
pub fn unit(r: &mut isopath_sdf::rng::SplitMix64) -> DVec3 {
    loop {
        let v = DVec3::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), r.range(-1.0, 1.0));
        let l = v.length();
        if l > 0.1 && l <= 1.0 {
            return v / l;
        }
    }
}
