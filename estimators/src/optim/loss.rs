//! Image losses and their adjoints (∂Loss/∂I per pixel), the input of
//! [`crate::gradient`].

use isopath_render::Image;

/// Mean squared error over pixels and channels, L = (1/3N) Σ_pixels Σ_c (I − T)², and its
/// adjoint 2(I − T)/(3N) per pixel and channel. Panics if the images differ in size.
pub fn l2(current: &Image, target: &Image) -> (f64, Vec<[f32; 3]>) {
    assert!(
        current.width == target.width && current.height == target.height,
        "l2: image sizes differ ({}×{} against a {}×{} target)",
        current.width,
        current.height,
        target.width,
        target.height
    );
    let n = (3 * current.data.len()).max(1) as f64;
    let mut loss = 0.0;
    let adjoint = current
        .data
        .iter()
        .zip(&target.data)
        .map(|(c, t)| {
            std::array::from_fn(|k| {
                let d = c[k] as f64 - t[k] as f64;
                loss += d * d;
                (2.0 * d / n) as f32
            })
        })
        .collect();
    (loss / n, adjoint)
}

/// Multiscale L2: the mean over `levels` pyramid levels of the L2 loss between the
/// images box-filtered by 2^k × 2^k blocks (k = 0 … levels − 1; pixels of a partial block
/// at the right or bottom edge take no part in that level), with its adjoint per pixel
/// of the full-resolution image. Coarse levels average the Monte Carlo noise of both
/// images over their blocks and weigh an edge's displacement over a wider footprint, so
/// the early, far-from-target iterations see the shape rather than the noise; level 0
/// keeps the loss's minimum where the images agree. `levels` = 1 is [`l2`].
pub fn multiscale_l2(current: &Image, target: &Image, levels: usize) -> (f64, Vec<[f32; 3]>) {
    let (mut loss, mut adjoint) = l2(current, target);
    let levels = levels.max(1);
    if levels == 1 {
        return (loss, adjoint);
    }
    let (w, h) = (current.width, current.height);
    let inv_levels = 1.0 / levels as f64;
    loss *= inv_levels;
    for a in adjoint.iter_mut() {
        for c in a.iter_mut() {
            *c *= inv_levels as f32;
        }
    }
    for k in 1..levels {
        let b = 1usize << k;
        let (cw, ch) = (w / b, h / b);
        if cw == 0 || ch == 0 {
            break;
        }
        let down = |img: &Image| {
            let mut out = Image::new(cw, ch);
            for y in 0..ch * b {
                for x in 0..cw * b {
                    let (p, q) = (img.data[y * w + x], &mut out.data[(y / b) * cw + x / b]);
                    for c in 0..3 {
                        q[c] += p[c] / (b * b) as f32;
                    }
                }
            }
            out
        };
        let (lk, ak) = l2(&down(current), &down(target));
        loss += lk * inv_levels;
        // The box filter's adjoint spreads each coarse pixel's adjoint over its block.
        let spread = (inv_levels / (b * b) as f64) as f32;
        for y in 0..ch * b {
            for x in 0..cw * b {
                let g = ak[(y / b) * cw + x / b];
                for c in 0..3 {
                    adjoint[y * w + x][c] += g[c] * spread;
                }
            }
        }
    }
    (loss, adjoint)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn multiscale_l2_adjoint_matches_finite_differences() {
        let (w, h) = (7, 5);
        let px = |i: usize, s: f32| [((i * 37 % 11) as f32 * 0.1 + s).sin(), ((i * 13 % 7) as f32 * 0.2).cos() * s, 0.3 * i as f32 / 35.0];
        let t = Image { width: w, height: h, data: (0..w * h).map(|i| px(i, 0.3)).collect() };
        let c = Image { width: w, height: h, data: (0..w * h).map(|i| px(i, 0.7)).collect() };
        assert_eq!(multiscale_l2(&c, &t, 1).0, l2(&c, &t).0);
        let (loss, adj) = multiscale_l2(&c, &t, 3);
        assert!(loss > 0.0 && loss.is_finite());
        let h_ = 1e-3f32;
        for (p, k) in [(0, 0), (8, 1), (17, 2), (34, 0), (6, 1)] {
            let mut up = c.clone();
            up.data[p][k] += h_;
            let mut down = c.clone();
            down.data[p][k] -= h_;
            let fd = (multiscale_l2(&up, &t, 3).0 - multiscale_l2(&down, &t, 3).0) / (2.0 * h_ as f64);
            assert!((fd - adj[p][k] as f64).abs() < 1e-4 * (1.0 + fd.abs()), "pixel {p} channel {k}: {} vs fd {fd}", adj[p][k]);
        }
    }

    #[test]
    fn l2_value_and_adjoint_match_finite_differences() {
        let mk = |v: &[[f32; 3]]| Image { width: 2, height: 1, data: v.to_vec() };
        let t = mk(&[[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]]);
        let c = mk(&[[0.4, 0.2, 0.0], [0.5, 1.0, 0.25]]);
        let (loss, adj) = l2(&c, &t);
        let expect = (0.09 + 0.0 + 0.09 + 0.0 + 0.25 + 0.0625) / 6.0;
        assert!((loss - expect).abs() < 1e-6, "{loss} vs {expect}");
        let h = 1e-3f32;
        for (p, k) in [(0, 0), (1, 1), (1, 2)] {
            let mut up = c.clone();
            up.data[p][k] += h;
            let mut down = c.clone();
            down.data[p][k] -= h;
            let fd = (l2(&up, &t).0 - l2(&down, &t).0) / (2.0 * h as f64);
            assert!((fd - adj[p][k] as f64).abs() < 1e-4, "pixel {p} channel {k}: {} vs fd {fd}", adj[p][k]);
        }
    }
}
