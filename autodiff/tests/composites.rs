//! The composite functions the renderer is built from (normalize, a GGX distribution,
//! Schlick's Fresnel, the geometry term |cos θ1||cos θ2|/r²), differentiated by the tape,
//! by dual numbers and by central differences on random inputs.

use isopath_autodiff::{Dual, Real, Tape, Var, Vector3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

const PI: f64 = std::f64::consts::PI;

/// GGX (Trowbridge-Reitz) normal distribution D(h) for roughness α, with n = +z and a
/// microfacet normal given unnormalised.
fn ggx<T: Real>(h: Vector3<T>, alpha: T) -> T {
    let h = h.normalize();
    let a2 = alpha * alpha;
    let c = h.z;
    let denom = c * c * (a2 - T::one()) + T::one();
    a2 / (T::from_f64(PI) * denom * denom)
}

/// Schlick's approximation of the Fresnel reflectance.
fn schlick<T: Real>(f0: T, cos_theta: T) -> T {
    let m = (T::one() - cos_theta.clamp(0.0, 1.0)).powf(5.0);
    f0 + (T::one() - f0) * m
}

/// Geometry term between two surface points with normals.
fn geometry<T: Real>(x1: Vector3<T>, n1: Vector3<T>, x2: Vector3<T>, n2: Vector3<T>) -> T {
    let d = x2 - x1;
    let r2 = d.length_squared();
    let w = d.scale(r2.sqrt().recip());
    (n1.normalize().dot(w).abs() * n2.normalize().dot(w).abs()) / r2
}

/// The four composites folded into one scalar of 13 inputs.
fn composite<T: Real>(x: &[T]) -> T {
    let v = |i: usize| Vector3::new(x[i], x[i + 1], x[i + 2]);
    let n = v(0).normalize();
    let d = ggx(v(0) + Vector3::from_f64([0.0, 0.0, 1.5]), x[12] * x[12] + T::from_f64(0.05));
    let f = schlick(T::from_f64(0.04), n.z.abs() * T::from_f64(0.9));
    let g = geometry(
        v(3),
        v(6) + Vector3::from_f64([0.0, 0.0, 1.2]),
        v(9) + Vector3::from_f64([0.0, 0.0, 3.0]),
        Vector3::from_f64([0.1, 0.2, -1.0]),
    );
    n.x + d * f + g
}

const N: usize = 13;

fn inputs() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-0.8f64..0.8, N)
}

proptest! {
    #![proptest_config(Config { cases: 400, failure_persistence: None, rng_seed: RngSeed::Fixed(42), ..Config::default() })]

    #[test]
    fn composites_agree_in_all_three_modes(x in inputs()) {
        let tape = Tape::new();
        let vars: Vec<Var> = x.iter().map(|&v| tape.input(v)).collect();
        let out = composite(&vars);
        prop_assert_eq!(out.val().to_bits(), composite(&x).to_bits());
        let mut no_params: Vec<f64> = Vec::new();
        tape.backward(&[(out, 1.0)], &mut no_params).unwrap();
        for k in 0..N {
            let rev = tape.adjoint(vars[k]);
            let duals: Vec<Dual> = x.iter().enumerate().map(|(i, &v)| Dual::new(v, (i == k) as u8 as f64)).collect();
            let fwd = composite(&duals).d;
            prop_assert!((rev - fwd).abs() <= 1e-10 * fwd.abs().max(1e-6), "d/dx{k}: {rev} vs {fwd}");
            let h = 1e-6;
            let at = |s: f64| { let mut y = x.clone(); y[k] += s * h; composite(&y) };
            let at2 = |s: f64| { let mut y = x.clone(); y[k] += s * 2.0 * h; composite(&y) };
            let fd = (at(1.0) - at(-1.0)) / (2.0 * h);
            let fd2 = (at2(1.0) - at2(-1.0)) / (4.0 * h);
            let err = (fd - fd2).abs() + 1e-14 / h;
            prop_assert!((rev - fd).abs() <= 10.0 * err + 1e-7 * rev.abs(), "d/dx{k}: {rev} vs fd {fd} (err {err})");
        }
    }
}

#[test]
fn ggx_integrates_to_one_over_projected_hemisphere() {
    // ∫ D(h) cos θ dω = 1: a check of the formula itself, not of its derivative.
    let alpha = 0.3f64;
    let (nt, np) = (2000, 64);
    let mut sum = 0.0;
    for i in 0..nt {
        let theta = (i as f64 + 0.5) / nt as f64 * PI / 2.0;
        for j in 0..np {
            let phi = (j as f64 + 0.5) / np as f64 * 2.0 * PI;
            let h = Vector3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            sum += ggx(h, alpha) * theta.cos() * theta.sin() * (PI / 2.0 / nt as f64) * (2.0 * PI / np as f64);
        }
    }
    assert!((sum - 1.0).abs() < 1e-3, "{sum}");
}
