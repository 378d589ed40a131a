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
    #[new]
    #[pyo3(signature = (views=8, center=(0.0, 0.0, 0.0), distance=2.0, fov=40.0, size=(64, 64), albedo=(0.7, 0.6, 0.5), environment=0.5, headlight=2.0, max_depth=2))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        views: usize,
        center: (f64, f64, f64),
        distance: f64,
        fov: f64,
        size: (usize, usize),
        albedo: (f64, f64, f64),
        environment: f64,
        headlight: f64,
        max_depth: i32,
    ) -> PyResult<Self> {
        if views == 0 || size.0 == 0 || size.1 == 0 || !(distance > 0.0) || !(fov > 0.0 && fov < 180.0) {
            return Err(value_error("Studio: views, size and distance must be positive and fov in (0, 180)"));
        }
        Ok(PyStudio {
            studio: Studio {
                views,
                center: DVec3::new(center.0, center.1, center.2),
                distance,
                fov,
                size,
                albedo: Color::new(albedo.0, albedo.1, albedo.2),
                environment,
                headlight,
                max_depth,
            },
        })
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
