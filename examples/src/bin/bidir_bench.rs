//! Run time against error of the derivative estimators with the unidirectional (`path`)
//! and the bidirectional (`bdpt`) integrator, per term (interior, primary,
//! secondary) and in total, on examples/scenes/suzanne_glossy.xml (glossy Suzanne in a
//! room lit by a small light facing the ceiling) and examples/scenes/shadow_hole.xml
//! (Suzanne's shadow from light entering through a hole in the ceiling), for the offset
//! (dilation) of Suzanne.
//!
//! Each term estimates the same derivative whichever integrator the scene uses (the FD
//! tests in tests/tests/bidirectional.rs check both), so one reference serves both: per
//! term, the mean of both integrators' images at `--ref-spp` over `--ref-seeds` seeds
//! each; the total's reference is the sum of the terms' references. Error: relative RMSE
//! against that reference (whose own noise adds about spp/(2·ref-spp·ref-seeds) to the
//! measured error² at budget spp: 3% at 64 spp with the defaults), averaged as
//! error² over `--seeds` seeds; time: the driver's wall time of the term (the total: the
//! sum); efficiency 1/(error²·time). The ratio column is bdpt's efficiency over path's at
//! the same spp. The same is computed on sums over B×B-pixel blocks (`--block`, default
//! 4): on these scenes single pixels are noise-dominated at every budget the bench can
//! afford (relative errors above 1), while the blocks show the estimators' convergence.
//! Writes every row as CSV (`--csv`, default bidir_bench.csv).
//!
//! `bidir_bench [--quick] [--res N] [--spp A,B,..] [--seeds S] [--ref-spp N] [--ref-seeds R] [--block B] [--csv OUT]`

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Parser;
use isopath_estimators::spec::ParamSpec;
use isopath_estimators::validate::relative_rmse;
use isopath_estimators::{derivative_image, Context, TermOptions, TermRegistry};
use isopath_examples::cli::{at_least, positive_list};
use isopath_render::scene::{IntegratorKind, Scene};
use isopath_render::xml;

const TERMS: [&str; 3] = ["interior", "primary", "secondary"];
const KINDS: [IntegratorKind; 2] = [IntegratorKind::Path, IntegratorKind::Bdpt];

struct Options {
    res: usize,
    budgets: Vec<u32>,
    seeds: u64,
    ref_spp: u32,
    ref_seeds: u64,
    block: usize,
    csv: PathBuf,
}

/// Run time against error of every derivative term with the `path` and the `bdpt`
/// integrator on the glossy-Suzanne and shadow-through-a-hole scenes; writes a CSV.
#[derive(Parser)]
#[command(name = "bidir_bench")]
struct Args {
    /// Smaller images and budgets (the defaults below marked "with --quick").
    #[arg(long)]
    quick: bool,
    /// Image width and height in pixels [default: 32; 24 with --quick].
    #[arg(long, value_name = "N", value_parser = at_least(1usize))]
    res: Option<usize>,
    /// Samples per pixel of the measured budgets [default: 4,16,64; 4,16 with --quick].
    #[arg(long, value_name = "A,B,..", value_parser = positive_list)]
    spp: Option<::std::vec::Vec<u64>>,
    /// Seeds per budget, errors averaged as error² [default: 3; 2 with --quick].
    #[arg(long, value_name = "S", value_parser = at_least(1u64))]
    seeds: Option<u64>,
    /// Samples per pixel of the reference [default: 512; 128 with --quick].
    #[arg(long, value_name = "N", value_parser = at_least(1u32))]
    ref_spp: Option<u32>,
    /// Seeds of the reference, per integrator.
    #[arg(long, value_name = "R", default_value_t = 2, value_parser = at_least(1u64))]
    ref_seeds: u64,
    /// Side in pixels of the blocks whose sums are also compared.
    #[arg(long, value_name = "B", default_value_t = 4, value_parser = at_least(1usize))]
    block: usize,
    /// The CSV file to write.
    #[arg(long, value_name = "OUT", default_value = "bidir_bench.csv")]
    csv: PathBuf,
}

/// The options of this run, with the defaults of `--quick` or of a full run filled in.
fn parse() -> Options {
    let a = Args::parse();
    let quick = a.quick;
    Options {
        res: a.res.unwrap_or(if quick { 24 } else { 32 }),
        budgets: a.spp.map_or_else(|| if quick { vec![4, 16] } else { vec![4, 16, 64] }, |l| l.into_iter().map(|n| n as u32).collect()),
        seeds: a.seeds.unwrap_or(if quick { 2 } else { 3 }),
        ref_spp: a.ref_spp.unwrap_or(if quick { 128 } else { 512 }),
        ref_seeds: a.ref_seeds,
        block: a.block,
        csv: a.csv,
    }
}

/// Per-term images and wall times of one evaluation of every term.
fn evaluate(scene: &Scene, spec: &ParamSpec, spp: u32, seed: u64) -> Vec<(Vec<[f64; 3]>, f64)> {
    let (space, index) = spec.space(scene);
    let ctx = Context::new(scene, &space, spp, seed);
    let direction = move |j: u32| if index.contains(&j) { 1.0 } else { 0.0 };
    let d = derivative_image(&ctx, &TermRegistry::builtin().default_set(&TermOptions::images()), &direction);
    let blank = vec![[0.0; 3]; d.pixels.len()];
    TERMS
        .iter()
        .map(|name| {
            let image = d.per_term.iter().find(|(n, _)| n == name).map_or_else(|| blank.clone(), |(_, img)| img.clone());
            let time = d.reports.iter().find(|r| r.name == *name).map_or(0.0, |r| r.time.as_secs_f64());
            (image, time)
        })
        .collect()
}

fn accumulate(acc: &mut [[f64; 3]], img: &[[f64; 3]], w: f64) {
    for (a, p) in acc.iter_mut().zip(img) {
        for c in 0..3 {
            a[c] += w * p[c];
        }
    }
}

/// Sums over `b`×`b`-pixel blocks of a `res`² image.
fn blocks(img: &[[f64; 3]], res: usize, b: usize) -> Vec<[f64; 3]> {
    let nb = res.div_ceil(b);
    let mut out = vec![[0.0; 3]; nb * nb];
    for (i, p) in img.iter().enumerate() {
        let o = &mut out[(i / res / b) * nb + (i % res) / b];
        for c in 0..3 {
            o[c] += p[c];
        }
    }
    out
}

fn run(o: &Options) -> Result<(), String> {
    let mut csv = String::from("scene,term,integrator,spp,wall_s,rel_rmse,efficiency,rel_rmse_blocks,efficiency_blocks\n");
    println!(
        "bidir_bench: {}² images, {} threads, offset of Suzanne; reference per term: path and bdpt at {} spp × {} seeds each; errors averaged over {} seeds; block errors over {}² pixels",
        o.res,
        rayon::current_num_threads(),
        o.ref_spp,
        o.ref_seeds,
        o.seeds,
        o.block
    );
    for file in ["suzanne_glossy.xml", "shadow_hole.xml"] {
        let path = format!("{}/scenes/{file}", env!("CARGO_MANIFEST_DIR"));
        let base = xml::load_file(&path, &[("res".into(), o.res.to_string())]).map_err(|e| format!("{path}: {e}"))?;
        let spec = ParamSpec::parse("offset:suzanne", &base)?;
        let scenes: Vec<Scene> = KINDS
            .iter()
            .map(|&k| {
                let mut s = base.clone();
                s.set_integrator(k);
                s
            })
            .collect();
        let n = o.res * o.res;
        let start = std::time::Instant::now();
        let mut reference = vec![vec![[0.0; 3]; n]; TERMS.len() + 1];
        let w = 1.0 / (KINDS.len() as u64 * o.ref_seeds) as f64;
        for scene in &scenes {
            for seed in 0..o.ref_seeds {
                for (t, (img, _)) in evaluate(scene, &spec, o.ref_spp, 1_000_000 + seed).iter().enumerate() {
                    accumulate(&mut reference[t], img, w);
                    accumulate(&mut reference[TERMS.len()], img, w);
                }
            }
        }
        println!("\n{file} (max_depth {}; reference in {:.0} s)", base.integrator.max_depth, start.elapsed().as_secs_f64());
        println!(
            "{:<10} {:>5} | {:>8} {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8} {:>8} | {:>9} {:>9}",
            "term", "spp", "path s", "error", "1/(e²t)", "blocks", "bdpt s", "error", "1/(e²t)", "blocks", "bdpt/path", "(blocks)"
        );
        let ref_blocks: Vec<Vec<[f64; 3]>> = reference.iter().map(|r| blocks(r, o.res, o.block)).collect();
        let mut rows = vec![String::new(); TERMS.len() + 1];
        for &spp in &o.budgets {
            // [integrator][term] → (Σ error², Σ time, Σ block error²)
            let mut stats = [[(0.0, 0.0, 0.0); TERMS.len() + 1]; 2];
            for (k, scene) in scenes.iter().enumerate() {
                for seed in 0..o.seeds {
                    let per_term = evaluate(scene, &spec, spp, seed);
                    let mut total = vec![[0.0; 3]; n];
                    let mut total_time = 0.0;
                    for (t, (img, time)) in per_term.iter().enumerate() {
                        stats[k][t].0 += relative_rmse(img, &reference[t]).powi(2);
                        stats[k][t].1 += time;
                        stats[k][t].2 += relative_rmse(&blocks(img, o.res, o.block), &ref_blocks[t]).powi(2);
                        accumulate(&mut total, img, 1.0);
                        total_time += time;
                    }
                    stats[k][TERMS.len()].0 += relative_rmse(&total, &reference[TERMS.len()]).powi(2);
                    stats[k][TERMS.len()].1 += total_time;
                    stats[k][TERMS.len()].2 += relative_rmse(&blocks(&total, o.res, o.block), &ref_blocks[TERMS.len()]).powi(2);
                }
            }
            for t in 0..=TERMS.len() {
                let name = TERMS.get(t).copied().unwrap_or("total");
                if reference[t].iter().all(|p| *p == [0.0; 3]) {
                    writeln!(rows[t], "{name:<10} {spp:>5} | (the term is zero on this scene)").unwrap();
                    continue;
                }
                let (mut eff, mut eff_b) = ([0.0; 2], [0.0; 2]);
                let mut cells = String::new();
                for k in 0..2 {
                    let [e2, time, e2b] = [stats[k][t].0, stats[k][t].1, stats[k][t].2].map(|v| v / o.seeds as f64);
                    (eff[k], eff_b[k]) = (1.0 / (e2 * time), 1.0 / (e2b * time));
                    write!(cells, " {time:>8.3} {:>8.4} {:>8.2} {:>8.4} |", e2.sqrt(), eff[k], e2b.sqrt()).unwrap();
                    writeln!(
                        csv,
                        "{file},{name},{},{spp},{time:.4},{:.5},{:.4},{:.5},{:.4}",
                        KINDS[k].name(),
                        e2.sqrt(),
                        eff[k],
                        e2b.sqrt(),
                        eff_b[k]
                    )
                    .unwrap();
                }
                writeln!(rows[t], "{name:<10} {spp:>5} |{cells} {:>9.2} {:>9.2}", eff[1] / eff[0], eff_b[1] / eff_b[0]).unwrap();
            }
        }
        for r in rows {
            print!("{r}");
        }
    }
    std::fs::write(&o.csv, csv).map_err(|e| format!("cannot write {}: {e}", o.csv.display()))?;
    println!("\nwrote {}", o.csv.display());
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run(&parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bidir_bench: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
