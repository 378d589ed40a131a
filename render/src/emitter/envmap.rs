//! Mitsuba's `envmap`: a latitude–longitude radiance map (EXR), importance-sampled by
//! luminance × sin θ.
//!
//! Direction ↔ image convention (Mitsuba 3 `envmap.cpp`): with v = to_world⁻¹ d
//! (d pointing away from the scene), u = atan2(v.x, −v.z)/(2π) wrapped to \[0,1),
//! t = acos(v.y)/π. Lookup is bilinear as Mitsuba's `eval_spectrum`: column centres at
//! u = (i + ½)/W with wrap-around, but **row i at t = i/(H − 1)** (the first row is the
//! +y pole, the last the −y pole).
//!
//! Sampling: a piecewise-constant density over W×H equal cells in (u, t), each weighted
//! by sin θ at its centre times the largest luminance of the texels whose bilinear
//! support reaches into it (so that the density is positive wherever radiance is).

use std::f64::consts::PI;

use glam::DVec3;
use isopath_autodiff::{Real, Vector3};

use super::distribution::Distribution2D;
use crate::math::{to_dvec, Transform};
use crate::spectrum::{Color, Rgb};

/// An environment map.
#[derive(Clone, Debug)]
pub struct EnvMap {
    /// Width of the bitmap.
    pub width: usize,
    /// Height of the bitmap.
    pub height: usize,
    /// Linear RGB texels, row-major from the top (t = 0 is +y).
    pub data: Vec<[f32; 3]>,
    /// Map → world.
    pub to_world: Transform,
    /// Mitsuba `scale` (default 1).
    pub scale: f64,
    dist: Distribution2D,
}

impl EnvMap {
    /// From texels (length `width * height`).
    pub fn new(width: usize, height: usize, data: Vec<[f32; 3]>, to_world: Transform, scale: f64) -> Self {
        let lum = |x: i64, y: i64| {
            let c = data[y.clamp(0, height as i64 - 1) as usize * width + x.rem_euclid(width as i64) as usize];
            Color::new(c[0] as f64, c[1] as f64, c[2] as f64).luminance().max(0.0)
        };
        let h1 = (height - 1) as f64;
        let mut w = vec![0.0; width * height];
        for r in 0..height {
            let (t0, t1) = (r as f64 / height as f64, (r + 1) as f64 / height as f64);
            let sin = (PI * 0.5 * (t0 + t1)).sin();
            // Texel rows whose bilinear support [i − 1, i + 1]/(H − 1) meets [t0, t1].
            let (y0, y1) = ((t0 * h1).floor() as i64, (t1 * h1).ceil() as i64);
            for c in 0..width {
                // Texel columns whose support (centres at (i + ½)/W, ±1 texel) meets the cell.
                let mut m: f64 = 0.0;
                for y in y0..=y1 {
                    for x in c as i64 - 1..=c as i64 + 1 {
                        m = m.max(lum(x, y));
                    }
                }
                w[r * width + c] = m * sin;
            }
        }
        let dist = Distribution2D::new(&w, width, height);
        EnvMap { width, height, data, to_world, scale, dist }
    }

    fn texel(&self, x: i64, y: i64) -> [f32; 3] {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.clamp(0, self.height as i64 - 1) as usize;
        self.data[y * self.width + x]
    }

    /// Radiance arriving from direction `d` (world, pointing away from the scene),
    /// generic so the estimators can differentiate through the direction.
    pub fn eval<T: Real>(&self, d: Vector3<T>) -> Rgb<T> {
        let dl = to_dvec(d);
        let inv = self.to_world.inv.matrix3;
        // v = inv · d, component-wise generic.
        let row = |r: usize| {
            let c = inv.row(r);
            d.x * T::from_f64(c.x) + d.y * T::from_f64(c.y) + d.z * T::from_f64(c.z)
        };
        let (vx, vy, vz) = (row(0), row(1), row(2));
        let len = (vx * vx + vy * vy + vz * vz).sqrt();
        if len.value() <= 0.0 || !dl.is_finite() {
            return Rgb::zero();
        }
        let vy = vy / len;
        let mut u = vx.atan2(-vz) * T::from_f64(0.5 / PI);
        if u.value() < 0.0 {
            u += T::one();
        }
        let t = vy.acos() * T::from_f64(1.0 / PI);
        let fx = u * T::from_f64(self.width as f64) - T::from_f64(0.5);
        let fy = t * T::from_f64((self.height - 1) as f64);
        let (x0, y0) = (fx.value().floor(), fy.value().floor());
        let ax = fx - T::from_f64(x0);
        let ay = fy - T::from_f64(y0);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let c = |x, y| Rgb::<T>::from_f64(self.texel(x, y).map(|v| v as f64));
        let one = T::one();
        let top = c(xi, yi).scale(one - ax) + c(xi + 1, yi).scale(ax);
        let bot = c(xi, yi + 1).scale(one - ax) + c(xi + 1, yi + 1).scale(ax);
        (top.scale(one - ay) + bot.scale(ay)).scale(T::from_f64(self.scale))
    }

    /// The texels [`EnvMap::eval`] reads for direction `d` (world, pointing away from the
    /// scene) and their weights, `scale` included (flat index y·width + x): the
    /// derivative of the radiance from `d` with respect to each texel value. Zero weights
    /// where `d` is degenerate.
    pub fn stencil(&self, d: DVec3) -> [(u32, f64); 4] {
        let v = self.to_world.inv.matrix3 * d;
        let len = v.length();
        if len <= 0.0 || !v.is_finite() {
            return [(0, 0.0); 4];
        }
        let vy = (v.y / len).clamp(-1.0, 1.0);
        let mut u = v.x.atan2(-v.z) * (0.5 / PI);
        if u < 0.0 {
            u += 1.0;
        }
        let t = vy.acos() / PI;
        let (fx, fy) = (u * self.width as f64 - 0.5, t * (self.height - 1) as f64);
        let (x0, y0) = (fx.floor(), fy.floor());
        let (ax, ay) = (fx - x0, fy - y0);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let at =
            |x: i64, y: i64| (y.clamp(0, self.height as i64 - 1) as usize * self.width + x.rem_euclid(self.width as i64) as usize) as u32;
        let s = self.scale;
        [
            (at(xi, yi), (1.0 - ax) * (1.0 - ay) * s),
            (at(xi + 1, yi), ax * (1.0 - ay) * s),
            (at(xi, yi + 1), (1.0 - ax) * ay * s),
            (at(xi + 1, yi + 1), ax * ay * s),
        ]
    }

    /// This map with the texels `data` (same count), its sampling distribution rebuilt.
    pub fn with_data(&self, data: Vec<[f32; 3]>) -> Self {
        assert_eq!(data.len(), self.data.len(), "EnvMap::with_data: texel count");
        EnvMap::new(self.width, self.height, data, self.to_world, self.scale)
    }

    /// Sample a direction (world, pointing away from the scene) and its solid-angle
    /// density pdf_uv / (2π² sin θ).
    pub fn sample(&self, u: [f64; 2]) -> Option<(DVec3, f64)> {
        let (uv, pdf_uv) = self.dist.sample(u);
        let theta = uv[1] * PI;
        let phi = uv[0] * 2.0 * PI;
        let sin = theta.sin();
        if sin <= 0.0 || pdf_uv <= 0.0 {
            return None;
        }
        // Inverse of u = atan2(x, −z)/(2π), t = acos(y)/π.
        let local = DVec3::new(sin * phi.sin(), theta.cos(), -sin * phi.cos());
        let d = self.to_world.vector(local).normalize();
        Some((d, pdf_uv / (2.0 * PI * PI * sin)))
    }

    /// Mean luminance over the sphere of directions, (1/4π) ∫ L dω, from the texels
    /// (row i at θ = π i/(H − 1), the lookup's convention), `scale` included.
    pub fn mean_luminance(&self) -> f64 {
        let h1 = (self.height - 1) as f64;
        let (mut sum, mut weight) = (0.0, 0.0);
        for r in 0..self.height {
            let sin = (PI * r as f64 / h1).sin();
            for c in &self.data[r * self.width..(r + 1) * self.width] {
                sum += sin * Color::new(c[0] as f64, c[1] as f64, c[2] as f64).luminance();
                weight += sin;
            }
        }
        if weight > 0.0 {
            self.scale * sum / weight
        } else {
            0.0
        }
    }

    /// Density of [`EnvMap::sample`] for world direction `d`.
    pub fn pdf(&self, d: DVec3) -> f64 {
        let v = self.to_world.inv.transform_vector3(d).normalize();
        let mut u = v.x.atan2(-v.z) / (2.0 * PI);
        if u < 0.0 {
            u += 1.0;
        }
        let theta = v.y.clamp(-1.0, 1.0).acos();
        let sin = theta.sin();
        if sin <= 0.0 {
            return 0.0;
        }
        self.dist.pdf([u.min(1.0 - f64::EPSILON), (theta / PI).min(1.0 - f64::EPSILON)]) / (2.0 * PI * PI * sin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stencil's weighted texels are the lookup, for directions all over the sphere
    /// (the poles and the seam included), under a rotated placement and a scale.
    #[test]
    fn the_stencil_reproduces_the_lookup() {
        let (w, h) = (7, 5);
        let data: Vec<[f32; 3]> = (0..w * h).map(|i| [i as f32 * 0.1, (i % 3) as f32, 1.0 / (1.0 + i as f32)]).collect();
        let t = Transform::new(glam::DAffine3::from_rotation_y(0.7)).unwrap();
        let map = EnvMap::new(w, h, data.clone(), t, 1.7);
        for k in 0..200 {
            let (a, b) = (k as f64 * 0.37, (k as f64 * 0.113).sin());
            let d = DVec3::new((1.0 - b * b).sqrt() * a.cos(), b, (1.0 - b * b).sqrt() * a.sin());
            let want = map.eval(crate::math::to_vec::<f64>(d));
            let mut got = [0.0; 3];
            for (i, wt) in map.stencil(d) {
                (0..3).for_each(|c| got[c] += wt * data[i as usize][c] as f64);
            }
            for (c, g) in got.iter().enumerate() {
                assert!((g - want.to_array()[c]).abs() < 1e-9, "direction {d}: channel {c}: {g} vs {}", want.to_array()[c]);
            }
        }
    }
}
