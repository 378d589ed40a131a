//! The scene files shipped in examples/scenes: each loads and renders a finite image, and
//! the sphere-on-a-floor benchmark scene as a 64³ tricubic grid (sphere_floor_grid.xml)
//! renders the image of its analytic-sphere version (sphere_floor.xml).

use std::path::PathBuf;

use isopath_render::{xml, Scene};
use isopath_tests::image_of;

fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes")
}

fn load(name: &str, res: u32, spp: u32) -> Scene {
    let mut params = vec![("res".to_string(), res.to_string()), ("spp".to_string(), spp.to_string())];
    if name == "result_beside_target.xml" {
        // Its inputs are an optimization's outputs (examples/scripts/result_views.sh names
        // them); stand-ins shipped in the repository take their place here.
        let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let path = |p: &str| data.join(p).to_string_lossy().into_owned();
        params.push(("result".to_string(), path("examples/scenes/sphere64.vol")));
        params.push(("target".to_string(), path("data/meshes/bunny.obj")));
    }
    xml::load_file(scenes_dir().join(name), &params).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Sum of the image's channels at `seed`.
fn image_sum(scene: &Scene, seed: u64) -> f64 {
    let img = image_of(scene, seed);
    assert!(img.iter().flatten().all(|v| v.is_finite()), "non-finite pixel");
    img.iter().map(|p| p[0] + p[1] + p[2]).sum()
}

#[test]
fn every_example_scene_loads_and_renders_finite() {
    let mut n = 0;
    for entry in std::fs::read_dir(scenes_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "xml") {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let scene = load(&name, 16, 4);
            assert!(image_sum(&scene, 1) > 0.0, "{name}: black image");
            n += 1;
        }
    }
    assert!(n >= 5, "only {n} scene files found");
}

/// Per-pixel mean and variance of the mean over `seeds` renders.
fn pixel_stats(scene: &Scene, seeds: u64) -> Vec<(f64, f64)> {
    let imgs: Vec<Vec<f64>> = (0..seeds).map(|seed| image_of(scene, seed).iter().map(|p| p[0] + p[1] + p[2]).collect()).collect();
    let n = seeds as f64;
    (0..imgs[0].len())
        .map(|j| {
            let m = imgs.iter().map(|i| i[j]).sum::<f64>() / n;
            (m, imgs.iter().map(|i| (i[j] - m).powi(2)).sum::<f64>() / (n * (n - 1.0)))
        })
        .collect()
}

/// Mean z² per pixel of the two images' difference (variances of the per-seed means): the
/// renders share their seeds, hence most of their noise, so the same image gives z² ≪ 1
/// (0.003); the grid displaced by 0.02 (7% of the radius) gives 2.7.
#[test]
fn the_grid_sphere_renders_the_analytic_sphere_image() {
    let (grid, analytic) = (load("sphere_floor_grid.xml", 32, 64), load("sphere_floor.xml", 32, 64));
    let (g, a) = (pixel_stats(&grid, 8), pixel_stats(&analytic, 8));
    let z2 = g.iter().zip(&a).map(|((mg, vg), (ma, va))| (mg - ma).powi(2) / (vg + va + 1e-12)).sum::<f64>() / g.len() as f64;
    println!("mean z² per pixel {z2:.3}");
    assert!(z2 < 1.5, "the grid scene's image differs from the analytic one's: mean z² {z2}");
}
