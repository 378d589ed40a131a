//! Run time against error of the derivative with respect to the camera's pose
//! (docs/math.md "Camera motion"): the three terms together on
//! examples/scenes/camera_pose.xml (a flat-shaded chair mesh, a smooth Suzanne mesh, an
//! implicit sphere, a floor, an area and a point light), for `camera:translate:x` and
//! `camera:rotate:y`, at a ladder of samples per pixel (boundary terms at the same
//! multiple as the derivative images' defaults).
//!
//! Error: relative RMSE against central finite differences (h = 0.002, `--ref-spp`
//! samples per pixel, the same seed for both renders); the floor row gives the error of a
//! second reference with another seed against the first, below which no estimate can be
//! told apart. Time: wall time of one derivative image on all cores. `--flat` flat-shades
//! Suzanne, which removes the discontinuities of smooth shading no term samples (the
//! curves inside faces where the interpolated normal turns away from the camera).
//!
//! `camera_bench [--res N] [--ref-spp S] [--flat] [--spp 16,64,256]`

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use isopath_estimators::spec::ParamSpec;
use isopath_estimators::validate::{image_sum, relative_rmse};
use isopath_estimators::{builtin_terms, derivative_image, Context, TermOptions};
use isopath_examples::cli::{at_least, positive_list};
use isopath_render::{render, xml, RenderOptions, Scene};

/// Camera-pose derivative benchmark: relative RMSE against FD and time per budget.
#[derive(Parser)]
#[command(name = "camera_bench")]
struct Args {
    /// Film width and height.
    #[arg(long, default_value_t = 48, value_parser = at_least(8usize))]
    res: usize,
    /// Samples per pixel of each finite-difference render.
    #[arg(long, default_value_t = 4096, value_parser = at_least(1u32))]
    ref_spp: u32,
    /// Samples per pixel of the derivative images, comma-separated [default: 16,64,256].
    #[arg(long, value_name = "N,N,..", value_parser = positive_list)]
    spp: Option<::std::vec::Vec<u64>>,
    /// Flat-shade Suzanne.
    #[arg(long)]
    flat: bool,
    /// The scene [default: examples/scenes/camera_pose.xml].
    #[arg(long)]
    scene: Option<PathBuf>,
}

/// Central finite difference of `scene`'s image along `spec` with step `h`.
fn finite_difference(scene: &Scene, spec: &ParamSpec, h: f64, spp: u32, seed: u64) -> Vec<[f64; 3]> {
    let opts = RenderOptions { seed: Some(seed), spp: Some(spp), ..RenderOptions::default() };
    let plus = render(&spec.perturbed_scene(scene, h), &opts).image.to_f64();
    let minus = render(&spec.perturbed_scene(scene, -h), &opts).image.to_f64();
    plus.iter().zip(&minus).map(|(a, b)| std::array::from_fn(|c| (a[c] - b[c]) / (2.0 * h))).collect()
}

fn main() -> Result<(), String> {
    let a = Args::parse();
    let path = a.scene.unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/camera_pose.xml")));
    let defines = vec![("res".to_string(), a.res.to_string()), ("suzanne_flat".to_string(), a.flat.to_string())];
    let scene = xml::load_file(&path, &defines).map_err(|e| e.to_string())?;
    let terms = builtin_terms("all", &TermOptions::images())?;
    println!("{} at {}², Suzanne {}", path.display(), a.res, if a.flat { "flat" } else { "smooth" });
    for name in ["camera:translate:x", "camera:rotate:y"] {
        let spec = ParamSpec::parse(name, &scene)?;
        spec.check_differentiable(&scene)?;
        let (space, selected) = spec.space(&scene);
        let dir = move |k: u32| if selected.contains(&k) { 1.0 } else { 0.0 };
        let t = Instant::now();
        let reference = finite_difference(&scene, &spec, 2e-3, a.ref_spp, 1);
        let secs = t.elapsed().as_secs_f64();
        let second = finite_difference(&scene, &spec, 2e-3, a.ref_spp, 2);
        println!("{name}: reference sum {:.4e} ({} spp per render, {secs:.1} s)", image_sum(&reference), a.ref_spp);
        println!("  {:>8} {:>9} {:>9} {:>12}", "spp", "time s", "rel RMSE", "image sum");
        println!("  {:>8} {:>9} {:>9.4} {:>12.4e}", "floor", "", relative_rmse(&second, &reference), image_sum(&second));
        for &spp in a.spp.as_deref().unwrap_or(&[16, 64, 256]) {
            let t = Instant::now();
            let d = derivative_image(&Context::new(&scene, &space, spp as u32, 3), &terms, &dir);
            let secs = t.elapsed().as_secs_f64();
            println!("  {spp:>8} {secs:>9.2} {:>9.4} {:>12.4e}", relative_rmse(&d.pixels, &reference), image_sum(&d.pixels));
        }
    }
    Ok(())
}
