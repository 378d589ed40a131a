//! `direct`: direct illumination (Mitsuba 3 `direct.cpp`): emission seen by the camera
//! plus, at the first hit, `emitter_samples` light samples and `bsdf_samples` BSDF
//! samples combined by the power heuristic with sample-count fractions.

use super::render::{CameraSample, SplatSink};
use super::Integrator;
use crate::emitter::Emitter;
use crate::math::{mis_power, to_vec, Frame};
use crate::sampler::SampleStream;
use crate::scene::{IntegratorSettings, Scene};
use crate::spectrum::Color;

/// The `direct` integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectIntegrator {
    /// Light samples per shading point.
    pub emitter_samples: u32,
    /// BSDF samples per shading point.
    pub bsdf_samples: u32,
    /// Mitsuba `hide_emitters`.
    pub hide_emitters: bool,
}

impl DirectIntegrator {
    /// From scene settings.
    pub fn from_settings(s: &IntegratorSettings) -> Self {
        DirectIntegrator { emitter_samples: s.emitter_samples, bsdf_samples: s.bsdf_samples, hide_emitters: s.hide_emitters }
    }
}

impl Integrator for DirectIntegrator {
    fn sample(&self, scene: &Scene, cam: &CameraSample, stream: &mut SampleStream, _s: &mut SplatSink) -> Color {
        let o = cam.origin + cam.dir * cam.tmin;
        let d = cam.dir;
        let mut result = Color::zero();
        let Some(hit) = scene.intersect(o, d, cam.tmax - cam.tmin) else {
            if let (Some(ei), false) = (scene.environment, self.hide_emitters) {
                result += scene.emitters[ei as usize].eval_environment(to_vec::<f64>(d)).value();
            }
            return result;
        };
        let shape = &scene.shapes[hit.shape as usize];
        if let (Some((_, Emitter::Area { radiance, .. })), false) = (scene.shape_emitter(hit.shape), self.hide_emitters) {
            if hit.n.dot(-d) > 0.0 {
                result += *radiance;
            }
        }
        if scene.emitters.is_empty() {
            return result;
        }
        let bsdf = scene.bsdf(shape.bsdf, hit.uv, hit.p);
        let frame = Frame::from_normal(hit.ns);
        let wi = frame.to_local(-d);
        let (ne, nb) = (self.emitter_samples as f64, self.bsdf_samples as f64);
        let (frac_e, frac_b) = (ne / (ne + nb), nb / (ne + nb));
        for _ in 0..self.emitter_samples {
            let Some((k, ds)) = scene.sample_emitter_direct(hit.p, stream) else { continue };
            let wo = frame.to_local(ds.wi);
            let (f, pdf_b) = bsdf.eval_pdf(wi, wo);
            if f.is_black() {
                continue;
            }
            let vis = scene.light_visible(hit.p, hit.n, &ds);
            if !vis {
                continue;
            }
            let pdf_l = ds.pdf * scene.emitter_pick_pdf(k);
            let w = if ds.delta || nb == 0.0 { 1.0 } else { mis_power(pdf_l * frac_e, pdf_b * frac_b) };
            result += f * ds.value.scale(wo.z.abs() * w / (pdf_l * ne));
        }
        for _ in 0..self.bsdf_samples {
            let u1 = stream.next_1d();
            let u2 = stream.next_2d();
            let Some(bs) = bsdf.sample(wi, u1, u2) else { continue };
            let dir = frame.to_world(bs.wo);
            let org = scene.offset_origin(hit.p, hit.n, dir);
            let (le, pdf_l) = match scene.intersect(org, dir, f64::INFINITY) {
                Some(h2) => match scene.shape_emitter(h2.shape) {
                    Some((k, em @ Emitter::Area { radiance, .. })) if h2.n.dot(-dir) > 0.0 => {
                        (*radiance, scene.emitter_pick_pdf(k) * em.pdf_direct(&scene.shapes, hit.p, h2.p, h2.n, dir))
                    }
                    _ => continue,
                },
                None => match scene.environment {
                    Some(ei) => {
                        let em = &scene.emitters[ei as usize];
                        (
                            em.eval_environment(to_vec::<f64>(dir)).value(),
                            scene.emitter_pick_pdf(ei) * em.pdf_direct(&scene.shapes, hit.p, hit.p, glam::DVec3::ZERO, dir),
                        )
                    }
                    None => continue,
                },
            };
            let w = if bs.delta || ne == 0.0 { 1.0 } else { mis_power(bs.pdf * frac_b, pdf_l * frac_e) };
            result += bs.weight * le.scale(w / nb);
        }
        result
    }
}
