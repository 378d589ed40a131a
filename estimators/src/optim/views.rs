//! Where the cameras of a multi-view job stand, and which views each iteration uses.

use std::sync::Arc;

use glam::DVec3;
use isopath_render::bsdf::Bsdf;
use isopath_render::emitter::Emitter;
use isopath_render::film::Filter;
use isopath_render::sampler::mix64;
use isopath_render::scene::{IntegratorSettings, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::{render, Color, RenderOptions, Scene};
use isopath_sdf::ImplicitSurface;

use super::inverse::{stream_seed, View};

/// `n` camera positions spread evenly over the sphere of radius `distance` about
/// `center` (a Fibonacci lattice, rotated so that no camera looks straight along ±y,
/// where a y-up camera frame is undefined). Deterministic.
pub fn orbit_positions(n: usize, center: DVec3, distance: f64) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            // Heights strictly inside (−1, 1), avoiding the poles.
            let y = 0.9 * (1.0 - 2.0 * (i as f64 + 0.5) / n as f64);
            let r = (1.0 - y * y).sqrt();
            let a = golden * i as f64 + 0.3;
            center + distance * DVec3::new(r * a.cos(), y, r * a.sin())
        })
        .collect()
}

/// An up vector for a camera at `eye` looking at `target`: +y unless the view is
/// (nearly) vertical, then +z.
pub fn up_vector(eye: DVec3, target: DVec3) -> DVec3 {
    let d = (target - eye).normalize_or_zero();
    if d.cross(DVec3::Y).length() < 1e-3 {
        DVec3::Z
    } else {
        DVec3::Y
    }
}

/// The views of iteration `iteration`: `batch` of the `views` indices, taken in order
/// from a permutation drawn once per epoch (a pass over all views) from `seed` and the
/// epoch number only, so that any iteration's batch can be recomputed on its own (a
/// resumed run sees the same batches as an uninterrupted one). The last batch of an
/// epoch may be shorter.
pub fn batch(views: usize, batch: usize, iteration: usize, seed: u64) -> Vec<usize> {
    assert!(views > 0, "batch: no views");
    let batch = batch.clamp(1, views);
    let per_epoch = views.div_ceil(batch);
    let (epoch, k) = (iteration / per_epoch, iteration % per_epoch);
    let mut perm: Vec<usize> = (0..views).collect();
    // Fisher–Yates with a counter-based generator keyed by (seed, epoch).
    let key = mix64(seed ^ mix64(0xba7c_4000 ^ epoch as u64));
    for i in (1..views).rev() {
        let j = (mix64(key ^ i as u64) % (i as u64 + 1)) as usize;
        perm.swap(i, j);
    }
    perm[k * batch..((k + 1) * batch).min(views)].to_vec()
}

/// A synthetic capture set-up: a diffuse object (shape 0) seen from cameras spread
/// around it ([`orbit_positions`]), lit by a constant environment (also the background)
/// and by a point light at each camera (a "headlight": shading varies with the normal,
/// and the shadows it casts are hidden behind the object from that camera).
#[derive(Clone, Debug, PartialEq)]
pub struct Studio {
    /// Number of views.
    pub views: usize,
    /// Point the cameras look at.
    pub center: DVec3,
    /// Camera distance from `center`.
    pub distance: f64,
    /// Horizontal field of view in degrees.
    pub fov: f64,
    /// Film width and height in pixels.
    pub size: (usize, usize),
    /// Diffuse reflectance of the object.
    pub albedo: Color,
    /// Radiance of the constant environment.
    pub environment: f64,
    /// Radiant intensity of the light at each camera (0: none).
    pub headlight: f64,
    /// Longest path (2: direct illumination).
    pub max_depth: i32,
}

impl Default for Studio {
    fn default() -> Self {
        Studio {
            views: 8,
            center: DVec3::ZERO,
            distance: 2.0,
            fov: 40.0,
            size: (96, 96),
            albedo: Color::new(0.7, 0.6, 0.5),
            environment: 0.5,
            headlight: 2.0,
            max_depth: 2,
        }
    }
}

impl Studio {
    /// The camera positions of the views.
    pub fn eyes(&self) -> Vec<DVec3> {
        orbit_positions(self.views, self.center, self.distance)
    }

    /// The scene of view `v` with `surface` as shape 0.
    pub fn scene(&self, v: usize, surface: Arc<dyn ImplicitSurface>) -> Scene {
        self.scene_at(self.eyes()[v], surface)
    }

    /// The studio seen from a camera at `eye` (looking at `center`), with `surface` as
    /// shape 0 and the headlight at `eye`.
    pub fn scene_at(&self, eye: DVec3, surface: Arc<dyn ImplicitSurface>) -> Scene {
        let mut b = SceneBuilder::new();
        b.look_at(eye, self.center, up_vector(eye, self.center), self.fov)
            .film(self.size.0, self.size.1, Filter::Tent { radius: 1.0 })
            .integrator(IntegratorSettings { max_depth: self.max_depth, ..IntegratorSettings::default() });
        let bsdf = b.add_bsdf(Bsdf::diffuse(self.albedo));
        b.add_shape(Geometry::Implicit { surface, sphere: None }, bsdf);
        if self.environment > 0.0 {
            b.add_emitter(Emitter::Constant { radiance: Color::splat(self.environment) });
        }
        if self.headlight > 0.0 {
            b.add_emitter(Emitter::Point { position: eye, intensity: Color::splat(self.headlight) });
        }
        b.build().expect("studio scene")
    }

    /// The views of a job recovering `reference` from its images: every view's scene
    /// holds `initial` as shape 0, and its target is `reference` rendered with `spp`
    /// samples (seeds derived from `seed`).
    pub fn views_of(&self, reference: Arc<dyn ImplicitSurface>, initial: Arc<dyn ImplicitSurface>, spp: u32, seed: u64) -> Vec<View> {
        (0..self.views)
            .map(|v| {
                let opts = RenderOptions { spp: Some(spp), seed: Some(stream_seed(seed, usize::MAX - 1, v, 3)), ..Default::default() };
                let target = render(&self.scene(v, reference.clone()), &opts).image;
                View { scene: self.scene(v, initial.clone()), target }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_cover_every_view_once_per_epoch_and_repeat() {
        for (n, b) in [(8usize, 2usize), (7, 3), (5, 5), (4, 9)] {
            let per_epoch = n.div_ceil(b.min(n));
            for epoch in 0..3 {
                let mut seen: Vec<usize> = (0..per_epoch).flat_map(|k| batch(n, b, epoch * per_epoch + k, 11)).collect();
                seen.sort();
                assert_eq!(seen, (0..n).collect::<Vec<_>>(), "n {n} batch {b} epoch {epoch}");
            }
            assert_eq!(batch(n, b, 5, 3), batch(n, b, 5, 3));
        }
        // Different epochs use different orders (for 8 views a repeat is a 1/40320 event).
        assert_ne!((0..4).flat_map(|k| batch(8, 2, k, 1)).collect::<Vec<_>>(), (4..8).flat_map(|k| batch(8, 2, k, 1)).collect::<Vec<_>>());
    }

    #[test]
    fn orbit_positions_lie_on_the_sphere_and_are_spread() {
        let c = DVec3::new(0.1, 0.2, 0.3);
        let p = orbit_positions(8, c, 2.0);
        for q in &p {
            assert!(((*q - c).length() - 2.0).abs() < 1e-12);
        }
        let mean = p.iter().fold(DVec3::ZERO, |a, &q| a + (q - c)) / 8.0;
        assert!(mean.length() < 0.5, "views bunched on one side: mean offset {mean}");
        for (i, a) in p.iter().enumerate() {
            for b in &p[i + 1..] {
                assert!((*a - *b).length() > 0.5, "two views almost coincide");
            }
        }
    }
}
