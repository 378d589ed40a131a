//! Single-core throughput of a neural SDF's hot paths (not a timed test).
//!
//! Run: `cargo run --release -p isopath-sdf --example neural_bench [-- --hidden 32,32 --levels 4,8,16,32 --bricks 0]`
//!
//! Prints evaluations per second of φ, φ+∇φ, φ+∇φ+H and of the parameter stencil at random
//! points of the domain, the cost of the range bounds over a box, and first-hit ray queries
//! per second for random rays through the domain with the evaluations each takes, for the
//! default architecture with a small random residual on a sphere.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use isopath_sdf::rng::SplitMix64;
use isopath_sdf::*;

#[derive(Parser)]
struct Args {
    /// Hidden layer widths.
    #[arg(long, default_value = "32,32", value_delimiter = ',')]
    hidden: Vec<usize>,
    /// Cells per axis of each feature level.
    #[arg(long, default_value = "4,8,16,32", value_delimiter = ',')]
    levels: Vec<usize>,
    /// Bricks per axis of the ray-query bounds (0: automatic).
    #[arg(long, default_value = "0")]
    bricks: usize,
}

fn per_second(n: usize, f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    n as f64 / t.elapsed().as_secs_f64()
}

fn main() {
    let a = Args::parse();
    let domain = Aabb::cube(DVec3::ZERO, 0.5);
    let config = NeuralConfig { levels: a.levels, hidden: a.hidden, bricks: a.bricks, ..NeuralConfig::default() };
    let n = NeuralSdf::new(domain, Arc::new(Sphere::new(DVec3::ZERO, 0.3)), config.clone()).unwrap();
    let mut p = n.params().to_vec();
    let mut r = SplitMix64::new(4);
    for w in &mut p[n.feature_params().end..] {
        *w += r.range(-0.05, 0.05) as f32;
    }
    let t = Instant::now();
    let n = n.with_params(p).unwrap();
    println!(
        "{config:?}: {} weights, stencil {} entries; rebuilt (bounds, bricks) in {:.1} ms",
        n.param_count(),
        n.max_stencil_len(),
        t.elapsed().as_secs_f64() * 1e3
    );
    let pts: Vec<DVec3> = (0..20000).map(|_| DVec3::new(r.range(-0.5, 0.5), r.range(-0.5, 0.5), r.range(-0.5, 0.5))).collect();
    let v = per_second(pts.len(), || {
        pts.iter().for_each(|&x| {
            black_box(n.value(x));
        })
    });
    let g = per_second(pts.len(), || {
        pts.iter().for_each(|&x| {
            black_box(n.value_grad(x));
        })
    });
    let h = per_second(pts.len(), || {
        pts.iter().for_each(|&x| {
            black_box(n.value_grad_hess(x));
        })
    });
    let mut st = Stencil::new();
    let s = per_second(pts.len() / 10, || pts[..pts.len() / 10].iter().for_each(|&x| n.param_stencil(x, &mut st)));
    println!("per second, one core: φ {v:.3e}, φ+∇φ {g:.3e}, φ+∇φ+H {h:.3e}, stencil {s:.3e}");
    let boxes: Vec<Aabb> = pts[..2000].iter().map(|&c| Aabb::cube(c, 0.03)).collect();
    let b = per_second(boxes.len(), || {
        boxes.iter().for_each(|b| {
            black_box(n.value_bounds(b));
        })
    });
    println!("value bounds over a box of side 0.06: {b:.3e} per second");
    let rays: Vec<Ray> = (0..4000)
        .map(|_| {
            let o = DVec3::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), 2.0);
            let t = DVec3::new(r.range(-0.3, 0.3), r.range(-0.3, 0.3), r.range(-0.3, 0.3));
            Ray::new(o, (t - o).normalize())
        })
        .collect();
    let mut hits = 0;
    let q = per_second(rays.len(), || rays.iter().for_each(|ray| hits += n.first_hit(ray, 0.0, f64::INFINITY).is_some() as usize));
    println!("first hit: {q:.3e} rays per second ({hits} of {} hit)", rays.len());
    #[cfg(feature = "count-evals")]
    {
        use std::sync::atomic::Ordering::Relaxed;
        let before = isopath_sdf::grid_trace::EVALS.load(Relaxed);
        let (mut hit_evals, mut miss_evals, mut nh) = (0u64, 0u64, 0u64);
        for ray in &rays {
            let e0 = isopath_sdf::grid_trace::EVALS.load(Relaxed);
            let h = n.first_hit(ray, 0.0, f64::INFINITY).is_some();
            let e = isopath_sdf::grid_trace::EVALS.load(Relaxed) - e0;
            if h {
                hit_evals += e;
                nh += 1;
            } else {
                miss_evals += e;
            }
        }
        let _ = before;
        println!(
            "evaluations per ray: {:.1} for hits, {:.1} for misses",
            hit_evals as f64 / nh.max(1) as f64,
            miss_evals as f64 / (rays.len() as u64 - nh).max(1) as f64
        );
    }
}
