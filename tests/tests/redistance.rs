//! Redistancing applied again and again (diffsdf redistances after every optimizer step):
//! a coarse cubic grid of the bunny must keep one watertight surface where it was. A
//! first-order distance φ/|∇φ| at a node where the prefiltered spline's gradient nearly
//! vanishes once grew without bound from pass to pass and broke the surface into
//! hundreds of pieces within ten passes.

use isopath_sdf::metrics::topology;
use isopath_sdf::{extract_mesh, GridSdf, ImplicitSurface};

/// Mean and largest |φ| of `g`, in voxels, over the vertices of `reference`'s surface, and
/// the components and watertightness of `g`'s own surface.
fn drift(reference: &GridSdf, g: &GridSdf) -> (f64, f64, usize, bool) {
    let b = reference.bounding_box();
    let h = reference.voxel_size();
    let on_surface = extract_mesh(reference, &b, [64; 3]);
    let d: Vec<f64> = on_surface.vertices.iter().map(|v| g.value(*v).abs() / h).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let max = d.iter().cloned().fold(0.0, f64::max);
    let (components, watertight) = topology(&extract_mesh(g, &b, [64; 3]));
    (mean, max, components, watertight)
}

#[test]
fn forty_full_redistancing_passes_keep_a_coarse_bunny_whole_and_in_place() {
    for n in [16usize, 32] {
        let start = (*isopath_tests::bunny_grid(n)).clone().redistanced();
        let mut g = start.clone();
        for _ in 0..40 {
            g = g.redistanced();
        }
        let (mean, max, components, watertight) = drift(&start, &g);
        eprintln!("{n}³, 40 passes: zero set moved {mean:.3} voxels on average, {max:.3} at most; {components} component(s), watertight {watertight}");
        assert_eq!((components, watertight), (1, true), "{n}³: the surface broke up");
        assert!(mean < 0.3 && max < 1.25, "{n}³: the surface drifted by {mean:.3} voxels on average, {max:.3} at most");
        assert!(g.data().iter().all(|v| v.is_finite() && v.abs() < 4.0), "{n}³: values left the grid's scale");
    }
}
