//! The interpolating cubic mode (docs/math.md (M5a)) against the samples it is built
//! from: the spline reproduces them at the nodes, its inside agrees with the trilinear
//! grid of the same samples (Mitsuba's surface) wherever that one is more than a voxel
//! from its surface, and it keeps a thin plate that the smoothing of the plain cubic
//! mode (samples read as coefficients) thins out.

use isopath_sdf::rng::SplitMix64;
use isopath_sdf::*;

const N: usize = 32;

/// A ball on a plate 1.2 voxels thick (exact distance of the union, unit cube).
fn ball_on_plate(x: DVec3) -> f64 {
    let h = 1.0 / (N - 1) as f64;
    let ball = (x - DVec3::new(0.5, 0.58, 0.5)).length() - 0.2;
    let q = (x - DVec3::new(0.5, 0.3, 0.5)).abs() - DVec3::new(0.3, 0.6 * h, 0.3);
    let plate = q.max(DVec3::ZERO).length() + q.max_element().min(0.0);
    ball.min(plate)
}

/// The three readings of the same samples at the nodes i/(N − 1) of the unit cube (the
/// scene loader's placement): trilinear, cubic with the samples as coefficients, and
/// interpolating cubic.
fn grids() -> (GridSdf, GridSdf, GridSdf) {
    let linear = GridSdf::from_fn([N; 3], Interp::Linear, DAffine3::IDENTITY, ball_on_plate);
    let n = N as f64;
    let m = DAffine3::from_scale(DVec3::splat(n / (n - 1.0))) * DAffine3::from_translation(DVec3::splat(-0.5 / n));
    let cubic = GridSdf::new([N; 3], linear.data().to_vec(), Interp::Cubic, m);
    let interpolating = cubic.to_interpolating();
    (linear, cubic, interpolating)
}

#[test]
fn nodes_reproduce_the_samples() {
    let (linear, cubic, g) = grids();
    assert!(g.is_interpolating() && g.param_prefilter().is_some() && cubic.param_prefilter().is_none());
    assert_eq!(g.params(), linear.data());
    let mut worst: f64 = 0.0;
    for k in 0..N {
        for j in 0..N {
            for i in 0..N {
                let p = linear.node_position(i, j, k);
                assert!((p - g.node_position(i, j, k)).length() < 1e-12);
                worst = worst.max((g.value(p) - linear.data()[linear.flat_index(i, j, k)] as f64).abs());
            }
        }
    }
    // The prefilter runs in f64 (to 1e-12, its unit test); the coefficients are stored as
    // f32, so the nodes are reproduced to f32 rounding of values of size ≤ 0.6.
    assert!(worst < 5e-7, "largest node error {worst}");
}

#[test]
fn inside_agrees_with_the_trilinear_grid_beyond_a_voxel_and_keeps_thin_parts() {
    let (linear, cubic, g) = grids();
    let h = 1.0 / (N - 1) as f64;
    let mut r = SplitMix64::new(3);
    let (mut far, mut far_mismatch) = (0, 0);
    let mut wrong = [0usize; 3];
    let mut plate = 0;
    for _ in 0..200_000 {
        let x = DVec3::new(r.range(0.02, 0.98), r.range(0.02, 0.98), r.range(0.02, 0.98));
        let (l, c, i) = (linear.value(x), cubic.value(x), g.value(x));
        if l.abs() > h {
            far += 1;
            far_mismatch += ((l < 0.0) != (i < 0.0)) as usize;
        }
        // Inside the thin plate (exact distance), away from its rim and the ball.
        if ball_on_plate(x) < 0.0 && (x.y - 0.3).abs() < 0.6 * h && (x.x - 0.5).abs() < 0.25 && (x.z - 0.5).abs() < 0.25 {
            plate += 1;
            for (w, v) in wrong.iter_mut().zip([l, c, i]) {
                *w += (v >= 0.0) as usize;
            }
        }
    }
    assert!(far > 100_000 && plate > 100);
    assert_eq!(far_mismatch, 0, "the interpolating grid's inside differs from the trilinear one more than a voxel from its surface");
    let frac = wrong.map(|w| w as f64 / plate as f64);
    println!("plate points lost: linear {:.3}, cubic (coefficients) {:.3}, interpolating {:.3}", frac[0], frac[1], frac[2]);
    assert!(frac[2] <= frac[0] + 0.02, "interpolating {} vs linear {}", frac[2], frac[0]);
    assert!(frac[2] + 0.1 < frac[1], "interpolating {} vs cubic {}", frac[2], frac[1]);
}
