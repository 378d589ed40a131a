//! `<texture>`: Mitsuba's `bitmap` (filename, filter_type, wrap_mode, raw, to_uv)
//! and `checkerboard` (color0, color1, to_uv), nested in a BSDF under the name of
//! the parameter they give.

use std::sync::Arc;

use roxmltree::Node;

use super::Reader;
use crate::error::SceneError;
use crate::spectrum::Color;
use crate::texture::{Bitmap, Checkerboard, FilterType, Texture, UvTransform, WrapMode};

impl Reader<'_> {
    /// A `<texture type=…>` element.
    pub(super) fn texture(&self, n: Node) -> Result<Texture, SceneError> {
        let ty = self.req(n, "type")?;
        let line = self.line(n);
        let (p, objects) = self.props(n)?;
        if let Some(o) = objects.first() {
            return Err(SceneError::at(self.line(*o), format!("unexpected <{}> inside <{}>", o.tag_name().name(), p.what)));
        }
        let to_uv = UvTransform(p.transform("to_uv")?.m);
        let t = match ty.as_str() {
            "checkerboard" => Texture::Checkerboard(Checkerboard {
                color0: p.color("color0", Color::splat(0.4))?,
                color1: p.color("color1", Color::splat(0.2))?,
                to_uv,
            }),
            "bitmap" => {
                let (f, l) = p.string("filename")?.ok_or_else(|| SceneError::at(line, "bitmap needs 'filename'"))?;
                let path = self.file(&f, l)?;
                let filter = p
                    .choice("filter_type", &[("bilinear", FilterType::Bilinear), ("nearest", FilterType::Nearest)])?
                    .unwrap_or(FilterType::Bilinear);
                let wrap = p
                    .choice("wrap_mode", &[("repeat", WrapMode::Repeat), ("mirror", WrapMode::Mirror), ("clamp", WrapMode::Clamp)])?
                    .unwrap_or(WrapMode::Repeat);
                let raw = p.bool("raw", false)?;
                let bitmap = Bitmap::load(&path, raw, filter, wrap, to_uv).map_err(|e| SceneError::at(l, e))?;
                Texture::Bitmap(Arc::new(bitmap))
            }
            other => return Err(SceneError::at(line, format!("unknown texture plugin '{other}' (supported: bitmap, checkerboard)"))),
        };
        p.finish()?;
        Ok(t)
    }
}
