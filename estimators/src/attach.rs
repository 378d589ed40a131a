//! Re-attaching detached path vertices to the parameters on the tape (MATH.md "Interior
//! term"; RESEARCH.md §1.3).
//!
//! Paths are sampled at the current parameters with plain floats. To differentiate one,
//! each vertex on a moving implicit surface is rebuilt on the tape so that its value is
//! unchanged but its derivative is that of the chosen parameterisation:
//!
//! - **material form** ([`attach_material_point`]): x = p + t n(p), t = 0 with
//!   ∂t/∂π_j = V_j = −(∂φ/∂π_j)/|∇φ(p)|; normal n(x; π) = ∇φ(x; π)/|∇φ(x; π)| (its
//!   derivative has a Hessian part through x and a direct part ∂∇φ/∂π); area factor
//!   J = 1 + κ(p) t with κ = (tr H − nᵀHn)/|∇φ| (paper eq. 17);
//! - **camera-ray form** ([`attach_ray_point`]), for the first vertex: x = o + t d along
//!   the fixed camera ray, ∂t/∂π_j = −(∂φ/∂π_j)/(∇φ·d), no area factor.
//!
//! The boundary estimators must use the same motions for their endpoints (MATH.md V_eff).

use glam::{DMat3, DVec3};
use isopath_autodiff::{Tape, Var, Vector3};
use isopath_sdf::{Stencil, MAX_STENCIL};

/// |∇φ| below this is treated as a degenerate point: the vertex is attached as static
/// (no derivative), rather than dividing by a vanishing gradient.
pub const MIN_GRADIENT_NORM: f64 = 1e-8;

/// A surface vertex on the tape.
#[derive(Clone, Copy, Debug)]
pub struct AttachedVertex<'t> {
    /// Position x(π).
    pub position: Vector3<Var<'t>>,
    /// Unit outward normal n(x(π); π).
    pub normal: Vector3<Var<'t>>,
    /// Area Jacobian J = dA(x)/dA(p) (1 with derivative κV; exactly 1 for the ray form).
    pub jacobian: Var<'t>,
}

impl<'t> AttachedVertex<'t> {
    /// A vertex on static geometry: constants only, nothing recorded.
    pub fn fixed(position: DVec3, normal: DVec3) -> Self {
        AttachedVertex { position: constant(position), normal: constant(normal), jacobian: Var::constant(1.0) }
    }
}

/// A world vector as a constant.
pub fn constant<'t>(v: DVec3) -> Vector3<Var<'t>> {
    Vector3::from_f64(v.to_array())
}

/// Scaled copies of the partials' `weight` as (index, factor·weight) pairs, on the stack.
fn pairs_of(partials: &Stencil, factor: f64, buf: &mut [(u32, f64); MAX_STENCIL]) -> usize {
    for (slot, e) in buf.iter_mut().zip(partials.as_slice()) {
        *slot = (e.index as u32, factor * e.weight);
    }
    partials.len()
}

/// ∇φ at a recorded point x (value `grad` at the reference point): three nodes, each with
/// partials to x (a Hessian row) and to the parameters (∂∇φ/∂π).
fn gradient_at<'t>(tape: &'t Tape, x: Vector3<Var<'t>>, grad: DVec3, hess: DMat3, partials: &Stencil) -> Vector3<Var<'t>> {
    let mut buf = [(0u32, 0.0f64); MAX_STENCIL];
    let comp = |k: usize, buf: &mut [(u32, f64); MAX_STENCIL]| {
        for (slot, e) in buf.iter_mut().zip(partials.as_slice()) {
            *slot = (e.index as u32, e.grad[k]);
        }
        let row = hess.row(k);
        tape.node(grad[k], &[(x.x, row.x), (x.y, row.y), (x.z, row.z)], &buf[..partials.len()])
    };
    let gx = comp(0, &mut buf);
    let gy = comp(1, &mut buf);
    let gz = comp(2, &mut buf);
    Vector3::new(gx, gy, gz)
}

/// Attach a vertex in material form. `p` lies on the surface, `grad`/`hess` are ∇φ and H
/// there, `partials` the output of [`ParamSpace::partials_at`](crate::ParamSpace::partials_at).
/// Records nothing if `partials` is empty; attaches as fixed if |∇φ| is degenerate.
pub fn attach_material_point<'t>(tape: &'t Tape, p: DVec3, grad: DVec3, hess: DMat3, partials: &Stencil) -> AttachedVertex<'t> {
    let norm = grad.length();
    if partials.is_empty() || norm < MIN_GRADIENT_NORM {
        return AttachedVertex::fixed(p, if norm > 0.0 { grad / norm } else { DVec3::Z });
    }
    let n0 = grad / norm;
    let mut buf = [(0u32, 0.0f64); MAX_STENCIL];
    let k = pairs_of(partials, -1.0 / norm, &mut buf);
    let t = tape.param(0.0, &buf[..k]);
    let position = constant(p) + constant(n0) * t;
    let normal = gradient_at(tape, position, grad, hess, partials).normalize();
    let kappa = (hess.x_axis.x + hess.y_axis.y + hess.z_axis.z - n0.dot(hess * n0)) / norm;
    AttachedVertex { position, normal, jacobian: Var::constant(1.0) + t * kappa }
}

/// Attach the first vertex on its camera ray `o + t d` (t = `t_hit` at `p`).
pub fn attach_ray_point<'t>(
    tape: &'t Tape,
    origin: DVec3,
    dir: DVec3,
    t_hit: f64,
    grad: DVec3,
    hess: DMat3,
    partials: &Stencil,
) -> AttachedVertex<'t> {
    let p = origin + dir * t_hit;
    let norm = grad.length();
    let slope = grad.dot(dir);
    if partials.is_empty() || norm < MIN_GRADIENT_NORM || slope.abs() < MIN_GRADIENT_NORM * norm * dir.length() {
        return AttachedVertex::fixed(p, if norm > 0.0 { grad / norm } else { DVec3::Z });
    }
    let mut buf = [(0u32, 0.0f64); MAX_STENCIL];
    let k = pairs_of(partials, -1.0 / slope, &mut buf);
    let t = tape.param(t_hit, &buf[..k]);
    let position = constant(origin) + constant(dir) * t;
    let normal = gradient_at(tape, position, grad, hess, partials).normalize();
    AttachedVertex { position, normal, jacobian: Var::constant(1.0) }
}

/// Primal values of an attached vector.
pub fn value(v: Vector3<Var<'_>>) -> DVec3 {
    DVec3::from_array(v.value())
}

