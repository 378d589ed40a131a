//! # isopath-sdf: implicit surfaces as geometry
//!
//! Everything the renderer and the derivative estimators ask of an implicit surface
//! φ(x) (inside φ < 0, outward normal ∇φ/|∇φ|, docs/math.md (M1)), and nothing about
//! scenes or light:
//!
//! * [`ImplicitSurface`]: value, gradient, Hessian, the sparse derivative with respect
//!   to the surface's own parameters ([`Stencil`]: for a grid, the 64 tuples
//!   (j, w_j, ∇w_j) with ∂φ/∂θ_j = w_j, ∂∇φ/∂θ_j = ∇w_j), bounding box, range bounds
//!   of φ and of the orientation function ψ_c(x) = ∇φ(x)·(c − x) over a box
//!   (silhouette search, docs/math.md#finding-the-silhouette), and ray queries (first hit, every
//!   crossing of a line: docs/math.md#grazing-points). Implemented for
//!   `Box`, `Arc` and references of surfaces too.
//! * [`GridSdf`]: a dense f32 grid read either as a C² uniform cubic B-spline with
//!   cell-centred coefficients (docs/math.md (M5), the diffsdf/Dr.Jit convention) or as
//!   Mitsuba's trilinear `sdfgrid` (docs/math.md#tricubic-b-spline-grid), placed by an affine map, with
//!   8³-cell bricks for empty-space skipping, [`upsample()`], [`redistance()`] and
//!   Mitsuba `.vol` I/O ([`read_vol`], [`write_vol`]).
//! * Analytic surfaces ([`Sphere`], [`BoxSdf`], [`Torus`], [`Plane`]) and smooth CSG
//!   ([`SmoothCsg`]) with exact derivatives.
//! * [`NeuralSdf`]: a neural implicit surface, a fixed base surface plus a softplus MLP
//!   over multiresolution C² feature grids, whose weights are its parameters (stencils
//!   over every weight, interval range bounds through the network, brick-walk tracing).
//! * Meshes: OBJ loading ([`TriMesh`]), mesh → grid SDF with a robust sign
//!   ([`mesh_to_sdf()`]), mesh extraction ([`extract_mesh`]) and Chamfer distance
//!   ([`mesh_chamfer`], [`chamfer_distance`]), and the reconstruction metrics of
//!   [`surface_metrics`] (normal consistency, F-score, components, watertightness).
//!
//! Ray queries ([`trace`], [`grid_trace`]) are conservative sphere tracing with
//! first- and second-order safe steps, Newton jumps and Newton refinement; a grid
//! hit has |φ| ≤ 1e-7·h (h the voxel size) or a bracket below 1e-9·h, and only
//! features thinner than 1e-4·h along the ray can be stepped over
//! ([`TraceParams::for_voxel`]).
//!
//! All public quantities are `f64` (`glam::DVec3`, `DMat3`); grid coefficients are
//! stored as `f32` so that 512³ grids fit in memory (512 MiB, plus 31 MiB of brick
//! bounds). No function returns NaN or infinity for finite input; where |∇φ| = 0
//! the gradient is returned as zero (see [`ImplicitSurface`]).

#![deny(missing_docs)]

pub mod aabb;
pub mod affine;
pub mod analytic;
pub mod bernstein;
pub mod bricks;
pub mod bspline;
pub mod chamfer;
pub mod csg;
pub mod grid;
pub mod grid_bounds;
pub mod grid_trace;
pub mod interval;
pub mod marching;
pub mod mesh;
pub mod mesh_to_sdf;
pub mod metrics;
pub mod neural;
pub mod prefilter;
pub mod redistance;
pub mod rng;
pub mod surface;
pub mod trace;
pub mod vol;

pub use aabb::Aabb;
pub use analytic::{BoxSdf, Plane, Sphere, Torus};
pub use chamfer::{chamfer_distance, mesh_chamfer, sample_surface_points};
pub use csg::{CsgOp, SmoothCsg};
pub use grid::{GridSdf, Interp};
pub use grid_bounds::BoundMethod;
pub use interval::Interval;
pub use marching::extract_mesh;
pub use mesh::{MeshError, TriMesh};
pub use mesh_to_sdf::{mesh_to_sdf, MeshToSdfOptions};
pub use metrics::{
    grid_surface_mesh, surface_mesh, surface_metrics, topology, SurfaceMetrics, METRIC_POINTS, METRIC_SEED, SURFACE_MESH_CELLS,
};
pub use neural::{NeuralConfig, NeuralSdf};
pub use prefilter::Prefilter;
pub use redistance::{redistance, upsample};
pub use surface::{ImplicitSurface, Ray, RayHit, Stencil, StencilEntry, MAX_STENCIL};
pub use trace::TraceParams;
pub use vol::{read_vol, write_vol, VolError, VolGrid};

pub use glam::{DAffine3, DMat3, DVec3};
