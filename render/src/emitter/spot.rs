//! Mitsuba's `spot`: a point light emitting into a cone around its local +z axis, with
//! intensity I·f(θ) (docs/math.md (M32)): f = 1 inside the beam (θ ≤ beam_width), falling
//! linearly in angle to 0 at `cutoff_angle` (Mitsuba 3 `spot.cpp`, `falloff_curve`).

use std::f64::consts::PI;

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

use crate::math::{Frame, Transform};
use crate::spectrum::Color;

/// A spot light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    /// Position (the image of the local origin).
    pub position: DVec3,
    /// Frame whose normal is the cone's axis (the image of local +z).
    pub frame: Frame,
    /// Intensity on the axis (W/sr).
    pub intensity: Color,
    cutoff: f64,
    beam: f64,
    cos_cutoff: f64,
    cos_beam: f64,
}

impl SpotLight {
    /// Placed by `to_world` (looking down its local +z), `cutoff_deg` the angle where the
    /// light ends, `beam_deg` (≤ cutoff) where the falloff starts; `None` unless
    /// 0 < beam ≤ cutoff ≤ 90° and the axis is finite.
    pub fn new(to_world: &Transform, intensity: Color, cutoff_deg: f64, beam_deg: f64) -> Option<Self> {
        let axis = to_world.vector(DVec3::Z).normalize();
        if !(axis.is_finite() && beam_deg > 0.0 && beam_deg <= cutoff_deg && cutoff_deg <= 90.0) {
            return None;
        }
        let (cutoff, beam) = (cutoff_deg.to_radians(), beam_deg.to_radians());
        Some(SpotLight {
            position: to_world.point(DVec3::ZERO),
            frame: Frame::from_normal(axis),
            intensity,
            cutoff,
            beam,
            cos_cutoff: cutoff.cos(),
            cos_beam: beam.cos(),
        })
    }

    /// f(θ) for the direction `d` (from the light, any length), generic so that the
    /// estimators can differentiate through the receiving point.
    #[inline]
    pub fn falloff<T: Real>(&self, d: Vector3<T>) -> T {
        let a = self.frame.n;
        self.falloff_about(Vector3::new(T::from_f64(a.x), T::from_f64(a.y), T::from_f64(a.z)), d)
    }

    /// f(θ) for the direction `d` about the unit cone axis `axis` in place of the spot's
    /// own (a rotated spot on the tape: f depends on its frame through the axis only).
    #[inline]
    pub fn falloff_about<T: Real>(&self, axis: Vector3<T>, d: Vector3<T>) -> T {
        let len = d.length();
        if len.value() <= 0.0 {
            return T::zero();
        }
        let cos = d.dot(axis) / (len * axis.length());
        if cos.value() <= self.cos_cutoff {
            T::zero()
        } else if cos.value() >= self.cos_beam {
            T::one()
        } else {
            (T::from_f64(self.cutoff) - cos.acos()) * T::from_f64(1.0 / (self.cutoff - self.beam))
        }
    }

    /// f(θ) for a world direction (f64).
    #[inline]
    pub fn falloff_f64(&self, d: DVec3) -> f64 {
        self.falloff(crate::math::to_vec::<f64>(d))
    }

    /// ∫ f dω over the sphere: 2π (1 − cos b) + 2π ∫_b^c (c − θ)/(c − b) sin θ dθ
    /// = 2π (1 + (sin b − sin c)/(c − b)) (2π (1 − cos c) when b = c).
    pub fn solid_angle_weight(&self) -> f64 {
        let (b, c) = (self.beam, self.cutoff);
        if c - b < 1e-12 {
            2.0 * PI * (1.0 - self.cos_cutoff)
        } else {
            2.0 * PI * (1.0 + (b.sin() - c.sin()) / (c - b))
        }
    }

    /// A direction uniform in the cone θ ≤ cutoff and its solid-angle density (Mitsuba's
    /// `sample_ray`).
    pub fn sample_cone(&self, u: DVec2) -> (DVec3, f64) {
        let cos = 1.0 - u.x * (1.0 - self.cos_cutoff);
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        (self.frame.to_world(DVec3::new(sin * phi.cos(), sin * phi.sin(), cos)), self.cone_pdf_inside())
    }

    fn cone_pdf_inside(&self) -> f64 {
        1.0 / (2.0 * PI * (1.0 - self.cos_cutoff))
    }

    /// Density of [`SpotLight::sample_cone`] for the unit direction `d`.
    pub fn cone_pdf(&self, d: DVec3) -> f64 {
        if d.dot(self.frame.n) > self.cos_cutoff {
            self.cone_pdf_inside()
        } else {
            0.0
        }
    }
}
