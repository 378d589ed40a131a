//! Radiance estimates along arbitrary rays, shared by the boundary terms (ΔL on either
//! side of a silhouette or a boundary segment).

use glam::DVec3;
use isopath_render::integrator::{CameraSample, NoRecord, PathIntegrator};
use isopath_render::sampler::SampleStream;
use isopath_render::Scene;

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
    let ray = CameraSample { pixel: [0, 0], film: [0.5, 0.5], origin, dir, tmin, tmax, weight: 1.0 };
    let l = integrator.trace(scene, &ray, stream, &mut NoRecord);
    if l.is_finite() {
        [l.r, l.g, l.b]
    } else {
        [0.0; 3]
    }
}
