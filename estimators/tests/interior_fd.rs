//! The interior term against finite differences on scenes where it is the whole
//! derivative: nothing that moves has a silhouette or a shadow on screen.

use std::sync::Arc;

use glam::DVec3;
use isopath_estimators::perturb::Perturbed;
use isopath_estimators::validate::{relative_rmse, BatchStats};
use isopath_estimators::{derivative_image, Context, ParamKind, ParamSpace, Terms};
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::Emitter;
use isopath_render::film::Filter;
use isopath_render::integrator::{PathIntegrator, PathRecord};
use isopath_render::scene::{IntegratorSettings, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::{render, Color, RenderOptions};
use isopath_sdf::{Aabb, ImplicitSurface, Plane, Sphere};

/// Samples per pixel of one batch, and independent batches (seeds) per comparison.
const SPP: u32 = 16;
const BATCHES: u64 = 12;

/// A diffuse implicit surface (shape 0) seen by a camera, lit by `lights`.
fn scene(surface: Arc<dyn ImplicitSurface>, camera: (DVec3, DVec3, f64), lights: &dyn Fn(&mut SceneBuilder), max_depth: i32) -> Scene {
    let mut b = SceneBuilder::new();
    b.look_at(camera.0, camera.1, DVec3::Y, camera.2)
        .film(24, 24, Filter::Box { radius: 0.5 })
        .sampler(SPP, 7)
        .integrator(IntegratorSettings { max_depth, ..IntegratorSettings::default() });
    let diffuse = b.add_bsdf(Bsdf::diffuse(Color::new(0.8, 0.6, 0.4)));
    b.add_shape(Geometry::Implicit { surface, sphere: None }, diffuse);
    lights(&mut b);
    b.build().expect("test scene")
}

fn image_of(s: &Scene, seed: u64) -> Vec<[f64; 3]> {
    let opts = RenderOptions { seed: Some(seed), ..RenderOptions::default() };
    render(s, &opts).image.data.iter().map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]).collect()
}

/// Compare the interior derivative along `kind` with the central difference of renders
/// with the surface perturbed by ±h, over independent batches (each batch: one seed shared
/// by the derivative and both renders). The statistic is per pixel: the batch mean of
/// (derivative − FD) divided by its standard error, with a floor of 1e-3 · RMS(FD) for the
/// FD truncation and f32 rounding. Passing: mean z² < 3 and the image sums within 4σ.
fn check(build: impl Fn(Arc<dyn ImplicitSurface>) -> Scene, surface: Arc<dyn ImplicitSurface>, kind: ParamKind, h: f64) {
    let base = build(surface.clone());
    let mut space = ParamSpace::new();
    match kind {
        ParamKind::Translate(e) => space.add_translation(0, e),
        ParamKind::Rotate { axis, centre } => space.add_rotation(0, axis, centre),
        ParamKind::Offset => space.add_offset(0),
        ParamKind::GridValues => unreachable!(),
    };
    let (plus, minus) = (build(Arc::new(Perturbed::along(surface.clone(), kind, h))), build(Arc::new(Perturbed::along(surface, kind, -h))));
    let n = base.film.width * base.film.height;
    let (mut diff, mut deriv, mut fds) = (BatchStats::new(n), BatchStats::new(n), BatchStats::new(n));
    for seed in 0..BATCHES {
        let ctx = Context { scene: &base, space: &space, spp: SPP, seed };
        let d = derivative_image(&ctx, Terms { interior: true, primary: false, secondary: false }, &|_| 1.0);
        assert!(d.reports[0].ran && d.reports[0].rejected == 0);
        let (p, m) = (image_of(&plus, seed), image_of(&minus, seed));
        let fd: Vec<[f64; 3]> = p.iter().zip(&m).map(|(p, m)| std::array::from_fn(|c| (p[c] - m[c]) / (2.0 * h))).collect();
        let dd: Vec<[f64; 3]> = d.pixels.iter().zip(&fd).map(|(a, b)| std::array::from_fn(|c| a[c] - b[c])).collect();
        diff.push(&dd);
        deriv.push(&d.pixels);
        fds.push(&fd);
    }
    let rms_fd = (fds.mean().iter().map(|p| p.iter().map(|v| v * v).sum::<f64>()).sum::<f64>() / (3 * n) as f64).sqrt();
    let floor = 1e-3 * rms_fd;
    let se = diff.standard_error();
    let z2: f64 = diff.mean().iter().zip(&se).map(|(m, s)| (0..3).map(|c| m[c] * m[c] / (s[c] * s[c] + floor * floor)).sum::<f64>()).sum::<f64>() / (3 * n) as f64;
    let (ds, dse) = diff.sum_with_error();
    let (sa, sf) = (deriv.sum_with_error().0, fds.sum_with_error().0);
    let err = relative_rmse(deriv.mean(), fds.mean());
    println!("{kind:?}: mean z² {z2:.2}, image sum {sa:.4} vs FD {sf:.4} (difference {ds:.4} ± {dse:.4}), relative RMSE {err:.4}");
    assert!(sf.abs() > 1e-3, "the test scene must have a derivative");
    assert!(z2 < 3.0, "{kind:?}: per-pixel mean z² = {z2}");
    assert!(ds.abs() < 4.0 * dse + 1e-3 * sf.abs(), "{kind:?}: image sums differ by {ds} ± {dse}");
}

fn plane_under_point_light(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let light = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Point { position: DVec3::new(0.3, 1.0, 0.2), intensity: Color::splat(2.0) });
    };
    scene(surface, (DVec3::new(0.0, 2.0, 0.05), DVec3::ZERO, 30.0), &light, 2)
}

fn plane() -> Arc<dyn ImplicitSurface> {
    Arc::new(Plane::new(DVec3::Y, 0.0, Aabb::new(DVec3::new(-3.0, -0.01, -3.0), DVec3::new(3.0, 0.01, 3.0))))
}

#[test]
fn plane_moving_under_a_point_light() {
    // Only shading changes (distance and angle to the light): no silhouette in view.
    check(plane_under_point_light, plane(), ParamKind::Offset, 1e-3);
    check(plane_under_point_light, plane(), ParamKind::Translate(DVec3::new(0.3, 1.0, -0.2).normalize()), 1e-3);
    check(plane_under_point_light, plane(), ParamKind::Rotate { axis: DVec3::X, centre: DVec3::ZERO }, 1e-3);
}

fn sphere_filling_the_view(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let lights = |b: &mut SceneBuilder| {
        let black = b.add_bsdf(Bsdf::diffuse(Color::splat(0.0)));
        let t = isopath_render::scene::look_at(DVec3::new(0.8, 1.5, 1.6), DVec3::ZERO, DVec3::Y).unwrap();
        let t = t.after(&isopath_render::math::Transform::new(glam::DAffine3::from_scale(DVec3::splat(0.4))).unwrap());
        let id = b.add_shape(Geometry::Rectangle(t), black);
        b.area_light(id, Color::splat(6.0));
    };
    // Camera 1.2 from the centre of a radius-0.5 sphere: its angular radius (24.6°)
    // exceeds the 15° half field of view, so every pixel sees the sphere.
    scene(surface, (DVec3::new(0.0, 0.3, 1.2), DVec3::ZERO, 30.0), &lights, 2)
}

#[test]
fn sphere_moving_under_an_area_light() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::ZERO, 0.5));
    // A larger step: with common random numbers, a BSDF-sampled ray that crosses the
    // light's edge makes an FD spike of size ΔL/2h with probability ∝ h, so FD variance
    // falls as 1/h, while the truncation error (∝ h²) stays far below the noise.
    check(sphere_filling_the_view, sphere.clone(), ParamKind::Offset, 1e-2);
    check(sphere_filling_the_view, sphere, ParamKind::Translate(DVec3::X), 1e-2);
}

#[test]
fn replayed_paths_equal_the_forward_estimate() {
    // Depth 4 with a floor: NEE, BSDF-sampled emission hits, several bounces.
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::ZERO, 0.5));
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.0, 1.0, 2.5), DVec3::ZERO, DVec3::Y, 40.0).film(16, 16, Filter::Box { radius: 0.5 }).sampler(8, 3);
    b.integrator(IntegratorSettings { max_depth: 4, ..IntegratorSettings::default() });
    let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.7)));
    b.add_shape(Geometry::Implicit { surface: sphere, sphere: None }, white);
    let floor_t = isopath_render::math::Transform::new(glam::DAffine3::from_scale_rotation_translation(
        DVec3::splat(3.0),
        glam::DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
        DVec3::new(0.0, -0.5, 0.0),
    ))
    .unwrap();
    b.add_shape(Geometry::Rectangle(floor_t), white);
    let lt = isopath_render::scene::look_at(DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, DVec3::Z).unwrap();
    let light = b.add_shape(Geometry::Rectangle(lt), white);
    b.area_light(light, Color::splat(4.0));
    let scene = b.build().unwrap();
    let mut space = ParamSpace::new();
    space.add_offset(0);
    let integ = PathIntegrator::from_settings(&scene.integrator);
    let mut rec = PathRecord::new();
    let mut scratch = isopath_estimators::interior::InteriorScratch::default();
    let mut replayed = 0;
    for pixel in 0..256u64 {
        for s in 0..8 {
            let mut stream = isopath_render::sampler::SampleStream::new(3, pixel, s, 0);
            let cam = isopath_render::integrator::generate_camera_sample(&scene, (pixel % 16) as u32, (pixel / 16) as u32, &mut stream);
            let l = integ.trace(&scene, &cam, &mut stream, &mut rec);
            let tape = isopath_autodiff::Tape::new();
            if let Some(rgb) = isopath_estimators::interior::replay_path(&tape, &scene, &space, &rec, &mut scratch) {
                replayed += 1;
                for (c, v) in [l.r, l.g, l.b].into_iter().enumerate() {
                    // Directions are rebuilt from vertex to vertex, while the forward
                    // pass used rays offset from the surface by 1e-5·(1 + |p|): agreement
                    // to that order, not to rounding.
                    assert!((rgb[c].val() - v).abs() <= 2e-4 * (1.0 + v.abs()), "pixel {pixel}: replay {} vs forward {v}", rgb[c].val());
                }
            }
        }
    }
    assert!(replayed > 300, "only {replayed} paths touched the sphere");
}
