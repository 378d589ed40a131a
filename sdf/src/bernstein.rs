//! Bernstein-coefficient range bounds of tricubic polynomials (RESEARCH.md §3.6):
//! inside one B-spline cell φ and ψ_c are polynomials of degree (3, 3, 3); on a
//! sub-box their Bernstein coefficients bound the range (convex-hull property),
//! and the bound converges quadratically as the box shrinks.

use crate::interval::Interval;

/// Bernstein coefficients on τ ∈ [0, 1] of the cubic with Taylor coefficients `q`
/// (q(τ) = Σ q_k τ^k).
#[inline]
pub fn from_taylor(q: [f64; 4]) -> [f64; 4] {
    [q[0], q[0] + q[1] / 3.0, q[0] + (2.0 * q[1] + q[2]) / 3.0, q[0] + q[1] + q[2] + q[3]]
}

/// Bernstein coefficients of the tensor-product polynomial Σ c[k][j][i] X_i Y_j Z_k,
/// where `x[i]` are the four Bernstein coefficients of the factor X_i (same for
/// y, z) and `c` is indexed `(k·4 + j)·4 + i`. Output indexed `(n·4 + m)·4 + l`.
pub fn tensor(c: &[f64; 64], x: &[[f64; 4]; 4], y: &[[f64; 4]; 4], z: &[[f64; 4]; 4]) -> [f64; 64] {
    let mut t1 = [0.0f64; 64]; // [k][j][l]
    for kj in 0..16 {
        for l in 0..4 {
            t1[kj * 4 + l] = (0..4).map(|i| c[kj * 4 + i] * x[i][l]).sum();
        }
    }
    let mut t2 = [0.0f64; 64]; // [k][m][l]
    for k in 0..4 {
        for m in 0..4 {
            for l in 0..4 {
                t2[(k * 4 + m) * 4 + l] = (0..4).map(|j| t1[(k * 4 + j) * 4 + l] * y[j][m]).sum();
            }
        }
    }
    let mut out = [0.0f64; 64]; // [n][m][l]
    for n in 0..4 {
        for ml in 0..16 {
            out[n * 16 + ml] = (0..4).map(|k| t2[k * 16 + ml] * z[k][n]).sum();
        }
    }
    out
}

/// [min, max] of the coefficients: a sound range bound.
pub fn range(b: &[f64]) -> Interval {
    b.iter().fold(Interval::new(f64::INFINITY, f64::NEG_INFINITY), |r, &v| Interval::new(r.lo.min(v), r.hi.max(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_interpolate() {
        let q = [0.3, -1.0, 2.0, 0.5];
        let b = from_taylor(q);
        assert_eq!(b[0], 0.3);
        assert!((b[3] - q.iter().sum::<f64>()).abs() < 1e-15);
        // de Casteljau at 0.5 equals the polynomial.
        let (b01, b12, b23) = ((b[0] + b[1]) / 2.0, (b[1] + b[2]) / 2.0, (b[2] + b[3]) / 2.0);
        let v = ((b01 + b12) / 2.0 + (b12 + b23) / 2.0) / 2.0;
        let p = q[0] + 0.5 * q[1] + 0.25 * q[2] + 0.125 * q[3];
        assert!((v - p).abs() < 1e-15);
    }
}
