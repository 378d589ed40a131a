//! The camera's motion on the tape (docs/math.md "Camera motion", (M57)–(M59)): the
//! moving camera ray of a sample, and the shading normal of a smooth mesh at a point that
//! slides over a triangle.

use glam::DVec3;
use isopath_autodiff::{Tape, Var, Vector3};
use isopath_render::mesh::Mesh;

use crate::attach::constant;
use crate::params::ParamSpace;

/// The camera ray of a sample with the camera's motions on the tape (M58): the origin
/// c + Σ τ_k e_k over the translations, the direction d + Σ α_k (a_k × d) over the
/// rotations (the rotation's first order: exact for the derivative at α = 0, and d stays
/// unit to first order). Without camera motion both are constants.
pub fn camera_ray<'t>(tape: &'t Tape, space: &ParamSpace, origin: DVec3, dir: DVec3) -> (Vector3<Var<'t>>, Vector3<Var<'t>>) {
    let (mut o, mut d) = (constant(origin), constant(dir));
    for m in space.camera_motions() {
        let amount = tape.param(0.0, &[(m.first, 1.0)]);
        if m.rotation {
            d = d + constant(m.axis.cross(dir)) * amount;
        } else {
            o = o + constant(m.axis) * amount;
        }
    }
    (o, d)
}

/// The interpolated vertex normal of triangle `tri` of `mesh` at the point `x` of its
/// plane, on the tape: the barycentrics of x (a linear function of it) weight the
/// vertex normals, as [`Mesh::shading_normal`] does with recorded ones. `None` for a
/// flat-shaded mesh or a degenerate triangle.
pub fn mesh_shading_normal<'t>(mesh: &Mesh, tri: u32, x: Vector3<Var<'t>>) -> Option<Vector3<Var<'t>>> {
    let normals = mesh.vertex_normals(tri)?;
    let [p0, p1, p2] = mesh.triangle(tri);
    let (e1, e2) = (p1 - p0, p2 - p0);
    let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = d00 * d11 - d01 * d01;
    if det.abs() <= 1e-30 * d00 * d11 {
        return None;
    }
    // b1 = (d11 w·e1 − d01 w·e2)/det, b2 = (d00 w·e2 − d01 w·e1)/det for w = x − p0.
    let w = x - constant(p0);
    let b1 = w.dot(constant((d11 * e1 - d01 * e2) / det));
    let b2 = w.dot(constant((d00 * e2 - d01 * e1) / det));
    let b0 = Var::constant(1.0) - b1 - b2;
    let n = constant(normals[0]) * b0 + constant(normals[1]) * b1 + constant(normals[2]) * b2;
    Some(n.normalize())
}
