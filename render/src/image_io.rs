//! Image files: EXR (f32 linear RGB, for data) and PNG (tonemapped sRGB, for
//! looking), chosen by extension; EXR reading for environment maps.

use std::path::Path;

use crate::film::Image;

/// Write `img` as an EXR (f32 RGB).
pub fn write_exr(img: &Image, path: &Path) -> Result<(), String> {
    exr::prelude::write_rgb_file(path, img.width, img.height, |x, y| {
        let p = img.data[y * img.width + x];
        (p[0], p[1], p[2])
    })
    .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The sRGB transfer function of a linear value in \[0, 1\].
#[inline]
pub fn srgb_encode(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Write `img` as an 8-bit sRGB PNG (linear values clamped to \[0, 1\], then encoded:
/// the same "tonemapping" Mitsuba applies when it writes PNG).
pub fn write_png(img: &Image, path: &Path) -> Result<(), String> {
    let mut buf = image::RgbImage::new(img.width as u32, img.height as u32);
    for (i, px) in buf.pixels_mut().enumerate() {
        let p = img.data[i];
        *px = image::Rgb(p.map(|c| (srgb_encode(c) * 255.0 + 0.5) as u8));
    }
    buf.save(path).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Write by extension: `.exr` or `.png`.
pub fn write_image(img: &Image, path: &Path) -> Result<(), String> {
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("exr") => write_exr(img, path),
        Some("png") => write_png(img, path),
        _ => Err(format!("unknown image extension of {} (use .exr or .png)", path.display())),
    }
}

/// Read the first RGB(A) layer of an EXR file (alpha ignored).
pub fn read_exr(path: &Path) -> Result<Image, String> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| Image::new(res.width(), res.height()),
        |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = img.width;
            img.data[pos.y() * w + pos.x()] = [r, g, b];
        },
    )
    .map_err(|e| format!("cannot read EXR {}: {e}", path.display()))?;
    Ok(img.layer_data.channel_data.pixels)
}
