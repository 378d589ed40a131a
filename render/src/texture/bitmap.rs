//! Mitsuba's `bitmap` texture: an RGB image looked up at uv with `filter_type`
//! bilinear or nearest and `wrap_mode` repeat, mirror or clamp (row 0 of the image at
//! v = 0, as Mitsuba). PNG values are sRGB-decoded to linear unless `raw`; EXR values
//! are linear.

use std::path::Path;

use glam::DVec2;

use super::UvTransform;
use crate::spectrum::Color;

/// Texel reconstruction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterType {
    /// Bilinear interpolation of the four texels around the point (Mitsuba's default).
    Bilinear,
    /// The texel containing the point.
    Nearest,
}

/// What lies outside \[0, 1\]².
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrapMode {
    /// Periodic continuation (Mitsuba's default).
    Repeat,
    /// Periodic continuation of the image and its mirror image.
    Mirror,
    /// The border texels extend outward.
    Clamp,
}

/// An RGB image texture.
#[derive(Clone, Debug, PartialEq)]
pub struct Bitmap {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// Linear RGB texels, row-major, row 0 at v = 0.
    pub data: Vec<[f32; 3]>,
    /// Reconstruction filter.
    pub filter: FilterType,
    /// Wrap mode.
    pub wrap: WrapMode,
    /// Mitsuba `to_uv`.
    pub to_uv: UvTransform,
}

/// The sRGB decoding of an encoded value in \[0, 1\] (IEC 61966-2-1).
#[inline]
pub fn srgb_decode(v: f64) -> f64 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

#[inline]
fn wrap_index(i: i64, n: usize, mode: WrapMode) -> usize {
    let n = n as i64;
    let j = match mode {
        WrapMode::Repeat => i.rem_euclid(n),
        WrapMode::Clamp => i.clamp(0, n - 1),
        WrapMode::Mirror => {
            let k = i.rem_euclid(2 * n);
            if k >= n {
                2 * n - 1 - k
            } else {
                k
            }
        }
    };
    j as usize
}

impl Bitmap {
    /// Read `path` (`.png`: 8/16-bit, sRGB-decoded unless `raw`; `.exr`: linear RGB).
    pub fn load(path: &Path, raw: bool, filter: FilterType, wrap: WrapMode, to_uv: UvTransform) -> Result<Bitmap, String> {
        let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
        let (width, height, data) = match ext.as_deref() {
            Some("exr") => {
                let img = crate::image_io::read_exr(path)?;
                (img.width, img.height, img.data)
            }
            Some("png") => {
                let img = image::open(path).map_err(|e| format!("cannot read image {}: {e}", path.display()))?.to_rgb32f();
                let decode = |v: f32| if raw { v } else { srgb_decode(v as f64) as f32 };
                let data = img.pixels().map(|p| [decode(p.0[0]), decode(p.0[1]), decode(p.0[2])]).collect();
                (img.width() as usize, img.height() as usize, data)
            }
            _ => return Err(format!("unsupported bitmap file {} (use .png or .exr)", path.display())),
        };
        if width == 0 || height == 0 {
            return Err(format!("bitmap {} is empty", path.display()));
        }
        if data.iter().any(|p: &[f32; 3]| p.iter().any(|c| !c.is_finite())) {
            return Err(format!("bitmap {} has non-finite values", path.display()));
        }
        Ok(Bitmap { width, height, data, filter, wrap, to_uv })
    }

    #[inline]
    fn texel(&self, x: i64, y: i64) -> Color {
        let (x, y) = (wrap_index(x, self.width, self.wrap), wrap_index(y, self.height, self.wrap));
        let p = self.data[y * self.width + x];
        Color::new(p[0] as f64, p[1] as f64, p[2] as f64)
    }

    /// The filtered value at `uv` (Mitsuba's lookup: texel centres at (i + ½)/res).
    #[inline]
    pub fn eval(&self, uv: DVec2) -> Color {
        let t = self.to_uv.apply(uv);
        let (w, h) = (self.width as f64, self.height as f64);
        match self.filter {
            FilterType::Nearest => self.texel((t.x * w).floor() as i64, (t.y * h).floor() as i64),
            FilterType::Bilinear => {
                let (x, y) = (t.x * w - 0.5, t.y * h - 0.5);
                let (x0, y0) = (x.floor(), y.floor());
                let (fx, fy) = (x - x0, y - y0);
                let (i, j) = (x0 as i64, y0 as i64);
                let top = self.texel(i, j).scale(1.0 - fx) + self.texel(i + 1, j).scale(fx);
                let bottom = self.texel(i, j + 1).scale(1.0 - fx) + self.texel(i + 1, j + 1).scale(fx);
                top.scale(1.0 - fy) + bottom.scale(fy)
            }
        }
    }

    /// The texels [`Bitmap::eval`] reads at `uv` and their weights (flat index y·width + x;
    /// `Nearest` gives one texel of weight 1 and three of weight 0): the derivative of a
    /// lookup with respect to each texel value.
    #[inline]
    pub fn stencil(&self, uv: DVec2) -> [(u32, f64); 4] {
        let t = self.to_uv.apply(uv);
        let (w, h) = (self.width as f64, self.height as f64);
        let at = |x: i64, y: i64| (wrap_index(y, self.height, self.wrap) * self.width + wrap_index(x, self.width, self.wrap)) as u32;
        match self.filter {
            FilterType::Nearest => {
                let i = at((t.x * w).floor() as i64, (t.y * h).floor() as i64);
                [(i, 1.0), (i, 0.0), (i, 0.0), (i, 0.0)]
            }
            FilterType::Bilinear => {
                let (x, y) = (t.x * w - 0.5, t.y * h - 0.5);
                let (x0, y0) = (x.floor(), y.floor());
                let (fx, fy) = (x - x0, y - y0);
                let (i, j) = (x0 as i64, y0 as i64);
                [
                    (at(i, j), (1.0 - fx) * (1.0 - fy)),
                    (at(i + 1, j), fx * (1.0 - fy)),
                    (at(i, j + 1), (1.0 - fx) * fy),
                    (at(i + 1, j + 1), fx * fy),
                ]
            }
        }
    }

    /// Mean texel value.
    pub fn mean(&self) -> Color {
        let mut s = [0.0f64; 3];
        for p in &self.data {
            for c in 0..3 {
                s[c] += p[c] as f64;
            }
        }
        let n = self.data.len() as f64;
        Color::new(s[0] / n, s[1] / n, s[2] / n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 4×2 image with texel (x, y) = (x/4, y, ½).
    fn ramp(filter: FilterType, wrap: WrapMode) -> Bitmap {
        let data = (0..2).flat_map(|y| (0..4).map(move |x| [x as f32 / 4.0, y as f32, 0.5])).collect();
        Bitmap { width: 4, height: 2, data, filter, wrap, to_uv: UvTransform::IDENTITY }
    }

    /// Mitsuba 3.9's `bitmap` lookups of the same image at uv (0.1, 0.1), (0.6, 0.8),
    /// (1.2, −0.3), (−0.1, 1.1): (red, green) per point, from `texture.eval(si)`.
    #[test]
    fn lookups_match_mitsuba() {
        let uvs = [DVec2::new(0.1, 0.1), DVec2::new(0.6, 0.8), DVec2::new(1.2, -0.3), DVec2::new(-0.1, 1.1)];
        let cases = [
            (FilterType::Bilinear, WrapMode::Repeat, [[0.075, 0.3], [0.475, 0.9], [0.075, 0.9], [0.675, 0.3]]),
            (FilterType::Bilinear, WrapMode::Mirror, [[0.0, 0.0], [0.475, 1.0], [0.675, 0.1], [0.0, 1.0]]),
            (FilterType::Bilinear, WrapMode::Clamp, [[0.0, 0.0], [0.475, 1.0], [0.75, 0.0], [0.0, 1.0]]),
            (FilterType::Nearest, WrapMode::Repeat, [[0.0, 0.0], [0.5, 1.0], [0.0, 1.0], [0.75, 0.0]]),
            (FilterType::Nearest, WrapMode::Mirror, [[0.0, 0.0], [0.5, 1.0], [0.75, 0.0], [0.0, 1.0]]),
            (FilterType::Nearest, WrapMode::Clamp, [[0.0, 0.0], [0.5, 1.0], [0.75, 0.0], [0.0, 1.0]]),
        ];
        for (filter, wrap, want) in cases {
            let b = ramp(filter, wrap);
            for (uv, w) in uvs.iter().zip(want) {
                let c = b.eval(*uv);
                assert!((c.r - w[0]).abs() < 1e-5 && (c.g - w[1]).abs() < 1e-5, "{filter:?} {wrap:?} at {uv}: {c:?}, Mitsuba {w:?}");
                assert!((c.b - 0.5).abs() < 1e-6);
            }
        }
    }

    /// sRGB decoding of 8-bit values (Mitsuba: 128 → 0.21586).
    #[test]
    fn srgb_decoding() {
        assert!((srgb_decode(128.0 / 255.0) - 0.21586).abs() < 1e-5);
        assert_eq!(srgb_decode(0.0), 0.0);
        assert!((srgb_decode(1.0) - 1.0).abs() < 1e-12);
        assert!((srgb_decode(0.02) - 0.02 / 12.92).abs() < 1e-12);
    }
}
