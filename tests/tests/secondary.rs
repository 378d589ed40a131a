//! The secondary boundary term against finite differences on scenes where it is the whole
//! derivative: the camera sees only a floor with the moving shape's shadow.

use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3};
use isopath_estimators::{ParamKind, Terms};
use isopath_render::bsdf::Bsdf;
use isopath_render::math::Transform;
use isopath_render::scene::{Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::{ImplicitSurface, Sphere};
use isopath_tests::{check_fd, rectangle_light, single_surface_scene, FdSettings};

/// A floor (y = 0), a square light above it facing down, the shape between them out of
/// the camera's view, direct lighting only: the shape changes the image only through its
/// shadow.
fn shadow_scene(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        let t = Transform::new(DAffine3::from_scale_rotation_translation(
            DVec3::splat(2.0),
            DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
            DVec3::ZERO,
        ))
        .unwrap();
        b.add_shape(Geometry::Rectangle(t), floor);
        rectangle_light(b, DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, 0.3, 20.0);
    };
    single_surface_scene(surface, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, 0.1), 40.0), 24, 2, &extra)
}

fn secondary(h: f64) -> FdSettings {
    FdSettings { h, spp: 64, batches: 16, block: 3, terms: Terms { interior: false, primary: false, secondary: true }, ..FdSettings::default() }
}

#[test]
fn sphere_shadow_translation_rotation_dilation() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.2, 0.0), 0.3));
    let s = secondary(5e-3);
    check_fd("shadow: offset", &shadow_scene, sphere.clone(), ParamKind::Offset, s);
    check_fd("shadow: translation x", &shadow_scene, sphere.clone(), ParamKind::Translate(DVec3::X), s);
    check_fd("shadow: translation toward the light", &shadow_scene, sphere.clone(), ParamKind::Translate(DVec3::Y), s);
    check_fd(
        "shadow: rotation",
        &shadow_scene,
        sphere,
        ParamKind::Rotate { axis: DVec3::Z, centre: DVec3::new(0.4, 1.0, 0.0) },
        s,
    );
}

/// A static sphere shadows an implicit floor that moves along its normal: the boundary
/// lies on the static sphere (V_B = 0) and only the detector endpoint moves (the lever-arm
/// term of V_eff), plus the interior term from the floor's changing distance to the light.
fn moving_receiver_scene(floor: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        let ball: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.2, 0.0), 0.3));
        b.add_shape(Geometry::Implicit { surface: ball, sphere: None }, white);
        rectangle_light(b, DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, 0.3, 20.0);
    };
    // Looking down steeply enough that the floor's far edge (at 8) stays off screen: an
    // open surface's rim is a boundary of its own, which this test is not about.
    single_surface_scene(floor, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, -0.3), 40.0), 24, 2, &extra)
}

#[test]
fn moving_receiver_under_a_static_occluder() {
    let floor: Arc<dyn ImplicitSurface> =
        Arc::new(isopath_sdf::Plane::new(DVec3::Y, 0.0, isopath_sdf::Aabb::new(DVec3::new(-8.0, -0.05, -8.0), DVec3::new(8.0, 0.05, 8.0))));
    let s = FdSettings { terms: Terms { interior: true, primary: false, secondary: true }, ..secondary(5e-3) };
    check_fd("moving receiver", &moving_receiver_scene, floor, ParamKind::Offset, s);
}
