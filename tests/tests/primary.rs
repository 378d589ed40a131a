//! The primary boundary term against finite differences on scenes where it is the whole
//! derivative: a diffuse shape under a constant environment shades uniformly whatever
//! its position (so the interior term is zero) and is seen against that environment.

use std::sync::Arc;

use glam::DVec3;
use isopath_estimators::ParamKind;
use isopath_render::emitter::Emitter;
use isopath_render::scene::{Scene, SceneBuilder};
use isopath_render::Color;
use isopath_sdf::{ImplicitSurface, Sphere};
use isopath_tests::terms;
use isopath_tests::{check_fd, measure_fd, single_surface_scene, FdSettings};

fn against_constant_background(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let env = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Constant { radiance: Color::splat(1.0) });
    };
    single_surface_scene(surface, Color::new(0.2, 0.5, 0.8), (DVec3::new(0.0, 0.3, 3.0), DVec3::ZERO, 30.0), 24, 2, &env)
}

/// FD of a moving edge is noisy (a sample changes sides with probability ∝ h and then
/// jumps by ΔL/2h), so the comparison uses many samples; the step moves the edge by
/// under 0.1 pixel, so that the FD does not blur the derivative across pixels.
fn primary(h: f64) -> FdSettings {
    FdSettings { h, spp: 64, batches: 16, block: 3, terms: terms("primary"), ..FdSettings::default() }
}

#[test]
fn sphere_silhouette_translation_rotation_dilation() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.1, 0.0, 0.0), 0.5));
    let s = primary(5e-3);
    check_fd("sphere offset", &against_constant_background, sphere.clone(), ParamKind::Offset, &s);
    check_fd("sphere translation x", &against_constant_background, sphere.clone(), ParamKind::Translate(DVec3::X), &s);
    check_fd("sphere translation y", &against_constant_background, sphere.clone(), ParamKind::Translate(DVec3::Y), &s);
    check_fd(
        "sphere rotation",
        &against_constant_background,
        sphere,
        ParamKind::Rotate { axis: DVec3::Z, centre: DVec3::new(-0.3, 0.2, 0.0) },
        &s,
    );
}

/// Both visible-surface terms at once: a sphere lit from the side by a rectangle light,
/// in front of a dim constant background, so that moving it changes both its shading
/// (interior) and its outline (primary); no other surface, hence no shadow boundary.
fn lit_sphere(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Constant { radiance: Color::splat(0.3) });
        b.add_rectangle_light(DVec3::new(1.5, 1.0, 1.5), DVec3::ZERO, 0.4, 8.0);
    };
    single_surface_scene(surface, Color::new(0.7, 0.5, 0.3), (DVec3::new(0.0, 0.3, 3.0), DVec3::ZERO, 30.0), 24, 2, &extra)
}

#[test]
fn interior_and_primary_together() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.1, 0.0, 0.0), 0.5));
    let s = FdSettings { terms: terms("interior,primary"), ..primary(5e-3) };
    check_fd("lit sphere: translation x", &lit_sphere, sphere.clone(), ParamKind::Translate(DVec3::X), &s);
    check_fd("lit sphere: offset", &lit_sphere, sphere, ParamKind::Offset, &s);
}

/// The harness has the power to reject a wrong estimator: the primary term scaled by 0.85
/// fails on the scene where it is the whole derivative (the unscaled term passes above).
#[test]
fn a_primary_term_off_by_fifteen_percent_fails() {
    use isopath_estimators::primary::PrimaryTerm;
    use isopath_estimators::{Scaled, TermOptions};
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.1, 0.0, 0.0), 0.5));
    let scaled = Scaled { term: PrimaryTerm::with_budget(TermOptions::images().primary_budget()), factor: 0.85 };
    let s = FdSettings { terms: vec![Arc::new(scaled)], ..primary(5e-3) };
    let r = measure_fd("sphere offset, primary × 0.85", &against_constant_background, sphere, ParamKind::Offset, &s);
    assert!(!r.passes(&s), "a 15% scale error must fail the harness: {r:?}");
}
