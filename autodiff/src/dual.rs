//! [`Dual`]: forward-mode dual numbers, an independent reference for the tape.
//!
//! A `Dual` carries a value and its derivative along one direction. It shares only the
//! elementary rules of [`crate::domain`] with the tape, not the graph machinery, so the
//! property tests that compare the two check the tape's recording and backward walk.

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use crate::domain;
use crate::real::Real;

/// A value `v` with its directional derivative `d`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Dual {
    /// Primal value.
    pub v: f64,
    /// Derivative along the seeded direction.
    pub d: f64,
}

impl Dual {
    /// A variable with value `v` and derivative `d`.
    pub fn new(v: f64, d: f64) -> Self {
        Dual { v, d }
    }

    #[inline]
    fn chain(self, (v, dv): (f64, f64)) -> Self {
        Dual { v, d: if self.d == 0.0 { 0.0 } else { dv * self.d } }
    }
}

/// `a·x` with the zero-adjoint rule: 0 when `x` is 0, whatever `a` is.
#[inline]
fn scaled(a: f64, x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        a * x
    }
}

impl PartialEq for Dual {
    fn eq(&self, o: &Self) -> bool {
        self.v == o.v
    }
}

impl PartialOrd for Dual {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        self.v.partial_cmp(&o.v)
    }
}

impl Add for Dual {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Dual { v: self.v + o.v, d: self.d + o.d }
    }
}

impl Sub for Dual {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Dual { v: self.v - o.v, d: self.d - o.d }
    }
}

impl Mul for Dual {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Dual { v: self.v * o.v, d: scaled(o.v, self.d) + scaled(self.v, o.d) }
    }
}

impl Div for Dual {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        let inv = 1.0 / o.v;
        Dual { v: q, d: scaled(inv, self.d) + scaled(-q * inv, o.d) }
    }
}

impl Neg for Dual {
    type Output = Self;
    fn neg(self) -> Self {
        Dual { v: -self.v, d: -self.d }
    }
}

impl AddAssign for Dual {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl SubAssign for Dual {
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl MulAssign for Dual {
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl DivAssign for Dual {
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl Real for Dual {
    fn from_f64(x: f64) -> Self {
        Dual { v: x, d: 0.0 }
    }
    fn value(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        self.chain(domain::sqrt(self.v))
    }
    fn exp(self) -> Self {
        self.chain(domain::exp(self.v))
    }
    fn ln(self) -> Self {
        self.chain(domain::ln(self.v))
    }
    fn powf(self, e: f64) -> Self {
        self.chain(domain::powf(self.v, e))
    }
    fn sin(self) -> Self {
        self.chain(domain::sin(self.v))
    }
    fn cos(self) -> Self {
        self.chain(domain::cos(self.v))
    }
    fn tan(self) -> Self {
        self.chain(domain::tan(self.v))
    }
    fn acos(self) -> Self {
        self.chain(domain::acos(self.v))
    }
    fn asin(self) -> Self {
        self.chain(domain::asin(self.v))
    }
    fn atan2(self, x: Self) -> Self {
        let (v, dy, dx) = domain::atan2(self.v, x.v);
        Dual { v, d: scaled(dy, self.d) + scaled(dx, x.d) }
    }
    fn abs(self) -> Self {
        self.chain(domain::abs(self.v))
    }
    fn clamp(self, lo: f64, hi: f64) -> Self {
        self.chain(domain::clamp(self.v, lo, hi))
    }
}
