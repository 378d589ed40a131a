//! Sampling the tangent direction ω of a boundary segment at a grazing point p_B (paper
//! §5.2.2; docs/math.md#tangent-directions, equations (M27) and
//! (M28)).
//!
//! Three strategies, combined by one-sample MIS (balance heuristic):
//! - **uniform** θ on the tangent circle, pdf 1/2π: reaches every boundary, indirect
//!   ones (p_S not on a light) included;
//! - **NEE**: the tangent plane cuts each area light ([`CutLight`]: rectangles, disks,
//!   cubes, spheres, each triangle of a mesh) in a chord of length ℓ — a point y uniform on it gives
//!   ω = (y − p_B)/|y − p_B| with pdf_θ = |y − p_B| / (ℓ sin β), β the angle between the
//!   chord and ω (M27) — or, for a sphere, in a disk seen under an angle 2α, sampled
//!   uniformly (M35);
//! - **environment NEE**: θ from the plane–sphere table of the scene's environment map
//!   ([`EnvTable`]), the map's luminance along the circle.
//!
//! The light strategies share `nee_fraction` of the samples (halved between them when a
//! light is cut and there is a map), uniform keeps the rest.

use glam::DVec3;
use isopath_render::math::Frame;
use smallvec::SmallVec;

use super::env_table::EnvTable;
use super::light_cut::{CutLight, CutPiece};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// One light's cut through the tangent plane of a grazing point.
#[derive(Clone, Copy, Debug)]
struct Cut {
    piece: CutPiece,
}

/// The direction sampler at one grazing point.
pub struct TangentSampler<'a> {
    env: Option<&'a EnvTable>,
    p: DVec3,
    frame: Frame,
    cuts: SmallVec<[Cut; 4]>,
    /// Probability of the NEE strategy (0 when no light is cut).
    c_nee: f64,
    /// Probability of the environment strategy (0 without a map).
    c_env: f64,
}

impl<'a> TangentSampler<'a> {
    /// The sampler at `p` with unit normal `n`; `nee_fraction` of the samples use a light
    /// strategy when some light is cut by the tangent plane or there is an environment
    /// table.
    pub fn new(lights: &[CutLight], env: Option<&'a EnvTable>, p: DVec3, n: DVec3, nee_fraction: f64) -> Self {
        let frame = Frame::from_normal(n);
        let mut cuts: SmallVec<[Cut; 4]> = SmallVec::new();
        for l in lights {
            l.cut_pieces(p, n, |piece| cuts.push(Cut { piece }));
        }
        let f = nee_fraction.clamp(0.0, 1.0);
        let (c_nee, c_env) = match (cuts.is_empty(), env.is_some()) {
            (false, true) => (0.5 * f, 0.5 * f),
            (false, false) => (f, 0.0),
            (true, true) => (0.0, f),
            (true, false) => (0.0, 0.0),
        };
        TangentSampler { env, p, frame, cuts, c_nee, c_env }
    }

    /// Density of the NEE strategy for `w` (already the mixture over cut lights).
    fn pdf_nee(&self, w: DVec3) -> f64 {
        let sum: f64 = self.cuts.iter().map(|c| c.piece.pdf(self.p, self.frame.n, w)).sum();
        sum / self.cuts.len().max(1) as f64
    }

    /// The mixture density of `w` on the tangent circle (angle measure).
    pub fn pdf(&self, w: DVec3) -> f64 {
        let nee = if self.c_nee > 0.0 { self.c_nee * self.pdf_nee(w) } else { 0.0 };
        let env = match self.env {
            Some(table) if self.c_env > 0.0 => self.c_env * table.pdf(&self.frame, w),
            _ => 0.0,
        };
        (1.0 - self.c_nee - self.c_env) / TWO_PI + nee + env
    }

    /// Draw a direction from three uniform numbers; returns (ω, mixture pdf).
    pub fn sample(&self, u: [f64; 3]) -> Option<(DVec3, f64)> {
        let w = if u[0] < self.c_nee {
            let k = ((u[1] * self.cuts.len() as f64) as usize).min(self.cuts.len() - 1);
            self.cuts[k].piece.sample(self.p, &self.frame, u[2])?
        } else if u[0] < self.c_nee + self.c_env {
            let table = self.env?;
            table.sample(&self.frame, [(u[0] - self.c_nee) / self.c_env, u[2]])
        } else {
            let theta = TWO_PI * u[2];
            self.frame.s * theta.cos() + self.frame.t * theta.sin()
        };
        let pdf = self.pdf(w);
        (pdf > 0.0 && pdf.is_finite()).then_some((w, pdf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light() -> CutLight {
        CutLight::Rect { centre: DVec3::new(0.0, 0.0, 2.0), u: DVec3::X * 0.5, v: DVec3::Y * 0.3 }
    }

    /// Where the ray p + t ω (t > 0) meets the rectangle of [`light`], if it does.
    fn hits_light(p: DVec3, w: DVec3) -> bool {
        let t = (2.0 - p.z) / w.z;
        let y = p + w * t;
        t > 0.0 && y.x.abs() <= 0.5 && y.y.abs() <= 0.3
    }

    #[test]
    fn mixture_density_integrates_to_one_over_the_circle() {
        let lights = [light()];
        let n = DVec3::new(0.3, 0.1, 0.05).normalize();
        let s = TangentSampler::new(&lights, None, DVec3::new(0.2, 0.1, 0.0), n, 0.5);
        assert!(s.c_nee > 0.0, "the tangent plane must cut the light in this test");
        let m = 200_000;
        let total: f64 = (0..m)
            .map(|i| {
                let th = TWO_PI * (i as f64 + 0.5) / m as f64;
                s.pdf(s.frame.s * th.cos() + s.frame.t * th.sin()) * TWO_PI / m as f64
            })
            .sum();
        assert!((total - 1.0).abs() < 1e-3, "∫ pdf dθ = {total}");
    }

    #[test]
    fn nee_samples_hit_the_light_and_lie_in_the_tangent_plane() {
        let lights = [light()];
        let n = DVec3::new(0.3, 0.1, 0.05).normalize();
        let p = DVec3::new(0.2, 0.1, 0.0);
        let s = TangentSampler::new(&lights, None, p, n, 1.0);
        for i in 0..100 {
            let (w, pdf) = s.sample([0.0, 0.0, (i as f64 + 0.5) / 100.0]).unwrap();
            assert!(w.dot(n).abs() < 1e-12 && pdf > 0.0);
            assert!(hits_light(p, w));
        }
    }

    /// With a light cut and an environment table, the three-way mixture integrates to one
    /// and its samples follow it: E[g/pdf] = ∫ g dθ.
    #[test]
    fn three_way_mixture_is_normalized_and_matches_its_samples() {
        use isopath_render::emitter::{Emitter, EnvMap};
        use isopath_render::math::Transform;
        let data =
            (0..32 * 16).map(|i| if i / 32 < 4 && (4..10).contains(&(i % 32)) { [12.0, 11.0, 9.0] } else { [0.3, 0.4, 0.6] }).collect();
        let table = EnvTable::new(&Emitter::EnvMap(Box::new(EnvMap::new(32, 16, data, Transform::IDENTITY, 1.0))));
        let lights = [light()];
        let n = DVec3::new(0.3, 0.1, 0.05).normalize();
        let s = TangentSampler::new(&lights, Some(&table), DVec3::new(0.2, 0.1, 0.0), n, 0.6);
        assert!(s.c_nee > 0.0 && s.c_env > 0.0);
        let circle = |th: f64| s.frame.s * th.cos() + s.frame.t * th.sin();
        let m = 200_000;
        let total: f64 = (0..m).map(|i| s.pdf(circle(TWO_PI * (i as f64 + 0.5) / m as f64)) * TWO_PI / m as f64).sum();
        assert!((total - 1.0).abs() < 1e-3, "∫ pdf dθ = {total}");
        let g = |w: DVec3| 1.5 + w.dot(DVec3::new(0.3, -0.5, 0.4));
        let mut next = crate::secondary::test_uniforms(0x9e37_79b9_7f4a_7c15);
        let k = 400_000;
        let est: f64 = (0..k).filter_map(|_| s.sample([next(), next(), next()])).map(|(w, pdf)| g(w) / pdf).sum::<f64>() / k as f64;
        let exact = 1.5 * TWO_PI;
        assert!((est - exact).abs() < 0.01 * exact, "E[g/pdf] = {est}, ∫ g dθ = {exact}");
    }
}
