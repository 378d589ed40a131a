//! # isopath-render: scenes and forward light transport
//!
//! A correct, parallel, deterministic forward renderer for scenes with implicit
//! surfaces:
//!
//! * Scenes: [`scene::Scene`], built in Rust with [`scene::SceneBuilder`] or loaded
//!   from a subset of Mitsuba 3's XML with [`xml::load_file`] / [`xml::load_str`]
//!   (line-numbered errors). Plugins follow Mitsuba's documented conventions.
//! * Camera ([`camera`]), film and pixel filters ([`film`]), shapes ([`shape`]: implicit
//!   surfaces from `isopath-sdf` plus the analytic `rectangle`, `disk`, `cube` and
//!   triangle meshes `obj`, `ply` ([`mesh`])), BSDFs ([`bsdf`], textured through
//!   [`texture`]), emitters ([`emitter`]). BSDF, emitter and camera evaluation is generic
//!   over [`isopath_autodiff::Real`], so the estimators replay the same code on the tape.
//! * Integrators ([`integrator`]): `path` (NEE + MIS + Russian roulette), `direct`,
//!   `bdpt` (all strategies, MIS, light-tracing splats); tiled over rayon with
//!   per-sample random streams ([`sampler`]) so images do not depend on thread count.
//!   [`integrator::PathIntegrator::trace`] can record each path into a reusable
//!   [`integrator::PathRecord`] and [`integrator::BdptIntegrator::trace`] each sample's
//!   subpaths and strategies into a [`integrator::BdptRecord`] for the estimators;
//!   [`integrator::PathIntegrator::trace_from`] traces from any ray and
//!   [`integrator::connect_to_camera`] is the light-tracing connection.
//! * Implicit shapes are culled by an [`occupancy::Occupancy`] grid before sphere tracing;
//!   one top-level [`bvh::Bvh`] over all shapes (and one per mesh over its triangles)
//!   answers the scene's ray queries.
//! * Mitsuba agreement: `scripts/compare_mitsuba.py` renders `scenes/*.xml` in both.
//! * Output: [`image_io`] (EXR f32 RGB, PNG sRGB).

#![deny(missing_docs)]

pub mod bsdf;
pub mod bvh;
pub mod camera;
pub mod dyn_surface;
pub mod emitter;
pub mod error;
pub mod film;
pub mod image_io;
pub mod integrator;
pub mod math;
pub mod mesh;
pub mod occupancy;
pub mod sampler;
pub mod scene;
pub mod shape;
pub mod spectrum;
pub mod texture;
pub mod xml;

pub use error::SceneError;
pub use film::Image;
pub use integrator::{render, render_with, RenderOptions, RenderOutput};
pub use scene::{Scene, SceneBuilder};
pub use spectrum::{Color, Rgb};
