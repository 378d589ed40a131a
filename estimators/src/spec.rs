//! Naming a parameter on the command line and building the scene at a perturbed value
//! of it for finite-difference references. ID is a shape's `id` in the scene file.
//!
//! - geometry: `translate:ID:x|y|z`, `rotate:ID:x|y|z`, `offset:ID`, `voxel:ID:i,j,k`;
//! - appearance (docs/math.md "Appearance parameters"): `albedo:ID[:r|g|b]` (the
//!   `reflectance` of shape ID's BSDF, `diffuse_reflectance` for the plastics),
//!   `specular:ID[:r|g|b]` (`specular_reflectance`), `roughness:ID` (`alpha`), and
//!   `emitter:ID[:r|g|b]` (what the emitter with `id` ID emits, or the area emitter on
//!   shape ID). Without a channel, all three move together (a grey change).

use std::ops::Range;
use std::sync::Arc;

use glam::DVec3;
use isopath_render::bsdf::BsdfParam;
use isopath_render::emitter::Emitter;
use isopath_render::scene::IntegratorKind;
use isopath_render::shape::{Geometry, Shape};
use isopath_render::{Color, Scene};
use isopath_sdf::ImplicitSurface;

use crate::appearance::emission_of;
use crate::params::{AppearanceKind, ParamKind, ParamSpace};
use crate::perturb::Perturbed;

/// A parsed parameter specification.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamSpec {
    /// A parameter that moves an implicit surface.
    Geometry(GeometrySpec),
    /// A parameter that changes what a material reflects or an emitter emits.
    Appearance(AppearanceSpec),
}

/// A geometric parameter: a shape and what it does to it.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometrySpec {
    /// Index of the shape in the scene.
    pub shape: usize,
    /// What the parameter does.
    pub target: SpecTarget,
}

/// An appearance parameter: which one, and which of its channels move.
#[derive(Clone, Debug, PartialEq)]
pub struct AppearanceSpec {
    /// The block it belongs to.
    pub kind: AppearanceKind,
    /// The channels that move (`0..3` for all of R, G, B; `0..1` for a roughness).
    pub channels: Range<usize>,
}

/// The parameter itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpecTarget {
    /// A scalar motion (translation, rotation about the bounding-box centre, offset).
    Scalar(ParamKind),
    /// One grid value, by its flat index in the grid (x fastest).
    Voxel(usize),
}

fn axis(name: &str) -> Result<DVec3, String> {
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
/// are fine on shapes that do not move. A textured BSDF is refused too: where its
/// texture coordinates go when the surface moves is not defined for implicit surfaces.
pub fn check_differentiable_material(scene: &Scene, shape: usize) -> Result<(), String> {
    let s = &scene.shapes[shape];
    let material = &scene.materials[s.bsdf as usize];
    if material.is_textured() {
        return Err(format!("shape '{}' has a textured BSDF: differentiating a textured surface is not supported", s.name));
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

fn channels(spec: &str, name: Option<&&str>) -> Result<Range<usize>, String> {
    match name.copied() {
        None => Ok(0..3),
        Some("r") => Ok(0..1),
        Some("g") => Ok(1..2),
        Some("b") => Ok(2..3),
        Some(other) => Err(format!("bad parameter '{spec}': unknown channel '{other}' (expected r, g or b)")),
    }
}

fn shape_named<'s>(scene: &'s Scene, id: &str) -> Result<(usize, &'s Shape), String> {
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
        }
    }

    /// The parameter space of this one parameter, and the indices the direction selects
    /// (each with weight 1: one index, or the three channels of a grey change).
    pub fn space(&self, scene: &Scene) -> (ParamSpace, Range<u32>) {
        match self {
            ParamSpec::Geometry(g) => {
                let (space, j) = g.space(scene);
                (space, j..j + 1)
            }
            ParamSpec::Appearance(a) => a.space(),
        }
    }

    /// `scene` with the parameter changed by `amount` (every selected channel).
    pub fn perturbed_scene(&self, scene: &Scene, amount: f64) -> Scene {
        match self {
            ParamSpec::Geometry(g) => g.perturbed_scene(scene, amount),
            ParamSpec::Appearance(a) => a.perturbed_scene(scene, amount),
        }
    }
}

impl AppearanceSpec {
    fn parse(spec: &str, parts: &[&str], scene: &Scene) -> Result<AppearanceSpec, String> {
        let bad = || format!("bad parameter '{spec}': expected albedo:ID[:r|g|b], specular:ID[:r|g|b], roughness:ID or emitter:ID[:r|g|b]");
        let (what, id, rest) = match parts {
            [what, id, rest @ ..] if rest.len() <= 1 => (*what, *id, rest),
            _ => return Err(bad()),
        };
        if what == "emitter" {
            let named = scene.emitter_names.iter().position(|n| !id.is_empty() && n == id);
            let emitter = match named {
                Some(k) => k as u32,
                None => {
                    let (_, s) = shape_named(scene, id).map_err(|e| format!("{e}; and no emitter has id '{id}'"))?;
                    s.emitter.ok_or_else(|| format!("shape '{id}' is not an emitter"))?
                }
            };
            if emission_of(&scene.emitters[emitter as usize]).is_none() {
                return Err(format!("emitter '{id}' is an environment map: its emission is not a parameter (texels are not supported)"));
            }
            return Ok(AppearanceSpec { kind: AppearanceKind::Emission { emitter }, channels: channels(spec, rest.first())? });
        }
        let param = match what {
            "albedo" | "reflectance" => BsdfParam::Reflectance,
            "specular" => BsdfParam::SpecularReflectance,
            _ => BsdfParam::Alpha,
        };
        let (_, shape) = shape_named(scene, id)?;
        let material = &scene.materials[shape.bsdf as usize];
        material.bsdf.supports_param(param).map_err(|e| format!("shape '{id}': {e}"))?;
        let textured = material.textures().is_some_and(|t| match param {
            BsdfParam::Reflectance => t.reflectance.is_some(),
            BsdfParam::SpecularReflectance => t.specular_reflectance.is_some(),
            BsdfParam::Alpha => t.alpha.is_some(),
        });
        if textured {
            return Err(format!("shape '{id}': its '{}' is a texture; texels are not a parameter yet", param.property()));
        }
        let channels = if param == BsdfParam::Alpha {
            if !rest.is_empty() {
                return Err(format!("bad parameter '{spec}': a roughness has no channels"));
            }
            0..1
        } else {
            channels(spec, rest.first())?
        };
        Ok(AppearanceSpec { kind: AppearanceKind::Bsdf { material: shape.bsdf, param }, channels })
    }

    /// Whether the estimators can differentiate this parameter: under `bdpt` an emission
    /// is followed as L/detach(L) (module [`crate::appearance`]), so a selected channel
    /// that emits nothing is refused there.
    pub fn check_differentiable(&self, scene: &Scene) -> Result<(), String> {
        if let AppearanceKind::Emission { emitter } = self.kind {
            let l = emission_of(&scene.emitters[emitter as usize]).expect("checked by parse").to_array();
            if scene.integrator.kind == IntegratorKind::Bdpt && self.channels.clone().any(|c| l[c] == 0.0) {
                return Err("bdpt differentiates an emission relative to its value: a channel that emits nothing has no derivative there (use the path integrator)".into());
            }
        }
        Ok(())
    }

    /// The parameter space of this block and the indices of the selected channels.
    pub fn space(&self) -> (ParamSpace, Range<u32>) {
        let mut space = ParamSpace::new();
        let block = match self.kind {
            AppearanceKind::Bsdf { material, param } => space.add_bsdf_param(material, param),
            AppearanceKind::Emission { emitter } => space.add_emission(emitter),
        };
        (space, block.first + self.channels.start as u32..block.first + self.channels.end as u32)
    }

    /// `scene` with the selected channels changed by `amount`. The emitter selection
    /// (by power) and a plastic's lobe-selection weight stay those of `scene`
    /// ([`isopath_render::bsdf::Bsdf::perturbed`]): they are sampling choices, and two
    /// renders with the same seed then make the same random decisions, so their
    /// difference is the derivative's without the noise of diverging samples.
    pub fn perturbed_scene(&self, scene: &Scene, amount: f64) -> Scene {
        let mut out = scene.clone();
        let bump = |c: &mut Color| {
            let mut a = c.to_array();
            self.channels.clone().for_each(|k| a[k] += amount);
            *c = Color::new(a[0], a[1], a[2]);
        };
        match self.kind {
            AppearanceKind::Bsdf { material, param } => {
                let m = &mut out.materials[material as usize];
                m.bsdf = m.bsdf.perturbed(param, self.channels.clone(), amount).expect("checked by parse");
            }
            AppearanceKind::Emission { emitter } => match &mut out.emitters[emitter as usize] {
                Emitter::Area { radiance: c, .. } | Emitter::Constant { radiance: c } => bump(c),
                Emitter::Point { intensity: c, .. } => bump(c),
                Emitter::Spot(s) => bump(&mut s.intensity),
                Emitter::Directional { irradiance: c, .. } => bump(c),
                Emitter::EnvMap(_) => unreachable!("refused by parse"),
            },
        }
        out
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
