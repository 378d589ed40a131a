//! Stress: the same scene at scales 1e-3, 1 and 1e3. Geometry, camera (position and
//! clip planes) and area lights are scaled together; radiance is invariant under a uniform
//! scaling of a scene lit by area lights and a constant environment, so images must agree
//! with the unscaled one, and the derivative along a world translation scales as 1/s
//! (rays are spawned off surfaces in proportion to the scene's size, Scene::ray_epsilon).
//! At both scales the derivative (all terms on) agrees with finite differences.

use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3};
use isopath_estimators::{derivative_image, Context, ParamKind};
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::Emitter;
use isopath_render::film::Filter;
use isopath_render::math::Transform;
use isopath_render::scene::{IntegratorSettings, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::{GridSdf, ImplicitSurface, Interp};
use isopath_tests::terms;
use isopath_tests::{check_fd, image_of, scalar_space, FdSettings};

const RES: usize = 24;

/// The translation differentiated: up and sideways, moving the shading, the outline and the shadow.
const DIR: DVec3 = DVec3::new(0.6, 0.8, 0.0);

/// A sphere (radius 0.35·s) as a 20³ cubic grid resting above a floor (y = 0), lit by a
/// square light and a dim constant environment; the camera sees the sphere's outline, its
/// shading and its shadow on the floor, so all three terms contribute.
fn sphere_grid(s: f64) -> Arc<dyn ImplicitSurface> {
    let centre = DVec3::new(0.0, 0.45, 0.0) * s;
    let to_world = DAffine3::from_scale(DVec3::splat(s)) * DAffine3::from_translation(DVec3::new(-0.5, -0.05, -0.5));
    Arc::new(GridSdf::from_fn([20; 3], Interp::Cubic, to_world, |x| (x - centre).length() - 0.35 * s))
}

fn scene(s: f64, surface: Arc<dyn ImplicitSurface>) -> Scene {
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.2, 1.0, 2.2) * s, DVec3::new(0.0, 0.3, 0.0) * s, DVec3::Y, 40.0)
        .clip(1e-2 * s, 1e4 * s)
        .film(RES, RES, Filter::Tent { radius: 1.0 })
        .sampler(16, 0)
        .integrator(IntegratorSettings { max_depth: 2, ..IntegratorSettings::default() });
    let white = b.add_bsdf(Bsdf::diffuse(Color::new(0.7, 0.6, 0.5)));
    b.add_shape(Geometry::Implicit { surface, sphere: None }, white);
    let grey = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
    let floor =
        DAffine3::from_scale_rotation_translation(DVec3::splat(2.0 * s), DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2), DVec3::ZERO);
    b.add_shape(Geometry::Rectangle(Transform::new(floor).unwrap()), grey);
    b.add_rectangle_light(DVec3::new(-1.0, 1.8, 0.2) * s, DVec3::new(0.0, 0.4, 0.0) * s, 0.25 * s, 20.0);
    b.add_emitter(Emitter::Constant { radiance: Color::splat(0.2) });
    b.build().expect("scaled scene")
}

/// Sum over the image and the share of entries that differ by more than `rel` of the
/// image's largest value.
fn compare(a: &[[f64; 3]], b: &[[f64; 3]], rel: f64) -> (f64, f64, f64) {
    let big = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let (sa, sb): (f64, f64) = (a.iter().flatten().sum(), b.iter().flatten().sum());
    let off = a.iter().flatten().zip(b.iter().flatten()).filter(|(x, y)| (*x - *y).abs() > rel * big).count();
    (sa, sb, off as f64 / (3 * a.len()) as f64)
}

fn all_finite(img: &[[f64; 3]]) -> bool {
    img.iter().flatten().all(|v| v.is_finite())
}

/// With the same seed the scaled scene takes the same random decisions, so its image and
/// its s-weighted derivative image match the unscaled ones almost everywhere; a sample
/// whose decision flips (a shadow ray grazing an edge) moves a pixel, never the sums.
fn same_as_unit_scene(s: f64) {
    let base = scene(1.0, sphere_grid(1.0));
    let space = scalar_space(ParamKind::Translate(DVec3::X));
    let deriv = |sc: &Scene, seed| derivative_image(&Context::new(sc, &space, 16, seed), &terms("all"), &|_| 1.0);
    let (img1, d1) = (image_of(&base, 3), deriv(&base, 3));
    let sc = scene(s, sphere_grid(s));
    let img = image_of(&sc, 3);
    let d = deriv(&sc, 3);
    assert!(all_finite(&img) && all_finite(&d.pixels), "scale {s}: non-finite pixels");
    assert!(d.reports.iter().all(|r| r.rejected == 0), "scale {s}: rejected samples {:?}", d.reports);
    let (a, b, off) = compare(&img1, &img, 1e-3);
    println!("scale {s}: image sum {a:.5} vs {b:.5}, {:.2}% entries off", 100.0 * off);
    assert!((a - b).abs() <= 1e-4 * a, "scale {s}: image sums {a} vs {b}");
    assert!(off < 5e-3, "scale {s}: {:.2}% of the pixels differ", 100.0 * off);
    let ds: Vec<[f64; 3]> = d.pixels.iter().map(|p| p.map(|v| v * s)).collect();
    let (a, b, off) = compare(&d1.pixels, &ds, 1e-3);
    println!("scale {s}: derivative sum {a:.5} vs s·{b:.5}, {:.2}% entries off", 100.0 * off);
    assert!((a - b).abs() <= 1e-3 * a.abs(), "scale {s}: derivative sums {a} vs {b}·(1/s)");
    assert!(off < 1e-2, "scale {s}: {:.2}% of the derivative pixels differ", 100.0 * off);
}

#[test]
fn a_huge_scene_renders_the_same_image_and_derivative() {
    same_as_unit_scene(1e3);
}

/// Fails with an absolute offset floor for spawned rays (1e-5 world units, 1% of this
/// scene): 5.4% of the image entries differed and the image was darker by 1e-3 of its sum.
#[test]
fn a_tiny_scene_renders_the_same_image_and_derivative() {
    same_as_unit_scene(1e-3);
}

fn fd_at(s: f64) {
    let build = move |surface: Arc<dyn ImplicitSurface>| scene(s, surface);
    let settings = FdSettings { h: 4e-3 * s, spp: 32, batches: 10, block: 3, terms: terms("all"), ..FdSettings::default() };
    check_fd(&format!("scale {s}: translation, all terms"), &build, sphere_grid(s), ParamKind::Translate(DIR), &settings);
}

#[test]
fn tiny_scene_derivative_matches_finite_differences() {
    fd_at(1e-3);
}

#[test]
fn huge_scene_derivative_matches_finite_differences() {
    fd_at(1e3);
}
