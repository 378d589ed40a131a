//! Naming an appearance parameter (docs/math.md "Appearance parameters"):
//! `albedo:ID[:TEXEL][:r|g|b]`, `specular:ID[:TEXEL][:r|g|b]`, `roughness:ID`,
//! `emitter:ID[:r|g|b]`, and the scene at a perturbed value of it.

use std::ops::Range;
use std::sync::Arc;

use isopath_render::bsdf::BsdfParam;
use isopath_render::emitter::{Emitter, EnvMap};
use isopath_render::scene::IntegratorKind;
use isopath_render::texture::{Bitmap, Texture};
use isopath_render::{Color, Scene};

use super::shape_named;
use crate::appearance::{emission_of, texture_of};
use crate::params::{AppearanceKind, ParamSpace};

/// An appearance parameter: its block, and which of its values move.
#[derive(Clone, Debug, PartialEq)]
pub struct AppearanceSpec {
    /// The block it belongs to.
    pub kind: AppearanceKind,
    /// The texel or voxel (flat index) that moves, or `None` for all of them (a
    /// constant parameter is one texel).
    pub texel: Option<u32>,
    /// The channels that move (`0..3` for all of R, G, B; `0..1` for a roughness).
    pub channels: Range<u32>,
}

impl AppearanceSpec {
    /// Whether the name selects its whole block (no texel, every channel; a roughness
    /// has one): what can be set, read back, optimized or asked for a gradient.
    pub fn is_whole(&self) -> bool {
        self.texel.is_none() && (self.channels.len() == 3 || matches!(self.kind, AppearanceKind::Bsdf { param: BsdfParam::Alpha, .. }))
    }
}

/// The indices of a parameter vector a parameter name selects (each with direction
/// weight 1): within `block`, laid out `stride` values per texel, the channels
/// `channels` of texel `texel` (or of every texel).
#[derive(Clone, Debug, PartialEq)]
pub struct Selected {
    block: Range<u32>,
    stride: u32,
    texel: Option<u32>,
    channels: Range<u32>,
}

impl Selected {
    /// The single index `j`.
    pub fn one(j: u32) -> Selected {
        Selected { block: j..j + 1, stride: 1, texel: None, channels: 0..1 }
    }

    /// Whether index `j` is selected.
    #[inline]
    pub fn contains(&self, j: &u32) -> bool {
        if !self.block.contains(j) {
            return false;
        }
        let local = j - self.block.start;
        self.channels.contains(&(local % self.stride)) && self.texel.is_none_or(|t| local / self.stride == t)
    }

    /// The first selected index (the only one for a scalar parameter).
    pub fn first(&self) -> u32 {
        self.block.start + self.texel.unwrap_or(0) * self.stride + self.channels.start
    }
}

fn channels(spec: &str, name: Option<&str>) -> Result<Range<u32>, String> {
    match name {
        None => Ok(0..3),
        Some("r") => Ok(0..1),
        Some("g") => Ok(1..2),
        Some("b") => Ok(2..3),
        Some(other) => Err(format!("bad parameter '{spec}': unknown channel '{other}' (expected r, g or b)")),
    }
}

/// The flat index of texel `coords` (`i,j`: column, row from the top) of environment
/// map `m`.
fn envmap_texel(spec: &str, m: &EnvMap, coords: &str) -> Result<u32, String> {
    let c: Vec<usize> = coords
        .split(',')
        .map(|v| v.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("bad parameter '{spec}': '{coords}' is neither a channel (r, g, b) nor texel coordinates (i,j)"))?;
    match c.as_slice() {
        [i, j] if *i < m.width && *j < m.height => Ok((j * m.width + i) as u32),
        [_, _] => Err(format!("bad parameter '{spec}': texel {coords} is outside the {}×{} environment map", m.width, m.height)),
        _ => Err(format!("bad parameter '{spec}': an environment map's texel is i,j")),
    }
}

/// The flat index of texel `coords` (`i,j` or `i,j,k`) of `texture`.
fn texel_index(spec: &str, texture: Option<&Texture>, coords: &str) -> Result<u32, String> {
    let c: Vec<usize> =
        coords.split(',').map(|v| v.trim().parse::<usize>()).collect::<Result<_, _>>().map_err(|_| {
            format!("bad parameter '{spec}': '{coords}' is neither a channel (r, g, b) nor texel coordinates (i,j or i,j,k)")
        })?;
    let (dims, index): (Vec<usize>, usize) = match texture {
        Some(Texture::Bitmap(b)) if c.len() == 2 => (vec![b.width, b.height], c[1] * b.width + c[0]),
        Some(Texture::Volume(v)) if c.len() == 3 => {
            let r = v.res();
            (r.to_vec(), (c[2] * r[1] + c[1]) * r[0] + c[0])
        }
        Some(Texture::Bitmap(_)) => return Err(format!("bad parameter '{spec}': a bitmap texel is i,j")),
        Some(Texture::Volume(_)) => return Err(format!("bad parameter '{spec}': a volume texture's voxel is i,j,k")),
        _ => return Err(format!("bad parameter '{spec}': the parameter is not a bitmap or volume texture, it has no texels")),
    };
    if c.iter().zip(&dims).any(|(i, n)| i >= n) {
        let size: Vec<String> = dims.iter().map(|d| d.to_string()).collect();
        return Err(format!("bad parameter '{spec}': texel {coords} is outside the {} texture", size.join("×")));
    }
    Ok(index as u32)
}

impl AppearanceSpec {
    /// Parse an appearance `spec` (split at ':' into `parts`) against `scene`.
    pub(super) fn parse(spec: &str, parts: &[&str], scene: &Scene) -> Result<AppearanceSpec, String> {
        let is_channel = |s: &str| matches!(s, "r" | "g" | "b");
        let bad = || {
            format!("bad parameter '{spec}': expected albedo:ID[:TEXEL][:r|g|b], specular:ID[:TEXEL][:r|g|b], roughness:ID or emitter:ID[:r|g|b]")
        };
        let (what, id, rest) = match parts {
            [what, id, rest @ ..] if rest.len() <= 2 => (*what, *id, rest),
            _ => return Err(bad()),
        };
        if what == "emitter" {
            let named = scene.emitter_names.iter().position(|n| !id.is_empty() && n == id);
            let emitter = match named {
                Some(k) => k as u32,
                None => {
                    let (_, s) = shape_named(scene, id).map_err(|e| format!("{e}; and no emitter has id '{id}'"))?;
                    s.emitter.ok_or_else(|| format!("shape '{id}' is not an emitter"))?
                }
            };
            let kind = AppearanceKind::Emission { emitter };
            let (texel, channel) = match (rest, &scene.emitters[emitter as usize]) {
                ([], _) => (None, None),
                ([c], _) if is_channel(c) => (None, Some(*c)),
                ([t], Emitter::EnvMap(m)) => (Some(envmap_texel(spec, m, t)?), None),
                ([t, c], Emitter::EnvMap(m)) => (Some(envmap_texel(spec, m, t)?), Some(*c)),
                ([c], _) => {
                    return Err(format!("bad parameter '{spec}': unknown channel '{c}' (expected r, g or b; texels only for an envmap)"))
                }
                _ => return Err(bad()),
            };
            return Ok(AppearanceSpec { kind, texel, channels: channels(spec, channel)? });
        }
        let param = match what {
            "albedo" | "reflectance" => BsdfParam::Reflectance,
            "specular" => BsdfParam::SpecularReflectance,
            _ => BsdfParam::Alpha,
        };
        let (_, shape) = shape_named(scene, id)?;
        let material = shape.bsdf;
        scene.materials[material as usize].bsdf.supports_param(param).map_err(|e| format!("shape '{id}': {e}"))?;
        let texture = texture_of(&scene.materials[material as usize], param);
        if matches!(texture, Some(Texture::Checkerboard(_))) {
            return Err(format!("shape '{id}': its '{}' is a checkerboard, which has no texels to differentiate", param.property()));
        }
        if param == BsdfParam::Alpha {
            if !rest.is_empty() {
                return Err(format!("bad parameter '{spec}': a roughness has no channels or texels"));
            }
            if texture.is_some() {
                return Err(format!("shape '{id}': its 'alpha' is a texture; a textured roughness is not a parameter"));
            }
            return Ok(AppearanceSpec { kind: AppearanceKind::Bsdf { material, param }, texel: None, channels: 0..1 });
        }
        // rest: [], [c], [texel], [texel, c]
        let (texel, channel) = match rest {
            [] => (None, None),
            [one] if is_channel(one) => (None, Some(*one)),
            [one] => (Some(texel_index(spec, texture, one)?), None),
            [t, c] => (Some(texel_index(spec, texture, t)?), Some(*c)),
            _ => return Err(bad()),
        };
        Ok(AppearanceSpec { kind: AppearanceKind::Bsdf { material, param }, texel, channels: channels(spec, channel)? })
    }

    /// Whether the estimators can differentiate this parameter: under `bdpt` an emission
    /// is followed as L/detach(L) (module [`crate::appearance`]), so a selected channel
    /// that emits nothing is refused there.
    pub fn check_differentiable(&self, scene: &Scene) -> Result<(), String> {
        if let AppearanceKind::Emission { emitter } = self.kind {
            let bdpt = scene.integrator.kind == IntegratorKind::Bdpt;
            match emission_of(&scene.emitters[emitter as usize]) {
                None if bdpt => return Err("bdpt does not differentiate environment-map texels (use the path integrator)".into()),
                Some(l) if bdpt && self.channels.clone().any(|c| l.to_array()[c as usize] == 0.0) => {
                    return Err("bdpt differentiates an emission relative to its value: a channel that emits nothing has no derivative there (use the path integrator)".into());
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The parameter space of this block and the indices it selects.
    pub fn space(&self, scene: &Scene) -> (ParamSpace, Selected) {
        let mut space = ParamSpace::new();
        let (block, stride) = match self.kind {
            AppearanceKind::Bsdf { material, param } => (space.add_bsdf_param(scene, material, param), param.len() as u32),
            AppearanceKind::Emission { emitter } => (space.add_emission(scene, emitter), 3),
        };
        let selected = Selected { block: block.first..block.first + block.len, stride, texel: self.texel, channels: self.channels.clone() };
        (space, selected)
    }

    /// `scene` with the selected values changed by `amount`. The emitter selection
    /// (by power) and a plastic's lobe-selection weight stay those of `scene`
    /// ([`isopath_render::bsdf::Bsdf::perturbed`]): they are sampling choices, and two
    /// renders with the same seed then make the same random decisions, so their
    /// difference is the derivative's without the noise of diverging samples.
    pub fn perturbed_scene(&self, scene: &Scene, amount: f64) -> Scene {
        let mut out = scene.clone();
        let channels = self.channels.start as usize..self.channels.end as usize;
        let bump = |c: &mut Color| *c = c.with_added(channels.clone(), amount);
        let bump_texels = |data: &mut [[f32; 3]]| {
            for (t, v) in data.iter_mut().enumerate() {
                if self.texel.is_none_or(|s| s as usize == t) {
                    channels.clone().for_each(|k| v[k] += amount as f32);
                }
            }
        };
        match self.kind {
            AppearanceKind::Bsdf { material, param } => {
                let m = &mut out.materials[material as usize];
                let reflectance = param == BsdfParam::Reflectance;
                let textured =
                    m.textures_mut().and_then(|t| if reflectance { t.reflectance.as_mut() } else { t.specular_reflectance.as_mut() });
                match textured {
                    Some(Texture::Bitmap(b)) => {
                        let mut moved: Bitmap = (**b).clone();
                        bump_texels(&mut moved.data);
                        *b = Arc::new(moved);
                    }
                    Some(Texture::Volume(v)) => {
                        let mut data = v.data().to_vec();
                        bump_texels(&mut data);
                        *v = Arc::new(v.with_data(data).expect("finite values"));
                    }
                    _ => m.bsdf = m.bsdf.perturbed(param, channels.clone(), amount).expect("checked by parse"),
                }
            }
            AppearanceKind::Emission { emitter } => match &mut out.emitters[emitter as usize] {
                Emitter::Area { radiance: c, .. } | Emitter::Constant { radiance: c } => bump(c),
                Emitter::Point { intensity: c, .. } => bump(c),
                Emitter::Spot(s) => bump(&mut s.intensity),
                Emitter::Directional { irradiance: c, .. } => bump(c),
                // The texels move, the sampling distribution stays the loaded one (a
                // sampling choice, as the emitter selection).
                Emitter::EnvMap(m) => bump_texels(&mut m.data),
            },
        }
        out
    }
}

/// The texture of BSDF parameter `param` of `material`, mutably.
fn texture_mut(scene: &mut Scene, material: u32, param: BsdfParam) -> Option<&mut Texture> {
    let t = scene.materials[material as usize].textures_mut()?;
    match param {
        BsdfParam::Reflectance => t.reflectance.as_mut(),
        BsdfParam::SpecularReflectance => t.specular_reflectance.as_mut(),
        BsdfParam::Alpha => t.alpha.as_mut(),
    }
}

/// The values of appearance block `kind` in `scene`, in the parameter vector's layout
/// (R, G, B per texel; one value for a roughness).
pub fn appearance_values(scene: &Scene, kind: AppearanceKind) -> Vec<f64> {
    match kind {
        AppearanceKind::Bsdf { material, param } => match texture_of(&scene.materials[material as usize], param) {
            Some(Texture::Bitmap(b)) => b.data.iter().flatten().map(|&v| v as f64).collect(),
            Some(Texture::Volume(v)) => v.data().iter().flatten().map(|&v| v as f64).collect(),
            _ => {
                let p = scene.materials[material as usize].bsdf.params::<f64>();
                match param {
                    BsdfParam::Reflectance => p.reflectance.to_array().to_vec(),
                    BsdfParam::SpecularReflectance => p.specular_reflectance.to_array().to_vec(),
                    BsdfParam::Alpha => vec![p.alpha],
                }
            }
        },
        AppearanceKind::Emission { emitter } => match &scene.emitters[emitter as usize] {
            Emitter::EnvMap(m) => m.data.iter().flatten().map(|&v| v as f64).collect(),
            e => emission_of(e).expect("every other emitter has an emission").to_array().to_vec(),
        },
    }
}

/// The array shape of appearance block `kind` in `scene`: `[3]` for a colour, `[]` for
/// a roughness, `[h, w, 3]` for a bitmap, `[nz, ny, nx, 3]` for a volume texture.
pub fn appearance_shape(scene: &Scene, kind: AppearanceKind) -> Vec<usize> {
    match kind {
        AppearanceKind::Bsdf { material, param } => match texture_of(&scene.materials[material as usize], param) {
            Some(Texture::Bitmap(b)) => vec![b.height, b.width, 3],
            Some(Texture::Volume(v)) => {
                let [nx, ny, nz] = v.res();
                vec![nz, ny, nx, 3]
            }
            _ if param == BsdfParam::Alpha => vec![],
            _ => vec![3],
        },
        AppearanceKind::Emission { emitter } => match &scene.emitters[emitter as usize] {
            Emitter::EnvMap(m) => vec![m.height, m.width, 3],
            _ => vec![3],
        },
    }
}

/// `scene` with appearance block `kind` set to `values` (the layout of
/// [`appearance_values`]; same count, finite). A BSDF's lobe-selection weights follow its
/// value only through [`isopath_render::bsdf::Bsdf::perturbed`]'s rule: they stay the
/// loaded ones, a sampling choice.
pub fn with_appearance_values(scene: &Scene, kind: AppearanceKind, values: &[f64]) -> Result<Scene, String> {
    let old = appearance_values(scene, kind);
    if values.len() != old.len() {
        return Err(format!("{} values given, the parameter has {}", values.len(), old.len()));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(format!("value {i} is not finite"));
    }
    let mut out = scene.clone();
    match kind {
        AppearanceKind::Bsdf { material, param } => {
            let texels =
                |vals: &[f64]| -> Vec<[f32; 3]> { vals.chunks_exact(3).map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).collect() };
            match texture_mut(&mut out, material, param) {
                Some(Texture::Bitmap(b)) => {
                    let mut moved: Bitmap = (**b).clone();
                    moved.data = texels(values);
                    *b = Arc::new(moved);
                }
                Some(Texture::Volume(v)) => *v = Arc::new(v.with_data(texels(values))?),
                _ => {
                    let m = &mut out.materials[material as usize];
                    for (c, (new, was)) in values.iter().zip(&old).enumerate() {
                        m.bsdf = m.bsdf.perturbed(param, c..c + 1, new - was)?;
                    }
                }
            }
        }
        AppearanceKind::Emission { emitter } => {
            let c = Color::new(values[0], values[1], values.get(2).copied().unwrap_or(0.0));
            match &mut out.emitters[emitter as usize] {
                Emitter::Area { radiance, .. } | Emitter::Constant { radiance } => *radiance = c,
                Emitter::Point { intensity, .. } => *intensity = c,
                Emitter::Spot(s) => s.intensity = c,
                Emitter::Directional { irradiance, .. } => *irradiance = c,
                Emitter::EnvMap(m) => {
                    let data = values.chunks_exact(3).map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).collect();
                    **m = m.with_data(data);
                }
            }
        }
    }
    Ok(out)
}
