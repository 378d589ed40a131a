//! Image losses and their adjoints (∂Loss/∂I per pixel), the input of
//! [`crate::gradient`].

use isopath_render::Image;

/// Mean squared error over pixels and channels, L = (1/3N) Σ_pixels Σ_c (I − T)², and its
/// adjoint 2(I − T)/(3N) per pixel and channel. Panics if the images differ in size.
pub fn l2(current: &Image, target: &Image) -> (f64, Vec<[f32; 3]>) {
    assert!(
        current.width == target.width && current.height == target.height,
        "l2: image sizes differ ({}×{} against a {}×{} target)",
        current.width,
        current.height,
        target.width,
        target.height
    );
    let n = (3 * current.data.len()).max(1) as f64;
    let mut loss = 0.0;
    let adjoint = current
        .data
        .iter()
        .zip(&target.data)
        .map(|(c, t)| {
            std::array::from_fn(|k| {
                let d = c[k] as f64 - t[k] as f64;
                loss += d * d;
                (2.0 * d / n) as f32
            })
        })
        .collect();
    (loss / n, adjoint)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l2_value_and_adjoint_match_finite_differences() {
        let mk = |v: &[[f32; 3]]| Image { width: 2, height: 1, data: v.to_vec() };
        let t = mk(&[[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]]);
        let c = mk(&[[0.4, 0.2, 0.0], [0.5, 1.0, 0.25]]);
        let (loss, adj) = l2(&c, &t);
        let expect = (0.09 + 0.0 + 0.09 + 0.0 + 0.25 + 0.0625) / 6.0;
        assert!((loss - expect).abs() < 1e-6, "{loss} vs {expect}");
        let h = 1e-3f32;
        for (p, k) in [(0, 0), (1, 1), (1, 2)] {
            let mut up = c.clone();
            up.data[p][k] += h;
            let mut down = c.clone();
            down.data[p][k] -= h;
            let fd = (l2(&up, &t).0 - l2(&down, &t).0) / (2.0 * h as f64);
            assert!((fd - adj[p][k] as f64).abs() < 1e-4, "pixel {p} channel {k}: {} vs fd {fd}", adj[p][k]);
        }
    }
}
