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
        let corners = mesh.corners(tri);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Transform;
    use crate::mesh::MeshData;

    /// A cube of 12 triangles whose faces each have their own 4 vertices (as a file with
    /// per-face normals or texture coordinates stores them).
    fn split_cube(to_world: &Transform) -> Mesh {
        let mut data = MeshData::default();
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let base = data.positions.len() as u32;
                for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let mut p = DVec3::ZERO;
                    p[axis] = sign;
                    p[u] = a;
                    p[v] = b;
                    data.positions.push(p);
                }
                let quad = if sign > 0.0 { [[0, 1, 2], [0, 2, 3]] } else { [[0, 2, 1], [0, 3, 2]] };
                for t in quad {
                    data.triangles.push(t.map(|k| base + k));
                }
            }
        }
        Mesh::new(data, to_world, true).unwrap()
    }

    /// Also under a rotation and scaling, whose rounding a corner rebuilt from an edge
    /// vector (as ray tests store triangles) would not reproduce bit for bit.
    #[test]
    fn split_vertices_are_welded_into_shared_edges() {
        let turned = glam::DAffine3::from_scale_rotation_translation(
            DVec3::new(0.15, 0.15, 0.075),
            glam::DQuat::from_rotation_y(-0.5),
            DVec3::new(0.1, 0.17, -0.2),
        );
        for t in [Transform::IDENTITY, Transform::new(turned).unwrap()] {
            let mesh = split_cube(&t);
            let edges = mesh.edges();
            // 12 cube edges and 6 face diagonals, every one between two faces.
            assert_eq!(edges.len(), 18);
            assert!(edges.iter().all(|e| e.faces == 2 && e.first != e.second), "{edges:?}");
            let creases = edges.iter().filter(|e| mesh.face_normal(e.first).dot(mesh.face_normal(e.second)) < 0.5).count();
            assert_eq!(creases, 12);
        }
    }

    #[test]
    fn an_open_surface_has_rims() {
        let data = MeshData {
            positions: vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            ..MeshData::default()
        };
        let mesh = Mesh::new(data, &Transform::IDENTITY, true).unwrap();
        let edges = mesh.edges();
        assert_eq!(edges.len(), 5);
        assert_eq!(edges.iter().filter(|e| e.faces == 1).count(), 4);
    }
}
