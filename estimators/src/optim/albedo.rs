//! A volumetric albedo optimized jointly with the grid SDF (docs/math.md "Joint shape and
//! albedo"): diffsdf's reflectance grid, here a [`VolumeTexture`] on the SDF grid's own
//! cube and resolution, read at each surface point (M56) and stepped by its own Adam.
//!
//! The grid replaces the `reflectance` of the optimized shape's BSDF in every view (as a
//! new material appended to the scene, so that shapes sharing the original BSDF keep
//! it); its 3 values per voxel follow the SDF values in the parameter vector, so one
//! backward pass gives both gradients. After each step the values are clamped to
//! [0, 1]; at each coarse-to-fine stage the grid is resampled with the SDF grid and its
//! Adam restarts.

use std::sync::Arc;

use glam::{DAffine3, DVec3};
use isopath_render::bsdf::{BsdfParam, BsdfTextures, Material};
use isopath_render::texture::{Texture, VolumeTexture};
use isopath_render::{Color, Scene};

use super::checkpoint::{GroupKind, GroupState};
use super::Adam;
use crate::params::{AppearanceBlock, ParamSpace};

/// How the albedo grid is optimized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlbedoSettings {
    /// Adam's learning rate for the albedo values (decayed and warmed up with the SDF's
    /// schedule, not rescaled by resolution: an albedo is not a distance).
    pub lr: f64,
    /// The albedo the grid starts with everywhere.
    pub initial: Color,
}

impl Default for AlbedoSettings {
    fn default() -> Self {
        AlbedoSettings { lr: 0.02, initial: Color::splat(0.5) }
    }
}

/// The albedo grid and its optimizer state.
#[derive(Clone, Debug)]
pub struct AlbedoGrid {
    texture: Arc<VolumeTexture>,
    adam: Adam,
}

impl AlbedoGrid {
    /// A grid of `res`³ voxels on the cube placed by `to_world`, every voxel `initial`.
    pub fn uniform(res: usize, to_world: DAffine3, initial: Color) -> AlbedoGrid {
        let v = [initial.r as f32, initial.g as f32, initial.b as f32];
        let texture = VolumeTexture::new([res; 3], vec![v; res * res * res], to_world).expect("a uniform albedo grid");
        AlbedoGrid::from_texture(texture)
    }

    fn from_texture(texture: VolumeTexture) -> AlbedoGrid {
        let adam = Adam::new(3 * texture.len());
        AlbedoGrid { texture: Arc::new(texture), adam }
    }

    /// The grid from a checkpoint's state on the cube placed by `to_world`.
    pub fn restore(state: &GroupState, to_world: DAffine3) -> Result<AlbedoGrid, String> {
        let data = state.values.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let texture = VolumeTexture::new(state.dims, data, to_world)?;
        if state.adam_m.len() != 3 * texture.len() || state.adam_v.len() != 3 * texture.len() {
            return Err("the checkpoint's albedo moments do not match its grid".into());
        }
        let mut g = AlbedoGrid::from_texture(texture);
        g.adam.restore(state.adam_m.clone(), state.adam_v.clone(), state.adam_step);
        Ok(g)
    }

    /// The state for a checkpoint.
    pub fn state(&self) -> GroupState {
        let (m, v) = self.adam.moments();
        GroupState {
            kind: GroupKind::Albedo,
            dims: self.texture.res(),
            values: self.flat(),
            adam_m: m.to_vec(),
            adam_v: v.to_vec(),
            adam_step: self.adam.steps(),
        }
    }

    /// The texture.
    pub fn texture(&self) -> &Arc<VolumeTexture> {
        &self.texture
    }

    /// Number of parameters (3 per voxel).
    pub fn len(&self) -> usize {
        3 * self.texture.len()
    }

    /// Whether the grid has no voxel (never for a constructed grid).
    pub fn is_empty(&self) -> bool {
        self.texture.is_empty()
    }

    fn flat(&self) -> Vec<f32> {
        self.texture.data().iter().flatten().copied().collect()
    }

    /// This grid resampled to `res`³ voxels (trilinear lookups of the current one at the
    /// new voxel centres), with a fresh Adam.
    pub fn resampled(&self, res: usize) -> AlbedoGrid {
        let to_world = self.texture.to_world();
        let mut data = Vec::with_capacity(res * res * res);
        for k in 0..res {
            for j in 0..res {
                for i in 0..res {
                    let u = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) / res as f64;
                    let c = self.texture.eval(to_world.transform_point3(u));
                    data.push([c.r as f32, c.g as f32, c.b as f32]);
                }
            }
        }
        AlbedoGrid::from_texture(VolumeTexture::new([res; 3], data, to_world).expect("resampled albedo grid"))
    }

    /// One Adam step along `g` (3 per voxel) with rate `lr`, then the values clamped to
    /// [0, 1].
    pub fn step(&mut self, g: &[f64], lr: f64) {
        let mut values = self.flat();
        self.adam.step(&mut values, g, lr);
        let data = values.chunks_exact(3).map(|c| [c[0].clamp(0.0, 1.0), c[1].clamp(0.0, 1.0), c[2].clamp(0.0, 1.0)]).collect();
        self.texture = Arc::new(self.texture.with_data(data).expect("clamped values are finite"));
    }
}

/// `scene` with the reflectance of shape `shape`'s BSDF given by `texture`: a new
/// material (the shape's, its reflectance textured) appended to the scene's materials and
/// assigned to the shape. Errors when the BSDF has no reflectance.
pub fn with_albedo(mut scene: Scene, shape: usize, texture: &Arc<VolumeTexture>) -> Result<Scene, String> {
    let old = &scene.materials[scene.shapes[shape].bsdf as usize];
    old.bsdf.supports_param(BsdfParam::Reflectance)?;
    let textures = BsdfTextures { reflectance: Some(Texture::Volume(texture.clone())), ..old.textures().cloned().unwrap_or_default() };
    let material = Material::new(old.bsdf.clone(), textures)?;
    scene.materials.push(material);
    scene.shapes[shape].bsdf = (scene.materials.len() - 1) as u32;
    Ok(scene)
}

/// Add the albedo grid of shape `shape` in `scene` (a scene from [`with_albedo`]) to
/// `space`; returns its block.
pub fn add_to_space(space: &mut ParamSpace, scene: &Scene, shape: usize) -> AppearanceBlock {
    space.add_bsdf_param(scene, scene.shapes[shape].bsdf, BsdfParam::Reflectance)
}
