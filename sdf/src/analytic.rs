//! Analytic implicit surfaces with exact derivatives, for tests and scene building:
//! exact signed distance functions of a sphere, an axis-aligned box, a torus and a
//! plane (Lipschitz constant 1).

use glam::{DMat3, DVec3};

use crate::aabb::Aabb;
use crate::interval::Interval;
use crate::surface::{ImplicitSurface, Ray, RayHit};

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Sphere: φ(x) = |x − c| − r. At the centre (|∇φ| undefined) the gradient and
/// Hessian are returned as zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: DVec3,
    /// Radius (> 0).
    pub radius: f64,
}

impl Sphere {
    /// A sphere of radius `radius` around `center`.
    pub fn new(center: DVec3, radius: f64) -> Self {
        Self { center, radius }
    }

    /// Both roots of |o + t d − c| = r, t0 ≤ t1, if the line meets the sphere
    /// (numerically stable form of the quadratic).
    pub fn intersect_line(&self, ray: &Ray) -> Option<(f64, f64)> {
        let oc = ray.origin - self.center;
        let a = ray.dir.length_squared();
        let hb = oc.dot(ray.dir);
        let c = oc.length_squared() - self.radius * self.radius;
        let disc = hb * hb - a * c;
        if disc < 0.0 || a == 0.0 {
            return None;
        }
        let q = -(hb + hb.signum() * disc.sqrt());
        if q == 0.0 {
            return Some((0.0, 0.0));
        }
        let (r0, r1) = (q / a, c / q);
        Some((r0.min(r1), r0.max(r1)))
    }
}

impl ImplicitSurface for Sphere {
    fn value(&self, x: DVec3) -> f64 {
        (x - self.center).length() - self.radius
    }
    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        let d = x - self.center;
        let l = d.length();
        (l - self.radius, if l > 0.0 { d / l } else { DVec3::ZERO })
    }
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        let d = x - self.center;
        let l = d.length();
        if l == 0.0 {
            return (-self.radius, DVec3::ZERO, DMat3::ZERO);
        }
        let n = d / l;
        (l - self.radius, n, (DMat3::IDENTITY - outer(n, n)) * (1.0 / l))
    }
    fn bounding_box(&self) -> Aabb {
        Aabb::cube(self.center, self.radius)
    }
    fn lipschitz_bound(&self, _b: &Aabb) -> f64 {
        1.0
    }
    fn hessian_bound(&self, b: &Aabb) -> f64 {
        let d = b.distance(self.center);
        if d > 0.0 {
            1.0 / d
        } else {
            f64::INFINITY
        }
    }
    /// Exact: [dist(c, b), farthest corner] − r.
    fn value_bounds(&self, b: &Aabb) -> Interval {
        Interval::new(b.distance(self.center) - self.radius, b.max_distance(self.center) - self.radius)
    }
    fn first_hit(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
        let (t0, t1) = self.intersect_line(ray)?;
        [(t0, true), (t1, false)].into_iter().find(|&(t, _)| t > tmin && t <= tmax && t0 < t1).map(|(t, entering)| RayHit { t, entering })
    }
    fn line_crossings(&self, ray: &Ray, out: &mut Vec<RayHit>) {
        out.clear();
        if let Some((t0, t1)) = self.intersect_line(ray) {
            if t0 < t1 {
                out.push(RayHit { t: t0, entering: true });
                out.push(RayHit { t: t1, entering: false });
            }
        }
    }
}

/// Axis-aligned box with half extents `half` around `center`: the exact SDF
/// |max(q, 0)| + min(max_i q_i, 0), q = |x − c| − half. Inside, the gradient is the
/// axis of the nearest face and the Hessian is zero (piecewise linear; on the
/// medial planes the face of lowest axis index is taken).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxSdf {
    /// Centre.
    pub center: DVec3,
    /// Half side lengths (> 0).
    pub half: DVec3,
}

impl BoxSdf {
    /// A box of half extents `half` around `center`.
    pub fn new(center: DVec3, half: DVec3) -> Self {
        Self { center, half }
    }

    fn eval(&self, x: DVec3, want_h: bool) -> (f64, DVec3, DMat3) {
        let p = x - self.center;
        let s = DVec3::new(sgn(p.x), sgn(p.y), sgn(p.z));
        let q = p.abs() - self.half;
        let v = q.max(DVec3::ZERO);
        let out = v.length();
        if out > 0.0 {
            let g = s * v / out;
            let mut h = DMat3::ZERO;
            if want_h {
                let active = DVec3::new((q.x > 0.0) as i32 as f64, (q.y > 0.0) as i32 as f64, (q.z > 0.0) as i32 as f64);
                // ∂²|v|/∂x_i∂x_j = s_i s_j (δ_ij [q_i>0] − v_i v_j/|v|²)/|v|
                h = (DMat3::from_diagonal(active) - outer(v / out, v / out)) * (1.0 / out);
                let sm = DMat3::from_diagonal(s);
                h = sm * h * sm;
            }
            (out, g, h)
        } else {
            let a = if q.x >= q.y && q.x >= q.z {
                0
            } else if q.y >= q.z {
                1
            } else {
                2
            };
            let mut g = DVec3::ZERO;
            g[a] = s[a];
            (q[a], g, DMat3::ZERO)
        }
    }
}

fn sgn(x: f64) -> f64 {
    if x < 0.0 {
        -1.0
    } else {
        1.0
    }
}

impl ImplicitSurface for BoxSdf {
    fn value(&self, x: DVec3) -> f64 {
        self.eval(x, false).0
    }
    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        let (v, g, _) = self.eval(x, false);
        (v, g)
    }
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        self.eval(x, true)
    }
    fn bounding_box(&self) -> Aabb {
        Aabb::new(self.center - self.half, self.center + self.half)
    }
    fn lipschitz_bound(&self, _b: &Aabb) -> f64 {
        1.0
    }
    /// Outside the solid the distance to a convex set has ‖H‖ ≤ 1/φ; inside, the
    /// gradient jumps across the medial planes, so no bound is claimed there.
    fn hessian_bound(&self, b: &Aabb) -> f64 {
        let lo = self.value(b.center()) - b.radius();
        if lo > 0.0 {
            1.0 / lo
        } else {
            f64::INFINITY
        }
    }
}

/// Torus around the axis through `center` along +y: φ = |(ρ − R, y)| − r with
/// ρ the distance to the axis. On the axis (ρ = 0) the ρ-derivatives are taken as
/// zero; on the core circle (|(ρ − R, y)| = 0) gradient and Hessian are zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torus {
    /// Centre.
    pub center: DVec3,
    /// Radius of the core circle.
    pub major: f64,
    /// Radius of the tube (< `major`).
    pub minor: f64,
}

impl Torus {
    /// A torus with core radius `major` and tube radius `minor`, axis +y.
    pub fn new(center: DVec3, major: f64, minor: f64) -> Self {
        Self { center, major, minor }
    }

    fn eval(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        let p = x - self.center;
        let rho = (p.x * p.x + p.z * p.z).sqrt();
        let (grho, hrho) = if rho > 0.0 {
            let g = DVec3::new(p.x / rho, 0.0, p.z / rho);
            (g, (DMat3::from_diagonal(DVec3::new(1.0, 0.0, 1.0)) - outer(g, g)) * (1.0 / rho))
        } else {
            (DVec3::ZERO, DMat3::ZERO)
        };
        let (u, v) = (rho - self.major, p.y);
        let q = (u * u + v * v).sqrt();
        if q == 0.0 {
            return (-self.minor, DVec3::ZERO, DMat3::ZERO);
        }
        let (qu, qv) = (u / q, v / q);
        let q3 = q * q * q;
        let (quu, quv, qvv) = (v * v / q3, -u * v / q3, u * u / q3);
        let ey = DVec3::Y;
        let g = grho * qu + ey * qv;
        let h = hrho * qu + outer(grho, grho) * quu + (outer(grho, ey) + outer(ey, grho)) * quv + outer(ey, ey) * qvv;
        (q - self.minor, g, h)
    }

    /// Lower bound over `b` of the distance to the core circle and to the axis.
    fn clearances(&self, b: &Aabb) -> (f64, f64) {
        let m = b.center() - self.center;
        let rho = (m.x * m.x + m.z * m.z).sqrt();
        let q = ((rho - self.major).powi(2) + m.y * m.y).sqrt();
        (q - b.radius(), rho - b.radius())
    }
}

impl ImplicitSurface for Torus {
    fn value(&self, x: DVec3) -> f64 {
        self.eval(x).0
    }
    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        let (v, g, _) = self.eval(x);
        (v, g)
    }
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        self.eval(x)
    }
    fn bounding_box(&self) -> Aabb {
        let e = self.major + self.minor;
        Aabb::new(self.center - DVec3::new(e, self.minor, e), self.center + DVec3::new(e, self.minor, e))
    }
    fn lipschitz_bound(&self, _b: &Aabb) -> f64 {
        1.0
    }
    /// ‖H‖ ≤ 1/q + 1/ρ (tube curvature plus the revolution term) with q, ρ the
    /// smallest distances of the box to the core circle and to the axis.
    fn hessian_bound(&self, b: &Aabb) -> f64 {
        let (q, rho) = self.clearances(b);
        if q > 0.0 && rho > 0.0 {
            1.0 / q + 1.0 / rho
        } else {
            f64::INFINITY
        }
    }
}

/// Plane n·x = offset (φ = n·x − offset, n unit). A plane is unbounded; `extent`
/// is the part of it that counts as the surface for [`ImplicitSurface::bounding_box`]
/// and the ray queries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal (outside is where n·x > offset).
    pub normal: DVec3,
    /// Offset along the normal.
    pub offset: f64,
    /// The region of interest.
    pub extent: Aabb,
}

impl Plane {
    /// The plane n·x = offset (`normal` is normalized here) inside `extent`.
    pub fn new(normal: DVec3, offset: f64, extent: Aabb) -> Self {
        Self { normal: normal.normalize(), offset, extent }
    }

    /// The single crossing of the line with the plane inside `extent`, if any.
    pub fn crossing(&self, ray: &Ray) -> Option<RayHit> {
        let dn = self.normal.dot(ray.dir);
        if dn == 0.0 {
            return None;
        }
        let t = -self.value(ray.origin) / dn;
        self.extent.grown(1e-12 * self.extent.radius()).contains(ray.at(t)).then_some(RayHit { t, entering: dn < 0.0 })
    }
}

impl ImplicitSurface for Plane {
    fn value(&self, x: DVec3) -> f64 {
        self.normal.dot(x) - self.offset
    }
    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        (self.value(x), self.normal)
    }
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        (self.value(x), self.normal, DMat3::ZERO)
    }
    fn bounding_box(&self) -> Aabb {
        self.extent
    }
    fn lipschitz_bound(&self, _b: &Aabb) -> f64 {
        1.0
    }
    fn hessian_bound(&self, _b: &Aabb) -> f64 {
        0.0
    }
    /// Exact (φ is linear: extremes at corners).
    fn value_bounds(&self, b: &Aabb) -> Interval {
        let c = self.value(b.center());
        let r = (self.normal.abs() * b.size() * 0.5).element_sum();
        Interval::centered(c, r)
    }
    /// Exact up to rounding: ψ = n·(c − x) is linear.
    fn orientation_bounds(&self, b: &Aabb, c: DVec3) -> Interval {
        let m = b.center();
        let r = (self.normal.abs() * b.size() * 0.5).element_sum();
        Interval::centered(self.normal.dot(c - m), r)
    }
    fn first_hit(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
        self.crossing(ray).filter(|h| h.t > tmin && h.t <= tmax)
    }
    fn line_crossings(&self, ray: &Ray, out: &mut Vec<RayHit>) {
        out.clear();
        out.extend(self.crossing(ray));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::Ray;

    /// A box's faces are its bounding box's: rays entering through a face (here straight
    /// and slanted onto the top of a wide slab, jittered over it) must hit the face where
    /// it is, and line crossings must report both faces of the slab.
    #[test]
    fn rays_hit_the_faces_that_bound_a_box() {
        let slab = BoxSdf::new(DVec3::new(0.0, 0.0, -1.0), DVec3::new(6.0, 6.0, 1.0));
        let mut crossings = Vec::new();
        for k in 0..400 {
            let (x, y) = ((k % 20) as f64 * 0.173 - 1.7, (k / 20) as f64 * 0.131 - 1.3);
            let dir = DVec3::new(0.01 * (k % 7) as f64, -0.02 * (k % 5) as f64, -1.0).normalize();
            let ray = Ray::new(DVec3::new(x, y, 2.0), dir);
            let hit = slab.first_hit(&ray, 0.0, 10.0).unwrap_or_else(|| panic!("ray {k} misses the top face"));
            let p = ray.at(hit.t);
            assert!(p.z.abs() < 1e-6, "ray {k} hits at z = {}", p.z);
            slab.line_crossings(&Ray::new(DVec3::new(x, y, 2.0), DVec3::NEG_Z), &mut crossings);
            assert_eq!(crossings.len(), 2, "ray {k}: the top and the bottom face");
        }
    }
}
