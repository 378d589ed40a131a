//! Connecting a surface point to the camera: the light-tracing (t = 1) strategy of
//! BDPT, and the building block the estimators need for detector-side importance.

use glam::{DVec2, DVec3};

use crate::bsdf::TransportMode;

use crate::math::{to_vec, Frame};
use crate::scene::Scene;
use crate::spectrum::Color;

/// A surface point seen from the camera through the pinhole.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraConnection {
    /// Film position in \[0,1\]² (splat it with [`super::SplatSink::splat`]).
    pub film: [f64; 2],
    /// f_s(wi, →camera) · |cos θ at the point| · W_e / r²: multiply by the radiance (or
    /// light-path throughput) arriving from `wi` to get the splat value
    /// (W_e = 1/(A cos³θ_c), pixel values are averages, see [`crate::camera`]).
    pub weight: Color,
}

/// Connect surface point `p` (unit geometric normal `n`, shading normal `ns`, material
/// `bsdf` resolved at surface coordinates `uv`) to the camera for light arriving from
/// world direction `wi` (pointing from `p` toward where the light came from; the BSDF
/// is evaluated in importance transport, with the shading-normal factor of
/// [`super::vertex::shading_correction`]). `None` when the camera is behind, the point
/// is occluded, or the BSDF sends nothing toward the pinhole.
pub fn connect_to_camera(scene: &Scene, p: DVec3, n: DVec3, ns: DVec3, bsdf: u32, uv: DVec2, wi: DVec3) -> Option<CameraConnection> {
    let cam = &scene.camera;
    let dir = p - cam.position();
    let dist2 = dir.length_squared();
    if dist2 <= 0.0 || dir.dot(cam.forward()) <= 0.0 {
        return None;
    }
    let dist = dist2.sqrt();
    let proj = cam.project(dir / dist)?;
    if proj.cos_theta <= 0.0 {
        return None;
    }
    let frame = Frame::from_normal(ns);
    let to_cam = -dir / dist;
    let (a, b) = (to_vec::<f64>(frame.to_local(wi)), to_vec::<f64>(frame.to_local(to_cam)));
    let f = scene.bsdf(bsdf, uv, p).eval_mode(a, b, TransportMode::Importance);
    if f.is_black() || !scene.visible(p, n, cam.position(), DVec3::ZERO) {
        return None;
    }
    let cos_p = ns.dot(to_cam).abs() * super::vertex::shading_correction(n, ns, wi, to_cam);
    Some(CameraConnection { film: proj.film, weight: f.scale(cos_p * proj.importance / dist2) })
}
