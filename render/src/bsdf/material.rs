//! A BSDF whose parameters may be textures, and its resolution at a hit's uv into
//! the constant-parameter [`Bsdf`] that evaluation, sampling and the estimators'
//! replay work with (docs/math.md "Textured BSDFs"). Without textures resolution is
//! a borrow: the constant fast path costs nothing.

use std::borrow::Cow;

use glam::{DVec2, DVec3};

use super::{Bsdf, BsdfModel};
use crate::texture::Texture;

/// Smallest roughness a texture may give (α → 0 is a delta lobe the rough models
/// cannot represent).
const MIN_ALPHA: f64 = 1e-4;

/// The textured parameters of a [`Material`] (each `None` when constant).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BsdfTextures {
    /// `reflectance` of `diffuse`, `diffuse_reflectance` of the plastics.
    pub reflectance: Option<Texture>,
    /// `specular_reflectance` (conductors, dielectrics, plastics).
    pub specular_reflectance: Option<Texture>,
    /// `alpha` (roughness) of `roughconductor` and `roughdielectric`.
    pub alpha: Option<Texture>,
}

impl BsdfTextures {
    /// Whether no parameter is textured.
    pub fn is_empty(&self) -> bool {
        self.reflectance.is_none() && self.specular_reflectance.is_none() && self.alpha.is_none()
    }
}

/// A shape's BSDF with its textures.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The BSDF with constant parameters (a textured parameter holds its texture's
    /// mean, the value lobe-selection weights are computed from, as in Mitsuba).
    pub bsdf: Bsdf,
    textures: Option<Box<BsdfTextures>>,
}

impl From<Bsdf> for Material {
    fn from(bsdf: Bsdf) -> Self {
        Material { bsdf, textures: None }
    }
}

impl Material {
    /// `bsdf` with the textured parameters `textures` (ignored when empty). Fails
    /// when a texture is given for a parameter the model does not have.
    pub fn new(bsdf: Bsdf, textures: BsdfTextures) -> Result<Self, String> {
        if textures.is_empty() {
            return Ok(bsdf.into());
        }
        let name = bsdf.plugin_name();
        let has = |refl: bool, spec: bool, alpha: bool| -> Result<(), String> {
            let bad = [
                (textures.reflectance.is_some() && !refl, "reflectance"),
                (textures.specular_reflectance.is_some() && !spec, "specular_reflectance"),
                (textures.alpha.is_some() && !alpha, "alpha"),
            ];
            match bad.iter().find(|(b, _)| *b) {
                Some((_, what)) => Err(format!("{name}: '{what}' cannot be a texture")),
                None => Ok(()),
            }
        };
        match bsdf.model {
            BsdfModel::Diffuse(_) => has(true, false, false)?,
            BsdfModel::Plastic(_) | BsdfModel::RoughPlastic(_) => has(true, true, false)?,
            BsdfModel::RoughConductor(_) | BsdfModel::RoughDielectric(_) => has(false, true, true)?,
            BsdfModel::Conductor(_) | BsdfModel::Dielectric(_) => has(false, true, false)?,
        }
        Ok(Material { bsdf, textures: Some(Box::new(textures)) })
    }

    /// The textured parameters, if any.
    pub fn textures(&self) -> Option<&BsdfTextures> {
        self.textures.as_deref()
    }

    /// Whether any parameter varies over the surface.
    pub fn is_textured(&self) -> bool {
        self.textures.is_some()
    }

    /// Whether a parameter is a volume texture (looked up by position).
    pub fn has_volume_texture(&self) -> bool {
        self.textures
            .as_deref()
            .is_some_and(|t| [&t.reflectance, &t.specular_reflectance, &t.alpha].iter().any(|x| matches!(x, Some(Texture::Volume(_)))))
    }

    /// Whether a parameter is looked up by surface coordinates (a bitmap or a
    /// checkerboard), which an implicit surface in motion does not have; volume
    /// textures are looked up by position.
    pub fn has_uv_texture(&self) -> bool {
        self.textures.as_deref().is_some_and(|t| {
            [&t.reflectance, &t.specular_reflectance, &t.alpha]
                .iter()
                .any(|x| matches!(x, Some(Texture::Bitmap(_) | Texture::Checkerboard(_))))
        })
    }

    /// The textured parameters, to replace a texture by another of the same parameter
    /// (an optimizer's new texel values, a finite-difference step); `None` when nothing
    /// is textured.
    pub fn textures_mut(&mut self) -> Option<&mut BsdfTextures> {
        self.textures.as_deref_mut()
    }

    /// The BSDF at a hit with surface coordinates `uv` and world position `p` (eq. M42):
    /// a borrow when nothing is textured, else a copy with the textures evaluated (no
    /// heap allocation).
    #[inline]
    pub fn resolve(&self, uv: DVec2, p: DVec3) -> Cow<'_, Bsdf> {
        let Some(t) = self.textures.as_deref() else { return Cow::Borrowed(&self.bsdf) };
        let mut b = self.bsdf.clone();
        let alpha = t.alpha.as_ref().map(|a| a.eval_1(uv, p).max(MIN_ALPHA));
        let refl = t.reflectance.as_ref().map(|r| r.eval(uv, p));
        let spec = t.specular_reflectance.as_ref().map(|s| s.eval(uv, p));
        match &mut b.model {
            BsdfModel::Diffuse(m) => set(&mut m.reflectance, refl),
            BsdfModel::Plastic(m) => {
                set(&mut m.diffuse_reflectance, refl);
                set(&mut m.specular_reflectance, spec);
            }
            BsdfModel::RoughPlastic(m) => {
                set(&mut m.diffuse_reflectance, refl);
                set(&mut m.specular_reflectance, spec);
            }
            BsdfModel::RoughConductor(m) => {
                set(&mut m.distribution.alpha, alpha);
                set(&mut m.specular_reflectance, spec);
            }
            BsdfModel::RoughDielectric(m) => {
                set(&mut m.distribution.alpha, alpha);
                set(&mut m.specular_reflectance, spec);
            }
            BsdfModel::Conductor(m) => set(&mut m.specular_reflectance, spec),
            BsdfModel::Dielectric(m) => set(&mut m.specular_reflectance, spec),
        }
        Cow::Owned(b)
    }
}

#[inline]
fn set<T>(slot: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *slot = v;
    }
}
