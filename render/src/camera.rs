//! The `perspective` sensor: a pinhole camera with Mitsuba 3's conventions.
//!
//! Camera space looks along +z; `lookat` puts camera +x to the left (x = up × dir),
//! +y up. Film coordinates (sx, sy) ∈ \[0,1\]², (0,0) the top-left corner, map to the
//! z = 1 plane point (x', y') = (tan(fov_x/2)(1 − 2 sx), tan(fov_x/2)(1 − 2 sy)/aspect)
//! (Mitsuba's `perspective_projection`: scale(−½, −½·aspect)·translate(−1, −1/aspect)·
//! perspective(fov_x)). `fov_axis` converts the given `fov` to fov_x.

use glam::DVec3;
use isopath_autodiff::{Real, Vector3};

use crate::math::{to_dvec, Transform};

/// Which film axis the `fov` angle spans (Mitsuba's `fov_axis`, default `x`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    /// Horizontal.
    X,
    /// Vertical.
    Y,
    /// Diagonal.
    Diagonal,
    /// The smaller of the two axes.
    Smaller,
    /// The larger of the two axes.
    Larger,
}

/// A pinhole camera.
#[derive(Clone, Debug)]
pub struct PerspectiveCamera {
    /// Camera → world.
    pub to_world: Transform,
    /// Horizontal field of view in degrees.
    pub fov_x_deg: f64,
    /// Film width / height.
    pub aspect: f64,
    /// Rays start at this distance along the view axis (Mitsuba `near_clip`, 1e-2).
    pub near_clip: f64,
    /// Rays end at this distance (Mitsuba `far_clip`, 1e4).
    pub far_clip: f64,
    tan_half: f64,
    position: DVec3,
    forward: DVec3,
}

/// Where a world direction from the camera lands on the film, and its importance.
#[derive(Clone, Copy, Debug)]
pub struct FilmProjection {
    /// Film coordinates in \[0,1\]².
    pub film: [f64; 2],
    /// W_e(ω) = 1/(A cos³θ) in solid-angle measure without the camera-side cosine, A
    /// the area of the image rectangle on the z = 1 plane (normalized so that
    /// ∫ W_e dω = 1 over the image; pixel values are averages).
    pub importance: f64,
    /// cos θ between the view axis and the direction.
    pub cos_theta: f64,
}

impl PerspectiveCamera {
    /// A camera from `to_world`, the `fov` angle in degrees along `axis`, and the
    /// film aspect ratio.
    pub fn new(to_world: Transform, fov_deg: f64, axis: FovAxis, aspect: f64) -> Self {
        let t = (fov_deg.to_radians() * 0.5).tan();
        let diag = (1.0 + 1.0 / (aspect * aspect)).sqrt();
        let tan_x = match axis {
            FovAxis::X => t,
            FovAxis::Y => t * aspect,
            FovAxis::Diagonal => t / diag,
            FovAxis::Smaller => {
                if aspect > 1.0 {
                    t * aspect
                } else {
                    t
                }
            }
            FovAxis::Larger => {
                if aspect > 1.0 {
                    t
                } else {
                    t * aspect
                }
            }
        };
        let position = to_world.point(DVec3::ZERO);
        let forward = to_world.vector(DVec3::Z).normalize();
        PerspectiveCamera {
            to_world,
            fov_x_deg: 2.0 * tan_x.atan().to_degrees(),
            aspect,
            near_clip: 1e-2,
            far_clip: 1e4,
            tan_half: tan_x,
            position,
            forward,
        }
    }

    /// The same camera (field of view, aspect, clip planes) placed by `to_world`: the
    /// sensor at a moved pose.
    pub fn with_to_world(&self, to_world: Transform) -> Self {
        let mut moved = PerspectiveCamera::new(to_world, self.fov_x_deg, FovAxis::X, self.aspect);
        moved.near_clip = self.near_clip;
        moved.far_clip = self.far_clip;
        moved
    }

    /// The pinhole position in world space.
    pub fn position(&self) -> DVec3 {
        self.position
    }

    /// The unit view axis in world space.
    pub fn forward(&self) -> DVec3 {
        self.forward
    }

    /// Camera-space direction (not normalized, z = 1) through film point (sx, sy);
    /// generic so that the estimators can replay it.
    #[inline]
    pub fn local_direction<T: Real>(&self, sx: T, sy: T) -> Vector3<T> {
        let one = T::one();
        let two = T::from_f64(2.0);
        let t = T::from_f64(self.tan_half);
        Vector3::new((one - two * sx) * t, (one - two * sy) * t / T::from_f64(self.aspect), one)
    }

    /// World-space unit direction through film point (sx, sy) ∈ \[0,1\]².
    #[inline]
    pub fn direction(&self, sx: f64, sy: f64) -> DVec3 {
        self.to_world.vector(to_dvec(self.local_direction(sx, sy))).normalize()
    }

    /// The ray through film point (sx, sy) between the clip planes (which are
    /// perpendicular to the view axis): its unit direction and the ray parameters at
    /// which it crosses the near and the far clip plane.
    #[inline]
    pub fn clipped_ray(&self, sx: f64, sy: f64) -> (DVec3, f64, f64) {
        let dir = self.direction(sx, sy);
        let cos = dir.dot(self.forward).max(1e-6);
        (dir, self.near_clip / cos, self.far_clip / cos)
    }

    /// Area of the image rectangle on the camera-space z = 1 plane.
    #[inline]
    pub fn image_plane_area(&self) -> f64 {
        4.0 * self.tan_half * self.tan_half / self.aspect
    }

    /// Project a world direction leaving the camera onto the film plane; `None` only
    /// behind the camera (film coordinates outside \[0,1\]² are returned too, since a
    /// reconstruction filter reaches past the border; the splatter clips pixels).
    pub fn project(&self, dir: DVec3) -> Option<FilmProjection> {
        let d = self.to_world.inv.transform_vector3(dir);
        if d.z <= 0.0 {
            return None;
        }
        let x = d.x / d.z;
        let y = d.y / d.z;
        let sx = 0.5 * (1.0 - x / self.tan_half);
        let sy = 0.5 * (1.0 - y * self.aspect / self.tan_half);
        let cos = d.z / d.length();
        Some(FilmProjection { film: [sx, sy], importance: 1.0 / (self.image_plane_area() * cos * cos * cos), cos_theta: cos })
    }

    /// Solid-angle density of a camera ray direction drawn uniformly over the image
    /// (the camera strategy's density in BDPT's MIS): 1/(A cos³θ) for every forward
    /// direction (not clipped at the film border, so that filter-padded samples keep
    /// consistent MIS weights), 0 behind the camera.
    pub fn pdf_direction(&self, dir: DVec3) -> f64 {
        self.project(dir).map_or(0.0, |p| p.importance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::look_at;

    fn cam() -> PerspectiveCamera {
        let t = look_at(DVec3::new(1.0, -2.0, 0.5), DVec3::new(0.0, 0.3, 0.2), DVec3::Z).unwrap();
        PerspectiveCamera::new(t, 50.0, FovAxis::X, 1.5)
    }

    #[test]
    fn project_inverts_direction() {
        let c = cam();
        for &(sx, sy) in &[(0.5, 0.5), (0.1, 0.9), (0.93, 0.02)] {
            let p = c.project(c.direction(sx, sy)).unwrap();
            assert!((p.film[0] - sx).abs() < 1e-12 && (p.film[1] - sy).abs() < 1e-12);
        }
        assert!(c.project(-c.forward()).is_none());
    }

    /// ∫ W_e dω over the image is 1 (pixel values are averages): the light-tracing
    /// normalization. Quadrature over the film: dω = dA_plane cos³θ.
    #[test]
    fn importance_integrates_to_one_over_the_image() {
        let c = cam();
        let n = 400;
        let mut total = 0.0;
        for i in 0..n {
            for j in 0..n {
                let (sx, sy) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
                let p = c.project(c.direction(sx, sy)).unwrap();
                let da = c.image_plane_area() / (n * n) as f64;
                total += p.importance * da * p.cos_theta.powi(3);
            }
        }
        assert!((total - 1.0).abs() < 1e-9, "∫ W_e dω = {total}");
    }
}
