//! The synthetic capture of the `optimize` example (`Studio`: cameras around the
//! object, a constant environment and a light at each camera), and the helpers that
//! let a Python loop make the same random choices as the Rust optimizer: its random
//! streams (`stream_seed`) and its view batches (`view_batch`).

use std::sync::Arc;

use glam::DVec3;
use isopath_estimators::optim::inverse;
use isopath_estimators::optim::views::{self, Studio};
use isopath_render::Color;
use pyo3::prelude::*;

use crate::grid::PyGrid;
use crate::scene::PyScene;
use crate::value_error;

/// The id the studio gives its object (shape 0): its grid is `object.grid`.
const OBJECT_ID: &str = "object";

/// The `optimize` example's studio; the defaults are its job keys' defaults.
#[pyclass(name = "Studio", module = "isopath._native")]
#[derive(Clone)]
pub struct PyStudio {
    studio: Studio,
}

#[pymethods]
impl PyStudio {
    /// Every argument left out takes the `optimize` job's default ([`Studio::default`]).
    #[new]
    #[pyo3(signature = (views=None, center=None, distance=None, fov=None, size=None, albedo=None, environment=None, headlight=None, max_depth=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        views: Option<usize>,
        center: Option<(f64, f64, f64)>,
        distance: Option<f64>,
        fov: Option<f64>,
        size: Option<(usize, usize)>,
        albedo: Option<(f64, f64, f64)>,
        environment: Option<f64>,
        headlight: Option<f64>,
        max_depth: Option<i32>,
    ) -> PyResult<Self> {
        let d = Studio::default();
        let studio = Studio {
            views: views.unwrap_or(d.views),
            center: center.map_or(d.center, |c| DVec3::new(c.0, c.1, c.2)),
            distance: distance.unwrap_or(d.distance),
            fov: fov.unwrap_or(d.fov),
            size: size.unwrap_or(d.size),
            albedo: albedo.map_or(d.albedo, |a| Color::new(a.0, a.1, a.2)),
            environment: environment.unwrap_or(d.environment),
            headlight: headlight.unwrap_or(d.headlight),
            max_depth: max_depth.unwrap_or(d.max_depth),
        };
        let s = &studio;
        if s.views == 0 || s.size.0 == 0 || s.size.1 == 0 || !(s.distance > 0.0) || !(s.fov > 0.0 && s.fov < 180.0) {
            return Err(value_error("Studio: views, size and distance must be positive and fov in (0, 180)"));
        }
        Ok(PyStudio { studio })
    }

    /// Number of views.
    #[getter]
    fn views(&self) -> usize {
        self.studio.views
    }

    /// The camera positions, one (x, y, z) per view.
    fn eyes(&self) -> Vec<(f64, f64, f64)> {
        self.studio.eyes().iter().map(|e| (e.x, e.y, e.z)).collect()
    }

    /// The scene of view `view` with `grid` as the object (id "object").
    fn scene(&self, view: usize, grid: PyRef<'_, PyGrid>) -> PyResult<PyScene> {
        if view >= self.studio.views {
            return Err(value_error(format!("view {view} of a studio with {} views", self.studio.views)));
        }
        let mut s = self.studio.scene(view, Arc::new(grid.grid.clone()));
        s.shapes[0].name = OBJECT_ID.to_string();
        Ok(PyScene::from_scene(s, format!("studio view {view}")))
    }
}

/// The seed of the Rust optimizer's random stream for (iteration, view, purpose) of a
/// run with base seed `seed` (purpose 0: the loss render, 1: the gradient, 3: the
/// targets, at iteration 2⁶⁴ − 2).
#[pyfunction]
pub fn stream_seed(seed: u64, iteration: u64, view: usize, purpose: u64) -> u64 {
    inverse::stream_seed(seed, iteration as usize, view, purpose)
}

/// The views the Rust optimizer uses at `iteration` (`batch` of `views`, a fresh
/// permutation per epoch drawn from `seed`).
#[pyfunction]
pub fn view_batch(views: usize, batch: usize, iteration: usize, seed: u64) -> PyResult<Vec<usize>> {
    if views == 0 {
        return Err(value_error("view_batch: no views"));
    }
    Ok(views::batch(views, batch, iteration, seed))
}
