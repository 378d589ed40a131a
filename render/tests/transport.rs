//! Light-transport tests against known answers: white furnace, irradiance from a
//! rectangle light, path vs bdpt agreement, determinism across thread counts.

mod common;

use std::f64::consts::PI;

use common::*;
use glam::{DAffine3, DVec3};
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::Emitter;
use isopath_render::film::Filter;
use isopath_render::scene::IntegratorKind;
use isopath_render::shape::Geometry;
use isopath_render::{render, Color, Image, RenderOptions, SceneBuilder};

fn furnace(kind: IntegratorKind) -> Image {
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, DVec3::Y, 30.0);
    b.film(16, 16, Filter::Box { radius: 0.5 });
    b.sampler(64, 7);
    b.integrator(settings(kind, -1));
    let white = b.add_bsdf(Bsdf::diffuse(Color::splat(1.0)));
    b.add_shape(implicit_sphere(DVec3::ZERO, 0.6), white);
    b.add_emitter(Emitter::Constant { radiance: Color::splat(0.8) });
    let out = render(&b.build().unwrap(), &RenderOptions::default());
    assert_eq!(out.stats.nonfinite, 0);
    out.image
}

/// A diffuse sphere of albedo 1 under a constant environment L = 0.8 looks like the
/// environment everywhere: every pixel's expectation is 0.8. With 64 spp the image
/// mean of 256 pixels has a standard error well below 0.3%.
#[test]
fn white_furnace_path_and_bdpt() {
    for kind in [IntegratorKind::Path, IntegratorKind::Bdpt] {
        let img = furnace(kind);
        let m = img.mean();
        eprintln!("{kind:?}: furnace {m:?}");
        for c in m {
            assert!((c - 0.8).abs() < 0.8 * 0.01, "{kind:?}: furnace mean {m:?}, expected 0.8");
        }
        // Every pixel: within 25% (a pixel with 64 spp of a bounded-variance estimator).
        for p in &img.data {
            assert!((p[1] as f64 - 0.8).abs() < 0.2, "{kind:?}: pixel {p:?}");
        }
    }
}

/// Irradiance at the point below the centre of a parallel rectangle light (half sizes
/// a, b, height h, radiance L): E = 4 L [X/√(1+X²) atan(Y/√(1+X²)) + Y/√(1+Y²) atan(X/√(1+Y²))] / 2
/// with X = a/h, Y = b/h (the corner form factor, four times). A diffuse floor of albedo
/// ρ then has radiance ρ E / π. The camera sees a tiny patch around that point.
fn rectangle_irradiance(a: f64, b: f64, h: f64, l: f64) -> f64 {
    let (x, y) = (a / h, b / h);
    let sx = (1.0 + x * x).sqrt();
    let sy = (1.0 + y * y).sqrt();
    4.0 * l * 0.5 * (x / sx * (y / sx).atan() + y / sy * (x / sy).atan())
}

#[test]
fn irradiance_under_rectangle_light() {
    let (a, bb, h, l, rho) = (0.4, 0.25, 0.7, 3.0, 0.6);
    let expected = rho * rectangle_irradiance(a, bb, h, l) / PI;
    for kind in [IntegratorKind::Direct, IntegratorKind::Path, IntegratorKind::Bdpt] {
        let mut b = SceneBuilder::new();
        // Low, grazing view of the origin from the side, narrow field of view.
        b.look_at(DVec3::new(3.0, 0.0, 1.0), DVec3::ZERO, DVec3::Z, 0.1);
        b.film(8, 8, Filter::Box { radius: 0.5 });
        b.sampler(512, 3);
        b.integrator(settings(kind, 2));
        let floor_m = b.add_bsdf(Bsdf::diffuse(Color::splat(rho)));
        b.add_shape(Geometry::Rectangle(t(DAffine3::from_scale(DVec3::new(5.0, 5.0, 1.0)))), floor_m);
        let black = b.add_bsdf(Bsdf::diffuse(Color::zero()));
        let light = b.add_shape(down_light(a, bb, h), black);
        b.area_light(light, Color::splat(l));
        let out = render(&b.build().unwrap(), &RenderOptions::default());
        let m = out.image.mean()[0];
        eprintln!("{kind:?}: irradiance radiance {m} expected {expected}");
        // 32768 samples of a bounded estimator: relative standard error < 0.5%.
        assert!((m - expected).abs() < 0.015 * expected, "{kind:?}: {m} vs closed form {expected}");
    }
}

/// Mean and standard error of each of `blocks`×`blocks` image regions over `k`
/// independent renders (different seeds).
fn block_stats(kind: IntegratorKind, k: u64, w: usize, spp: u32, blocks: usize) -> Vec<(f64, f64)> {
    let mut per_run: Vec<Vec<f64>> = Vec::new();
    for run in 0..k {
        let scene = test_scene(kind, 4, w, spp, 1000 + run * 7919 + kind as u64 * 104729);
        let out = render(&scene, &RenderOptions::default());
        assert_eq!(out.stats.nonfinite, 0);
        let bs = w / blocks;
        let mut v = vec![0.0; blocks * blocks];
        for y in 0..w {
            for x in 0..w {
                let p = out.image.get(x, y);
                v[(y / bs) * blocks + x / bs] += (p[0] + p[1] + p[2]) as f64 / (3 * bs * bs) as f64;
            }
        }
        per_run.push(v);
    }
    (0..blocks * blocks)
        .map(|i| {
            let xs: Vec<f64> = per_run.iter().map(|r| r[i]).collect();
            let m = xs.iter().sum::<f64>() / k as f64;
            let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (k - 1) as f64;
            (m, (var / k as f64).sqrt())
        })
        .collect()
}

/// `path` and `bdpt` estimate the same image. Over 16 regions of the test scene
/// (diffuse, rough metal, implicit sphere, area + point light, max_depth 4), each
/// estimated from 8 independent renders per integrator, the z-score of the difference
/// of the region means (standard errors from the spread of the 8 renders, Student-t
/// with 7+7 degrees of freedom approximated conservatively) must satisfy |z| < 5:
/// with t₁₄ tails P(|T| > 5) ≈ 2·10⁻⁴ per region, a false alarm across 16 regions
/// has probability < 0.4%, and the seeds are fixed so the outcome is reproducible.
/// Power: every region's combined standard error is asserted below 1% of its value,
/// so a bias of 5% or more in any region fails the test.
#[test]
fn path_and_bdpt_agree_within_noise() {
    let a = block_stats(IntegratorKind::Path, 8, 32, 64, 4);
    let b = block_stats(IntegratorKind::Bdpt, 8, 32, 64, 4);
    let mut worst = 0.0f64;
    for (i, ((ma, sa), (mb, sb))) in a.iter().zip(&b).enumerate() {
        let se = (sa * sa + sb * sb).sqrt().max(1e-9);
        let z = (ma - mb) / se;
        worst = worst.max(z.abs());
        eprintln!("region {i}: path {ma:.5}±{sa:.5} bdpt {mb:.5}±{sb:.5} z {z:.2}");
        assert!(z.abs() < 5.0, "region {i}: path {ma} ± {sa}, bdpt {mb} ± {sb}, z = {z}");
        // The test has power: the errors are small relative to the values.
        assert!(se < 0.01 * ma.max(*mb), "region {i}: standard error {se} too large to detect a 5% bias");
    }
    eprintln!("worst |z| = {worst:.2}");
}

/// The same scene rendered with 1 and with 2 worker threads gives identical images.
#[test]
fn deterministic_across_thread_counts() {
    for kind in [IntegratorKind::Path, IntegratorKind::Bdpt] {
        let scene = test_scene(kind, 4, 40, 2, 5);
        let one = render(&scene, &RenderOptions { threads: Some(1), ..Default::default() });
        let two = render(&scene, &RenderOptions { threads: Some(2), ..Default::default() });
        let three = render(&scene, &RenderOptions { threads: Some(3), ..Default::default() });
        assert!(one.image == two.image && two.image == three.image, "{kind:?}: images differ between thread counts");
        let other_seed = render(&scene, &RenderOptions { seed: Some(6), ..Default::default() });
        assert!(other_seed.image != one.image, "{kind:?}: the seed has no effect");
    }
}

/// An integrator that returns NaN or infinity for some samples: the image stays finite
/// and the bad samples are counted (and replaced by zero, not averaged in).
#[test]
fn non_finite_samples_are_dropped_and_counted() {
    use isopath_render::integrator::{render_with, CameraSample, Integrator, SplatSink};
    use isopath_render::sampler::SampleStream;
    struct Bad;
    impl Integrator for Bad {
        fn sample(&self, _: &isopath_render::Scene, cam: &CameraSample, s: &mut SampleStream, _: &mut SplatSink) -> Color {
            let u = s.next_1d();
            match cam.pixel[0] % 3 {
                0 if u < 0.5 => Color::splat(f64::NAN),
                1 if u < 0.5 => Color::new(f64::INFINITY, 1.0, 1.0),
                _ => Color::splat(1.0),
            }
        }
    }
    let scene = test_scene(IntegratorKind::Path, 2, 12, 16, 1);
    let out = render_with(&scene, &Bad, &RenderOptions::default());
    assert!(out.image.data.iter().all(|p| p.iter().all(|c| c.is_finite())));
    assert!(out.stats.nonfinite > 0 && out.stats.nonfinite < out.stats.samples);
    // Column 2 mod 3 never fails: exactly 1.
    assert_eq!(out.image.get(2, 0), [1.0, 1.0, 1.0]);
    let bad = out.stats.nonfinite as f64 / out.stats.samples as f64;
    assert!((bad - 1.0 / 3.0).abs() < 0.05, "fraction of bad samples {bad}");
}
