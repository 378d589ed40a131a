//! `<texture>`: Mitsuba's `bitmap` (filename, filter_type, wrap_mode, raw, to_uv),
//! `checkerboard` (color0, color1, to_uv) and `volume` (a nested
//! `<volume type="gridvolume" name="volume">` with a 1- or 3-channel `.vol` filename and
//! `to_world`, looked up trilinearly at the hit's position), nested in a BSDF under the
//! name of the parameter they give.

use std::sync::Arc;

use roxmltree::Node;

use super::Reader;
use crate::error::SceneError;
use crate::spectrum::Color;
use crate::texture::{Bitmap, Checkerboard, FilterType, Texture, UvTransform, VolumeTexture, WrapMode};

impl Reader<'_> {
    /// A `<texture type=…>` element.
    pub(super) fn texture(&self, n: Node) -> Result<Texture, SceneError> {
        let ty = self.req(n, "type")?;
        let line = self.line(n);
        let (p, objects) = self.props(n)?;
        if ty == "volume" {
            let t = self.volume_texture(line, &objects)?;
            p.finish()?;
            return Ok(t);
        }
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
            other => {
                return Err(SceneError::at(line, format!("unknown texture plugin '{other}' (supported: bitmap, checkerboard, volume)")))
            }
        };
        p.finish()?;
        Ok(t)
    }

    /// The `<volume type="gridvolume" name="volume">` of a `volume` texture.
    fn volume_texture(&self, line: u32, objects: &[Node]) -> Result<Texture, SceneError> {
        let [v] = objects else {
            return Err(SceneError::at(line, "a volume texture needs exactly one nested <volume type=\"gridvolume\" name=\"volume\">"));
        };
        let vline = self.line(*v);
        if v.tag_name().name() != "volume" || self.req(*v, "type")? != "gridvolume" {
            return Err(SceneError::at(vline, "a volume texture holds a <volume type=\"gridvolume\">"));
        }
        let (vp, inner) = self.props(*v)?;
        if let Some(o) = inner.first() {
            return Err(SceneError::at(self.line(*o), format!("unexpected <{}> inside <volume>", o.tag_name().name())));
        }
        let (f, l) = vp.string("filename")?.ok_or_else(|| SceneError::at(vline, "gridvolume needs 'filename' (a .vol file)"))?;
        let path = self.file(&f, l)?;
        let grid = isopath_sdf::read_vol(&path).map_err(|e| SceneError::at(l, format!("cannot read volume {}: {e}", path.display())))?;
        let data: Vec<[f32; 3]> = match grid.channels {
            1 => grid.data.iter().map(|&g| [g; 3]).collect(),
            3 => grid.data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            c => return Err(SceneError::at(l, format!("{}: a volume texture needs 1 or 3 channels, found {c}", path.display()))),
        };
        let to_world = vp.transform("to_world")?.m;
        vp.finish()?;
        let texture = VolumeTexture::new(grid.res, data, to_world).map_err(|e| SceneError::at(l, format!("{}: {e}", path.display())))?;
        Ok(Texture::Volume(Arc::new(texture)))
    }
}
