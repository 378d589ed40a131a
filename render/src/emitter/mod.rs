//! Emitters: Mitsuba's `area` (on a shape, emitting on the side its normal points
//! to), `point`, `spot`, `directional`, `constant` and `envmap`, with
//! direct-illumination sampling (NEE) and emission sampling (light subpaths), each
//! paired with its density.
//!
//! The densities here are conditional on the emitter; the scene picks an emitter in
//! proportion to its power ([`Emitter::power`], docs/math.md (M33)).

mod distribution;
mod envmap;
mod spot;

use std::f64::consts::PI;

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Vector3};

pub use distribution::{Distribution1D, Distribution2D};
pub use envmap::EnvMap;
pub use spot::SpotLight;

use crate::math::{square_to_cosine_hemisphere, square_to_uniform_disk_concentric, square_to_uniform_sphere, Frame, UNIFORM_SPHERE_PDF};
use crate::shape::Shape;
use crate::spectrum::{Color, Rgb};

/// One emitter.
#[derive(Clone, Debug)]
pub enum Emitter {
    /// `area`: constant `radiance` leaving shape `shape` on its +normal side.
    Area {
        /// Index of the shape it is attached to.
        shape: u32,
        /// Emitted radiance.
        radiance: Color,
    },
    /// `point`: isotropic point light of radiant `intensity` at `position`.
    Point {
        /// Position.
        position: DVec3,
        /// Radiant intensity (W/sr).
        intensity: Color,
    },
    /// `spot`: a point light emitting into a cone ([`SpotLight`]).
    Spot(SpotLight),
    /// `directional`: irradiance `irradiance` arriving from infinitely far along the
    /// unit direction of travel `direction` (a delta in direction).
    Directional {
        /// Unit direction in which the light travels.
        direction: DVec3,
        /// Irradiance on a surface facing the light (W/m²).
        irradiance: Color,
    },
    /// `constant`: uniform environment radiance.
    Constant {
        /// Radiance from every direction.
        radiance: Color,
    },
    /// `envmap`.
    EnvMap(Box<EnvMap>),
}

/// Radiance leaving an area emitter of radiance `radiance` with unit normal `n` in
/// direction `w` (pointing away from the emitter): `radiance` if n·w > 0, else 0
/// (Mitsuba's `area`: one-sided, emits toward the normal). Generic for replay.
#[inline]
pub fn area_radiance<T: Real>(radiance: Color, n: Vector3<T>, w: Vector3<T>) -> Rgb<T> {
    if n.dot(w).value() > 0.0 {
        Rgb::constant(radiance)
    } else {
        Rgb::zero()
    }
}

/// A light sample for next-event estimation from a reference point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectSample {
    /// Point on the emitter (for an infinite or directional emitter: unused, the
    /// reference point).
    pub p: DVec3,
    /// Emitter normal at `p` (zero for point, spot, directional and infinite emitters).
    pub n: DVec3,
    /// Unit direction from the reference point toward the light.
    pub wi: DVec3,
    /// Distance to `p` (infinity for infinite emitters).
    pub dist: f64,
    /// Emitted radiance toward the reference point (for a point light: I/r², a spot
    /// I f(θ)/r², a directional light its irradiance).
    pub value: Color,
    /// Solid-angle density at the reference point (1 for a delta light).
    pub pdf: f64,
    /// Whether the sample is a delta (point, spot, directional): no MIS with BSDF
    /// sampling.
    pub delta: bool,
}

/// A sampled emitted ray (the first vertex of a light subpath).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmissionSample {
    /// Ray origin (on the emitter; for an infinite emitter on a disk outside the scene).
    pub p: DVec3,
    /// Emitter normal (zero for a point light; the ray direction for infinite ones).
    pub n: DVec3,
    /// Unit direction of light travel.
    pub dir: DVec3,
    /// Radiance (or intensity for a point light) carried along `dir`.
    pub le: Color,
    /// Positional density (area measure; 1 for a point light).
    pub pdf_pos: f64,
    /// Directional density (solid angle; 1 for a directional light, whose direction is
    /// a delta).
    pub pdf_dir: f64,
    /// Whether the position is a delta (point, spot).
    pub delta_pos: bool,
    /// Whether the emitter is at infinity.
    pub infinite: bool,
}

impl Emitter {
    /// Whether this emitter is at infinity (`constant`, `envmap`).
    pub fn is_infinite(&self) -> bool {
        matches!(self, Emitter::Constant { .. } | Emitter::EnvMap(_))
    }

    /// Whether its position is a delta (`point`, `spot`).
    pub fn is_delta_position(&self) -> bool {
        matches!(self, Emitter::Point { .. } | Emitter::Spot(_))
    }

    /// Whether its direction is a delta (`directional`).
    pub fn is_delta_direction(&self) -> bool {
        matches!(self, Emitter::Directional { .. })
    }

    /// Whether no path can hit it (a delta in position or direction): strategies that
    /// would have to, like BSDF sampling or s = 0 in BDPT, are never used for it.
    pub fn is_delta(&self) -> bool {
        self.is_delta_position() || self.is_delta_direction()
    }

    /// Emitted power (luminance), the emitter's weight in the scene's emitter selection
    /// (docs/math.md (M33)): πLA for an area light, 4πI for a point light, I ∫f dω for a
    /// spot, πR²E for a directional light and 4π²R² L̄ for an environment (L̄ its mean
    /// radiance over the sphere), R the radius of the sphere bounding the scene: the
    /// power that crosses a disk of radius R, what reaches the scene.
    pub fn power(&self, shapes: &[Shape], scene_radius: f64) -> f64 {
        let disk = PI * scene_radius * scene_radius;
        let p = match self {
            Emitter::Area { shape, radiance } => PI * radiance.luminance() * shapes[*shape as usize].area(),
            Emitter::Point { intensity, .. } => 4.0 * PI * intensity.luminance(),
            Emitter::Spot(s) => s.intensity.luminance() * s.solid_angle_weight(),
            Emitter::Directional { irradiance, .. } => irradiance.luminance() * disk,
            Emitter::Constant { radiance } => 4.0 * PI * radiance.luminance() * disk,
            Emitter::EnvMap(e) => 4.0 * PI * e.mean_luminance() * disk,
        };
        if p.is_finite() {
            p.max(0.0)
        } else {
            0.0
        }
    }

    /// Radiance arriving from an infinite emitter from world direction `d` (pointing
    /// away from the scene); black for finite emitters. Generic for replay.
    #[inline]
    pub fn eval_environment<T: Real>(&self, d: Vector3<T>) -> Rgb<T> {
        match self {
            Emitter::Constant { radiance } => Rgb::constant(*radiance),
            Emitter::EnvMap(e) => e.eval(d),
            _ => Rgb::zero(),
        }
    }

    /// Sample a point/direction for NEE from reference point `p_ref`.
    pub fn sample_direct(&self, shapes: &[Shape], p_ref: DVec3, u: DVec2) -> Option<DirectSample> {
        match self {
            Emitter::Area { shape, radiance } => {
                let s = &shapes[*shape as usize];
                let (p, n) = s.sample_area(u);
                let d = p - p_ref;
                let dist2 = d.length_squared();
                let dist = dist2.sqrt();
                if dist <= 0.0 {
                    return None;
                }
                let wi = d / dist;
                let cos = -n.dot(wi);
                if cos <= 0.0 {
                    return None;
                }
                let pdf = dist2 / (cos * s.area());
                Some(DirectSample { p, n, wi, dist, value: *radiance, pdf, delta: false })
            }
            Emitter::Point { position, intensity } => {
                let d = *position - p_ref;
                let dist2 = d.length_squared();
                if dist2 <= 0.0 {
                    return None;
                }
                let dist = dist2.sqrt();
                Some(DirectSample {
                    p: *position,
                    n: DVec3::ZERO,
                    wi: d / dist,
                    dist,
                    value: intensity.scale(1.0 / dist2),
                    pdf: 1.0,
                    delta: true,
                })
            }
            Emitter::Spot(spot) => {
                let d = spot.position - p_ref;
                let dist2 = d.length_squared();
                let f = spot.falloff_f64(-d);
                if dist2 <= 0.0 || f <= 0.0 {
                    return None;
                }
                let dist = dist2.sqrt();
                Some(DirectSample {
                    p: spot.position,
                    n: DVec3::ZERO,
                    wi: d / dist,
                    dist,
                    value: spot.intensity.scale(f / dist2),
                    pdf: 1.0,
                    delta: true,
                })
            }
            Emitter::Directional { direction, irradiance } => Some(DirectSample {
                p: p_ref,
                n: DVec3::ZERO,
                wi: -*direction,
                dist: f64::INFINITY,
                value: *irradiance,
                pdf: 1.0,
                delta: true,
            }),
            Emitter::Constant { radiance } => {
                let wi = square_to_uniform_sphere(u);
                Some(DirectSample {
                    p: p_ref,
                    n: DVec3::ZERO,
                    wi,
                    dist: f64::INFINITY,
                    value: *radiance,
                    pdf: UNIFORM_SPHERE_PDF,
                    delta: false,
                })
            }
            Emitter::EnvMap(e) => {
                let (wi, pdf) = e.sample([u.x, u.y])?;
                let value = e.eval(crate::math::to_vec::<f64>(wi));
                Some(DirectSample { p: p_ref, n: DVec3::ZERO, wi, dist: f64::INFINITY, value, pdf, delta: false })
            }
        }
    }

    /// Solid-angle density of [`Emitter::sample_direct`] from `p_ref` producing the
    /// point `p` with normal `n` on an area emitter, or direction `wi` for an infinite
    /// one (0 for delta lights).
    pub fn pdf_direct(&self, shapes: &[Shape], p_ref: DVec3, p: DVec3, n: DVec3, wi: DVec3) -> f64 {
        match self {
            Emitter::Area { shape, .. } => {
                let d = p - p_ref;
                let dist2 = d.length_squared();
                let cos = n.dot(d).abs() / dist2.sqrt();
                if cos <= 0.0 {
                    return 0.0;
                }
                dist2 / (cos * shapes[*shape as usize].area())
            }
            Emitter::Point { .. } | Emitter::Spot(_) | Emitter::Directional { .. } => 0.0,
            Emitter::Constant { .. } => UNIFORM_SPHERE_PDF,
            Emitter::EnvMap(e) => e.pdf(wi),
        }
    }

    /// Sample an emitted ray. `scene_center`/`scene_radius` bound the scene (for
    /// infinite and directional emitters, rays start on a disk of that radius facing
    /// the direction).
    pub fn sample_emission(
        &self,
        shapes: &[Shape],
        scene_center: DVec3,
        scene_radius: f64,
        u_pos: DVec2,
        u_dir: DVec2,
    ) -> Option<EmissionSample> {
        match self {
            Emitter::Area { shape, radiance } => {
                let s = &shapes[*shape as usize];
                let (p, n) = s.sample_area(u_pos);
                let local = square_to_cosine_hemisphere(u_dir);
                let dir = Frame::from_normal(n).to_world(local);
                Some(EmissionSample {
                    p,
                    n,
                    dir,
                    le: *radiance,
                    pdf_pos: 1.0 / s.area(),
                    pdf_dir: local.z / PI,
                    delta_pos: false,
                    infinite: false,
                })
            }
            Emitter::Point { position, intensity } => {
                let dir = square_to_uniform_sphere(u_dir);
                Some(EmissionSample {
                    p: *position,
                    n: DVec3::ZERO,
                    dir,
                    le: *intensity,
                    pdf_pos: 1.0,
                    pdf_dir: UNIFORM_SPHERE_PDF,
                    delta_pos: true,
                    infinite: false,
                })
            }
            Emitter::Spot(spot) => {
                let (dir, pdf_dir) = spot.sample_cone(u_dir);
                Some(EmissionSample {
                    p: spot.position,
                    n: DVec3::ZERO,
                    dir,
                    le: spot.intensity.scale(spot.falloff_f64(dir)),
                    pdf_pos: 1.0,
                    pdf_dir,
                    delta_pos: true,
                    infinite: false,
                })
            }
            Emitter::Directional { direction, irradiance } => {
                let dir = *direction;
                Some(EmissionSample {
                    p: disk_origin(scene_center, scene_radius, dir, u_pos),
                    n: dir,
                    dir,
                    le: *irradiance,
                    pdf_pos: 1.0 / (PI * scene_radius * scene_radius),
                    pdf_dir: 1.0,
                    delta_pos: false,
                    infinite: true,
                })
            }
            Emitter::Constant { .. } | Emitter::EnvMap(_) => {
                let (w_env, pdf_dir) = match self {
                    Emitter::EnvMap(e) => e.sample([u_dir.x, u_dir.y])?,
                    _ => (square_to_uniform_sphere(u_dir), UNIFORM_SPHERE_PDF),
                };
                let le = self.eval_environment(crate::math::to_vec::<f64>(w_env)).value();
                let dir = -w_env;
                Some(EmissionSample {
                    p: disk_origin(scene_center, scene_radius, dir, u_pos),
                    n: dir,
                    dir,
                    le,
                    pdf_pos: 1.0 / (PI * scene_radius * scene_radius),
                    pdf_dir,
                    delta_pos: false,
                    infinite: true,
                })
            }
        }
    }

    /// Densities (pdf_pos, pdf_dir) of [`Emitter::sample_emission`] for an emitted
    /// ray leaving `p` (normal `n`) in direction `dir`; for infinite emitters `dir` is
    /// the direction of travel (a delta direction has density 1 along itself).
    pub fn pdf_emission(&self, shapes: &[Shape], scene_radius: f64, n: DVec3, dir: DVec3) -> (f64, f64) {
        match self {
            Emitter::Area { shape, .. } => {
                let c = n.dot(dir);
                (1.0 / shapes[*shape as usize].area(), if c > 0.0 { c / PI } else { 0.0 })
            }
            Emitter::Point { .. } => (1.0, UNIFORM_SPHERE_PDF),
            Emitter::Spot(spot) => (1.0, spot.cone_pdf(dir)),
            Emitter::Directional { direction, .. } => {
                (1.0 / (PI * scene_radius * scene_radius), if dir.dot(*direction) > 1.0 - 1e-12 { 1.0 } else { 0.0 })
            }
            Emitter::Constant { .. } => (1.0 / (PI * scene_radius * scene_radius), UNIFORM_SPHERE_PDF),
            Emitter::EnvMap(e) => (1.0 / (PI * scene_radius * scene_radius), e.pdf(-dir)),
        }
    }
}

/// The origin of a ray of direction `dir` entering the scene's bounding sphere
/// (`center`, `radius`): a point uniform on the disk of that radius facing `dir`, moved
/// back by one radius (density 1/(πR²)).
fn disk_origin(center: DVec3, radius: f64, dir: DVec3, u: DVec2) -> DVec3 {
    let f = Frame::from_normal(dir);
    let d = square_to_uniform_disk_concentric(u);
    center + radius * (f.s * d.x + f.t * d.y) - dir * radius
}
