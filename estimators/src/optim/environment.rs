//! Lighting estimation: the texels of the scene's environment map optimized jointly with
//! the shape (docs/math.md "Joint shape and albedo", which covers both groups).
//!
//! The map is an emission parameter (3 values per texel, (M56) through
//! `EnvMap::stencil`); its texels follow the SDF values (and the albedo grid, when there
//! is one) in the parameter vector. After each Adam step the texels are clamped to be
//! non-negative and the map's sampling distribution and the scene's emitter selection
//! are rebuilt from them. The map keeps its resolution through the coarse-to-fine
//! stages.

use isopath_render::emitter::{Emitter, EnvMap};
use isopath_render::scene::EmitterSelection;
use isopath_render::Scene;

use super::checkpoint::{GroupKind, GroupState};
use super::Adam;
use crate::params::{AppearanceBlock, ParamSpace};

/// How the environment map is optimized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvironmentSettings {
    /// Adam's learning rate for the texels (decayed and warmed up with the SDF's
    /// schedule, not rescaled by resolution).
    pub lr: f64,
}

impl Default for EnvironmentSettings {
    fn default() -> Self {
        EnvironmentSettings { lr: 0.5 }
    }
}

/// The environment map being estimated and its optimizer state.
#[derive(Clone, Debug)]
pub struct EnvironmentMap {
    map: EnvMap,
    adam: Adam,
}

/// The environment map of `scene`, or why there is none to optimize.
pub fn scene_map(scene: &Scene) -> Result<&EnvMap, String> {
    match scene.environment.map(|k| &scene.emitters[k as usize]) {
        Some(Emitter::EnvMap(m)) => Ok(m),
        Some(_) => Err("the scene's environment is a constant emitter; lighting estimation needs an envmap".into()),
        None => Err("the scene has no environment emitter; lighting estimation needs an envmap".into()),
    }
}

impl EnvironmentMap {
    /// Start from the environment map of `scene`.
    pub fn from_scene(scene: &Scene) -> Result<EnvironmentMap, String> {
        let map = scene_map(scene)?.clone();
        let adam = Adam::new(3 * map.data.len());
        Ok(EnvironmentMap { map, adam })
    }

    /// The map of a checkpoint's `state` in the placement and scale of `scene`'s map.
    pub fn restore(state: &GroupState, scene: &Scene) -> Result<EnvironmentMap, String> {
        let template = scene_map(scene)?;
        let n = template.width * template.height;
        if state.dims != [template.width, template.height, 1] || state.values.len() != 3 * n || state.adam_m.len() != 3 * n {
            return Err(format!(
                "the checkpoint's environment map is {}×{} but the scene's is {}×{}",
                state.dims[0], state.dims[1], template.width, template.height
            ));
        }
        let data = state.values.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let mut adam = Adam::new(3 * n);
        adam.restore(state.adam_m.clone(), state.adam_v.clone(), state.adam_step);
        Ok(EnvironmentMap { map: template.with_data(data), adam })
    }

    /// The state for a checkpoint.
    pub fn state(&self) -> GroupState {
        let (m, v) = self.adam.moments();
        GroupState {
            kind: GroupKind::Environment,
            dims: [self.map.width, self.map.height, 1],
            values: self.map.data.iter().flatten().copied().collect(),
            adam_m: m.to_vec(),
            adam_v: v.to_vec(),
            adam_step: self.adam.steps(),
        }
    }

    /// The current map.
    pub fn map(&self) -> &EnvMap {
        &self.map
    }

    /// Number of parameters (3 per texel).
    pub fn len(&self) -> usize {
        3 * self.map.data.len()
    }

    /// Whether the map has no texel (never for a loaded map).
    pub fn is_empty(&self) -> bool {
        self.map.data.is_empty()
    }

    /// One Adam step along `g` (3 per texel) with rate `lr`, then the texels clamped to
    /// be non-negative and the sampling distribution rebuilt.
    pub fn step(&mut self, g: &[f64], lr: f64) {
        let mut values: Vec<f32> = self.map.data.iter().flatten().copied().collect();
        self.adam.step(&mut values, g, lr);
        let data = values.chunks_exact(3).map(|c| [c[0].max(0.0), c[1].max(0.0), c[2].max(0.0)]).collect();
        self.map = self.map.with_data(data);
    }
}

/// `scene` with `map` as its environment: in place of its environment emitter (an
/// environment map or a constant), or added when it has none; the emitter selection,
/// which follows the emitters' power, rebuilt.
pub fn with_environment(mut scene: Scene, map: &EnvMap) -> Scene {
    let e = Emitter::EnvMap(Box::new(map.clone()));
    match scene.environment {
        Some(k) => scene.emitters[k as usize] = e,
        None => {
            scene.emitters.push(e);
            scene.emitter_names.push(String::new());
            scene.environment = Some((scene.emitters.len() - 1) as u32);
        }
    }
    scene.selection = EmitterSelection::new(&scene.emitters, &scene.shapes, scene.radius);
    scene
}

/// Add the environment map of `scene` to `space`; returns its block.
pub fn add_to_space(space: &mut ParamSpace, scene: &Scene) -> AppearanceBlock {
    space.add_emission(scene, scene.environment.expect("a scene with an environment map"))
}
