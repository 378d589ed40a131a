//! Named appearance parameters optimized with the shape: any whole block a parameter
//! name gives (`albedo:ID`, `specular:ID`, `roughness:ID`, `emitter:ID`, with their
//! texels when textured), each with its own Adam rate and value box (docs/math.md "Joint
//! shape and albedo"). The values follow the SDF grid, the albedo grid and the
//! environment map in the parameter vector, in the order the groups are listed.

use isopath_render::bsdf::BsdfParam;
use isopath_render::Scene;

use super::checkpoint::{GroupKind, GroupState};
use super::Adam;
use crate::params::{AppearanceKind, ParamSpace};
use crate::spec::{appearance_values, with_appearance_values, ParamSpec};

/// One named parameter to optimize, with its rate and box.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamGroupSettings {
    /// The parameter's name, as the `derivative` tool takes it (a whole block: no channel
    /// or texel).
    pub name: String,
    /// Adam's learning rate (decayed and warmed up with the SDF's schedule).
    pub lr: f64,
    /// Every value is clamped to [min, max] after a step.
    pub min: f64,
    /// See `min`.
    pub max: f64,
}

impl ParamGroupSettings {
    /// `name` with rate `lr` and the box its kind implies: [0, 1] for a reflectance,
    /// [10⁻³, 1] for a roughness, [0, ∞) for an emission.
    pub fn new(name: &str, lr: f64, scene: &Scene) -> Result<ParamGroupSettings, String> {
        let (min, max) = match parse_whole(name, scene)? {
            AppearanceKind::Bsdf { param: BsdfParam::Alpha, .. } => (1e-3, 1.0),
            AppearanceKind::Bsdf { .. } => (0.0, 1.0),
            AppearanceKind::Emission { .. } => (0.0, f64::INFINITY),
        };
        Ok(ParamGroupSettings { name: name.to_string(), lr, min, max })
    }
}

/// The block `name` names in `scene`, refused unless it is a whole appearance block.
fn parse_whole(name: &str, scene: &Scene) -> Result<AppearanceKind, String> {
    match ParamSpec::parse(name, scene)? {
        ParamSpec::Appearance(a) if a.is_whole() => {
            a.check_differentiable(scene)?;
            Ok(a.kind)
        }
        ParamSpec::Appearance(_) => Err(format!("{name}: optimize a whole parameter (without a channel or texel)")),
        _ => Err(format!("{name}: only appearance parameters (albedo, specular, roughness, emitter) are optimized as groups")),
    }
}

/// A named parameter being optimized: its current values and Adam state.
#[derive(Clone, Debug)]
pub struct ParamGroup {
    settings: ParamGroupSettings,
    kind: AppearanceKind,
    values: Vec<f32>,
    adam: Adam,
}

impl ParamGroup {
    /// Start from the values of `settings.name` in `scene`.
    pub fn new(settings: &ParamGroupSettings, scene: &Scene) -> Result<ParamGroup, String> {
        if !(settings.lr > 0.0 && settings.lr.is_finite() && settings.min <= settings.max) {
            return Err(format!("{}: the rate must be positive and min ≤ max", settings.name));
        }
        let kind = parse_whole(&settings.name, scene)?;
        let values: Vec<f32> = appearance_values(scene, kind).iter().map(|&v| v as f32).collect();
        let adam = Adam::new(values.len());
        Ok(ParamGroup { settings: settings.clone(), kind, values, adam })
    }

    /// Continue from checkpoint state `state` (group `index` of the job).
    pub fn restore(settings: &ParamGroupSettings, scene: &Scene, index: usize, state: &GroupState) -> Result<ParamGroup, String> {
        let mut g = ParamGroup::new(settings, scene)?;
        if state.dims != [index, g.values.len(), 1] || state.adam_m.len() != g.values.len() {
            return Err(format!("{}: the checkpoint's group {index} does not match it", settings.name));
        }
        g.values = state.values.clone();
        g.adam.restore(state.adam_m.clone(), state.adam_v.clone(), state.adam_step);
        Ok(g)
    }

    /// The state for a checkpoint, as group `index` of the job.
    pub fn state(&self, index: usize) -> GroupState {
        let (m, v) = self.adam.moments();
        GroupState {
            kind: GroupKind::Param,
            dims: [index, self.values.len(), 1],
            values: self.values.clone(),
            adam_m: m.to_vec(),
            adam_v: v.to_vec(),
            adam_step: self.adam.steps(),
        }
    }

    /// The parameter's name.
    pub fn name(&self) -> &str {
        &self.settings.name
    }

    /// The current values (the layout of the parameter vector).
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the group has no value (never for a parsed parameter).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// `scene` with the current values in place.
    pub fn apply(&self, scene: &Scene) -> Result<Scene, String> {
        let v: Vec<f64> = self.values.iter().map(|&x| x as f64).collect();
        with_appearance_values(scene, self.kind, &v)
    }

    /// Add the block to `space` (for `scene`, which holds the group's values).
    pub fn add_to_space(&self, space: &mut ParamSpace, scene: &Scene) {
        match self.kind {
            AppearanceKind::Bsdf { material, param } => space.add_bsdf_param(scene, material, param),
            AppearanceKind::Emission { emitter } => space.add_emission(scene, emitter),
        };
    }

    /// One Adam step along `g` at the group's rate times `schedule`, then the box.
    pub fn step(&mut self, g: &[f64], schedule: f64) {
        self.adam.step(&mut self.values, g, self.settings.lr * schedule);
        let (lo, hi) = (self.settings.min as f32, self.settings.max.min(f32::MAX as f64) as f32);
        self.values.iter_mut().for_each(|v| *v = v.clamp(lo, hi));
    }
}
