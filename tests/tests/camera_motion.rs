//! Moving the camera: every surface point seen through a pixel slides along its camera
//! ray (the interior term, with the first vertex on the moving ray) and every silhouette
//! and crease in view moves across the film (the primary term: implicit silhouettes by
//! range analysis, the edges of meshes, cubes, disks and rectangles by edge sampling).
//! The shadows seen in the image slide too: the secondary term with the detector
//! endpoint on the moving camera ray, for implicit occluders and for the edges of meshes
//! and primitives alike. Each against finite differences of renders from the moved
//! camera; without any one of the three terms the derivative fails.

use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3};
use isopath_estimators::spec::ParamSpec;
use isopath_render::bsdf::{Bsdf, BsdfModel, SmoothConductor};
use isopath_render::emitter::{Emitter, EnvMap};
use isopath_render::math::Transform;
use isopath_render::mesh::{Mesh, MeshData};
use isopath_render::scene::{IntegratorKind, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::Sphere;
use isopath_tests::{check_spec_fd, compare, single_surface_scene, terms, FdSettings};

fn placed(scale: DVec3, rotation: DQuat, at: DVec3) -> Transform {
    Transform::new(DAffine3::from_scale_rotation_translation(scale, rotation, at)).unwrap()
}

/// A tetrahedron: four flat faces, six creases.
fn tetrahedron(at: DVec3, size: f64) -> Mesh {
    let positions = vec![DVec3::new(1.0, 1.0, 1.0), DVec3::new(1.0, -1.0, -1.0), DVec3::new(-1.0, 1.0, -1.0), DVec3::new(-1.0, -1.0, 1.0)];
    let data = MeshData { positions, triangles: vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]], ..MeshData::default() };
    Mesh::new(data, &placed(DVec3::splat(size), DQuat::from_rotation_y(0.4), at), true).unwrap()
}

/// A smooth-shaded UV sphere of `rings` × 2·`rings` quads: its silhouette runs along
/// mesh edges and its shading normal varies over each triangle.
fn smooth_ball(at: DVec3, radius: f64, rings: u32) -> Mesh {
    let segments = 2 * rings;
    let mut data = MeshData::default();
    for i in 0..=rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            let n = DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            data.positions.push(n);
            data.normals.push(n);
        }
    }
    let index = |i: u32, j: u32| i * segments + j % segments;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (index(i, j), index(i, j + 1), index(i + 1, j), index(i + 1, j + 1));
            if i > 0 {
                data.triangles.push([a, b, c]);
            }
            if i + 1 < rings {
                data.triangles.push([b, d, c]);
            }
        }
    }
    Mesh::new(data, &placed(DVec3::splat(radius), DQuat::IDENTITY, at), false).unwrap()
}

/// A static implicit sphere beside a cube, a flat tetrahedron, a disk and a smooth mesh
/// ball, on a floor rectangle whose far edge is in view; a point light, and `background`.
fn mixed(background: Option<Emitter>) -> Scene {
    mixed_of(background, 0xff)
}

fn mixed_of(background: Option<Emitter>, parts: u32) -> Scene {
    let extra = move |b: &mut SceneBuilder| {
        let grey = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        let red = b.add_bsdf(Bsdf::diffuse(Color::new(0.7, 0.2, 0.1)));
        let blue = b.add_bsdf(Bsdf::diffuse(Color::new(0.1, 0.3, 0.8)));
        if parts & 1 != 0 {
            b.add_horizontal_square(0.0, 1.2, true, grey);
        }
        if parts & 2 != 0 {
            b.add_shape(Geometry::Cube(placed(DVec3::splat(0.17), DQuat::from_rotation_y(0.5), DVec3::new(0.5, 0.17, 0.1))), red);
        }
        if parts & 4 != 0 {
            b.add_shape(Geometry::Mesh(Arc::new(tetrahedron(DVec3::new(-0.1, 0.2, -0.45), 0.14))), blue);
        }
        if parts & 8 != 0 {
            b.add_shape(Geometry::Mesh(Arc::new(smooth_ball(DVec3::new(0.25, 0.2, -0.55), 0.18, 20))), grey);
        }
        if parts & 16 != 0 {
            let disk = placed(DVec3::splat(0.15), DQuat::from_rotation_x(-0.9), DVec3::new(0.05, 0.55, -0.15));
            b.add_shape(Geometry::Disk(disk), red);
        }
        let k = b.add_emitter(Emitter::Point { position: DVec3::new(0.3, 2.0, 0.6), intensity: Color::splat(6.0) });
        b.name_emitter(k, "lamp");
        if let Some(bg) = background.clone() {
            b.add_emitter(bg);
        }
    };
    let ball = Arc::new(Sphere::new(DVec3::new(-0.45, 0.33, 0.05), 0.25));
    single_surface_scene(ball, Color::splat(0.6), (DVec3::new(0.1, 1.0, 1.9), DVec3::new(0.0, 0.2, -0.1), 45.0), 32, 2, &extra)
}

/// A small environment map with colour varying in both directions.
fn sky() -> Emitter {
    let (w, h) = (16, 8);
    let data = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32 / w as f32, (i / w) as f32 / h as f32);
            [0.2 + 0.8 * x, 0.3 + 0.5 * (1.0 - y), 0.4 + 0.4 * (x * 6.0).sin().abs()]
        })
        .collect();
    Emitter::EnvMap(Box::new(EnvMap::new(w, h, data, Transform::IDENTITY, 1.0)))
}

fn settings(list: &str) -> FdSettings {
    FdSettings { h: 2e-3, spp: 64, batches: 16, block: 3, terms: terms(list), ..FdSettings::default() }
}

fn check(scene: &Scene, spec: &str, s: &FdSettings) {
    check_spec_fd(spec, scene, &ParamSpec::parse(spec, scene).unwrap(), s);
}

#[test]
fn a_translated_camera_matches_fd() {
    let scene = mixed(None);
    for spec in ["camera:translate:x", "camera:translate:y"] {
        check(&scene, spec, &settings("all"));
    }
}

#[test]
fn a_rotated_camera_matches_fd_under_an_environment_map() {
    let scene = mixed(Some(sky()));
    for spec in ["camera:rotate:y", "camera:rotate:x"] {
        check(&scene, spec, &FdSettings { spp: 128, ..settings("all") });
    }
}

/// No two of the three terms are the derivative: the interior misses every edge, the
/// primary term the shading, and both together the shadows sliding over the floor.
#[test]
fn each_term_alone_misses_part_of_it() {
    let scene = mixed(None);
    let spec = ParamSpec::parse("camera:translate:x", &scene).unwrap();
    let (space, selected) = spec.space(&scene);
    let dir = move |k: u32| if selected.contains(&k) { 1.0 } else { 0.0 };
    let (plus, minus) = (spec.perturbed_scene(&scene, 2e-3), spec.perturbed_scene(&scene, -2e-3));
    for list in ["interior", "primary", "interior,primary"] {
        let s = settings(list);
        let r = compare(&scene, &space, &dir, &plus, &minus, &s);
        println!("{list} alone: z² mean {:.2}", r.mean_z2);
        assert!(!r.passes(&s), "{list} alone should not pass");
    }
    let d = isopath_estimators::derivative_image(&isopath_estimators::Context::new(&scene, &space, 2, 1), &terms("all"), &dir);
    let ran: Vec<&str> = d.reports.iter().filter(|r| r.ran).map(|r| r.name.as_str()).collect();
    assert_eq!(ran, ["interior", "primary", "secondary"]);
}

/// A real mesh: the chair of data/meshes (170 flat-shaded triangles, genus 5, concave
/// creases where the legs meet the seat) under a point light, beside the sphere.
#[test]
fn a_chair_mesh_under_a_moving_camera_matches_fd() {
    let extra = |b: &mut SceneBuilder| {
        let grey = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        let red = b.add_bsdf(Bsdf::diffuse(Color::new(0.7, 0.2, 0.1)));
        b.add_horizontal_square(0.0, 1.2, true, grey);
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/meshes/chair.obj"));
        let data = isopath_render::mesh::read_obj(path).expect("data/meshes/chair.obj");
        let chair = Mesh::new(data, &placed(DVec3::splat(0.6), DQuat::from_rotation_y(-0.5), DVec3::new(0.1, 0.02, -0.2)), true).unwrap();
        b.add_shape(Geometry::Mesh(Arc::new(chair)), red);
        b.add_emitter(Emitter::Point { position: DVec3::new(-0.6, 2.0, 0.9), intensity: Color::splat(6.0) });
    };
    let ball = Arc::new(Sphere::new(DVec3::new(-0.7, 0.33, 0.3), 0.2));
    let scene = single_surface_scene(ball, Color::splat(0.6), (DVec3::new(0.1, 1.0, 1.9), DVec3::new(0.0, 0.3, -0.1), 40.0), 32, 2, &extra);
    check(&scene, "camera:translate:x", &settings("all"));
}

/// A box whose faces are fans over collinear vertices (zero-area triangles without a
/// normal) still gives a finite derivative that matches finite differences.
#[test]
fn degenerate_triangles_give_finite_derivatives() {
    let extra = |b: &mut SceneBuilder| {
        let grey = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        b.add_horizontal_square(0.0, 1.2, true, grey);
        let poly = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 2.0), (0.0, 2.0)];
        let mut d = MeshData::default();
        for z in [0.0, 1.0] {
            d.positions.extend(poly.iter().map(|&(x, y)| DVec3::new(x, y, z) * 0.25));
        }
        for k in 1..5u32 {
            d.triangles.push([0, k + 1, k]);
            d.triangles.push([6, 6 + k, 6 + k + 1]);
        }
        for i in 0..6u32 {
            let j = (i + 1) % 6;
            d.triangles.push([i, j, 6 + j]);
            d.triangles.push([i, 6 + j, 6 + i]);
        }
        let m = Mesh::new(d, &placed(DVec3::splat(0.6), DQuat::from_rotation_y(-0.5), DVec3::new(0.1, 0.02, -0.2)), true).unwrap();
        b.add_shape(Geometry::Mesh(Arc::new(m)), grey);
        b.add_emitter(Emitter::Point { position: DVec3::new(-0.6, 2.0, 0.9), intensity: Color::splat(6.0) });
    };
    let ball = Arc::new(Sphere::new(DVec3::new(-0.7, 0.33, 0.3), 0.2));
    let scene = single_surface_scene(ball, Color::splat(0.6), (DVec3::new(0.1, 1.0, 1.9), DVec3::new(0.0, 0.3, -0.1), 40.0), 32, 2, &extra);
    let r = check_spec_fd("camera:translate:x", &scene, &ParamSpec::parse("camera:translate:x", &scene).unwrap(), &settings("all"));
    assert!(r.sum.is_finite());
}

#[test]
fn camera_motion_the_estimators_cannot_follow_is_refused() {
    let scene = mixed(None);
    let err = |s: &str| ParamSpec::parse(s, &scene).err().unwrap_or_else(|| panic!("{s} should be refused"));
    assert!(err("camera:spin:x").contains("camera:translate:x|y|z"));
    assert!(err("camera:rotate:w").contains("unknown axis"));
    let mut bdpt = scene.clone();
    bdpt.set_integrator(IntegratorKind::Bdpt);
    let spec = ParamSpec::parse("camera:translate:x", &bdpt).unwrap();
    assert!(spec.check_differentiable(&bdpt).unwrap_err().contains("path integrator only"));
    let mut mirror = scene.clone();
    mirror.materials[mirror.shapes[1].bsdf as usize].bsdf = Bsdf::new(BsdfModel::Conductor(SmoothConductor {
        eta: Color::splat(0.2),
        k: Color::splat(3.0),
        specular_reflectance: Color::splat(1.0),
    }));
    assert!(spec.check_differentiable(&mirror).unwrap_err().contains("delta lobe"));
}
