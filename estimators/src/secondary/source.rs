//! Radiance arriving at a boundary segment from its source side, by path length (the L_bg factor
//! of docs/math.md (M25); path lengths: docs/math.md#detection).
//!
//! A detector vertex x_i leaves room for `max_depth − 1 − i` segments from p_B on; one
//! path trace serves all of them: its contributions are binned by their number of
//! segments (the first is p_B → p_S) and each detector vertex sums the bins it may use.
//! The truncated sums are exactly what the same tracer with a smaller `max_depth` would
//! return with the same random numbers (emission, next-event and roulette decisions of
//! the shorter prefix are unchanged), so every vertex gets an unbiased estimate.
//!
//! In `bdpt` scenes the source side is bidirectional: [`BdptIntegrator::radiance_along`]
//! with the segment as the camera subpath's fixed first segment (light subpath vertices
//! connected to p_S and every later vertex, plus the s = 0, 1 strategies, balance
//! heuristic over exactly those), each strategy (s, t) binned at s + t − 1 segments. The
//! weights of the strategies of one path length sum to one whatever the subpaths'
//! lengths, so the truncated sums are unbiased too (not equal, sample by sample, to a
//! shorter trace: the longer camera walk consumes other random numbers).

/// The tracer of the source side: the scene's integrator.
#[derive(Clone, Copy, Debug)]
pub enum SourceTracer {
    /// Path tracing from p_S, its depth counting the camera → p_D segment as used.
    Path(PathIntegrator),
    /// Bidirectional, `max_depth` counted from the boundary segment.
    Bdpt(BdptIntegrator),
}

use glam::DVec3;
use isopath_render::integrator::{
    BdptIntegrator, BdptRecorder, CameraSample, ConnectionEvent, EmissionEvent, PathIntegrator, PathRecorder, PathStart, PathVertex,
    StrategyEvent,
};
use isopath_render::sampler::SampleStream;
use isopath_render::shape::Hit;
use isopath_render::{Color, Scene};

/// Radiance contributions by segment count (bin k: k + 1 segments from the origin),
/// reused across samples without allocation.
#[derive(Clone, Debug, Default)]
pub struct DepthRadiance {
    bins: Vec<[f64; 3]>,
    vertices: u32,
}

impl PathRecorder for DepthRadiance {
    fn vertex(&mut self, _v: PathVertex) -> u32 {
        self.vertices += 1;
        self.vertices - 1
    }
    fn emission(&mut self, e: EmissionEvent) {
        // Emission at vertex v (0-based) closes v + 1 segments; an escape closes one
        // more than the vertices reached.
        let segments = e.vertex.map_or(self.vertices + 1, |v| v + 1);
        self.add(segments, e.contribution);
    }
    fn connection(&mut self, c: ConnectionEvent) {
        self.add(c.vertex + 2, c.contribution);
    }
}

impl BdptRecorder for DepthRadiance {
    fn strategy(&mut self, e: StrategyEvent) {
        self.add(e.s + e.t - 1, e.contribution);
    }
}

impl DepthRadiance {
    fn add(&mut self, segments: u32, c: Color) {
        let k = segments.max(1) as usize - 1;
        if self.bins.len() <= k {
            self.bins.resize(k + 1, [0.0; 3]);
        }
        let b = &mut self.bins[k];
        b[0] += c.r;
        b[1] += c.g;
        b[2] += c.b;
    }

    /// Trace the radiance arriving at `origin` along `dir` with `tracer` and bin it. A
    /// non-finite estimate is dropped whole, as the forward render does.
    /// `first`: the first hit along the ray when the caller has traced it already
    /// (`Some(scene.intersect(origin, dir, ∞))`), saving that ray query for path tracing.
    pub fn trace(
        &mut self,
        tracer: &SourceTracer,
        scene: &Scene,
        origin: DVec3,
        dir: DVec3,
        first: Option<Option<Hit>>,
        stream: &mut SampleStream,
    ) {
        self.bins.iter_mut().for_each(|b| *b = [0.0; 3]);
        self.vertices = 0;
        let total = match tracer {
            SourceTracer::Path(p) => {
                let start =
                    PathStart { origin, dir, tmax: f64::INFINITY, depth: 1, pdf_dir: 1.0, delta: true, throughput: Color::splat(1.0) };
                p.trace_from_known(scene, &start, first, stream, self)
            }
            SourceTracer::Bdpt(b) => {
                let ray = CameraSample { pixel: [0, 0], film: [0.5, 0.5], origin, dir, tmin: 0.0, tmax: f64::INFINITY, weight: 1.0 };
                b.radiance_along(scene, &ray, stream, self)
            }
        };
        if !total.is_finite() {
            self.bins.iter_mut().for_each(|b| *b = [0.0; 3]);
        }
    }

    /// The radiance of paths of at most `segments` segments (`None`: all).
    pub fn up_to(&self, segments: Option<usize>) -> [f64; 3] {
        let n = segments.map_or(self.bins.len(), |s| s.min(self.bins.len()));
        let mut s = [0.0; 3];
        for b in &self.bins[..n] {
            for c in 0..3 {
                s[c] += b[c];
            }
        }
        s
    }
}
