//! Mesh extraction from an implicit surface by marching tetrahedra: each lattice
//! cube is split into 6 tetrahedra around its main diagonal (the Freudenthal/Kuhn
//! split, consistent between neighbouring cubes), and each tetrahedron contributes
//! 0, 1 or 2 triangles. No ambiguous cases and no case tables; vertices on shared
//! lattice edges are merged, so the mesh is watertight (every edge joins two
//! triangles, [`crate::topology`]) wherever the surface stays inside the sampled box. Triangles are oriented with normals toward φ > 0.

use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;

use crate::aabb::Aabb;
use crate::mesh::TriMesh;
use crate::surface::ImplicitSurface;

/// The six tetrahedra of a cube, as corner numbers (bit 0: +x, bit 1: +y, bit 2: +z).
const TETS: [[usize; 4]; 6] = [[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7], [0, 5, 1, 7]];

/// Extract the surface φ = 0 of `s` inside `bbox`, sampled on a lattice of
/// `cells` cubes per axis (φ evaluated at the (cells + 1)³ lattice points, in
/// parallel; vertices placed by linear interpolation along lattice edges).
pub fn extract_mesh(s: &dyn ImplicitSurface, bbox: &Aabb, cells: [usize; 3]) -> TriMesh {
    let np = cells.map(|c| c + 1);
    let step = bbox.size() / DVec3::new(cells[0] as f64, cells[1] as f64, cells[2] as f64);
    let pos = |i: usize, j: usize, k: usize| bbox.min + step * DVec3::new(i as f64, j as f64, k as f64);
    let lin = |i: usize, j: usize, k: usize| (k * np[1] + j) * np[0] + i;
    let vals: Vec<f64> =
        (0..np[0] * np[1] * np[2]).into_par_iter().map(|id| s.value(pos(id % np[0], (id / np[0]) % np[1], id / (np[0] * np[1])))).collect();
    let mut mesh = TriMesh::default();
    let mut edges: HashMap<(usize, usize), u32> = HashMap::new();
    for k in 0..cells[2] {
        for j in 0..cells[1] {
            for i in 0..cells[0] {
                let corner = |c: usize| lin(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2));
                let ids: [usize; 8] = std::array::from_fn(corner);
                if ids.iter().all(|&id| vals[id] < 0.0) || ids.iter().all(|&id| vals[id] >= 0.0) {
                    continue;
                }
                for tet in TETS {
                    let t = tet.map(|c| ids[c]);
                    emit_tet(&t, &vals, &mut mesh, &mut edges, &|id| pos(id % np[0], (id / np[0]) % np[1], id / (np[0] * np[1])));
                }
            }
        }
    }
    mesh
}

fn edge_vertex(
    a: usize,
    b: usize,
    vals: &[f64],
    mesh: &mut TriMesh,
    edges: &mut HashMap<(usize, usize), u32>,
    pos: &dyn Fn(usize) -> DVec3,
) -> u32 {
    let key = (a.min(b), a.max(b));
    *edges.entry(key).or_insert_with(|| {
        let (va, vb) = (vals[key.0], vals[key.1]);
        let t = if va != vb { (va / (va - vb)).clamp(0.0, 1.0) } else { 0.5 };
        mesh.vertices.push(pos(key.0).lerp(pos(key.1), t));
        (mesh.vertices.len() - 1) as u32
    })
}

fn emit_tet(t: &[usize; 4], vals: &[f64], mesh: &mut TriMesh, edges: &mut HashMap<(usize, usize), u32>, pos: &dyn Fn(usize) -> DVec3) {
    let inside: Vec<usize> = (0..4).filter(|&c| vals[t[c]] < 0.0).collect();
    let outside: Vec<usize> = (0..4).filter(|&c| vals[t[c]] >= 0.0).collect();
    if inside.is_empty() || outside.is_empty() {
        return;
    }
    // Direction toward φ > 0 inside this tetrahedron.
    let centroid = |cs: &[usize]| cs.iter().map(|&c| pos(t[c])).sum::<DVec3>() / cs.len() as f64;
    let out_dir = centroid(&outside) - centroid(&inside);
    // A triangle of zero area (vertices on one lattice point or on one line) is kept:
    // dropping it would open the surface, whose edges must each join two triangles.
    let tri = |mesh: &mut TriMesh, a: u32, b: u32, c: u32| {
        let (pa, pb, pc) = (mesh.vertices[a as usize], mesh.vertices[b as usize], mesh.vertices[c as usize]);
        let n = (pb - pa).cross(pc - pa);
        mesh.triangles.push(if n.dot(out_dir) >= 0.0 { [a, b, c] } else { [a, c, b] });
    };
    match (inside.len(), outside.len()) {
        (1, 3) | (3, 1) => {
            let (lone, others) = if inside.len() == 1 { (inside[0], &outside) } else { (outside[0], &inside) };
            let v: Vec<u32> = others.iter().map(|&o| edge_vertex(t[lone], t[o], vals, mesh, edges, pos)).collect();
            tri(mesh, v[0], v[1], v[2]);
        }
        _ => {
            let (i0, i1, o0, o1) = (inside[0], inside[1], outside[0], outside[1]);
            let a = edge_vertex(t[i0], t[o0], vals, mesh, edges, pos);
            let b = edge_vertex(t[i0], t[o1], vals, mesh, edges, pos);
            let c = edge_vertex(t[i1], t[o1], vals, mesh, edges, pos);
            let d = edge_vertex(t[i1], t[o0], vals, mesh, edges, pos);
            tri(mesh, a, b, c);
            tri(mesh, a, c, d);
        }
    }
}
