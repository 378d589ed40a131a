//! `Scene`: a loaded scene file with its differentiable parameters.
//!
//! A `Scene` keeps the scene as loaded and the values the user has set: replaced grid
//! values (`ID.grid`) and scalar motions (`translate:ID:x`, `rotate:ID:x`, `offset:ID`,
//! the names the `derivative` tool takes, each a displacement from the loaded pose).
//! Renders, derivative images and gradients are taken at those values, with the
//! estimators' own calls (docs/architecture.md, "One gradient end to end").
//!
//! A shape's surface is rebuilt from the loaded one as grid → offset → rotations →
//! translations, so that the derivative with respect to each scalar is the derivative
//! of one more step of that motion applied to the current pose: exact for translations
//! and offsets, and for a rotation when the shape's other rotation axes are at zero
//! (rotations about different axes do not commute). Rotations turn about the loaded
//! bounding box's centre, carried along by the translation.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use isopath_autodiff::GradBuffer;
use isopath_estimators::driver::SHARDS;
use isopath_estimators::perturb::Perturbed;
use isopath_estimators::spec::{
    appearance_shape, appearance_values, with_appearance_values, with_geometry_of, AppearanceSpec, CameraSpec, LightSpec, ParamSpec,
    SpecTarget,
};
use isopath_estimators::AppearanceKind;
use isopath_estimators::{
    derivative_image, derivative_image_auto, gradient, AllocationSettings, Context, Goal, ParamKind, ParamSpace, TermOptions, TermRegistry,
};
use isopath_render::shape::{Geometry, Shape};
use isopath_render::{render, xml, RenderOptions, Scene};
use isopath_sdf::{GridSdf, ImplicitSurface, Interp};
use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{array_to_pixels, image_to_array};
use crate::grid::PyGrid;
use crate::value_error;

/// A scalar motion of a shape, in the order its surface is rebuilt.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Motion {
    Offset,
    Rotate(usize),
    Translate(usize),
}

/// A parameter named by the user.
#[derive(Clone, Debug)]
enum Param {
    /// Every value of a shape's grid (`ID.grid`).
    Grid(usize),
    /// A scalar motion (the kind carries the axis; a rotation's centre is the loaded one).
    Motion(usize, Motion, ParamKind),
    /// One grid value (`voxel:ID:i,j,k`), for derivative images only.
    Voxel(usize, usize),
    /// An appearance parameter (`albedo:ID`, `emitter:ID`, …): the whole block, or with
    /// a channel or texel (derivative images only).
    Appearance(AppearanceSpec),
    /// A light's translation or a spot's rotation (`light:ID:translate:x`), a
    /// displacement from the loaded pose.
    Light(LightSpec),
    /// The camera's translation or rotation (`camera:translate:x`), a displacement from
    /// the loaded pose.
    Camera(CameraSpec),
}

/// `value` as a finite float, or an error naming parameter `name`.
fn finite_float(name: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
    let v: f64 = value.extract().map_err(|_| value_error(format!("{name}: expected a float")))?;
    if !v.is_finite() {
        return Err(value_error(format!("{name}: {v} is not finite")));
    }
    Ok(v)
}

/// Set the displacement of `key` in `list` (kept in the order keys were first set).
fn set_displacement<K: PartialEq>(list: &mut Vec<(K, f64)>, key: K, v: f64) {
    match list.iter_mut().find(|(k, _)| *k == key) {
        Some(entry) => entry.1 = v,
        None => list.push((key, v)),
    }
}

/// The displacement of `key` in `list` (0 where it was never set).
fn displacement<K: PartialEq>(list: &[(K, f64)], key: &K) -> f64 {
    list.iter().find(|(k, _)| k == key).map_or(0.0, |e| e.1)
}

fn axis_index(e: DVec3) -> usize {
    if e.x != 0.0 {
        0
    } else if e.y != 0.0 {
        1
    } else {
        2
    }
}

fn unit(axis: usize) -> DVec3 {
    [DVec3::X, DVec3::Y, DVec3::Z][axis]
}

/// A scene and the parameter values set on it (see the module documentation).
#[pyclass(name = "Scene", module = "isopath._native")]
#[derive(Clone)]
pub struct PyScene {
    /// The scene as loaded (or as built by a studio).
    base: Scene,
    /// Where it was loaded from, for messages.
    origin: String,
    /// Grids replacing the loaded surfaces, by shape.
    grids: BTreeMap<usize, GridSdf>,
    /// Scalar displacements from the loaded pose, by shape and motion.
    motions: BTreeMap<(usize, Motion), f64>,
    /// Appearance values set (whole blocks, in the parameter vector's layout).
    appearance: Vec<(AppearanceKind, Vec<f64>)>,
    /// Light displacements from the loaded pose (translations, then rotations, in the
    /// order they were first set).
    lights: Vec<(LightSpec, f64)>,
    /// Camera displacements from the loaded pose, in the order they were first set.
    camera: Vec<(CameraSpec, f64)>,
    /// `base` with the values applied (film and sampler always current; the shapes only
    /// when `stale` is false).
    current: Scene,
    /// Whether values were set since `current` was built: it is rebuilt once, when next
    /// rendered or differentiated, however many values were set in between.
    stale: bool,
    /// Seconds spent in Rust by the last render, derivative or gradient call.
    last_seconds: f64,
}

impl PyScene {
    /// Wrap a scene built in Rust.
    pub fn from_scene(scene: Scene, origin: String) -> Self {
        PyScene {
            current: scene.clone(),
            base: scene,
            origin,
            grids: BTreeMap::new(),
            motions: BTreeMap::new(),
            appearance: Vec::new(),
            lights: Vec::new(),
            camera: Vec::new(),
            stale: false,
            last_seconds: 0.0,
        }
    }

    fn shape_index(&self, id: &str) -> PyResult<usize> {
        self.base.shapes.iter().position(|s| !id.is_empty() && s.name == id).ok_or_else(|| {
            let ids: Vec<&str> = self.base.shapes.iter().map(|s| s.name.as_str()).filter(|n| !n.is_empty()).collect();
            value_error(format!(
                "{}: no shape with id '{id}' (ids: {})",
                self.origin,
                if ids.is_empty() { "none".into() } else { ids.join(", ") }
            ))
        })
    }

    /// The loaded grid of shape `shape`, or the one set in its place.
    fn grid_of(&self, shape: usize) -> Option<&GridSdf> {
        self.grids.get(&shape).or_else(|| self.base.shapes[shape].implicit()?.as_grid())
    }

    fn parse(&self, name: &str) -> PyResult<Param> {
        if let Some(id) = name.strip_suffix(".grid") {
            let shape = self.shape_index(id)?;
            if self.grid_of(shape).is_none() {
                return Err(value_error(format!("shape '{id}' is not a grid (sdfgrid): it has no '{name}'")));
            }
            return Ok(Param::Grid(shape));
        }
        let spec =
            match ParamSpec::parse(name, &self.base).map_err(|e| value_error(format!("{e}; or ID.grid for every value of a grid")))? {
                ParamSpec::Geometry(g) => g,
                ParamSpec::Appearance(a) => return Ok(Param::Appearance(a)),
                ParamSpec::Light(l) => return Ok(Param::Light(l)),
                ParamSpec::Camera(c) => return Ok(Param::Camera(c)),
            };
        Ok(match spec.target {
            SpecTarget::Voxel(j) => Param::Voxel(spec.shape, j),
            SpecTarget::Scalar(kind) => {
                let motion = match kind {
                    ParamKind::Translate(e) => Motion::Translate(axis_index(e)),
                    ParamKind::Rotate { axis, .. } => Motion::Rotate(axis_index(axis)),
                    ParamKind::Offset => Motion::Offset,
                    ParamKind::GridValues => unreachable!("ParamSpec::parse makes no grid block"),
                };
                Param::Motion(spec.shape, motion, kind)
            }
        })
    }

    /// The translation currently applied to `shape`.
    fn translation_of(&self, shape: usize) -> DVec3 {
        (0..3).map(|a| unit(a) * self.motions.get(&(shape, Motion::Translate(a))).copied().unwrap_or(0.0)).sum()
    }

    /// The kind of a motion at the current pose (a rotation's centre moves with the shape).
    fn kind_now(&self, shape: usize, kind: ParamKind) -> ParamKind {
        match kind {
            ParamKind::Rotate { axis, centre } => ParamKind::Rotate { axis, centre: centre + self.translation_of(shape) },
            other => other,
        }
    }

    /// Rebuild `current` from `base` and the values set, if they changed.
    fn refresh(&mut self) {
        if !self.stale {
            return;
        }
        self.stale = false;
        let shapes: BTreeSet<usize> = self.grids.keys().copied().chain(self.motions.keys().map(|k| k.0)).collect();
        let mut scene = self.base.clone();
        for shape in shapes {
            let loaded = self.base.shapes[shape].implicit().expect("parameters are on implicit shapes").clone();
            let mut surface: Arc<dyn ImplicitSurface> = match self.grids.get(&shape) {
                Some(g) => Arc::new(g.clone()),
                None => loaded.clone(),
            };
            let centre = loaded.bounding_box().center();
            for (&(_, motion), &amount) in self.motions.range((shape, Motion::Offset)..=(shape, Motion::Translate(2))) {
                if amount == 0.0 {
                    continue;
                }
                let kind = match motion {
                    Motion::Offset => ParamKind::Offset,
                    Motion::Rotate(a) => ParamKind::Rotate { axis: unit(a), centre },
                    Motion::Translate(a) => ParamKind::Translate(unit(a)),
                };
                surface = Arc::new(Perturbed::along(surface, kind, amount));
            }
            // An analytic sphere keeps its emitter sampling only where it has not changed.
            let unchanged = !self.grids.contains_key(&shape) && Arc::ptr_eq(&surface, &loaded);
            let sphere = match &self.base.shapes[shape].geometry {
                Geometry::Implicit { sphere, .. } if unchanged => *sphere,
                _ => None,
            };
            let built = Shape::new(Geometry::Implicit { surface, sphere }, 0);
            scene = with_geometry_of(&scene, shape, &built);
        }
        for (kind, values) in &self.appearance {
            scene = with_appearance_values(&scene, *kind, values).expect("checked when set");
        }
        for (light, amount) in &self.lights {
            scene = light.perturbed_scene(&scene, *amount);
        }
        for (camera, amount) in &self.camera {
            scene = camera.perturbed_scene(&scene, *amount);
        }
        self.current = scene;
    }

    /// The parameter space of `params` at the current values (after [`Self::refresh`]),
    /// with each name's block.
    fn space_of(&self, params: &[Param]) -> PyResult<(ParamSpace, Vec<(u32, u32)>)> {
        let mut space = ParamSpace::new();
        let mut blocks = Vec::new();
        for p in params {
            let shape = match p {
                Param::Grid(s) | Param::Motion(s, ..) | Param::Voxel(s, _) => *s,
                Param::Light(l) => {
                    l.check_differentiable(&self.current).map_err(value_error)?;
                    blocks.push((l.add_to(&mut space).first, 1));
                    continue;
                }
                Param::Camera(c) => {
                    c.check_differentiable(&self.current).map_err(value_error)?;
                    blocks.push((c.add_to(&mut space).first, 1));
                    continue;
                }
                Param::Appearance(a) => {
                    a.check_differentiable(&self.current).map_err(value_error)?;
                    let b = match a.kind {
                        AppearanceKind::Bsdf { material, param } => space.add_bsdf_param(&self.current, material, param),
                        AppearanceKind::Emission { emitter } => space.add_emission(&self.current, emitter),
                    };
                    blocks.push((b.first, b.len));
                    continue;
                }
            };
            let surface = self.current.shapes[shape].implicit().expect("parameters are on implicit shapes").clone();
            if let Some(why) = surface.derivative_limitation() {
                return Err(value_error(format!("shape '{}' cannot be differentiated: {why}", self.base.shapes[shape].name)));
            }
            let block = match *p {
                Param::Grid(s) | Param::Voxel(s, _) => space.add_grid_values(s, surface.as_ref()),
                Param::Motion(s, _, kind) => match self.kind_now(s, kind) {
                    ParamKind::Translate(e) => space.add_translation(s, e),
                    ParamKind::Rotate { axis, centre } => space.add_rotation(s, axis, centre),
                    ParamKind::Offset => space.add_offset(s),
                    ParamKind::GridValues => unreachable!(),
                },
                Param::Appearance(_) | Param::Light(_) | Param::Camera(_) => unreachable!("handled above"),
            };
            blocks.push((block.first, block.len));
        }
        Ok((space, blocks))
    }

    fn seeds(&self, spp: Option<u32>, seed: Option<u64>) -> (u32, u64) {
        (spp.unwrap_or(self.current.sampler.spp).max(1), seed.unwrap_or(self.current.sampler.seed))
    }

    fn terms(terms: &str, options: TermOptions, boundary_scale: Option<f64>) -> PyResult<isopath_estimators::TermList> {
        let options = match boundary_scale {
            Some(s) if s > 0.0 && s.is_finite() => options.with_boundary_scale(s),
            Some(s) => return Err(value_error(format!("boundary_scale must be positive, got {s}"))),
            None => options,
        };
        TermRegistry::builtin().parse(terms, &options).map_err(value_error)
    }

    fn film(&self) -> (usize, usize) {
        (self.current.film.width, self.current.film.height)
    }
}

/// Load a Mitsuba 3 XML scene file; `params` override its `<default>`s (like Mitsuba's
/// `-D name=value`). A malformed file raises `ValueError` naming the line.
#[pyfunction]
#[pyo3(signature = (path, params=None))]
pub fn load(py: Python<'_>, path: PathBuf, params: Option<HashMap<String, String>>) -> PyResult<PyScene> {
    let mut defines: Vec<(String, String)> = params.unwrap_or_default().into_iter().collect();
    defines.sort();
    let scene = py.detach(|| xml::load_file(&path, &defines)).map_err(|e| value_error(e.to_string()))?;
    Ok(PyScene::from_scene(scene, path.display().to_string()))
}

#[pymethods]
impl PyScene {
    /// Film width in pixels.
    #[getter]
    fn width(&self) -> usize {
        self.current.film.width
    }

    /// Film height in pixels.
    #[getter]
    fn height(&self) -> usize {
        self.current.film.height
    }

    /// The scene file's samples per pixel.
    #[getter]
    fn spp(&self) -> u32 {
        self.current.sampler.spp
    }

    /// The scene file's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.current.sampler.seed
    }

    /// Seconds spent in Rust by the last render, derivative or gradient call.
    #[getter]
    fn last_seconds(&self) -> f64 {
        self.last_seconds
    }

    /// The ids of the scene's shapes (empty strings for shapes without one).
    fn shape_ids(&self) -> Vec<String> {
        self.base.shapes.iter().map(|s| s.name.clone()).collect()
    }

    /// Every differentiable parameter as (name, kind, shape): `ID.grid` (kind "grid",
    /// shape (nz, ny, nx)) for grids, then `translate:ID:x|y|z`, `rotate:ID:x|y|z` and
    /// `offset:ID` (shape ()) for every implicit shape with an id.
    fn parameters(&self) -> Vec<(String, String, Vec<usize>)> {
        let mut out = Vec::new();
        for (i, s) in self.base.shapes.iter().enumerate() {
            if s.name.is_empty() || s.implicit().is_none() {
                continue;
            }
            if let Some(g) = self.grid_of(i) {
                let [nx, ny, nz] = g.res();
                out.push((format!("{}.grid", s.name), "grid".to_string(), vec![nz, ny, nx]));
            }
            for kind in ["translate", "rotate"] {
                for a in ["x", "y", "z"] {
                    out.push((format!("{kind}:{}:{a}", s.name), kind.to_string(), vec![]));
                }
            }
            out.push((format!("offset:{}", s.name), "offset".to_string(), vec![]));
        }
        for (motion, kind) in [("translate", "camera_translate"), ("rotate", "camera_rotate")] {
            for a in ["x", "y", "z"] {
                out.push((format!("camera:{motion}:{a}"), kind.to_string(), vec![]));
            }
        }
        for name in self.base.emitter_names.iter().filter(|n| !n.is_empty()) {
            for (motion, kind) in [("translate", "light_translate"), ("rotate", "light_rotate")] {
                for a in ["x", "y", "z"] {
                    let spec = format!("light:{name}:{motion}:{a}");
                    if ParamSpec::parse(&spec, &self.base).is_ok() {
                        out.push((spec, kind.to_string(), vec![]));
                    }
                }
            }
        }
        for name in self.base.shapes.iter().map(|s| s.name.as_str()).chain(self.base.emitter_names.iter().map(String::as_str)) {
            if name.is_empty() {
                continue;
            }
            for what in ["albedo", "specular", "roughness", "emitter"] {
                if let Ok(ParamSpec::Appearance(a)) = ParamSpec::parse(&format!("{what}:{name}"), &self.base) {
                    out.push((format!("{what}:{name}"), what.to_string(), appearance_shape(&self.base, a.kind)));
                }
            }
        }
        out
    }

    /// Set a parameter: `ID.grid` takes a float32 array of shape (nz, ny, nx) (another
    /// shape changes the grid's resolution, same placement) or a `Grid`; a scalar motion
    /// takes a float, its displacement from the loaded pose.
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        match self.parse(name)? {
            Param::Grid(shape) => {
                let grid = if let Ok(g) = value.extract::<PyRef<'_, PyGrid>>() {
                    g.grid.clone()
                } else {
                    let a: PyReadonlyArrayDyn<'_, f32> =
                        value.extract().map_err(|_| value_error(format!("{name}: expected a float32 array or a Grid")))?;
                    let shape_of = a.shape().to_vec();
                    if shape_of.len() != 3 || shape_of.iter().any(|&n| n < 4) {
                        return Err(value_error(format!(
                            "{name}: expected an array of shape (nz, ny, nx), each at least 4, got {shape_of:?}"
                        )));
                    }
                    let values: Vec<f32> = a.as_array().iter().copied().collect();
                    if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
                        return Err(value_error(format!("{name}: value {bad} is not finite")));
                    }
                    let res = [shape_of[2], shape_of[1], shape_of[0]];
                    let old = self.grid_of(shape).expect("checked by parse");
                    if old.res() == res {
                        let mut g = old.clone();
                        g.set_data(values);
                        g
                    } else if old.is_interpolating() {
                        GridSdf::interpolating(res, values, old.to_world())
                    } else {
                        GridSdf::new(res, values, old.interp(), old.to_world())
                    }
                };
                self.grids.insert(shape, grid);
            }
            Param::Motion(shape, motion, _) => {
                self.motions.insert((shape, motion), finite_float(name, value)?);
            }
            Param::Voxel(..) => return Err(value_error(format!("{name}: set one voxel through ID.grid"))),
            Param::Light(l) => set_displacement(&mut self.lights, l, finite_float(name, value)?),
            Param::Camera(c) => set_displacement(&mut self.camera, c, finite_float(name, value)?),
            Param::Appearance(a) => {
                if !a.is_whole() {
                    return Err(value_error(format!("{name}: set the whole parameter (without a channel or texel)")));
                }
                let values: Vec<f64> = if let Ok(v) = value.extract::<f64>() {
                    vec![v]
                } else {
                    let arr: PyReadonlyArrayDyn<'_, f64> = value
                        .call_method1("astype", ("float64",))
                        .and_then(|x| x.extract())
                        .map_err(|_| value_error(format!("{name}: expected a float or an array")))?;
                    arr.as_array().iter().copied().collect()
                };
                self.refresh();
                with_appearance_values(&self.current, a.kind, &values).map_err(|e| value_error(format!("{name}: {e}")))?;
                self.appearance.retain(|(k, _)| *k != a.kind);
                self.appearance.push((a.kind, values));
            }
        }
        self.stale = true;
        Ok(())
    }

    /// A parameter's current value: the grid's values as a (nz, ny, nx) float32 array
    /// (an interpolating grid's samples), or a motion's displacement.
    fn get<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        match self.parse(name)? {
            Param::Grid(shape) => {
                let g = self.grid_of(shape).expect("checked by parse");
                let [nx, ny, nz] = g.res();
                Ok(PyArray1::from_vec(py, g.params().to_vec()).reshape([nz, ny, nx])?.into_any())
            }
            Param::Motion(shape, motion, _) => Ok(self.motions.get(&(shape, motion)).copied().unwrap_or(0.0).into_pyobject(py)?.into_any()),
            Param::Voxel(..) => Err(value_error(format!("{name}: read one voxel from ID.grid"))),
            Param::Light(l) => Ok(displacement(&self.lights, &l).into_pyobject(py)?.into_any()),
            Param::Camera(c) => Ok(displacement(&self.camera, &c).into_pyobject(py)?.into_any()),
            Param::Appearance(a) if !a.is_whole() => Err(value_error(format!("{name}: read the whole parameter"))),
            Param::Appearance(a) => {
                let set = self.appearance.iter().find(|(k, _)| *k == a.kind).map(|(_, v)| v.clone());
                let values = set.unwrap_or_else(|| appearance_values(&self.base, a.kind));
                let shape = appearance_shape(&self.base, a.kind);
                if shape.is_empty() {
                    return Ok(values[0].into_pyobject(py)?.into_any());
                }
                Ok(PyArray1::from_vec(py, values.iter().map(|&v| v as f32).collect()).reshape(shape)?.into_any())
            }
        }
    }

    /// The grid of shape `id` at its current values (a copy).
    fn grid(&self, id: &str) -> PyResult<PyGrid> {
        let shape = self.shape_index(id)?;
        self.grid_of(shape).map(|g| PyGrid { grid: g.clone() }).ok_or_else(|| value_error(format!("shape '{id}' is not a grid")))
    }

    /// An independent copy (the values set so far included).
    fn copy(&self) -> PyScene {
        self.clone()
    }

    /// Render at the current values: a (height, width, 3) float32 array of linear RGB.
    /// `spp` and `seed` default to the scene file's sampler; the same seed gives the
    /// same image as the `render` tool, bit for bit.
    #[pyo3(signature = (spp=None, seed=None))]
    fn render<'py>(&mut self, py: Python<'py>, spp: Option<u32>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        self.refresh();
        let (spp, seed) = self.seeds(spp, seed);
        let scene = &self.current;
        let start = Instant::now();
        let result = py.detach(|| render(scene, &RenderOptions { spp: Some(spp), seed: Some(seed), ..Default::default() }));
        self.last_seconds = start.elapsed().as_secs_f64();
        image_to_array(py, &result.image)
    }

    /// The derivative image ∂I/∂π along one parameter — a scalar name, `voxel:ID:i,j,k`,
    /// or `ID.grid` with `direction` (an array shaped like the grid) — as a
    /// (height, width, 3) float32 array. `terms`: "all" (those the scene needs) or a
    /// comma-separated list of interior, primary, secondary; `boundary_scale` as the
    /// `derivative` tool's. `error` (a target relative RMSE) or `budget` (seconds) choose
    /// each term's and each pixel's samples by a pilot, as the `derivative` tool does by
    /// default ([`isopath_estimators::allocate`]); they exclude `spp` and `boundary_scale`.
    #[pyo3(signature = (param, direction=None, spp=None, seed=None, terms="all", boundary_scale=None, error=None, budget=None))]
    #[allow(clippy::too_many_arguments)]
    fn derivative<'py>(
        &mut self,
        py: Python<'py>,
        param: &str,
        direction: Option<PyReadonlyArrayDyn<'py, f32>>,
        spp: Option<u32>,
        seed: Option<u64>,
        terms: &str,
        boundary_scale: Option<f64>,
        error: Option<f64>,
        budget: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let goal = match (error, budget) {
            (None, None) => None,
            (Some(e), None) if e > 0.0 && e.is_finite() => Some(Goal::RelativeError(e)),
            (None, Some(t)) if t > 0.0 && t.is_finite() => Some(Goal::Seconds(t)),
            (Some(_), Some(_)) => return Err(value_error("give error or budget, not both")),
            _ => return Err(value_error("error and budget must be positive")),
        };
        if goal.is_some() && (spp.is_some() || boundary_scale.is_some()) {
            return Err(value_error("error and budget choose the samples: they exclude spp and boundary_scale"));
        }
        let p = self.parse(param)?;
        self.refresh();
        let (space, blocks) = self.space_of(std::slice::from_ref(&p))?;
        let first = blocks[0].0 as usize;
        let mut d = vec![0.0f64; space.len()];
        match (&p, direction) {
            (Param::Appearance(a), None) => {
                let (_, selected) = a.space(&self.current);
                (0..space.len() as u32).filter(|j| selected.contains(j)).for_each(|j| d[j as usize] = 1.0);
            }
            (Param::Grid(_), Some(dir)) => {
                if dir.len() != blocks[0].1 as usize {
                    return Err(value_error(format!("direction: {} values for a grid of {}", dir.len(), blocks[0].1)));
                }
                for (k, v) in dir.as_array().iter().enumerate() {
                    d[first + k] = *v as f64;
                }
            }
            (Param::Grid(_), None) => return Err(value_error(format!("{param}: give a direction (an array shaped like the grid)"))),
            (Param::Voxel(_, j), None) => d[first + j] = 1.0,
            (Param::Motion(..) | Param::Light(_) | Param::Camera(_), None) => d[first] = 1.0,
            (_, Some(_)) => return Err(value_error(format!("{param}: a direction is taken only with ID.grid"))),
        }
        let terms = Self::terms(terms, TermOptions::images(), boundary_scale)?;
        let (spp, seed) = self.seeds(spp, seed);
        let (w, h) = self.film();
        let scene = &self.current;
        let start = Instant::now();
        let img = py.detach(|| {
            let ctx = Context::new(scene, &space, spp, seed);
            match goal {
                Some(goal) => {
                    derivative_image_auto(&ctx, &terms, &|j| d[j as usize], &AllocationSettings { goal, ..AllocationSettings::default() }).0
                }
                None => derivative_image(&ctx, &terms, &|j| d[j as usize]),
            }
        });
        self.last_seconds = start.elapsed().as_secs_f64();
        let flat: Vec<f32> = img.pixels.iter().flat_map(|p| p.map(|v| v as f32)).collect();
        PyArray1::from_vec(py, flat).reshape([h, w, 3])
    }

    /// ∂Loss/∂π for each name of `params`, given the image adjoint ∂Loss/∂I (a
    /// (height, width, 3) float32 array): a dict from name to a float32 array shaped like
    /// the parameter (grids (nz, ny, nx); an interpolating grid's gradient is with
    /// respect to its samples) or a float. All names share one backward pass.
    #[pyo3(signature = (adjoint, params, spp=None, seed=None, terms="all", boundary_scale=None))]
    #[allow(clippy::too_many_arguments)]
    fn gradient<'py>(
        &mut self,
        py: Python<'py>,
        adjoint: PyReadonlyArray3<'py, f32>,
        params: Vec<String>,
        spp: Option<u32>,
        seed: Option<u64>,
        terms: &str,
        boundary_scale: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let parsed: Vec<Param> = params.iter().map(|n| self.parse(n)).collect::<PyResult<_>>()?;
        if let Some(i) = parsed.iter().position(|p| matches!(p, Param::Voxel(..))) {
            return Err(value_error(format!("{}: the gradient of one voxel is an entry of ID.grid's", params[i])));
        }
        if let Some(i) = parsed.iter().position(|p| matches!(p, Param::Appearance(a) if !a.is_whole())) {
            return Err(value_error(format!("{}: a gradient is of the whole parameter (without a channel or texel)", params[i])));
        }
        let (w, h) = self.film();
        let adjoint = array_to_pixels(&adjoint, w, h, "the adjoint")?;
        if adjoint.iter().flatten().any(|v| !v.is_finite()) {
            return Err(value_error("the adjoint has a non-finite value"));
        }
        self.refresh();
        let (space, blocks) = self.space_of(&parsed)?;
        let terms = Self::terms(terms, TermOptions::gradients(), boundary_scale)?;
        let (spp, seed) = self.seeds(spp, seed);
        let scene = &self.current;
        let start = Instant::now();
        let g = py.detach(|| {
            let mut buf = GradBuffer::<f32>::new(space.len(), SHARDS);
            gradient(&Context::new(scene, &space, spp, seed), &terms, &adjoint, &mut buf);
            buf.reduce()
        });
        self.last_seconds = start.elapsed().as_secs_f64();
        let out = PyDict::new(py);
        for ((name, p), b) in params.iter().zip(&parsed).zip(&blocks) {
            let values = &g[b.0 as usize..(b.0 + b.1) as usize];
            match p {
                Param::Appearance(a) => {
                    let shape = appearance_shape(&self.current, a.kind);
                    if shape.is_empty() {
                        out.set_item(name, values[0])?;
                    } else {
                        out.set_item(name, PyArray1::from_vec(py, values.to_vec()).reshape(shape)?)?;
                    }
                }
                Param::Grid(shape) => {
                    let [nx, ny, nz] = self.grid_of(*shape).expect("checked by parse").res();
                    let arr = PyArray1::from_vec(py, values.iter().map(|&v| v as f32).collect()).reshape([nz, ny, nx])?;
                    out.set_item(name, arr)?;
                }
                _ => out.set_item(name, values[0])?,
            }
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        let ids: Vec<&str> = self.base.shapes.iter().map(|s| s.name.as_str()).filter(|n| !n.is_empty()).collect();
        format!(
            "Scene('{}', {}×{}, {} shapes{}{})",
            self.origin,
            self.current.film.width,
            self.current.film.height,
            self.base.shapes.len(),
            if ids.is_empty() { String::new() } else { format!(": {}", ids.join(", ")) },
            if self.grids.is_empty()
                && self.motions.is_empty()
                && self.appearance.is_empty()
                && self.lights.is_empty()
                && self.camera.is_empty()
            {
                ""
            } else {
                ", values set"
            }
        )
    }
}

/// Interp of a grid as the XML name.
pub fn interp_name(g: &GridSdf) -> &'static str {
    match (g.interp(), g.is_interpolating()) {
        (Interp::Linear, _) => "linear",
        (Interp::Cubic, true) => "cubic_interpolating",
        (Interp::Cubic, false) => "cubic",
    }
}
