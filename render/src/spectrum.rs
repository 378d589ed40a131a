//! [`Rgb`]: a linear-RGB triple over any [`Real`], the renderer's colour type.
//!
//! Mitsuba 3's `scalar_rgb` variant renders in linear sRGB primaries; so does isopath.
//! Being generic over `Real` lets BSDF and emitter values be recorded on the tape.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Sub};

use isopath_autodiff::Real;

/// A linear RGB value (radiance, reflectance, throughput).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rgb<T> {
    /// Red.
    pub r: T,
    /// Green.
    pub g: T,
    /// Blue.
    pub b: T,
}

impl<T: Real> Rgb<T> {
    /// From components.
    #[inline]
    pub fn new(r: T, g: T, b: T) -> Self {
        Rgb { r, g, b }
    }
    /// The same value in all three channels.
    #[inline]
    pub fn splat(v: T) -> Self {
        Rgb { r: v, g: v, b: v }
    }
    /// Black.
    #[inline]
    pub fn zero() -> Self {
        Self::splat(T::zero())
    }
    /// A constant from plain floats (carries no derivative).
    #[inline]
    pub fn from_f64(c: [f64; 3]) -> Self {
        Rgb::new(T::from_f64(c[0]), T::from_f64(c[1]), T::from_f64(c[2]))
    }
    /// A constant from a plain colour.
    #[inline]
    pub fn constant(c: Color) -> Self {
        Self::from_f64(c.to_array())
    }
    /// Primal values.
    #[inline]
    pub fn value(self) -> Color {
        Rgb::new(self.r.value(), self.g.value(), self.b.value())
    }
    /// Component-wise map.
    #[inline]
    pub fn map(self, f: impl Fn(T) -> T) -> Self {
        Rgb::new(f(self.r), f(self.g), f(self.b))
    }
    /// Multiply every channel by a scalar.
    #[inline]
    pub fn scale(self, s: T) -> Self {
        Rgb::new(self.r * s, self.g * s, self.b * s)
    }
    /// Whether all channels are exactly zero.
    #[inline]
    pub fn is_black(self) -> bool {
        self.r.value() == 0.0 && self.g.value() == 0.0 && self.b.value() == 0.0
    }
    /// Largest channel value (used for Russian roulette, like Mitsuba's `dr::max`).
    #[inline]
    pub fn max_value(self) -> f64 {
        self.r.value().max(self.g.value()).max(self.b.value())
    }
    /// Mean of the channels (used for sampling weights).
    #[inline]
    pub fn mean_value(self) -> f64 {
        (self.r.value() + self.g.value() + self.b.value()) / 3.0
    }
}

/// A plain colour.
pub type Color = Rgb<f64>;

impl Color {
    /// The channels as an array.
    #[inline]
    pub fn to_array(self) -> [f64; 3] {
        [self.r, self.g, self.b]
    }
    /// Whether every channel is finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.r.is_finite() && self.g.is_finite() && self.b.is_finite()
    }
    /// Rec. 709 luminance Y (Mitsuba's `luminance`).
    #[inline]
    pub fn luminance(self) -> f64 {
        0.212671 * self.r + 0.715160 * self.g + 0.072169 * self.b
    }
    /// This colour with `amount` added to the channels `channels` (0 R, 1 G, 2 B): a
    /// finite-difference step along some channels.
    pub fn with_added(self, channels: std::ops::Range<usize>, amount: f64) -> Color {
        let mut a = self.to_array();
        channels.for_each(|k| a[k] += amount);
        Color::new(a[0], a[1], a[2])
    }
}

impl<T: Real> Add for Rgb<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Rgb::new(self.r + o.r, self.g + o.g, self.b + o.b)
    }
}
impl<T: Real> Sub for Rgb<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Rgb::new(self.r - o.r, self.g - o.g, self.b - o.b)
    }
}
impl<T: Real> Mul for Rgb<T> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Rgb::new(self.r * o.r, self.g * o.g, self.b * o.b)
    }
}
impl<T: Real> Mul<T> for Rgb<T> {
    type Output = Self;
    #[inline]
    fn mul(self, s: T) -> Self {
        self.scale(s)
    }
}
impl<T: Real> Div<T> for Rgb<T> {
    type Output = Self;
    #[inline]
    fn div(self, s: T) -> Self {
        Rgb::new(self.r / s, self.g / s, self.b / s)
    }
}
impl<T: Real> AddAssign for Rgb<T> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Real> MulAssign for Rgb<T> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
