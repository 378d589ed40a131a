//! A volumetric RGB texture: Mitsuba 3's `volume` texture over a `gridvolume`, looked up
//! at a hit's world position rather than at its uv — the texture an implicit surface,
//! which has no surface parameterization, can carry (diffsdf's albedo grid).
//!
//! The grid's `to_world` maps the unit cube onto the scene; voxel (i, j, k) holds the
//! value at the cell centre ((i + ½)/N_x, (j + ½)/N_y, (k + ½)/N_z), interpolated
//! trilinearly, with indices clamped at the faces (Dr.Jit's `Texture3f` and Mitsuba's
//! `gridvolume` conventions). [`VolumeTexture::stencil`] gives the 8 voxels a lookup reads
//! with their weights and the weights' spatial gradients: the derivative of a lookup with
//! respect to every voxel value and to the lookup point (docs/math.md (M56)).

use glam::{DAffine3, DMat3, DVec3};

use crate::spectrum::Color;

/// One voxel of a lookup: flat index (x fastest), trilinear weight, and the weight's
/// gradient with respect to the world-space lookup point.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct VoxelWeight {
    /// Flat voxel index ((k·N_y + j)·N_x + i).
    pub index: u32,
    /// Trilinear weight w(x).
    pub weight: f64,
    /// ∇ₓ w (world space).
    pub grad: DVec3,
}

/// An RGB grid placed in the scene by `to_world`.
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeTexture {
    res: [usize; 3],
    data: Vec<[f32; 3]>,
    to_world: DAffine3,
    to_local: DAffine3,
    /// World gradient of the unit-cube coordinates: ∇ₓu = (to_local's linear part)ᵀ rows.
    local_jacobian_t: DMat3,
}

impl VolumeTexture {
    /// A grid of `res` voxels (every axis ≥ 1) with RGB values `data` (x fastest),
    /// mapped from the unit cube by `to_world` (invertible). Refuses a size mismatch, a
    /// singular placement and non-finite values.
    pub fn new(res: [usize; 3], data: Vec<[f32; 3]>, to_world: DAffine3) -> Result<Self, String> {
        if res.contains(&0) {
            return Err(format!("volume texture resolution {res:?}: every axis needs ≥ 1 voxel"));
        }
        let count = res.iter().try_fold(1usize, |a, &r| a.checked_mul(r)).filter(|&c| c <= u32::MAX as usize);
        if count != Some(data.len()) {
            return Err(format!("volume texture of {res:?} voxels has {} values", data.len()));
        }
        if data.iter().flatten().any(|v| !v.is_finite()) {
            return Err("volume texture has non-finite values".into());
        }
        let det = to_world.matrix3.determinant();
        if !(det.is_finite() && det.abs() > 1e-300) {
            return Err("volume texture placement (to_world) is singular".into());
        }
        let to_local = to_world.inverse();
        Ok(VolumeTexture { res, data, to_world, to_local, local_jacobian_t: to_local.matrix3.transpose() })
    }

    /// Voxels per axis.
    pub fn res(&self) -> [usize; 3] {
        self.res
    }

    /// Number of voxels.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// Whether the grid has no voxel (never true for a constructed texture).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The voxel values, x fastest.
    pub fn data(&self) -> &[[f32; 3]] {
        &self.data
    }

    /// The unit-cube-to-world map.
    pub fn to_world(&self) -> DAffine3 {
        self.to_world
    }

    /// This texture with the voxel values `data` (same count; finite).
    pub fn with_data(&self, data: Vec<[f32; 3]>) -> Result<Self, String> {
        Self::new(self.res, data, self.to_world)
    }

    /// Mean voxel value.
    pub fn mean(&self) -> Color {
        let mut s = [0.0f64; 3];
        for v in &self.data {
            (0..3).for_each(|c| s[c] += v[c] as f64);
        }
        let n = self.data.len().max(1) as f64;
        Color::new(s[0] / n, s[1] / n, s[2] / n)
    }

    /// Per axis: the two voxel indices, the weight of the upper one, and d(weight)/du
    /// (zero where the lookup is clamped at a face).
    #[inline]
    fn axis(&self, u: f64, a: usize) -> (usize, usize, f64, f64) {
        let n = self.res[a];
        if n == 1 {
            return (0, 0, 0.0, 0.0);
        }
        let s = u * n as f64 - 0.5;
        let top = (n - 1) as f64;
        if !(s > 0.0) {
            return (0, 1, 0.0, 0.0);
        }
        if s >= top {
            return (n - 2, n - 1, 1.0, 0.0);
        }
        let i = (s.floor() as usize).min(n - 2);
        (i, i + 1, s - i as f64, n as f64)
    }

    /// The 8 voxels of the lookup at world point `p` with their weights and the weights'
    /// world-space gradients (M56). Weights sum to one.
    #[inline]
    pub fn stencil(&self, p: DVec3) -> [VoxelWeight; 8] {
        let u = self.to_local.transform_point3(p);
        let ax = [self.axis(u.x, 0), self.axis(u.y, 1), self.axis(u.z, 2)];
        let mut out = [VoxelWeight::default(); 8];
        for (corner, o) in out.iter_mut().enumerate() {
            let mut w = [0.0; 3];
            let mut dw = [0.0; 3];
            let mut idx = [0usize; 3];
            for a in 0..3 {
                let (lo, hi, t, dt) = ax[a];
                let upper = corner >> a & 1 == 1;
                idx[a] = if upper { hi } else { lo };
                w[a] = if upper { t } else { 1.0 - t };
                dw[a] = if upper { dt } else { -dt };
            }
            let weight = w[0] * w[1] * w[2];
            let grad_local = DVec3::new(dw[0] * w[1] * w[2], w[0] * dw[1] * w[2], w[0] * w[1] * dw[2]);
            *o = VoxelWeight {
                index: ((idx[2] * self.res[1] + idx[1]) * self.res[0] + idx[0]) as u32,
                weight,
                grad: self.local_jacobian_t * grad_local,
            };
        }
        out
    }

    /// The value at world point `p`.
    #[inline]
    pub fn eval(&self, p: DVec3) -> Color {
        let mut c = [0.0f64; 3];
        for v in self.stencil(p) {
            let d = self.data[v.index as usize];
            (0..3).for_each(|k| c[k] += v.weight * d[k] as f64);
        }
        Color::new(c[0], c[1], c[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> VolumeTexture {
        let res = [3, 4, 2];
        let data = (0..24).map(|i| [i as f32 * 0.1, (i % 5) as f32, 1.0 - i as f32 * 0.02]).collect();
        let m = DAffine3::from_scale_rotation_translation(
            DVec3::new(2.0, 1.0, 0.5),
            glam::DQuat::from_rotation_z(0.3),
            DVec3::new(-1.0, 0.2, 0.1),
        );
        VolumeTexture::new(res, data, m).unwrap()
    }

    #[test]
    fn voxel_centres_hold_their_values_and_faces_clamp() {
        let g = grid();
        let centre = |i: usize, j: usize, k: usize| {
            g.to_world().transform_point3(DVec3::new((i as f64 + 0.5) / 3.0, (j as f64 + 0.5) / 4.0, (k as f64 + 0.5) / 2.0))
        };
        let v = g.eval(centre(2, 1, 1));
        let want = g.data()[(4 + 1) * 3 + 2];
        assert!((v.r - want[0] as f64).abs() < 1e-6 && (v.g - want[1] as f64).abs() < 1e-6);
        let outside = g.to_world().transform_point3(DVec3::new(-0.5, 0.0, 2.0));
        let corner = g.data()[(4 + 0) * 3];
        assert!((g.eval(outside).b - corner[2] as f64).abs() < 1e-6);
        let s = g.stencil(centre(1, 2, 0) + DVec3::new(0.01, 0.02, 0.0));
        assert!((s.iter().map(|v| v.weight).sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn weight_gradients_match_finite_differences() {
        let g = grid();
        let p = g.to_world().transform_point3(DVec3::new(0.41, 0.63, 0.37));
        let s = g.stencil(p);
        let h = 1e-6;
        for axis in 0..3 {
            let e = DVec3::from_array(std::array::from_fn(|k| if k == axis { h } else { 0.0 }));
            let (sp, sm) = (g.stencil(p + e), g.stencil(p - e));
            for c in 0..8 {
                assert_eq!(sp[c].index, s[c].index);
                let fd = (sp[c].weight - sm[c].weight) / (2.0 * h);
                assert!((fd - s[c].grad[axis]).abs() < 1e-6 * (1.0 + fd.abs()), "corner {c} axis {axis}: {fd} vs {}", s[c].grad[axis]);
            }
        }
    }

    #[test]
    fn bad_grids_are_refused() {
        assert!(VolumeTexture::new([2, 2, 2], vec![[0.0; 3]; 7], DAffine3::IDENTITY).unwrap_err().contains("7 values"));
        assert!(VolumeTexture::new([1, 1, 1], vec![[f32::NAN; 3]], DAffine3::IDENTITY).unwrap_err().contains("non-finite"));
        assert!(VolumeTexture::new([1, 1, 1], vec![[0.0; 3]], DAffine3::from_scale(DVec3::new(1.0, 0.0, 1.0)))
            .unwrap_err()
            .contains("singular"));
    }
}
