//! Wavefront OBJ files (Mitsuba's `obj` shape), read with `tobj`: every object and
//! group of the file merged into one triangle mesh, polygons fanned into triangles.

use std::io::BufReader;
use std::path::Path;

use glam::{DVec2, DVec3};

use super::MeshData;

/// Read `path`. Texture coordinates keep the file's convention (v up); Mitsuba's
/// `flip_tex_coords` is applied by the caller.
pub fn read_obj(path: &Path) -> Result<MeshData, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("cannot open: {e}"))?;
    let options = tobj::LoadOptions { single_index: true, triangulate: true, ignore_points: true, ignore_lines: true };
    // Materials are the scene's business: a missing or broken .mtl is not an error.
    let (models, _) = tobj::load_obj_buf(&mut BufReader::new(file), &options, |_| Err(tobj::LoadError::OpenFileFailed))
        .map_err(|e| format!("not a valid OBJ file: {e}"))?;
    let mut data = MeshData::default();
    let (mut has_n, mut has_uv) = (true, true);
    for m in &models {
        let m = &m.mesh;
        let base = data.positions.len() as u32;
        let nv = m.positions.len() / 3;
        data.positions.extend(m.positions.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)));
        has_n &= m.normals.len() == 3 * nv;
        has_uv &= m.texcoords.len() == 2 * nv;
        if has_n {
            data.normals.extend(m.normals.chunks_exact(3).map(|n| DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64)));
        }
        if has_uv {
            data.uvs.extend(m.texcoords.chunks_exact(2).map(|t| DVec2::new(t[0] as f64, t[1] as f64)));
        }
        if m.indices.len() % 3 != 0 {
            return Err("a face is not a triangle after triangulation".into());
        }
        data.triangles.extend(m.indices.chunks_exact(3).map(|t| [base + t[0], base + t[1], base + t[2]]));
    }
    if !has_n {
        data.normals.clear();
    }
    if !has_uv {
        data.uvs.clear();
    }
    Ok(data)
}
