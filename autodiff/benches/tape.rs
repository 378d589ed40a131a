//! Tape benchmark: record and back-propagate a path-sized tape (~500 nodes, 4 parameter
//! leaves of 64 weights, like four tricubic lookups) many times, single-threaded and on
//! all cores; then reduce the sharded gradient of a 256³ grid (16.7 M parameters).
//!
//! Run: `cargo bench -p isopath-autodiff --bench tape` (prints a table; asserts nothing).

use std::hint::black_box;
use std::time::Instant;

use isopath_autodiff::{GradBuffer, GradSink, Real, Tape, Var, Vector3};

const GRID: u32 = 256;
const PARAMS: usize = (GRID * GRID * GRID) as usize;

/// A sink that only reads its input: isolates the cost of the tape walk from the scatter.
struct NullSink(f64);
impl GradSink for NullSink {
    #[inline]
    fn add(&mut self, _index: u32, value: f64) {
        self.0 += value;
    }
}

/// 64 indices of a 4×4×4 stencil at a pseudo-random grid location, with B-spline-like weights.
fn stencil(seed: u64, out: &mut [(u32, f64); 64]) {
    let h = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 16;
    let (i, j, k) = ((h % 250) as u32, ((h >> 8) % 250) as u32, ((h >> 16) % 250) as u32);
    let mut n = 0;
    for dz in 0..4 {
        for dy in 0..4 {
            for dx in 0..4 {
                let w = [1.0 / 6.0, 2.0 / 3.0, 2.0 / 3.0, 1.0 / 6.0];
                out[n] = (((k + dz) * GRID + (j + dy)) * GRID + (i + dx), w[dx as usize] * w[dy as usize] * w[dz as usize] / 8.0);
                n += 1;
            }
        }
    }
}

/// Record one synthetic path of 4 surface vertices; returns its contribution. With
/// `shared`, each vertex is attached as the estimators do it: a leaf t and the three
/// gradient nodes share one parameter row of 64 indices × 4 weights.
fn record_path<'t>(tape: &'t Tape, seed: u64, st: &mut [(u32, f64); 64], shared: bool) -> Var<'t> {
    let mut throughput = Var::constant(1.0);
    let mut prev = Vector3::new(tape.input(0.1), tape.input(0.2), tape.input(-1.0));
    for v in 0..4u64 {
        stencil(seed * 4 + v, st);
        let base = Vector3::<Var>::from_f64([0.3 + 0.1 * v as f64, 0.5, 0.2 * v as f64]);
        let n = Vector3::<Var>::from_f64([0.0, 0.6, 0.8]);
        let t = if shared { tape.input(0.0) } else { tape.param(0.0, &st[..]) };
        let x = base + n * t;
        let g = if shared {
            let h = |k: usize| tape.node([0.05, 0.6, 0.8][k], &[(x.x, 0.1), (x.y, 0.2), (x.z, 0.1)], &[]);
            let g = Vector3::new(h(0), h(1), h(2));
            tape.add_param_partials([t, g.x, g.y, g.z], st.iter().map(|&(i, w)| (i, [w, 0.3 * w, -0.2 * w, 0.1 * w])));
            g.normalize()
        } else {
            // Normal from a gradient that depends on the point (a Hessian-like coupling).
            Vector3::new(x.x * 0.1 + 0.05, x.y * 0.2 + 0.6, x.z * 0.1 + 0.8).normalize()
        };
        let d = x - prev;
        let r2 = d.length_squared();
        let w = d * r2.sqrt().recip();
        let cos1 = g.dot(w).abs();
        let cos2 = n.dot(-w).abs();
        let geom = cos1 * cos2 / r2;
        // A GGX-ish lobe and a Schlick Fresnel on the reflected direction.
        let refl = (-w).reflect(g);
        let hv = (refl + w).normalize();
        let c = hv.dot(g);
        let a2 = Var::constant(0.09);
        let den = c * c * (a2 - Var::constant(1.0)) + Var::constant(1.0);
        let dist = a2 / (den * den * std::f64::consts::PI);
        let fres = Var::constant(0.04) + Var::constant(0.96) * (Var::constant(1.0) - c.clamp(0.0, 1.0)).powf(5.0);
        let jac = Var::constant(1.0) + t * 2.5;
        let mut lobe = dist * fres * geom * jac / (geom.detach() + 1e-3);
        for _ in 0..12 {
            lobe = lobe * (Var::constant(1.0) + x.x * 1e-3) + x.y * 1e-4;
        }
        throughput = throughput * lobe * 0.5 + Var::constant(0.01) * cos1.exp().ln().sqrt();
        prev = x;
    }
    throughput
}

fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).map(|l| l.split_whitespace().nth(1).unwrap().parse::<f64>().unwrap()))
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let iters = 40_000u64;
    let mut tape = Tape::with_capacity(1024, 512);
    let mut st = [(0u32, 0.0f64); 64];

    // Tape size of one path.
    let out = record_path(&tape, 1, &mut st, false);
    let (nodes, pairs) = (tape.len(), tape.param_pair_count());
    black_box(out.val());
    tape.clear();

    let time = |label: &str, body: &mut dyn FnMut(u64)| {
        for s in 0..1000 {
            body(s);
        }
        let t0 = Instant::now();
        for s in 0..iters {
            body(s);
        }
        let ns = t0.elapsed().as_nanos() as f64 / iters as f64;
        println!("{label:<44} {ns:>9.0} ns/path");
        ns
    };

    println!("path tape: {nodes} nodes, {pairs} parameter pairs (4 leaves × 64)");
    let rec = time("record", &mut |s| {
        let o = record_path(&tape, s, &mut st, false);
        black_box(o.val());
        tape.clear();
    });
    let mut null = NullSink(0.0);
    let walk = time("record + backward (walk, null sink)", &mut |s| {
        let o = record_path(&tape, s, &mut st, false);
        tape.backward(&[(o, 1.0)], &mut null).unwrap();
        tape.clear();
    });
    let mut grad: GradBuffer<f32> = GradBuffer::new(PARAMS, 1);
    let full = {
        let mut shard = grad.shard(0);
        time("record + backward + scatter into 256³ f32", &mut |s| {
            let o = record_path(&tape, s, &mut st, false);
            tape.backward(&[(o, 1.0)], &mut shard).unwrap();
            tape.clear();
        })
    };
    println!("  record:   {:.2} ns/node", rec / nodes as f64);
    println!("  backward: {:.2} ns/node (walk)", (walk - rec) / nodes as f64);
    println!("  scatter:  {:.2} ns/parameter pair", (full - walk) / pairs as f64);
    let shared = {
        let mut shard = grad.shard(0);
        time("vertices as t + ∇φ sharing rows (4 × 64 × 4)", &mut |s| {
            let o = record_path(&tape, s, &mut st, true);
            tape.backward(&[(o, 1.0)], &mut shard).unwrap();
            tape.clear();
        })
    };
    let o = record_path(&tape, 1, &mut st, true);
    black_box(o.val());
    println!(
        "  shared rows: {} nodes, {} scattered indices carrying {} partials: {:.2} µs/path",
        tape.len(),
        tape.param_pair_count(),
        4 * tape.param_pair_count(),
        shared / 1e3
    );
    tape.clear();
    drop(grad);

    // All cores: the deterministic static schedule of GradBuffer.
    let threads = rayon::current_num_threads();
    let blocks = 256usize;
    let per_block = 2_000u64;
    let mut grad: GradBuffer<f32> = GradBuffer::per_thread(PARAMS);
    let t0 = Instant::now();
    grad.run_blocks(blocks, |b, shard| {
        let mut tape = Tape::with_capacity(1024, 512);
        let mut st = [(0u32, 0.0f64); 64];
        for s in 0..per_block {
            let o = record_path(&tape, b as u64 * per_block + s, &mut st, true);
            tape.backward(&[(o, 1.0)], shard).unwrap();
            tape.clear();
        }
    });
    let dt = t0.elapsed().as_secs_f64();
    let paths = blocks as f64 * per_block as f64;
    println!(
        "all cores ({threads} threads, shared rows): {:.2} M paths/s recorded+back-propagated ({:.0} ns/path/thread; single thread {:.2} M paths/s)",
        paths / dt / 1e6,
        dt * 1e9 * threads as f64 / paths,
        1e3 / shared
    );

    let mut total = vec![0.0f64; PARAMS];
    let t0 = Instant::now();
    grad.reduce_into(&mut total);
    let red = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    grad.clear();
    let clr = t0.elapsed().as_secs_f64();
    let nz = total.iter().filter(|&&g| g != 0.0).count();
    println!(
        "256³ gradient ({} params, {} f32 shards): reduce {:.1} ms, clear {:.1} ms, {nz} non-zero; peak RSS {:.0} MiB",
        PARAMS,
        grad.shard_count(),
        red * 1e3,
        clr * 1e3,
        peak_rss_mib()
    );
    black_box(total[12345].value());
}
