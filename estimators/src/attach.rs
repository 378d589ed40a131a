//! Re-attaching detached path vertices to the parameters on the tape
//! (docs/math.md#material-form, (M9)–(M11)).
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
//!   the fixed camera ray, ∂t/∂π_j = −(∂φ/∂π_j)/(∇φ·d), no area factor;
//! - **moving camera ray** ([`attach_camera_point`]), for the first vertex when the
//!   camera moves (docs/math.md "Camera motion", (M58)): x = o(π) + t d(π) on any
//!   shape, t = n·(p − o)/(n·d) the hit of the moving ray with the tangent plane at p
//!   (exact to first order), plus the surface's own motion on a moving implicit surface.
//!
//! The boundary estimators must use the same motions for their endpoints (docs/math.md (M24)).

use glam::{DMat3, DVec3};
use isopath_autodiff::{Tape, Var, Vector3};
use isopath_sdf::Stencil;

/// |∇φ| below this is treated as a degenerate point: the vertex is attached as static
/// (no derivative), rather than dividing by a vanishing gradient.
pub const MIN_GRADIENT_NORM: f64 = 1e-8;

/// A surface vertex on the tape.
#[derive(Clone, Copy, Debug)]
pub struct AttachedVertex<'t> {
    /// Position x(π).
    pub position: Vector3<Var<'t>>,
    /// Unit outward (geometric) normal n(x(π); π).
    pub normal: Vector3<Var<'t>>,
    /// Unit shading normal, the BSDF frame's: `normal` itself on implicit surfaces,
    /// the interpolated vertex normal (a constant) on smooth-shaded meshes.
    pub shading: Vector3<Var<'t>>,
    /// Area Jacobian J = dA(x)/dA(p) (1 with derivative κV; exactly 1 for the ray form).
    pub jacobian: Var<'t>,
}

impl<'t> AttachedVertex<'t> {
    /// A vertex on static geometry: constants only, nothing recorded.
    pub fn fixed(position: DVec3, normal: DVec3) -> Self {
        Self::fixed_shaded(position, normal, normal)
    }

    /// A vertex on static geometry with a shading normal of its own (smooth meshes).
    pub fn fixed_shaded(position: DVec3, normal: DVec3, shading: DVec3) -> Self {
        AttachedVertex { position: constant(position), normal: constant(normal), shading: constant(shading), jacobian: Var::constant(1.0) }
    }
}

/// A world vector as a constant.
pub fn constant<'t>(v: DVec3) -> Vector3<Var<'t>> {
    Vector3::from_f64(v.to_array())
}

/// ∇φ at a recorded point x (value `grad` at the reference point): three nodes with
/// partials to x (the rows of H); then one shared parameter row for the leaf `t` and the
/// three gradient nodes: ∂t/∂π_j = `t_factor`·∂φ/∂π_j and ∂∇φ/∂π_j from the stencil.
fn attach_parameters<'t>(
    tape: &'t Tape,
    t: Var<'t>,
    t_factor: f64,
    x: Vector3<Var<'t>>,
    grad: DVec3,
    hess: DMat3,
    partials: &Stencil,
) -> Vector3<Var<'t>> {
    let g = gradient_at(tape, x, grad, hess);
    let rows = partials.as_slice().iter().map(|e| (e.index as u32, [t_factor * e.weight, e.grad.x, e.grad.y, e.grad.z]));
    tape.add_param_partials([t, g.x, g.y, g.z], rows);
    g
}

/// ∇φ at the recorded point x on the tape, to first order: value `grad`, partials to x
/// the rows of the Hessian `hess`.
fn gradient_at<'t>(tape: &'t Tape, x: Vector3<Var<'t>>, grad: DVec3, hess: DMat3) -> Vector3<Var<'t>> {
    let comp = |k: usize| {
        let row = hess.row(k);
        tape.node(grad[k], &[(x.x, row.x), (x.y, row.y), (x.z, row.z)], &[])
    };
    Vector3::new(comp(0), comp(1), comp(2))
}

/// What [`attach_camera_point`] needs of an implicit surface at the hit: ∇φ, its
/// Hessian, and the partials of the surface's own parameters (empty when it is static).
pub struct ImplicitAtHit<'s> {
    /// ∇φ at the hit.
    pub grad: DVec3,
    /// The Hessian of φ there.
    pub hess: DMat3,
    /// [`ParamSpace::partials_at`](crate::ParamSpace::partials_at) at the hit.
    pub partials: &'s Stencil,
}

/// Attach the first vertex to its moving camera ray `origin + t dir` (both on the tape,
/// [`crate::camera_motion::camera_ray`]), recorded at `p` with unit geometric normal `n`
/// (docs/math.md (M58)): t = n·(p − o)/(n·d), which is the recorded distance at the
/// recorded pose and moves as the ray's hit with the tangent plane at p. On an implicit
/// surface the normal follows the point through the Hessian, and a moving surface adds
/// its own ∂t/∂π_j = −(∂φ/∂π_j)/(∇φ·d); elsewhere the geometric normal is the recorded
/// one (flat primitives and triangles; a smooth mesh's shading normal is the caller's).
/// A grazing ray (|n·d| below [`MIN_GRADIENT_NORM`]) attaches the vertex as fixed.
pub fn attach_camera_point<'t>(
    tape: &'t Tape,
    origin: Vector3<Var<'t>>,
    dir: Vector3<Var<'t>>,
    p: DVec3,
    n: DVec3,
    implicit: Option<ImplicitAtHit<'_>>,
) -> AttachedVertex<'t> {
    let d0 = DVec3::from_array(dir.value());
    let slope = n.dot(d0);
    let degenerate = implicit.as_ref().is_some_and(|s| s.grad.length() < MIN_GRADIENT_NORM);
    if slope.abs() < MIN_GRADIENT_NORM || degenerate {
        return AttachedVertex::fixed(p, n);
    }
    let nc = constant(n);
    let t_plane = nc.dot(constant(p) - origin) / nc.dot(dir);
    let Some(s) = implicit else {
        let position = origin + dir * t_plane;
        return AttachedVertex { position, normal: nc, shading: nc, jacobian: Var::constant(1.0) };
    };
    let own = (!s.partials.is_empty()).then(|| tape.input(0.0));
    let position = origin + dir * own.map_or(t_plane, |own| t_plane + own);
    let gradient = match own {
        None => gradient_at(tape, position, s.grad, s.hess),
        Some(own) => attach_parameters(tape, own, -1.0 / s.grad.dot(d0), position, s.grad, s.hess, s.partials),
    };
    let normal = gradient.normalize();
    AttachedVertex { position, normal, shading: normal, jacobian: Var::constant(1.0) }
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
    let t = tape.input(0.0);
    let position = constant(p) + constant(n0) * t;
    let normal = attach_parameters(tape, t, -1.0 / norm, position, grad, hess, partials).normalize();
    let kappa = (hess.x_axis.x + hess.y_axis.y + hess.z_axis.z - n0.dot(hess * n0)) / norm;
    AttachedVertex { position, normal, shading: normal, jacobian: Var::constant(1.0) + t * kappa }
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
    let t = tape.input(t_hit);
    let position = constant(origin) + constant(dir) * t;
    let normal = attach_parameters(tape, t, -1.0 / slope, position, grad, hess, partials).normalize();
    AttachedVertex { position, normal, shading: normal, jacobian: Var::constant(1.0) }
}

/// Primal values of an attached vector.
pub fn value(v: Vector3<Var<'_>>) -> DVec3 {
    DVec3::from_array(v.value())
}
