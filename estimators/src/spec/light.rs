//! Naming a light's motion: `light:ID:translate:x|y|z`, the translation of the point or
//! spot light with `id` ID, or `light:ID:rotate:x|y|z`, the rotation (radians) of a spot
//! about an axis through its position; and the scene at a moved light.

use glam::{DQuat, DVec3};
use isopath_render::emitter::Emitter;
use isopath_render::math::Frame;
use isopath_render::scene::IntegratorKind;
use isopath_render::Scene;

use super::{axis, Selected};
use crate::params::{LightMotion, ParamSpace};

/// The translation of a point or spot light along a unit axis, or a spot's rotation.
#[derive(Clone, Debug, PartialEq)]
pub struct LightSpec {
    /// The emitter.
    pub emitter: u32,
    /// Unit axis.
    pub axis: DVec3,
    /// Whether it is a rotation.
    pub rotation: bool,
}

impl LightSpec {
    /// Parse `light:ID:translate:x|y|z` (split at ':' into `parts`) against `scene`.
    pub(super) fn parse(spec: &str, parts: &[&str], scene: &Scene) -> Result<LightSpec, String> {
        let [_, id, motion @ ("translate" | "rotate"), a] = parts else {
            return Err(format!("bad parameter '{spec}': expected light:ID:translate:x|y|z or light:ID:rotate:x|y|z"));
        };
        let rotation = *motion == "rotate";
        let emitter = scene.emitter_names.iter().position(|n| !id.is_empty() && n == id).ok_or_else(|| {
            let ids: Vec<&str> = scene.emitter_names.iter().map(String::as_str).filter(|n| !n.is_empty()).collect();
            format!("no emitter with id '{id}' (emitter ids in the scene: {})", if ids.is_empty() { "none".into() } else { ids.join(", ") })
        })?;
        match &scene.emitters[emitter] {
            Emitter::Point { .. } if rotation => {
                Err(format!("emitter '{id}' is a point light: it sends the same everywhere, a rotation changes nothing"))
            }
            Emitter::Point { .. } | Emitter::Spot(_) => Ok(LightSpec { emitter: emitter as u32, axis: axis(a)?, rotation }),
            Emitter::Directional { .. } | Emitter::Constant { .. } | Emitter::EnvMap(_) => {
                Err(format!("emitter '{id}' is at infinity: it has no position to translate"))
            }
            Emitter::Area { .. } => Err(format!("emitter '{id}' is an area light: its motion is its shape's (not supported)")),
        }
    }

    /// Whether the estimators can differentiate this motion: not under `bdpt`, whose
    /// replay holds light vertices fixed.
    pub fn check_differentiable(&self, scene: &Scene) -> Result<(), String> {
        if scene.integrator.kind == IntegratorKind::Bdpt {
            return Err("a light's motion is differentiated under the path integrator only (bdpt replays light vertices as fixed)".into());
        }
        Ok(())
    }

    /// Add this motion to `space`; returns it.
    pub fn add_to(&self, space: &mut ParamSpace) -> LightMotion {
        if self.rotation {
            space.add_light_rotation(self.emitter, self.axis)
        } else {
            space.add_light_translation(self.emitter, self.axis)
        }
    }

    /// The parameter space of this motion and its one index.
    pub fn space(&self) -> (ParamSpace, Selected) {
        let mut space = ParamSpace::new();
        let m = self.add_to(&mut space);
        (space, Selected::one(m.first))
    }

    /// `scene` with the light moved by `amount` along the axis.
    pub fn perturbed_scene(&self, scene: &Scene, amount: f64) -> Scene {
        let mut out = scene.clone();
        match &mut out.emitters[self.emitter as usize] {
            Emitter::Spot(s) if self.rotation => s.frame = Frame::from_normal(DQuat::from_axis_angle(self.axis, amount) * s.frame.n),
            Emitter::Point { position, .. } => *position += self.axis * amount,
            Emitter::Spot(s) => s.position += self.axis * amount,
            _ => unreachable!("refused by parse"),
        }
        out
    }
}
