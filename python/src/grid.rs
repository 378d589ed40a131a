//! `Grid` (a dense grid SDF with its placement) and the mesh ↔ SDF helpers: meshes cross
//! as a pair of arrays, vertices `(n, 3)` float64 and triangles `(m, 3)` uint32.

use std::path::PathBuf;

use glam::DVec3;
use isopath_estimators::optim::inverse::{cube_placement, redistance_far_field};
use isopath_sdf::{
    extract_mesh, grid_surface_mesh, read_vol, write_vol, Aabb, GridSdf, ImplicitSurface, Interp, MeshToSdfOptions, TriMesh, VolGrid,
    METRIC_POINTS, METRIC_SEED,
};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::scene::interp_name;
use crate::value_error;

/// A mesh as Python sees it: (vertices (n, 3) float64, triangles (m, 3) uint32).
type MeshArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<u32>>);

fn mesh_to_arrays<'py>(py: Python<'py>, m: &TriMesh) -> PyResult<MeshArrays<'py>> {
    let v: Vec<f64> = m.vertices.iter().flat_map(|p| p.to_array()).collect();
    let t: Vec<u32> = m.triangles.iter().flat_map(|t| *t).collect();
    Ok((PyArray1::from_vec(py, v).reshape([m.vertices.len(), 3])?, PyArray1::from_vec(py, t).reshape([m.triangles.len(), 3])?))
}

fn arrays_to_mesh(vertices: &PyReadonlyArray2<'_, f64>, triangles: &PyReadonlyArray2<'_, u32>) -> PyResult<TriMesh> {
    if vertices.shape()[1] != 3 || triangles.shape()[1] != 3 {
        return Err(value_error("a mesh is vertices (n, 3) float64 and triangles (m, 3) uint32"));
    }
    let v = vertices.as_array();
    let t = triangles.as_array();
    let n = v.shape()[0];
    let vertices: Vec<DVec3> = (0..n).map(|i| DVec3::new(v[[i, 0]], v[[i, 1]], v[[i, 2]])).collect();
    if vertices.iter().any(|p| !p.is_finite()) {
        return Err(value_error("a mesh vertex is not finite"));
    }
    let triangles: Vec<[u32; 3]> = (0..t.shape()[0]).map(|i| [t[[i, 0]], t[[i, 1]], t[[i, 2]]]).collect();
    if let Some(bad) = triangles.iter().flatten().find(|&&k| k as usize >= n) {
        return Err(value_error(format!("triangle index {bad} is out of range for {n} vertices")));
    }
    Ok(TriMesh { vertices, triangles })
}

fn interp_of(name: &str) -> PyResult<(Interp, bool)> {
    match name {
        "cubic" => Ok((Interp::Cubic, false)),
        "cubic_interpolating" => Ok((Interp::Cubic, true)),
        "linear" => Ok((Interp::Linear, false)),
        other => Err(value_error(format!("unknown interpolation '{other}' (expected cubic, cubic_interpolating or linear)"))),
    }
}

/// A dense grid SDF: values (nz, ny, nx) float32 (B-spline coefficients for "cubic",
/// samples for "cubic_interpolating" and "linear"), placed in the cube of half-side
/// `half` about `center` (or read from a `.vol` file with its own box).
#[pyclass(name = "Grid", module = "isopath._native")]
#[derive(Clone)]
pub struct PyGrid {
    /// The grid.
    pub grid: GridSdf,
}

#[pymethods]
impl PyGrid {
    #[new]
    #[pyo3(signature = (values, center=(0.0, 0.0, 0.0), half=0.5, interpolation="cubic"))]
    fn new(values: PyReadonlyArray3<'_, f32>, center: (f64, f64, f64), half: f64, interpolation: &str) -> PyResult<Self> {
        let s = values.shape();
        if s.iter().any(|&n| n < 2) {
            return Err(value_error(format!("a grid needs at least 2 values along each axis, got {s:?}")));
        }
        if !(half > 0.0 && half.is_finite()) {
            return Err(value_error(format!("half must be positive, got {half}")));
        }
        let data: Vec<f32> = values.as_array().iter().copied().collect();
        if data.iter().any(|v| !v.is_finite()) {
            return Err(value_error("a grid value is not finite"));
        }
        let res = [s[2], s[1], s[0]];
        let placement = cube_placement(DVec3::new(center.0, center.1, center.2), half);
        let grid = match interp_of(interpolation)? {
            (_, true) => GridSdf::interpolating(res, data, placement),
            (interp, false) => GridSdf::new(res, data, interp, placement),
        };
        Ok(PyGrid { grid })
    }

    /// Read a Mitsuba `.vol` grid (refused whole, with the reason, if malformed).
    #[staticmethod]
    #[pyo3(signature = (path, interpolation="cubic"))]
    fn load(path: PathBuf, interpolation: &str) -> PyResult<Self> {
        let vol = read_vol(&path).map_err(|e| value_error(format!("{}: {e}", path.display())))?;
        let (interp, interpolating) = interp_of(interpolation)?;
        let g = vol.to_grid(interp).map_err(|e| value_error(format!("{}: {e}", path.display())))?;
        Ok(PyGrid { grid: if interpolating { g.to_interpolating() } else { g } })
    }

    /// Write the grid's values as a Mitsuba `.vol` file.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let vol = VolGrid::from_grid(&self.grid).map_err(|e| value_error(e.to_string()))?;
        write_vol(&path, &vol).map_err(|e| value_error(format!("{}: {e}", path.display())))
    }

    /// The values (parameters) as a new (nz, ny, nx) float32 array.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let [nx, ny, nz] = self.grid.res();
        PyArray1::from_vec(py, self.grid.params().to_vec()).reshape([nz, ny, nx])
    }

    /// (nx, ny, nz).
    #[getter]
    fn resolution(&self) -> (usize, usize, usize) {
        let [nx, ny, nz] = self.grid.res();
        (nx, ny, nz)
    }

    /// "cubic", "cubic_interpolating" or "linear".
    #[getter]
    fn interpolation(&self) -> &'static str {
        interp_name(&self.grid)
    }

    /// The smallest voxel edge, in world units.
    #[getter]
    fn voxel_size(&self) -> f64 {
        self.grid.voxel_size()
    }

    /// The bounding box ((min x, y, z), (max x, y, z)).
    #[getter]
    fn bounds(&self) -> ((f64, f64, f64), (f64, f64, f64)) {
        let b = self.grid.bounding_box();
        ((b.min.x, b.min.y, b.min.z), (b.max.x, b.max.y, b.max.z))
    }

    /// World positions of the nodes, (nz, ny, nx, 3) float64 (where each value sits).
    fn node_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let [nx, ny, nz] = self.grid.res();
        let mut p = Vec::with_capacity(nx * ny * nz * 3);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    p.extend(self.grid.node_position(i, j, k).to_array());
                }
            }
        }
        Ok(PyArray1::from_vec(py, p).reshape([nz, ny, nx, 3])?.into_any())
    }

    /// φ at world points (n, 3) float64, as (n,) float64.
    fn value<'py>(&self, py: Python<'py>, points: PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if points.shape()[1] != 3 {
            return Err(value_error("points must have shape (n, 3)"));
        }
        let a = points.as_array();
        let v: Vec<f64> = (0..a.shape()[0]).map(|i| self.grid.value(DVec3::new(a[[i, 0]], a[[i, 1]], a[[i, 2]]))).collect();
        Ok(PyArray1::from_vec(py, v))
    }

    /// The same surface on an n³ grid (coarse-to-fine optimization).
    fn upsampled(&self, py: Python<'_>, n: usize) -> PyResult<Self> {
        if n < 4 {
            return Err(value_error(format!("n must be at least 4, got {n}")));
        }
        Ok(PyGrid { grid: py.detach(|| self.grid.upsampled([n; 3])) })
    }

    /// Brought back to |∇φ| ≈ 1 with its zero set kept; values within `band` voxels
    /// of the surface are kept as they are (0: all replaced), as the optimizer does.
    #[pyo3(signature = (band=0.0))]
    fn redistanced(&self, py: Python<'_>, band: f64) -> PyResult<Self> {
        if !(band >= 0.0) {
            return Err(value_error(format!("band must be non-negative, got {band}")));
        }
        Ok(PyGrid { grid: py.detach(|| redistance_far_field(&self.grid, band)) })
    }

    fn __repr__(&self) -> String {
        let [nx, ny, nz] = self.grid.res();
        format!("Grid({nx}×{ny}×{nz}, {})", interp_name(&self.grid))
    }
}

/// Read an OBJ file as (vertices, triangles).
#[pyfunction]
pub fn load_obj<'py>(py: Python<'py>, path: PathBuf) -> PyResult<MeshArrays<'py>> {
    let m = TriMesh::load_obj(&path).map_err(|e| value_error(format!("{}: {e}", path.display())))?;
    mesh_to_arrays(py, &m)
}

/// The mesh scaled and moved so that its longest side is `fill` × the cube's side,
/// centred in the cube of half-side `half` about `center` (how `optimize` places its
/// reference).
#[pyfunction]
#[pyo3(signature = (vertices, triangles, center=(0.0, 0.0, 0.0), half=0.5, fill=0.8))]
pub fn normalize_mesh<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f64>,
    triangles: PyReadonlyArray2<'py, u32>,
    center: (f64, f64, f64),
    half: f64,
    fill: f64,
) -> PyResult<MeshArrays<'py>> {
    let m = arrays_to_mesh(&vertices, &triangles)?;
    let cube = Aabb::cube(DVec3::new(center.0, center.1, center.2), half);
    mesh_to_arrays(py, &m.normalized_into(&cube, fill))
}

/// The signed distance of a closed mesh on a cubic n³ grid in the cube of half-side
/// `half` about `center`.
#[pyfunction]
#[pyo3(signature = (vertices, triangles, n, center=(0.0, 0.0, 0.0), half=0.5))]
pub fn mesh_to_sdf(
    py: Python<'_>,
    vertices: PyReadonlyArray2<'_, f64>,
    triangles: PyReadonlyArray2<'_, u32>,
    n: usize,
    center: (f64, f64, f64),
    half: f64,
) -> PyResult<PyGrid> {
    if n < 4 {
        return Err(value_error(format!("n must be at least 4, got {n}")));
    }
    let m = arrays_to_mesh(&vertices, &triangles)?;
    let placement = cube_placement(DVec3::new(center.0, center.1, center.2), half);
    Ok(PyGrid { grid: py.detach(|| isopath_sdf::mesh_to_sdf(&m, placement, &MeshToSdfOptions::cubic(n))) })
}

/// The zero set of a grid as a mesh (marching tetrahedra over `cells`³ cells of its box;
/// default max(n, 48), as `optimize` measures).
#[pyfunction]
#[pyo3(signature = (grid, cells=None))]
pub fn sdf_to_mesh<'py>(py: Python<'py>, grid: PyRef<'py, PyGrid>, cells: Option<usize>) -> PyResult<MeshArrays<'py>> {
    let g = &grid.grid;
    let m = py.detach(|| match cells {
        Some(n) => extract_mesh(g, &g.bounding_box(), [n.max(2); 3]),
        None => grid_surface_mesh(g),
    });
    mesh_to_arrays(py, &m)
}

/// The symmetric Chamfer distance between two meshes (mean of both directions, from
/// `points` points sampled on each with `seed`).
#[pyfunction]
#[pyo3(signature = (vertices_a, triangles_a, vertices_b, triangles_b, points=METRIC_POINTS, seed=METRIC_SEED))]
pub fn chamfer(
    py: Python<'_>,
    vertices_a: PyReadonlyArray2<'_, f64>,
    triangles_a: PyReadonlyArray2<'_, u32>,
    vertices_b: PyReadonlyArray2<'_, f64>,
    triangles_b: PyReadonlyArray2<'_, u32>,
    points: usize,
    seed: u64,
) -> PyResult<f64> {
    let a = arrays_to_mesh(&vertices_a, &triangles_a)?;
    let b = arrays_to_mesh(&vertices_b, &triangles_b)?;
    if a.triangles.is_empty() || b.triangles.is_empty() {
        return Ok(f64::INFINITY);
    }
    Ok(py.detach(|| isopath_sdf::mesh_chamfer(&a, &b, points.max(1), seed)))
}

/// The reconstruction metrics of a result mesh against a target (docs/math.md
/// (M36)): a dict of chamfer, accuracy, completeness, normal_consistency,
/// fscore_0_5 and fscore_1 (at 0.5% and 1% of the target's diagonal), diagonal,
/// components and watertight.
#[pyfunction]
#[pyo3(signature = (vertices, triangles, target_vertices, target_triangles, points=METRIC_POINTS, seed=METRIC_SEED))]
pub fn surface_metrics<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f64>,
    triangles: PyReadonlyArray2<'py, u32>,
    target_vertices: PyReadonlyArray2<'py, f64>,
    target_triangles: PyReadonlyArray2<'py, u32>,
    points: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let a = arrays_to_mesh(&vertices, &triangles)?;
    let b = arrays_to_mesh(&target_vertices, &target_triangles)?;
    let m = py.detach(|| isopath_sdf::surface_metrics(&a, &b, points.max(1), seed));
    let d = PyDict::new(py);
    d.set_item("chamfer", m.chamfer())?;
    d.set_item("accuracy", m.accuracy)?;
    d.set_item("completeness", m.completeness)?;
    d.set_item("normal_consistency", m.normal_consistency)?;
    d.set_item("fscore_0_5", m.fscore_half_percent)?;
    d.set_item("fscore_1", m.fscore_one_percent)?;
    d.set_item("diagonal", m.diagonal)?;
    d.set_item("components", m.components)?;
    d.set_item("watertight", m.watertight)?;
    Ok(d)
}

/// A redistanced cubic n³ grid of a sphere of `radius` about the centre of the cube of
/// half-side `half` about `center` (the optimizer's initial shape).
#[pyfunction]
#[pyo3(signature = (n, radius, center=(0.0, 0.0, 0.0), half=0.5))]
pub fn sphere_grid(py: Python<'_>, n: usize, radius: f64, center: (f64, f64, f64), half: f64) -> PyResult<PyGrid> {
    if n < 4 || !(radius > 0.0) {
        return Err(value_error(format!("sphere_grid: n ≥ 4 and radius > 0 needed, got {n} and {radius}")));
    }
    let placement = cube_placement(DVec3::new(center.0, center.1, center.2), half);
    Ok(PyGrid { grid: py.detach(|| isopath_estimators::optim::inverse::sphere_grid(n, placement, radius)) })
}
