//! The interpolating cubic B-spline prefilter (docs/math.md (M5a)) and its adjoint
//! (M5b): the coefficients c = P s whose clamped spline (docs/math.md (M5)) takes the
//! values s at the nodes, and the pull-back of a coefficient gradient onto the samples.
//!
//! At node i of one axis the spline is (c_{i−1} + 4c_i + c_{i+1})/6 with the clamped
//! taps c_{−1} = c_0, c_N = c_{N−1} of [`crate::GridSdf`]'s evaluation, so the 1D system
//! B c = s has diagonal 4/6 (5/6 in the first and last row) and off-diagonals 1/6:
//! symmetric and strictly diagonally dominant, solved by the Thomas algorithm on every
//! grid line, axis after axis (P = B_z⁻¹ B_y⁻¹ B_x⁻¹, the factors act on different
//! axes and commute). Since every B is symmetric, Pᵀ = B_x⁻ᵀ B_y⁻ᵀ B_z⁻ᵀ is the same
//! three solves: [`Prefilter::adjoint`] is exact in exact arithmetic (tested to rounding
//! against ⟨P a, b⟩ = ⟨a, Pᵀ b⟩).

use rayon::prelude::*;

/// The prefilter of a grid of one resolution: a linear map on x-fastest value arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Prefilter {
    /// Resolution (nx, ny, nz), each ≥ 2.
    pub res: [usize; 3],
}

impl Prefilter {
    /// c = P s in place (docs/math.md (M5a)): `v` holds the samples, x fastest, and
    /// receives the B-spline coefficients that interpolate them.
    pub fn apply(&self, v: &mut [f64]) {
        for axis in 0..3 {
            self.solve_axis(v, axis);
        }
    }

    /// g_s = Pᵀ g_c in place (docs/math.md (M5b)): a gradient with respect to the
    /// coefficients becomes one with respect to the samples.
    pub fn adjoint(&self, g: &mut [f64]) {
        for axis in (0..3).rev() {
            self.solve_axis(g, axis);
        }
    }

    /// B⁻¹ along `axis` on every grid line of `v`.
    fn solve_axis(&self, v: &mut [f64], axis: usize) {
        let [nx, ny, nz] = self.res;
        assert_eq!(v.len(), nx * ny * nz, "Prefilter: value count does not match {:?}", self.res);
        match axis {
            0 => v.par_chunks_mut(nx).for_each(|line| solve_line(line, 1, &mut vec![0.0; nx])),
            // y lines stay inside one z slab.
            1 => v.par_chunks_mut(nx * ny).for_each(|slab| {
                let mut scratch = vec![0.0; ny];
                for i in 0..nx {
                    solve_line(&mut slab[i..], nx, &mut scratch);
                }
            }),
            // z lines cross every slab: solve x-contiguous blocks of lines in parallel on copies.
            _ => {
                let plane = nx * ny;
                let solved: Vec<Vec<f64>> = (0..plane)
                    .into_par_iter()
                    .map(|l| {
                        let mut line: Vec<f64> = (0..nz).map(|k| v[k * plane + l]).collect();
                        solve_line(&mut line, 1, &mut vec![0.0; nz]);
                        line
                    })
                    .collect();
                for (l, line) in solved.iter().enumerate() {
                    for (k, x) in line.iter().enumerate() {
                        v[k * plane + l] = *x;
                    }
                }
            }
        }
    }
}

/// Solve B c = d in place on the line d[0], d[stride], … (n = scratch.len() entries)
/// by the Thomas algorithm; `scratch` receives the eliminated super-diagonal.
fn solve_line(d: &mut [f64], stride: usize, cp: &mut [f64]) {
    let n = cp.len();
    let b = |i: usize| if i == 0 || i == n - 1 { 5.0 / 6.0 } else { 4.0 / 6.0 };
    const OFF: f64 = 1.0 / 6.0;
    cp[0] = OFF / b(0);
    d[0] /= b(0);
    for i in 1..n {
        let m = b(i) - OFF * cp[i - 1];
        cp[i] = OFF / m;
        d[i * stride] = (d[i * stride] - OFF * d[(i - 1) * stride]) / m;
    }
    for i in (0..n - 1).rev() {
        d[i * stride] -= cp[i] * d[(i + 1) * stride];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bspline;

    /// The clamped spline of coefficients `c` at node (i, j, k), in f64.
    fn at_node(res: [usize; 3], c: &[f64], n: [usize; 3]) -> f64 {
        let w = [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0];
        let tap = |d: usize, t: usize| (n[d] as isize - 1 + t as isize).clamp(0, res[d] as isize - 1) as usize;
        let mut s = 0.0;
        for (tz, wz) in w.iter().enumerate() {
            for (ty, wy) in w.iter().enumerate() {
                for (tx, wx) in w.iter().enumerate() {
                    s += wx * wy * wz * c[(tap(2, tz) * res[1] + tap(1, ty)) * res[0] + tap(0, tx)];
                }
            }
        }
        s
    }

    fn values(n: usize, seed: usize) -> Vec<f64> {
        (0..n).map(|i| ((i * 37 + seed * 101) % 23) as f64 * 0.1 - 1.1).collect()
    }

    #[test]
    fn spline_of_the_coefficients_passes_through_the_samples() {
        assert_eq!(bspline::weights(0.0), [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0, 0.0]);
        for res in [[5, 4, 3], [2, 2, 2], [9, 2, 7]] {
            let s = values(res[0] * res[1] * res[2], 1);
            let mut c = s.clone();
            Prefilter { res }.apply(&mut c);
            for k in 0..res[2] {
                for j in 0..res[1] {
                    for i in 0..res[0] {
                        let v = at_node(res, &c, [i, j, k]);
                        assert!((v - s[(k * res[1] + j) * res[0] + i]).abs() < 1e-12, "{res:?} ({i},{j},{k}): {v}");
                    }
                }
            }
        }
    }

    #[test]
    fn adjoint_is_the_transpose() {
        let res = [6, 5, 4];
        let n = 120;
        let (a, b) = (values(n, 2), values(n, 3));
        let (mut pa, mut ptb) = (a.clone(), b.clone());
        let p = Prefilter { res };
        p.apply(&mut pa);
        p.adjoint(&mut ptb);
        let lhs: f64 = pa.iter().zip(&b).map(|(x, y)| x * y).sum();
        let rhs: f64 = a.iter().zip(&ptb).map(|(x, y)| x * y).sum();
        assert!((lhs - rhs).abs() < 1e-12 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
    }
}
