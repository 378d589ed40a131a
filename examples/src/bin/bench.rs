//! `bench [--quick] [--gradient-only] [--grad-sizes 64,128,256] [--grad-terms LIST] [--reference FD.exr] [--replot CSV] [-o DIR]`:
//! the performance table of isopath; `bench --targets [--fd-sphere FD.exr] [--fd-sphere-grid FD.exr] [--mitsuba-rate R] [--with-512]`:
//! the figures of its targets beside their goals (forward speed, derivative images at the
//! `derivative` binary's default budgets, the 256³ gradient against the forward render).
//!
//! Test scenes: the sphere-on-a-floor benchmark scene — a tricubic grid sphere (radius
//! 0.3) on a diffuse floor under a 0.8 × 0.8 area light, 128 × 128, max depth 3
//! (examples/scenes/sphere_floor.xml with its sphere replaced by a grid) — and the
//! shadow-only scene examples/scenes/shadow_hole.xml (Suzanne 32³ out of view, lit
//! through a hole; 64 × 64). It measures:
//! - forward rendering: samples per second on all cores, sphere-on-a-floor scene, 64³
//!   grid;
//! - per test scene, each derivative term (interior, primary, secondary) of a translation
//!   along x at several sample counts: run time, relative RMSE against the same term at
//!   16× the largest budget, and efficiency 1/(error²·time);
//! - the full derivative image against a finite-difference reference (`--reference`,
//!   made with `derivative ... --fd` on the sphere-on-a-floor scene), if given;
//! - the gradient of an L2 image loss with respect to every value of 64³, 128³ and 256³
//!   grids at 64 spp on the sphere-on-a-floor scene (terms `--grad-terms`, default all):
//!   wall and CPU time against the forward render, and peak memory; once with an
//!   independent seed (every path retraced) and once after a recording forward render
//!   whose paths the interior term reuses ([`isopath_estimators::forward`]).
//!
//! Writes DIR/bench.csv and DIR/bench_error_vs_time.png (log-log, one line per scene and
//! term; default DIR: bench-out). Prints figures; asserts nothing but that the recording
//! render reproduces the forward image. `bench --replot DIR/bench.csv [-o DIR]` measures
//! nothing and redraws the plot from a bench.csv.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use glam::{DAffine3, DVec3};
use isopath_autodiff::GradBuffer;
use isopath_estimators::driver::gradient_after_forward;
use isopath_estimators::forward::render_recording;
use isopath_estimators::spec::replace_surface;
use isopath_estimators::validate::relative_rmse;
use isopath_estimators::{
    builtin_terms, derivative_image, derivative_image_auto, gradient, AllocationSettings, Context, ParamSpace, TermList, TermOptions,
    TermRegistry,
};
use isopath_examples::cli::{positive_list, term_list};
use isopath_examples::plot::{Chart, Scale, Series, PALETTE};
use isopath_render::{render, xml, RenderOptions, Scene};
use isopath_sdf::{GridSdf, Interp};

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/sphere_floor.xml");
const SCENE_NAME: &str = "sphere_floor";
/// The shadow-only test scene (the camera sees Suzanne's shadow, not Suzanne): the
/// secondary term carries the boundary part of the derivative.
const SHADOW_SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/shadow_hole.xml");
const SHADOW_NAME: &str = "shadow_hole";

/// The sphere-on-a-floor benchmark scene (sphere_floor.xml) with the sphere replaced by an
/// N³ tricubic grid of its SDF.
fn grid_scene(n: usize, spp: u32) -> Scene {
    let scene = xml::load_file(SCENE, &[("spp".into(), spp.to_string())]).expect("built-in scene");
    let ball = scene.shapes.iter().position(|s| s.name == "ball").expect("sphere id 'ball'");
    let (centre, r) = (DVec3::new(0.0, 0.0, 0.3), 0.3);
    let half = r + 0.08;
    let to_world = DAffine3::from_scale_rotation_translation(DVec3::splat(2.0 * half), glam::DQuat::IDENTITY, centre - DVec3::splat(half));
    let grid = GridSdf::from_fn([n, n, n], Interp::Cubic, to_world, |x| (x - centre).length() - r);
    replace_surface(&scene, ball, Arc::new(grid))
}

fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok()))
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// CPU seconds used by the whole process so far (user + system, all threads): robust to
/// other jobs on the machine, unlike wall time.
fn cpu_seconds() -> f64 {
    let ticks = std::fs::read_to_string("/proc/self/stat").ok().and_then(|s| {
        // Fields after the parenthesised command name; utime and stime are the 12th and 13th.
        let rest = &s[s.rfind(')')? + 2..];
        let f: Vec<&str> = rest.split_whitespace().collect();
        Some(f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?)
    });
    ticks.map_or(f64::NAN, |t| t / 100.0)
}

/// One line of the table (and of bench.csv).
struct Row {
    scene: &'static str,
    what: String,
    spp: u32,
    seconds: f64,
    /// CPU seconds (gradient rows only).
    cpu: f64,
    error: f64,
    /// Peak resident memory of the process so far (gradient rows only).
    peak_mib: f64,
}

/// The built-in term `name` alone, with derivative-image budgets.
fn only(name: &str) -> TermList {
    builtin_terms(name, &TermOptions::images()).expect("a built-in term")
}

/// The performance table of isopath: forward samples per second, per-term time against
/// error, and the gradient cost of whole grids; writes DIR/bench.csv and
/// DIR/bench_error_vs_time.png.
#[derive(Parser)]
#[command(name = "bench")]
struct Args {
    /// Fewer samples and budgets (16 spp forward, budgets 4 and 16, one 64³ gradient).
    #[arg(long)]
    quick: bool,
    /// Skip the per-term measurements (forward and gradients only).
    #[arg(long)]
    gradient_only: bool,
    /// Grid resolutions of the gradient measurements [default: 64,128,256; 64 with --quick].
    #[arg(long, value_name = "N,N,..", value_parser = positive_list)]
    grad_sizes: Option<::std::vec::Vec<u64>>,
    /// Terms of the gradient measurements, comma-separated: interior, primary, secondary or all.
    #[arg(long, value_name = "LIST", default_value = "all", value_parser = term_list)]
    grad_terms: String,
    /// Finite-difference derivative image of the sphere-on-a-floor scene to measure the full derivative against.
    #[arg(long, value_name = "FD.exr")]
    reference: Option<PathBuf>,
    /// Measure only the targets of the performance table (forward speed, derivative images
    /// of sphere_floor.xml and sphere_floor_grid.xml at the default budgets, the 256³
    /// gradient) and print them beside their goals.
    #[arg(long)]
    targets: bool,
    /// With --targets: FD reference of sphere_floor.xml (derivative ... --param translate:ball:x --fd 0.002).
    #[arg(long, value_name = "FD.exr", requires = "targets")]
    fd_sphere: Option<PathBuf>,
    /// With --targets: FD reference of sphere_floor_grid.xml, made the same way.
    #[arg(long, value_name = "FD.exr", requires = "targets")]
    fd_sphere_grid: Option<PathBuf>,
    /// With --targets: Mitsuba 3's forward samples per second on the 64³ grid scene, measured on this machine, for the ratio.
    #[arg(long, value_name = "RATE", requires = "targets")]
    mitsuba_rate: Option<f64>,
    /// With --targets: also the 512³ gradient (about 3 GB).
    #[arg(long, requires = "targets")]
    with_512: bool,
    /// Output directory.
    #[arg(short = 'o', value_name = "DIR", default_value = "bench-out")]
    out: PathBuf,
    /// Redraw the plot from a bench.csv written earlier, measuring nothing.
    #[arg(long, value_name = "CSV")]
    replot: Option<PathBuf>,
}

fn main() {
    let args = Args::parse();
    let quick = args.quick;
    let out_dir = args.out.clone();
    std::fs::create_dir_all(&out_dir).expect("output directory");
    if let Some(csv) = &args.replot {
        if let Err(e) = read_csv(&csv).and_then(|rows| write_plot(&out_dir, &rows)) {
            eprintln!("bench: {e}");
            std::process::exit(1);
        }
        println!("wrote {}", out_dir.join("bench_error_vs_time.png").display());
        return;
    }
    let threads = rayon::current_num_threads();
    println!("isopath bench on {threads} threads{}", if quick { " (quick)" } else { "" });
    if args.targets {
        targets(&args);
        return;
    }
    let mut rows: Vec<Row> = Vec::new();

    let skip_terms = args.gradient_only;
    // Forward.
    let spp_fwd = if quick { 16 } else { 64 };
    let scene = grid_scene(64, spp_fwd);
    let (fwd, nonfinite) = timed_forward(&scene);
    let samples = (scene.film.pixel_count() * spp_fwd as usize) as f64;
    println!(
        "forward, 64³ tricubic grid, 128², depth 3: {:.2} M samples/s ({spp_fwd} spp in {:.2} s, {nonfinite} non-finite)",
        samples / fwd / 1e6,
        fwd
    );

    // Derivative terms: error against the same term at a large budget, per test scene.
    let ball = scene.shapes.iter().position(|s| s.name == "ball").unwrap();
    let budgets: &[u32] = if quick { &[4, 16] } else { &[4, 16, 64] };
    let reference_spp = budgets.last().unwrap() * 16;
    println!("\nderivative of a translation along x: per scene and term, error against the term at {reference_spp} spp");
    println!("{:<14} {:<10} {:>5} {:>9} {:>10} {:>12}", "scene", "term", "spp", "time s", "rel. RMSE", "1/(e²·t)");
    let dir = |_: u32| 1.0;
    let mut full_at: Vec<(u32, f64, Vec<[f64; 3]>)> = Vec::new();
    let shadow = xml::load_file(SHADOW_SCENE, &[]).expect("built-in shadow scene");
    let suzanne = shadow.shapes.iter().position(|s| s.name == "suzanne").expect("shape id 'suzanne'");
    let test_scenes: [(&str, &Scene, usize); 2] = [(SCENE_NAME, &scene, ball), (SHADOW_NAME, &shadow, suzanne)];
    for (scene_name, scene, shape) in test_scenes.into_iter().filter(|_| !skip_terms) {
        let mut space = ParamSpace::new();
        space.add_translation(shape, DVec3::X);
        for name in ["interior", "primary", "secondary"] {
            let ctx = Context::new(scene, &space, reference_spp, 99);
            let reference = derivative_image(&ctx, &only(name), &dir);
            if !reference.reports.iter().any(|r| r.ran) || reference.pixels.iter().all(|p| p.iter().all(|&c| c == 0.0)) {
                println!("{scene_name:<14} {name:<10}   (no contribution on this scene)");
                continue;
            }
            for &spp in budgets {
                let ctx = Context::new(scene, &space, spp, 1);
                let t0 = Instant::now();
                let d = derivative_image(&ctx, &only(name), &dir);
                let secs = t0.elapsed().as_secs_f64();
                let e = relative_rmse(&d.pixels, &reference.pixels);
                println!("{scene_name:<14} {name:<10} {spp:>5} {secs:>9.3} {e:>10.4} {:>12.1}", 1.0 / (e * e * secs));
                rows.push(Row {
                    scene: scene_name,
                    what: name.to_string(),
                    spp,
                    seconds: secs,
                    cpu: f64::NAN,
                    error: e,
                    peak_mib: f64::NAN,
                });
                if scene_name != SCENE_NAME {
                    continue;
                }
                match full_at.iter_mut().find(|(s, _, _)| *s == spp) {
                    Some((_, t, img)) => {
                        *t += secs;
                        for (a, b) in img.iter_mut().zip(&d.pixels) {
                            for c in 0..3 {
                                a[c] += b[c];
                            }
                        }
                    }
                    None => full_at.push((spp, secs, d.pixels)),
                }
            }
        }
    }
    if let Some(path) = &args.reference {
        match isopath_render::image_io::read_exr(&path) {
            Ok(r) => {
                let rp = r.to_f64();
                println!("\nfull derivative (all terms) against the finite-difference reference {}:", path.display());
                for (spp, secs, img) in &full_at {
                    let e = relative_rmse(img, &rp);
                    println!("  {spp:>4} spp: {secs:.3} s, relative RMSE {e:.4}");
                    rows.push(Row {
                        scene: SCENE_NAME,
                        what: "full vs FD".into(),
                        spp: *spp,
                        seconds: *secs,
                        cpu: f64::NAN,
                        error: e,
                        peak_mib: f64::NAN,
                    });
                }
            }
            Err(e) => println!("cannot read the reference: {e}"),
        }
    }

    // Gradients of whole grids.
    println!("\ngradient of an L2 loss w.r.t. every grid value, 128², 64 spp, all terms");
    let sizes: Vec<usize> = match &args.grad_sizes {
        Some(list) => list.iter().map(|&n| n as usize).collect(),
        None if quick => vec![64],
        None => vec![64, 128, 256],
    };
    let grad_terms = TermRegistry::builtin().parse(&args.grad_terms, &TermOptions::gradients()).expect("a list checked by term_list");
    for &n in &sizes {
        for m in measure_gradient(n, &grad_terms) {
            let what = format!(
                "gradient {n}^3{}{}",
                if m.reuse { " reusing forward paths" } else { "" },
                if m.steady { " into a cleared buffer" } else { "" }
            );
            rows.push(Row { scene: SCENE_NAME, what, spp: 64, seconds: m.seconds, cpu: m.cpu, error: f64::NAN, peak_mib: m.peak_mib });
        }
    }

    if let Err(e) = write_outputs(&out_dir, &rows) {
        eprintln!("bench: {e}");
        std::process::exit(1);
    }
}

/// Seconds of one forward render of `scene` at its sampler's spp, after a 4-spp warm-up,
/// and its count of non-finite samples.
fn timed_forward(scene: &Scene) -> (f64, u64) {
    render(scene, &RenderOptions { spp: Some(4), ..Default::default() });
    let t0 = Instant::now();
    let out = render(scene, &RenderOptions::default());
    (t0.elapsed().as_secs_f64(), out.stats.nonfinite)
}

/// The derivative image of a translation of `ball` along x in the scene file `name` at the
/// default budgets of the `derivative` binary, three seeds: (seconds, relative RMSE against
/// `reference` if given, predicted error) per run.
fn default_derivative(name: &str, reference: Option<&Path>) -> Vec<(f64, Option<f64>, f64)> {
    let path = format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    let scene = xml::load_file(&path, &[]).expect("built-in scene");
    let spec = isopath_estimators::spec::ParamSpec::parse("translate:ball:x", &scene).expect("shape id 'ball'");
    let (space, index) = spec.space(&scene);
    let direction = move |j: u32| if index.contains(&j) { 1.0 } else { 0.0 };
    let terms = TermRegistry::builtin().default_set(&TermOptions::images());
    let reference = reference.map(|p| isopath_render::image_io::read_exr(p).unwrap_or_else(|e| panic!("{e}")).to_f64());
    (1..=3u64)
        .map(|seed| {
            let t0 = Instant::now();
            let ctx = Context::new(&scene, &space, 1, seed);
            let (d, allocation) = derivative_image_auto(&ctx, &terms, &direction, &AllocationSettings::default());
            let secs = t0.elapsed().as_secs_f64();
            let error = reference.as_ref().map(|r| relative_rmse(&d.pixels, r));
            println!(
                "  {name}, seed {seed}: {secs:.2} s, predicted relative RMSE {:.4}{}",
                allocation.predicted_error,
                error.map_or(String::new(), |e| format!(", against the FD reference {e:.4}"))
            );
            (secs, error, allocation.predicted_error)
        })
        .collect()
}

/// `bench --targets`: each target's figure from this run, beside its goal.
fn targets(args: &Args) {
    let mut table: Vec<[String; 3]> = Vec::new();
    let scene = grid_scene(64, 64);
    let rate = (scene.film.pixel_count() * 64) as f64 / timed_forward(&scene).0;
    println!("forward, 64³ tricubic grid scene, 128², 64 spp: {:.2} M samples/s", rate / 1e6);
    table.push([
        "forward, 64³ grid scene".into(),
        match args.mitsuba_rate {
            Some(m) => format!("{:.2} M samples/s = {:.2}× Mitsuba's {:.2} M", rate / 1e6, rate / m, m / 1e6),
            None => format!("{:.2} M samples/s (Mitsuba not given: --mitsuba-rate)", rate / 1e6),
        },
        "≥ 1.5× Mitsuba 3.9 LLVM".into(),
    ]);
    println!("\nderivative images of a translation at the default budgets (relative error 0.05):");
    for (name, reference) in [("sphere_floor.xml", &args.fd_sphere), ("sphere_floor_grid.xml", &args.fd_sphere_grid)] {
        let runs = default_derivative(name, reference.as_deref());
        let mut secs: Vec<f64> = runs.iter().map(|r| r.0).collect();
        secs.sort_by(f64::total_cmp);
        let errors: Vec<String> = runs.iter().map(|r| r.1.map_or_else(|| format!("predicted {:.3}", r.2), |e| format!("{e:.3}"))).collect();
        table.push([
            format!("derivative image, {name}"),
            format!("median {:.2} s; relative RMSE {}", secs[1], errors.join(", ")),
            "≤ 2.5 s at ≤ 0.05".into(),
        ]);
    }
    println!("\ngradient of an L2 loss w.r.t. every grid value, 128², 64 spp, all terms:");
    let terms = TermRegistry::builtin().default_set(&TermOptions::gradients());
    let sizes: &[(usize, &str)] =
        if args.with_512 { &[(256, "≤ 2.0×, ≤ 1 GB"), (512, "≤ 2.5×, ≤ 3 GB")] } else { &[(256, "≤ 2.0×, ≤ 1 GB")] };
    for &(n, goal) in sizes {
        let runs = measure_gradient(n, &terms);
        for r in runs.iter().filter(|r| r.reuse) {
            table.push([
                format!("{n}³ gradient after the recording forward, {}", if r.steady { "into a cleared buffer" } else { "new buffer" }),
                format!(
                    "{:.2} s = {:.2}× the forward render ({:.2} s); peak {:.0} MiB",
                    r.seconds,
                    r.seconds / r.forward,
                    r.forward,
                    r.peak_mib
                ),
                goal.into(),
            ]);
        }
    }
    table.push([
        "main job (optimize, no arguments)".into(),
        "not run here: cargo run --release -p isopath-examples --bin optimize".into(),
        "≥ 15× Chamfer in ≤ 40 s of iterations".into(),
    ]);
    println!("\n| target | this run | goal |\n|---|---|---|");
    for [what, figure, goal] in &table {
        println!("| {what} | {figure} | {goal} |");
    }
}

/// One gradient measurement of [`measure_gradient`].
struct GradientRun {
    /// Whether the interior term reused the recording forward render's paths.
    reuse: bool,
    /// Whether the buffer was a cleared one (pages already mapped) instead of a new one.
    steady: bool,
    /// Wall and CPU seconds of the gradient.
    seconds: f64,
    cpu: f64,
    /// Wall seconds of the plain forward render.
    forward: f64,
    /// Peak resident memory of the process so far.
    peak_mib: f64,
}

/// The gradient of an L2 loss w.r.t. every value of an n³ grid of the sphere-on-a-floor
/// scene (128², 64 spp, `terms`), with an independent seed and after a recording forward
/// render; prints both against the forward render.
fn measure_gradient(n: usize, terms: &TermList) -> Vec<GradientRun> {
    let scene = grid_scene(n, 64);
    let ball = scene.shapes.iter().position(|s| s.name == "ball").expect("sphere id 'ball'");
    let mut space = ParamSpace::new();
    let surface = scene.shapes[ball].implicit().unwrap().clone();
    space.add_grid_values(ball, surface.as_ref());
    // The forward render's time: the fastest of three (one render is often slowed by a
    // page-cache or frequency hiccup, and every ratio below divides by it).
    let (mut fwd, mut fwd_cpu) = (f64::INFINITY, f64::INFINITY);
    let mut img = None;
    for _ in 0..3 {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        img = Some(render(&scene, &RenderOptions::default()).image);
        let (w, c) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
        if w < fwd {
            (fwd, fwd_cpu) = (w, c);
        }
    }
    let img = img.expect("three renders");
    let (t0, c0) = (Instant::now(), cpu_seconds());
    let (recorded, paths) = render_recording(&scene, &space, &RenderOptions::default());
    let (rec, rec_cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
    assert_eq!(recorded.image.data, img.data, "the recording render must give the forward image");
    let paths = Arc::new(paths.expect("path integrator"));
    println!(
        "  {n}³ ({:.1} M values): forward {fwd:.2} s (CPU {fwd_cpu:.2} s; fastest of 3); recording forward {rec:.2} s (CPU {rec_cpu:.2} s), {:.0}% of the paths touch the surface",
        space.len() as f64 / 1e6,
        100.0 * paths.flagged() as f64 / paths.samples() as f64
    );
    // Adjoint of ½‖I − T‖² against a target 10% darker: ∂L/∂I = I − T = 0.1 I.
    let adjoint: Vec<[f32; 3]> = img.data.iter().map(|p| [0.1 * p[0], 0.1 * p[1], 0.1 * p[2]]).collect();
    let mut runs = Vec::new();
    // The third run clears and refills the second's buffer, as an optimization loop does:
    // its pages are mapped already.
    let mut kept: Option<GradBuffer<f32>> = None;
    for (reuse, steady) in [(false, false), (true, false), (true, true)] {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let mut grad = match kept.take() {
            Some(mut g) if steady => {
                g.clear();
                g
            }
            _ => GradBuffer::new(space.len(), isopath_estimators::driver::SHARDS),
        };
        let reports = if reuse {
            let ctx = Context::new(&scene, &space, 64, scene.sampler.seed);
            gradient_after_forward(&ctx, terms, &paths, &adjoint, &mut grad)
        } else {
            gradient(&Context::new(&scene, &space, 64, 3), terms, &adjoint, &mut grad)
        };
        let total = grad.reduce();
        let split: Vec<String> = reports.iter().map(|r| format!("{} {:.2} s", r.name, r.time.as_secs_f64())).collect();
        let (secs, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
        let nonzero = total.iter().filter(|g| **g != 0.0).count();
        let how = match (reuse, steady) {
            (true, true) => "after the recording forward, into a cleared buffer",
            (true, false) => "after the recording forward",
            _ => "independent seed, all paths retraced",
        };
        println!(
            "    gradient, {how}: {secs:.2} s = {:.2}× forward [{}]; CPU {cpu:.2} s = {:.2}× forward; {nonzero} non-zero; peak RSS so far {:.0} MiB",
            secs / fwd,
            split.join(", "),
            cpu / fwd_cpu,
            peak_rss_mib()
        );
        runs.push(GradientRun { reuse, steady, seconds: secs, cpu, forward: fwd, peak_mib: peak_rss_mib() });
        kept = Some(grad);
    }
    runs
}

fn write_outputs(dir: &Path, rows: &[Row]) -> Result<(), String> {
    let mut csv = String::from("scene,what,spp,seconds,cpu_seconds,relative_rmse,efficiency,peak_rss_mib\n");
    for r in rows {
        csv += &format!(
            "{},{},{},{:.6},{:.3},{:.6},{:.3},{:.1}\n",
            r.scene,
            r.what,
            r.spp,
            r.seconds,
            r.cpu,
            r.error,
            1.0 / (r.error * r.error * r.seconds),
            r.peak_mib
        );
    }
    std::fs::write(dir.join("bench.csv"), csv).map_err(|e| format!("bench.csv: {e}"))?;
    write_plot(dir, rows)?;
    println!(
        "\nwrote {} and {} (relative RMSE against seconds, log-log)",
        dir.join("bench.csv").display(),
        dir.join("bench_error_vs_time.png").display()
    );
    Ok(())
}

/// The rows of a bench.csv written by [`write_outputs`].
fn read_csv(path: &Path) -> Result<Vec<Row>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = || format!("{}:{}: expected the columns of bench.csv", path.display(), n + 1);
        let num = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).ok_or_else(bad);
        let scene = match f.first() {
            Some(&SCENE_NAME) => SCENE_NAME,
            Some(&SHADOW_NAME) => SHADOW_NAME,
            _ => return Err(bad()),
        };
        let what = f.get(1).ok_or_else(bad)?.to_string();
        let spp = f.get(2).and_then(|v| v.parse().ok()).ok_or_else(bad)?;
        rows.push(Row { scene, what, spp, seconds: num(3)?, cpu: num(4)?, error: num(5)?, peak_mib: num(7)? });
    }
    Ok(rows)
}

/// DIR/bench_error_vs_time.png from the rows.
fn write_plot(dir: &Path, rows: &[Row]) -> Result<(), String> {
    // One colour per term; the second scene dashed.
    let mut lines: Vec<(String, [u8; 3], bool, Vec<(f64, f64)>)> = Vec::new();
    for (si, scene) in [SCENE_NAME, SHADOW_NAME].into_iter().enumerate() {
        for (name, c) in ["interior", "primary", "secondary", "full vs FD"].into_iter().zip(PALETTE) {
            let pts: Vec<(f64, f64)> = rows.iter().filter(|r| r.scene == scene && r.what == name).map(|r| (r.seconds, r.error)).collect();
            if !pts.is_empty() {
                lines.push((format!("{scene}: {name}"), c, si == 1, pts));
            }
        }
    }
    let series: Vec<Series<'_>> =
        lines.iter().map(|(label, c, dashed, p)| Series { label, points: p, color: *c, dashed: *dashed, markers: true }).collect();
    let mut budgets: Vec<u32> = rows.iter().filter(|r| r.error.is_finite()).map(|r| r.spp).collect();
    budgets.sort_unstable();
    budgets.dedup();
    let spp: Vec<String> = budgets.iter().map(u32::to_string).collect();
    let x_label = format!("wall-clock time [s]   (points: {} spp)", spp.join(", "));
    let fd = if rows.iter().any(|r| r.what == "full vs FD") { " or FD" } else { "" };
    let y_label = format!("relative RMSE vs. the term at {} spp{fd}", 16 * budgets.last().copied().unwrap_or(0));
    let chart = Chart {
        width: 760,
        height: 460,
        title: "Derivative of a translation along x: error against run time",
        x_label: &x_label,
        y_label: &y_label,
        x_scale: Scale::Log,
        y_scale: Scale::Log,
    };
    let png = dir.join("bench_error_vs_time.png");
    chart.write_png(&png, &series).map_err(|e| format!("{}: {e}", png.display()))
}
