//! Naming a parameter on the command line and building the scene at a perturbed value
//! of it for finite-difference references. ID is a shape's `id` in the scene file.
//!
//! - geometry: `translate:ID:x|y|z`, `rotate:ID:x|y|z`, `offset:ID`, `voxel:ID:i,j,k`;
//! - appearance (docs/math.md "Appearance parameters"; [`AppearanceSpec`]):
//!   `albedo:ID[:TEXEL][:r|g|b]` (the `reflectance` of shape ID's BSDF,
//!   `diffuse_reflectance` for the plastics), `specular:ID[:TEXEL][:r|g|b]`
//!   (`specular_reflectance`), `roughness:ID` (`alpha`), and `emitter:ID[:r|g|b]` (what
//!   the emitter with `id` ID emits, or the area emitter on shape ID). TEXEL is `i,j` of
//!   a bitmap or `i,j,k` of a volume texture; without it every texel moves, without a
//!   channel all three (a grey change);
//! - a light's motion ([`LightSpec`]): `light:ID:translate:x|y|z` (a point or spot light);
//! - the camera's motion ([`CameraSpec`]): `camera:translate:x|y|z`, `camera:rotate:x|y|z`.

mod appearance;
mod camera;
mod light;

use std::sync::Arc;

use glam::DVec3;
use isopath_render::shape::{Geometry, Shape};
use isopath_render::Scene;
use isopath_sdf::ImplicitSurface;

pub use appearance::{appearance_shape, appearance_values, with_appearance_values, AppearanceSpec, Selected};
pub use camera::{moved_camera, CameraSpec};
pub use light::LightSpec;

use crate::params::{ParamKind, ParamSpace};
use crate::perturb::Perturbed;

/// A parsed parameter specification.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamSpec {
    /// A parameter that moves an implicit surface.
    Geometry(GeometrySpec),
    /// A parameter that changes what a material reflects or an emitter emits.
    Appearance(AppearanceSpec),
    /// The translation of a point or spot light.
    Light(LightSpec),
    /// The translation or rotation of the camera.
    Camera(CameraSpec),
}

/// A geometric parameter: a shape and what it does to it.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometrySpec {
    /// Index of the shape in the scene.
    pub shape: usize,
    /// What the parameter does.
    pub target: SpecTarget,
}

/// The parameter itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpecTarget {
    /// A scalar motion (translation, rotation about the bounding-box centre, offset).
    Scalar(ParamKind),
    /// One grid value, by its flat index in the grid (x fastest).
    Voxel(usize),
}

pub(crate) fn axis(name: &str) -> Result<DVec3, String> {
    match name {
        "x" => Ok(DVec3::X),
        "y" => Ok(DVec3::Y),
        "z" => Ok(DVec3::Z),
        other => Err(format!("unknown axis '{other}' (expected x, y or z)")),
    }
}

/// Refuse a differentiated shape whose BSDF the estimators cannot follow when the
/// surface moves: a transmissive one (`dielectric`, `roughdielectric`: the refracted
/// paths through a moving interface are not replayed) or a purely specular one
/// (`conductor`: its reflected direction would move with the normal). Such materials
/// are fine on shapes that do not move. A bitmap or checkerboard texture is refused too:
/// where its texture coordinates go when the surface moves is not defined for implicit
/// surfaces; a volume texture is looked up by position and follows the moving point.
pub fn check_differentiable_material(scene: &Scene, shape: usize) -> Result<(), String> {
    let s = &scene.shapes[shape];
    let material = &scene.materials[s.bsdf as usize];
    if material.has_uv_texture() {
        return Err(format!(
            "shape '{}' has a bitmap or checkerboard texture: a moving implicit surface has no texture coordinates (a volume texture, looked up by position, is supported)",
            s.name
        ));
    }
    let bsdf = &material.bsdf;
    if bsdf.is_transmissive() || bsdf.is_pure_delta() {
        return Err(format!(
            "shape '{}' has a {} BSDF: differentiating a {} surface is not supported (use it on shapes that do not move)",
            s.name,
            bsdf.plugin_name(),
            if bsdf.is_transmissive() { "transmissive" } else { "purely specular" }
        ));
    }
    Ok(())
}

/// The boundary terms' blind spot in `scene`, as a sentence for reports, or `None`: the
/// shapes whose BSDF has a delta lobe (`conductor`, `dielectric`, `plastic`'s coating).
/// A silhouette or shadow seen from the camera only through such a lobe (a reflection
/// in a mirror, a shadow behind glass) is reached by neither boundary term, because
/// their camera connections cannot pass a delta lobe (docs/math.md "Materials and
/// textures", "In the estimators"); its derivative is missing, while the interior term
/// follows delta chains. Scenes without delta lobes get `None`.
pub fn delta_lobe_blind_spot(scene: &Scene) -> Option<String> {
    let names: Vec<String> = scene
        .shapes
        .iter()
        .enumerate()
        .filter(|(_, s)| scene.materials[s.bsdf as usize].bsdf.has_delta())
        .map(|(i, s)| {
            let name = if s.name.is_empty() { format!("#{i}") } else { format!("'{}'", s.name) };
            format!("{name} ({})", scene.materials[s.bsdf as usize].bsdf.plugin_name())
        })
        .collect();
    if names.is_empty() {
        return None;
    }
    Some(format!("silhouettes and shadows seen only through the delta lobes of {} are not differentiated", names.join(", ")))
}

pub(crate) fn shape_named<'s>(scene: &'s Scene, id: &str) -> Result<(usize, &'s Shape), String> {
    let found = scene.shapes.iter().enumerate().find(|(_, s)| !id.is_empty() && s.name == id);
    found.ok_or_else(|| {
        let ids: Vec<&str> = scene.shapes.iter().map(|s| s.name.as_str()).filter(|n| !n.is_empty()).collect();
        format!("no shape with id '{id}' (ids in the scene: {})", if ids.is_empty() { "none".to_string() } else { ids.join(", ") })
    })
}

impl ParamSpec {
    /// Parse `spec` against `scene`'s shape (and emitter) ids.
    pub fn parse(spec: &str, scene: &Scene) -> Result<ParamSpec, String> {
        let parts: Vec<&str> = spec.split(':').collect();
        match parts.first().copied() {
            Some("albedo" | "reflectance" | "specular" | "roughness" | "emitter") => {
                AppearanceSpec::parse(spec, &parts, scene).map(ParamSpec::Appearance)
            }
            Some("light") => LightSpec::parse(spec, &parts, scene).map(ParamSpec::Light),
            Some("camera") => CameraSpec::parse(spec, &parts).map(ParamSpec::Camera),
            _ => GeometrySpec::parse(spec, scene).map(ParamSpec::Geometry),
        }
    }

    /// Whether the estimators can differentiate with respect to this parameter (see
    /// [`GeometrySpec::check_differentiable`], [`AppearanceSpec::check_differentiable`]).
    /// Finite differences ([`ParamSpec::perturbed_scene`]) need only forward renders and
    /// work regardless.
    pub fn check_differentiable(&self, scene: &Scene) -> Result<(), String> {
        match self {
            ParamSpec::Geometry(g) => g.check_differentiable(scene),
            ParamSpec::Appearance(a) => a.check_differentiable(scene),
            ParamSpec::Light(l) => l.check_differentiable(scene),
            ParamSpec::Camera(c) => c.check_differentiable(scene),
        }
    }

    /// The parameter space of this one parameter, and the indices the direction selects
    /// (each with weight 1: one index, the three channels of a grey change, or every
    /// texel of a texture).
    pub fn space(&self, scene: &Scene) -> (ParamSpace, Selected) {
        match self {
            ParamSpec::Geometry(g) => {
                let (space, j) = g.space(scene);
                (space, Selected::one(j))
            }
            ParamSpec::Appearance(a) => a.space(scene),
            ParamSpec::Light(l) => l.space(),
            ParamSpec::Camera(c) => c.space(),
        }
    }

    /// `scene` with the parameter changed by `amount` (every selected channel).
    pub fn perturbed_scene(&self, scene: &Scene, amount: f64) -> Scene {
        match self {
            ParamSpec::Geometry(g) => g.perturbed_scene(scene, amount),
            ParamSpec::Appearance(a) => a.perturbed_scene(scene, amount),
            ParamSpec::Light(l) => l.perturbed_scene(scene, amount),
            ParamSpec::Camera(c) => c.perturbed_scene(scene, amount),
        }
    }
}

impl GeometrySpec {
    /// Parse a geometric `spec` against `scene`'s shape ids.
    pub fn parse(spec: &str, scene: &Scene) -> Result<GeometrySpec, String> {
        let parts: Vec<&str> = spec.split(':').collect();
        let find = |id: &str| -> Result<(usize, &Shape), String> {
            let (i, s) = shape_named(scene, id)?;
            if s.implicit().is_none() {
                return Err(format!("shape '{id}' is not an implicit surface; only implicit surfaces are differentiable"));
            }
            check_differentiable_material(scene, i)?;
            Ok((i, s))
        };
        let bad = || {
            format!(
                "bad parameter '{spec}': expected translate:ID:x|y|z, rotate:ID:x|y|z, offset:ID, voxel:ID:i,j,k, \
                 albedo:ID[:r|g|b], specular:ID[:r|g|b], roughness:ID or emitter:ID[:r|g|b]"
            )
        };
        match parts.as_slice() {
            ["translate", id, a] => Ok(GeometrySpec { shape: find(id)?.0, target: SpecTarget::Scalar(ParamKind::Translate(axis(a)?)) }),
            ["rotate", id, a] => {
                let (i, s) = find(id)?;
                let centre = s.implicit().expect("checked").bounding_box().center();
                Ok(GeometrySpec { shape: i, target: SpecTarget::Scalar(ParamKind::Rotate { axis: axis(a)?, centre }) })
            }
            ["offset", id] => Ok(GeometrySpec { shape: find(id)?.0, target: SpecTarget::Scalar(ParamKind::Offset) }),
            ["voxel", id, ijk] => {
                let (i, s) = find(id)?;
                let surface = s.implicit().expect("checked");
                let res = surface.grid_resolution().ok_or_else(|| format!("shape '{id}' is not a grid: it has no voxels"))?;
                let c: Vec<usize> = ijk.split(',').map(|v| v.trim().parse::<usize>()).collect::<Result<_, _>>().map_err(|_| bad())?;
                if c.len() != 3 {
                    return Err(bad());
                }
                if (0..3).any(|d| c[d] >= res[d]) {
                    return Err(format!("voxel {},{},{} is outside the {}×{}×{} grid of '{id}'", c[0], c[1], c[2], res[0], res[1], res[2]));
                }
                Ok(GeometrySpec { shape: i, target: SpecTarget::Voxel((c[2] * res[1] + c[1]) * res[0] + c[0]) })
            }
            _ => Err(bad()),
        }
    }

    /// Whether the estimators can differentiate with respect to this parameter: an error
    /// naming the shape and the reason where its surface refuses derivatives
    /// ([`ImplicitSurface::derivative_limitation`]: trilinear grids).
    pub fn check_differentiable(&self, scene: &Scene) -> Result<(), String> {
        let s = &scene.shapes[self.shape];
        match s.implicit().and_then(|surface| surface.derivative_limitation()) {
            None => Ok(()),
            Some(why) => {
                let name = if s.name.is_empty() { format!("#{}", self.shape) } else { format!("'{}'", s.name) };
                Err(format!("shape {name} cannot be differentiated: {why}"))
            }
        }
    }

    /// The parameter space of this one parameter and the direction selecting it.
    pub fn space(&self, scene: &Scene) -> (ParamSpace, u32) {
        let mut space = ParamSpace::new();
        let index = match self.target {
            SpecTarget::Scalar(ParamKind::Translate(e)) => space.add_translation(self.shape, e).first,
            SpecTarget::Scalar(ParamKind::Rotate { axis, centre }) => space.add_rotation(self.shape, axis, centre).first,
            SpecTarget::Scalar(ParamKind::Offset) => space.add_offset(self.shape).first,
            SpecTarget::Scalar(ParamKind::GridValues) => unreachable!("not produced by parse"),
            SpecTarget::Voxel(j) => {
                let surface = scene.shapes[self.shape].implicit().expect("checked by parse");
                space.add_grid_values(self.shape, surface.as_ref()).first + j as u32
            }
        };
        (space, index)
    }

    /// `scene` with the parameter changed by `amount`.
    pub fn perturbed_scene(&self, scene: &Scene, amount: f64) -> Scene {
        let surface = scene.shapes[self.shape].implicit().expect("checked by parse").clone();
        let moved: Arc<dyn ImplicitSurface> = match self.target {
            SpecTarget::Scalar(kind) => Arc::new(Perturbed::along(surface, kind, amount)),
            SpecTarget::Voxel(j) => Arc::new(Perturbed::param(surface, j, amount)),
        };
        replace_surface(scene, self.shape, moved)
    }
}

/// `scene` with the surface of shape `shape` replaced (bounding box recomputed, material,
/// emitter, flip and name kept).
pub fn replace_surface(scene: &Scene, shape: usize, surface: Arc<dyn ImplicitSurface>) -> Scene {
    with_geometry_of(scene, shape, &Shape::new(Geometry::Implicit { surface, sphere: None }, 0))
}

/// `scene` with the geometry of shape `shape` (and what is derived from it: bounding box,
/// occupancy grid, area) taken from `built`, its material, emitter, flip and name kept.
/// Many scenes sharing one new surface (the views of an optimization step) build its
/// [`Shape`] — whose occupancy grid costs range bounds over the whole box — once.
pub fn with_geometry_of(scene: &Scene, shape: usize, built: &Shape) -> Scene {
    let mut out = scene.clone();
    let old = &scene.shapes[shape];
    let mut s = built.clone();
    s.bsdf = old.bsdf;
    s.emitter = old.emitter;
    s.flip_normals = old.flip_normals;
    s.name = old.name.clone();
    out.shapes[shape] = s;
    out.rebuild_accel();
    out
}
