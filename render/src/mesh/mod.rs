//! Triangle meshes (Mitsuba's `obj` and `ply` shapes): vertices placed in world space
//! by `to_world`, a [`Bvh`] over the triangles, Möller–Trumbore ray tests in f64, and
//! uniform area sampling through a per-triangle area CDF (area emitters on meshes).
//!
//! Meshes are static: they take part in light transport but have no parameters.
//! A hit has two normals: the geometric (face) normal, for ray offsets and measure
//! conversions, and the shading normal ([`Mesh::shading_normal`]: the vertex normals
//! interpolated, unless `face_normals`), for BSDF frames (docs/math.md#shading-normals).

mod edges;
mod obj;
mod ply;

use glam::{DVec2, DVec3};
use isopath_sdf::Aabb;

pub use obj::read_obj;
pub use ply::{parse_ply, read_ply};

pub use edges::MeshEdge;

use std::sync::{Arc, OnceLock};

use crate::bvh::Bvh;
use crate::emitter::Distribution1D;
use crate::math::Transform;

/// Most triangles in a leaf of a mesh's hierarchy.
const LEAF_SIZE: usize = 4;

/// A mesh as read from a file, in its own coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Vertex normals (empty, or one per vertex).
    pub normals: Vec<DVec3>,
    /// Vertex texture coordinates (empty, or one per vertex).
    pub uvs: Vec<DVec2>,
    /// Triangles (indices into the vertices).
    pub triangles: Vec<[u32; 3]>,
}

/// A triangle ready for ray tests: a vertex and two edges.
#[derive(Clone, Copy, Debug)]
struct Tri {
    p0: DVec3,
    e1: DVec3,
    e2: DVec3,
}

/// A world-space triangle mesh with its hierarchy and area distribution.
#[derive(Clone, Debug)]
pub struct Mesh {
    tris: Vec<Tri>,
    indices: Vec<[u32; 3]>,
    /// World-space vertex normals for smooth shading (empty for `face_normals`).
    normals: Vec<DVec3>,
    uvs: Vec<DVec2>,
    bvh: Bvh,
    area_cdf: Distribution1D,
    area: f64,
    bbox: Aabb,
    /// World-space vertex positions, as transformed once (the corners [`Mesh::triangle`]
    /// returns are rebuilt from a corner and two edges, and can differ in the last bit).
    positions: Vec<DVec3>,
    /// The edges with their faces, found on first use ([`Mesh::edges`]).
    edges: OnceLock<Arc<Vec<MeshEdge>>>,
}

/// A ray–mesh hit: parameter, triangle and barycentrics (b1, b2) of vertices 1 and 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshHit {
    /// Ray parameter.
    pub t: f64,
    /// Triangle index.
    pub tri: u32,
    /// Barycentric coordinates of vertices 1 and 2.
    pub bary: DVec2,
}

impl Mesh {
    /// Place `data` in world space by `to_world` and build its hierarchy. With
    /// `face_normals` the vertex normals are dropped; otherwise missing ones are the
    /// area-weighted mean of the adjacent faces' normals. Refuses indices out of range,
    /// non-finite values and meshes without triangles.
    pub fn new(data: MeshData, to_world: &Transform, face_normals: bool) -> Result<Mesh, String> {
        let nv = data.positions.len();
        if data.triangles.is_empty() {
            return Err("the mesh has no faces".into());
        }
        if let Some(t) = data.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= nv)) {
            return Err(format!("a face refers to vertex {} of {nv}", t.iter().max().copied().unwrap_or(0)));
        }
        if !data.positions.iter().all(|p| p.is_finite())
            || !data.normals.iter().all(|n| n.is_finite())
            || !data.uvs.iter().all(|u| u.is_finite())
        {
            return Err("the mesh has non-finite vertex data".into());
        }
        let positions: Vec<DVec3> = data.positions.iter().map(|&p| to_world.point(p)).collect();
        let tris: Vec<Tri> = data
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                Tri { p0: a, e1: b - a, e2: c - a }
            })
            .collect();
        let boxes: Vec<Aabb> = tris.iter().map(|t| Aabb::from_points([t.p0, t.p0 + t.e1, t.p0 + t.e2])).collect();
        let bbox = boxes.iter().fold(boxes[0], |a, b| a.union(b));
        let mut bvh = Bvh::build(&boxes, LEAF_SIZE);
        drop(boxes);
        // Store triangles in leaf order: a leaf's triangles are adjacent in memory.
        let tris: Vec<Tri> = bvh.order().iter().map(|&i| tris[i as usize]).collect();
        let triangles: Vec<[u32; 3]> = bvh.order().iter().map(|&i| data.triangles[i as usize]).collect();
        bvh.renumber_in_leaf_order();
        let areas: Vec<f64> = tris.iter().map(|t| 0.5 * t.e1.cross(t.e2).length()).collect();
        let area: f64 = areas.iter().sum();
        let normals = if face_normals {
            Vec::new()
        } else if data.normals.len() == nv {
            data.normals.iter().map(|&n| to_world.normal(n).normalize_or_zero()).collect()
        } else {
            let mut acc = vec![DVec3::ZERO; nv];
            for (t, idx) in tris.iter().zip(&triangles) {
                // |e1 × e2| = 2·area: the cross product weights by area.
                let n = t.e1.cross(t.e2);
                for &i in idx {
                    acc[i as usize] += n;
                }
            }
            acc.into_iter().map(|n| n.normalize_or_zero()).collect()
        };
        let uvs = if data.uvs.len() == nv { data.uvs } else { Vec::new() };
        Ok(Mesh {
            tris,
            indices: triangles,
            normals,
            uvs,
            bvh,
            area_cdf: Distribution1D::new(&areas),
            area,
            bbox,
            positions,
            edges: OnceLock::new(),
        })
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// The world-space corners of triangle `tri`.
    pub fn triangle(&self, tri: u32) -> [DVec3; 3] {
        let t = &self.tris[tri as usize];
        [t.p0, t.p0 + t.e1, t.p0 + t.e2]
    }

    /// Calls `f` with every triangle that the plane through `p` with normal `n` may cut:
    /// those in hierarchy leaves whose boxes have corners on both sides of it
    /// (O(k log n) for k such triangles; a superset of the cut ones).
    pub fn for_each_near_plane(&self, p: DVec3, n: DVec3, f: impl FnMut(u32)) {
        let straddles = |lo: DVec3, hi: DVec3| {
            // The box's extent along n around its centre against the centre's distance.
            let (c, h) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
            n.dot(c - p).abs() <= h.dot(n.abs())
        };
        self.bvh.visit(straddles, f);
    }

    /// World bounding box.
    pub fn bbox(&self) -> Aabb {
        self.bbox
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.area
    }

    /// Nearest hit with t ∈ (tmin, tmax] of o + t d.
    #[inline]
    pub fn intersect(&self, o: DVec3, d: DVec3, inv_d: DVec3, tmin: f64, tmax: f64) -> Option<MeshHit> {
        let mut best = None;
        self.bvh.traverse(o, inv_d, tmax, false, |i, tmax| {
            let (t, b1, b2) = ray_triangle(&self.tris[i as usize], o, d, tmin, tmax)?;
            best = Some(MeshHit { t, tri: i, bary: DVec2::new(b1, b2) });
            Some(t)
        })?;
        best
    }

    /// Whether the mesh blocks o + t d for t ∈ (tmin, tmax).
    #[inline]
    pub fn occludes(&self, o: DVec3, d: DVec3, inv_d: DVec3, tmin: f64, tmax: f64) -> bool {
        self.bvh
            .traverse(o, inv_d, tmax, true, |i, tmax| {
                ray_triangle(&self.tris[i as usize], o, d, tmin, tmax).map(|h| h.0).filter(|&t| t < tmax)
            })
            .is_some()
    }

    /// Unit geometric normal of triangle `tri`: (p1 − p0) × (p2 − p0), normalized (Mitsuba's
    /// orientation).
    #[inline]
    pub fn face_normal(&self, tri: u32) -> DVec3 {
        let t = &self.tris[tri as usize];
        t.e1.cross(t.e2).normalize_or_zero()
    }

    /// Whether the mesh is smooth-shaded (has vertex normals: from the file, or
    /// area-weighted from the faces unless `face_normals`).
    #[inline]
    pub fn has_vertex_normals(&self) -> bool {
        !self.normals.is_empty()
    }

    /// The world positions of triangle `tri`'s corners exactly as transformed (the same
    /// bits for every triangle that shares a vertex), in [`Mesh::triangle`]'s order.
    pub fn corners(&self, tri: u32) -> [DVec3; 3] {
        self.indices[tri as usize].map(|i| self.positions[i as usize])
    }

    /// Every edge with the faces that share it, vertices welded by position (found once,
    /// then shared): what the boundary terms sample silhouettes, creases and rims from.
    pub fn edges(&self) -> Arc<Vec<MeshEdge>> {
        self.edges.get_or_init(|| Arc::new(edges::mesh_edges(self))).clone()
    }

    /// The vertex normals of triangle `tri`, or `None` for a flat-shaded mesh.
    pub fn vertex_normals(&self, tri: u32) -> Option<[DVec3; 3]> {
        (!self.normals.is_empty()).then(|| self.indices[tri as usize].map(|i| self.normals[i as usize]))
    }

    /// Interpolated vertex normal at barycentrics `bary` of triangle `tri`, or the face
    /// normal for a mesh without vertex normals (`face_normals`).
    pub fn shading_normal(&self, tri: u32, bary: DVec2) -> DVec3 {
        if self.normals.is_empty() {
            return self.face_normal(tri);
        }
        let [a, b, c] = self.indices[tri as usize].map(|i| self.normals[i as usize]);
        let n = (1.0 - bary.x - bary.y) * a + bary.x * b + bary.y * c;
        let n = n.normalize_or_zero();
        if n == DVec3::ZERO {
            self.face_normal(tri)
        } else {
            n
        }
    }

    /// Texture coordinates at barycentrics `bary` of triangle `tri`: the file's UVs
    /// interpolated, or (b1, b2) for a mesh without UVs (as Mitsuba).
    pub fn uv(&self, tri: u32, bary: DVec2) -> DVec2 {
        if self.uvs.is_empty() {
            return bary;
        }
        let [a, b, c] = self.indices[tri as usize].map(|i| self.uvs[i as usize]);
        (1.0 - bary.x - bary.y) * a + bary.x * b + bary.y * c
    }

    /// A point uniformly distributed over the surface (density 1/area: a triangle by
    /// its area, then a uniform point in it), with its geometric normal.
    pub fn sample_area(&self, u: DVec2) -> (DVec3, DVec3) {
        let (x, _, i) = self.area_cdf.sample(u.x);
        // Reuse the position of u.x inside its bin as a fresh uniform number.
        let n = self.area_cdf.len() as f64;
        let ux = (x * n - i as f64).clamp(0.0, 1.0);
        let t = &self.tris[i];
        let su = ux.sqrt();
        let (b1, b2) = (su * (1.0 - u.y), su * u.y);
        (t.p0 + b1 * t.e1 + b2 * t.e2, self.face_normal(i as u32))
    }
}

/// Möller–Trumbore: (t, b1, b2) of the hit with t ∈ (tmin, tmax], double-sided.
#[inline(always)]
fn ray_triangle(tri: &Tri, o: DVec3, d: DVec3, tmin: f64, tmax: f64) -> Option<(f64, f64, f64)> {
    let p = d.cross(tri.e2);
    let det = tri.e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - tri.p0;
    let b1 = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let q = s.cross(tri.e1);
    let b2 = d.dot(q) * inv;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = tri.e2.dot(q) * inv;
    (t > tmin && t <= tmax).then_some((t, b1, b2))
}
