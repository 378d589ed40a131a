//! Stress cases across the crates: bad input refused with a clear message, and surfaces
//! whose gradient nearly vanishes on the zero set, where nothing may turn into NaN or Inf
//! in an image, a derivative image or a gradient.

use std::sync::Arc;

use glam::{DAffine3, DVec3};
use isopath_autodiff::GradBuffer;
use isopath_estimators::driver::SHARDS;
use isopath_estimators::{derivative_image, gradient, Context, ParamSpace, Terms};
use isopath_render::emitter::Emitter;
use isopath_render::scene::SceneBuilder;
use isopath_render::{render, xml, Color, RenderOptions};
use isopath_sdf::{GridSdf, ImplicitSurface, Interp};
use isopath_tests::{rectangle_light, single_surface_scene};

const SCENE_HEAD: &str = r#"<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <sampler type="independent"><integer name="sample_count" value="SPP"/></sampler>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
    </sensor>
"#;

#[test]
fn a_negative_sample_count_is_refused_with_its_line() {
    let text = format!("{}</scene>", SCENE_HEAD.replace("SPP", "-4"));
    let err = xml::load_str(&text, std::path::Path::new("."), &[]).expect_err("negative spp must be refused").to_string();
    println!("{err}");
    assert!(err.contains("sample_count must be positive"), "unclear message: {err}");
    assert!(err.starts_with("line 4:"), "the message must name line 4: {err}");
}

#[test]
fn a_vol_file_with_nan_is_refused_by_the_scene_loader() {
    let dir = std::env::temp_dir().join(format!("isopath-stress-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("nan.vol");
    // Mitsuba .vol: "VOL", version 3, encoding 1 (f32), x/y/z/channels, bbox, data.
    let mut bytes = b"VOL".to_vec();
    bytes.push(3);
    for v in [1i32, 2, 2, 2, 1] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    for v in [0f32, 0.0, 0.0, 1.0, 1.0, 1.0] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    for (i, v) in [0.5f32, -0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5].into_iter().enumerate() {
        bytes.extend_from_slice(&(if i == 3 { f32::NAN } else { v }).to_le_bytes());
    }
    std::fs::write(&path, &bytes).unwrap();
    let text = format!(
        "{}<shape type=\"sdfgrid\"><string name=\"filename\" value=\"{}\"/></shape></scene>",
        SCENE_HEAD.replace("SPP", "4"),
        path.display()
    );
    let err = xml::load_str(&text, &dir, &[]).expect_err("a NaN grid value must be refused").to_string();
    std::fs::remove_dir_all(&dir).ok();
    assert!(err.to_lowercase().contains("nan") || err.contains("finite"), "unclear message: {err}");
}

/// φ = d³ with d the distance to a sphere: the zero set is the sphere, but ∇φ = 3d²∇d
/// vanishes on it (only the B-spline's smoothing keeps it from being exactly zero).
/// Rendering, derivative images and gradients of every grid value stay finite.
#[test]
fn a_vanishing_gradient_on_the_surface_never_produces_nan_or_inf() {
    let centre = DVec3::splat(0.5);
    let g: Arc<GridSdf> = Arc::new(GridSdf::from_fn([16, 16, 16], Interp::Cubic, DAffine3::IDENTITY, |x| ((x - centre).length() - 0.3).powi(3)));
    let extra = |b: &mut SceneBuilder| {
        b.add_emitter(Emitter::Constant { radiance: Color::splat(0.5) });
        rectangle_light(b, DVec3::new(0.5, 2.0, 1.5), centre, 0.3, 10.0);
    };
    let scene = single_surface_scene(g.clone(), Color::splat(0.6), (DVec3::new(0.5, 0.9, 2.5), centre, 30.0), 16, 3, &extra);
    let img = render(&scene, &RenderOptions { spp: Some(8), ..Default::default() });
    assert!(img.image.data.iter().all(|p| p.iter().all(|c| c.is_finite())));
    assert!(img.image.data.iter().any(|p| p[0] > 0.0));
    let mut space = ParamSpace::new();
    space.add_grid_values(0, g.as_ref() as &dyn ImplicitSurface);
    space.add_translation(0, DVec3::X);
    let ctx = Context { scene: &scene, space: &space, spp: 8, seed: 1 };
    let translation = (g.param_count()) as u32;
    let d = derivative_image(&ctx, Terms::default(), &move |j| if j == translation { 1.0 } else { 0.0 });
    assert!(d.pixels.iter().all(|p| p.iter().all(|c| c.is_finite())), "non-finite derivative image");
    let adjoint: Vec<[f32; 3]> = img.image.data.iter().map(|p| [p[0] - 0.2, p[1] - 0.2, p[2] - 0.2]).collect();
    let mut grad: GradBuffer<f32> = GradBuffer::new(space.len(), SHARDS);
    let reports = gradient(&ctx, Terms::default(), &adjoint, &mut grad);
    let grad = grad.reduce();
    assert!(grad.iter().all(|v| v.is_finite()), "non-finite gradient");
    assert!(grad.iter().any(|v| *v != 0.0), "the gradient should not vanish entirely");
    println!("{:?}", reports.iter().map(|r| (r.name, r.rejected)).collect::<Vec<_>>());
}
