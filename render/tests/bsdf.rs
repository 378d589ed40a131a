//! BSDF checks: sampling agrees with eval/pdf, densities integrate to their lobe
//! probability, reciprocity, energy bounds, importance-sampled albedo equals the
//! quadrature albedo, and generic (forward-mode) evaluation matches finite differences.

use glam::DVec3;
use isopath_autodiff::{Dual, Vector3};
use isopath_render::bsdf::{Bsdf, BsdfModel, Diffuse, Microfacet, MicrofacetKind, Plastic, RoughConductor, RoughPlastic};
use isopath_render::math::to_vec;
use isopath_render::sampler::SampleStream;
use isopath_render::Color;

fn models() -> Vec<(&'static str, Bsdf)> {
    let mf = |kind, alpha| Microfacet { kind, alpha };
    vec![
        ("diffuse", Bsdf::diffuse(Color::new(0.8, 0.5, 0.2))),
        (
            "conductor beckmann",
            Bsdf::new(BsdfModel::RoughConductor(RoughConductor {
                distribution: mf(MicrofacetKind::Beckmann, 0.3),
                eta: Color::new(0.2, 0.9, 1.1),
                k: Color::new(3.9, 2.4, 2.2),
                specular_reflectance: Color::splat(1.0),
            })),
        ),
        (
            "conductor ggx (mirror)",
            Bsdf::new(BsdfModel::RoughConductor(RoughConductor {
                distribution: mf(MicrofacetKind::Ggx, 0.5),
                eta: Color::splat(0.0),
                k: Color::splat(1.0),
                specular_reflectance: Color::splat(1.0),
            })),
        ),
        ("plastic", Bsdf::new(BsdfModel::Plastic(Plastic::new(Color::new(0.6, 0.3, 0.1), Color::splat(1.0), 1.49, false)))),
        (
            "roughplastic",
            Bsdf::new(BsdfModel::RoughPlastic(RoughPlastic::new(
                mf(MicrofacetKind::Ggx, 0.25),
                Color::new(0.6, 0.3, 0.1),
                Color::splat(1.0),
                1.5,
                true,
            ))),
        ),
        ("twosided diffuse", Bsdf::two_sided(BsdfModel::Diffuse(Diffuse { reflectance: Color::splat(0.5) }))),
    ]
}

fn dir(theta: f64, phi: f64) -> DVec3 {
    DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
}

#[test]
fn sampling_matches_eval_and_pdf() {
    for (name, b) in models() {
        let mut rng = SampleStream::new(1, 2, 3, 0);
        for _ in 0..2000 {
            let wi = dir(rng.next_1d() * 1.5, rng.next_1d() * std::f64::consts::TAU);
            let Some(s) = b.sample(wi, rng.next_1d(), rng.next_2d()) else { continue };
            if s.delta {
                continue;
            }
            let (f, pdf) = b.eval_pdf(wi, s.wo);
            assert!((pdf - s.pdf).abs() <= 1e-9 * pdf.max(1.0), "{name}: pdf {pdf} vs sampled {}", s.pdf);
            let w = f.scale(s.wo.z.abs() / pdf);
            for (a, c) in [(w.r, s.weight.r), (w.g, s.weight.g), (w.b, s.weight.b)] {
                assert!((a - c).abs() <= 1e-9 * a.abs().max(1.0), "{name}: weight {:?} vs eval {:?}", s.weight, w);
            }
        }
    }
}

/// ∫ pdf dω over the sphere by stratified quadrature equals the probability of the
/// non-delta lobes (1 for everything but smooth plastic, whose delta lobe takes the
/// rest; roughplastic and conductors lose only what falls below the horizon).
#[test]
fn densities_integrate_to_at_most_one_and_albedo_matches() {
    for (name, b) in models() {
        for theta_i in [0.2, 0.8, 1.3] {
            let wi = dir(theta_i, 0.4);
            // Quadrature over the hemisphere in (cos θ, φ), 400×400 midpoints.
            let n = 400;
            let (mut ipdf, mut albedo_q) = (0.0, Color::zero());
            for i in 0..n {
                for j in 0..n {
                    let ct: f64 = (i as f64 + 0.5) / n as f64;
                    let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / n as f64;
                    let st = (1.0 - ct * ct).sqrt();
                    let wo = DVec3::new(st * phi.cos(), st * phi.sin(), ct);
                    let (f, pdf) = b.eval_pdf(wi, wo);
                    let dw = 2.0 * std::f64::consts::PI / (n * n) as f64;
                    ipdf += pdf * dw;
                    albedo_q += f.scale(ct * dw);
                }
            }
            // Importance-sampled albedo (delta lobes included).
            let mut rng = SampleStream::new(9, theta_i.to_bits(), 0, 0);
            let m = 200_000;
            let (mut albedo_s, mut delta_mass, mut nondelta) = (Color::zero(), 0.0, 0.0);
            for _ in 0..m {
                if let Some(s) = b.sample(wi, rng.next_1d(), rng.next_2d()) {
                    if s.delta {
                        delta_mass += s.weight.g / m as f64;
                    } else {
                        albedo_s += s.weight.scale(1.0 / m as f64);
                        nondelta += 1.0 / m as f64;
                    }
                }
            }
            assert!(ipdf <= 1.0 + 2e-3, "{name} θi={theta_i}: ∫pdf = {ipdf}");
            if name != "plastic" {
                // Every model but the smooth plastic puts all its sampling mass in eval's lobes,
                // minus what falls below the horizon (microfacet models at grazing angles).
                assert!((ipdf - nondelta).abs() < 0.01, "{name} θi={theta_i}: ∫pdf {ipdf} vs accepted fraction {nondelta}");
            }
            for (q, s) in [(albedo_q.r, albedo_s.r), (albedo_q.g, albedo_s.g), (albedo_q.b, albedo_s.b)] {
                assert!((q - s).abs() < 0.01 + 0.02 * q, "{name} θi={theta_i}: albedo quadrature {q} vs sampled {s}");
                assert!(q + delta_mass <= 1.0 + 0.01, "{name} θi={theta_i}: albedo {q} + delta {delta_mass} > 1");
            }
        }
    }
}

#[test]
fn reciprocity_and_one_sidedness() {
    for (name, b) in models() {
        let mut rng = SampleStream::new(4, 5, 6, 0);
        for _ in 0..500 {
            let a = dir(rng.next_1d() * 1.5, rng.next_1d() * std::f64::consts::TAU);
            let c = dir(rng.next_1d() * 1.5, rng.next_1d() * std::f64::consts::TAU);
            let (f1, _) = b.eval_pdf(a, c);
            let (f2, _) = b.eval_pdf(c, a);
            assert!((f1.r - f2.r).abs() <= 1e-9 * f1.r.max(1.0), "{name}: f(a,c) {f1:?} ≠ f(c,a) {f2:?}");
            let below = DVec3::new(c.x, c.y, -c.z);
            let (fb, pb) = b.eval_pdf(a, below);
            assert!(fb.is_black() && pb == 0.0, "{name}: transmission through a reflector");
            let back = DVec3::new(a.x, a.y, -a.z);
            let (fback, _) = b.eval_pdf(back, below);
            if name.starts_with("twosided") {
                assert!((fback.r - f1.r).abs() < 1e-12, "{name}: back side differs");
            } else {
                assert!(fback.is_black(), "{name}: one-sided BSDF lit from the back");
            }
        }
    }
}

/// The generic evaluation carries derivatives: d f(wi, wo(t))/dt in forward mode equals
/// a central finite difference of the f64 evaluation.
#[test]
fn generic_eval_derivative_matches_finite_differences() {
    for (name, b) in models() {
        let wi = dir(0.6, 0.3);
        let wo_at = |t: f64| dir(0.4 + t, 1.9);
        let t0 = 0.1;
        let h = 1e-6;
        let fd = (b.eval_pdf(wi, wo_at(t0 + h)).0.g - b.eval_pdf(wi, wo_at(t0 - h)).0.g) / (2.0 * h);
        // wo(t) = (sin(θ0+t) cos φ, sin(θ0+t) sin φ, cos(θ0+t)) with t a dual number.
        let t = Dual::new(t0, 1.0);
        let th = Dual::new(0.4, 0.0) + t;
        use isopath_autodiff::Real;
        let (c, s) = (Dual::from_f64(1.9f64.cos()), Dual::from_f64(1.9f64.sin()));
        let wo = Vector3::new(th.sin() * c, th.sin() * s, th.cos());
        let f = b.eval(to_vec::<Dual>(wi), wo);
        let ad = f.g.d;
        assert!((ad - fd).abs() < 1e-5 * fd.abs().max(1.0), "{name}: forward-mode {ad} vs FD {fd}");
        assert!((f.g.v - b.eval_pdf(wi, wo_at(t0)).0.g).abs() < 1e-12);
    }
}
