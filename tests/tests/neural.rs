//! Derivatives with respect to the weights of a neural SDF, through the same estimators
//! as a grid's: single weights (a feature coefficient, a first-layer weight, an output
//! weight) against finite differences on a silhouette-dominated scene (interior + primary
//! terms) and on a shadow-dominated one (secondary term alone), and the gradient
//! contraction over all weights against the derivative-image contraction.

use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3};
use isopath_autodiff::GradBuffer;
use isopath_estimators::{derivative_image, Context, ParamSpace};
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::Emitter;
use isopath_render::math::Transform;
use isopath_render::scene::{Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::rng::SplitMix64;
use isopath_sdf::{Aabb, ImplicitSurface, NeuralConfig, NeuralSdf, Sphere, Stencil};
use isopath_tests::{compare, single_surface_scene, terms, FdReport, FdSettings};

/// A neural sphere of radius 0.3 around `centre` with a small random residual (as after
/// some optimization: the output layer is no longer zero).
fn neural_sphere(centre: DVec3) -> Arc<NeuralSdf> {
    let domain = Aabb::cube(centre, 0.45);
    let config = NeuralConfig { levels: vec![4, 8], features: 2, hidden: vec![16, 16], seed: 3, ..NeuralConfig::default() };
    let n = NeuralSdf::new(domain, Arc::new(Sphere::new(centre, 0.3)), config).unwrap();
    let mut p = n.params().to_vec();
    let mut r = SplitMix64::new(11);
    for w in &mut p[n.feature_params().end..] {
        *w += r.range(-0.05, 0.05) as f32;
    }
    Arc::new(n.with_params(p).unwrap())
}

fn against_constant_background(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let env = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Constant { radiance: Color::splat(1.0) });
    };
    single_surface_scene(surface, Color::new(0.2, 0.5, 0.8), (DVec3::new(0.5, 0.8, 3.0), DVec3::splat(0.5), 28.0), 24, 2, &env)
}

/// The floor-and-light scene of the shadow tests (at 16² pixels): the shape is out of
/// view, only its shadow on the floor is seen.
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
        b.add_rectangle_light(DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, 0.3, 20.0);
    };
    single_surface_scene(surface, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, 0.1), 40.0), 16, 2, &extra)
}

/// The derivative along weight `j` of shape 0 against the central difference of renders
/// with that weight at ±h (the network rebuilt, not linearized); asserts that the weight
/// changes the image measurably and that the comparison passes.
fn check_weight_fd(
    label: &str,
    build: &dyn Fn(Arc<dyn ImplicitSurface>) -> Scene,
    n: &Arc<NeuralSdf>,
    j: usize,
    s: &FdSettings,
) -> FdReport {
    let moved = |d: f64| -> Arc<dyn ImplicitSurface> {
        let mut p = n.params().to_vec();
        p[j] += d as f32;
        Arc::new(n.with_params(p).unwrap())
    };
    // The step actually stored in f32, so that the FD divides by the true difference.
    let w = n.params()[j];
    let h = ((w + s.h as f32) - w) as f64;
    let s = FdSettings { h, ..s.clone() };
    let base = build(n.clone());
    let mut space = ParamSpace::new();
    space.add_grid_values(0, n.as_ref());
    let dir = move |k: u32| if k as usize == j { 1.0 } else { 0.0 };
    let r = compare(&base, &space, &dir, &build(moved(h)), &build(moved(-h)), &s);
    println!(
        "{label} (weight {j}): z² mean {:.2} median {:.2}, sums {:.4} vs FD {:.4} (± {:.4}), relative RMSE {:.3}",
        r.mean_z2, r.median_z2, r.sum, r.fd_sum, r.sum_diff.1, r.relative_rmse
    );
    assert!(r.fd_sum.abs() > 5.0 * r.sum_diff.1, "{label}: the weight must change the image measurably");
    assert!(r.passes(&s), "{label}: z² {} , sums differ by {} ± {}", r.mean_z2, r.sum_diff.0, r.sum_diff.1);
    r
}

/// The parameter in `range` that moves the surface most at `rim` (a point of the
/// silhouette or of the shadow terminator), and an FD step that moves it there by about
/// 0.004 (a tenth of a pixel), at most 0.5.
fn strongest(n: &NeuralSdf, rim: DVec3, range: std::ops::Range<usize>) -> (usize, f64) {
    let mut st = Stencil::new();
    n.param_stencil(rim, &mut st);
    let e = st
        .as_slice()
        .iter()
        .filter(|e| range.contains(&e.index))
        .max_by(|a, b| a.weight.abs().partial_cmp(&b.weight.abs()).unwrap())
        .unwrap();
    (e.index, (0.004 / e.weight.abs()).min(0.5))
}

/// Index ranges of the feature grids, the first layer and the output layer of the
/// networks of [`neural_sphere`] (4 inputs, two hidden layers of 16).
fn groups(n: &NeuralSdf) -> [std::ops::Range<usize>; 3] {
    let f = n.feature_params().end;
    let count = n.param_count();
    [0..f, f..f + 16 * 5, count - 17..count]
}

#[test]
fn single_weights_at_the_silhouette() {
    let centre = DVec3::new(0.52, 0.5, 0.48);
    let n = neural_sphere(centre);
    let scene = against_constant_background(n.clone());
    let view = (centre - scene.camera.position()).normalize();
    let rim = centre + view.cross(DVec3::Y).normalize() * 0.3;
    let s = FdSettings { spp: 24, batches: 8, block: 3, terms: terms("interior,primary"), ..FdSettings::default() };
    for (group, range) in ["feature coefficient", "first-layer weight", "output-layer weight"].iter().zip(groups(&n)) {
        let (j, h) = strongest(&n, rim, range);
        check_weight_fd(&format!("silhouette: {group}"), &against_constant_background, &n, j, &FdSettings { h, ..s.clone() });
    }
}

#[test]
fn single_weights_in_a_shadow() {
    let centre = DVec3::new(0.05, 1.2, 0.0);
    let n = neural_sphere(centre);
    let s = FdSettings { spp: 24, batches: 8, block: 3, terms: terms("secondary"), ..FdSettings::default() };
    // The terminator seen from the light straight above is the equator; its point toward
    // the camera.
    let rim = centre + DVec3::new(0.0, 0.0, -0.3);
    let [features, first, _] = groups(&n);
    for (group, range) in [("feature coefficient", features), ("first-layer weight", first)] {
        let (j, h) = strongest(&n, rim, range);
        check_weight_fd(&format!("shadow: {group}"), &shadow_scene, &n, j, &FdSettings { h, ..s.clone() });
    }
}

#[test]
fn gradient_over_all_weights_equals_derivative_image_contraction() {
    let n = neural_sphere(DVec3::new(0.52, 0.5, 0.48));
    let scene = against_constant_background(n.clone());
    let mut space = ParamSpace::new();
    space.add_grid_values(0, n.as_ref());
    let pixels = scene.film.pixel_count();
    let adjoint: Vec<[f32; 3]> = (0..pixels).map(|i| [((i * 7) % 13) as f32 / 13.0 - 0.4, 0.3, -0.2]).collect();
    let ctx = Context::new(&scene, &space, 4, 5);
    let terms = terms("interior,primary");
    let mut grad: GradBuffer<f32> = GradBuffer::new(space.len(), isopath_estimators::driver::SHARDS);
    isopath_estimators::gradient(&ctx, &terms, &adjoint, &mut grad);
    let grad = grad.reduce();
    assert!(grad.iter().all(|g| g.is_finite()));
    let feats = n.feature_params().end;
    let count = n.param_count();
    let rim = DVec3::new(0.82, 0.5, 0.48);
    let mut nonzero = 0;
    for k in [strongest(&n, rim, 0..feats).0, feats, feats + 40, count - 7, count - 1] {
        let d = derivative_image(&ctx, &terms, &|i| if i as usize == k { 1.0 } else { 0.0 });
        let via_image: f64 = d.pixels.iter().zip(&adjoint).map(|(p, a)| (0..3).map(|c| p[c] * a[c] as f64).sum::<f64>()).sum();
        assert!((via_image - grad[k]).abs() <= 1e-4 * via_image.abs().max(1e-3), "weight {k}: image {via_image} vs gradient {}", grad[k]);
        nonzero += (via_image.abs() > 1e-6) as usize;
    }
    assert!(nonzero >= 4, "the chosen weights must influence the image");
}
