//! A forward render that remembers which of its paths the interior term must replay.
//!
//! An optimization step renders the image (the loss needs it) and then differentiates it.
//! The interior term (docs/math.md#interior-term) replays a path only when one of its
//! vertices lies on a surface the parameters move; every other path contributes nothing
//! to the derivative. [`render_recording`] renders exactly the image of
//! [`isopath_render::render`] (same streams, same summation order: bit-identical) and
//! keeps one bit per camera sample — "this path touched a moving surface" — so that the
//! interior term given these [`ForwardPaths`] retraces only the flagged samples instead of
//! every path of the image (1 bit per sample: 128 KiB for 128² at 64 spp).
//!
//! The derivative is then that of the very image the loss was computed from: the
//! estimates of ∂Loss/∂I and ∂I share their samples, which adds a covariance of order
//! 1/spp to the expected gradient of a non-linear loss. Callers that want decorrelated
//! gradients (Mitsuba's `seed_grad`) render and differentiate with different seeds and do
//! not use this.

use isopath_render::integrator::RenderStats;
use isopath_render::integrator::{generate_camera_sample, CameraSample, PathIntegrator, PathRecorder, PathVertex};
use isopath_render::sampler::SampleStream;
use isopath_render::scene::{IntegratorKind, Scene};
use isopath_render::{render, Image, RenderOptions, RenderOutput};
use rayon::prelude::*;

use crate::params::ParamSpace;

/// Which camera samples of a forward render reached a surface moved by the parameters
/// (one bit per (pixel, sample), row-major pixels, samples in order).
#[derive(Clone, Debug)]
pub struct ForwardPaths {
    seed: u64,
    spp: u32,
    width: usize,
    height: usize,
    moving: Vec<bool>,
    words_per_row: usize,
    bits: Vec<u64>,
    flagged: u64,
}

impl ForwardPaths {
    /// Whether these paths can stand in for the interior term's own traces: same seed,
    /// samples per pixel, film and moving shapes, and no appearance parameter, moving
    /// light or moving camera (the flags record moving surfaces only; under camera motion
    /// every sample depends on the parameters).
    pub fn matches(&self, scene: &Scene, space: &ParamSpace, spp: u32, seed: u64) -> bool {
        self.seed == seed
            && self.spp == spp.max(1)
            && self.width == scene.film.width
            && self.height == scene.film.height
            && self.moving == moving_shapes(scene, space)
            && !space.has_appearance()
            && !space.moves_any_light()
            && !space.moves_camera()
    }

    /// Whether sample `s` of pixel `pixel` touched a moving surface.
    #[inline]
    pub fn touches(&self, pixel: usize, s: u32) -> bool {
        let (y, x) = (pixel / self.width, pixel % self.width);
        let i = x * self.spp as usize + s as usize;
        self.bits[y * self.words_per_row + i / 64] >> (i % 64) & 1 == 1
    }

    /// Number of flagged samples.
    pub fn flagged(&self) -> u64 {
        self.flagged
    }

    /// Number of samples the render took.
    pub fn samples(&self) -> u64 {
        (self.width * self.height) as u64 * self.spp as u64
    }
}

/// Per shape: whether the parameters move it and it is implicit (the shapes whose
/// vertices the interior term re-attaches).
fn moving_shapes(scene: &Scene, space: &ParamSpace) -> Vec<bool> {
    scene.shapes.iter().enumerate().map(|(i, s)| s.is_implicit() && space.moves(i)).collect()
}

/// A recorder that keeps only whether a vertex landed on a moving shape.
struct TouchFlag<'a> {
    moving: &'a [bool],
    touched: bool,
}

impl PathRecorder for TouchFlag<'_> {
    #[inline(always)]
    fn begin(&mut self, _cam: &CameraSample) {
        self.touched = false;
    }
    #[inline(always)]
    fn vertex(&mut self, v: PathVertex) -> u32 {
        self.touched |= self.moving.get(v.shape as usize).copied().unwrap_or(false);
        0
    }
}

/// Render `scene` as [`isopath_render::render`] does (the same image, bit for bit) and
/// flag the samples whose path touched a surface `space` moves. Only the `path`
/// integrator records; for other integrators this is a plain render and `None`.
/// `opts.threads` and `opts.progress` are ignored (rayon's global pool, no bar).
pub fn render_recording(scene: &Scene, space: &ParamSpace, opts: &RenderOptions) -> (RenderOutput, Option<ForwardPaths>) {
    if scene.integrator.kind != IntegratorKind::Path {
        return (render(scene, opts), None);
    }
    let start = std::time::Instant::now();
    let (w, h) = (scene.film.width, scene.film.height);
    let spp = opts.spp.unwrap_or(scene.sampler.spp).max(1);
    let seed = opts.seed.unwrap_or(scene.sampler.seed);
    let integrator = PathIntegrator::from_settings(&scene.integrator);
    let moving = moving_shapes(scene, space);
    // Rows are independent and each row's bits start on a word boundary (padded), so
    // rows can be filled in parallel and concatenated in order.
    let words_per_row = (w * spp as usize).div_ceil(64);
    let rows: Vec<(Vec<[f32; 3]>, Vec<u64>, u64, u64)> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut pixels = Vec::with_capacity(w);
            let mut bits = vec![0u64; words_per_row];
            let (mut flagged, mut nonfinite) = (0u64, 0u64);
            let mut rec = TouchFlag { moving: &moving, touched: false };
            let inv = 1.0 / spp as f64;
            for x in 0..w {
                let pixel = (y * w + x) as u64;
                let mut acc = [0.0f64; 3];
                for s in 0..spp {
                    let mut stream = SampleStream::new(seed, pixel, s as u64, 0);
                    let cam = generate_camera_sample(scene, x as u32, y as u32, &mut stream);
                    let l = integrator.trace(scene, &cam, &mut stream, &mut rec);
                    if l.is_finite() {
                        acc[0] += l.r * cam.weight;
                        acc[1] += l.g * cam.weight;
                        acc[2] += l.b * cam.weight;
                    } else {
                        nonfinite += 1;
                    }
                    if rec.touched {
                        let i = x * spp as usize + s as usize;
                        bits[i / 64] |= 1 << (i % 64);
                        flagged += 1;
                    }
                }
                let mut p = [(acc[0] * inv) as f32, (acc[1] * inv) as f32, (acc[2] * inv) as f32];
                for c in p.iter_mut() {
                    if !c.is_finite() {
                        *c = 0.0;
                    }
                }
                pixels.push(p);
            }
            (pixels, bits, flagged, nonfinite)
        })
        .collect();
    let mut image = Image::new(w, h);
    let mut bits = Vec::with_capacity(h * words_per_row);
    let (mut flagged, mut nonfinite) = (0, 0);
    for (y, (pixels, row_bits, f, nf)) in rows.into_iter().enumerate() {
        image.data[y * w..(y + 1) * w].copy_from_slice(&pixels);
        bits.extend(row_bits);
        flagged += f;
        nonfinite += nf;
    }
    let stats = RenderStats { samples: (w * h) as u64 * spp as u64, nonfinite, seconds: start.elapsed().as_secs_f64() };
    let paths = ForwardPaths { seed, spp, width: w, height: h, moving, words_per_row, bits, flagged };
    (RenderOutput { image, stats }, Some(paths))
}
