//! `derivative SCENE.xml --param SPEC [--error E | --budget SECONDS | --spp N [--boundary-scale S]] [--seed S] [--terms interior,primary,...]
//!  [--fd H] [--integrator path|bdpt] [-D name=value]... [-o OUT.exr]`
//!
//! Renders the derivative image of a scene with respect to one parameter — SPEC is
//! `translate:ID:x|y|z`, `rotate:ID:x|y|z` (about the shape's bounding-box centre),
//! `offset:ID` or `voxel:ID:i,j,k`, ID a shape's `id` in the scene file; or an appearance
//! parameter, which moves nothing and has only an interior term: `albedo:ID[:r|g|b]`,
//! `specular:ID[:r|g|b]`, `roughness:ID` (of shape ID's BSDF) or `emitter:ID[:r|g|b]`
//! (an emitter's `id`, or the area emitter on shape ID), or a point or spot light's
//! translation `light:ID:translate:x|y|z` or a spot's rotation `light:ID:rotate:x|y|z` —
//! with the
//! selected terms (default: all the scene needs), or with `--fd H` the central finite
//! difference (I(π + H) − I(π − H)) / 2H of two renders with the same random numbers.
//! Writes OUT.exr (signed f32 RGB) and, beside it, OUT.png in a diverging colour map
//! (blue negative, red positive, scaled to the 99th percentile of |value|). Prints the
//! image sum and the time taken; with `--compare REF.exr`, also the relative RMSE against
//! a reference derivative image (e.g. one made with `--fd`).
//!
//! Budgets: by default each term's samples per pixel, and the interior term's per pixel,
//! are chosen by a short pilot ([`isopath_estimators::allocate`], docs/math.md (M53)) for a
//! predicted relative RMSE of 0.05 at the least time; `--error E` sets another target,
//! `--budget SECONDS` spends a time instead, `--uniform-pixels` keeps every pixel's count
//! equal, and `--pilot-spp`/`--pilot-batches` size the pilot. `--spp N` (and `--boundary-scale S`: the boundary terms' samples per
//! pixel as S × spp, the primary term taking half; default 1) sets the budgets by hand.
//! `--integrator path|bdpt` replaces the scene file's integrator (depth settings kept,
//! [`isopath_render::Scene::set_integrator`]) for the derivative estimators and the
//! `--fd` renders alike.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use isopath_estimators::colormap::{diverging, robust_scale};
use isopath_estimators::spec::ParamSpec;
use isopath_estimators::validate::image_sum;
use isopath_estimators::{derivative_image, derivative_image_auto, AllocationSettings, Context, Goal, TermOptions, TermRegistry};
use isopath_examples::cli::{at_least, define, positive, term_list, Integrator};
use isopath_render::image_io::write_exr;
use isopath_render::{render, xml, Image, RenderOptions};

/// Renders the derivative image of a scene with respect to one parameter with the selected
/// terms, or with `--fd H` its central finite difference; writes OUT.exr (signed) and
/// OUT.png (diverging colour map) beside it.
#[derive(Parser)]
#[command(name = "derivative")]
struct Args {
    /// The scene file (Mitsuba 3 XML subset).
    #[arg(value_name = "SCENE.xml")]
    scene: PathBuf,
    /// The parameter: translate:ID:x|y|z, rotate:ID:x|y|z, offset:ID, voxel:ID:i,j,k, albedo:ID[:r|g|b],
    /// specular:ID[:r|g|b], roughness:ID, emitter:ID[:r|g|b], light:ID:translate:x|y|z or light:ID:rotate:x|y|z (ID: a shape's id, or an emitter's).
    #[arg(long, value_name = "SPEC")]
    param: String,
    /// Samples per pixel of every term, set by hand [default: chosen per term for --error; the scene file's sampler with --fd].
    #[arg(long, value_name = "N", value_parser = at_least(1u32))]
    spp: Option<u32>,
    /// Target relative RMSE: each term's samples per pixel are chosen by a pilot to reach it in the least time [default: 0.05].
    #[arg(long, value_name = "E", value_parser = positive, allow_negative_numbers = true, conflicts_with_all = ["spp", "budget", "boundary_scale", "fd"])]
    error: Option<f64>,
    /// Spend about this many seconds, split across the terms by a pilot for the least error.
    #[arg(long, value_name = "SECONDS", value_parser = positive, allow_negative_numbers = true, conflicts_with_all = ["spp", "boundary_scale", "fd"])]
    budget: Option<f64>,
    /// Seed of the random numbers [default: the scene file's sampler].
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// Derivative terms, comma-separated: interior, primary, secondary, or all (those the scene needs).
    #[arg(long, value_name = "LIST", default_value = "all", value_parser = term_list)]
    terms: String,
    /// Central finite difference with step H instead of the derivative terms.
    #[arg(long, value_name = "H", value_parser = positive, allow_negative_numbers = true)]
    fd: Option<f64>,
    /// Override a `<default>` of the scene file, like Mitsuba's `-D` (repeatable).
    #[arg(short = 'D', value_name = "NAME=VALUE", value_parser = define)]
    defines: Vec<(String, String)>,
    /// Output EXR; the PNG is written beside it.
    #[arg(short = 'o', value_name = "OUT.exr", default_value = "derivative.exr")]
    out: PathBuf,
    /// Print the relative RMSE against this reference derivative image (e.g. one made with --fd).
    #[arg(long, value_name = "REF.exr")]
    compare: Option<PathBuf>,
    /// Samples per pixel of each pilot batch per term, for --error and --budget.
    #[arg(long, value_name = "N", value_parser = at_least(1u32), default_value_t = AllocationSettings::default().pilot_spp, conflicts_with = "spp")]
    pilot_spp: u32,
    /// Independent pilot batches per term (their spread is each term's variance), for --error and --budget.
    #[arg(long, value_name = "B", value_parser = at_least(2u32), default_value_t = AllocationSettings::default().pilot_batches, conflicts_with = "spp")]
    pilot_batches: u32,
    /// With --error or --budget: the same samples per pixel in every pixel (no adaptive sampling within the interior term).
    #[arg(long, conflicts_with = "spp")]
    uniform_pixels: bool,
    /// With --spp: boundary terms' samples per pixel as a multiple of spp (the primary term takes half) [default: 1].
    #[arg(long, value_name = "S", value_parser = positive, allow_negative_numbers = true, requires = "spp")]
    boundary_scale: Option<f64>,
    /// Replace the scene file's integrator (depth settings kept) [default: the scene file's].
    #[arg(long, value_enum)]
    integrator: Option<Integrator>,
}

fn to_image(w: usize, h: usize, px: &[[f64; 3]]) -> Image {
    Image { width: w, height: h, data: px.iter().map(|p| [p[0] as f32, p[1] as f32, p[2] as f32]).collect() }
}

fn write_colormap(path: &Path, w: usize, h: usize, px: &[[f64; 3]]) -> Result<f64, String> {
    let mean: Vec<f64> = px.iter().map(|p| (p[0] + p[1] + p[2]) / 3.0).collect();
    let scale = robust_scale(mean.iter().copied());
    let bytes: Vec<u8> = mean.iter().flat_map(|&v| diverging(v, scale)).collect();
    image::save_buffer(path, &bytes, w as u32, h as u32, image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(scale)
}

fn run(a: Args) -> Result<(), String> {
    let mut scene = xml::load_file(&a.scene, &a.defines).map_err(|e| e.to_string())?;
    if let Some(kind) = a.integrator {
        scene.set_integrator(kind.into());
    }
    let spec = ParamSpec::parse(&a.param, &scene)?;
    if a.fd.is_none() {
        spec.check_differentiable(&scene)?;
    }
    let spp = a.spp.unwrap_or(scene.sampler.spp).max(1);
    let seed = a.seed.unwrap_or(scene.sampler.seed);
    let (w, h) = (scene.film.width, scene.film.height);
    let start = Instant::now();
    let pixels: Vec<[f64; 3]> = match a.fd {
        Some(step) => {
            let opts = RenderOptions { spp: Some(spp), seed: Some(seed), progress: true, ..Default::default() };
            let plus = render(&spec.perturbed_scene(&scene, step), &opts).image;
            let minus = render(&spec.perturbed_scene(&scene, -step), &opts).image;
            plus.data.iter().zip(&minus.data).map(|(p, m)| std::array::from_fn(|c| (p[c] as f64 - m[c] as f64) / (2.0 * step))).collect()
        }
        None => {
            let (space, index) = spec.space(&scene);
            let ctx = Context::new(&scene, &space, spp, seed);
            let direction = move |j: u32| if index.contains(&j) { 1.0 } else { 0.0 };
            let options = TermOptions::images().with_boundary_scale(a.boundary_scale.unwrap_or(TermOptions::images().boundary_scale));
            let terms = TermRegistry::builtin().parse(&a.terms, &options)?;
            let d = match (a.spp, a.budget) {
                (Some(_), _) => derivative_image(&ctx, &terms, &direction),
                (None, budget) => {
                    let goal = match (budget, a.error) {
                        (Some(seconds), _) => Goal::Seconds(seconds),
                        (None, Some(e)) => Goal::RelativeError(e),
                        (None, None) => AllocationSettings::default().goal,
                    };
                    let settings = AllocationSettings {
                        goal,
                        pilot_spp: a.pilot_spp,
                        pilot_batches: a.pilot_batches,
                        adaptive_pixels: !a.uniform_pixels,
                        ..AllocationSettings::default()
                    };
                    let (d, allocation) = derivative_image_auto(&ctx, &terms, &direction, &settings);
                    eprintln!(
                        "  budget split by a {:.2} s pilot; predicted relative RMSE {:.4}:",
                        allocation.pilot_seconds, allocation.predicted_error
                    );
                    for line in allocation.lines() {
                        eprintln!("    {line}");
                    }
                    d
                }
            };
            for r in &d.reports {
                let state = if r.ran { format!("{:.3} s", r.time.as_secs_f64()) } else { "skipped".into() };
                eprintln!(
                    "  {:<10} {state:<10} {}{}",
                    r.name,
                    r.summary,
                    if r.rejected > 0 { format!(" ({} non-finite samples dropped)", r.rejected) } else { String::new() }
                );
            }
            d.pixels
        }
    };
    let secs = start.elapsed().as_secs_f64();
    write_exr(&to_image(w, h, &pixels), &a.out)?;
    let png = a.out.with_extension("png");
    let scale = write_colormap(&png, w, h, &pixels)?;
    println!(
        "image sum {:.6e}  ({} in {secs:.2} s; colour scale ±{scale:.3e})",
        image_sum(&pixels),
        if a.fd.is_some() { "finite difference" } else { "derivative" }
    );
    println!("wrote {} and {}", a.out.display(), png.display());
    if let Some(reference) = &a.compare {
        let r = isopath_render::image_io::read_exr(reference)?;
        if (r.width, r.height) != (w, h) {
            return Err(format!("{} is {}×{}, not {w}×{h}", reference.display(), r.width, r.height));
        }
        let rpx = r.to_f64();
        println!(
            "relative RMSE against {}: {:.4} (reference image sum {:.6e})",
            reference.display(),
            isopath_estimators::validate::relative_rmse(&pixels, &rpx),
            image_sum(&rpx)
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("derivative: {e}");
            ExitCode::FAILURE
        }
    }
}
