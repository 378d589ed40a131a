//! The detector side of a boundary segment (docs/math.md#detection: the
//! W(p_D → camera) factor of (M25)).
//!
//! The importance arriving at p_D along the segment is estimated by light tracing from
//! p_D: the subpath p_D = x_0, x_1, …, x_k continues by BSDF sampling (the light-flow
//! direction: light reaches x_0 from p_S, i.e. from +ω) with the render integrators'
//! Russian roulette ([`isopath_render::integrator::russian_roulette`]), and every
//! vertex is connected to the camera. Vertex x_i's
//! connection uses i + 1 segments; the path through it has room for
//! `max_depth − i − 1` more on the source side (see [`super::source`]). x_0's connection
//! is direct detection, x_{i ≥ 1} indirect detection (boundaries seen through a bounce).

use glam::DVec3;
use isopath_render::bsdf::TransportMode;
use isopath_render::integrator::{connect_to_camera, russian_roulette, shading_correction};
use isopath_render::math::Frame;
use isopath_render::sampler::SampleStream;
use isopath_render::shape::Hit;
use isopath_render::{Color, Scene};

/// One detector vertex connected to the camera.
#[derive(Clone, Copy, Debug)]
pub struct Detection {
    /// Film position in \[0,1\]².
    pub film: [f64; 2],
    /// Subpath throughput to this vertex times the camera connection's weight (the
    /// factor that multiplies the radiance arriving at p_D from p_S).
    pub weight: Color,
    /// Vertices between p_D and the pinhole on the detected path (m; for the subpath of
    /// [`DetectorWalk`] the index of the connected vertex, 0: p_D itself). The source
    /// side has room for `max_depth − 1 − m` segments.
    pub vertex: usize,
}

/// Settings of the detector subpath.
#[derive(Clone, Copy, Debug)]
pub struct DetectorWalk {
    /// Most vertices of the subpath (1: direct detection only).
    pub max_vertices: usize,
    /// Segments after which Russian roulette starts (the scene's `rr_depth`).
    pub rr_depth: i32,
}

impl DetectorWalk {
    /// The subpath for a scene path of at most `max_depth` segments (−1: unbounded,
    /// capped at `cap` vertices), of which the detector side may use all but the
    /// segment through the boundary.
    pub fn new(max_depth: i32, rr_depth: i32, indirect: bool, cap: usize) -> Self {
        let room = if max_depth < 0 { cap } else { (max_depth as usize).saturating_sub(1).min(cap) };
        DetectorWalk { max_vertices: if indirect { room } else { room.min(1) }, rr_depth }
    }

    /// Trace the subpath from `det` (light arriving from direction `wi`, pointing from
    /// p_D toward the source) and push every camera connection into `out` (cleared).
    pub fn walk(&self, scene: &Scene, det: &Hit, wi: DVec3, stream: &mut SampleStream, out: &mut Vec<Detection>) {
        out.clear();
        let mut v = *det;
        let mut wi = wi;
        let mut beta = Color::splat(1.0);
        for i in 0..self.max_vertices {
            let bsdf_index = scene.shapes[v.shape as usize].bsdf;
            if let Some(c) = connect_to_camera(scene, v.p, v.n, v.ns, bsdf_index, v.uv, wi) {
                let weight = beta * c.weight;
                if weight.is_finite() && !weight.is_black() {
                    out.push(Detection { film: c.film, weight, vertex: i });
                }
            }
            if i + 1 >= self.max_vertices {
                break;
            }
            let frame = Frame::from_normal(v.ns);
            let (u1, u2) = (stream.next_1d(), stream.next_2d());
            let bsdf = scene.bsdf(bsdf_index, v.uv, v.p);
            let Some(bs) = bsdf.sample_mode(frame.to_local(wi), u1, u2, TransportMode::Importance) else { break };
            let d = frame.to_world(bs.wo);
            let weight = bs.weight.scale(shading_correction(v.n, v.ns, wi, d));
            let Some((b, _)) = russian_roulette(beta * weight, (i + 1) as i32, self.rr_depth, stream) else { break };
            let Some(next) = scene.intersect(scene.offset_origin(v.p, v.n, d), d, f64::INFINITY) else { break };
            beta = b;
            v = next;
            wi = -d;
        }
    }
}
