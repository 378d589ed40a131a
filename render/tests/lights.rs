//! Delta lights against closed forms, and emitter selection by power.

mod common;

use std::f64::consts::PI;

use common::*;
use glam::{DAffine3, DVec3};
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::{Emitter, SpotLight};
use isopath_render::film::Filter;
use isopath_render::scene::{look_at, IntegratorKind};
use isopath_render::shape::Geometry;
use isopath_render::{render, Color, Image, RenderOptions, Scene, SceneBuilder};

/// A diffuse floor of albedo `rho` seen at the origin through a very narrow field of view,
/// lit by `light` alone.
fn floor_under(light: Emitter, kind: IntegratorKind, rho: f64) -> Scene {
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(3.0, 0.0, 1.0), DVec3::ZERO, DVec3::Z, 0.1);
    b.film(8, 8, Filter::Box { radius: 0.5 });
    b.sampler(64, 5);
    b.integrator(settings(kind, 2));
    let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(rho)));
    b.add_shape(Geometry::Rectangle(t(DAffine3::from_scale(DVec3::new(5.0, 5.0, 1.0)))), floor);
    b.add_emitter(light);
    b.build().unwrap()
}

/// Radiance of the floor at the origin: ρ/π · E cos θ (directional), ρ/π · I cos θ / r²
/// (point), ρ/π · I f(θ) cos θ / r² (spot, f of the angle off its axis), by every
/// integrator.
#[test]
fn delta_lights_on_a_diffuse_floor_match_closed_forms() {
    let rho = 0.6;
    let d = DVec3::new(0.3, -0.2, -1.0).normalize();
    let p = DVec3::new(0.2, 0.1, 0.8);
    // A spot above (0.5, 0, 0) looking straight down: the origin is 26.57° off its axis,
    // inside the falloff between beam 20° and cutoff 35°, f = (35 − 26.57)/15.
    let spot_at = DVec3::new(0.5, 0.0, 1.0);
    let spot_t = look_at(spot_at, DVec3::new(0.5, 0.0, 0.0), DVec3::X).unwrap();
    let spot = SpotLight::new(&spot_t, Color::splat(3.0), 35.0, 20.0).unwrap();
    let off_axis = 0.5f64.atan().to_degrees();
    let f = (35.0 - off_axis) / 15.0;
    let cases = [
        ("directional", Emitter::Directional { direction: d, irradiance: Color::splat(2.0) }, rho / PI * 2.0 * -d.z),
        ("point", Emitter::Point { position: p, intensity: Color::splat(1.5) }, rho / PI * 1.5 * (p.z / p.length()) / p.length_squared()),
        ("spot", Emitter::Spot(spot), rho / PI * 3.0 * f * (1.0 / spot_at.length()) / spot_at.length_squared()),
    ];
    for (name, light, expected) in cases {
        for kind in [IntegratorKind::Direct, IntegratorKind::Path, IntegratorKind::Bdpt] {
            let m = render(&floor_under(light.clone(), kind, rho), &RenderOptions::default()).image.mean()[0];
            eprintln!("{name} {kind:?}: {m} expected {expected}");
            assert!((m - expected).abs() < 0.01 * expected, "{name} {kind:?}: {m} vs closed form {expected}");
        }
    }
}

/// A sphere on a floor under a bright area light and a faint point light (powers ≈ 32:1).
fn two_lights(seed: u64, uniform: bool) -> Scene {
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.0, -2.5, 1.2), DVec3::new(0.0, 0.0, 0.3), DVec3::Z, 40.0);
    b.film(24, 24, Filter::Box { radius: 0.5 });
    b.sampler(16, seed);
    b.integrator(settings(IntegratorKind::Path, 2));
    let grey = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
    b.add_shape(Geometry::Rectangle(t(DAffine3::from_scale(DVec3::new(2.0, 2.0, 1.0)))), grey);
    b.add_shape(implicit_sphere(DVec3::new(0.0, 0.0, 0.3), 0.3), grey);
    let black = b.add_bsdf(Bsdf::diffuse(Color::zero()));
    let l = b.add_shape(down_light(0.4, 0.4, 1.6), black);
    b.area_light(l, Color::splat(10.0));
    b.add_emitter(Emitter::Point { position: DVec3::new(-0.8, -0.6, 1.4), intensity: Color::splat(0.05) });
    let mut scene = b.build().unwrap();
    if uniform {
        scene.select_emitters_uniformly();
    }
    scene
}

fn mean_and_noise(a: &Image, b: &Image) -> (f64, f64) {
    let n = a.data.len() as f64;
    let mean = (a.mean()[0] + b.mean()[0]) * 0.5;
    // Var(pixel) ≈ ½ E[(a − b)²] for two independent renders.
    let var = a.data.iter().zip(&b.data).map(|(x, y)| ((x[0] - y[0]) as f64).powi(2)).sum::<f64>() / (2.0 * n);
    (mean, var)
}

/// Picking emitters by power leaves the image's expectation alone and, with lights of
/// very different power, lowers its noise.
#[test]
fn power_selection_keeps_the_mean_and_lowers_the_variance() {
    let scene = two_lights(0, false);
    assert!(scene.emitter_pick_pdf(0) > 0.95, "the area light should get most samples: {}", scene.emitter_pick_pdf(0));
    let run = |uniform: bool| {
        let a = render(&two_lights(11, uniform), &RenderOptions::default()).image;
        let b = render(&two_lights(23, uniform), &RenderOptions::default()).image;
        mean_and_noise(&a, &b)
    };
    let (m_power, v_power) = run(false);
    let (m_uniform, v_uniform) = run(true);
    eprintln!("mean {m_power} (power) {m_uniform} (uniform); pixel variance {v_power} (power) {v_uniform} (uniform)");
    assert!((m_power - m_uniform).abs() < 0.02 * m_uniform, "means differ: {m_power} vs {m_uniform}");
    assert!(v_power < 0.8 * v_uniform, "power selection should lower the variance: {v_power} vs {v_uniform}");
}
