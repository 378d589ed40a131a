//! The interior term against finite differences on scenes where it is the whole
//! derivative (nothing that moves has a silhouette or a shadow on screen), and the
//! replayed paths against the forward estimates.

use std::sync::Arc;

use glam::DVec3;
use isopath_estimators::{ParamKind, ParamSpace};
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::{Emitter, SpotLight};
use isopath_render::film::Filter;
use isopath_render::integrator::{PathIntegrator, PathRecord};
use isopath_render::scene::{look_at, IntegratorKind, IntegratorSettings, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::{Aabb, ImplicitSurface, Plane, Sphere};
use isopath_tests::terms;
use isopath_tests::{check_fd, single_surface_scene, FdSettings};

const ALBEDO: Color = Color { r: 0.8, g: 0.6, b: 0.4 };

fn interior_only(h: f64) -> FdSettings {
    FdSettings { h, terms: terms("interior"), ..FdSettings::default() }
}

fn plane_under_point_light(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let light = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Point { position: DVec3::new(0.3, 1.0, 0.2), intensity: Color::splat(2.0) });
    };
    single_surface_scene(surface, ALBEDO, (DVec3::new(0.0, 2.0, 0.05), DVec3::ZERO, 30.0), 24, 2, &light)
}

fn plane() -> Arc<dyn ImplicitSurface> {
    Arc::new(Plane::new(DVec3::Y, 0.0, Aabb::new(DVec3::new(-3.0, -0.01, -3.0), DVec3::new(3.0, 0.01, 3.0))))
}

#[test]
fn plane_moving_under_a_point_light() {
    // Only shading changes (distance and angle to the light): no silhouette in view.
    let s = interior_only(1e-3);
    check_fd("plane offset", &plane_under_point_light, plane(), ParamKind::Offset, &s);
    check_fd("plane translation", &plane_under_point_light, plane(), ParamKind::Translate(DVec3::new(0.3, 1.0, -0.2).normalize()), &s);
    check_fd("plane rotation", &plane_under_point_light, plane(), ParamKind::Rotate { axis: DVec3::X, centre: DVec3::ZERO }, &s);
}

/// A spot above the plane whose falloff (10° beam, 30° cutoff) spans the view: the
/// shading changes with distance, angle and the falloff f(θ) of the moving points.
fn plane_under_spot_light(kind: IntegratorKind) -> impl Fn(Arc<dyn ImplicitSurface>) -> Scene {
    move |surface| {
        let light = |b: &mut SceneBuilder| {
            let t = look_at(DVec3::new(0.1, 1.0, 0.0), DVec3::new(0.1, 0.0, 0.0), DVec3::Z).unwrap();
            b.add_emitter(Emitter::Spot(SpotLight::new(&t, Color::splat(2.0), 30.0, 10.0).unwrap()));
        };
        let mut scene = single_surface_scene(surface, ALBEDO, (DVec3::new(0.0, 2.0, 0.05), DVec3::ZERO, 30.0), 24, 2, &light);
        scene.set_integrator(kind);
        scene
    }
}

#[test]
fn plane_moving_under_a_spot_light_path_and_bdpt() {
    let s = interior_only(1e-3);
    for kind in [IntegratorKind::Path, IntegratorKind::Bdpt] {
        let name = format!("plane under a spot ({}): offset", kind.name());
        check_fd(&name, &plane_under_spot_light(kind), plane(), ParamKind::Offset, &s);
    }
}

fn sphere_filling_the_view(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let light = |b: &mut SceneBuilder| {
        b.add_rectangle_light(DVec3::new(0.8, 1.5, 1.6), DVec3::ZERO, 0.4, 6.0);
    };
    // Camera 1.2 from the centre of a radius-0.5 sphere: its angular radius (24.6°)
    // exceeds the 15° half field of view, so every pixel sees the sphere.
    single_surface_scene(surface, ALBEDO, (DVec3::new(0.0, 0.3, 1.2), DVec3::ZERO, 30.0), 24, 2, &light)
}

#[test]
fn sphere_moving_under_an_area_light() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::ZERO, 0.5));
    // A larger step: with common random numbers, a BSDF-sampled ray that crosses the
    // light's edge makes an FD spike of size ΔL/2h with probability ∝ h, so FD variance
    // falls as 1/h, while the truncation error (∝ h²) stays far below the noise.
    check_fd("sphere offset", &sphere_filling_the_view, sphere.clone(), ParamKind::Offset, &interior_only(1e-2));
    check_fd("sphere translation", &sphere_filling_the_view, sphere, ParamKind::Translate(DVec3::X), &interior_only(1e-2));
}

#[test]
fn replayed_paths_equal_the_forward_estimate() {
    // Depth 4 with a floor and a smooth-shaded mesh: NEE, BSDF-sampled emission hits,
    // several bounces.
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
    // A smooth-shaded mesh octahedron beside the sphere: paths bounce off facets whose
    // BSDF frame is the interpolated vertex normal, which the replay must use too.
    let octahedron = isopath_render::mesh::MeshData {
        positions: [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z]
            .map(|p| p * 0.4 + DVec3::new(0.9, -0.1, 0.0))
            .to_vec(),
        triangles: vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]],
        ..Default::default()
    };
    let mesh = isopath_render::mesh::Mesh::new(octahedron, &Default::default(), false).unwrap();
    assert!(mesh.has_vertex_normals());
    b.add_shape(Geometry::Mesh(Arc::new(mesh)), white);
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

/// The same scenes rendered and differentiated with the bidirectional integrator: the
/// interior term replays every BDPT strategy (light tracing included) in material form.
fn with_bdpt(scene: Scene) -> Scene {
    let mut s = scene;
    s.integrator.kind = isopath_render::scene::IntegratorKind::Bdpt;
    s
}

#[test]
fn bidirectional_interior_term() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::ZERO, 0.5));
    let area = |s: Arc<dyn ImplicitSurface>| with_bdpt(sphere_filling_the_view(s));
    check_fd("bdpt: sphere offset", &area, sphere.clone(), ParamKind::Offset, &interior_only(1e-2));
    check_fd("bdpt: sphere translation", &area, sphere, ParamKind::Translate(DVec3::X), &interior_only(1e-2));
    let point = |s: Arc<dyn ImplicitSurface>| with_bdpt(plane_under_point_light(s));
    check_fd("bdpt: plane rotation", &point, plane(), ParamKind::Rotate { axis: DVec3::X, centre: DVec3::ZERO }, &interior_only(1e-3));
}

/// The inside of a spherical room, φ = R − |x − c| (the solid is outside), so that the
/// camera inside sees only walls that also light each other: later path vertices lie on
/// the moving surface, which exercises the material-form area factor J = 1 + κt, while a
/// convex room has neither silhouettes nor occlusion.
struct Room(Sphere);

impl ImplicitSurface for Room {
    fn value(&self, x: DVec3) -> f64 {
        -self.0.value(x)
    }
    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        let (f, g) = self.0.value_grad(x);
        (-f, -g)
    }
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, glam::DMat3) {
        let (f, g, h) = self.0.value_grad_hess(x);
        (-f, -g, -h)
    }
    fn bounding_box(&self) -> Aabb {
        self.0.bounding_box()
    }
    fn lipschitz_bound(&self, b: &Aabb) -> f64 {
        self.0.lipschitz_bound(b)
    }
}

fn inside_the_room(surface: Arc<dyn ImplicitSurface>, bdpt: bool) -> Scene {
    let light = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Point { position: DVec3::new(0.3, 0.4, -0.2), intensity: Color::splat(3.0) });
    };
    let mut s = single_surface_scene(surface, ALBEDO, (DVec3::new(0.0, -0.2, 0.5), DVec3::new(0.1, 0.0, -1.0), 60.0), 12, 3, &light);
    if bdpt {
        s.integrator.kind = isopath_render::scene::IntegratorKind::Bdpt;
    }
    s
}

#[test]
fn interreflecting_walls_move_in_material_form() {
    let room: Arc<dyn ImplicitSurface> = Arc::new(Room(Sphere::new(DVec3::ZERO, 1.0)));
    // Small film and few batches: every ray here is sphere-traced through a generic
    // surface, and depth 3 with bdpt is the slowest configuration of the suite.
    let settings = FdSettings { spp: 8, batches: 8, ..interior_only(1e-2) };
    for bdpt in [false, true] {
        let build = move |s: Arc<dyn ImplicitSurface>| inside_the_room(s, bdpt);
        let label = if bdpt { "room (bdpt)" } else { "room (path)" };
        check_fd(&format!("{label}: offset"), &build, room.clone(), ParamKind::Offset, &settings);
        check_fd(
            &format!("{label}: translation"),
            &build,
            room.clone(),
            ParamKind::Translate(DVec3::new(0.3, 1.0, 0.2).normalize()),
            &settings,
        );
    }
}

/// A `direct` scene is differentiated as the image `direct` renders (emission plus direct
/// light), not as a global-illumination one: in a room whose walls light each other, its
/// derivative image equals, bit for bit, the one of the same scene path traced at
/// `max_depth` 2 (`Scene::set_integrator`), and differs from the unbounded one.
#[test]
fn direct_scenes_are_differentiated_as_direct_light() {
    use isopath_estimators::{derivative_image, Context};
    use isopath_render::scene::IntegratorKind;
    let room: Arc<dyn ImplicitSurface> = Arc::new(Room(Sphere::new(DVec3::ZERO, 1.0)));
    let mut direct = inside_the_room(room, false);
    direct.integrator = IntegratorSettings { kind: IntegratorKind::Direct, max_depth: -1, ..direct.integrator };
    let mut two_segments = direct.clone();
    two_segments.set_integrator(IntegratorKind::Path);
    let mut unbounded = direct.clone();
    unbounded.integrator.kind = IntegratorKind::Path;
    let space = isopath_tests::scalar_space(ParamKind::Offset);
    let image = |scene: &Scene| derivative_image(&Context::new(scene, &space, 4, 3), &terms("interior,primary"), &|_| 1.0).pixels;
    let d = image(&direct);
    assert!(d.iter().flatten().any(|v| *v != 0.0), "the walls' offset moves nothing");
    assert_eq!(d, image(&two_segments), "a direct scene's derivative is not the direct image's");
    assert_ne!(d, image(&unbounded), "the room does not interreflect: the test cannot tell");
}
