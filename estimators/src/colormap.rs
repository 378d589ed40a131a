//! Pictures of derivative images: a diverging colour map (blue − white + red), symmetric
//! about zero, so that the sign and the shape of a derivative are readable at a glance.

/// Map `v / scale` ∈ [−1, 1] to sRGB bytes: −1 deep blue, 0 white, +1 deep red
/// (a piecewise-linear approximation of the cool-warm map of Moreland 2009).
pub fn diverging(v: f64, scale: f64) -> [u8; 3] {
    const NEG: [f64; 3] = [59.0, 76.0, 192.0];
    const MID: [f64; 3] = [242.0, 242.0, 242.0];
    const POS: [f64; 3] = [180.0, 4.0, 38.0];
    let t = if scale > 0.0 && v.is_finite() { (v / scale).clamp(-1.0, 1.0) } else { 0.0 };
    let (end, a) = if t < 0.0 { (NEG, -t) } else { (POS, t) };
    std::array::from_fn(|c| (MID[c] + (end[c] - MID[c]) * a).round() as u8)
}

/// A robust symmetric scale for an image of signed values: the 99th percentile of |v|
/// (so that a few extreme pixels do not wash the picture out); 1 for an all-zero image.
pub fn robust_scale(values: impl Iterator<Item = f64>) -> f64 {
    let mut mags: Vec<f64> = values.filter(|v| v.is_finite()).map(f64::abs).filter(|&v| v > 0.0).collect();
    if mags.is_empty() {
        return 1.0;
    }
    let k = ((mags.len() as f64 * 0.99) as usize).min(mags.len() - 1);
    let (_, kth, _) = mags.select_nth_unstable_by(k, |a, b| a.partial_cmp(b).unwrap());
    *kth
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_is_white_and_signs_are_blue_and_red() {
        assert_eq!(diverging(0.0, 1.0), [242, 242, 242]);
        let neg = diverging(-5.0, 1.0);
        let pos = diverging(5.0, 1.0);
        assert!(neg[2] > neg[0] && pos[0] > pos[2]);
        assert_eq!(diverging(f64::NAN, 1.0), [242, 242, 242]);
    }

    #[test]
    fn scale_ignores_outliers() {
        let mut v: Vec<f64> = (0..1000).map(|i| (i % 10) as f64 * 0.1).collect();
        v.push(1e9);
        assert!(robust_scale(v.into_iter()) < 1.0);
    }
}
