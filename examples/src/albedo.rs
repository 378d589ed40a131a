//! The reference albedo of joint shape and albedo jobs, and how a recovered albedo is
//! scored against it (docs/reconstruction.md "Shape and albedo").

use glam::{DAffine3, DVec3};
use isopath_render::texture::VolumeTexture;
use isopath_render::Color;

/// Voxels per axis of the procedural reference albedo grid.
pub const PROCEDURAL_RES: usize = 64;

/// Smooth RGB bands over the unit cube (local coordinates u ∈ [0, 1]³ of the grid
/// cube), each channel in [0.1, 0.9]: a colourful albedo with about one and a half
/// periods per axis, fine enough to need a grid and coarse enough for 32³–64³ to hold.
pub fn procedural_colour(u: DVec3) -> Color {
    let tau = std::f64::consts::TAU;
    Color::new(
        0.5 + 0.4 * (tau * 1.5 * u.x + 0.3).sin(),
        0.5 + 0.4 * (tau * 1.2 * u.y + 1.7).sin(),
        0.5 + 0.4 * (tau * (u.z + 0.5 * u.x) + 0.5).cos(),
    )
}

/// [`procedural_colour`] sampled at the voxel centres of a `res`³ grid on the cube
/// placed by `to_world`.
pub fn procedural_albedo(to_world: DAffine3, res: usize) -> VolumeTexture {
    let mut data = Vec::with_capacity(res * res * res);
    for k in 0..res {
        for j in 0..res {
            for i in 0..res {
                let c = procedural_colour((DVec3::new(i as f64, j as f64, k as f64) + 0.5) / res as f64);
                data.push([c.r as f32, c.g as f32, c.b as f32]);
            }
        }
    }
    VolumeTexture::new([res; 3], data, to_world).expect("procedural albedo grid")
}

/// PSNR in dB (peak 1) of `albedo` against `reference` over `points`: −10 log₁₀ of the
/// mean squared difference over points and channels.
pub fn albedo_psnr(points: &[DVec3], reference: impl Fn(DVec3) -> Color, albedo: impl Fn(DVec3) -> Color) -> f64 {
    let mut se = 0.0;
    for &p in points {
        let (a, b) = (reference(p).to_array(), albedo(p).to_array());
        se += (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>();
    }
    let mse = se / (3 * points.len().max(1)) as f64;
    -10.0 * mse.max(1e-20).log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_holds_the_procedural_colour_and_psnr_scores_it() {
        let to_world = DAffine3::from_translation(DVec3::splat(-1.0)) * DAffine3::from_scale(DVec3::splat(2.0));
        let grid = procedural_albedo(to_world, 32);
        let inv = to_world.inverse();
        let points: Vec<DVec3> =
            (0..200).map(|i| DVec3::new((i % 7) as f64 / 7.0, (i % 11) as f64 / 11.0, (i % 13) as f64 / 13.0) * 1.6 - 0.8).collect();
        let reference = |p: DVec3| procedural_colour(inv.transform_point3(p));
        let good = albedo_psnr(&points, reference, |p| grid.eval(p));
        let grey = albedo_psnr(&points, reference, |_| Color::splat(0.5));
        assert!(good > 35.0 && grey < 15.0, "grid {good:.1} dB, grey {grey:.1} dB");
    }
}
