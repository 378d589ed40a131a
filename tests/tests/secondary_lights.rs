//! The secondary boundary term for delta lights (point, spot, directional: the
//! terminator-curve segments of docs/math.md (M34)) against finite differences: a sphere
//! out of the camera's view casts a hard shadow on a floor, so the shadow's motion is the
//! whole derivative.

use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3};
use isopath_estimators::secondary::SecondaryTerm;
use isopath_estimators::ParamKind;
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::{Emitter, SpotLight};
use isopath_render::math::Transform;
use isopath_render::scene::{look_at, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::{ImplicitSurface, Sphere};
use isopath_tests::terms;
use isopath_tests::{check_fd, measure_fd, single_surface_scene, FdSettings};

/// A rectangle floor (y = 0) lit by `light` alone, the shape above it out of view, direct
/// lighting only.
fn lit_by(light: Emitter) -> impl Fn(Arc<dyn ImplicitSurface>) -> Scene {
    move |surface| {
        let light = light.clone();
        let extra = move |b: &mut SceneBuilder| {
            let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
            let t = Transform::new(DAffine3::from_scale_rotation_translation(
                DVec3::splat(2.0),
                DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
                DVec3::ZERO,
            ))
            .unwrap();
            b.add_shape(Geometry::Rectangle(t), floor);
            b.add_emitter(light.clone());
        };
        single_surface_scene(surface, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, 0.1), 40.0), 24, 2, &extra)
    }
}

fn point() -> Emitter {
    Emitter::Point { position: DVec3::new(0.1, 2.0, 0.1), intensity: Color::splat(7.0) }
}

fn ball() -> Arc<dyn ImplicitSurface> {
    Arc::new(Sphere::new(DVec3::new(0.05, 1.2, 0.0), 0.3))
}

fn secondary(h: f64) -> FdSettings {
    FdSettings { h, spp: 64, batches: 16, block: 3, terms: terms("secondary"), ..FdSettings::default() }
}

#[test]
fn point_light_hard_shadow_translation() {
    let s = secondary(2e-3);
    check_fd("point light: translation x", &lit_by(point()), ball(), ParamKind::Translate(DVec3::X), &s);
    check_fd("point light: translation toward the light", &lit_by(point()), ball(), ParamKind::Translate(DVec3::Y), &s);
}

/// A spot above the sphere, aimed past it so that the shadow lies across the falloff
/// between the beam (15°) and the cutoff (40°).
#[test]
fn spot_light_shadow_translation() {
    let t = look_at(DVec3::new(-0.3, 2.0, 0.1), DVec3::new(0.4, 0.0, 0.0), DVec3::Z).unwrap();
    let spot = Emitter::Spot(SpotLight::new(&t, Color::splat(8.0), 40.0, 15.0).unwrap());
    check_fd("spot light: translation x", &lit_by(spot), ball(), ParamKind::Translate(DVec3::X), &secondary(2e-3));
}

#[test]
fn directional_light_shadow_translation_and_offset() {
    let sun = Emitter::Directional { direction: DVec3::new(0.3, -1.0, 0.2).normalize(), irradiance: Color::splat(1.8) };
    let s = secondary(2e-3);
    check_fd("directional light: translation z", &lit_by(sun.clone()), ball(), ParamKind::Translate(DVec3::Z), &s);
    check_fd("directional light: offset", &lit_by(sun), ball(), ParamKind::Offset, &s);
}

/// Without the terminator-curve segments the secondary term misses the whole hard shadow
/// of a delta light, and the harness rejects it.
#[test]
fn a_secondary_term_without_delta_light_curves_fails() {
    let budget = isopath_estimators::TermOptions::images().secondary_budget();
    let t: isopath_estimators::TermList = vec![Arc::new(SecondaryTerm { budget, delta_lights: false, ..SecondaryTerm::default() })];
    let s = FdSettings { terms: t, ..secondary(2e-3) };
    let r = measure_fd("point light, no curves", &lit_by(point()), ball(), ParamKind::Translate(DVec3::X), &s);
    assert!(!r.passes(&s), "dropping the delta-light curves must fail the harness: {r:?}");
}
