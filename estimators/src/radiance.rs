//! Radiance estimates along arbitrary rays, shared by the boundary terms (ΔL on either
//! side of a silhouette or a boundary segment).

use glam::DVec3;
use isopath_render::integrator::{BdptIntegrator, CameraSample, NoRecord, PathIntegrator};
use isopath_render::sampler::SampleStream;
use isopath_render::scene::{IntegratorKind, IntegratorSettings};
use isopath_render::{Color, Scene};

/// Radiance arriving at `origin` along `origin + t·dir`, t ∈ (`tmin`, `tmax`], estimated by
/// `integrator` with `stream` (its depth counts from this ray's first segment); a
/// non-finite estimate is dropped as 0, as the forward render does.
pub fn radiance_along(
    integrator: &PathIntegrator,
    scene: &Scene,
    origin: DVec3,
    dir: DVec3,
    tmin: f64,
    tmax: f64,
    stream: &mut SampleStream,
) -> [f64; 3] {
    let ray = fixed_ray(origin, dir, tmin, tmax);
    finite_rgb(integrator.trace(scene, &ray, stream, &mut NoRecord))
}

/// The estimator of the radiance along a fixed ray that matches the scene's integrator:
/// a path trace for `path` (and `direct`), or for `bdpt` the bidirectional estimate with
/// the ray as the camera subpath's given first segment — light subpaths connected to every
/// camera vertex from the ray's first hit on, balance heuristic over the strategies
/// consistent with that prefix ([`BdptIntegrator::radiance_along`]). Both are unbiased
/// estimates of the same L; the bidirectional one has less variance where lights are
/// hard to reach from the ray's side (small or turned-away lights, glossy surfaces).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RayRadiance {
    /// Unidirectional path tracing.
    Path(PathIntegrator),
    /// Bidirectional path tracing restricted to a fixed first segment.
    Bdpt(BdptIntegrator),
}

impl RayRadiance {
    /// The estimator for integrator settings `s` (its `kind` picks it).
    pub fn for_settings(s: &IntegratorSettings) -> Self {
        match s.kind {
            IntegratorKind::Bdpt => RayRadiance::Bdpt(BdptIntegrator::from_settings(s)),
            IntegratorKind::Path | IntegratorKind::Direct => RayRadiance::Path(PathIntegrator::from_settings(s)),
        }
    }

    /// Radiance arriving at `origin` along `origin + t·dir`, t ∈ (`tmin`, `tmax`] (depth
    /// counted from this segment); a non-finite estimate is dropped as 0, as the forward
    /// render does.
    pub fn along(&self, scene: &Scene, origin: DVec3, dir: DVec3, tmin: f64, tmax: f64, stream: &mut SampleStream) -> [f64; 3] {
        let ray = fixed_ray(origin, dir, tmin, tmax);
        finite_rgb(match self {
            RayRadiance::Path(p) => p.trace(scene, &ray, stream, &mut NoRecord),
            RayRadiance::Bdpt(b) => b.radiance_along(scene, &ray, stream, &mut NoRecord),
        })
    }
}

fn fixed_ray(origin: DVec3, dir: DVec3, tmin: f64, tmax: f64) -> CameraSample {
    CameraSample { pixel: [0, 0], film: [0.5, 0.5], origin, dir, tmin, tmax, weight: 1.0 }
}

fn finite_rgb(l: Color) -> [f64; 3] {
    if l.is_finite() {
        [l.r, l.g, l.b]
    } else {
        [0.0; 3]
    }
}
