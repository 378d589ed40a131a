//! Naming the camera's motion: `camera:translate:x|y|z`, the translation of the sensor
//! along a world axis, or `camera:rotate:x|y|z`, its rotation (radians) about a world
//! axis through its position; and the scene seen from the moved camera.

use glam::{DAffine3, DQuat, DVec3};
use isopath_render::math::Transform;
use isopath_render::scene::IntegratorKind;
use isopath_render::Scene;

use super::{axis, Selected};
use crate::params::{CameraMotion, ParamSpace};

/// A translation or rotation of the camera about a world axis.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSpec {
    /// Unit world axis.
    pub axis: DVec3,
    /// Whether it is a rotation (about the axis through the camera's position).
    pub rotation: bool,
}

impl CameraSpec {
    /// Parse `camera:translate:x|y|z` or `camera:rotate:x|y|z` (split at ':' into `parts`).
    pub(super) fn parse(spec: &str, parts: &[&str]) -> Result<CameraSpec, String> {
        let [_, motion @ ("translate" | "rotate"), a] = parts else {
            return Err(format!("bad parameter '{spec}': expected camera:translate:x|y|z or camera:rotate:x|y|z"));
        };
        Ok(CameraSpec { axis: axis(a)?, rotation: *motion == "rotate" })
    }

    /// Whether the estimators can differentiate the camera's motion in `scene`. Refused:
    /// `bdpt` (its replay holds the camera vertex fixed); bitmap and checkerboard
    /// textures (the first vertex slides over the surface, and where its texture
    /// coordinates go is not followed); transmissive and purely specular BSDFs (the
    /// direction a delta lobe sends the moving camera ray is not re-derived).
    pub fn check_differentiable(&self, scene: &Scene) -> Result<(), String> {
        if scene.integrator.kind == IntegratorKind::Bdpt {
            return Err(
                "the camera's motion is differentiated under the path integrator only (bdpt replays the camera vertex as fixed)".into()
            );
        }
        for (i, s) in scene.shapes.iter().enumerate() {
            let name = if s.name.is_empty() { format!("#{i}") } else { format!("'{}'", s.name) };
            let material = &scene.materials[s.bsdf as usize];
            if material.has_uv_texture() {
                return Err(format!(
                    "shape {name} has a bitmap or checkerboard texture: under camera motion the seen point slides over it, and its texture coordinates are not followed (a volume texture is supported)"
                ));
            }
            if material.bsdf.is_transmissive() || material.bsdf.is_pure_delta() {
                return Err(format!(
                    "shape {name} has a {} BSDF: the direction its delta lobe sends a moving camera ray is not re-derived",
                    material.bsdf.plugin_name()
                ));
            }
        }
        Ok(())
    }

    /// Add this motion to `space`; returns it.
    pub fn add_to(&self, space: &mut ParamSpace) -> CameraMotion {
        if self.rotation {
            space.add_camera_rotation(self.axis)
        } else {
            space.add_camera_translation(self.axis)
        }
    }

    /// The parameter space of this motion and its one index.
    pub fn space(&self) -> (ParamSpace, Selected) {
        let mut space = ParamSpace::new();
        let m = self.add_to(&mut space);
        (space, Selected::one(m.first))
    }

    /// `scene` seen from the camera moved by `amount` along (or about) the axis.
    pub fn perturbed_scene(&self, scene: &Scene, amount: f64) -> Scene {
        let mut out = scene.clone();
        out.camera = moved_camera(&scene.camera, self.axis, self.rotation, amount);
        out
    }
}

/// `camera` translated by `amount` along world `axis`, or rotated by `amount` radians
/// about `axis` through its position.
pub fn moved_camera(
    camera: &isopath_render::camera::PerspectiveCamera,
    axis: DVec3,
    rotation: bool,
    amount: f64,
) -> isopath_render::camera::PerspectiveCamera {
    let c = camera.position();
    let motion = if rotation {
        DAffine3::from_translation(c) * DAffine3::from_quat(DQuat::from_axis_angle(axis, amount)) * DAffine3::from_translation(-c)
    } else {
        DAffine3::from_translation(axis * amount)
    };
    let to_world = Transform::new(motion * camera.to_world.m).expect("a rigid motion keeps the camera transform invertible");
    camera.with_to_world(to_world)
}
