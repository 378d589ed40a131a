//! The gradient after a recording forward render (estimators/src/forward.rs): the
//! recording render gives the forward image bit for bit, and the interior term that
//! traces only the flagged paths gives exactly the gradient of the term that traces all.

use std::sync::Arc;

use glam::{DAffine3, DVec3};
use isopath_autodiff::GradBuffer;
use isopath_estimators::driver::{gradient, gradient_after_forward, SHARDS};
use isopath_estimators::forward::render_recording;
use isopath_estimators::{Context, ParamSpace};
use isopath_render::bsdf::Bsdf;
use isopath_render::math::Transform;
use isopath_render::scene::{Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::{render, Color, RenderOptions};
use isopath_sdf::{GridSdf, Interp};
use isopath_tests::single_surface_scene;
use isopath_tests::terms;

/// A 16³ grid sphere on a floor under a rectangle light, depth 3: paths reach the
/// sphere from the camera, from the floor and not at all.
fn sphere_on_floor() -> (Scene, Arc<GridSdf>) {
    let g = Arc::new(GridSdf::from_fn([16; 3], Interp::Cubic, DAffine3::IDENTITY, |x| (x - DVec3::new(0.5, 0.35, 0.5)).length() - 0.3));
    let extra = |b: &mut SceneBuilder| {
        b.add_rectangle_light(DVec3::new(0.4, 1.6, 0.8), DVec3::new(0.5, 0.0, 0.5), 0.4, 6.0);
        let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(0.6)));
        let t = Transform::new(
            DAffine3::from_translation(DVec3::new(0.5, 0.05, 0.5))
                * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2)
                * DAffine3::from_scale(DVec3::splat(2.0)),
        )
        .expect("floor placement");
        b.add_shape(Geometry::Rectangle(t), floor);
    };
    let scene = single_surface_scene(
        g.clone(),
        Color::new(0.7, 0.5, 0.3),
        (DVec3::new(0.5, 0.9, 2.4), DVec3::new(0.5, 0.3, 0.5), 40.0),
        24,
        3,
        &extra,
    );
    (scene, g)
}

#[test]
fn recording_render_and_reused_paths_reproduce_render_and_gradient() {
    let (scene, g) = sphere_on_floor();
    let mut space = ParamSpace::new();
    space.add_grid_values(0, g.as_ref());
    let opts = RenderOptions { spp: Some(6), seed: Some(11), ..Default::default() };
    let plain = render(&scene, &opts).image;
    let (recorded, paths) = render_recording(&scene, &space, &opts);
    assert!(
        plain.data.iter().zip(&recorded.image.data).all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits)),
        "recording render differs from render"
    );
    let paths = paths.expect("path integrator records");
    let share = paths.flagged() as f64 / paths.samples() as f64;
    assert!(share > 0.05 && share < 0.95, "{share} of the paths touch the sphere: the scene does not exercise skipping");

    let n = scene.film.pixel_count();
    let adjoint: Vec<[f32; 3]> = (0..n).map(|i| [((i * 7) % 13) as f32 / 13.0 - 0.4, 0.3, -0.2]).collect();
    let terms = terms("interior");
    let gradient = |seed: u64, reuse: bool| {
        let ctx = Context::new(&scene, &space, 6, seed);
        let mut buf: GradBuffer<f32> = GradBuffer::new(space.len(), SHARDS);
        if reuse {
            gradient_after_forward(&ctx, &terms, &paths, &adjoint, &mut buf);
        } else {
            gradient(&ctx, &terms, &adjoint, &mut buf);
        }
        buf.reduce()
    };
    let all = gradient(11, false);
    assert!(all.iter().filter(|g| **g != 0.0).count() > 100, "the gradient is (nearly) empty");
    let reused = gradient(11, true);
    assert!(all.iter().zip(&reused).all(|(a, b)| a.to_bits() == b.to_bits()), "reusing the forward paths changed the gradient");
    // Paths recorded for another seed are not used: the term traces its own.
    let other = gradient(12, false);
    let mismatched = gradient(12, true);
    assert!(other.iter().zip(&mismatched).all(|(a, b)| a.to_bits() == b.to_bits()), "paths of another seed were used");
}
