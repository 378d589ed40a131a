//! Appearance parameters on the tape (docs/math.md "Appearance parameters", (M54)–(M55)).
//!
//! A BSDF parameter or an emitter's emission moves no vertex: the interior replay
//! evaluates the same recorded path, with the differentiated values entering as
//! parameter leaves. A BSDF's reflectance, specular reflectance or roughness goes into
//! [`Bsdf::eval_params`](isopath_render::bsdf::Bsdf::eval_params) (M54); an emitter's
//! recorded value toward a point is L·g, g its geometric factor (1 for radiance,
//! 1/r² for a point light's intensity, f(θ)/r² for a spot's), so ∂value/∂L_c = g (M55).

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Tape, Var, Vector3};
use isopath_render::bsdf::{BsdfParam, TransportMode};
use isopath_render::emitter::Emitter;
use isopath_render::spectrum::{Color, Rgb};
use isopath_render::Scene;

use crate::params::ParamSpace;

/// Three parameter leaves R, G, B with values `c`, at indices `first`, `first + 1`,
/// `first + 2`, each with weight `w`.
fn colour_leaves(tape: &Tape, c: Color, first: u32, w: f64) -> Rgb<Var<'_>> {
    Rgb::new(tape.param(c.r, &[(first, w)]), tape.param(c.g, &[(first + 1, w)]), tape.param(c.b, &[(first + 2, w)]))
}

/// f_s(wi, wo) (local frame) at a recorded vertex of material `material` with surface
/// coordinates `uv`, the material's differentiated parameters as parameter leaves; the
/// plain evaluation when none of them is.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn bsdf_eval<'t>(
    tape: &'t Tape,
    scene: &Scene,
    space: &ParamSpace,
    material: u32,
    uv: DVec2,
    wi: Vector3<Var<'t>>,
    wo: Vector3<Var<'t>>,
    mode: TransportMode,
) -> Rgb<Var<'t>> {
    let bsdf = scene.bsdf(material, uv);
    if !space.differentiates_material(material) {
        return bsdf.eval_mode(wi, wo, mode);
    }
    let mut p = bsdf.params::<Var<'t>>();
    if let Some(b) = space.bsdf_block(material, BsdfParam::Reflectance) {
        p.reflectance = colour_leaves(tape, p.reflectance.value(), b.first, 1.0);
    }
    if let Some(b) = space.bsdf_block(material, BsdfParam::SpecularReflectance) {
        p.specular_reflectance = colour_leaves(tape, p.specular_reflectance.value(), b.first, 1.0);
    }
    if let Some(b) = space.bsdf_block(material, BsdfParam::Alpha) {
        p.alpha = tape.param(p.alpha.value(), &[(b.first, 1.0)]);
    }
    bsdf.eval_params(&p, wi, wo, mode)
}

/// The value `recorded` = L·g that emitter `emitter` sends along a path, as parameter
/// leaves with ∂/∂L_c = `g` when its emission is differentiated, else a constant.
#[inline]
pub fn emitted<'t>(tape: &'t Tape, space: &ParamSpace, emitter: u32, recorded: Color, g: f64) -> Rgb<Var<'t>> {
    match space.emission_block(emitter) {
        Some(b) => colour_leaves(tape, recorded, b.first, g),
        None => Rgb::constant(recorded),
    }
}

/// The geometric factor g of emitter `e`'s value toward the point `x` at distance
/// `dist` (M55): 1/r² for a point light, f(θ)/r² for a spot, 1 for the others.
pub fn emission_factor(e: &Emitter, x: DVec3, dist: f64) -> f64 {
    match e {
        Emitter::Point { .. } => 1.0 / (dist * dist),
        Emitter::Spot(s) => s.falloff_f64(x - s.position) / (dist * dist),
        _ => 1.0,
    }
}

/// What emitter `e` emits, the RGB value an emission parameter stands for: `radiance`
/// (area, constant), `intensity` (point, spot), `irradiance` (directional); `None` for an
/// environment map (its texels are not an emission parameter).
pub fn emission_of(e: &Emitter) -> Option<Color> {
    match e {
        Emitter::Area { radiance, .. } | Emitter::Constant { radiance } => Some(*radiance),
        Emitter::Point { intensity, .. } => Some(*intensity),
        Emitter::Spot(s) => Some(s.intensity),
        Emitter::Directional { irradiance, .. } => Some(*irradiance),
        Emitter::EnvMap(_) => None,
    }
}

/// Whether a path through materials `materials` ending at emitters `emitters` carries a
/// differentiated appearance parameter.
pub fn touches_appearance(space: &ParamSpace, materials: impl IntoIterator<Item = u32>, emitters: impl IntoIterator<Item = u32>) -> bool {
    space.has_appearance()
        && (materials.into_iter().any(|m| space.differentiates_material(m))
            || emitters.into_iter().any(|e| space.emission_block(e).is_some()))
}
