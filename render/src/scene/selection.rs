//! [`EmitterSelection`]: the discrete distribution by which next-event estimation and
//! light subpaths pick an emitter, proportional to emitted power (docs/math.md (M33)).

use crate::emitter::Emitter;
use crate::shape::Shape;

/// Selection probabilities of a scene's emitters, proportional to [`Emitter::power`]
/// (uniform when no emitter has a positive, finite power).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EmitterSelection {
    pmf: Vec<f64>,
    cdf: Vec<f64>,
}

impl EmitterSelection {
    /// The selection over `emitters` of a scene of bounding radius `scene_radius`.
    pub fn new(emitters: &[Emitter], shapes: &[Shape], scene_radius: f64) -> Self {
        Self::from_weights(&emitters.iter().map(|e| e.power(shapes, scene_radius)).collect::<Vec<_>>())
    }

    /// The uniform selection over `n` emitters (Mitsuba's choice).
    pub fn uniform(n: usize) -> Self {
        Self::from_weights(&vec![1.0; n])
    }

    /// From non-negative weights (non-finite count as 0; all zero: uniform).
    pub fn from_weights(weights: &[f64]) -> Self {
        let w: Vec<f64> = weights.iter().map(|&x| if x.is_finite() && x > 0.0 { x } else { 0.0 }).collect();
        let total: f64 = w.iter().sum();
        let pmf: Vec<f64> = if total > 0.0 { w.iter().map(|x| x / total).collect() } else { vec![1.0 / w.len().max(1) as f64; w.len()] };
        let mut acc = 0.0;
        let cdf = pmf
            .iter()
            .map(|p| {
                acc += p;
                acc
            })
            .collect();
        EmitterSelection { pmf, cdf }
    }

    /// Probability of emitter `k` (0 for an index out of range).
    #[inline]
    pub fn pdf(&self, k: u32) -> f64 {
        self.pmf.get(k as usize).copied().unwrap_or(0.0)
    }

    /// The emitter that uniform number `u` ∈ [0, 1) picks (inverse CDF; `None` without
    /// emitters).
    #[inline]
    pub fn pick(&self, u: f64) -> Option<u32> {
        let n = self.cdf.len();
        if n == 0 {
            return None;
        }
        let mut k = self.cdf.partition_point(|&c| c <= u).min(n - 1);
        // Never return an emitter of probability 0 (u at a flat step of the CDF).
        while k > 0 && self.pmf[k] == 0.0 {
            k -= 1;
        }
        while self.pmf[k] == 0.0 && k + 1 < n {
            k += 1;
        }
        Some(k as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_follow_the_weights_and_skip_zero_weights() {
        let s = EmitterSelection::from_weights(&[1.0, 0.0, 3.0]);
        assert_eq!((s.pdf(0), s.pdf(1), s.pdf(2)), (0.25, 0.0, 0.75));
        let n = 10_000;
        let mut count = [0usize; 3];
        for i in 0..n {
            count[s.pick((i as f64 + 0.5) / n as f64).unwrap() as usize] += 1;
        }
        assert_eq!(count, [2500, 0, 7500]);
        assert_eq!(EmitterSelection::from_weights(&[0.0, f64::NAN]).pdf(1), 0.5);
        assert_eq!(EmitterSelection::uniform(0).pick(0.3), None);
    }
}
