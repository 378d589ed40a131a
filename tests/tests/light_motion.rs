//! Translating a point or spot light: the floor's shading follows through the interior
//! term's connections to the moved light, and the shadow of a sphere out of the camera's
//! view moves through the secondary term's terminator curves, whose source endpoint
//! moves (the −(d/(s+d)) n_B·ẋ_S term of V_eff). Each against finite differences, then
//! each term alone fails where the other carries the derivative. A spot's rotation has
//! the interior term alone.

use std::sync::Arc;

use glam::DVec3;
use isopath_estimators::spec::ParamSpec;
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::{Emitter, SpotLight};
use isopath_render::math::Transform;
use isopath_render::scene::{look_at, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::Sphere;
use isopath_tests::{check_spec_fd, compare, single_surface_scene, terms, FdSettings};

/// A floor (y = 0) lit by `light` (id "lamp") alone, a sphere above it out of view,
/// direct lighting only.
fn lit_by(light: Emitter) -> Scene {
    let extra = move |b: &mut SceneBuilder| {
        let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        b.add_horizontal_square(0.0, 2.0, true, floor);
        let k = b.add_emitter(light.clone());
        b.name_emitter(k, "lamp");
    };
    let ball = Arc::new(Sphere::new(DVec3::new(0.05, 1.2, 0.0), 0.3));
    single_surface_scene(ball, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, 0.1), 40.0), 24, 2, &extra)
}

fn point() -> Emitter {
    Emitter::Point { position: DVec3::new(0.1, 2.0, 0.1), intensity: Color::splat(7.0) }
}

fn spot() -> Emitter {
    let t = look_at(DVec3::new(-0.3, 2.0, 0.1), DVec3::new(0.4, 0.0, 0.0), DVec3::Z).unwrap();
    Emitter::Spot(SpotLight::new(&t, Color::splat(8.0), 40.0, 15.0).unwrap())
}

fn settings(list: &str) -> FdSettings {
    FdSettings { h: 2e-3, spp: 64, batches: 16, block: 3, terms: terms(list), ..FdSettings::default() }
}

/// Along y and z the point light's derivative has a small image sum (the shadow's and
/// the shading's parts of opposite signs), so the reference needs more samples than the
/// spot's to show it beyond 5σ.
#[test]
fn a_translated_point_light_matches_fd() {
    let scene = lit_by(point());
    for spec in ["light:lamp:translate:y", "light:lamp:translate:z"] {
        check_spec_fd(spec, &scene, &ParamSpec::parse(spec, &scene).unwrap(), &FdSettings { spp: 256, ..settings("all") });
    }
}

#[test]
fn a_translated_spot_light_matches_fd() {
    let scene = lit_by(spot());
    let spec = "light:lamp:translate:x";
    check_spec_fd(spec, &scene, &ParamSpec::parse(spec, &scene).unwrap(), &settings("all"));
}

/// Neither term alone is the derivative: the interior misses the shadow's edge, the
/// secondary term the shading.
#[test]
fn each_term_alone_misses_part_of_it() {
    let scene = lit_by(point());
    let spec = ParamSpec::parse("light:lamp:translate:x", &scene).unwrap();
    let (space, selected) = spec.space(&scene);
    let dir = move |k: u32| if selected.contains(&k) { 1.0 } else { 0.0 };
    let (plus, minus) = (spec.perturbed_scene(&scene, 2e-3), spec.perturbed_scene(&scene, -2e-3));
    for list in ["interior", "secondary"] {
        let s = settings(list);
        let r = compare(&scene, &space, &dir, &plus, &minus, &s);
        println!("{list} alone: z² mean {:.2}, sums {:.4} vs FD {:.4}", r.mean_z2, r.sum, r.fd_sum);
        assert!(!r.passes(&s), "{list} alone should not pass");
    }
}

/// A spot turned about axes through its position: its falloff sweeps the floor, no
/// shadow moves (the light stays where it is) and the falloff has no edge (it is
/// continuous at the cutoff), so the interior term is the whole derivative and the
/// secondary term is not prepared.
#[test]
fn a_rotated_spot_matches_fd_with_the_interior_term_alone() {
    let scene = lit_by(spot());
    for spec in ["light:lamp:rotate:z", "light:lamp:rotate:x"] {
        let parsed = ParamSpec::parse(spec, &scene).unwrap();
        check_spec_fd(spec, &scene, &parsed, &FdSettings { h: 1e-3, ..settings("all") });
        let (space, selected) = parsed.space(&scene);
        let dir = move |k: u32| if selected.contains(&k) { 1.0 } else { 0.0 };
        let d = isopath_estimators::derivative_image(&isopath_estimators::Context::new(&scene, &space, 2, 1), &terms("all"), &dir);
        let ran: Vec<&str> = d.reports.iter().filter(|r| r.ran).map(|r| r.name.as_str()).collect();
        assert_eq!(ran, ["interior"], "{spec}");
    }
}

/// A cube's shadow moves with the light: the secondary term's terminator edges (docs/math.md
/// (M61)) carry it, since a cube has no implicit terminator curve.
#[test]
fn a_mesh_primitive_shadow_follows_a_translated_light() {
    let extra = |b: &mut SceneBuilder| {
        let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        b.add_horizontal_square(0.0, 2.0, true, floor);
        let t = glam::DAffine3::from_scale_rotation_translation(
            DVec3::splat(0.2),
            glam::DQuat::from_rotation_y(0.6),
            DVec3::new(0.05, 1.1, 0.0),
        );
        b.add_shape(Geometry::Cube(Transform::new(t).unwrap()), floor);
        let k = b.add_emitter(point());
        b.name_emitter(k, "lamp");
    };
    // The implicit shape of the harness sits under the floor, out of every light path.
    let hidden = Arc::new(Sphere::new(DVec3::new(0.0, -5.0, 0.0), 0.3));
    let scene =
        single_surface_scene(hidden, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, 0.1), 40.0), 24, 2, &extra);
    let spec = "light:lamp:translate:x";
    check_spec_fd(spec, &scene, &ParamSpec::parse(spec, &scene).unwrap(), &settings("all"));
}

#[test]
fn lights_that_cannot_move_are_refused_by_name() {
    let scene = lit_by(point());
    let err = |s: &str| ParamSpec::parse(s, &scene).err().unwrap_or_else(|| panic!("{s} should be refused"));
    assert!(err("light:nowhere:translate:x").contains("no emitter with id 'nowhere'"));
    assert!(err("light:lamp:spin:x").contains("light:ID:translate:x|y|z"));
    assert!(err("light:lamp:rotate:x").contains("a rotation changes nothing"));
    assert!(err("light:lamp:translate:w").contains("unknown axis"));
    let mut bdpt = scene.clone();
    bdpt.set_integrator(isopath_render::scene::IntegratorKind::Bdpt);
    let spec = ParamSpec::parse("light:lamp:translate:x", &bdpt).unwrap();
    assert!(spec.check_differentiable(&bdpt).unwrap_err().contains("path integrator only"));
}
