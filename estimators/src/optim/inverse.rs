//! Multi-view inverse rendering of one grid SDF: the loop of docs/math.md#shape-optimization (diffsdf)
//! with the path-space gradient.
//!
//! Each iteration takes a mini-batch of views ([`super::views::batch`]), renders each at
//! the current grid, forms the L2 adjoint against its target ([`super::loss::l2`]), and
//! accumulates ∂Loss/∂θ of every grid value with [`crate::gradient`] (all the terms the
//! scene needs). The reduced gradient plus the optional regularizers drives one Adam step
//! with the learning-rate schedule; then the box constraint keeps the surface inside the
//! grid, and every few iterations the grid is redistanced. The resolution follows a
//! coarse-to-fine schedule: at each stage start the grid is upsampled, redistanced and
//! Adam is reset.
//!
//! Random streams are keyed by (seed, iteration, view, purpose) and batches by
//! (seed, epoch), and the state between iterations is exactly what a [`Checkpoint`]
//! holds, so a run resumed from a checkpoint reproduces the uninterrupted run bit for
//! bit. The optimizer reads nothing but the reduced gradient
//! (docs/architecture.md#beyond-one-machine).

use std::sync::Arc;
use std::time::Instant;

use glam::{DAffine3, DMat3, DVec3};
use isopath_autodiff::GradBuffer;
use isopath_render::emitter::EnvMap;
use isopath_render::sampler::mix64;
use isopath_render::shape::{Geometry, Shape};
use isopath_render::texture::VolumeTexture;
use isopath_render::{render, Image, RenderOptions, Scene};
use isopath_sdf::{Aabb, GridSdf, ImplicitSurface, Interp};

use super::albedo::{add_to_space, with_albedo, AlbedoGrid, AlbedoSettings};
use super::checkpoint::{Checkpoint, GroupKind};
use super::environment::{self, with_environment, EnvironmentMap, EnvironmentSettings};
use super::groups::{ParamGroup, ParamGroupSettings};
use super::precondition::smooth_gradient;
use super::regularize::{eikonal, laplacian, Dims};
use super::share::{Alone, ViewGradient, ViewShare};
use super::{loss, views, Adam, LearningRate};
use crate::driver::SHARDS;
use crate::spec::with_geometry_of;
use crate::{gradient, Context, ParamSpace, TermList, TermOptions, TermRegistry};

/// One view of the job: a complete scene (camera, film, lights, other shapes; the
/// optimized shape's surface is replaced every iteration) and the image it should render.
#[derive(Clone, Debug)]
pub struct View {
    /// The scene seen by this view. Shape [`Optimizer::shape`] is the optimized one.
    pub scene: Scene,
    /// The target image (same size as the scene's film).
    pub target: Image,
}

/// Everything that steers an optimization (defaults: diffsdf's choices where they apply,
/// scaled to two CPU cores).
#[derive(Clone, Debug)]
pub struct Settings {
    /// Total iterations.
    pub iterations: usize,
    /// Views per iteration.
    pub batch: usize,
    /// Samples per pixel of the gradient pass.
    pub spp: u32,
    /// Samples per pixel of the render the adjoint is formed from (independent of the
    /// gradient's samples, so the L2 gradient is unbiased).
    pub render_spp: u32,
    /// Base seed of every random stream.
    pub seed: u64,
    /// Coarse-to-fine schedule: (first iteration, resolution N of an N³ grid), sorted by
    /// iteration, the first entry at iteration 0.
    pub stages: Vec<(usize, usize)>,
    /// Learning rate schedule (rescaled by resolution).
    pub lr: LearningRate,
    /// The rate ramps up linearly over this many iterations after the start and after
    /// each upsampling (a fresh Adam's first steps are ±lr on every parameter with any
    /// gradient, noise included; 0: no ramp).
    pub warmup: usize,
    /// Redistance after every `redistance_every` iterations (0: never; upsampling always
    /// redistances).
    pub redistance_every: usize,
    /// Keep the coefficients with |value| below this many voxels when redistancing (0:
    /// replace all). Repeated full redistancing of a coarse cubic grid drifts and breaks up
    /// the zero set (each pass re-fits the spline to first-order distances); keeping the
    /// band around the surface leaves the zero set where the optimizer put it and resets
    /// only the far field.
    pub redistance_band: f64,
    /// Weight of the discrete Laplacian regularizer (0: off).
    pub laplacian: f64,
    /// Weight of the eikonal regularizer (0: off).
    pub eikonal: f64,
    /// Standard deviation, in voxels, of the Gaussian the image-loss gradient is smoothed
    /// with before the step ([`super::precondition::smooth_gradient`]; 0: off).
    pub gradient_smoothing: f64,
    /// The derivative terms evaluated for every view's gradient, with their budgets
    /// (default: the built-in default set under [`TermOptions::gradients`]).
    pub terms: TermList,
    /// Gradient clamp of Adam (±clip; infinity: off).
    pub clip: f64,
    /// Keep the surface this many voxels away from the faces of the grid box (the box
    /// constraint φ ≥ φ_box of diffsdf).
    pub box_margin_voxels: f64,
    /// Pyramid levels of the image loss ([`loss::multiscale_l2`]; 1: plain L2).
    pub loss_levels: usize,
    /// Optimize a volumetric albedo of the shape jointly with it ([`super::albedo`];
    /// `None`: the shape keeps its BSDF's albedo).
    pub albedo: Option<AlbedoSettings>,
    /// Estimate the scene's environment map jointly with the shape
    /// ([`super::environment`]; `None`: the lighting is known).
    pub environment: Option<EnvironmentSettings>,
    /// Named appearance parameters optimized jointly with the shape, each with its own
    /// rate and box ([`super::groups`]).
    pub params: Vec<ParamGroupSettings>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            iterations: 130,
            batch: 2,
            spp: 4,
            render_spp: 4,
            seed: 0,
            stages: vec![(0, 16), (40, 32), (100, 64)],
            lr: LearningRate { base: 4e-2, decay: 0.05, reference_res: 32.0 },
            warmup: 10,
            redistance_every: 10,
            redistance_band: 3.0,
            laplacian: 1e-3,
            eikonal: 0.0,
            gradient_smoothing: 1.5,
            terms: TermRegistry::builtin().default_set(&TermOptions::gradients()),
            clip: f64::INFINITY,
            box_margin_voxels: 1.5,
            loss_levels: 3,
            albedo: None,
            environment: None,
            params: Vec::new(),
        }
    }
}

impl Settings {
    /// The grid resolution used at iteration `i`.
    pub fn resolution_at(&self, i: usize) -> usize {
        self.stages.iter().take_while(|(start, _)| *start <= i).last().or(self.stages.first()).map(|s| s.1).unwrap_or(32)
    }

    /// The learning rate at iteration `i`: the schedule, times the warm-up ramp since the
    /// start of the current stage.
    pub fn lr_at(&self, i: usize) -> f64 {
        let res = self.resolution_at(i);
        let stage_start = self.stages.iter().take_while(|(start, _)| *start <= i).last().map(|s| s.0).unwrap_or(0);
        let ramp = if self.warmup == 0 { 1.0 } else { ((i - stage_start + 1) as f64 / self.warmup as f64).min(1.0) };
        self.lr.at(i, res) * ramp
    }

    /// The SDF schedule's decay and warm-up at iteration `i`, without its rate and
    /// resolution scaling: what the other groups' rates are multiplied by.
    fn schedule_factor(&self, i: usize) -> f64 {
        let res = self.resolution_at(i);
        self.lr_at(i) / (self.lr.base * self.lr.reference_res / res.max(1) as f64)
    }

    /// The albedo grid's learning rate at iteration `i`: its own rate with the SDF
    /// schedule's decay and warm-up (no resolution scaling); 0 without an albedo grid.
    pub fn albedo_lr_at(&self, i: usize) -> f64 {
        self.albedo.map_or(0.0, |a| a.lr * self.schedule_factor(i))
    }

    /// The environment map's learning rate at iteration `i` (as the albedo's).
    pub fn environment_lr_at(&self, i: usize) -> f64 {
        self.environment.map_or(0.0, |e| e.lr * self.schedule_factor(i))
    }

    /// The factor of the named groups' own rates at iteration `i` (the SDF schedule's
    /// decay and warm-up).
    pub fn group_schedule_at(&self, i: usize) -> f64 {
        self.schedule_factor(i)
    }

    /// Check the settings; the message says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if self.stages.is_empty() {
            return Err("no resolution stages".into());
        }
        if self.stages[0].0 != 0 {
            return Err("the first resolution stage must start at iteration 0".into());
        }
        if self.stages.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err("resolution stages must start at increasing iterations".into());
        }
        if self.stages.iter().any(|s| s.1 < 4) {
            return Err("grid resolutions must be at least 4".into());
        }
        if self.batch == 0 || self.spp == 0 || self.render_spp == 0 || self.loss_levels == 0 {
            return Err("batch, spp, render_spp and loss_levels must be positive".into());
        }
        if !(self.lr.base > 0.0 && self.lr.base.is_finite() && self.lr.decay >= 0.0) {
            return Err("the learning rate must be positive and its decay non-negative".into());
        }
        if !(self.redistance_band >= 0.0
            && self.laplacian >= 0.0
            && self.eikonal >= 0.0
            && self.gradient_smoothing >= 0.0
            && self.clip > 0.0
            && self.box_margin_voxels >= 0.0)
        {
            return Err("regularizer weights, clip and box margin must be non-negative".into());
        }
        if self.environment.is_some_and(|e| !(e.lr > 0.0 && e.lr.is_finite())) {
            return Err("the environment learning rate must be positive".into());
        }
        if let Some(a) = self.albedo {
            let c = a.initial.to_array();
            if !(a.lr > 0.0 && a.lr.is_finite()) || c.iter().any(|v| !(0.0..=1.0).contains(v)) {
                return Err("the albedo learning rate must be positive and its initial value in [0, 1]".into());
            }
        }
        Ok(())
    }
}

/// What one iteration did.
#[derive(Clone, Debug)]
pub struct StepReport {
    /// The iteration (0-based) just completed.
    pub iteration: usize,
    /// Image loss: mean over the batch of the per-view L2 loss, at the parameters before
    /// the step.
    pub loss: f64,
    /// Regularizer value (before the step).
    pub regularizer: f64,
    /// Learning rate used.
    pub lr: f64,
    /// Grid resolution during the step.
    pub res: usize,
    /// The views used.
    pub views: Vec<usize>,
    /// Whether the grid was upsampled before the step.
    pub upsampled: bool,
    /// Whether the grid was redistanced after the step.
    pub redistanced: bool,
    /// Derivative samples dropped as non-finite.
    pub rejected: u64,
    /// Wall time of the step in seconds.
    pub seconds: f64,
}

/// A running optimization: the views, the settings and the state between iterations.
pub struct Optimizer {
    views: Vec<View>,
    shape: usize,
    settings: Settings,
    grid: GridSdf,
    adam: Adam,
    albedo: Option<AlbedoGrid>,
    environment: Option<EnvironmentMap>,
    params: Vec<ParamGroup>,
    iteration: usize,
    losses: Vec<f64>,
}

/// The seed of a random stream for (iteration, view, purpose) of a run with base seed
/// `seed`.
pub fn stream_seed(seed: u64, iteration: usize, view: usize, purpose: u64) -> u64 {
    mix64(mix64(mix64(seed ^ 0x6f70_7469_6d69_7a65) ^ iteration as u64) ^ ((view as u64) << 8 | purpose))
}

/// A cube of half-extent `half` centred at `center`, as the grid placement (local
/// [0, 1]³ → world).
pub fn cube_placement(center: DVec3, half: f64) -> DAffine3 {
    DAffine3::from_translation(center - DVec3::splat(half)) * DAffine3::from_scale(DVec3::splat(2.0 * half))
}

/// A redistanced cubic N³ grid of the sphere of radius `radius` about the centre of the
/// grid box placed by `to_world` (diffsdf's initial shape is radius 0.3 in a unit box).
pub fn sphere_grid(n: usize, to_world: DAffine3, radius: f64) -> GridSdf {
    let c = to_world.transform_point3(DVec3::splat(0.5));
    GridSdf::from_fn([n; 3], Interp::Cubic, to_world, |x| (x - c).length() - radius).redistanced()
}

fn placement_array(t: DAffine3) -> [f64; 12] {
    let m = t.matrix3.to_cols_array();
    let mut p = [0.0; 12];
    p[..9].copy_from_slice(&m);
    p[9..].copy_from_slice(&t.translation.to_array());
    p
}

fn placement_from(p: &[f64; 12]) -> DAffine3 {
    DAffine3 { matrix3: DMat3::from_cols_array(&p[..9].try_into().unwrap()), translation: DVec3::new(p[9], p[10], p[11]) }
}

/// Signed distance to the box `b` shrunk by `margin` (negative inside).
fn box_sdf(b: &Aabb, margin: f64, x: DVec3) -> f64 {
    let c = b.center();
    let h = (b.size() * 0.5 - DVec3::splat(margin)).max(DVec3::ZERO);
    let q = (x - c).abs() - h;
    q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
}

/// `g` redistanced, except that coefficients with |value| < `band` voxels keep their
/// values (`band` = 0: a full redistance).
pub fn redistance_far_field(g: &GridSdf, band: f64) -> GridSdf {
    let mut r = g.redistanced();
    if band > 0.0 {
        let limit = (band * g.voxel_size()) as f32;
        r.modify(|v| {
            for (new, &old) in v.iter_mut().zip(g.data()) {
                if old.abs() < limit {
                    *new = old;
                }
            }
        });
    }
    r
}

/// The parameter groups a view's scene carries besides the shape's surface: the albedo
/// grid and the environment map being estimated, when the job optimizes them.
#[derive(Clone, Copy, Default)]
pub(crate) struct Extras<'a> {
    /// The shape's reflectance.
    pub albedo: Option<&'a Arc<VolumeTexture>>,
    /// The scene's environment map.
    pub environment: Option<&'a EnvMap>,
    /// The named appearance parameters.
    pub params: &'a [ParamGroup],
}

/// View `v`'s scene with `built` as shape `shape` and the `extras` in place.
fn view_scene(views: &[View], shape: usize, built: &Shape, extras: Extras<'_>, v: usize) -> Result<Scene, String> {
    let mut scene = with_geometry_of(&views[v].scene, shape, built);
    if let Some(t) = extras.albedo {
        scene = with_albedo(scene, shape, t)?;
    }
    if let Some(m) = extras.environment {
        scene = with_environment(scene, m);
    }
    for g in extras.params {
        scene = g.apply(&scene)?;
    }
    Ok(scene)
}

/// View `v` rendered with `built` as shape `shape` and the `extras` in place (`spp`
/// samples, a seed fixed per view for progress pictures and full losses) and its L2 loss
/// against the view's target.
pub(crate) fn render_against_target(
    views: &[View],
    shape: usize,
    built: &Shape,
    extras: Extras<'_>,
    seed: u64,
    v: usize,
    spp: u32,
) -> (Image, f64) {
    let scene = view_scene(views, shape, built, extras, v).expect("checked when the optimizer was made");
    let opts = RenderOptions { spp: Some(spp), seed: Some(stream_seed(seed, usize::MAX, v, 2)), ..Default::default() };
    let img = render(&scene, &opts).image;
    let l = loss::l2(&img, &views[v].target).0;
    (img, l)
}

/// The summed ∂Loss/∂θ of the views `batch` at iteration `i` with `surface` in place of
/// shape `shape` (every parameter of the surface active, then those of the albedo grid
/// and of the environment map when the `extras` hold them), the summed loss and the
/// count of dropped samples. Each view renders at its own seed, forms the pyramid L2 adjoint
/// (scaled by 1/batch), and runs the settings' terms; the views this process owns go to
/// `share`, and every view's gradient comes back and is summed in batch order in f64, so
/// the result is the same for any division of the views among processes.
#[allow(clippy::too_many_arguments)]
pub(crate) fn batch_gradient(
    views: &[View],
    shape: usize,
    surface: Arc<dyn ImplicitSurface>,
    extras: Extras<'_>,
    s: &Settings,
    i: usize,
    batch: &[usize],
    share: &dyn ViewShare,
) -> Result<(Vec<f64>, f64, u64), String> {
    let n = surface.param_count()
        + extras.albedo.map_or(0, |t| 3 * t.len())
        + extras.environment.map_or(0, |m| 3 * m.data.len())
        + extras.params.iter().map(ParamGroup::len).sum::<usize>();
    let built = Shape::new(Geometry::Implicit { surface: surface.clone(), sphere: None }, 0);
    let inv_batch = 1.0 / batch.len() as f32;
    let mut mine = Vec::new();
    // One buffer for every view: clearing visits only the spans a view wrote, while a fresh
    // buffer maps its pages anew (8 shards of 67 MB at 256³).
    let mut buf = GradBuffer::<f32>::new(n, SHARDS);
    for (position, &v) in batch.iter().enumerate() {
        if !share.owns(position, batch.len()) {
            continue;
        }
        let scene = view_scene(views, shape, &built, extras, v)?;
        let mut space = ParamSpace::new();
        space.add_grid_values(shape, surface.as_ref());
        if extras.albedo.is_some() {
            add_to_space(&mut space, &scene, shape);
        }
        if extras.environment.is_some() {
            environment::add_to_space(&mut space, &scene);
        }
        for g in extras.params {
            g.add_to_space(&mut space, &scene);
        }
        if space.len() != n {
            return Err(format!("the parameter groups overlap: {} values in the space, {n} in the groups", space.len()));
        }
        let opts = RenderOptions { spp: Some(s.render_spp), seed: Some(stream_seed(s.seed, i, v, 0)), ..Default::default() };
        let img = render(&scene, &opts).image;
        let (loss, mut adjoint) = loss::multiscale_l2(&img, &views[v].target, s.loss_levels);
        adjoint.iter_mut().flatten().for_each(|c| *c *= inv_batch);
        let ctx = Context::new(&scene, &space, s.spp, stream_seed(s.seed, i, v, 1));
        buf.clear();
        let rejected = gradient(&ctx, &s.terms, &adjoint, &mut buf).iter().map(|r| r.rejected).sum::<u64>();
        mine.push((position, ViewGradient { loss, gradient: buf.reduce(), rejected }));
    }
    let all = share.share(batch.len(), mine)?;
    if all.len() != batch.len() || all.iter().any(|g| g.gradient.len() != n) {
        return Err(format!("the shared gradients do not match the batch of {} views of {n} values", batch.len()));
    }
    let mut g = vec![0.0f64; n];
    let (mut loss_sum, mut rejected) = (0.0, 0);
    for view in &all {
        loss_sum += view.loss;
        rejected += view.rejected;
        for (t, v) in g.iter_mut().zip(&view.gradient) {
            *t += v;
        }
    }
    Ok((g, loss_sum, rejected))
}

/// The settings are valid and every view has the optimized implicit shape and a target of
/// its film's size.
pub(crate) fn check_views(views: &[View], shape: usize, settings: &Settings) -> Result<(), String> {
    settings.validate()?;
    if views.is_empty() {
        return Err("no views".into());
    }
    for (i, v) in views.iter().enumerate() {
        if v.scene.shapes.get(shape).and_then(|s| s.implicit()).is_none() {
            return Err(format!("view {i}: shape {shape} is not an implicit surface"));
        }
        if v.scene.film.width != v.target.width || v.scene.film.height != v.target.height {
            return Err(format!(
                "view {i}: the target is {}×{} but the film is {}×{}",
                v.target.width, v.target.height, v.scene.film.width, v.scene.film.height
            ));
        }
    }
    Ok(())
}

impl Optimizer {
    /// Start from `initial` (resampled to the first stage's resolution if needed); shape
    /// `shape` of every view's scene is the one optimized. An interpolating cubic grid
    /// (`cubic_interpolating`) starts as its B-spline coefficients, the same surface
    /// ([`GridSdf::to_coefficients`]): the optimizer updates coefficients, and the
    /// result is a coefficient grid (`interpolation="cubic"`). Errors when the settings
    /// or views are inconsistent, or for a trilinear grid.
    pub fn new(views: Vec<View>, shape: usize, initial: GridSdf, settings: Settings) -> Result<Optimizer, String> {
        Self::check(&views, shape, &settings)?;
        if initial.interp() != Interp::Cubic {
            let name = views.first().map_or("", |v| v.scene.shapes[shape].name.as_str());
            let why = initial.derivative_limitation().unwrap_or("it is not a cubic grid");
            return Err(format!(
                "shape '{name}' cannot be optimized: {why}; the optimizer updates B-spline coefficients and needs interpolation=\"cubic\" or \"cubic_interpolating\""
            ));
        }
        let initial = initial.to_coefficients();
        let n = settings.resolution_at(0);
        let grid = if initial.res() == [n; 3] { initial } else { initial.upsampled([n; 3]).redistanced() };
        let adam = Self::fresh_adam(&settings, grid.data().len());
        let albedo = settings.albedo.map(|a| AlbedoGrid::uniform(n, grid.to_world(), a.initial));
        if let Some(a) = &albedo {
            with_albedo(views[0].scene.clone(), shape, a.texture()).map_err(|e| format!("the albedo cannot be optimized: {e}"))?;
        }
        let environment = match settings.environment {
            Some(_) => Some(EnvironmentMap::from_scene(&views[0].scene)?),
            None => None,
        };
        let params = settings.params.iter().map(|p| ParamGroup::new(p, &views[0].scene)).collect::<Result<Vec<_>, _>>()?;
        Ok(Optimizer { views, shape, settings, grid, adam, albedo, environment, params, iteration: 0, losses: Vec::new() })
    }

    fn check(views: &[View], shape: usize, settings: &Settings) -> Result<(), String> {
        check_views(views, shape, settings)
    }

    /// Continue from a checkpoint written by [`Optimizer::checkpoint`] of a run with the
    /// same views and settings. Errors when the checkpoint cannot belong to this job.
    pub fn resume(views: Vec<View>, shape: usize, settings: Settings, ckpt: Checkpoint) -> Result<Optimizer, String> {
        Self::check(&views, shape, &settings)?;
        if ckpt.seed != settings.seed {
            return Err(format!("the checkpoint was written with seed {} but the job has seed {}", ckpt.seed, settings.seed));
        }
        let it = ckpt.iteration as usize;
        if ckpt.losses.len() != it {
            return Err("the checkpoint's loss history does not match its iteration count".into());
        }
        let stage_res = settings.resolution_at(it.saturating_sub(1));
        if ckpt.res != [stage_res; 3] {
            return Err(format!("the checkpoint's grid is {:?} but the schedule has {stage_res}³ before iteration {it}", ckpt.res));
        }
        let group = |kind: GroupKind| ckpt.group(kind).cloned();
        let param_states: Vec<_> = ckpt.groups.iter().filter(|g| g.kind == GroupKind::Param).cloned().collect();
        if param_states.len() != settings.params.len() {
            return Err(format!("the checkpoint holds {} named parameter groups, the job {}", param_states.len(), settings.params.len()));
        }
        let params = settings
            .params
            .iter()
            .zip(&param_states)
            .enumerate()
            .map(|(k, (p, st))| ParamGroup::restore(p, &views[0].scene, k, st))
            .collect::<Result<Vec<_>, _>>()?;
        let (albedo_state, environment_state) = (group(GroupKind::Albedo), group(GroupKind::Environment));
        let grid = GridSdf::new(ckpt.res, ckpt.values, Interp::Cubic, placement_from(&ckpt.placement));
        let mut adam = Self::fresh_adam(&settings, grid.data().len());
        adam.restore(ckpt.adam_m, ckpt.adam_v, ckpt.adam_step);
        let albedo = match (&settings.albedo, albedo_state.as_ref()) {
            (None, None) => None,
            (Some(_), Some(state)) if state.dims == ckpt.res => Some(AlbedoGrid::restore(state, grid.to_world())?),
            (Some(_), Some(state)) => {
                return Err(format!("the checkpoint's albedo grid is {:?} but its shape grid is {:?}", state.dims, ckpt.res))
            }
            (Some(_), None) => return Err("the job optimizes an albedo but the checkpoint has none".into()),
            (None, Some(_)) => return Err("the checkpoint holds an albedo grid but the job does not optimize one".into()),
        };
        let environment = match (&settings.environment, environment_state.as_ref()) {
            (None, None) => None,
            (Some(_), Some(state)) => Some(EnvironmentMap::restore(state, &views[0].scene)?),
            (Some(_), None) => return Err("the job estimates the environment but the checkpoint has no map".into()),
            (None, Some(_)) => return Err("the checkpoint holds an environment map but the job does not estimate one".into()),
        };
        Ok(Optimizer { views, shape, settings, grid, adam, albedo, environment, params, iteration: it, losses: ckpt.losses })
    }

    fn fresh_adam(settings: &Settings, len: usize) -> Adam {
        let mut a = Adam::new(len);
        a.clip = settings.clip;
        a
    }

    /// The state between iterations, for [`Checkpoint::save`].
    pub fn checkpoint(&self) -> Checkpoint {
        let (m, v) = self.adam.moments();
        Checkpoint {
            iteration: self.iteration as u64,
            seed: self.settings.seed,
            res: self.grid.res(),
            placement: placement_array(self.grid.to_world()),
            values: self.grid.data().to_vec(),
            adam_m: m.to_vec(),
            adam_v: v.to_vec(),
            adam_step: self.adam.steps(),
            losses: self.losses.clone(),
            groups: self
                .albedo
                .iter()
                .map(AlbedoGrid::state)
                .chain(self.environment.iter().map(EnvironmentMap::state))
                .chain(self.params.iter().enumerate().map(|(k, g)| g.state(k)))
                .collect(),
        }
    }

    /// The albedo grid, when the job optimizes one.
    pub fn albedo(&self) -> Option<&Arc<VolumeTexture>> {
        self.albedo.as_ref().map(AlbedoGrid::texture)
    }

    /// The environment map, when the job estimates it.
    pub fn environment(&self) -> Option<&EnvMap> {
        self.environment.as_ref().map(EnvironmentMap::map)
    }

    fn extras(&self) -> Extras<'_> {
        Extras { albedo: self.albedo(), environment: self.environment(), params: &self.params }
    }

    /// The named appearance parameters being optimized.
    pub fn param_groups(&self) -> &[ParamGroup] {
        &self.params
    }

    /// The current grid.
    pub fn grid(&self) -> &GridSdf {
        &self.grid
    }

    /// Iterations completed.
    pub fn iteration(&self) -> usize {
        self.iteration
    }

    /// Whether every iteration of the settings has run.
    pub fn done(&self) -> bool {
        self.iteration >= self.settings.iterations
    }

    /// Image loss of every completed iteration.
    pub fn losses(&self) -> &[f64] {
        &self.losses
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The views.
    pub fn views(&self) -> &[View] {
        &self.views
    }

    /// Index of the optimized shape.
    pub fn shape(&self) -> usize {
        self.shape
    }

    /// View `v`'s scene with the current grid (and albedo) in place.
    pub fn scene_of(&self, v: usize) -> Scene {
        view_scene(&self.views, self.shape, &self.current_shape(), self.extras(), v).expect("checked when the optimizer was made")
    }

    /// The optimized shape's geometry at the current grid, built once for all views.
    fn current_shape(&self) -> Shape {
        Shape::new(Geometry::Implicit { surface: Arc::new(self.grid.clone()), sphere: None }, 0)
    }

    fn render_with(&self, v: usize, spp: u32, built: &Shape) -> (Image, f64) {
        render_against_target(&self.views, self.shape, built, self.extras(), self.settings.seed, v, spp)
    }

    /// Render view `v` at the current grid with `spp` samples (seed fixed per view, for
    /// progress pictures) and its L2 loss against the target.
    pub fn render_view(&self, v: usize, spp: u32) -> (Image, f64) {
        self.render_with(v, spp, &self.current_shape())
    }

    /// [`Optimizer::render_view`] of every view.
    pub fn render_views(&self, spp: u32) -> Vec<(Image, f64)> {
        let built = self.current_shape();
        (0..self.views.len()).map(|v| self.render_with(v, spp, &built)).collect()
    }

    /// Mean L2 loss over all views at the current grid (`spp` samples, fixed seeds).
    pub fn full_loss(&self, spp: u32) -> f64 {
        self.render_views(spp).iter().map(|r| r.1).sum::<f64>() / self.views.len() as f64
    }

    /// Run one iteration in this process alone.
    pub fn step(&mut self) -> StepReport {
        self.step_shared(&Alone).expect("a single process shares nothing")
    }

    /// Run one iteration whose views are divided among processes by `share`: this
    /// process computes the views it owns, `share` brings every view's gradient to every
    /// process, and all take the same step ([`super::share`]). Each view's gradient is
    /// reduced on its own and the views are summed in batch order, so the step is the
    /// same for any number of processes, bit for bit.
    pub fn step_shared(&mut self, share: &dyn ViewShare) -> Result<StepReport, String> {
        let start = Instant::now();
        let s = &self.settings;
        let i = self.iteration;
        let res = s.resolution_at(i);
        let upsampled = self.grid.res() != [res; 3];
        if upsampled {
            self.grid = redistance_far_field(&self.grid.upsampled([res; 3]), s.redistance_band);
            self.adam = Self::fresh_adam(s, self.grid.data().len());
            self.albedo = self.albedo.as_ref().map(|a| a.resampled(res));
        }
        let batch = views::batch(self.views.len(), s.batch, i, s.seed);
        let surface: Arc<dyn ImplicitSurface> = Arc::new(self.grid.clone());
        let (mut g, loss_sum, rejected) = batch_gradient(&self.views, self.shape, surface, self.extras(), s, i, &batch, share)?;
        let mut g_groups = g.split_off(self.grid.data().len());
        if let Some(a) = &mut self.albedo {
            let rest = g_groups.split_off(a.len());
            a.step(&g_groups, s.albedo_lr_at(i));
            g_groups = rest;
        }
        if let Some(e) = &mut self.environment {
            let rest = g_groups.split_off(e.len());
            e.step(&g_groups, s.environment_lr_at(i));
            g_groups = rest;
        }
        for p in &mut self.params {
            let rest = g_groups.split_off(p.len());
            p.step(&g_groups, s.group_schedule_at(i));
            g_groups = rest;
        }
        let n = g.len();
        let dims = Dims(self.grid.res());
        smooth_gradient(&mut g, dims, s.gradient_smoothing);
        let mut regularizer = 0.0;
        if s.laplacian > 0.0 {
            regularizer += laplacian(self.grid.data(), dims, s.laplacian, &mut g);
        }
        if s.eikonal > 0.0 {
            regularizer += eikonal(self.grid.data(), dims, self.grid.voxel_size(), s.eikonal, &mut g);
        }
        let lr = s.lr_at(i);
        let adam = &mut self.adam;
        let bbox = self.grid.bounding_box();
        let margin = s.box_margin_voxels * self.grid.voxel_size();
        let nodes: Vec<f64> = (0..n)
            .map(|id| {
                let (x, y, z) = (id % res, (id / res) % res, id / (res * res));
                box_sdf(&bbox, margin, self.grid.node_position(x, y, z))
            })
            .collect();
        self.grid.modify(|values| {
            adam.step(values, &g, lr);
            for (v, b) in values.iter_mut().zip(&nodes) {
                *v = v.max(*b as f32);
            }
        });
        let redistanced = s.redistance_every > 0 && (i + 1).is_multiple_of(s.redistance_every);
        if redistanced {
            self.grid = redistance_far_field(&self.grid, s.redistance_band);
        }
        let loss = loss_sum / batch.len() as f64;
        self.losses.push(loss);
        self.iteration += 1;
        Ok(StepReport {
            iteration: i,
            loss,
            regularizer,
            lr,
            res,
            views: batch,
            upsampled,
            redistanced,
            rejected,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}
