//! The one place where each elementary function's value *and derivative* are defined,
//! including at the edges of its domain.
//!
//! Every [`Real`](crate::Real) implementation (f32/f64 plain, the tape [`Var`](crate::Var),
//! the forward-mode [`Dual`](crate::Dual)) goes through these rules, so plain and recorded
//! runs of the same generic code give the same values, and the two AD modes give the same
//! derivatives. The conventions are chosen so that no function returns NaN:
//!
//! | function | outside / at the edge of the domain | value | derivative |
//! |---|---|---|---|
//! | `sqrt(x)` | x ≤ 0 | 0 | 0 (the subgradient of `sqrt(max(x,0))` from the flat side) |
//! | `ln(x)` | x < `f64::MIN_POSITIVE` | `ln(MIN_POSITIVE)` ≈ −708.4 | 0 |
//! | `powf(x, e)` | x ≤ 0 | 0 for e > 0, 1 for e = 0, `min(MIN_POSITIVE^e, f64::MAX)` for e < 0 | 0 |
//! | `acos(x)`, `asin(x)` | \|x\| ≥ 1 | the value at the clamped input | 0 |
//! | `atan2(y, x)` | x = y = 0 | 0 | 0 |
//! | `abs(x)` | x = 0 | 0 | 0 |
//!
//! Inside the domain, values are IEEE results of the same expression and derivatives are
//! exact (they may be very large near an edge, e.g. `acos` near ±1, but stay finite).
//! Overflow (`exp(800)`, division by a number so tiny that the quotient overflows) is not a
//! domain edge: it follows IEEE and a non-finite adjoint is caught by
//! [`Tape::backward`](crate::Tape::backward), which then rejects the whole sample.

/// Value and derivative of `sqrt`, with the convention above.
#[inline]
pub fn sqrt(x: f64) -> (f64, f64) {
    if x > 0.0 {
        let s = x.sqrt();
        (s, 0.5 / s)
    } else {
        (0.0, 0.0)
    }
}

/// Value and derivative of `exp` (IEEE: overflows to +inf above ~709.78).
#[inline]
pub fn exp(x: f64) -> (f64, f64) {
    let e = x.exp();
    (e, e)
}

/// Value and derivative of the natural logarithm, clamped below at the smallest normal.
#[inline]
pub fn ln(x: f64) -> (f64, f64) {
    if x >= f64::MIN_POSITIVE {
        (x.ln(), 1.0 / x)
    } else {
        (f64::MIN_POSITIVE.ln(), 0.0)
    }
}

/// Value and derivative of `x^e` for a constant exponent `e`.
#[inline]
pub fn powf(x: f64, e: f64) -> (f64, f64) {
    if x > 0.0 {
        let p = x.powf(e);
        (p, e * p / x)
    } else if e > 0.0 {
        (0.0, 0.0)
    } else if e == 0.0 {
        (1.0, 0.0)
    } else {
        (f64::MIN_POSITIVE.powf(e).min(f64::MAX), 0.0)
    }
}

/// Value and derivative of `sin`.
#[inline]
pub fn sin(x: f64) -> (f64, f64) {
    let (s, c) = x.sin_cos();
    (s, c)
}

/// Value and derivative of `cos`.
#[inline]
pub fn cos(x: f64) -> (f64, f64) {
    let (s, c) = x.sin_cos();
    (c, -s)
}

/// Value and derivative of `tan` (1/cos², finite in floating point since cos never hits 0).
#[inline]
pub fn tan(x: f64) -> (f64, f64) {
    let t = x.tan();
    (t, 1.0 + t * t)
}

/// Value and derivative of `acos`, input clamped to [−1, 1].
#[inline]
pub fn acos(x: f64) -> (f64, f64) {
    if x > -1.0 && x < 1.0 {
        (x.acos(), -1.0 / (1.0 - x * x).sqrt())
    } else {
        (x.clamp(-1.0, 1.0).acos(), 0.0)
    }
}

/// Value and derivative of `asin`, input clamped to [−1, 1].
#[inline]
pub fn asin(x: f64) -> (f64, f64) {
    if x > -1.0 && x < 1.0 {
        (x.asin(), 1.0 / (1.0 - x * x).sqrt())
    } else {
        (x.clamp(-1.0, 1.0).asin(), 0.0)
    }
}

/// Value and partials (∂/∂y, ∂/∂x) of `atan2(y, x)`; zero at the origin.
#[inline]
pub fn atan2(y: f64, x: f64) -> (f64, f64, f64) {
    let r2 = x * x + y * y;
    if r2 > 0.0 {
        (y.atan2(x), x / r2, -y / r2)
    } else {
        (0.0, 0.0, 0.0)
    }
}

/// Value and derivative of `|x|`, with derivative 0 at 0.
#[inline]
pub fn abs(x: f64) -> (f64, f64) {
    if x > 0.0 {
        (x, 1.0)
    } else if x < 0.0 {
        (-x, -1.0)
    } else {
        (0.0, 0.0)
    }
}

/// Value and derivative of `clamp(x, lo, hi)`: 1 strictly inside, 0 where clamped.
#[inline]
pub fn clamp(x: f64, lo: f64, hi: f64) -> (f64, f64) {
    if x < lo {
        (lo, 0.0)
    } else if x > hi {
        (hi, 0.0)
    } else {
        (x, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rule_is_finite_at_its_domain_edges() {
        let edges = [0.0, -0.0, -1.0, 1.0, -1e-300, 1e-300, f64::MIN_POSITIVE, -5.0];
        for &x in &edges {
            for (v, d) in [sqrt(x), ln(x), acos(x), asin(x), abs(x), powf(x, 0.5), powf(x, 0.0)] {
                assert!(v.is_finite() && d.is_finite(), "x = {x}: ({v}, {d})");
            }
        }
        for x in [0.0, -1.0] {
            let (v, d) = powf(x, -2.0);
            assert!(v.is_finite() && d == 0.0);
        }
        let (v, a, b) = atan2(0.0, 0.0);
        assert_eq!((v, a, b), (0.0, 0.0, 0.0));
    }

    #[test]
    fn derivatives_match_central_differences_inside_the_domain() {
        let h = 1e-6;
        let fd = |f: &dyn Fn(f64) -> (f64, f64), x: f64| (f(x + h).0 - f(x - h).0) / (2.0 * h);
        let cases: [(&dyn Fn(f64) -> (f64, f64), f64); 9] = [
            (&sqrt, 0.7),
            (&exp, 0.3),
            (&ln, 2.5),
            (&|x| powf(x, 2.7), 1.3),
            (&sin, 0.4),
            (&cos, 0.4),
            (&tan, 1.1),
            (&acos, 0.3),
            (&asin, -0.6),
        ];
        for (f, x) in cases {
            let d = f(x).1;
            assert!((d - fd(f, x)).abs() < 1e-7 * (1.0 + d.abs()), "x = {x}: {d} vs {}", fd(f, x));
        }
    }
}
