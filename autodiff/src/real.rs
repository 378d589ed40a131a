//! The [`Real`] trait: one scalar interface for plain floats and recorded variables, so
//! that BSDF, emitter, camera and geometry code is written once and runs either fast
//! (f32/f64) or on the tape ([`Var`](crate::Var)) or in forward mode ([`Dual`](crate::Dual)).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar that generic rendering code can compute with.
///
/// Constants enter through [`Real::from_f64`]; for a tape variable they are *not*
/// recorded, and an operation between two constants records nothing either, so code
/// that touches no differentiated quantity leaves the tape empty.
///
/// Domain edges (sqrt of 0 or a negative number, acos/asin at ±1, ln of 0, atan2 at the
/// origin, abs at 0) have the values and derivatives listed in [`crate::domain`]: finite,
/// identical across all implementations. Comparisons and branching use [`Real::value`].
pub trait Real:
    Copy
    + Debug
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// A constant (carries no derivative).
    fn from_f64(x: f64) -> Self;
    /// The primal value, for comparisons, branching and output.
    fn value(self) -> f64;
    /// Square root; 0 with derivative 0 for x ≤ 0.
    fn sqrt(self) -> Self;
    /// Exponential.
    fn exp(self) -> Self;
    /// Natural logarithm, clamped below at `f64::MIN_POSITIVE`.
    fn ln(self) -> Self;
    /// `self^e` for a constant exponent; `max(self, 0)^e` outside the domain.
    fn powf(self, e: f64) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Tangent.
    fn tan(self) -> Self;
    /// Arc cosine of the input clamped to [−1, 1].
    fn acos(self) -> Self;
    /// Arc sine of the input clamped to [−1, 1].
    fn asin(self) -> Self;
    /// Four-quadrant arc tangent of `self / x`; 0 at the origin.
    fn atan2(self, x: Self) -> Self;
    /// Absolute value (derivative 0 at 0).
    fn abs(self) -> Self;
    /// Clamp to the constant interval [lo, hi] (derivative 0 where clamped).
    fn clamp(self, lo: f64, hi: f64) -> Self;

    /// The zero constant.
    #[inline]
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
    /// The one constant.
    #[inline]
    fn one() -> Self {
        Self::from_f64(1.0)
    }
    /// `a` if `cond`, else `b`; the derivative is the chosen branch's.
    #[inline]
    fn select(cond: bool, a: Self, b: Self) -> Self {
        if cond {
            a
        } else {
            b
        }
    }
    /// The smaller of two values (the first on a tie); its derivative follows it.
    #[inline]
    fn min(self, other: Self) -> Self {
        Self::select(other.value() < self.value(), other, self)
    }
    /// The larger of two values (the first on a tie); its derivative follows it.
    #[inline]
    fn max(self, other: Self) -> Self {
        Self::select(other.value() > self.value(), other, self)
    }
    /// `self * self`.
    #[inline]
    fn square(self) -> Self {
        self * self
    }
    /// `1 / self` (IEEE: ±inf at 0).
    #[inline]
    fn recip(self) -> Self {
        Self::one() / self
    }
    /// Whether the value is finite.
    #[inline]
    fn is_finite(self) -> bool {
        self.value().is_finite()
    }
}

macro_rules! impl_real_for_float {
    ($t:ty) => {
        impl Real for $t {
            #[inline]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn value(self) -> f64 {
                self as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                if self > 0.0 {
                    <$t>::sqrt(self)
                } else {
                    0.0
                }
            }
            #[inline]
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            #[inline]
            fn ln(self) -> Self {
                <$t>::ln(<$t>::max(self, <$t>::MIN_POSITIVE))
            }
            #[inline]
            fn powf(self, e: f64) -> Self {
                let e = e as $t;
                if self > 0.0 {
                    <$t>::powf(self, e)
                } else if e > 0.0 {
                    0.0
                } else if e == 0.0 {
                    1.0
                } else {
                    <$t>::min(<$t>::powf(<$t>::MIN_POSITIVE, e), <$t>::MAX)
                }
            }
            #[inline]
            fn sin(self) -> Self {
                <$t>::sin(self)
            }
            #[inline]
            fn cos(self) -> Self {
                <$t>::cos(self)
            }
            #[inline]
            fn tan(self) -> Self {
                <$t>::tan(self)
            }
            #[inline]
            fn acos(self) -> Self {
                <$t>::acos(<$t>::clamp(self, -1.0, 1.0))
            }
            #[inline]
            fn asin(self) -> Self {
                <$t>::asin(<$t>::clamp(self, -1.0, 1.0))
            }
            #[inline]
            fn atan2(self, x: Self) -> Self {
                if self == 0.0 && x == 0.0 {
                    0.0
                } else {
                    <$t>::atan2(self, x)
                }
            }
            #[inline]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline]
            fn clamp(self, lo: f64, hi: f64) -> Self {
                let (lo, hi) = (lo as $t, hi as $t);
                if self < lo {
                    lo
                } else if self > hi {
                    hi
                } else {
                    self
                }
            }
            #[inline]
            fn select(cond: bool, a: Self, b: Self) -> Self {
                if cond {
                    a
                } else {
                    b
                }
            }
        }
    };
}

impl_real_for_float!(f32);
impl_real_for_float!(f64);
