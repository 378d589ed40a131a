//! # isopath-sdf: implicit surfaces as geometry
//!
//! Everything the renderer and the derivative estimators ask of an implicit surface
//! φ(x) (inside φ < 0, outward normal ∇φ/|∇φ|, MATH.md "Notation"), and nothing about
//! scenes or light:
//!
//! * [`ImplicitSurface`]: value, gradient, Hessian, the sparse derivative with respect
//!   to the surface's own parameters ([`Stencil`]), bounding box, range bounds of φ
//!   and of the orientation function ψ_c(x) = ∇φ(x)·(c − x) over a box (silhouette
//!   search, MATH.md "Primary boundary"), and ray queries (first hit, every crossing
//!   of a line: MATH.md "Sampling p_B: proxy surface").
//! * [`GridSdf`]: a dense grid read either as a C² uniform cubic B-spline with
//!   cell-centred coefficients (RESEARCH.md §2.1, diffsdf/Dr.Jit convention) or as
//!   Mitsuba's trilinear `sdfgrid` (RESEARCH.md §1.5), with bricks for empty-space
//!   skipping, upsampling, redistancing and Mitsuba `.vol` I/O.
//! * Analytic surfaces ([`Sphere`], [`BoxSdf`], [`Torus`], [`Plane`]) and smooth CSG
//!   ([`SmoothCsg`]) with exact derivatives.
//! * Meshes: OBJ loading ([`TriMesh`]), mesh → grid SDF with robust sign
//!   ([`mesh_to_sdf`]), mesh extraction ([`extract_mesh`]) and Chamfer distance
//!   ([`chamfer_distance`]).
//!
//! All public quantities are `f64` (`glam::DVec3`, `DMat3`); grid coefficients are
//! stored as `f32` so that 512³ grids fit in memory (512 MiB).

#![warn(missing_docs)]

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
pub use redistance::{redistance, upsample};
pub use surface::{ImplicitSurface, Ray, RayHit, Stencil, StencilEntry, MAX_STENCIL};
pub use trace::TraceParams;
pub use vol::{read_vol, write_vol, VolError, VolGrid};

pub use glam::{DAffine3, DMat3, DVec3};
