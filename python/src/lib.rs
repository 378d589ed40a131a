//! `isopath._native`: the compiled half of the Python package `isopath` (the Python
//! half, in `python/isopath/`, adds keyword conveniences, the PyTorch wrapper and type
//! stubs). Everything here is a thin layer over the library crates: scenes are loaded,
//! rendered and differentiated by the same calls the command-line tools make, with the
//! GIL released while Rust works (rayon keeps every core busy), and arrays cross the
//! boundary with one copy each.
//!
//! - [`scene`]: `Scene` (load, render, parameters, set/get, derivative images, gradients).
//! - [`grid`]: `Grid` (a dense tricubic SDF: values, placement, upsampling, redistancing,
//!   `.vol` files) and the mesh ↔ SDF helpers and metrics.
//! - [`studio`]: the synthetic multi-view capture of the `optimize` example, and the
//!   random-stream and batch helpers that let a Python loop reproduce its choices.
//! - [`arrays`]: conversions between images/grids and NumPy arrays.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod arrays;
mod grid;
mod scene;
mod studio;

/// A Rust error message as a Python `ValueError` (scene files name the line).
pub(crate) fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// The module `isopath._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<scene::PyScene>()?;
    m.add_class::<grid::PyGrid>()?;
    m.add_class::<studio::PyStudio>()?;
    m.add_function(wrap_pyfunction!(scene::load, m)?)?;
    m.add_function(wrap_pyfunction!(arrays::read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(arrays::write_exr, m)?)?;
    m.add_function(wrap_pyfunction!(arrays::write_png, m)?)?;
    m.add_function(wrap_pyfunction!(grid::load_obj, m)?)?;
    m.add_function(wrap_pyfunction!(grid::normalize_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(grid::mesh_to_sdf, m)?)?;
    m.add_function(wrap_pyfunction!(grid::sdf_to_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(grid::chamfer, m)?)?;
    m.add_function(wrap_pyfunction!(grid::surface_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(grid::sphere_grid, m)?)?;
    m.add_function(wrap_pyfunction!(studio::stream_seed, m)?)?;
    m.add_function(wrap_pyfunction!(studio::view_batch, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
