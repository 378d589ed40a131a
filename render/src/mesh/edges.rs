//! The edges of a triangle mesh with the faces that share them, vertices welded by
//! position: a seam of a file's texture coordinates or normals duplicates vertices, and
//! without welding every seam edge would look like a rim of an open surface.

use std::collections::HashMap;

use glam::DVec3;

use super::Mesh;

/// One edge of a mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshEdge {
    /// The edge's start, as the first face lists its corners.
    pub a: DVec3,
    /// The edge's end.
    pub b: DVec3,
    /// The first face's corner opposite the edge.
    pub opposite: DVec3,
    /// The first face with the edge.
    pub first: u32,
    /// The second face with it (equal to `first` on a rim).
    pub second: u32,
    /// How many faces share it: 1 on a rim, 2 on a manifold edge, more where the surface
    /// is not a manifold.
    pub faces: u32,
}

/// Every edge of `mesh`, in a fixed order (by first face and corner).
pub(super) fn mesh_edges(mesh: &Mesh) -> Vec<MeshEdge> {
    let key = |p: DVec3| p.to_array().map(|c| if c == 0.0 { 0 } else { c.to_bits() });
    let mut welded: HashMap<[u64; 3], u32> = HashMap::with_capacity(mesh.triangle_count());
    let mut by_edge: HashMap<(u32, u32), usize> = HashMap::with_capacity(mesh.triangle_count() * 3 / 2);
    let mut edges: Vec<MeshEdge> = Vec::with_capacity(mesh.triangle_count() * 3 / 2);
    for tri in 0..mesh.triangle_count() as u32 {
        let corners = mesh.triangle(tri);
        let ids = corners.map(|p| {
            let next = welded.len() as u32;
            *welded.entry(key(p)).or_insert(next)
        });
        for k in 0..3 {
            let (i, j) = (ids[k], ids[(k + 1) % 3]);
            if i == j {
                continue;
            }
            let slot = *by_edge.entry((i.min(j), i.max(j))).or_insert_with(|| {
                edges.push(MeshEdge {
                    a: corners[k],
                    b: corners[(k + 1) % 3],
                    opposite: corners[(k + 2) % 3],
                    first: tri,
                    second: tri,
                    faces: 0,
                });
                edges.len() - 1
            });
            let e = &mut edges[slot];
            if e.faces == 1 {
                e.second = tri;
            }
            e.faces += 1;
        }
    }
    edges
}
