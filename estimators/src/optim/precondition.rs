//! Gradient smoothing before the Adam step (docs/math.md (M29a)): the gradient of the
//! image loss with respect to N³ coefficients, estimated from a few samples per pixel, is
//! noise at the voxel scale, and Adam (which normalizes each coefficient's step by its own
//! running magnitude) turns that noise into steps of ±lr on every coefficient, which
//! roughen the surface at the voxel scale. Convolving the gradient with a Gaussian of a
//! voxel or two (a cheap stand-in for the Sobolev preconditioner (I + λL)⁻¹ of Nicolet et
//! al. 2021) removes the frequencies the samples cannot resolve and keeps the descent
//! direction (the kernel is positive definite, so the smoothed gradient stays a descent
//! direction of the loss).

use rayon::prelude::*;

use super::regularize::Dims;

/// Convolve `grad` (x fastest, dimensions `dims`) with a normalized Gaussian of standard
/// deviation `sigma` voxels per axis, truncated at 3σ, borders clamped (separable: one
/// pass per axis). `sigma` ≤ 0 leaves it unchanged.
pub fn smooth_gradient(grad: &mut [f64], dims: Dims, sigma: f64) {
    let [nx, ny, nz] = dims.0;
    assert_eq!(grad.len(), nx * ny * nz, "smooth_gradient: length mismatch");
    if sigma <= 0.0 || !sigma.is_finite() || grad.is_empty() {
        return;
    }
    let radius = (3.0 * sigma).ceil() as usize;
    let mut kernel: Vec<f64> = (0..=radius).map(|d| (-0.5 * (d as f64 / sigma).powi(2)).exp()).collect();
    let total = kernel[0] + 2.0 * kernel[1..].iter().sum::<f64>();
    kernel.iter_mut().for_each(|w| *w /= total);
    let mut scratch = vec![0.0; grad.len()];
    for axis in 0..3 {
        let n = dims.0[axis];
        if n < 2 {
            continue;
        }
        let stride = [1, nx, nx * ny][axis];
        let src: &[f64] = grad;
        // Output slabs of constant z are disjoint; each reads the source anywhere.
        scratch.par_chunks_mut(nx * ny).enumerate().for_each(|(k, slab)| {
            for j in 0..ny {
                for i in 0..nx {
                    let id = (k * ny + j) * nx + i;
                    let t = [i, j, k][axis];
                    let line = id - t * stride;
                    let mut acc = kernel[0] * src[id];
                    for (d, w) in kernel.iter().enumerate().skip(1) {
                        let lo = t.saturating_sub(d);
                        let hi = (t + d).min(n - 1);
                        acc += w * (src[line + lo * stride] + src[line + hi * stride]);
                    }
                    slab[j * nx + i] = acc;
                }
            }
        });
        grad.copy_from_slice(&scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dims(n: usize) -> Dims {
        Dims([n, n + 1, n + 2])
    }

    #[test]
    fn keeps_a_constant_and_the_sum_of_an_interior_impulse() {
        let d = dims(9);
        let len = 9 * 10 * 11;
        let mut c = vec![2.5; len];
        smooth_gradient(&mut c, d, 1.3);
        assert!(c.iter().all(|v| (v - 2.5).abs() < 1e-12));
        let mut g = vec![0.0; len];
        let centre = (5 * 10 + 5) * 9 + 4;
        g[centre] = 1.0;
        smooth_gradient(&mut g, d, 1.0);
        assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-12, "mass {}", g.iter().sum::<f64>());
        assert!(g[centre] < 0.1 && g[centre] > 0.0);
        // Symmetric about the impulse along each axis.
        for s in [1, 9, 90] {
            assert!((g[centre + s] - g[centre - s]).abs() < 1e-15);
        }
    }

    #[test]
    fn is_a_descent_direction_and_damps_the_highest_frequency() {
        let d = Dims([8, 8, 8]);
        let g: Vec<f64> = (0..512).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
        let mut s = g.clone();
        smooth_gradient(&mut s, d, 1.0);
        assert!(g.iter().zip(&s).map(|(a, b)| a * b).sum::<f64>() > 0.0);
        let checker: Vec<f64> = (0..512).map(|i| if (i % 8 + (i / 8) % 8 + i / 64) % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let mut c = checker.clone();
        smooth_gradient(&mut c, d, 1.0);
        let inner = (3 * 8 + 3) * 8 + 3;
        assert!(c[inner].abs() < 0.05 * checker[inner].abs(), "{}", c[inner]);
    }
}
