//! Appearance parameters on the tape (docs/math.md "Appearance parameters", (M54)–(M55)).
//!
//! A BSDF parameter or an emitter's emission moves no vertex: the interior replay
//! evaluates the same recorded path, with the differentiated values entering as
//! parameter leaves. A BSDF's reflectance, specular reflectance or roughness goes into
//! [`Bsdf::eval_params`](isopath_render::bsdf::Bsdf::eval_params) (M54); an emitter's
//! recorded value toward a point is L·g, g its geometric factor (1 for radiance,
//! 1/r² for a point light's intensity, f(θ)/r² for a spot's), so ∂value/∂L_c = g (M55);
//! an environment map's value is a bilinear lookup of its texels (M56).

use glam::{DVec2, DVec3};
use isopath_autodiff::{Real, Tape, Var, Vector3};
use isopath_render::bsdf::{BsdfParam, Material, TransportMode};
use isopath_render::emitter::Emitter;
use isopath_render::spectrum::{Color, Rgb};
use isopath_render::texture::Texture;
use isopath_render::Scene;

use crate::params::{AppearanceBlock, ParamSpace};

/// Three parameter leaves R, G, B with values `c`, at indices `first`, `first + 1`,
/// `first + 2`, each with weight `w`.
fn colour_leaves(tape: &Tape, c: Color, first: u32, w: f64) -> Rgb<Var<'_>> {
    Rgb::new(tape.param(c.r, &[(first, w)]), tape.param(c.g, &[(first + 1, w)]), tape.param(c.b, &[(first + 2, w)]))
}

/// Number of values of BSDF parameter `param` of `material`: 3 (or 1 for α) when
/// constant, 3 per texel or voxel when it is a bitmap or volume texture (texel t,
/// channel c at 3t + c).
pub fn bsdf_param_len(material: &Material, param: BsdfParam) -> usize {
    match texture_of(material, param) {
        Some(Texture::Bitmap(b)) => 3 * b.width * b.height,
        Some(Texture::Volume(v)) => 3 * v.len(),
        _ => param.len(),
    }
}

/// The texture giving BSDF parameter `param` of `material`, if it is textured.
pub(crate) fn texture_of(material: &Material, param: BsdfParam) -> Option<&Texture> {
    let t = material.textures()?;
    match param {
        BsdfParam::Reflectance => t.reflectance.as_ref(),
        BsdfParam::SpecularReflectance => t.specular_reflectance.as_ref(),
        BsdfParam::Alpha => t.alpha.as_ref(),
    }
}

/// A colour parameter at a vertex on the tape (M56), or `None` when it is a constant of
/// the replay: `resolved` is its value at the hit (uv, `p`), `x` the vertex's attached
/// position. A differentiated constant is three leaves; a differentiated bitmap is the
/// bilinear sum of its texels; a volume texture is the trilinear sum of its voxels,
/// with the partials to x of the point moving through it (whether or not its voxels are
/// differentiated).
#[allow(clippy::too_many_arguments)]
fn colour_param<'t>(
    tape: &'t Tape,
    texture: Option<&Texture>,
    resolved: Color,
    block: Option<&AppearanceBlock>,
    uv: DVec2,
    p: DVec3,
    x: Vector3<Var<'t>>,
) -> Option<Rgb<Var<'t>>> {
    let moving = x.x.is_recorded() || x.y.is_recorded() || x.z.is_recorded();
    let value = resolved.to_array();
    match texture {
        Some(Texture::Bitmap(b)) => {
            let first = block?.first;
            let st = b.stencil(uv);
            let channel = |c: usize| {
                let pairs: [(u32, f64); 4] = std::array::from_fn(|k| (first + 3 * st[k].0 + c as u32, st[k].1));
                tape.param(value[c], &pairs)
            };
            Some(Rgb::new(channel(0), channel(1), channel(2)))
        }
        Some(Texture::Volume(v)) => {
            if block.is_none() && !moving {
                return None;
            }
            let st = v.stencil(p);
            let data = v.data();
            let channel = |c: usize| {
                let g: DVec3 = st.iter().map(|w| w.grad * data[w.index as usize][c] as f64).sum();
                let pairs: [(u32, f64); 8] =
                    std::array::from_fn(|k| (block.map_or(0, |b| b.first) + 3 * st[k].index + c as u32, st[k].weight));
                let pairs: &[(u32, f64)] = if block.is_some() { &pairs } else { &[] };
                let partials: &[(Var<'t>, f64)] = if moving { &[(x.x, g.x), (x.y, g.y), (x.z, g.z)] } else { &[] };
                tape.node(value[c], partials, pairs)
            };
            Some(Rgb::new(channel(0), channel(1), channel(2)))
        }
        _ => block.map(|b| colour_leaves(tape, resolved, b.first, 1.0)),
    }
}

/// Whether the replay must rebuild material `material`'s parameters at a vertex: one
/// is differentiated, or a volume texture is read at a point that moves.
#[inline]
fn material_on_tape(scene: &Scene, space: &ParamSpace, material: u32, moving: bool) -> bool {
    space.differentiates_material(material) || moving && scene.materials[material as usize].has_volume_texture()
}

/// f_s(wi, wo) (local frame) at a recorded vertex of material `material` — surface
/// coordinates `uv`, recorded position `p`, attached position `x` — with the material's
/// differentiated parameters as parameter leaves and volume textures following `x`; the
/// plain evaluation when neither applies.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn bsdf_eval<'t>(
    tape: &'t Tape,
    scene: &Scene,
    space: &ParamSpace,
    material: u32,
    uv: DVec2,
    p: DVec3,
    x: Vector3<Var<'t>>,
    wi: Vector3<Var<'t>>,
    wo: Vector3<Var<'t>>,
    mode: TransportMode,
) -> Rgb<Var<'t>> {
    let bsdf = scene.bsdf(material, uv, p);
    let moving = x.x.is_recorded() || x.y.is_recorded() || x.z.is_recorded();
    if !material_on_tape(scene, space, material, moving) {
        return bsdf.eval_mode(wi, wo, mode);
    }
    let m = &scene.materials[material as usize];
    let mut params = bsdf.params::<Var<'t>>();
    let reflectance = space.bsdf_block(material, BsdfParam::Reflectance);
    let resolved = params.reflectance.value();
    if let Some(r) = colour_param(tape, texture_of(m, BsdfParam::Reflectance), resolved, reflectance, uv, p, x) {
        params.reflectance = r;
    }
    let specular = space.bsdf_block(material, BsdfParam::SpecularReflectance);
    let resolved = params.specular_reflectance.value();
    if let Some(s) = colour_param(tape, texture_of(m, BsdfParam::SpecularReflectance), resolved, specular, uv, p, x) {
        params.specular_reflectance = s;
    }
    if let Some(b) = space.bsdf_block(material, BsdfParam::Alpha) {
        params.alpha = tape.param(params.alpha.value(), &[(b.first, 1.0)]);
    }
    bsdf.eval_params(&params, wi, wo, mode)
}

/// The value `recorded` = L·g that emitter `emitter` sends along a path, as parameter
/// leaves with ∂/∂L_c = `g` when its emission is differentiated, else a constant. For
/// an environment map the value is the bilinear lookup toward `dir` (world, away from
/// the scene) and its leaves carry the lookup's texel weights.
#[inline]
pub fn emitted<'t>(tape: &'t Tape, scene: &Scene, space: &ParamSpace, emitter: u32, recorded: Color, g: f64, dir: DVec3) -> Rgb<Var<'t>> {
    let Some(b) = space.emission_block(emitter) else { return Rgb::constant(recorded) };
    match &scene.emitters[emitter as usize] {
        Emitter::EnvMap(map) => {
            let st = map.stencil(dir);
            let value = recorded.to_array();
            let channel = |c: usize| {
                let pairs: [(u32, f64); 4] = std::array::from_fn(|k| (b.first + 3 * st[k].0 + c as u32, st[k].1 * g));
                tape.param(value[c], &pairs)
            };
            Rgb::new(channel(0), channel(1), channel(2))
        }
        _ => colour_leaves(tape, recorded, b.first, g),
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
/// environment map, whose parameter is its texels.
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
