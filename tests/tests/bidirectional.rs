//! The estimators with the bidirectional integrator against the unidirectional one and
//! against finite differences — the radiance along a fixed ray (the boundary
//! terms' ΔL), the primary term on a glossy silhouette, and every term on the two scenes
//! of examples/scenes/ (glossy Suzanne in an indirectly lit room, Suzanne's shadow
//! through a hole in the ceiling), each with `path` and with `bdpt`.

use std::sync::Arc;

use glam::DVec3;
use isopath_estimators::radiance::RayRadiance;
use isopath_estimators::spec::replace_surface;
use isopath_estimators::ParamKind;
use isopath_render::bsdf::{Bsdf, BsdfModel, Microfacet, MicrofacetKind, RoughConductor};
use isopath_render::emitter::Emitter;
use isopath_render::sampler::SampleStream;
use isopath_render::scene::{IntegratorKind, Scene, SceneBuilder};
use isopath_render::{xml, Color};
use isopath_sdf::{ImplicitSurface, Sphere};
use isopath_tests::terms;
use isopath_tests::{check_fd, single_surface_scene, FdSettings};

/// A scene of examples/scenes/ at test size, rendered with `integrator`.
fn example_scene(file: &str, res: usize, max_depth: i32, integrator: IntegratorKind) -> Scene {
    let path = format!("{}/../examples/scenes/{file}", env!("CARGO_MANIFEST_DIR"));
    let defines = [("res", res.to_string()), ("max_depth", max_depth.to_string()), ("integrator", integrator.name().to_string())];
    let defines: Vec<(String, String)> = defines.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
    xml::load_file(&path, &defines).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Mean and standard error of `n` draws of the radiance along a ray (luminance-like sum
/// of the channels).
fn ray_mean(est: &RayRadiance, scene: &Scene, origin: DVec3, target: DVec3, n: u64, tag: u64) -> (f64, f64) {
    let d = (target - origin).normalize();
    let (mut s, mut s2) = (0.0, 0.0);
    for k in 0..n {
        let mut stream = SampleStream::new(7, tag, k, 0);
        let l = est.along(scene, origin, d, 0.0, f64::INFINITY, &mut stream);
        let v = l[0] + l[1] + l[2];
        s += v;
        s2 += v * v;
    }
    let m = s / n as f64;
    (m, ((s2 / n as f64 - m * m).max(0.0) / n as f64).sqrt())
}

/// The bidirectional estimate of the radiance along a fixed ray (light subpaths connected
/// to the ray's camera-side vertices, balance heuristic over the strategies that keep the
/// ray) has the path tracer's mean — on camera rays and on rays leaving a surface point —
/// while dropping the light-tracing strategy from the sum of weights would lose its share
/// of every path (this test then fails).
#[test]
fn fixed_ray_radiance_bdpt_equals_path_tracing() {
    let path = example_scene("suzanne_glossy.xml", 16, 4, IntegratorKind::Path);
    let mut bdpt = path.clone();
    bdpt.set_integrator(IntegratorKind::Bdpt);
    let (ep, eb) = (RayRadiance::for_settings(&path.integrator), RayRadiance::for_settings(&bdpt.integrator));
    assert!(matches!(eb, RayRadiance::Bdpt(_)) && matches!(ep, RayRadiance::Path(_)));
    let cam = path.camera.position();
    let rays = [
        (cam, DVec3::new(0.0, 0.8, 0.0)),                          // the glossy Suzanne
        (cam, DVec3::new(0.5, 0.0, 0.4)),                          // the floor
        (cam, DVec3::new(-1.5, 1.0, -0.5)),                        // the red wall
        (DVec3::new(-0.6, 1e-3, 0.6), DVec3::new(0.6, 2.3, -0.4)), // from the floor to the ceiling near the lit spot
        (DVec3::new(0.7, 1e-3, -0.2), DVec3::new(0.0, 0.8, 0.0)),  // from the floor to Suzanne
    ];
    for (i, &(o, t)) in rays.iter().enumerate() {
        let (mp, sp) = ray_mean(&ep, &path, o, t, 40_000, 2 * i as u64);
        let (mb, sb) = ray_mean(&eb, &bdpt, o, t, 40_000, 2 * i as u64 + 1);
        let z = (mb - mp) / sp.hypot(sb);
        println!("ray {i}: path {mp:.4} ± {sp:.4}, bdpt {mb:.4} ± {sb:.4}, z {z:.2}");
        assert!(mp > 10.0 * sp, "ray {i} must see light");
        assert!(z.abs() < 4.0, "ray {i}: bdpt {mb} ± {sb} vs path {mp} ± {sp}");
    }
}

/// A gold sphere (rough conductor, α = 0.2) lit by a small rectangle light beside the
/// camera, in front of a dim constant background: its silhouette (primary) and its
/// glossy highlight (interior) are the whole derivative, no other surface casts or
/// receives a shadow. With `bdpt`, ΔL along the silhouette's camera rays is the
/// bidirectional estimate.
fn glossy_sphere(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Constant { radiance: Color::splat(0.3) });
        b.add_rectangle_light(DVec3::new(1.2, 1.0, 2.0), DVec3::ZERO, 0.3, 15.0);
    };
    let mut scene = single_surface_scene(surface, Color::splat(0.5), (DVec3::new(0.0, 0.3, 3.0), DVec3::ZERO, 30.0), 24, 3, &extra);
    let gold = RoughConductor {
        distribution: Microfacet { kind: MicrofacetKind::Ggx, alpha: 0.2 },
        eta: Color::new(0.143, 0.374, 1.442),
        k: Color::new(3.983, 2.385, 1.603),
        specular_reflectance: Color::splat(1.0),
    };
    scene.materials[scene.shapes[0].bsdf as usize] = Bsdf::new(BsdfModel::RoughConductor(gold)).into();
    scene.set_integrator(IntegratorKind::Bdpt);
    scene
}

#[test]
fn glossy_silhouette_under_bdpt() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.1, 0.0, 0.0), 0.5));
    let s = FdSettings { h: 5e-3, spp: 48, batches: 12, block: 3, terms: terms("interior,primary"), ..FdSettings::default() };
    check_fd("glossy sphere, bdpt: translation x", &glossy_sphere, sphere.clone(), ParamKind::Translate(DVec3::X), &s);
    check_fd("glossy sphere, bdpt: offset", &glossy_sphere, sphere, ParamKind::Offset, &s);
}

/// Every term on an example scene along parameter `kind` of Suzanne (shape 0).
fn all_terms_match_fd(label: &str, file: &str, max_depth: i32, kind: ParamKind, integrator: IntegratorKind, s: FdSettings) {
    let base = example_scene(file, 24, max_depth, integrator);
    let surface = base.shapes[0].implicit().expect("shape 0 is Suzanne's grid").clone();
    let build = move |surf: Arc<dyn ImplicitSurface>| replace_surface(&base, 0, surf);
    check_fd(label, &build, surface, kind, &s);
}

fn all_terms(h: f64) -> FdSettings {
    FdSettings { h, spp: 16, batches: 12, block: 3, terms: terms("all"), ..FdSettings::default() }
}

#[test]
fn glossy_suzanne_in_an_indirectly_lit_room_path() {
    all_terms_match_fd("Suzanne, path: offset", "suzanne_glossy.xml", 3, ParamKind::Offset, IntegratorKind::Path, all_terms(1e-3));
}

#[test]
fn glossy_suzanne_in_an_indirectly_lit_room_bdpt() {
    all_terms_match_fd("Suzanne, bdpt: offset", "suzanne_glossy.xml", 3, ParamKind::Offset, IntegratorKind::Bdpt, all_terms(1e-3));
}
#[test]
fn shadow_through_a_hole_path() {
    all_terms_match_fd("hole, path: offset", "shadow_hole.xml", 2, ParamKind::Offset, IntegratorKind::Path, all_terms(2e-3));
}

#[test]
fn shadow_through_a_hole_bdpt() {
    all_terms_match_fd("hole, bdpt: offset", "shadow_hole.xml", 2, ParamKind::Offset, IntegratorKind::Bdpt, all_terms(2e-3));
}

/// Suzanne's grid (diffuse) under a constant environment, seen against it: the outline —
/// the outer silhouette and the self-occluding contours of the ears, brows and nose — is
/// most of the derivative (the interior and secondary terms carry the ambient occlusion).
fn suzanne_in_the_sky(integrator: IntegratorKind) -> impl Fn(Arc<dyn ImplicitSurface>) -> Scene {
    move |surface| {
        let env = |b: &mut SceneBuilder| {
            b.add_emitter(Emitter::Constant { radiance: Color::splat(1.0) });
        };
        let mut scene = single_surface_scene(
            surface,
            Color::new(0.2, 0.5, 0.8),
            (DVec3::new(0.0, 0.8, 3.2), DVec3::new(0.0, 0.8, 0.0), 30.0),
            24,
            2,
            &env,
        );
        scene.set_integrator(integrator);
        scene
    }
}

#[test]
fn suzanne_outline_under_a_constant_sky() {
    let base = example_scene("suzanne_glossy.xml", 24, 2, IntegratorKind::Path);
    let surface = base.shapes[0].implicit().expect("Suzanne's grid").clone();
    // A small step: at h = 5e-3 the FD of this 32³ grid's dilation is 30% off (thin
    // features near the eye sockets merge), at 1e-3 it agrees with h = 5e-4.
    let s = FdSettings { h: 1e-3, spp: 24, batches: 10, block: 3, ..FdSettings::default() };
    for k in KINDS {
        check_fd(&format!("Suzanne outline, {}: offset", k.name()), &suzanne_in_the_sky(k), surface.clone(), ParamKind::Offset, &s);
    }
}

const KINDS: [IntegratorKind; 2] = [IntegratorKind::Path, IntegratorKind::Bdpt];

/// `Scene::set_integrator` keeps the image: `direct` replaced by `path` (or `bdpt`) renders
/// emission plus direct light only (max_depth 2), the same image within noise; the
/// estimators follow the new kind.
#[test]
fn integrator_override_keeps_the_image() {
    use isopath_render::{render, RenderOptions};
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.1, 0.0, 0.0), 0.5));
    let mut direct = glossy_sphere(sphere);
    direct.integrator = isopath_render::scene::IntegratorSettings { kind: IntegratorKind::Direct, ..Default::default() };
    let mean = |scene: &Scene| -> (f64, f64) {
        let sums: Vec<f64> = (0..8)
            .map(|seed| {
                let img = render(scene, &RenderOptions { seed: Some(seed), spp: Some(16), ..RenderOptions::default() }).image.to_f64();
                img.iter().map(|p| p[0] + p[1] + p[2]).sum::<f64>()
            })
            .collect();
        let m = sums.iter().sum::<f64>() / 8.0;
        (m, (sums.iter().map(|s| (s - m).powi(2)).sum::<f64>() / 56.0).sqrt())
    };
    let (md, sd) = mean(&direct);
    for kind in KINDS {
        let mut s = direct.clone();
        s.set_integrator(kind);
        assert_eq!((s.integrator.kind, s.integrator.max_depth), (kind, 2));
        assert!(matches!(
            (kind, RayRadiance::for_settings(&s.integrator)),
            (IntegratorKind::Path, RayRadiance::Path(_)) | (IntegratorKind::Bdpt, RayRadiance::Bdpt(_))
        ));
        let (m, e) = mean(&s);
        println!("direct {md:.2} ± {sd:.2}, {} {m:.2} ± {e:.2}", kind.name());
        assert!((m - md).abs() < 4.0 * sd.hypot(e), "{}: {m} ± {e} vs direct {md} ± {sd}", kind.name());
    }
}
