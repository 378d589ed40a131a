//! Images and grids as NumPy arrays: images are `(height, width, 3)` float32 (row-major,
//! linear RGB, as the renderer's films), grids `(nz, ny, nx)` float32 (x fastest, the
//! flat layout of `GridSdf`), so one copy moves each between Rust and NumPy.

use std::path::PathBuf;

use isopath_render::image_io;
use isopath_render::Image;
use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::value_error;

/// An image as a new `(height, width, 3)` float32 array.
pub fn image_to_array<'py>(py: Python<'py>, img: &Image) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let flat: Vec<f32> = img.data.iter().flat_map(|p| *p).collect();
    PyArray1::from_vec(py, flat).reshape([img.height, img.width, 3])
}

/// A `(height, width, 3)` float32 array as an image.
pub fn array_to_image(a: &PyReadonlyArray3<'_, f32>) -> PyResult<Image> {
    let shape = a.shape();
    if shape[2] != 3 {
        return Err(value_error(format!("an image must have shape (height, width, 3), got {shape:?}")));
    }
    let (h, w) = (shape[0], shape[1]);
    let view = a.as_array();
    let data = (0..h).flat_map(|y| (0..w).map(move |x| (y, x))).map(|(y, x)| [view[[y, x, 0]], view[[y, x, 1]], view[[y, x, 2]]]).collect();
    Ok(Image { width: w, height: h, data })
}

/// Per-pixel RGB rows of a `(height, width, 3)` float32 array, checked against the film.
pub fn array_to_pixels(a: &PyReadonlyArray3<'_, f32>, width: usize, height: usize, what: &str) -> PyResult<Vec<[f32; 3]>> {
    let shape = a.shape();
    if shape != [height, width, 3] {
        return Err(value_error(format!("{what} must have shape ({height}, {width}, 3) like the film, got {shape:?}")));
    }
    Ok(array_to_image(a)?.data)
}

/// Read an OpenEXR image as a `(height, width, 3)` float32 array.
#[pyfunction]
pub fn read_exr<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let img = image_io::read_exr(&path).map_err(value_error)?;
    image_to_array(py, &img)
}

/// Write a `(height, width, 3)` float32 array as an OpenEXR image (linear, f32).
#[pyfunction]
pub fn write_exr(path: PathBuf, image: PyReadonlyArray3<'_, f32>) -> PyResult<()> {
    image_io::write_exr(&array_to_image(&image)?, &path).map_err(value_error)
}

/// Write a `(height, width, 3)` float32 array of linear RGB as an sRGB PNG.
#[pyfunction]
pub fn write_png(path: PathBuf, image: PyReadonlyArray3<'_, f32>) -> PyResult<()> {
    image_io::write_png(&array_to_image(&image)?, &path).map_err(value_error)
}
