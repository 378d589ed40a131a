//! Run time against error of the secondary boundary term's sampling strategies: uniform
//! tangent directions, NEE tangents (half NEE, half uniform, MIS), and NEE + guided
//! grazing points (pilot pass of 10% of the lines), on the shadow scene (light through
//! nothing but the shape's shadow on the floor, direct lighting) and the indirect scene
//! (a small light facing the ceiling, three segments).
//!
//! Error: relative RMSE of the secondary derivative image (translation of the sphere
//! along x) against a reference of the NEE estimator at a large budget over several
//! seeds; time: wall and CPU time of one evaluation (pilot included; CPU time is the
//! fairer one on shared cores, 10 ms ticks); efficiency 1/(error²·time).
//! Two more rows: guiding without NEE, and NEE with a guide built once beforehand (64
//! lines/pixel, untimed) and passed in as `Guiding::Fixed`, as across optimisation
//! iterations.
//!
//! Then unidirectional against bidirectional: the same term (NEE + guiding) on
//! examples/scenes/shadow_hole.xml (Suzanne's shadow through a hole in the ceiling) and
//! suzanne_glossy.xml (glossy Suzanne, light turned toward the ceiling), depth 3,
//! translation of Suzanne along x, once with the scene's integrator `path` (path-traced
//! source radiance, light tracing from p_D) and once with `bdpt` (bidirectional source
//! and detector sides), errors against one reference (`bdpt` at the reference budget).
//!
//! Last, a delta light: the shadow scene under a point light instead of the rectangle,
//! whose hard shadow only the terminator-curve segments (docs/math.md (M34)) reach, at
//! the same budgets (the curves get as many samples as the proxy lines).
//!
//! `secondary_bench [--quick] [--res N] [--bidir-only] [--delta-only]`

use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use glam::DVec3;
use isopath_estimators::derivative_image;
use isopath_estimators::secondary::{Guiding, SecondaryTerm};
use isopath_estimators::validate::relative_rmse;
use isopath_estimators::{Budget, Context, DerivativeTerm, ParamSpace, TermList};
use isopath_examples::cli::at_least;
use isopath_render::bsdf::Bsdf;
use isopath_render::film::Filter;
use isopath_render::scene::{IntegratorKind, IntegratorSettings, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::{ImplicitSurface, Sphere};

/// A diffuse grey floor or ceiling (see [`SceneBuilder::add_horizontal_square`]).
fn plane(b: &mut SceneBuilder, y: f64, half: f64, up: bool) {
    let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
    b.add_horizontal_square(y, half, up, white);
}

/// The scenes of tests/tests/secondary.rs (shadow_scene, indirect_scene) at `res`².
fn scene(indirect: bool, res: usize) -> Scene {
    scene_lit(indirect, res, false)
}

/// [`scene`], the shadow scene lit by a point light in the rectangle's place when
/// `point_light`.
fn scene_lit(indirect: bool, res: usize, point_light: bool) -> Scene {
    let mut b = SceneBuilder::new();
    let target = if indirect { DVec3::new(0.0, 0.0, -0.4) } else { DVec3::new(0.0, 0.0, 0.1) };
    b.look_at(DVec3::new(0.0, 0.6, -1.6), target, DVec3::Y, 40.0)
        .film(res, res, Filter::Tent { radius: 1.0 })
        .sampler(16, 0)
        .integrator(IntegratorSettings { max_depth: if indirect { 3 } else { 2 }, ..IntegratorSettings::default() });
    let bsdf = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
    let (centre, r) = if indirect { (DVec3::new(0.05, 0.9, 0.3), 0.25) } else { (DVec3::new(0.05, 1.2, 0.0), 0.3) };
    let surface: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(centre, r));
    b.add_shape(Geometry::Implicit { surface, sphere: None }, bsdf);
    if indirect {
        plane(&mut b, 0.0, 2.0, true);
        plane(&mut b, 2.0, 2.0, false);
        b.add_rectangle_light(DVec3::new(0.3, 1.5, 0.6), DVec3::new(0.3, 2.0, 0.6), 0.25, 60.0);
    } else if point_light {
        plane(&mut b, 0.0, 2.0, true);
        b.add_emitter(isopath_render::emitter::Emitter::Point { position: DVec3::new(0.0, 2.0, 0.0), intensity: Color::splat(7.2) });
    } else {
        plane(&mut b, 0.0, 2.0, true);
        b.add_rectangle_light(DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, 0.3, 20.0);
    }
    b.build().unwrap()
}

/// CPU seconds of this process (user + system, all threads), from /proc/self/stat: robust
/// to other processes sharing the cores, unlike wall time.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of the file (utime, stime) are 12 and 13 after the ')'; 100 ticks/s.
    (ticks(11) + ticks(12)) / 100.0
}

fn term(nee: f64, guiding: Guiding, lines: f64) -> TermList {
    vec![Arc::new(SecondaryTerm { budget: Budget::PerPixel(lines), nee_fraction: nee, guiding, ..SecondaryTerm::default() })]
}

/// Run time against error of the secondary boundary term's sampling strategies (uniform,
/// NEE, NEE + guiding), then of the term with the `path` and the `bdpt` integrator.
#[derive(Parser)]
#[command(name = "secondary_bench")]
struct Args {
    /// Fewer budgets, seeds and reference samples.
    #[arg(long)]
    quick: bool,
    /// Image width and height in pixels.
    #[arg(long, value_name = "N", default_value_t = 32, value_parser = at_least(1usize))]
    res: usize,
    /// Only the unidirectional against bidirectional comparison.
    #[arg(long)]
    bidir_only: bool,
    /// Only the point-light rows.
    #[arg(long)]
    delta_only: bool,
}

fn main() {
    let args = Args::parse();
    let quick = args.quick;
    let res = args.res;
    let budgets: &[f64] = if quick { &[8.0, 32.0] } else { &[8.0, 32.0, 128.0, 512.0] };
    let (ref_lines, ref_seeds) = if quick { (256.0, 4) } else { (2048.0, 8) };
    let seeds: u64 = if quick { 3 } else { 6 };
    println!(
        "secondary_bench: {res}² images, {} threads; reference: NEE at {ref_lines} lines/pixel × {ref_seeds} seeds",
        rayon::current_num_threads()
    );
    let (bidir_only, delta_only) = (args.bidir_only, args.delta_only);
    if delta_only {
        delta_light_rows(res, budgets, ref_lines, ref_seeds, seeds);
        return;
    }
    for indirect in [false, true].into_iter().filter(|_| !bidir_only) {
        let scene = scene(indirect, res);
        let mut space = ParamSpace::new();
        space.add_translation(0, DVec3::X);
        let dir = |_: u32| 1.0;
        let eval = |terms: &[Arc<dyn DerivativeTerm>], seed: u64| {
            let ctx = Context::new(&scene, &space, 1, seed);
            let (t, c) = (Instant::now(), cpu_seconds());
            let img = derivative_image(&ctx, terms, &dir);
            (img.pixels, t.elapsed().as_secs_f64(), cpu_seconds() - c)
        };
        // Reference.
        let t = Instant::now();
        let reference = average_images(res, ref_seeds, |seed| eval(&term(0.5, Guiding::Off, ref_lines), seed).0);
        let name = if indirect { "indirect" } else { "shadow" };
        println!("\n{name} scene (reference in {:.1} s)", t.elapsed().as_secs_f64());
        // A guide built once (64 lines/pixel, not timed) and reused, as across optimisation
        // iterations.
        let reused = {
            let ctx = Context::new(&scene, &space, 1, 2_000_000);
            SecondaryTerm { budget: Budget::PerPixel(64.0), ..SecondaryTerm::default() }.build_guide(&ctx).expect("guide")
        };
        println!(
            "{:<18} {:>8} {:>9} {:>9} {:>10} {:>12} {:>12}",
            "strategy", "lines/px", "wall s", "CPU s", "rel. RMSE", "1/(e²·wall)", "1/(e²·CPU)"
        );
        for &lines in budgets {
            for (label, nee, guiding) in [
                ("uniform", 0.0, Guiding::Off),
                ("NEE", 0.5, Guiding::Off),
                ("NEE+guiding", 0.5, Guiding::pilot()),
                ("uniform+guiding", 0.0, Guiding::pilot()),
                ("NEE+reused guide", 0.5, Guiding::Fixed(reused.clone())),
            ] {
                let terms = term(nee, guiding, lines);
                let (mut e2, mut time, mut cpu) = (0.0, 0.0, 0.0);
                for seed in 0..seeds {
                    let (img, t, c) = eval(&terms, seed);
                    e2 += relative_rmse(&img, &reference).powi(2) / seeds as f64;
                    time += t / seeds as f64;
                    cpu += c / seeds as f64;
                }
                println!(
                    "{label:<18} {lines:>8} {time:>9.3} {cpu:>9.2} {:>10.4} {:>12.1} {:>12.1}",
                    e2.sqrt(),
                    1.0 / (e2 * time),
                    1.0 / (e2 * cpu)
                );
            }
        }
    }
    bidirectional_rows(res, budgets, ref_lines / 4.0, ref_seeds, seeds);
    if !bidir_only {
        delta_light_rows(res, budgets, ref_lines, ref_seeds, seeds);
    }
}

/// The mean of `seeds` images `image(1_000_000 + seed)` (a reference).
fn average_images(res: usize, seeds: u64, image: impl Fn(u64) -> Vec<[f64; 3]>) -> Vec<[f64; 3]> {
    let mut reference = vec![[0.0; 3]; res * res];
    for seed in 0..seeds {
        let img = image(1_000_000 + seed);
        for (r, p) in reference.iter_mut().zip(&img) {
            for c in 0..3 {
                r[c] += p[c] / seeds as f64;
            }
        }
    }
    reference
}

/// Time against error of the default term on the point-light shadow scene (module doc).
fn delta_light_rows(res: usize, budgets: &[f64], ref_lines: f64, ref_seeds: u64, seeds: u64) {
    let scene = scene_lit(false, res, true);
    let mut space = ParamSpace::new();
    space.add_translation(0, DVec3::X);
    let eval = |lines: f64, seed: u64| {
        let ctx = Context::new(&scene, &space, 1, seed);
        let (t, c) = (Instant::now(), cpu_seconds());
        let img = derivative_image(&ctx, &term(0.5, Guiding::pilot(), lines), &|_| 1.0);
        (img.pixels, t.elapsed().as_secs_f64(), cpu_seconds() - c)
    };
    let t = Instant::now();
    let reference = average_images(res, ref_seeds, |seed| eval(ref_lines, seed).0);
    println!(
        "
point-light shadow scene: terminator curves (reference: {ref_lines} lines/pixel × {ref_seeds} seeds, {:.1} s)",
        t.elapsed().as_secs_f64()
    );
    println!(
        "{:<18} {:>8} {:>9} {:>9} {:>10} {:>12} {:>12}",
        "strategy", "lines/px", "wall s", "CPU s", "rel. RMSE", "1/(e²·wall)", "1/(e²·CPU)"
    );
    for &lines in budgets {
        let (mut e2, mut time, mut cpu) = (0.0, 0.0, 0.0);
        for seed in 0..seeds {
            let (img, t, c) = eval(lines, seed);
            e2 += relative_rmse(&img, &reference).powi(2) / seeds as f64;
            time += t / seeds as f64;
            cpu += c / seeds as f64;
        }
        println!(
            "{:<18} {lines:>8} {time:>9.3} {cpu:>9.2} {:>10.4} {:>12.1} {:>12.1}",
            "curves",
            e2.sqrt(),
            1.0 / (e2 * time),
            1.0 / (e2 * cpu)
        );
    }
}

/// Run time against error of the default term under `path` and `bdpt` (see the module doc).
fn bidirectional_rows(res: usize, budgets: &[f64], ref_lines: f64, ref_seeds: u64, seeds: u64) {
    for file in ["shadow_hole.xml", "suzanne_glossy.xml"] {
        let path = format!("{}/scenes/{file}", env!("CARGO_MANIFEST_DIR"));
        let defines: Vec<(String, String)> = vec![("res".into(), res.to_string()), ("max_depth".into(), "3".into())];
        let uni = isopath_render::xml::load_file(&path, &defines).expect("example scene");
        let mut bi = uni.clone();
        bi.set_integrator(IntegratorKind::Bdpt);
        let mut space = ParamSpace::new();
        space.add_translation(0, DVec3::X);
        let eval = |scene: &Scene, lines: f64, seed: u64| {
            let ctx = Context::new(scene, &space, 1, seed);
            let terms: TermList = vec![Arc::new(SecondaryTerm { budget: Budget::PerPixel(lines), ..SecondaryTerm::default() })];
            let (t, c) = (Instant::now(), cpu_seconds());
            let img = derivative_image(&ctx, &terms, &|_| 1.0);
            (img.pixels, t.elapsed().as_secs_f64(), cpu_seconds() - c)
        };
        let t = Instant::now();
        let reference = average_images(res, ref_seeds, |seed| eval(&bi, ref_lines, seed).0);
        println!(
            "\n{file}: path vs bdpt (reference: bdpt at {ref_lines} lines/pixel × {ref_seeds} seeds, {:.1} s)",
            t.elapsed().as_secs_f64()
        );
        println!(
            "{:<18} {:>8} {:>9} {:>9} {:>10} {:>12} {:>12}",
            "integrator", "lines/px", "wall s", "CPU s", "rel. RMSE", "1/(e²·wall)", "1/(e²·CPU)"
        );
        for &lines in budgets.iter().filter(|&&l| l < ref_lines) {
            for (label, scene) in [("path", &uni), ("bdpt", &bi)] {
                let (mut e2, mut time, mut cpu) = (0.0, 0.0, 0.0);
                for seed in 0..seeds {
                    let (img, t, c) = eval(scene, lines, seed);
                    e2 += relative_rmse(&img, &reference).powi(2) / seeds as f64;
                    time += t / seeds as f64;
                    cpu += c / seeds as f64;
                }
                println!(
                    "{label:<18} {lines:>8} {time:>9.3} {cpu:>9.2} {:>10.4} {:>12.1} {:>12.1}",
                    e2.sqrt(),
                    1.0 / (e2 * time),
                    1.0 / (e2 * cpu)
                );
            }
        }
    }
}
