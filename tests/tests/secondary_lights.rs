//! The secondary boundary term for delta lights (point, spot, directional: the
//! terminator-curve segments of docs/math.md (M34)) against finite differences: a sphere
//! out of the camera's view casts a hard shadow on a floor, so the shadow's motion is the
//! whole derivative.

use std::sync::Arc;

use glam::{DAffine3, DVec3};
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
            b.add_horizontal_square(0.0, 2.0, true, floor);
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

/// A one-sided disk light (radius 0.3) above the sphere, facing down, or an analytic
/// sphere light (radius 0.15): area lights that the tangent plane cuts in a chord or a
/// disk (NEE of docs/math.md (M27), (M35)).
fn disk_light(b: &mut SceneBuilder) {
    let black = b.add_bsdf(Bsdf::diffuse(Color::splat(0.0)));
    let t = look_at(DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, DVec3::Z).unwrap();
    let t = t.after(&Transform::new(DAffine3::from_scale(DVec3::splat(0.3))).unwrap());
    let id = b.add_shape(Geometry::Disk(t), black);
    b.area_light(id, Color::splat(20.0));
}

fn sphere_light(b: &mut SceneBuilder) {
    let black = b.add_bsdf(Bsdf::diffuse(Color::splat(0.0)));
    let (c, r) = (DVec3::new(0.1, 2.0, 0.1), 0.15);
    let id = b.add_shape(Geometry::Implicit { surface: Arc::new(Sphere::new(c, r)), sphere: Some((c, r)) }, black);
    b.area_light(id, Color::splat(25.0));
}

/// The disk light as a triangle mesh of 300 triangles (a fan facing down): more than a
/// grazing point's tangent plane could afford to cut one by one without the mesh's
/// hierarchy.
fn mesh_disk_light(b: &mut SceneBuilder) {
    let black = b.add_bsdf(Bsdf::diffuse(Color::splat(0.0)));
    let n = 300u32;
    let mut positions = vec![DVec3::new(0.0, 2.0, 0.0)];
    positions.extend((0..n).map(|i| {
        let a = std::f64::consts::TAU * i as f64 / n as f64;
        DVec3::new(0.3 * a.cos(), 2.0, 0.3 * a.sin())
    }));
    let triangles = (0..n).map(|i| [0, 1 + i, 1 + (i + 1) % n]).collect();
    let data = isopath_render::mesh::MeshData { positions, triangles, ..Default::default() };
    let mesh = isopath_render::mesh::Mesh::new(data, &Transform::default(), true).unwrap();
    assert!(mesh.face_normal(0).y < -0.99, "the fan faces down");
    let id = b.add_shape(Geometry::Mesh(Arc::new(mesh)), black);
    b.area_light(id, Color::splat(20.0));
}

fn area_lit(light: fn(&mut SceneBuilder)) -> impl Fn(Arc<dyn ImplicitSurface>) -> Scene {
    move |surface| {
        let extra = move |b: &mut SceneBuilder| {
            let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
            b.add_horizontal_square(0.0, 2.0, true, floor);
            light(b);
        };
        single_surface_scene(surface, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, 0.1), 40.0), 24, 2, &extra)
    }
}

#[test]
fn disk_and_sphere_light_shadows_translation() {
    let s = secondary(5e-3);
    check_fd("disk light: translation x", &area_lit(disk_light), ball(), ParamKind::Translate(DVec3::X), &s);
    check_fd("sphere light: translation x", &area_lit(sphere_light), ball(), ParamKind::Translate(DVec3::X), &s);
    check_fd("300-triangle mesh light: translation x", &area_lit(mesh_disk_light), ball(), ParamKind::Translate(DVec3::X), &s);
}

/// NEE to a disk, sphere or 300-triangle mesh light only changes the variance: with and
/// without it the secondary term's image sums agree within their errors, and NEE's error
/// is smaller.
#[test]
fn area_light_nee_lowers_the_variance() {
    use isopath_estimators::validate::fd::scalar_space;
    use isopath_estimators::{derivative_image, Budget, Context};
    for light in [disk_light as fn(&mut SceneBuilder), sphere_light, mesh_disk_light] {
        let scene = area_lit(light)(ball());
        let space = scalar_space(ParamKind::Translate(DVec3::X));
        let stats = |nee_fraction: f64| {
            let terms: isopath_estimators::TermList =
                vec![Arc::new(SecondaryTerm { budget: Budget::PerPixel(16.0), nee_fraction, ..SecondaryTerm::default() })];
            let v: Vec<f64> = (0..8)
                .map(|seed| {
                    let ctx = Context::new(&scene, &space, 16, seed);
                    derivative_image(&ctx, &terms, &|_| 1.0).pixels.iter().map(|p| p[0] + p[1] + p[2]).sum()
                })
                .collect();
            let m = v.iter().sum::<f64>() / v.len() as f64;
            let se = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() * (v.len() - 1)) as f64).sqrt();
            (m, se)
        };
        let (m_nee, se_nee) = stats(0.5);
        let (m_uni, se_uni) = stats(0.0);
        println!("image sums: NEE {m_nee} ± {se_nee}, uniform {m_uni} ± {se_uni}");
        assert!((m_nee - m_uni).abs() < 4.0 * se_nee.hypot(se_uni), "NEE {m_nee} ± {se_nee} vs uniform {m_uni} ± {se_uni}");
        assert!(se_nee < 0.7 * se_uni, "NEE should lower the error: {se_nee} vs {se_uni}");
    }
}

/// A light at the camera's pinhole (the optimizer's headlight) hides each shadow it casts
/// behind the occluder that casts it: with direct light only the secondary term has
/// nothing to add and is skipped, and the primary and interior terms alone match the
/// finite difference of a sphere in full view.
#[test]
fn a_light_at_the_pinhole_casts_no_visible_shadow() {
    let eye = DVec3::new(0.0, 0.6, -1.6);
    let headlight = Emitter::Point { position: eye, intensity: Color::splat(4.0) };
    let scene_of = lit_by(headlight);
    let ball: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 0.35, 0.0), 0.3));
    let scene = scene_of(ball.clone());
    let mut space = isopath_estimators::ParamSpace::new();
    space.add_translation(0, DVec3::X);
    let ctx = isopath_estimators::Context::new(&scene, &space, 4, 0);
    assert!(SecondaryTerm::default().prepare_secondary(&ctx).is_none(), "the headlight's shadow term must be skipped");
    let mut off_axis = scene_of(ball.clone());
    if let Some(Emitter::Point { position, .. }) = off_axis.emitters.last_mut() {
        *position += DVec3::new(0.3, 0.0, 0.0);
    }
    let ctx = isopath_estimators::Context::new(&off_axis, &space, 4, 0);
    assert!(SecondaryTerm::default().prepare_secondary(&ctx).is_some(), "a light beside the camera casts visible shadows");
    let s = FdSettings { h: 2e-3, spp: 64, batches: 16, block: 3, terms: terms("all"), ..FdSettings::default() };
    check_fd("headlight: translation x", &scene_of, ball, ParamKind::Translate(DVec3::X), &s);
}
