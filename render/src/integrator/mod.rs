//! Integrators (`path`, `direct`, `bdpt`) and the tiled parallel render loop.
//!
//! An [`Integrator`] estimates the radiance of one camera sample; [`render`] drives it
//! over 16×16 tiles with rayon. Each sample draws from its own
//! [`SampleStream`] keyed by (seed, pixel, sample index), tiles are independent, and
//! light-tracing splats go to a fixed number of group buffers (depending on the image
//! size only) summed in a fixed order, so images are bit-identical whatever the
//! thread count. Every sample value that is not finite is replaced by zero and counted.

mod bdpt;
mod connect;
mod direct;
mod mis;
mod path;
mod render;
mod roulette;
mod vertex;

pub use bdpt::{BdptIntegrator, BdptRecord, BdptRecorder, StrategyEvent, MAX_VERTICES};
pub use connect::{connect_to_camera, CameraConnection};
pub use direct::DirectIntegrator;
pub use mis::{balance_weight, MisVertex};
pub use path::{ConnectionEvent, EmissionEvent, NoRecord, PathIntegrator, PathRecord, PathRecorder, PathStart, PathVertex};
pub use render::{generate_camera_sample, render, render_with, CameraSample, RenderOptions, RenderOutput, RenderStats, SplatSink};
pub use roulette::russian_roulette;
pub use vertex::{connect_vertices, convert_density, geometry, scatter, shading_correction, BdptVertex, BdptVertexKind, Scattered};

use crate::sampler::SampleStream;
use crate::scene::{IntegratorKind, Scene};
use crate::spectrum::Color;

/// A light-transport estimator of one camera sample.
pub trait Integrator: Sync {
    /// Whether it writes light-tracing splats (then the render loop keeps splat
    /// buffers).
    fn needs_splats(&self) -> bool {
        false
    }
    /// The radiance estimate along the camera ray of `cam`; splats (if any) go to `splats`.
    fn sample(&self, scene: &Scene, cam: &CameraSample, stream: &mut SampleStream, splats: &mut SplatSink) -> Color;
}

/// The integrator the scene's settings ask for.
pub fn integrator_for(scene: &Scene) -> Box<dyn Integrator> {
    let s = scene.integrator;
    match s.kind {
        IntegratorKind::Path => Box::new(PathIntegrator::from_settings(&s)),
        IntegratorKind::Direct => Box::new(DirectIntegrator::from_settings(&s)),
        IntegratorKind::Bdpt => Box::new(BdptIntegrator::from_settings(&s)),
    }
}
