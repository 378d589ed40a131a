//! # isopath-estimators: derivatives of rendered images
//!
//! The interior term (material-form replay of sampled paths on the tape) and the boundary
//! terms (primary: camera silhouettes; secondary: visibility boundaries between surface
//! points) all write into the same gradient buffer or derivative image through one API
//! (docs/architecture.md, "One gradient end to end"; the mathematics of each term is
//! in docs/math.md).
//!
//! - A term is a value implementing [`DerivativeTerm`]; a [`TermList`] of them is what
//!   [`derivative_image`], [`gradient`], [`gradient_after_forward`], the optimizer
//!   ([`optim::Settings::terms`]) and the finite-difference harness ([`validate::fd`])
//!   take. [`TermRegistry`] names them for command lines; the built-in `interior`,
//!   `primary` and `secondary` terms are registered there like any program's own, and
//!   [`TermOptions`] is the budget policy (boundary samples per interior sample).
//! - The parameters are a [`ParamSpace`]: every value of a grid, or a shape's
//!   translation, rotation or offset; and appearance parameters that move nothing (a
//!   BSDF's reflectance, specular reflectance or roughness, an emitter's emission),
//!   which have an interior term only.
//!
//! ## Example: the gradient of an image loss with respect to a grid's values
//!
//! ```
//! use isopath_autodiff::GradBuffer;
//! use isopath_estimators::{driver::SHARDS, gradient, optim::loss::l2, Context, ParamSpace};
//! use isopath_estimators::{TermOptions, TermRegistry};
//! use isopath_render::{render, xml, RenderOptions};
//!
//! // The sphere-on-a-floor scene with the sphere as a 64³ tricubic grid, at 24×24.
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/scenes/sphere_floor_grid.xml");
//! let scene = xml::load_file(path, &[("res".into(), "24".into())]).unwrap();
//! let ball = scene.shapes.iter().position(|s| s.name == "ball").unwrap();
//!
//! // Every value of the grid is a parameter.
//! let mut space = ParamSpace::new();
//! space.add_grid_values(ball, scene.shapes[ball].implicit().unwrap().as_ref());
//!
//! // L2 loss against a target 10% darker; its adjoint ∂Loss/∂I seeds the backward pass.
//! let image = render(&scene, &RenderOptions { spp: Some(4), seed: Some(1), ..Default::default() }).image;
//! let mut target = image.clone();
//! target.data.iter_mut().for_each(|p| p.iter_mut().for_each(|c| *c *= 0.9));
//! let (loss, adjoint) = l2(&image, &target);
//!
//! // All built-in terms with the gradient budgets, into one sharded buffer.
//! let terms = TermRegistry::builtin().default_set(&TermOptions::gradients());
//! let mut grad = GradBuffer::<f32>::new(space.len(), SHARDS);
//! let reports = gradient(&Context::new(&scene, &space, 4, 2), &terms, &adjoint, &mut grad);
//! let g = grad.reduce();
//!
//! // Read one entry: the grid value with the largest influence on the loss.
//! let (j, gj) = g.iter().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).unwrap();
//! assert!(loss > 0.0 && gj.is_finite() && *gj != 0.0);
//! println!("∂Loss/∂θ[{j}] = {gj:.3e}; terms: {:?}", reports.iter().map(|r| &r.name).collect::<Vec<_>>());
//! ```

#![deny(missing_docs)]

pub mod allocate;
pub mod appearance;
pub mod attach;
pub mod camera_motion;
pub mod coefficients;
pub mod colormap;
pub mod driver;
pub mod forward;
pub mod interior;
pub mod interior_bdpt;
pub mod optim;
mod output;
mod params;
pub mod perturb;
pub mod primary;
pub mod radiance;
pub mod registry;
pub mod secondary;
pub mod spec;
pub mod term;
pub mod validate;

pub use allocate::{derivative_image_auto, gradient_auto, Allocation, AllocationSettings, Goal};
pub use driver::{derivative_image, gradient, gradient_after_forward, DerivativeImage, TermReport};
pub use output::SampleOutput;
pub use params::{AppearanceBlock, AppearanceKind, CameraMotion, LightMotion, ParamBlock, ParamKind, ParamSpace};
pub use registry::{builtin_terms, TermOptions, TermRegistry};
pub use term::{Budget, Context, DerivativeTerm, PreparedTerm, Scaled, TermList};
