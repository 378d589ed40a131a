//! The neural SDF: its x-derivatives and its parameter stencil against finite
//! differences, the soundness of its range bounds (property test: random boxes, random
//! points inside), and its ray queries against a dense scan.

use std::sync::Arc;

use isopath_sdf::rng::SplitMix64;
use isopath_sdf::*;
use proptest::prelude::*;

/// A small network on top of a sphere, with every weight (the output layer included)
/// random, so that the residual is far from zero and curved.
fn network(seed: u64, hidden: Vec<usize>) -> NeuralSdf {
    let domain = Aabb::cube(DVec3::ZERO, 0.5);
    let base: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.02, -0.01, 0.03), 0.3));
    let config = NeuralConfig { levels: vec![3, 7], features: 2, hidden, beta: 6.0, feature_init: 0.5, seed, bricks: 0 };
    let n = NeuralSdf::new(domain, base, config).unwrap();
    let mut p = n.params().to_vec();
    let mut r = SplitMix64::new(seed + 100);
    let feats = n.feature_params().end;
    for w in &mut p[feats..] {
        *w += r.range(-0.3, 0.3) as f32;
    }
    n.with_params(p).unwrap()
}

fn point(r: &mut SplitMix64, half: f64) -> DVec3 {
    DVec3::new(r.range(-half, half), r.range(-half, half), r.range(-half, half))
}

#[test]
fn gradient_and_hessian_match_finite_differences() {
    let n = network(3, vec![16, 12]);
    let mut r = SplitMix64::new(5);
    let h = 1e-5;
    for _ in 0..40 {
        let x = point(&mut r, 0.45);
        let (v, g, hess) = n.value_grad_hess(x);
        assert!((v - n.value(x)).abs() < 1e-12);
        for k in 0..3 {
            let e = DVec3::AXES[k] * h;
            let fd = (n.value(x + e) - n.value(x - e)) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-6 * (1.0 + g.length()), "∂φ/∂x{k}: {} vs FD {fd}", g[k]);
            let (gp, gm) = (n.value_grad(x + e).1, n.value_grad(x - e).1);
            let col = (gp - gm) / (2.0 * h);
            let err = (col - hess.col(k)).length();
            assert!(err < 1e-5 * (1.0 + hess.col(k).length()), "Hessian column {k}: {:?} vs FD {col:?}", hess.col(k));
        }
    }
}

#[test]
fn parameter_stencil_matches_finite_differences() {
    let n = network(7, vec![10, 9]);
    let mut r = SplitMix64::new(9);
    let mut st = Stencil::new();
    let feats = n.feature_params();
    let count = n.param_count();
    for trial in 0..12 {
        let x = point(&mut r, 0.4);
        n.param_stencil(x, &mut st);
        assert!(st.len() <= n.max_stencil_len());
        let mut dense = vec![(0.0, DVec3::ZERO); count];
        for e in st.as_slice() {
            dense[e.index].0 += e.weight;
            dense[e.index].1 += e.grad;
        }
        // Features the point reads, then weights of every layer (first, middle, output).
        let mut picks: Vec<usize> =
            st.as_slice().iter().filter(|e| feats.contains(&e.index) && e.weight.abs() > 1e-3).map(|e| e.index).take(3).collect();
        picks.extend([feats.end + trial, feats.end + 60 + trial, count - 5 + trial % 5, count - 1]);
        for &j in &picks {
            let step = 1e-3f32;
            let mut p = n.params().to_vec();
            let w0 = p[j];
            p[j] = w0 + step;
            let plus = n.with_params(p.clone()).unwrap();
            p[j] = w0 - step;
            let minus = n.with_params(p).unwrap();
            let dw = ((w0 + step) - (w0 - step)) as f64;
            let (vp, gp) = plus.value_grad(x);
            let (vm, gm) = minus.value_grad(x);
            let (fd_v, fd_g) = ((vp - vm) / dw, (gp - gm) / dw);
            let (a_v, a_g) = dense[j];
            assert!((a_v - fd_v).abs() < 1e-4 * (1.0 + fd_v.abs()), "∂φ/∂w{j}: {a_v} vs FD {fd_v}");
            assert!((a_g - fd_g).length() < 1e-3 * (1.0 + fd_g.length()), "∂∇φ/∂w{j}: {a_g:?} vs FD {fd_g:?}");
        }
    }
}

#[test]
fn initial_network_is_its_base_and_bad_weights_are_refused() {
    let domain = Aabb::cube(DVec3::ZERO, 0.5);
    let sphere = Sphere::new(DVec3::ZERO, 0.3);
    let n = NeuralSdf::new(domain, Arc::new(sphere), NeuralConfig::default()).unwrap();
    assert_eq!(n.param_count(), NeuralConfig::default().param_count());
    for x in [DVec3::ZERO, DVec3::new(0.3, 0.1, -0.2), DVec3::splat(0.45)] {
        assert!((n.value(x) - sphere.value(x)).abs() < 1e-12);
    }
    let mut p = n.params().to_vec();
    p[3] = f32::NAN;
    assert!(n.with_params(p).unwrap_err().contains("weight 3"));
    assert!(n.with_params(vec![0.0; 3]).is_err());
    let bad = NeuralConfig { hidden: vec![65], ..Default::default() };
    assert!(NeuralSdf::new(domain, Arc::new(sphere), bad).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// φ, ψ_c and |∇φ| at points of a random box lie inside the box's bounds.
    #[test]
    fn range_bounds_are_sound(seed in 0u64..1000, cx in -0.6f64..0.6, cy in -0.6f64..0.6, cz in -0.6f64..0.6, half in 0.005f64..0.4) {
        let n = network(seed % 4, vec![12, 8]);
        let centre = DVec3::new(cx, cy, cz);
        let b = Aabb::cube(centre, half);
        let eye = DVec3::new(1.5, 0.7, -1.2);
        let (v, psi, lip) = (n.value_bounds(&b), n.orientation_bounds(&b, eye), n.lipschitz_bound(&b));
        let mut r = SplitMix64::new(seed);
        for _ in 0..64 {
            let x = b.min + DVec3::new(r.next_f64(), r.next_f64(), r.next_f64()) * b.size();
            let (f, g) = n.value_grad(x);
            prop_assert!(v.contains(f), "φ = {f} outside {v:?}");
            let p = g.dot(eye - x);
            prop_assert!(psi.lo - 1e-12 <= p && p <= psi.hi + 1e-12, "ψ = {p} outside {psi:?}");
            prop_assert!(g.length() <= lip * (1.0 + 1e-9), "|∇φ| = {} above {lip}", g.length());
        }
    }
}

#[test]
fn bounds_are_tight_enough_to_skip_space() {
    // A network as an optimization leaves it (features of ±0.1, a small residual): away
    // from the surface most small boxes must exclude zero, or tracing and the silhouette
    // search would gain nothing from the bounds. Prints how loose the Lipschitz bound is.
    let domain = Aabb::cube(DVec3::ZERO, 0.5);
    let n = NeuralSdf::new(domain, Arc::new(Sphere::new(DVec3::ZERO, 0.3)), NeuralConfig::default()).unwrap();
    let mut p = n.params().to_vec();
    let mut r = SplitMix64::new(4);
    for w in &mut p[n.feature_params().end..] {
        *w += r.range(-0.05, 0.05) as f32;
    }
    let n = n.with_params(p).unwrap();
    let (mut excluded, mut far, mut ratio) = (0, 0, 0.0);
    let mut r = SplitMix64::new(1);
    for _ in 0..400 {
        let c = point(&mut r, 0.45);
        let b = Aabb::cube(c, 0.02);
        let (v, g) = n.value_grad(c);
        ratio += n.lipschitz_bound(&b) / g.length() / 400.0;
        if v.abs() > 0.1 {
            far += 1;
            if !n.value_bounds(&b).contains_zero() {
                excluded += 1;
            }
        }
    }
    println!(
        "{excluded} of {far} boxes of side 0.04 farther than 0.1 excluded; Lipschitz bound / |∇φ| at the centre: {ratio:.1} on average"
    );
    assert!(far > 100);
    assert!(excluded as f64 > 0.8 * far as f64, "{excluded} of {far} far boxes excluded");
}

#[test]
fn ray_queries_find_every_crossing_of_a_dense_scan() {
    // The automatic bricks (4 per axis here), and 16 per axis bounded coarse to fine
    // (fine bricks inside a coarse brick that excludes zero inherit its bounds).
    for bricks in [0, 16] {
        let base = network(5, vec![12, 8]);
        let config = NeuralConfig { bricks, ..base.config().clone() };
        let n = NeuralSdf::new(base.domain(), base.base().clone(), config).unwrap().with_params(base.params().to_vec()).unwrap();
        crossings_match_a_dense_scan(&n);
    }
}

fn crossings_match_a_dense_scan(n: &NeuralSdf) {
    let mut r = SplitMix64::new(3);
    let mut crossings = Vec::new();
    let mut found = 0;
    for _ in 0..60 {
        let o = point(&mut r, 1.0) * 2.0;
        let target = point(&mut r, 0.2);
        let ray = Ray::new(o, (target - o) * 0.7);
        n.line_crossings(&ray, &mut crossings);
        // A dense scan of the domain part of the line.
        let Some((t0, t1)) = n.bounding_box().clip_ray(ray.origin, ray.dir, f64::NEG_INFINITY, f64::INFINITY) else { continue };
        let steps = 4000;
        let mut scan = Vec::new();
        let mut prev = n.value(ray.at(t0));
        for i in 1..=steps {
            let t = t0 + (t1 - t0) * i as f64 / steps as f64;
            let v = n.value(ray.at(t));
            if (v < 0.0) != (prev < 0.0) {
                scan.push(t);
            }
            prev = v;
        }
        assert_eq!(crossings.len(), scan.len(), "crossings {crossings:?} vs scan {scan:?}");
        let dt = (t1 - t0) / steps as f64;
        for (c, s) in crossings.iter().zip(&scan) {
            assert!((c.t - s).abs() <= dt, "crossing at {} vs scan {s}", c.t);
            assert!(n.value(ray.at(c.t)).abs() < 1e-6);
        }
        if let Some(h) = n.first_hit(&ray, 0.0, f64::INFINITY) {
            found += 1;
            assert!((h.t - crossings.iter().find(|c| c.t > 0.0).unwrap().t).abs() < 1e-9);
        }
    }
    assert!(found > 20, "only {found} rays hit");
}
