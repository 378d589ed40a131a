//! Behaviour of the tape itself: domain edges, the zero-adjoint rule, rejection of
//! non-finite gradients, constants recording nothing, reuse without growth, multiple
//! outputs, the K-output directional walk, and deterministic sharded gradients.

use isopath_autodiff::{GradBuffer, Real, Tape, Var, Vector3};

fn grad_of(f: impl for<'t> Fn(Var<'t>) -> Var<'t>, x: f64) -> (f64, f64) {
    let tape = Tape::new();
    let v = tape.input(x);
    let y = f(v);
    let mut none: Vec<f64> = Vec::new();
    tape.backward(&[(y, 1.0)], &mut none).unwrap();
    (y.val(), tape.adjoint(v))
}

#[test]
fn domain_edges_are_finite_and_documented() {
    assert_eq!(grad_of(|x| x.sqrt(), 0.0), (0.0, 0.0));
    assert_eq!(grad_of(|x| x.sqrt(), -1.0), (0.0, 0.0));
    let (v, d) = grad_of(|x| x.acos(), 1.0);
    assert_eq!((v, d), (0.0, 0.0));
    let (v, d) = grad_of(|x| x.acos(), -1.0);
    assert_eq!((v, d), (std::f64::consts::PI, 0.0));
    let (v, d) = grad_of(|x| x.asin(), 1.0 + 1e-12);
    assert_eq!((v, d), (std::f64::consts::FRAC_PI_2, 0.0));
    let (v, d) = grad_of(|x| x.ln(), 0.0);
    assert!(v.is_finite() && d == 0.0);
    let (v, d) = grad_of(|x| x.atan2(Var::constant(0.0)), 0.0);
    assert_eq!((v, d), (0.0, 0.0));
    // acos just inside the edge: large but finite.
    let (_, d) = grad_of(|x| x.acos(), 1.0 - f64::EPSILON);
    assert!(d.is_finite() && d < -1e7);
}

#[test]
fn normalize_of_tiny_and_zero_vectors() {
    for (scale, expect_zero) in [(0.0, true), (1e-160, true), (1e-100, false), (1e-8, false)] {
        let tape = Tape::new();
        let x = tape.input(3.0 * scale);
        let y = tape.input(4.0 * scale);
        let n = Vector3::new(x, y, Var::constant(0.0)).normalize();
        assert!(n.value().iter().all(|c| c.is_finite()));
        let mut none: Vec<f64> = Vec::new();
        tape.backward(&[(n.x, 1.0)], &mut none).unwrap();
        if expect_zero {
            assert_eq!(n.value(), [0.0; 3]);
            assert_eq!(tape.adjoint(x), 0.0);
        } else {
            assert!((n.x.val() - 0.6).abs() < 1e-12);
            // ∂n_x/∂x = (1 − n_x²)/|v| = 0.64 / (5 scale)
            let expect = 0.64 / (5.0 * scale);
            assert!((tape.adjoint(x) - expect).abs() < 1e-9 * expect, "{} vs {expect}", tape.adjoint(x));
        }
    }
}

#[test]
fn division_by_tiny_numbers() {
    // 1e-150: quotient and both partials finite.
    let tape = Tape::new();
    let a = tape.param(2.0, &[(0, 1.0)]);
    let b = tape.param(1e-150, &[(1, 1.0)]);
    let q = a / b;
    let mut g = vec![0.0; 2];
    tape.backward(&[(q, 1.0)], &mut g).unwrap();
    assert!(q.val().is_finite() && g.iter().all(|x| x.is_finite()));
    assert!((g[1] + 2.0 / 1e-300).abs() < 1e-12 * 2e300);
    // 1e-200: the partial −a/b² overflows; the backward pass refuses, scatters nothing.
    let tape = Tape::new();
    let a = tape.param(2.0, &[(0, 1.0)]);
    let b = tape.param(1e-200, &[(1, 1.0)]);
    let q = a / b;
    let mut g = vec![0.0; 2];
    assert!(tape.backward(&[(q, 1.0)], &mut g).is_err());
    assert_eq!(g, vec![0.0, 0.0]);
}

#[test]
fn zero_adjoint_never_propagates_infinity() {
    // A masked branch: y = select(false, 1/x, x) with x = 0 has an infinite partial in the
    // unused branch; the gradient must be that of the taken branch only.
    let tape = Tape::new();
    let x = tape.param(0.0, &[(0, 1.0)]);
    let masked = Var::constant(1.0) / x; // inf value, inf partial
    let y = Var::select(false, masked, x * 3.0) + masked * 0.0;
    let mut g = vec![0.0; 1];
    tape.backward(&[(y, 1.0)], &mut g).unwrap_or_else(|e| panic!("{e}"));
    // masked * 0.0 has partial 0 w.r.t. masked, so the infinite branch gets adjoint 0.
    assert_eq!(g[0], 3.0);
}

#[test]
fn non_finite_parameter_weights_are_refused_only_when_they_matter() {
    let tape = Tape::new();
    let bad = tape.param(1.0, &[(0, f64::INFINITY)]);
    let good = tape.param(2.0, &[(1, 1.0)]);
    let _unused = bad * 2.0;
    let mut g = vec![0.0; 2];
    tape.backward(&[(good * good, 1.0)], &mut g).unwrap();
    assert_eq!(g, vec![0.0, 4.0]);
    let mut g = vec![0.0; 2];
    assert!(tape.backward(&[(bad + good, 1.0)], &mut g).is_err());
    assert_eq!(g, vec![0.0, 0.0]);
}

#[test]
fn constants_record_nothing() {
    let tape = Tape::new();
    let a = Var::constant(2.0);
    let b = Var::constant(3.0);
    let c = (a * b).sqrt().exp() / (a + b) - Vector3::new(a, b, a).normalize().y;
    assert!(!c.is_recorded());
    assert!(tape.is_empty());
    let x = tape.input(1.0);
    let _ = x * a + b;
    assert_eq!(tape.len(), 3, "input, x*a, +b");
}

#[test]
fn cleared_tape_is_reused_without_growing() {
    let mut tape = Tape::with_capacity(16, 16);
    let mut first = None;
    for round in 0..3 {
        let x = tape.input(round as f64);
        let mut y = x;
        for _ in 0..10 {
            y = y * x + Var::constant(1.0);
        }
        let mut g: Vec<f64> = Vec::new();
        tape.backward(&[(y, 1.0)], &mut g).unwrap();
        let n = tape.len();
        first.get_or_insert(n);
        assert_eq!(Some(n), first);
        tape.clear();
        assert!(tape.is_empty());
    }
}

#[test]
fn several_outputs_with_their_own_adjoints() {
    let tape = Tape::new();
    let t = tape.param(0.5, &[(0, 2.0), (3, -1.0)]);
    let (u, v) = (t * t, t.sin());
    let mut g = vec![0.0; 4];
    tape.backward(&[(u, 2.0), (v, -3.0)], &mut g).unwrap();
    let d = 2.0 * (2.0 * 0.5) - 3.0 * 0.5f64.cos();
    assert!((g[0] - 2.0 * d).abs() < 1e-14 && (g[3] + d).abs() < 1e-14);
    assert_eq!((g[1], g[2]), (0.0, 0.0));
}

#[test]
fn directional_k_matches_separate_backward_passes() {
    let tape = Tape::new();
    let p = tape.param(0.3, &[(0, 1.0), (1, 0.5)]);
    let q = tape.param(-0.7, &[(1, 2.0), (2, 1.0)]);
    let rgb = [p * q, (p + q).exp(), p.atan2(q)];
    let dir = |j: u32| [0.2, -1.0, 0.7][j as usize];
    let all = tape.directional_k(rgb, dir).unwrap();
    for (k, out) in rgb.iter().enumerate() {
        let one = tape.directional(&[(*out, 1.0)], dir).unwrap();
        assert!((all[k] - one).abs() < 1e-14, "{k}: {} vs {one}", all[k]);
    }
}

#[test]
fn sharded_gradient_is_independent_of_thread_count() {
    const LEN: usize = 1 << 16;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut buf: GradBuffer<f32> = GradBuffer::new(LEN, 4);
            buf.run_blocks(97, |block, shard| {
                let mut tape = Tape::new();
                for s in 0..50u64 {
                    let h = (block as u64 * 7919 + s * 104729) % LEN as u64;
                    let pairs: Vec<(u32, f64)> = (0..64).map(|k| (((h + k * 17) % LEN as u64) as u32, 1.0 / (1.0 + k as f64))).collect();
                    let x = tape.param(0.1 * s as f64, &pairs);
                    let y = (x * x + Var::constant(0.3)).sqrt();
                    tape.backward(&[(y, 1.0 / 3.0)], shard).unwrap();
                    tape.clear();
                }
            });
            buf.reduce()
        })
    };
    let one = run(1);
    let three = run(3);
    assert!(one.iter().any(|&g| g != 0.0));
    assert!(one.iter().zip(&three).all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn plain_f32_follows_the_same_domain_rules() {
    assert_eq!(Real::sqrt(-1.0f32), 0.0);
    assert_eq!(Real::acos(1.5f32), 0.0);
    assert!(Real::ln(0.0f32).is_finite());
    assert_eq!(Real::atan2(0.0f32, 0.0), 0.0);
    assert_eq!(Vector3::<f32>::new(0.0, 0.0, 0.0).normalize().value(), [0.0; 3]);
}

#[test]
fn general_node_with_many_partials_and_parameters() {
    // φ(x) at a recorded point: partials to x, y, z (3 > 2: recorded as a chain) plus
    // parameter pairs, as a grid lookup does.
    let tape = Tape::new();
    let (x, y, z) = (tape.input(0.1), tape.input(0.2), tape.input(0.3));
    let c = Var::constant(9.0);
    let phi = tape.node(1.5, &[(x, 2.0), (y, -3.0), (c, 100.0), (z, 0.5)], &[(4, 0.25), (9, 0.75)]);
    let out = phi * phi;
    let mut g = vec![0.0; 10];
    tape.backward(&[(out, 1.0)], &mut g).unwrap();
    let d = 2.0 * 1.5;
    assert_eq!([tape.adjoint(x), tape.adjoint(y), tape.adjoint(z)], [d * 2.0, d * -3.0, d * 0.5]);
    assert_eq!((g[4], g[9]), (d * 0.25, d * 0.75));
    assert_eq!(g.iter().filter(|&&v| v != 0.0).count(), 2);
    // A node on nothing but constants is a constant.
    assert!(!tape.node(1.0, &[(c, 1.0)], &[]).is_recorded());
}

#[test]
fn shared_parameter_rows_equal_separate_rows() {
    // Four nodes sharing 5 indices (one row) against the same partials as four rows.
    let idx = [3u32, 7, 8, 8, 11]; // a repeated index (a clamped tap) must accumulate
    let w = |q: usize, i: usize| ((q * 4 + i) as f64 * 0.37).sin();
    let grads = |shared: bool| {
        let tape = Tape::new();
        let vals = [0.4, -0.2, 0.1, 0.9];
        let nodes: [Var; 4] = std::array::from_fn(|i| tape.input(vals[i]));
        if shared {
            tape.add_param_partials(nodes, (0..5).map(|q| (idx[q], std::array::from_fn(|i| w(q, i)))));
        } else {
            for (i, n) in nodes.iter().enumerate() {
                tape.add_param_partials([*n], (0..5).map(|q| (idx[q], [w(q, i)])));
            }
        }
        let v = nodes;
        let out = (v[0] * v[1] + v[2].exp()) * v[3] + v[0].sqrt();
        let mut g = vec![0.0; 12];
        tape.backward(&[(out, 1.0)], &mut g).unwrap();
        let dir = |j: u32| j as f64 * 0.1 - 0.5;
        let d = tape.directional_k([out], dir).unwrap()[0];
        (g, d)
    };
    let (gs, ds) = grads(true);
    let (gr, dr) = grads(false);
    for (a, b) in gs.iter().zip(&gr) {
        assert!((a - b).abs() < 1e-14, "{a} vs {b}");
    }
    assert!((ds - dr).abs() < 1e-13);
    let via_grad: f64 = gs.iter().enumerate().map(|(j, g)| g * (j as f64 * 0.1 - 0.5)).sum();
    assert!((ds - via_grad).abs() < 1e-13, "directional {ds} vs gradient·direction {via_grad}");
}

#[test]
fn a_nonfinite_column_only_matters_if_its_node_is_used() {
    let tape = Tape::new();
    let (a, b) = (tape.input(1.0), tape.input(2.0));
    tape.add_param_partials([a, b], [(0u32, [1.0, f64::NAN]), (1, [2.0, 0.5])]);
    let mut g = vec![0.0; 2];
    tape.backward(&[(a * 3.0, 1.0)], &mut g).unwrap();
    assert_eq!(g, vec![3.0, 6.0]);
    let mut g = vec![0.0; 2];
    assert!(tape.backward(&[(a + b, 1.0)], &mut g).is_err());
    assert!(tape.directional_k([a + b], |_| 1.0).is_err());
    assert_eq!(g, vec![0.0, 0.0]);
}

/// The reduction and the clear visit only the spans a shard wrote to: sparse writes
/// (span edges, the last index, several shards on one entry) reduce to the dense sums,
/// and after a clear the buffer is zero and accumulates afresh.
#[test]
fn sparse_gradient_reduces_and_clears_like_a_dense_one() {
    use isopath_autodiff::GradSink;
    const LEN: usize = 5 * 1024 + 37;
    let writes: Vec<(usize, u32, f64)> = vec![
        (0, 0, 1.0),
        (1, 1023, 2.0),
        (1, 1000, 0.5),
        (2, 1024, -3.0),
        (0, LEN as u32 - 1, 0.5),
        (3, 1024, 4.0),
        (1, 4097, 0.25),
        (2, 4097, 1.5),
    ];
    let mut buf: GradBuffer<f32> = GradBuffer::new(LEN, 4);
    let mut dense = vec![0.0f64; LEN];
    for round in 0..2 {
        for &(s, i, v) in &writes {
            buf.shard(s).add(i, v * (round + 1) as f64);
            dense[i as usize] += v * (round + 1) as f64;
        }
        let got = buf.reduce();
        assert!(got.iter().zip(&dense).all(|(a, b)| a == b), "round {round}");
        buf.clear();
        assert!(buf.reduce().iter().all(|&g| g == 0.0), "cleared in round {round}");
        dense.fill(0.0);
    }
}

#[test]
fn the_tangent_sweep_matches_the_reverse_one() {
    let tape = Tape::new();
    let p = tape.param(0.3, &[(0, 1.0), (1, 0.5)]);
    let q = tape.param(-0.7, &[(1, 2.0), (2, 1.0)]);
    let c = Var::constant(1.5);
    let rgb = [p * q * c, (p + q).exp() / (q * q + 1.0), p.atan2(q) + p.sqrt()];
    let dir = |j: u32| [0.2, -1.0, 0.7][j as usize];
    let reverse = tape.directional_k(rgb, dir).unwrap();
    let forward = tape.tangent_k(rgb, dir).unwrap();
    for k in 0..3 {
        assert!((reverse[k] - forward[k]).abs() < 1e-14 * (1.0 + reverse[k].abs()), "{k}: {} vs {}", reverse[k], forward[k]);
    }
    // A constant output has no derivative.
    assert_eq!(tape.tangent_k([c], dir).unwrap(), [0.0]);
    // A non-finite column matters only where the direction moves its parameter and its
    // node reaches the output; a zero tangent through an infinite weight contributes nothing.
    let tape = Tape::new();
    let (a, b) = (tape.input(1.0), tape.input(0.0));
    tape.add_param_partials([a, b], [(0u32, [1.0, f64::NAN]), (1, [2.0, 0.5])]);
    assert!(tape.tangent_k([a + b], |_| 1.0).is_err());
    assert_eq!(tape.tangent_k([a * 3.0], |_| 1.0).unwrap(), [9.0]);
    assert_eq!(tape.tangent_k([a + b], |j| if j == 1 { 1.0 } else { 0.0 }).unwrap(), [2.5]);
    let z = tape.input(0.0);
    assert_eq!(tape.tangent_k([z.sqrt() + a], |_| 1.0).unwrap(), [3.0]);
}
