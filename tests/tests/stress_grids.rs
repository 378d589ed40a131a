//! Stress: grid resolutions at both ends. A 512³ grid (analytically filled, 512 MiB of
//! coefficients) renders, differentiates and yields a gradient over all 134M values
//! within CI memory and time, matching the analytic sphere it samples; an 8³ grid, whose
//! every B-spline tap near the surface is clamped at the border, differentiates in
//! agreement with finite differences.

use std::sync::Arc;
use std::time::Instant;

use glam::{DAffine3, DVec3};
use isopath_estimators::{ParamKind, ParamSpace};
use isopath_render::emitter::Emitter;
use isopath_render::scene::{Scene, SceneBuilder};
use isopath_render::Color;
use isopath_sdf::{GridSdf, ImplicitSurface, Interp, Sphere};
use isopath_tests::stress::{peak_rss_bytes, render_derivative_gradient, Outputs};
use isopath_tests::terms;
use isopath_tests::{check_fd, single_surface_scene, FdSettings};

const CENTRE: DVec3 = DVec3::new(0.5, 0.5, 0.5);

fn lit(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Constant { radiance: Color::splat(0.3) });
        b.add_rectangle_light(DVec3::new(1.5, 1.6, 1.8), CENTRE, 0.3, 10.0);
    };
    let mut scene = single_surface_scene(surface, Color::new(0.7, 0.5, 0.3), (DVec3::new(0.6, 0.7, 2.6), CENTRE, 30.0), 16, 2, &extra);
    // The environment's power scales with the scene's bounding radius, which differs
    // between a grid and the sphere it samples: picked by power, the two scenes would
    // draw different emitters from the same random numbers.
    scene.select_emitters_uniformly();
    scene
}

/// Image, derivative along x and gradient (grid values and x) of `surface` in [`lit`].
fn outputs(label: &str, surface: Arc<dyn ImplicitSurface>) -> (Outputs, usize) {
    let scene = lit(surface.clone());
    let mut space = ParamSpace::new();
    space.add_grid_values(0, surface.as_ref());
    space.add_translation(0, DVec3::X);
    let tx = surface.param_count() as u32;
    (render_derivative_gradient(label, &scene, &space, &move |j| if j == tx { 1.0 } else { 0.0 }, 8, 5, 0.2), tx as usize)
}

/// Entries (of 3 per pixel) that differ by more than 1e-3 of the largest |value| of `a`.
fn share_off(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let big = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter().flatten().zip(b.iter().flatten()).filter(|(x, y)| (*x - *y).abs() > 1e-3 * big).count() as f64 / (3 * a.len()) as f64
}

/// 512³: filled from the analytic sphere in parallel, then rendered, differentiated and
/// its gradient taken; the sampling error (0.0007 voxel) is far below a pixel, so with
/// the same seed the image and the interior derivative match the analytic sphere's,
/// the gradient is zero for every value whose B-spline support (2 voxels) misses the
/// surface, and peak memory stays below 3 GiB.
#[test]
fn a_512_cubed_grid_renders_and_differentiates_within_memory() {
    let n = 512;
    let sphere = Sphere::new(CENTRE, 0.3);
    let start = Instant::now();
    let g = GridSdf::from_fn([n; 3], Interp::Cubic, DAffine3::IDENTITY, |x| sphere.value(x));
    let g = Arc::new(g);
    let built = start.elapsed();
    let (grid, tx) = outputs("512³ grid", g.clone());
    let (exact, _) = outputs("analytic sphere", Arc::new(sphere));
    let total = start.elapsed();
    let rss = peak_rss_bytes();
    println!("512³: built in {built:.2?} (from_fn and bricks), total {total:.2?}, peak RSS {:?} MiB", rss.map(|b| b >> 20));
    // The same paths: image and interior term match pixel by pixel. The boundary terms
    // sample the grid's and the sphere's silhouettes differently, so only their sums can
    // be compared (below, through the translation gradient).
    let off = share_off(&exact.image, &grid.image);
    let interior = |o: &Outputs| {
        o.derivative.per_term.iter().find(|(name, _)| *name == "interior").map(|(_, p)| p.clone()).expect("interior term ran")
    };
    let ioff = share_off(&interior(&exact), &interior(&grid));
    for ((name, a), (_, b)) in exact.derivative.per_term.iter().zip(&grid.derivative.per_term) {
        let (sa, sb): (f64, f64) = (a.iter().flatten().sum(), b.iter().flatten().sum());
        println!("{name} derivative: {:.2}% entries off, sums {sa:.4} (sphere) vs {sb:.4} (grid)", 100.0 * share_off(a, b));
    }
    assert!(
        off < 0.01 && ioff < 0.02,
        "the 512³ grid does not render like its sphere: {:.2}% / {:.2}% entries off",
        100.0 * off,
        100.0 * ioff
    );
    // (Over 8 seeds the primary sums agree: 22.7 ± 1.4 for the grid, 21.6 ± 2.5 for the
    // sphere; one seed's translation gradient is only checked to be there.)
    let dx = grid.gradient[tx];
    println!("∂loss/∂x: grid {dx:.6}, sphere {:.6}", exact.gradient[0]);
    assert!(dx.abs() > 1e-3, "the translation gradient vanishes: {dx}");
    // Support: a coefficient at distance > 2 voxels (·√3) from the surface cannot move it.
    let h = g.voxel_size();
    let mut near = 0usize;
    for (j, v) in grid.gradient[..tx].iter().enumerate() {
        let (i, jj, k) = (j % n, (j / n) % n, j / (n * n));
        let d = sphere.value(g.node_position(i, jj, k)).abs();
        if d > 2.0 * 3f64.sqrt() * h + 1e-9 {
            assert_eq!(*v, 0.0, "coefficient {j} at {:.1} voxels from the surface has gradient {v}", d / h);
        } else if *v != 0.0 {
            near += 1;
        }
    }
    println!("non-zero gradient entries near the surface: {near}");
    assert!(near > 1000, "the gradient of the grid values is (almost) empty: {near}");
    if let Some(b) = rss {
        assert!(b < 3 << 30, "peak RSS {} MiB", b >> 20);
    }
}

/// 8³ (a sphere of radius 2.4 voxels): every tap near the surface is clamped at the
/// border, the sampling error is a sixth of a voxel; images, derivatives and gradients
/// stay finite and the translation derivative (all terms) agrees with finite differences.
#[test]
fn an_8_cubed_grid_differentiates_like_finite_differences() {
    let sphere = Sphere::new(CENTRE, 0.3);
    let g: Arc<dyn ImplicitSurface> = Arc::new(GridSdf::from_fn([8; 3], Interp::Cubic, DAffine3::IDENTITY, |x| sphere.value(x)));
    let (out, tx) = outputs("8³ grid", g.clone());
    assert!(out.gradient[..tx].iter().filter(|v| **v != 0.0).count() > 100, "an 8³ grid's values all matter");
    let s = FdSettings { h: 4e-3, spp: 32, batches: 10, block: 2, terms: terms("all"), ..FdSettings::default() };
    check_fd("8³ grid: translation x", &lit, g, ParamKind::Translate(DVec3::X), &s);
}
