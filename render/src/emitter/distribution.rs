//! Piecewise-constant 1D and 2D distributions (inverse-CDF sampling with densities),
//! for importance-sampling environment maps.

/// A piecewise-constant density on [0, 1) with `n` equal bins.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    cdf: Vec<f64>,
    func: Vec<f64>,
    integral: f64,
}

impl Distribution1D {
    /// From non-negative bin values (all zero: uniform).
    pub fn new(func: &[f64]) -> Self {
        let n = func.len().max(1);
        let mut f: Vec<f64> = func.iter().map(|v| if v.is_finite() { v.max(0.0) } else { 0.0 }).collect();
        if f.is_empty() {
            f.push(1.0);
        }
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0);
        let mut acc = 0.0;
        for v in &f {
            acc += v / n as f64;
            cdf.push(acc);
        }
        let integral = acc;
        if integral > 0.0 {
            for c in cdf.iter_mut() {
                *c /= integral;
            }
        } else {
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f64 / n as f64;
            }
            f.iter_mut().for_each(|v| *v = 1.0);
        }
        Distribution1D { cdf, func: f, integral: integral.max(0.0) }
    }
    /// Number of bins.
    pub fn len(&self) -> usize {
        self.func.len()
    }
    /// Whether there are no bins (never: at least one).
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }
    /// Mean of the bin values (the integral over \[0,1)).
    pub fn integral(&self) -> f64 {
        self.integral
    }
    /// Sample: (x ∈ \[0,1), density at x, bin index).
    pub fn sample(&self, u: f64) -> (f64, f64, usize) {
        let n = self.func.len();
        let i = self.cdf.partition_point(|&c| c <= u).clamp(1, n) - 1;
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        let du = if c1 > c0 { (u - c0) / (c1 - c0) } else { 0.5 };
        let x = ((i as f64 + du) / n as f64).min(1.0 - f64::EPSILON);
        (x, self.pdf_bin(i), i)
    }
    /// Density of bin `i`.
    pub fn pdf_bin(&self, i: usize) -> f64 {
        let n = self.func.len() as f64;
        (self.cdf[i + 1] - self.cdf[i]) * n
    }
    /// Density at x ∈ [0, 1).
    pub fn pdf(&self, x: f64) -> f64 {
        let n = self.func.len();
        let i = ((x * n as f64) as usize).min(n - 1);
        self.pdf_bin(i)
    }
}

/// A piecewise-constant density on \[0,1)² (rows: marginal in v, conditionals in u).
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// From a `w × h` table, row-major (row = v).
    pub fn new(values: &[f64], w: usize, h: usize) -> Self {
        let conditional: Vec<Distribution1D> = (0..h).map(|r| Distribution1D::new(&values[r * w..(r + 1) * w])).collect();
        let marg: Vec<f64> = conditional.iter().map(|c| c.integral()).collect();
        Distribution2D { conditional, marginal: Distribution1D::new(&marg) }
    }
    /// Sample (u, v) and its density.
    pub fn sample(&self, u: [f64; 2]) -> ([f64; 2], f64) {
        let (v, pv, row) = self.marginal.sample(u[1]);
        let (x, pu, _) = self.conditional[row].sample(u[0]);
        ([x, v], pv * pu)
    }
    /// Density at (u, v).
    pub fn pdf(&self, uv: [f64; 2]) -> f64 {
        let h = self.conditional.len();
        let row = ((uv[1] * h as f64) as usize).min(h - 1);
        self.marginal.pdf_bin(row) * self.conditional[row].pdf(uv[0])
    }
}
