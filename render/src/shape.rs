//! Shapes: implicit surfaces (from `isopath-sdf`, differentiable), Mitsuba's
//! analytic primitives (`rectangle`, `disk`, `cube`) and triangle meshes (`obj`, `ply`:
//! [`crate::mesh`]), the last two not differentiable, with ray intersection and uniform
//! area sampling (for area emitters).
//!
//! Mitsuba conventions: `rectangle` is \[−1,1\]² in the z = 0 plane with normal +z,
//! `disk` the unit disk in z = 0 with normal +z, `cube` \[−1,1\]³ with outward normals,
//! each placed by `to_world`; `sphere` (`center`, `radius`) is an implicit analytic
//! sphere here so that it can be differentiated later. `flip_normals` inverts the
//! normal (and so which side a one-sided BSDF or an area emitter faces).

use std::sync::Arc;

use glam::{DVec2, DVec3};
use isopath_sdf::{Aabb, ImplicitSurface, Ray};

use crate::math::{square_to_uniform_disk_concentric, square_to_uniform_sphere, Transform};
use crate::mesh::Mesh;
use crate::occupancy::Occupancy;

/// Index of a shape in [`crate::scene::Scene::shapes`].
pub type ShapeId = u32;

/// The geometry of a shape.
#[derive(Clone)]
pub enum Geometry {
    /// An implicit surface φ = 0 in world space (normal ∇φ/|∇φ|). `sphere` records
    /// the analytic centre and radius when the surface is a sphere, so that an area
    /// emitter on it can be sampled.
    Implicit {
        /// The surface.
        surface: Arc<dyn ImplicitSurface>,
        /// Centre and radius when the surface is an analytic sphere.
        sphere: Option<(DVec3, f64)>,
    },
    /// `rectangle`: \[−1,1\]², z = 0, normal +z, placed by the transform.
    Rectangle(Transform),
    /// `disk`: unit disk, z = 0, normal +z.
    Disk(Transform),
    /// `cube`: \[−1,1\]³.
    Cube(Transform),
    /// `obj` / `ply`: a world-space triangle mesh (shared between clones of a scene).
    Mesh(Arc<Mesh>),
}

impl std::fmt::Debug for Geometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Geometry::Implicit { sphere, .. } => write!(f, "Implicit {{ sphere: {sphere:?} }}"),
            Geometry::Rectangle(t) => write!(f, "Rectangle({:?})", t.m),
            Geometry::Disk(t) => write!(f, "Disk({:?})", t.m),
            Geometry::Cube(t) => write!(f, "Cube({:?})", t.m),
            Geometry::Mesh(m) => write!(f, "Mesh({} triangles)", m.triangle_count()),
        }
    }
}

/// A shape of the scene: geometry, material and (optionally) the emitter on it.
#[derive(Clone, Debug)]
pub struct Shape {
    /// The geometry.
    pub geometry: Geometry,
    /// Index of its material (BSDF) in [`crate::scene::Scene::materials`].
    pub bsdf: u32,
    /// Index of its area emitter in [`crate::scene::Scene::emitters`], if any.
    pub emitter: Option<u32>,
    /// Mitsuba `flip_normals`.
    pub flip_normals: bool,
    /// World bounding box (ray culling; for implicit surfaces the union of the
    /// occupied cells of [`Shape::occupancy`]).
    pub bbox: Aabb,
    /// Implicit surfaces: the coarse occupancy grid of the zero set, tested before
    /// sphere tracing.
    pub occupancy: Option<Box<Occupancy>>,
    /// Surface area, computed once (0 where the shape cannot be sampled).
    area: f64,
    /// Unit normal of a planar shape (`rectangle`, `disk`) before `flip_normals`.
    plane_normal: DVec3,
    /// The XML `id`, or empty.
    pub name: String,
}

/// A ray–shape intersection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter (world units when the direction is unit).
    pub t: f64,
    /// World position.
    pub p: DVec3,
    /// Unit geometric normal (outward for implicit surfaces, +z side for planar
    /// primitives, the face normal of a triangle; flipped with `flip_normals`). For an
    /// implicit surface it is ∇φ/|∇φ| at the hit. Ray offsets, area-measure
    /// conversions and the side an emitter radiates from use it.
    pub n: DVec3,
    /// Unit shading normal: the interpolated vertex normal of a smooth-shaded mesh
    /// (docs/math.md#shading-normals), `n` everywhere else. BSDF frames use it.
    pub ns: DVec3,
    /// Which shape.
    pub shape: ShapeId,
    /// Surface (texture) coordinates at the hit, Mitsuba's parameterization of the
    /// shape ([`Shape::uv`]).
    pub uv: DVec2,
}

/// What [`Shape::intersect`] finds, normals before `flip_normals`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeHit {
    /// Ray parameter.
    pub t: f64,
    /// Unit geometric normal.
    pub n: DVec3,
    /// Unit shading normal where it differs from `n` (smooth-shaded meshes).
    pub shading: Option<DVec3>,
    /// Texture coordinates of a mesh hit; other shapes' come from [`Shape::uv`] of the
    /// hit point.
    pub uv: Option<DVec2>,
}

impl ShapeHit {
    /// A hit whose shading normal is its geometric one and whose uv comes from the point.
    #[inline]
    pub fn flat(t: f64, n: DVec3) -> Self {
        ShapeHit { t, n, shading: None, uv: None }
    }
}

/// The corners of a `rectangle` placed by `t`, in order around it.
pub fn rectangle_corners(t: &Transform) -> [DVec3; 4] {
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, y)| t.point(DVec3::new(x, y, 0.0)))
}

/// One of a `cube`'s twelve edges: its ends and its two faces' outward unit normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubeEdge {
    /// One end.
    pub a: DVec3,
    /// The other end.
    pub b: DVec3,
    /// The outward normals of the two faces that meet there.
    pub normals: [DVec3; 2],
}

/// The twelve edges of a `cube` placed by `t`: each runs along one axis at the corner
/// signs of the other two, between the faces of those two axes.
pub fn cube_edges(t: &Transform) -> [CubeEdge; 12] {
    std::array::from_fn(|i| {
        let (k, (s1, s2)) = (i / 4, [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)][i % 4]);
        let (a1, a2) = ((k + 1) % 3, (k + 2) % 3);
        let (mut lo, mut n1, mut n2) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        lo[a1] = s1;
        lo[a2] = s2;
        n1[a1] = s1;
        n2[a2] = s2;
        let mut hi = lo;
        lo[k] = -1.0;
        hi[k] = 1.0;
        CubeEdge { a: t.point(lo), b: t.point(hi), normals: [t.normal(n1).normalize(), t.normal(n2).normalize()] }
    })
}

/// Slab test of a ray against a box: the parameter interval inside it.
#[inline]
pub fn ray_box(b: &Aabb, o: DVec3, inv_d: DVec3, tmax: f64) -> Option<(f64, f64)> {
    let t0 = (b.min - o) * inv_d;
    let t1 = (b.max - o) * inv_d;
    let lo = t0.min(t1).max_element().max(0.0);
    let hi = t0.max(t1).min_element().min(tmax);
    if lo <= hi {
        Some((lo, hi))
    } else {
        None
    }
}

impl Shape {
    /// A shape with geometry, BSDF index and no emitter; computes its bounding box.
    pub fn new(geometry: Geometry, bsdf: u32) -> Self {
        let occupancy = match &geometry {
            Geometry::Implicit { surface, .. } => Some(Box::new(Occupancy::build(surface.as_ref()))),
            _ => None,
        };
        let bbox = match &geometry {
            Geometry::Implicit { .. } => occupancy.as_ref().map_or(Aabb::new(DVec3::ZERO, DVec3::ZERO), |o| o.tight),
            Geometry::Rectangle(t) | Geometry::Disk(t) => {
                let pts = [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)].map(|(x, y)| t.point(DVec3::new(x, y, 0.0)));
                Aabb::from_points(pts)
            }
            Geometry::Cube(t) => Aabb::from_points(Aabb::new(DVec3::NEG_ONE, DVec3::ONE).corners().map(|c| t.point(c))),
            Geometry::Mesh(m) => m.bbox(),
        };
        let pad = 1e-7 * (1.0 + bbox.max.abs().max(bbox.min.abs()).max_element());
        let plane_normal = match &geometry {
            Geometry::Rectangle(t) | Geometry::Disk(t) => t.normal(DVec3::Z).normalize(),
            _ => DVec3::ZERO,
        };
        let mut s = Shape {
            geometry,
            bsdf,
            emitter: None,
            flip_normals: false,
            bbox: bbox.grown(pad),
            name: String::new(),
            area: 0.0,
            plane_normal,
            occupancy,
        };
        s.area = s.compute_area();
        s
    }

    /// Whether this shape is an implicit surface (a differentiable vertex in the
    /// estimators' sense when the surface has parameters or can move).
    pub fn is_implicit(&self) -> bool {
        matches!(self.geometry, Geometry::Implicit { .. })
    }

    /// The implicit surface, if any.
    pub fn implicit(&self) -> Option<&Arc<dyn ImplicitSurface>> {
        match &self.geometry {
            Geometry::Implicit { surface, .. } => Some(surface),
            _ => None,
        }
    }

    /// First intersection with t ∈ (tmin, tmax] of the ray o + t d (d unit).
    /// `inv_d` = 1/d component-wise. Normals are before `flip_normals`.
    #[inline]
    pub fn intersect(&self, o: DVec3, d: DVec3, inv_d: DVec3, tmin: f64, tmax: f64) -> Option<ShapeHit> {
        let (lo, hi) = ray_box(&self.bbox, o, inv_d, tmax)?;
        if hi < tmin {
            return None;
        }
        match &self.geometry {
            Geometry::Implicit { surface, .. } => {
                if !self.occupancy.as_ref().is_none_or(|occ| occ.crosses(o, d, inv_d, lo.max(tmin), hi)) {
                    return None;
                }
                let ray = Ray::new(o, d);
                let h = surface.first_hit(&ray, tmin.max(lo * 0.999_999), hi.min(tmax))?;
                if h.t <= tmin || h.t > tmax {
                    return None;
                }
                let (_, g) = surface.value_grad(ray.at(h.t));
                let l = g.length();
                let n = if l > 0.0 && l.is_finite() { g / l } else { -d };
                Some(ShapeHit::flat(h.t, n))
            }
            Geometry::Rectangle(t) | Geometry::Disk(t) => {
                let lo_ = t.inv.transform_point3(o);
                let ld = t.inv.transform_vector3(d);
                if ld.z == 0.0 {
                    return None;
                }
                let tt = -lo_.z / ld.z;
                if tt <= tmin || tt > tmax {
                    return None;
                }
                let x = lo_.x + tt * ld.x;
                let y = lo_.y + tt * ld.y;
                let inside = match self.geometry {
                    Geometry::Disk(_) => x * x + y * y <= 1.0,
                    _ => x.abs() <= 1.0 && y.abs() <= 1.0,
                };
                if !inside {
                    return None;
                }
                Some(ShapeHit::flat(tt, self.plane_normal))
            }
            Geometry::Cube(t) => {
                let lo_ = t.inv.transform_point3(o);
                let ld = t.inv.transform_vector3(d);
                let inv = ld.recip();
                let t0 = (DVec3::NEG_ONE - lo_) * inv;
                let t1 = (DVec3::ONE - lo_) * inv;
                let near = t0.min(t1);
                let far = t0.max(t1);
                let tn = near.max_element();
                let tf = far.min_element();
                if tn > tf {
                    return None;
                }
                let (tt, axis_vals) = if tn > tmin { (tn, near) } else { (tf, far) };
                if tt <= tmin || tt > tmax {
                    return None;
                }
                let axis = if axis_vals.x == tt {
                    0
                } else if axis_vals.y == tt {
                    1
                } else {
                    2
                };
                let pl = lo_ + tt * ld;
                let mut nl = DVec3::ZERO;
                nl[axis] = pl[axis].signum();
                Some(ShapeHit::flat(tt, t.normal(nl).normalize()))
            }
            Geometry::Mesh(m) => {
                let h = m.intersect(o, d, inv_d, tmin, tmax)?;
                Some(ShapeHit {
                    t: h.t,
                    n: m.face_normal(h.tri),
                    shading: m.has_vertex_normals().then(|| m.shading_normal(h.tri, h.bary)),
                    uv: Some(m.uv(h.tri, h.bary)),
                })
            }
        }
    }

    /// Whether the ray o + t d hits this shape for t ∈ (tmin, tmax) (shadow rays: no
    /// normal is computed).
    #[inline]
    pub fn occludes(&self, o: DVec3, d: DVec3, inv_d: DVec3, tmin: f64, tmax: f64) -> bool {
        match &self.geometry {
            Geometry::Implicit { surface, .. } => {
                let Some((lo, hi)) = ray_box(&self.bbox, o, inv_d, tmax) else { return false };
                if hi < tmin || !self.occupancy.as_ref().is_none_or(|occ| occ.crosses(o, d, inv_d, lo.max(tmin), hi)) {
                    return false;
                }
                surface.first_hit(&Ray::new(o, d), tmin.max(lo * 0.999_999), hi.min(tmax)).is_some_and(|h| h.t > tmin && h.t < tmax)
            }
            Geometry::Mesh(m) => ray_box(&self.bbox, o, inv_d, tmax).is_some() && m.occludes(o, d, inv_d, tmin, tmax),
            _ => self.intersect(o, d, inv_d, tmin, tmax).is_some_and(|h| h.t < tmax),
        }
    }

    /// Texture coordinates of the surface point `p` in Mitsuba's parameterization:
    /// `rectangle` ((x+1)/2, (y+1)/2) of the local point; `disk` (r, φ/2π); an analytic
    /// `sphere` (φ/2π, θ/π) of the local direction (φ = atan2(y, x) in [0, 2π), θ the polar
    /// angle from +z); `cube` the local face coordinates ((a+1)/2, (b+1)/2) of its two
    /// in-face axes; other implicit surfaces have no parameterization (0, 0), nor has a
    /// point of a mesh (its coordinates come with the hit, [`Shape::intersect`]).
    pub fn uv(&self, p: DVec3) -> DVec2 {
        match &self.geometry {
            Geometry::Rectangle(t) => {
                let l = t.inv.transform_point3(p);
                DVec2::new(0.5 * (l.x + 1.0), 0.5 * (l.y + 1.0))
            }
            Geometry::Disk(t) => {
                let l = t.inv.transform_point3(p);
                DVec2::new(l.x.hypot(l.y), unit_turn(l.y.atan2(l.x)))
            }
            Geometry::Implicit { sphere: Some((c, _)), .. } => {
                let d = (p - *c).normalize_or_zero();
                DVec2::new(unit_turn(d.y.atan2(d.x)), d.z.clamp(-1.0, 1.0).acos() / std::f64::consts::PI)
            }
            Geometry::Implicit { sphere: None, .. } | Geometry::Mesh(_) => DVec2::ZERO,
            Geometry::Cube(t) => {
                let l = t.inv.transform_point3(p);
                let axis = l.abs().max_position();
                let (a, b) = (l[(axis + 1) % 3], l[(axis + 2) % 3]);
                DVec2::new(0.5 * (a + 1.0), 0.5 * (b + 1.0))
            }
        }
    }

    /// Surface area (0 for an implicit surface other than a sphere: not sampleable).
    #[inline]
    pub fn area(&self) -> f64 {
        self.area
    }

    fn compute_area(&self) -> f64 {
        match &self.geometry {
            Geometry::Implicit { sphere, .. } => sphere.map_or(0.0, |(_, r)| 4.0 * std::f64::consts::PI * r * r),
            Geometry::Rectangle(t) => 4.0 * t.vector(DVec3::X).cross(t.vector(DVec3::Y)).length(),
            Geometry::Disk(t) => std::f64::consts::PI * t.vector(DVec3::X).cross(t.vector(DVec3::Y)).length(),
            Geometry::Cube(t) => (0..3).map(|a| 2.0 * cube_face_area(t, a)).sum(),
            Geometry::Mesh(m) => m.area(),
        }
    }

    /// Whether [`Shape::sample_area`] works for this shape.
    pub fn can_sample(&self) -> bool {
        self.area() > 0.0
    }

    /// A point uniformly distributed over the surface (density 1/area), with its
    /// unit normal (after `flip_normals`).
    pub fn sample_area(&self, u: DVec2) -> (DVec3, DVec3) {
        let (p, n) = match &self.geometry {
            Geometry::Implicit { sphere, .. } => {
                let (c, r) = sphere.unwrap_or((DVec3::ZERO, 0.0));
                let d = square_to_uniform_sphere(u);
                (c + r * d, d)
            }
            Geometry::Rectangle(t) => {
                let q = DVec3::new(2.0 * u.x - 1.0, 2.0 * u.y - 1.0, 0.0);
                (t.point(q), self.plane_normal)
            }
            Geometry::Disk(t) => {
                let q = square_to_uniform_disk_concentric(u);
                (t.point(DVec3::new(q.x, q.y, 0.0)), self.plane_normal)
            }
            Geometry::Cube(t) => {
                let w: [f64; 3] = [0, 1, 2].map(|a| cube_face_area(t, a));
                let total = 2.0 * (w[0] + w[1] + w[2]);
                let mut x = u.x * total;
                let mut face = 5;
                for f in 0..6 {
                    if x < w[f / 2] {
                        face = f;
                        break;
                    }
                    x -= w[f / 2];
                }
                let ux = (x / w[face / 2]).clamp(0.0, 1.0);
                let axis = face / 2;
                let sign = if face % 2 == 0 { 1.0 } else { -1.0 };
                let mut q = DVec3::ZERO;
                q[axis] = sign;
                q[(axis + 1) % 3] = 2.0 * ux - 1.0;
                q[(axis + 2) % 3] = 2.0 * u.y - 1.0;
                let mut nl = DVec3::ZERO;
                nl[axis] = sign;
                (t.point(q), t.normal(nl).normalize())
            }
            Geometry::Mesh(m) => m.sample_area(u),
        };
        (p, if self.flip_normals { -n } else { n })
    }
}

/// An angle in (−π, π] as a fraction of a turn in [0, 1).
fn unit_turn(angle: f64) -> f64 {
    let f = angle / (2.0 * std::f64::consts::PI);
    if f < 0.0 {
        f + 1.0
    } else {
        f
    }
}

/// Area of one face of the transformed cube orthogonal to local axis `a` (a face is
/// 2×2 in local units).
fn cube_face_area(t: &Transform, a: usize) -> f64 {
    let mut e1 = DVec3::ZERO;
    let mut e2 = DVec3::ZERO;
    e1[(a + 1) % 3] = 1.0;
    e2[(a + 2) % 3] = 1.0;
    4.0 * t.vector(e1).cross(t.vector(e2)).length()
}
