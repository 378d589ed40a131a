//! `optimize [JOB.cfg] [--KEY VALUE]... [--out DIR] [--resume | --fresh]`
//!
//! Multi-view inverse rendering of a grid SDF. With no arguments it runs the built-in job:
//! a sphere of radius 0.3 becomes the Stanford bunny, from 8 views at 96×96 of a diffuse
//! object under a constant environment with a light at each camera. A job file holds
//! `key = value` lines (`#` starts a comment); `representation = neural` optimizes the
//! weights of a neural SDF on top of the initial sphere instead (the `neural_*` keys;
//! docs/reconstruction.md#neural-representation); every key can also be given as a flag
//! `--key value`, which wins over the file. `optimize --help` lists the keys. An unknown
//! key, a value that does not parse and a key the job would not use (e.g. `shape` without
//! `scene`) are refused.
//!
//! As it runs it shows a progress bar with the loss and writes into the output directory
//! (default `out/optimize`): `target_NN.exr` with `views.cfg` (their cameras as `view`
//! lines, ready for a job against images), `targets.png` and `progress.png` (targets
//! above, current renders below), `loss.png`, `checkpoint.ckpt` every `checkpoint_every` iterations, and
//! at the end `result.vol` (Mitsuba grid), `result.obj` (marching tetrahedra) and
//! `summary.txt` (loss, wall time and, when the job has a reference mesh, its metrics:
//! Chamfer distance in both directions, normal consistency, F-score at 0.5% and 1% of
//! the reference's diagonal, connected components, watertightness), with the reference
//! as `target.obj` in the frame of `result.obj` so that anyone can recompute them.
//! A directory with a checkpoint of the same job is resumed (`--fresh` starts over);
//! every file is written to a temporary name and renamed; an output directory that
//! contains one of the job's input files is refused.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use clap::error::ErrorKind;
use clap::parser::ValueSource;
use clap::{ArgMatches, Args, Command, CommandFactory, FromArgMatches, Parser};
use glam::DVec3;
use isopath_estimators::optim::albedo::with_albedo;
use isopath_estimators::optim::checkpoint::Checkpoint;
use isopath_estimators::optim::environment::with_environment;
use isopath_estimators::optim::inverse::{cube_placement, sphere_grid};
use isopath_estimators::optim::views::{up_vector, Studio};
use isopath_estimators::optim::{
    AlbedoSettings, EnvironmentSettings, LearningRate, NeuralOptimizer, NeuralSettings, Optimizer, ParamGroupSettings, Reconstruction,
    Settings, View,
};
use isopath_estimators::spec::{appearance_values, replace_surface, with_appearance_values, ParamSpec};
use isopath_estimators::{TermOptions, TermRegistry};
use isopath_examples::albedo::{albedo_psnr, procedural_albedo, PROCEDURAL_RES};
use isopath_examples::cli::{at_least, define, positive, term_list};
use isopath_examples::cluster::{checksum, Cluster};
use isopath_examples::lighting::{map_relative_rmse, procedural_sky, uniform_map};
use isopath_examples::plot::write_loss_curve;
use isopath_render::camera::PerspectiveCamera;
use isopath_render::emitter::EnvMap;
use isopath_render::image_io::{read_exr, write_exr, write_png};
use isopath_render::math::Transform;
use isopath_render::scene::look_at;
use isopath_render::texture::VolumeTexture;
use isopath_render::{render, xml, Color, Image, RenderOptions, Scene};
use isopath_sdf::{
    grid_surface_mesh, mesh_chamfer, mesh_to_sdf, surface_mesh, surface_metrics, write_vol, GridSdf, ImplicitSurface, MeshToSdfOptions,
    NeuralConfig, NeuralSdf, Sphere, TriMesh, VolGrid, METRIC_POINTS, METRIC_SEED,
};

/// Multi-view inverse rendering of a grid SDF. With no arguments it runs the built-in job
/// (a sphere becomes the Stanford bunny, 8 views at 96×96 in the studio: a constant
/// environment and a light at each camera). Every key of a job file is also a flag
/// `--key value`, which wins over the file.
#[derive(Parser)]
#[command(name = "optimize")]
struct Cli {
    /// Job file of `key = value` lines (`#` starts a comment; keys: the flags below; its paths are relative to its folder).
    #[arg(value_name = "JOB.cfg")]
    job: Option<PathBuf>,
    /// Resume the checkpoint in the output directory; an error if there is none [default: resume a checkpoint of the same job].
    #[arg(long, conflicts_with = "fresh")]
    resume: bool,
    /// Start over even if the output directory holds a checkpoint of the same job.
    #[arg(long)]
    fresh: bool,
    #[command(flatten)]
    keys: Keys,
}

/// The keys of a job: flags on the command line, `key = value` lines in a job file.
#[derive(Args, Clone)]
#[command(rename_all = "snake_case")]
struct Keys {
    /// OBJ of the reference shape; targets are rendered from it [default: data/meshes/bunny.obj when no view has an image].
    #[arg(long, value_name = "FILE.obj")]
    target_mesh: Option<String>,
    /// Mitsuba XML scene holding the optimized shape [default: the studio: constant environment and a light at each camera].
    #[arg(long, value_name = "FILE.xml")]
    scene: Option<String>,
    /// Id of the optimized shape in `scene` (an implicit shape of it).
    #[arg(long, value_name = "ID")]
    shape: Option<String>,
    /// The scene's $parameters, `name=value` separated by spaces (e.g. `res=48 integrator=bdpt`).
    #[arg(long, value_name = "ARGS", value_parser = scene_args)]
    scene_args: Option<::std::vec::Vec<(String, String)>>,
    /// A camera, repeatable: `origin=x,y,z target=x,y,z [up=x,y,z] [fov=deg] [image=FILE.exr|png]` [default: `views` cameras around the object].
    #[arg(long, value_name = "FIELDS", value_parser = view_line)]
    view: Vec<String>,
    /// Number of studio cameras around the object (without `view` lines).
    #[arg(long, value_name = "N", default_value = "8", value_parser = at_least(1usize))]
    views: usize,
    /// Distance of the studio cameras from the grid's centre.
    #[arg(long, value_name = "D", default_value = "2", value_parser = positive)]
    distance: f64,
    /// Horizontal field of view in degrees (of the views without `fov=`).
    #[arg(long, value_name = "DEG", default_value = "40", value_parser = positive)]
    fov: f64,
    /// Studio image width in pixels.
    #[arg(long, value_name = "PX", default_value = "96", value_parser = at_least(1usize))]
    width: usize,
    /// Studio image height in pixels.
    #[arg(long, value_name = "PX", default_value = "96", value_parser = at_least(1usize))]
    height: usize,
    /// Radiance of the studio's constant environment.
    #[arg(long, value_name = "L", default_value = "0.5")]
    environment: f64,
    /// Intensity of the studio's light at each camera.
    #[arg(long, value_name = "I", default_value = "2")]
    headlight: f64,
    /// Diffuse albedo of the object in the studio (r,g,b).
    #[arg(long, value_name = "R,G,B", default_value = "0.7,0.6,0.5", value_parser = vec3)]
    albedo: DVec3,
    /// Maximum path depth in the studio.
    #[arg(long, value_name = "N", default_value = "2")]
    max_depth: i32,
    /// Centre of the optimized grid's cube (x,y,z).
    #[arg(long, value_name = "X,Y,Z", default_value = "0,0,0", value_parser = vec3)]
    grid_center: DVec3,
    /// Half the side of the optimized grid's cube.
    #[arg(long, value_name = "H", default_value = "0.5", value_parser = positive)]
    grid_half: f64,
    /// Longest side of the reference mesh as a fraction of the grid side.
    #[arg(long, value_name = "F", default_value = "0.8", value_parser = positive)]
    fill: f64,
    /// Radius of the initial sphere as a fraction of the grid side.
    #[arg(long, value_name = "R", default_value = "0.3", value_parser = positive)]
    init_radius: f64,
    /// Resolution of the reference mesh's grid, which renders the targets.
    #[arg(long, value_name = "N", default_value = "96", value_parser = at_least(1usize))]
    reference_res: usize,
    /// Iterations in all (a finished run continues when this grows).
    #[arg(long, value_name = "N", default_value = "130")]
    iterations: usize,
    /// Views per iteration.
    #[arg(long, value_name = "N", default_value = "2", value_parser = at_least(1usize))]
    batch: usize,
    /// Samples per pixel of the gradient.
    #[arg(long, value_name = "N", default_value = "4", value_parser = at_least(1u32))]
    spp: u32,
    /// Samples per pixel of the renders the loss compares with the targets.
    #[arg(long, value_name = "N", default_value = "4", value_parser = at_least(1u32))]
    render_spp: u32,
    /// Samples per pixel of the rendered targets.
    #[arg(long, value_name = "N", default_value = "64", value_parser = at_least(1u32))]
    target_spp: u32,
    /// Seed of the random numbers.
    #[arg(long, value_name = "S", default_value = "0")]
    seed: u64,
    /// Coarse-to-fine grid resolutions, `iteration:resolution,...`.
    #[arg(long, value_name = "IT:RES,..", default_value = "0:16,40:32,100:64", value_parser = stages)]
    stages: ::std::vec::Vec<(usize, usize)>,
    /// Learning rate at `lr_reference_res`.
    #[arg(long, value_name = "LR", default_value = "0.04", value_parser = positive)]
    lr: f64,
    /// Learning-rate decay per iteration.
    #[arg(long, value_name = "D", default_value = "0.05")]
    lr_decay: f64,
    /// Grid resolution at which the learning rate is `lr` (it scales with the resolution).
    #[arg(long, value_name = "N", default_value = "32", value_parser = positive)]
    lr_reference_res: f64,
    /// Iterations of learning-rate warm-up.
    #[arg(long, value_name = "N", default_value = "10")]
    warmup: usize,
    /// Gradient clipping norm (inf: none).
    #[arg(long, value_name = "C", default_value = "inf")]
    clip: f64,
    /// Redistance the grid every N iterations (0: never).
    #[arg(long, value_name = "N", default_value = "10")]
    redistance_every: usize,
    /// Voxels kept around the surface when redistancing.
    #[arg(long, value_name = "VOXELS", default_value = "3")]
    redistance_band: f64,
    /// Weight of the Laplacian smoothness term.
    #[arg(long, value_name = "W", default_value = "1e-3")]
    laplacian: f64,
    /// Weight of the eikonal term.
    #[arg(long, value_name = "W", default_value = "0")]
    eikonal: f64,
    /// Smooth the image-loss gradient with a Gaussian of this many voxels before each step (0: off).
    #[arg(long, value_name = "VOXELS", default_value = "1.5")]
    gradient_smoothing: f64,
    /// Margin in voxels of the box the surface is kept in.
    #[arg(long, value_name = "VOXELS", default_value = "1.5")]
    box_margin: f64,
    /// Image-loss pyramid levels (1: plain L2).
    #[arg(long, value_name = "N", default_value = "3", value_parser = at_least(1usize))]
    loss_levels: usize,
    /// Derivative terms, comma-separated: interior, primary, secondary, or all.
    #[arg(long, value_name = "LIST", default_value = "all", value_parser = term_list)]
    terms: String,
    /// Write a checkpoint every N iterations (0: only at the end).
    #[arg(long, value_name = "N", default_value = "20")]
    checkpoint_every: usize,
    /// Write progress.png and loss.png every N iterations (0: only at the end).
    #[arg(long, value_name = "N", default_value = "10")]
    preview_every: usize,
    /// What represents the optimized shape: `grid` (a tricubic grid refined by `stages`) or `neural` (a network on top of the initial sphere; the `neural_*` keys).
    #[arg(long, value_name = "KIND", default_value = "grid", value_parser = ["grid", "neural"])]
    representation: String,
    /// Neural: cells per axis of each feature grid, coarse to fine.
    #[arg(long, value_name = "N,..", default_value = "4,8,16,32", value_parser = size_list)]
    neural_levels: ::std::vec::Vec<usize>,
    /// Neural: features per grid node.
    #[arg(long, value_name = "F", default_value = "2", value_parser = at_least(1usize))]
    neural_features: usize,
    /// Neural: the initial features are uniform in ±this.
    #[arg(long, value_name = "A", default_value = "0.1")]
    neural_feature_init: f64,
    /// Neural: a grid SDF (`.vol`, e.g. the `result.vol` of a grid run) the network is a residual of, in place of the initial sphere [default: the sphere].
    #[arg(long, value_name = "PATH.vol")]
    neural_base: Option<String>,
    /// Neural: widths of the hidden layers.
    #[arg(long, value_name = "W,..", default_value = "32,32", value_parser = size_list)]
    neural_hidden: ::std::vec::Vec<usize>,
    /// Neural: softplus sharpness of the hidden layers.
    #[arg(long, value_name = "B", default_value = "8", value_parser = positive)]
    neural_beta: f64,
    /// Neural: learning rate of the MLP's weights (decays with `lr_decay`).
    #[arg(long, value_name = "LR", default_value = "5e-3", value_parser = positive)]
    neural_lr: f64,
    /// Neural: learning rate of the feature grids relative to `neural_lr`.
    #[arg(long, value_name = "S", default_value = "4", value_parser = positive)]
    neural_feature_lr: f64,
    /// Neural: weight of the eikonal regularizer mean((|∇φ| − 1)²) over random points of the grid box.
    #[arg(long, value_name = "W", default_value = "0.1")]
    neural_eikonal: f64,
    /// Neural: random points of the eikonal term per iteration.
    #[arg(long, value_name = "N", default_value = "512")]
    neural_eikonal_points: usize,
    /// Optimize a volumetric albedo (an RGB grid on the shape grid's cube, at its resolution) jointly with the shape, starting from the studio's `albedo` (or the scene BSDF's reflectance where it is constant).
    #[arg(long, value_name = "BOOL", default_value = "false", action = clap::ArgAction::Set)]
    optimize_albedo: bool,
    /// Learning rate of the albedo grid (with the schedule's decay and warm-up, not rescaled by resolution).
    #[arg(long, value_name = "LR", default_value = "0.03", value_parser = positive)]
    albedo_lr: f64,
    /// The reference's albedo when targets are rendered: `uniform` (the studio's `albedo` or the scene's BSDF) or `procedural` (smooth RGB bands over the grid cube).
    #[arg(long, value_name = "KIND", default_value = "uniform", value_parser = ["uniform", "procedural"])]
    target_albedo: String,
    /// Estimate the environment lighting (the texels of an environment map) jointly with the shape; the studio's constant environment becomes a uniform map of `environment_res` (a scene file needs an `envmap`).
    #[arg(long, value_name = "BOOL", default_value = "false", action = clap::ArgAction::Set)]
    optimize_environment: bool,
    /// Learning rate of the environment map's texels (with the schedule's decay and warm-up).
    #[arg(long, value_name = "LR", default_value = "0.5", value_parser = positive)]
    environment_lr: f64,
    /// The studio's lighting when targets are rendered: `uniform` (the constant `environment`) or `procedural` (a sky with a sun, as an environment map of `environment_res`).
    #[arg(long, value_name = "KIND", default_value = "uniform", value_parser = ["uniform", "procedural"])]
    target_environment: String,
    /// Width and height of the studio's environment maps (`target_environment = procedural`, `optimize_environment`).
    #[arg(long, value_name = "W,H", default_value = "16,8", value_parser = size_list)]
    environment_res: ::std::vec::Vec<usize>,
    /// Appearance parameters of the scene file optimized with the shape, `;`-separated: `NAME [lr=X] [min=A] [max=B] [start=V]` with NAME as the derivative tool takes it (`albedo:ID`, `specular:ID`, `roughness:ID`, `emitter:ID`); targets are rendered at the scene's values, the optimization starts from `start` (every value; default: the scene's) [default lr 0.05; box: [0, 1] for reflectances, [0.001, 1] for a roughness, [0, ∞) for an emission].
    #[arg(long, value_name = "LIST")]
    optimize_params: Option<String>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/optimize")]
    out: String,
}

/// `x,y,z`.
fn vec3(s: &str) -> Result<DVec3, String> {
    parse_vec3(s).ok_or_else(|| format!("expected x,y,z, got '{s}'"))
}

/// `iteration:resolution,...`.
fn stages(s: &str) -> Result<Vec<(usize, usize)>, String> {
    s.split(',')
        .map(|st| {
            let (a, b) = st.trim().split_once(':')?;
            Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| format!("expected iteration:resolution,..., got '{s}'"))
}

/// Positive integers separated by commas.
fn size_list(s: &str) -> Result<Vec<usize>, String> {
    s.split(',')
        .map(|v| v.trim().parse::<usize>().ok().filter(|&n| n > 0))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| format!("expected positive integers separated by commas, got '{s}'"))
}

/// `name=value` pairs separated by spaces.
fn scene_args(s: &str) -> Result<Vec<(String, String)>, String> {
    s.split_whitespace().map(define).collect()
}

/// A `view` line whose fields parse (its image path is resolved later).
fn view_line(s: &str) -> Result<String, String> {
    parse_view(s, |v| PathBuf::from(v))?;
    Ok(s.to_string())
}

const DEFAULT_MESH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/meshes/bunny.obj");

/// The job: every key's text (defaults filled in), the same parsed, the `view` lines,
/// and the run flags.
struct Job {
    keys: BTreeMap<String, String>,
    k: Keys,
    views: Vec<String>,
    file: Option<PathBuf>,
    /// Keys whose value came from the job file (their paths are relative to its folder;
    /// paths given as flags are relative to the working directory).
    from_file: BTreeSet<String>,
    resume: Option<bool>,
}

fn parse_kv(line: &str) -> Option<(String, String)> {
    let line = line.split('#').next().unwrap_or("").trim();
    if line.is_empty() {
        return None;
    }
    let (k, v) = line.split_once('=').map(|(k, v)| (k.trim(), v.trim())).unwrap_or((line, ""));
    Some((k.to_string(), v.to_string()))
}

/// The command that parses the keys alone (a job file's lines, the merged job).
fn keys_command() -> Command {
    hyphen_values(Keys::augment_args(Command::new("optimize")))
}

/// `cmd` with every flag's value allowed to start with `-` (`--max_depth -1`,
/// `--grid_center -0.5,0,0`), as in a job file.
fn hyphen_values(cmd: Command) -> Command {
    cmd.mut_args(|a| if a.get_long().is_some() && a.get_action().takes_values() { a.allow_hyphen_values(true) } else { a })
}

/// The first line of a clap error, without its `error: ` prefix.
fn clap_message(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let line = text.lines().next().unwrap_or_default();
    line.strip_prefix("error: ").unwrap_or(line).to_string()
}

/// Exit with a usage error of kind `kind`.
fn fail(kind: ErrorKind, msg: String) -> ! {
    hyphen_values(Cli::command()).error(kind, msg).exit()
}

/// Parse the command line and the job file it names, or exit with a usage error.
fn parse_args() -> Job {
    let matches = hyphen_values(Cli::command()).get_matches();
    let file = matches.get_one::<PathBuf>("job").cloned();
    let resume = if matches.get_flag("resume") {
        Some(true)
    } else if matches.get_flag("fresh") {
        Some(false)
    } else {
        None
    };
    let names: Vec<String> = keys_command().get_arguments().filter_map(|a| a.get_long()).map(str::to_string).collect();
    let defaults = keys_command().get_matches_from(["optimize"]);
    let raw =
        |m: &ArgMatches, k: &str| -> Vec<String> { m.get_raw(k).into_iter().flatten().map(|v| v.to_string_lossy().into_owned()).collect() };
    let mut keys: BTreeMap<String, String> =
        names.iter().filter(|k| *k != "view").map(|k| (k.clone(), raw(&defaults, k).pop().unwrap_or_default())).collect();
    let mut given = BTreeSet::new();
    let mut from_file = BTreeSet::new();
    let mut views = Vec::new();
    if let Some(f) = &file {
        let text = std::fs::read_to_string(f).unwrap_or_else(|e| fail(ErrorKind::Io, format!("cannot read {}: {e}", f.display())));
        for (n, line) in text.lines().enumerate() {
            let Some((k, v)) = parse_kv(line) else { continue };
            let at = format!("{}:{}", f.display(), n + 1);
            if !names.contains(&k) {
                fail(ErrorKind::UnknownArgument, format!("{at}: unknown key '{k}' (accepted keys: {})", names.join(", ")));
            }
            if let Err(e) = keys_command().try_get_matches_from(["optimize".to_string(), format!("--{k}={v}")]) {
                fail(ErrorKind::ValueValidation, format!("{at}: {k} = {v}: {}", clap_message(&e)));
            }
            given.insert(k.clone());
            from_file.insert(k.clone());
            if k == "view" {
                views.push(v);
            } else {
                keys.insert(k, v);
            }
        }
    }
    for k in &names {
        if matches.value_source(k) != Some(ValueSource::CommandLine) {
            continue;
        }
        given.insert(k.clone());
        from_file.remove(k);
        if k == "view" {
            // Views on the command line replace those of the file.
            views = raw(&matches, k);
        } else {
            keys.insert(k.clone(), raw(&matches, k).pop().unwrap_or_default());
        }
    }
    let mut argv = vec!["optimize".to_string()];
    argv.extend(keys.iter().filter(|(_, v)| !v.is_empty()).map(|(k, v)| format!("--{k}={v}")));
    argv.extend(views.iter().map(|v| format!("--view={v}")));
    let k = keys_command()
        .try_get_matches_from(argv)
        .and_then(|m| Keys::from_arg_matches(&m))
        .unwrap_or_else(|e| fail(ErrorKind::ValueValidation, clap_message(&e)));
    let job = Job { keys, k, views, file, from_file, resume };
    if let Err(e) = job.refuse_unused(&given) {
        fail(ErrorKind::ArgumentConflict, e);
    }
    job
}

impl Job {
    fn get(&self, k: &str) -> &str {
        &self.keys[k]
    }
    fn path(&self, k: &str) -> Option<PathBuf> {
        let v = self.get(k);
        (!v.is_empty()).then(|| self.relative(k, v))
    }
    /// Paths in a job file are relative to the file's folder, those of flags to the
    /// working directory.
    fn relative(&self, key: &str, v: &str) -> PathBuf {
        match self.file.as_ref().and_then(|f| f.parent()) {
            Some(dir) if Path::new(v).is_relative() && self.from_file.contains(key) => dir.join(v),
            _ => PathBuf::from(v),
        }
    }
    /// An error naming the first key in `given` that this job would not use, and why.
    fn refuse_unused(&self, given: &BTreeSet<String>) -> Result<(), String> {
        let has = |k: &str| !self.get(k).is_empty();
        let fields: Vec<Vec<&str>> =
            self.views.iter().map(|l| l.split_whitespace().filter_map(|p| p.split_once('=').map(|f| f.0)).collect()).collect();
        let every_view = |field: &str| !fields.is_empty() && fields.iter().all(|f| f.contains(&field));
        let images = every_view("image");
        let neural = self.get("representation") == "neural";
        let albedo = self.get("optimize_albedo") == "true";
        let lighting = self.get("optimize_environment") == "true";
        let env_map = lighting || self.get("target_environment") == "procedural";
        let rules: [(&[&str], bool, &str); 16] = [
            (&["optimize_params"], !has("scene"), "has no effect without `scene`: it names parameters of the scene file (the studio's have no ids)"),
            (&["environment_lr"], !lighting, "has no effect without optimize_environment = true"),
            (&["optimize_environment"], neural && lighting, "is not available with representation = neural (the environment is estimated with a grid shape)"),
            (&["target_environment"], images || has("scene"), "has no effect: it sets the studio's lighting for rendered targets (a scene file brings its own, and views with image= render none)"),
            (&["environment_res"], !env_map || has("scene"), "has no effect: it sizes the studio's environment map (with target_environment = procedural or optimize_environment, without a scene file)"),
            (&["albedo_lr"], !albedo, "has no effect without optimize_albedo = true"),
            (&["optimize_albedo"], neural && albedo, "is not available with representation = neural (an albedo grid is optimized with a grid shape)"),
            (&["target_albedo"], images, "has no effect: every `view` line has an image=, so no target is rendered"),
            (&["neural_levels", "neural_features", "neural_feature_init", "neural_base", "neural_hidden", "neural_beta", "neural_lr", "neural_feature_lr", "neural_eikonal", "neural_eikonal_points"], !neural, "has no effect with representation = grid (the neural_* keys shape a network: set representation = neural)"),
            (&["stages", "lr", "lr_reference_res", "redistance_every", "redistance_band", "laplacian", "eikonal", "gradient_smoothing", "box_margin"], neural, "has no effect with representation = neural (it steers the grid; the network's keys are neural_*)"),
            (&["shape", "scene_args"], !has("scene"), "has no effect without `scene`: the built-in studio's one shape is the optimized grid (set scene = FILE.xml; shape is then the id of one of its implicit shapes)"),
            (&["width", "height", "environment", "headlight", "albedo", "max_depth"], has("scene"), "has no effect with `scene`: the scene file sets the film, lights, materials and depth (this key is the built-in studio's)"),
            (&["views", "distance"], !self.views.is_empty(), "has no effect with `view` lines: they place the cameras"),
            (&["fov"], every_view("fov"), "has no effect: every `view` line sets its own fov="),
            (&["target_spp", "reference_res"], images, "has no effect: every `view` line has an image=, so no target is rendered"),
            (&["fill"], images && !has("target_mesh"), "has no effect: there is no target_mesh to place (every `view` line has an image=)"),
        ];
        for (keys, unused, why) in rules {
            if let Some(k) = keys.iter().find(|k| unused && given.contains(**k)) {
                return Err(format!("{k} = {} {why}", self.get(k)));
            }
        }
        Ok(())
    }
    /// The job as text: every key and view, so that a checkpoint is only resumed by the
    /// job that wrote it (excluded: the output directory, how often files are written, and
    /// the iteration count, which may grow to continue a finished run).
    fn fingerprint(&self) -> String {
        let mut s: String = self
            .keys
            .iter()
            .filter(|(k, _)| !matches!(k.as_str(), "out" | "checkpoint_every" | "preview_every" | "iterations"))
            .map(|(k, v)| format!("{k} = {v}\n"))
            .collect();
        for v in &self.views {
            s += &format!("view = {v}\n");
        }
        s
    }
    /// What a neural SDF is a residual of: the grid of `neural_base`, or the initial sphere.
    fn neural_base(&self) -> Result<Arc<dyn ImplicitSurface>, String> {
        let k = &self.k;
        Ok(match self.path("neural_base") {
            Some(p) => {
                let vol = isopath_sdf::read_vol(&p).map_err(|e| format!("neural_base: {}: {e}", p.display()))?;
                Arc::new(vol.to_grid(isopath_sdf::Interp::Cubic).map_err(|e| format!("neural_base: {}: {e}", p.display()))?)
            }
            None => Arc::new(Sphere::new(k.grid_center, k.init_radius * 2.0 * k.grid_half)),
        })
    }
    /// The network and its settings when the job optimizes a neural SDF.
    fn neural(&self) -> Result<Option<(NeuralConfig, NeuralSettings)>, String> {
        let k = &self.k;
        if k.representation != "neural" {
            return Ok(None);
        }
        let config = NeuralConfig {
            levels: k.neural_levels.clone(),
            features: k.neural_features,
            hidden: k.neural_hidden.clone(),
            beta: k.neural_beta,
            feature_init: k.neural_feature_init,
            seed: k.seed ^ 0x6e65_7572,
            ..NeuralConfig::default()
        };
        config.check()?;
        let settings = NeuralSettings {
            lr: k.neural_lr,
            feature_lr_scale: k.neural_feature_lr,
            eikonal: k.neural_eikonal,
            eikonal_points: k.neural_eikonal_points,
        };
        settings.validate()?;
        Ok(Some((config, settings)))
    }

    fn settings(&self) -> Result<Settings, String> {
        let k = &self.k;
        let s = Settings {
            iterations: k.iterations,
            batch: k.batch,
            spp: k.spp,
            render_spp: k.render_spp,
            seed: k.seed,
            stages: k.stages.clone(),
            lr: LearningRate { base: k.lr, decay: k.lr_decay, reference_res: k.lr_reference_res },
            warmup: k.warmup,
            redistance_every: k.redistance_every,
            redistance_band: k.redistance_band,
            laplacian: k.laplacian,
            eikonal: k.eikonal,
            gradient_smoothing: k.gradient_smoothing,
            terms: TermRegistry::builtin().parse(&k.terms, &TermOptions::gradients())?,
            clip: k.clip,
            box_margin_voxels: k.box_margin,
            loss_levels: k.loss_levels,
            albedo: k.optimize_albedo.then(|| {
                let start = if self.path("scene").is_some() { DVec3::splat(0.5) } else { k.albedo.clamp(DVec3::ZERO, DVec3::ONE) };
                AlbedoSettings { lr: k.albedo_lr, initial: Color::new(start.x, start.y, start.z) }
            }),
            environment: k.optimize_environment.then_some(EnvironmentSettings { lr: k.environment_lr }),
            params: Vec::new(),
        };
        s.validate()?;
        Ok(s)
    }
}

fn parse_vec3(s: &str) -> Option<DVec3> {
    let v: Vec<f64> = s.split(',').map(|x| x.trim().parse().ok()).collect::<Option<_>>()?;
    (v.len() == 3).then(|| DVec3::new(v[0], v[1], v[2]))
}

/// One `view` line: camera placement and an optional target image.
struct CameraLine {
    origin: DVec3,
    target: DVec3,
    up: Option<DVec3>,
    fov: Option<f64>,
    image: Option<PathBuf>,
}

/// A `view` line, its `image=` path resolved by `path`.
fn parse_view(line: &str, path: impl Fn(&str) -> PathBuf) -> Result<CameraLine, String> {
    let bad = |m: String| format!("view '{line}': {m}");
    let (mut origin, mut target, mut up, mut fov, mut image) = (None, None, None, None, None);
    for part in line.split_whitespace() {
        let (k, v) = part.split_once('=').ok_or_else(|| bad(format!("expected key=value, got '{part}'")))?;
        let vec = || parse_vec3(v).ok_or_else(|| bad(format!("{k}: expected x,y,z")));
        match k {
            "origin" => origin = Some(vec()?),
            "target" => target = Some(vec()?),
            "up" => up = Some(vec()?),
            "fov" => fov = Some(v.parse::<f64>().map_err(|_| bad("fov: expected degrees".into()))?),
            "image" => image = Some(path(v)),
            other => return Err(bad(format!("unknown field '{other}' (origin, target, up, fov, image)"))),
        }
    }
    Ok(CameraLine {
        origin: origin.ok_or_else(|| bad("no origin".into()))?,
        target: target.ok_or_else(|| bad("no target".into()))?,
        up,
        fov,
        image,
    })
}

/// Read a target image: EXR as linear RGB, PNG decoded from sRGB.
fn read_target(path: &Path) -> Result<Image, String> {
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("exr") => read_exr(path),
        Some("png") => {
            let img = image::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?.to_rgb32f();
            let lin = |c: f32| if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) };
            Ok(Image { width: img.width() as usize, height: img.height() as usize, data: img.pixels().map(|p| p.0.map(lin)).collect() })
        }
        _ => Err(format!("{}: target images must be .exr or .png", path.display())),
    }
}

/// What the job optimizes against.
struct Problem {
    views: Vec<View>,
    shape: usize,
    initial: GridSdf,
    /// The reference mesh (placed in the grid), when known.
    reference: Option<TriMesh>,
    inputs: Vec<PathBuf>,
    /// (origin, target, up, fov) of every view.
    cameras: Vec<Camera>,
    /// The reference's albedo grid (`target_albedo = procedural`).
    reference_albedo: Option<Arc<VolumeTexture>>,
    /// The targets' environment map (`target_environment = procedural`).
    reference_environment: Option<EnvMap>,
}

/// (origin, target, up, horizontal fov in degrees) of a view.
type Camera = (DVec3, DVec3, Option<DVec3>, f64);

fn fmt3(v: DVec3) -> String {
    format!("{},{},{}", v.x, v.y, v.z)
}

fn build_problem(job: &Job, settings: &Settings) -> Result<Problem, String> {
    let center = job.k.grid_center;
    let half = job.k.grid_half;
    let placement = cube_placement(center, half);
    let initial = sphere_grid(settings.resolution_at(0), placement, job.k.init_radius * 2.0 * half);
    let cameras = job.views.iter().map(|l| parse_view(l, |v| job.relative("view", v))).collect::<Result<Vec<_>, _>>()?;
    let with_images = cameras.iter().filter(|c| c.image.is_some()).count();
    if with_images != 0 && with_images != cameras.len() {
        return Err("either every view has an image= or none has".into());
    }
    let mut inputs: Vec<PathBuf> = job.file.iter().cloned().collect();
    inputs.extend(cameras.iter().filter_map(|c| c.image.clone()));
    inputs.extend(job.path("neural_base"));
    let mesh_path = job.path("target_mesh").or_else(|| (with_images == 0).then(|| PathBuf::from(DEFAULT_MESH)));
    let reference = match &mesh_path {
        Some(p) => {
            inputs.push(p.clone());
            let m = TriMesh::load_obj(p).map_err(|e| format!("{}: {e}", p.display()))?;
            let cube = isopath_sdf::Aabb::cube(center, half);
            Some(m.normalized_into(&cube, job.k.fill))
        }
        None => None,
    };
    let fov_default = job.k.fov;
    let (w, h) = (job.k.width, job.k.height);
    let albedo = job.k.albedo;
    let studio = Studio {
        views: job.k.views,
        center,
        distance: job.k.distance,
        fov: fov_default,
        size: (w, h),
        albedo: Color::new(albedo.x, albedo.y, albedo.z),
        environment: job.k.environment,
        headlight: job.k.headlight,
        max_depth: job.k.max_depth,
    };
    if studio.views == 0 && cameras.is_empty() {
        return Err("no views".into());
    }
    // The scene of each view, for a given surface of the optimized shape.
    let base: Option<(Scene, usize)> = match job.path("scene") {
        Some(p) => {
            inputs.push(p.clone());
            let s = xml::load_file(&p, job.k.scene_args.as_deref().unwrap_or_default()).map_err(|e| e.to_string())?;
            let id = job.get("shape");
            let shape = s.shapes.iter().position(|sh| !id.is_empty() && sh.name == id).ok_or_else(|| {
                let ids: Vec<&str> = s.shapes.iter().filter(|sh| sh.implicit().is_some()).map(|sh| sh.name.as_str()).collect();
                format!("shape: {} has no shape with id '{id}' (its implicit shapes: {})", p.display(), ids.join(", "))
            })?;
            if s.shapes[shape].implicit().is_none() {
                return Err(format!("shape '{id}' is not an implicit surface"));
            }
            Some((s, shape))
        }
        None => None,
    };
    // The studio's lighting as environment maps: the one the targets see and the one the
    // views start from (estimated when optimize_environment).
    let [env_w, env_h] = match job.k.environment_res.as_slice() {
        [w, h] if *w >= 2 && *h >= 2 => [*w, *h],
        _ => return Err("environment_res: expected W,H, each at least 2".into()),
    };
    let studio_maps = base.is_none() && (job.k.optimize_environment || job.get("target_environment") == "procedural");
    let start_map = studio_maps.then(|| uniform_map(env_w, env_h, job.k.environment));
    let target_map = (base.is_none() && job.get("target_environment") == "procedural")
        .then(|| EnvMap::new(env_w, env_h, procedural_sky(env_w, env_h), Transform::IDENTITY, 1.0));
    let eyes: Vec<Camera> = if cameras.is_empty() {
        studio.eyes().into_iter().map(|e| (e, center, None, fov_default)).collect()
    } else {
        cameras.iter().map(|c| (c.origin, c.target, c.up, c.fov.unwrap_or(fov_default))).collect()
    };
    let scene_for = |v: usize, surface: Arc<dyn ImplicitSurface>| -> Result<Scene, String> {
        let (eye, target, up, fov) = eyes[v];
        match &base {
            None => {
                let mut st = studio.clone();
                st.center = target;
                st.fov = fov;
                let scene = st.scene_at(eye, surface);
                Ok(match &start_map {
                    Some(m) => with_environment(scene, m),
                    None => scene,
                })
            }
            Some((scene, shape)) => {
                let mut s = replace_surface(scene, *shape, surface);
                let t = look_at(eye, target, up.unwrap_or_else(|| up_vector(eye, target)))
                    .ok_or_else(|| format!("view {v}: degenerate camera"))?;
                let (near, far) = (s.camera.near_clip, s.camera.far_clip);
                s.camera = PerspectiveCamera::new(t, fov, isopath_render::camera::FovAxis::X, s.film.aspect());
                (s.camera.near_clip, s.camera.far_clip) = (near, far);
                Ok(s)
            }
        }
    };
    let shape = base.as_ref().map(|b| b.1).unwrap_or(0);
    let start: Arc<dyn ImplicitSurface> = Arc::new(initial.clone());
    let target_spp = job.k.target_spp;
    let reference_grid: Option<Arc<dyn ImplicitSurface>> = match &reference {
        Some(m) if with_images == 0 => {
            let n = job.k.reference_res;
            Some(Arc::new(mesh_to_sdf(m, placement, &MeshToSdfOptions::cubic(n))))
        }
        _ => None,
    };
    let reference_albedo = (job.get("target_albedo") == "procedural").then(|| Arc::new(procedural_albedo(placement, PROCEDURAL_RES)));
    let mut views = Vec::new();
    for (v, cam) in (0..eyes.len()).zip(cameras.iter().map(Some).chain(std::iter::repeat(None))) {
        let scene = scene_for(v, start.clone())?;
        let target = match (cam.and_then(|c| c.image.as_ref()), &reference_grid) {
            (Some(p), _) => read_target(p)?,
            (None, Some(r)) => {
                let seed = isopath_estimators::optim::inverse::stream_seed(settings.seed, usize::MAX - 1, v, 3);
                let mut reference = match &reference_albedo {
                    Some(a) => with_albedo(scene_for(v, r.clone())?, shape, a).map_err(|e| format!("target_albedo: {e}"))?,
                    None => scene_for(v, r.clone())?,
                };
                if let Some(m) = &target_map {
                    reference = with_environment(reference, m);
                }
                render(&reference, &RenderOptions { spp: Some(target_spp), seed: Some(seed), ..Default::default() }).image
            }
            (None, None) => return Err("no target: give target_mesh or an image= for every view".into()),
        };
        views.push(View { scene, target });
    }
    if let Some(w) = views.first().and_then(|v| isopath_estimators::spec::delta_lobe_blind_spot(&v.scene)) {
        eprintln!("optimize: warning: {w}");
    }
    Ok(Problem { views, shape, initial, reference, inputs, cameras: eyes, reference_albedo, reference_environment: target_map })
}

/// The groups of `optimize_params` (`NAME [lr=X] [min=A] [max=B] [start=V]; …`), with
/// each `start` applied to every view's scene (the targets keep the scene's values).
fn named_groups(list: &str, views: &mut [View]) -> Result<Vec<ParamGroupSettings>, String> {
    let mut out = Vec::new();
    for entry in list.split(';').map(str::trim).filter(|e| !e.is_empty()) {
        let mut fields = entry.split_whitespace();
        let name = fields.next().expect("a non-empty entry");
        let mut g = ParamGroupSettings::new(name, 0.05, &views[0].scene)?;
        let mut start = None;
        for f in fields {
            let (k, v) = f.split_once('=').ok_or_else(|| format!("{name}: '{f}' is not KEY=VALUE (lr, min, max, start)"))?;
            let x: f64 = v.parse().map_err(|_| format!("{name}: {k}={v} is not a number"))?;
            match k {
                "lr" if x > 0.0 && x.is_finite() => g.lr = x,
                "min" => g.min = x,
                "max" => g.max = x,
                "start" if x.is_finite() => start = Some(x),
                "lr" | "start" => return Err(format!("{name}: {k}={v} is not valid")),
                _ => return Err(format!("{name}: unknown field '{k}' (lr, min, max, start)")),
            }
        }
        if !(g.min <= g.max) {
            return Err(format!("{name}: min {} is above max {}", g.min, g.max));
        }
        if let Some(x) = start {
            let Ok(ParamSpec::Appearance(a)) = ParamSpec::parse(name, &views[0].scene) else {
                unreachable!("checked by ParamGroupSettings::new")
            };
            let len = appearance_values(&views[0].scene, a.kind).len();
            for v in views.iter_mut() {
                v.scene = with_appearance_values(&v.scene, a.kind, &vec![x.clamp(g.min, g.max); len])?;
            }
        }
        out.push(g);
    }
    Ok(out)
}

/// Write through a temporary file in the same folder, then rename over `path`.
fn atomic(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    let name = path.file_name().and_then(|n| n.to_str()).ok_or("bad output name")?;
    let tmp = path.with_file_name(format!(".partial.{name}"));
    write(&tmp)?;
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))
}

/// [`atomic`] on rank 0, which alone writes outputs; nothing elsewhere.
fn output(root: bool, path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    if root {
        atomic(path, write)
    } else {
        Ok(())
    }
}

/// Images side by side in one row each: `rows[r][c]`, all the same size.
fn montage(rows: &[Vec<Image>]) -> Image {
    let (w, h) = (rows[0][0].width, rows[0][0].height);
    let cols = rows.iter().map(|r| r.len()).max().unwrap_or(1);
    let mut out = Image::new(w * cols, h * rows.len());
    for (r, row) in rows.iter().enumerate() {
        for (c, img) in row.iter().enumerate() {
            for y in 0..h {
                for x in 0..w {
                    out.data[(r * h + y) * w * cols + c * w + x] = img.data[y * w + x];
                }
            }
        }
    }
    out
}

/// Under MPI, the ranks compare parameter checksums this often (and at the end).
const CHECKSUM_EVERY: usize = 10;

fn chamfer(s: &dyn ImplicitSurface, reference: &TriMesh) -> f64 {
    let m = surface_mesh(s);
    if m.triangles.is_empty() {
        return f64::INFINITY;
    }
    mesh_chamfer(&m, reference, METRIC_POINTS, METRIC_SEED)
}

fn run(job: Job, cluster: &Cluster) -> Result<(), String> {
    let t0 = Instant::now();
    let root = cluster.is_root();
    let mut settings = job.settings()?;
    // Read before the targets are rendered, so that a bad file is refused at once.
    let neural_base = job.neural_base()?;
    let out = job.path("out").ok_or("out: no output directory given")?;
    let checkpoint_every = job.k.checkpoint_every;
    let preview_every = job.k.preview_every;
    if root {
        eprintln!(
            "optimize: preparing views and targets…{}",
            if cluster.size() > 1 { format!(" ({} ranks)", cluster.size()) } else { String::new() }
        );
    }
    let mut problem = build_problem(&job, &settings)?;
    let truth_scene = problem.views[0].scene.clone();
    settings.params = match job.k.optimize_params.as_deref() {
        Some(list) => named_groups(list, &mut problem.views).map_err(|e| format!("optimize_params: {e}"))?,
        None => Vec::new(),
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let out_abs = out.canonicalize().map_err(|e| format!("{}: {e}", out.display()))?;
    for input in &problem.inputs {
        if let Ok(p) = input.canonicalize() {
            if p.starts_with(&out_abs) {
                return Err(format!("the output directory {} contains the input {}: choose another --out", out.display(), input.display()));
            }
        }
    }
    let ckpt_path = out.join("checkpoint.ckpt");
    let job_path = out.join("job.txt");
    let fingerprint = job.fingerprint();
    let resume = match job.resume {
        Some(false) => false,
        _ if ckpt_path.exists() => {
            let old = std::fs::read_to_string(&job_path).unwrap_or_default();
            if old != fingerprint {
                return Err(format!("{} holds a checkpoint of another job (see its job.txt): use --fresh or another --out", out.display()));
            }
            true
        }
        Some(true) => return Err(format!("--resume: no checkpoint in {}", out.display())),
        None => false,
    };
    // Every rank has decided before rank 0 writes anything.
    cluster.barrier();
    let neural = job.neural()?;
    // A network starts as its base (a sphere's initial Chamfer is that of the sphere grid).
    let start: &dyn ImplicitSurface = match neural_base.as_grid() {
        Some(base) if neural.is_some() => base,
        _ => &problem.initial,
    };
    let initial_chamfer = problem.reference.as_ref().filter(|_| root).map(|r| chamfer(start, r));
    // A fresh optimization of this job, or one resumed from `ckpt`.
    let make = |views: Vec<View>, ckpt: Option<Checkpoint>| -> Result<Box<dyn Reconstruction>, String> {
        Ok(match &neural {
            None => match ckpt {
                Some(ck) => Box::new(Optimizer::resume(views, problem.shape, settings.clone(), ck)?),
                None => Box::new(Optimizer::new(views, problem.shape, problem.initial.clone(), settings.clone())?),
            },
            Some((config, ns)) => {
                let net = NeuralSdf::new(isopath_sdf::Aabb::cube(job.k.grid_center, job.k.grid_half), neural_base.clone(), config.clone())?;
                match ckpt {
                    Some(ck) => Box::new(NeuralOptimizer::resume(views, problem.shape, net, settings.clone(), ns.clone(), ck)?),
                    None => Box::new(NeuralOptimizer::new(views, problem.shape, net, settings.clone(), ns.clone())?),
                }
            }
        })
    };
    let initial_loss = if root { make(problem.views.clone(), None)?.full_loss(16) } else { f64::NAN };
    let mut opt = if resume {
        let ck = Checkpoint::load(&ckpt_path).map_err(|e| format!("{}: {e}", ckpt_path.display()))?;
        if root {
            eprintln!("optimize: resuming from iteration {} ({})", ck.iteration, ckpt_path.display());
        }
        make(problem.views.clone(), Some(ck))?
    } else {
        output(root, &job_path, |p| std::fs::write(p, &fingerprint).map_err(|e| e.to_string()))?;
        make(problem.views.clone(), None)?
    };
    let targets: Vec<Image> = opt.views().iter().map(|v| v.target.clone()).collect();
    // The targets as EXR and their cameras as `view` lines: a job file fragment that
    // optimizes against these images (with `image=`) reproduces this job's views.
    let mut lines = String::from("# view lines of this job's cameras and targets\n");
    for (v, (img, cam)) in targets.iter().zip(&problem.cameras).enumerate() {
        let name = format!("target_{v:02}.exr");
        output(root, &out.join(&name), |p| write_exr(img, p))?;
        let up = cam.2.map(|u| format!(" up={}", fmt3(u))).unwrap_or_default();
        lines += &format!("view = origin={} target={}{up} fov={} image={name}\n", fmt3(cam.0), fmt3(cam.1), cam.3);
    }
    output(root, &out.join("views.cfg"), |p| std::fs::write(p, &lines).map_err(|e| e.to_string()))?;
    output(root, &out.join("targets.png"), |p| write_png(&montage(std::slice::from_ref(&targets)), p))?;
    let job_name = job.file.as_ref().and_then(|f| f.file_name()).map_or("built-in job".into(), |f| f.to_string_lossy().into_owned());
    let loss_title = format!("optimize {job_name}: image loss per iteration ({} of {} views)", settings.batch, opt.views().len());
    let loss_label =
        if settings.loss_levels > 1 { format!("{}-level pyramid L2 loss", settings.loss_levels) } else { "L2 image loss".into() };
    let preview = |opt: &dyn Reconstruction| -> Result<(), String> {
        if !root {
            return Ok(());
        }
        let current: Vec<Image> = opt.render_views(16).into_iter().map(|r| r.0).collect();
        atomic(&out.join("progress.png"), |p| write_png(&montage(&[targets.clone(), current]), p))?;
        if !opt.losses().is_empty() {
            atomic(&out.join("loss.png"), |p| {
                write_loss_curve(p, &loss_title, &loss_label, opt.losses(), if neural.is_some() { &[] } else { &settings.stages })
                    .map_err(|e| e.to_string())
            })?;
        }
        Ok(())
    };
    let save = |opt: &dyn Reconstruction| output(root, &ckpt_path, |p| opt.checkpoint().save(p).map_err(|e| e.to_string()));
    let bar = if root { indicatif::ProgressBar::new(settings.iterations as u64) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} [{elapsed_precise} < {eta_precise}] {msg}")
            .map_err(|e| e.to_string())?,
    );
    bar.set_position(opt.iteration() as u64);
    let loop_start = Instant::now();
    let first = opt.iteration();
    while !opt.done() {
        let r = opt.step_shared(cluster)?;
        if cluster.size() > 1 && (opt.iteration() % CHECKSUM_EVERY == 0 || opt.done()) {
            let sums = cluster.all_gather(checksum(opt.params()));
            if sums.iter().any(|&c| c != sums[0]) {
                return Err(format!("the ranks' parameters differ after iteration {} (checksums {sums:x?})", opt.iteration()));
            }
        }
        bar.set_position(opt.iteration() as u64);
        bar.set_message(format!(
            "loss {:.3e}  {}  lr {:.2e}{}",
            r.loss,
            opt.describe(),
            r.lr,
            if r.rejected > 0 { format!("  ({} non-finite samples dropped)", r.rejected) } else { String::new() }
        ));
        if preview_every > 0 && (opt.iteration() % preview_every == 0 || opt.done()) {
            preview(opt.as_ref())?;
        }
        if checkpoint_every > 0 && (opt.iteration() % checkpoint_every == 0 || opt.done()) {
            save(opt.as_ref())?;
        }
    }
    bar.finish();
    let loop_secs = loop_start.elapsed().as_secs_f64();
    preview(opt.as_ref())?;
    save(opt.as_ref())?;
    if !root {
        return Ok(());
    }
    // A grid result is also written as a Mitsuba grid; a network's only as its mesh (its
    // weights are in the checkpoint).
    let surface = opt.surface();
    let mesh = match surface.as_grid() {
        Some(grid) => {
            let vol = VolGrid::from_grid(grid).map_err(|e| e.to_string())?;
            atomic(&out.join("result.vol"), |p| write_vol(p, &vol).map_err(|e| e.to_string()))?;
            grid_surface_mesh(grid)
        }
        None => surface_mesh(surface.as_ref()),
    };
    atomic(&out.join("result.obj"), |p| mesh.write_obj(p).map_err(|e| e.to_string()))?;
    let final_loss = opt.full_loss(16);
    let mut summary = format!(
        "iterations {}\nrepresentation {}\nloss (all views, 16 spp): initial {initial_loss:.6e} -> final {final_loss:.6e}\nlast batch loss {:.6e}\niterations this run {} in {loop_secs:.1} s\ntotal wall time this run {:.1} s\n",
        opt.iteration(),
        opt.describe(),
        opt.losses().last().copied().unwrap_or(f64::NAN),
        opt.iteration() - first,
        t0.elapsed().as_secs_f64()
    );
    if cluster.size() > 1 {
        let t = cluster.traffic();
        summary += &format!(
            "ranks {}; gradient exchange {:.2} MB over {} views ({:.2} MB dense), {:.3} s per iteration\n",
            cluster.size(),
            t.sent as f64 / 1e6,
            t.views,
            t.dense as f64 / 1e6,
            loop_secs / (opt.iteration() - first).max(1) as f64
        );
    }
    if let (Some(r), Some(c0)) = (&problem.reference, initial_chamfer) {
        atomic(&out.join("target.obj"), |p| r.write_obj(p).map_err(|e| e.to_string()))?;
        let metrics = surface_metrics(&mesh, r, METRIC_POINTS, METRIC_SEED);
        let c1 = metrics.chamfer();
        let side = 2.0 * job.k.grid_half;
        summary += &format!(
            "chamfer distance to the reference: initial {c0:.5} -> final {c1:.5} ({:.2}x smaller; {:.2}% -> {:.2}% of the grid side)\n",
            c0 / c1,
            100.0 * c0 / side,
            100.0 * c1 / side
        );
        summary += "result.obj against target.obj (the reference in the same frame):\n";
        summary += &metrics.report();
    }
    if let Some(albedo) = opt.albedo() {
        let grid = albedo.as_ref();
        let data: Vec<f32> = grid.data().iter().flatten().copied().collect();
        let b = surface.bounding_box();
        let bbox = [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z].map(|v| v as f32);
        let vol = VolGrid { res: grid.res(), channels: 3, bbox, data };
        atomic(&out.join("result_albedo.vol"), |p| write_vol(p, &vol).map_err(|e| e.to_string()))?;
        if let (Some(r), Some(reference)) = (&problem.reference, &problem.reference_albedo) {
            let points = isopath_sdf::chamfer::sample_surface_points(r, METRIC_POINTS, METRIC_SEED);
            let start = settings.albedo.expect("optimizing an albedo").initial;
            let truth = |p: DVec3| reference.eval(p);
            let (before, after) = (albedo_psnr(&points, truth, |_| start), albedo_psnr(&points, truth, |p| grid.eval(p)));
            summary += &format!(
                "albedo PSNR against the reference at {} points of its surface: initial {before:.2} dB -> final {after:.2} dB\n",
                points.len()
            );
        }
    }
    if let Some(map) = opt.environment() {
        let image = Image { width: map.width, height: map.height, data: map.data.clone() };
        atomic(&out.join("result_environment.exr"), |p| write_exr(&image, p))?;
        if let Some(reference) = &problem.reference_environment {
            let zoom = |m: &EnvMap| {
                let z = 8;
                let data = (0..m.height * z)
                    .flat_map(|y| (0..m.width * z).map(move |x| (x / z, y / z)))
                    .map(|(x, y)| m.data[y * m.width + x])
                    .collect();
                Image { width: m.width * z, height: m.height * z, data }
            };
            atomic(&out.join("environment.png"), |p| write_png(&montage(&[vec![zoom(reference)], vec![zoom(&map)]]), p))?;
            let start = uniform_map(map.width, map.height, job.k.environment);
            summary += &format!(
                "environment map relative RMSE against the reference (solid-angle weighted): initial {:.4} -> final {:.4}\n",
                map_relative_rmse(&start, reference),
                map_relative_rmse(&map, reference)
            );
        }
    }
    let short =
        |v: &[f32]| v.iter().take(3).map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ") + if v.len() > 3 { ", …" } else { "" };
    for (name, values) in opt.named_params() {
        let Ok(ParamSpec::Appearance(a)) = ParamSpec::parse(&name, &truth_scene) else { continue };
        let truth: Vec<f32> = appearance_values(&truth_scene, a.kind).iter().map(|&v| v as f32).collect();
        let err = values.iter().zip(&truth).map(|(a, b)| (a - b).abs() / b.abs().max(1e-6)).fold(0.0f32, f32::max);
        summary +=
            &format!("{name}: final ({}) against the targets' ({}): largest relative error {err:.4}\n", short(&values), short(&truth));
    }
    atomic(&out.join("summary.txt"), |p| std::fs::write(p, &summary).map_err(|e| e.to_string()))?;
    print!("{summary}");
    let mut vol = String::new();
    for (present, name) in [
        (surface.as_grid().is_some(), "result.vol"),
        (opt.albedo().is_some(), "result_albedo.vol"),
        (opt.environment().is_some(), "result_environment.exr"),
        (opt.environment().is_some() && problem.reference_environment.is_some(), "environment.png"),
    ] {
        if present {
            vol += name;
            vol += ", ";
        }
    }
    println!("wrote {}/{{{vol}result.obj, target.obj, progress.png, loss.png, summary.txt, checkpoint.ckpt}}", out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cluster = Cluster::start();
    let job = parse_args();
    match run(job, &cluster) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("optimize: {e}");
            ExitCode::FAILURE
        }
    }
}
