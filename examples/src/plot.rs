//! Small PNG plots without a plotting dependency: line charts (loss curves, error against
//! time) with log-scaled axes, tick marks and numeric labels in a built-in 3×5 pixel font.

use std::path::Path;

/// One line of a chart.
pub struct Series<'a> {
    /// (x, y) points; non-finite or non-positive values are skipped on log axes.
    pub points: &'a [(f64, f64)],
    /// Line colour (sRGB).
    pub color: [u8; 3],
}

/// Axis scaling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic.
    Log,
}

/// A chart: axis scales and size in pixels.
pub struct Chart {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// x scaling.
    pub x_scale: Scale,
    /// y scaling.
    pub y_scale: Scale,
}

const MARGIN_L: i64 = 40;
const MARGIN_B: i64 = 18;
const MARGIN: i64 = 8;

/// 3×5 glyphs for digits, '.', '-', 'e' (rows top to bottom, 3 bits each).
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        'e' => [0, 7, 7, 4, 7],
        _ => return None,
    })
}

struct Canvas {
    w: i64,
    h: i64,
    px: Vec<u8>,
}

impl Canvas {
    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && x < self.w && y < self.h {
            let i = ((y * self.w + x) * 3) as usize;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }
    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3]) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i64).max(1);
        for s in 0..=n {
            let t = s as f64 / n as f64;
            self.set((x0 + (x1 - x0) * t).round() as i64, (y0 + (y1 - y0) * t).round() as i64, c);
        }
    }
    fn text(&mut self, x: i64, y: i64, s: &str, c: [u8; 3]) {
        for (k, ch) in s.chars().enumerate() {
            if let Some(g) = glyph(ch) {
                for (row, bits) in g.iter().enumerate() {
                    for col in 0..3 {
                        if bits & (4 >> col) != 0 {
                            self.set(x + k as i64 * 4 + col, y + row as i64, c);
                        }
                    }
                }
            }
        }
    }
}

fn transform(v: f64, s: Scale) -> Option<f64> {
    match s {
        Scale::Linear => v.is_finite().then_some(v),
        Scale::Log => (v.is_finite() && v > 0.0).then(|| v.log10()),
    }
}

fn label(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e4 || v.abs() < 1e-2) {
        format!("{v:.0e}")
    } else if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

impl Chart {
    /// Render the series to an RGB8 buffer (row-major).
    pub fn render(&self, series: &[Series<'_>]) -> Vec<u8> {
        let (w, h) = (self.width as i64, self.height as i64);
        let mut cv = Canvas { w, h, px: vec![255; (w * h * 3) as usize] };
        let pts = |s: &Series<'_>| -> Vec<(f64, f64)> {
            s.points.iter().filter_map(|&(x, y)| Some((transform(x, self.x_scale)?, transform(y, self.y_scale)?))).collect()
        };
        let all: Vec<(f64, f64)> = series.iter().flat_map(pts).collect();
        let (mut x0, mut x1, mut y0, mut y1) = all.iter().fold((f64::MAX, f64::MIN, f64::MAX, f64::MIN), |a, p| {
            (a.0.min(p.0), a.1.max(p.0), a.2.min(p.1), a.3.max(p.1))
        });
        if all.is_empty() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        if y1 - y0 < 1e-12 {
            y0 -= 0.5;
            y1 += 0.5;
        }
        let (pl, pr, pt, pb) = (MARGIN_L, w - MARGIN, MARGIN, h - MARGIN_B);
        let map = |(x, y): (f64, f64)| {
            (pl as f64 + (x - x0) / (x1 - x0) * (pr - pl) as f64, pb as f64 - (y - y0) / (y1 - y0) * (pb - pt) as f64)
        };
        let axis = [90, 90, 90];
        cv.line((pl as f64, pt as f64), (pl as f64, pb as f64), axis);
        cv.line((pl as f64, pb as f64), (pr as f64, pb as f64), axis);
        for k in 0..=4 {
            let f = k as f64 / 4.0;
            let (yv, xv) = (y0 + f * (y1 - y0), x0 + f * (x1 - x0));
            let (_, py) = map((x0, yv));
            let (px, _) = map((xv, y0));
            cv.line((pl as f64 - 3.0, py), (pl as f64, py), axis);
            cv.line((px, pb as f64), (px, pb as f64 + 3.0), axis);
            let back = |v: f64, s: Scale| if s == Scale::Log { 10f64.powf(v) } else { v };
            let ly = label(back(yv, self.y_scale));
            cv.text(pl - 5 - 4 * ly.len() as i64, py.round() as i64 - 2, &ly, axis);
            let lx = label(back(xv, self.x_scale));
            cv.text(px.round() as i64 - 2 * lx.len() as i64, pb + 6, &lx, axis);
        }
        for s in series {
            let p = pts(s);
            for seg in p.windows(2) {
                cv.line(map(seg[0]), map(seg[1]), s.color);
            }
            if p.len() == 1 {
                let (x, y) = map(p[0]);
                cv.line((x - 2.0, y), (x + 2.0, y), s.color);
            }
        }
        cv.px
    }

    /// Render and write a PNG.
    pub fn write_png(&self, path: &Path, series: &[Series<'_>]) -> Result<(), image::ImageError> {
        let px = self.render(series);
        image::save_buffer(path, &px, self.width, self.height, image::ExtendedColorType::Rgb8)
    }
}

/// Write the loss curve of an optimization (log-scaled loss against iteration).
pub fn write_loss_curve(path: &Path, losses: &[f64]) -> Result<(), image::ImageError> {
    let pts: Vec<(f64, f64)> = losses.iter().enumerate().map(|(i, &l)| (i as f64, l)).collect();
    let chart = Chart { width: 480, height: 300, x_scale: Scale::Linear, y_scale: Scale::Log };
    chart.write_png(path, &[Series { points: &pts, color: [200, 40, 40] }])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_lines_inside_the_plot_area() {
        let pts: Vec<(f64, f64)> = (0..50).map(|i| (i as f64, (-(i as f64) / 10.0).exp())).collect();
        let chart = Chart { width: 200, height: 120, x_scale: Scale::Linear, y_scale: Scale::Log };
        let px = chart.render(&[Series { points: &pts, color: [255, 0, 0] }]);
        let red = px.chunks(3).filter(|c| c == &[255, 0, 0]).count();
        assert!(red > 100, "{red} red pixels");
        // A decreasing curve on a log axis is a straight line from top-left to bottom-right.
        let at = |x: usize, y: usize| &px[(y * 200 + x) * 3..(y * 200 + x) * 3 + 3];
        assert_eq!(at(MARGIN_L as usize, MARGIN as usize), [255, 0, 0]);
    }

    #[test]
    fn degenerate_input_does_not_panic() {
        let chart = Chart { width: 64, height: 48, x_scale: Scale::Log, y_scale: Scale::Log };
        chart.render(&[Series { points: &[(0.0, -1.0), (f64::NAN, 2.0)], color: [0, 0, 0] }]);
        chart.render(&[Series { points: &[(1.0, 1.0)], color: [0, 0, 0] }]);
        chart.render(&[]);
    }
}

