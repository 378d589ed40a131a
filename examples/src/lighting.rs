//! The reference lighting of lighting-estimation jobs, and how an estimated environment
//! map is scored against it (docs/reconstruction.md "Shape and lighting").

use std::f64::consts::PI;

use glam::DVec3;
use isopath_render::emitter::EnvMap;
use isopath_render::math::Transform;

/// The direction (map frame, y up) of texel (x, y) of a `w`×`h` map: its column centre
/// and its row's polar angle, as `EnvMap::eval` reads them.
fn texel_direction(x: usize, y: usize, w: usize, h: usize) -> DVec3 {
    let phi = 2.0 * PI * (x as f64 + 0.5) / w as f64;
    let theta = PI * y as f64 / (h - 1).max(1) as f64;
    DVec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos())
}

/// A `w`×`h` sky: a blue gradient above the horizon, a dim ground below, and a warm sun
/// 40° above the horizon; linear RGB, the map frame's +y up.
pub fn procedural_sky(w: usize, h: usize) -> Vec<[f32; 3]> {
    let sun = DVec3::new(0.6, 0.64, 0.48).normalize();
    let mut data = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let d = texel_direction(x, y, w, h);
            let up = d.y.max(0.0);
            let mut c = if d.y >= 0.0 { [0.25 + 0.2 * up, 0.3 + 0.3 * up, 0.45 + 0.5 * up] } else { [0.18, 0.15, 0.12] };
            let a = d.dot(sun).clamp(-1.0, 1.0).acos();
            let glow = (-(a * a) / (2.0 * 0.3 * 0.3)).exp();
            for (k, s) in [2.4, 1.9, 1.2].iter().enumerate() {
                c[k] += s * glow;
            }
            data.push(c.map(|v| v as f32));
        }
    }
    data
}

/// A `w`×`h` map of radiance `value` everywhere (identity placement, scale 1).
pub fn uniform_map(w: usize, h: usize, value: f64) -> EnvMap {
    EnvMap::new(w, h, vec![[value as f32; 3]; w * h], Transform::IDENTITY, 1.0)
}

/// Relative RMSE of map `a` against map `b` (same size), each texel weighted by the
/// solid angle of its row (sin θ): √(Σ w |a − b|² / Σ w |b|²).
pub fn map_relative_rmse(a: &EnvMap, b: &EnvMap) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height), "maps of one size");
    let (mut num, mut den) = (0.0, 0.0);
    for y in 0..a.height {
        let w = (PI * y as f64 / (a.height - 1).max(1) as f64).sin().max(1e-3);
        for x in 0..a.width {
            let (p, q) = (a.data[y * a.width + x], b.data[y * a.width + x]);
            for c in 0..3 {
                num += w * (p[c] as f64 - q[c] as f64).powi(2);
                den += w * (q[c] as f64).powi(2);
            }
        }
    }
    (num / den.max(1e-300)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sky_is_brightest_toward_the_sun_and_scores_zero_against_itself() {
        let (w, h) = (16, 8);
        let sky = EnvMap::new(w, h, procedural_sky(w, h), Transform::IDENTITY, 1.0);
        let toward = sky.eval(isopath_render::math::to_vec::<f64>(DVec3::new(0.6, 0.64, 0.48).normalize())).to_array();
        let away = sky.eval(isopath_render::math::to_vec::<f64>(DVec3::new(-0.6, 0.3, -0.48).normalize())).to_array();
        assert!(toward[0] > 1.0 && toward[0] > 3.0 * away[0], "{toward:?} vs {away:?}");
        assert_eq!(map_relative_rmse(&sky, &sky), 0.0);
        assert!(map_relative_rmse(&uniform_map(w, h, 0.5), &sky) > 0.3);
    }
}
