//! Derivatives with respect to grid SDFs: rigid motions of tricubic grids (a sphere and
//! the bunny) against finite differences, single voxels (coefficients, and samples of an
//! interpolating grid) against finite differences, the gradient contraction against the
//! derivative-image contraction (which for an interpolating grid checks Pᵀ against P),
//! and the refusal of trilinear grids for derivatives.

use std::sync::Arc;

use glam::{DAffine3, DVec3};
use isopath_autodiff::GradBuffer;
use isopath_estimators::{derivative_image, Context, ParamKind, ParamSpace};
use isopath_render::emitter::Emitter;
use isopath_render::scene::{Scene, SceneBuilder};
use isopath_render::Color;
use isopath_sdf::{GridSdf, ImplicitSurface, Interp};
use isopath_tests::terms;
use isopath_tests::{bunny_grid, check_fd, check_voxel_fd, single_surface_scene, FdSettings};

fn against_constant_background(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let env = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Constant { radiance: Color::splat(1.0) });
    };
    single_surface_scene(surface, Color::new(0.2, 0.5, 0.8), (DVec3::new(0.5, 0.8, 3.0), DVec3::splat(0.5), 28.0), 24, 2, &env)
}

fn grid_sphere(n: usize) -> GridSdf {
    GridSdf::from_fn([n, n, n], Interp::Cubic, DAffine3::IDENTITY, |x| (x - DVec3::new(0.52, 0.5, 0.48)).length() - 0.3)
}

fn visible_terms(h: f64) -> FdSettings {
    FdSettings { h, spp: 48, batches: 12, block: 3, terms: terms("interior,primary"), ..FdSettings::default() }
}

#[test]
fn grid_sphere_rigid_motions_and_dilation() {
    let g: Arc<dyn ImplicitSurface> = Arc::new(grid_sphere(24));
    let s = visible_terms(4e-3);
    check_fd("grid sphere: translation x", &against_constant_background, g.clone(), ParamKind::Translate(DVec3::X), &s);
    check_fd("grid sphere: offset", &against_constant_background, g.clone(), ParamKind::Offset, &s);
    check_fd(
        "grid sphere: rotation",
        &against_constant_background,
        g,
        ParamKind::Rotate { axis: DVec3::Z, centre: DVec3::new(0.3, 0.6, 0.5) },
        &s,
    );
}

#[test]
fn grid_bunny_rigid_motions() {
    // The bunny shadows its own environment light (concave parts), so the secondary term
    // is part of the derivative here, unlike for the convex sphere.
    let g: Arc<dyn ImplicitSurface> = bunny_grid(32);
    let s = FdSettings { terms: terms("all"), spp: 32, batches: 10, ..visible_terms(4e-3) };
    check_fd("bunny: translation y", &against_constant_background, g.clone(), ParamKind::Translate(DVec3::Y), &s);
    check_fd(
        "bunny: rotation",
        &against_constant_background,
        g.clone(),
        ParamKind::Rotate { axis: DVec3::Y, centre: DVec3::splat(0.5) },
        &s,
    );
    // A smaller step for dilation: at 32³ the ears nearly touch (the smallest positive
    // grid value is 2e-5), and an offset of 4e-3 already merges surfaces in the FD
    // renders — a change of topology, not a derivative.
    check_fd("bunny: dilation", &against_constant_background, g, ParamKind::Offset, &FdSettings { h: 1e-3, ..s });
}

/// A voxel whose basis function straddles the silhouette of the grid sphere.
fn silhouette_voxel(g: &GridSdf, scene: &Scene) -> usize {
    let c = scene.camera.position();
    let centre = DVec3::new(0.52, 0.5, 0.48);
    let view = (centre - c).normalize();
    // A point on the rim seen from the camera, then the stencil tap of largest weight.
    let side = view.cross(DVec3::Y).normalize();
    let rim = centre + side * 0.3;
    let mut st = isopath_sdf::Stencil::new();
    g.param_stencil(rim, &mut st);
    st.as_slice().iter().max_by(|a, b| a.weight.partial_cmp(&b.weight).unwrap()).unwrap().index
}

#[test]
fn single_voxels_against_finite_differences() {
    let g = Arc::new(grid_sphere(16));
    let scene = against_constant_background(g.clone());
    let j = silhouette_voxel(&g, &scene);
    // Grid values are distances (±0.3 here): a step of 0.02 moves the surface by about
    // 0.02·w_j ≈ 0.006, a fifth of a pixel, and keeps the FD noise well below the signal.
    let h = 2e-2;
    check_voxel_fd("silhouette voxel", &scene, g, j, &FdSettings { h, ..visible_terms(h) });
}

#[test]
fn single_samples_of_an_interpolating_grid_against_finite_differences() {
    // The parameter is a sample: moving it moves every coefficient (c = P s), and the FD
    // renders re-prefilter the perturbed samples.
    let g = Arc::new(grid_sphere(16).to_interpolating());
    let scene = against_constant_background(g.clone());
    let j = silhouette_voxel(&g, &scene);
    // A sample moves the surface 3–5 times more than a coefficient (its cardinal function
    // peaks at 1, a B-spline weight at 0.3): half the step of the coefficient test.
    let h = 1e-2;
    check_voxel_fd("interpolating silhouette sample", &scene, g, j, &FdSettings { h, ..visible_terms(h) });
}

#[test]
fn interpolating_grid_translation() {
    let g: Arc<dyn ImplicitSurface> = Arc::new(grid_sphere(24).to_interpolating());
    check_fd(
        "interpolating grid sphere: translation x",
        &against_constant_background,
        g,
        ParamKind::Translate(DVec3::X),
        &visible_terms(4e-3),
    );
}

#[test]
fn trilinear_grids_are_refused_for_derivatives_and_still_render() {
    let g: Arc<dyn ImplicitSurface> = Arc::new(grid_sphere(12).with_interp(Interp::Linear));
    let mut scene = against_constant_background(g);
    scene.shapes[0].name = "ball".into();
    let spec = isopath_estimators::spec::ParamSpec::parse("translate:ball:x", &scene).unwrap();
    let err = spec.check_differentiable(&scene).unwrap_err();
    assert!(err.contains("'ball'") && err.contains("cubic_interpolating") && err.contains("linear"), "{err}");
    // Finite differences need only forward renders of the trilinear grid.
    let moved = isopath_tests::image_of(&spec.perturbed_scene(&scene, 0.01), 1);
    let img = isopath_tests::image_of(&scene, 1);
    assert!(moved != img);
    assert!(img.iter().all(|p| p.iter().all(|v| v.is_finite())));
    assert!(img.iter().any(|p| p[2] < 0.9), "the trilinear sphere must be visible");
}

/// Σ_pixels A · (∂I/∂θ_k) from derivative images along e_k against the gradient's entry k
/// for adjoint image A, for a few voxels next to the silhouette voxel.
fn contraction_check(g: Arc<GridSdf>) {
    let scene = against_constant_background(g.clone());
    let mut space = ParamSpace::new();
    space.add_grid_values(0, g.as_ref());
    let n = scene.film.pixel_count();
    let adjoint: Vec<[f32; 3]> = (0..n).map(|i| [((i * 7) % 13) as f32 / 13.0 - 0.4, 0.3, -0.2]).collect();
    let ctx = Context::new(&scene, &space, 8, 5);
    let terms = terms("interior,primary");
    let mut grad: GradBuffer<f32> = GradBuffer::new(space.len(), isopath_estimators::driver::SHARDS);
    // The same boundary budget as derivative images, so that both see the same samples.
    isopath_estimators::gradient(&ctx, &terms, &adjoint, &mut grad);
    let grad = grad.reduce();
    let j = silhouette_voxel(&g, &scene);
    let mut checked = 0;
    for k in [j, j + 1, j + 16, j - 16 * 16] {
        let d = derivative_image(&ctx, &terms, &|i| if i as usize == k { 1.0 } else { 0.0 });
        let via_image: f64 = d.pixels.iter().zip(&adjoint).map(|(p, a)| (0..3).map(|c| p[c] * a[c] as f64).sum::<f64>()).sum();
        assert!((via_image - grad[k]).abs() <= 1e-4 * via_image.abs().max(1e-3), "voxel {k}: image {via_image} vs gradient {}", grad[k]);
        checked += (via_image != 0.0) as usize;
    }
    assert!(checked >= 2, "the chosen voxels must influence the image");
    assert!(grad.iter().all(|g| g.is_finite()));
}

#[test]
fn gradient_contraction_equals_derivative_image_contraction() {
    // The same samples, contracted the other way.
    contraction_check(Arc::new(grid_sphere(16)));
}

#[test]
fn interpolating_gradient_is_the_transpose_of_its_directions() {
    // Directions go through P (δc = P δs), gradients through Pᵀ: the contractions agree
    // only if the pull-back is the adjoint of the push-forward (docs/math.md (M5b)).
    contraction_check(Arc::new(grid_sphere(16).to_interpolating()));
}

#[test]
fn a_perturbed_sample_moves_every_coefficient() {
    // Perturbed::param on an interpolating grid (the FD of `derivative --fd` for
    // voxel:ID:i,j,k) against the grid re-prefiltered with the changed sample.
    let g = grid_sphere(10).to_interpolating();
    let j = g.flat_index(4, 5, 3);
    let p = isopath_estimators::perturb::Perturbed::param(Arc::new(g.clone()), j, 0.05);
    let mut moved = g.clone();
    moved.modify(|v| v[j] += 0.05);
    let mut r = isopath_sdf::rng::SplitMix64::new(9);
    for _ in 0..500 {
        let x = DVec3::new(r.range(0.0, 1.0), r.range(0.0, 1.0), r.range(0.0, 1.0));
        let (a, b) = (p.value_grad(x), moved.value_grad(x));
        assert!((a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).length() < 1e-4, "{x}: {a:?} vs {b:?}");
    }
}
