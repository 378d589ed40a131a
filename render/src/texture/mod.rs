//! Textures: Mitsuba 3's `bitmap` and `checkerboard` (and constants), looked up at a
//! hit's surface parameterization `uv` ([`crate::shape::Hit::uv`]), and its `volume`
//! texture ([`VolumeTexture`]), looked up at the hit's position. A BSDF whose
//! parameters hold textures is resolved at each hit into the constant-parameter form
//! ([`crate::bsdf::Material::resolve`], docs/math.md "Textured BSDFs").

mod bitmap;
mod volume;

use std::sync::Arc;

use glam::{DAffine3, DVec2, DVec3};

pub use bitmap::{Bitmap, FilterType, WrapMode};
pub use volume::{VolumeTexture, VoxelWeight};

use crate::spectrum::Color;

/// Mitsuba's `to_uv`: an affine map of (u, v, 0) whose x, y components are the
/// texture coordinates looked up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform(pub DAffine3);

impl UvTransform {
    /// The identity.
    pub const IDENTITY: UvTransform = UvTransform(DAffine3::IDENTITY);
    /// Apply the map.
    #[inline]
    pub fn apply(&self, uv: DVec2) -> DVec2 {
        self.0.transform_point3(DVec3::new(uv.x, uv.y, 0.0)).truncate()
    }
}

/// Mitsuba's `checkerboard`: `color0` where the fractional parts of u and v are on the
/// same side of ½, `color1` elsewhere (defaults 0.4 and 0.2).
#[derive(Clone, Debug, PartialEq)]
pub struct Checkerboard {
    /// Value where both fractional parts are below ½ or both above.
    pub color0: Color,
    /// Value elsewhere.
    pub color1: Color,
    /// Mitsuba `to_uv`.
    pub to_uv: UvTransform,
}

impl Checkerboard {
    /// The value at `uv`.
    #[inline]
    pub fn eval(&self, uv: DVec2) -> Color {
        let t = self.to_uv.apply(uv);
        let (mu, mv) = (t.x - t.x.floor() > 0.5, t.y - t.y.floor() > 0.5);
        if mu == mv {
            self.color0
        } else {
            self.color1
        }
    }
}

/// A spatially varying (or constant) RGB parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    /// The same value everywhere (an `rgb` or `float` property).
    Constant(Color),
    /// An image (`bitmap`), shared between the BSDFs that use it.
    Bitmap(Arc<Bitmap>),
    /// `checkerboard`.
    Checkerboard(Checkerboard),
    /// `volume`: an RGB grid looked up at the hit's world position.
    Volume(Arc<VolumeTexture>),
}

/// Rec. 709 luminance weights: Mitsuba's `eval_1` of an RGB texture (a scalar
/// parameter such as `alpha` given as a colour texture).
const LUMINANCE: [f64; 3] = [0.212671, 0.715160, 0.072169];

impl Texture {
    /// The value at a hit with surface coordinates `uv` and world position `p`.
    #[inline]
    pub fn eval(&self, uv: DVec2, p: DVec3) -> Color {
        match self {
            Texture::Constant(c) => *c,
            Texture::Bitmap(b) => b.eval(uv),
            Texture::Checkerboard(c) => c.eval(uv),
            Texture::Volume(v) => v.eval(p),
        }
    }
    /// A scalar parameter at a hit: the luminance of the value (Mitsuba `eval_1`).
    #[inline]
    pub fn eval_1(&self, uv: DVec2, p: DVec3) -> f64 {
        let c = self.eval(uv, p);
        LUMINANCE[0] * c.r + LUMINANCE[1] * c.g + LUMINANCE[2] * c.b
    }
    /// The constant value, if the texture does not vary.
    pub fn constant(&self) -> Option<Color> {
        match self {
            Texture::Constant(c) => Some(*c),
            _ => None,
        }
    }
    /// Mean over the texture's domain (Mitsuba `mean()`: what lobe-selection weights
    /// such as plastic's specular sampling weight are computed from).
    pub fn mean(&self) -> Color {
        match self {
            Texture::Constant(c) => *c,
            Texture::Bitmap(b) => b.mean(),
            Texture::Checkerboard(c) => (c.color0 + c.color1).scale(0.5),
            Texture::Volume(v) => v.mean(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mitsuba 3.9's `checkerboard` (defaults 0.4 / 0.2; `to_uv` scale 4 and translate).
    #[test]
    fn checkerboard_matches_mitsuba() {
        let c = Checkerboard { color0: Color::splat(0.4), color1: Color::splat(0.2), to_uv: UvTransform::IDENTITY };
        for (uv, want) in [((0.1, 0.1), 0.4), ((0.6, 0.1), 0.2), ((0.6, 0.6), 0.4), ((0.1, 0.6), 0.2)] {
            assert_eq!(c.eval(DVec2::new(uv.0, uv.1)).r, want, "{uv:?}");
        }
        let scaled = Checkerboard { to_uv: UvTransform(DAffine3::from_scale(DVec3::new(4.0, 4.0, 1.0))), ..c.clone() };
        assert_eq!(scaled.eval(DVec2::new(0.2, 0.1)).r, 0.2);
        let shifted = Checkerboard { to_uv: UvTransform(DAffine3::from_translation(DVec3::new(0.5, 0.0, 0.0))), ..c };
        assert_eq!(shifted.eval(DVec2::new(0.1, 0.1)).r, 0.2);
    }
}
