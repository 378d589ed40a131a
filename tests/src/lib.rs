//! Shared machinery of the cross-crate tests: scene construction helpers, and the
//! finite-difference harness of [`isopath_estimators::validate::fd`] (re-exported here)
//! that every derivative test goes through.

#![deny(missing_docs)]

pub mod stress;

use std::sync::Arc;

use glam::DVec3;
pub use isopath_estimators::validate::fd::{
    check_fd, check_spec_fd, check_voxel_fd, compare, measure_fd, scalar_space, FdReport, FdSettings,
};
use isopath_estimators::{builtin_terms, TermList, TermOptions};
use isopath_render::bsdf::Bsdf;
use isopath_render::film::Filter;
use isopath_render::scene::{IntegratorSettings, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::{render, Color, RenderOptions};
use isopath_sdf::ImplicitSurface;

/// The built-in terms named by the comma-separated `list` (e.g. `interior,primary`, or
/// `all`) with the derivative-image budgets ([`TermOptions::images`]).
pub fn terms(list: &str) -> TermList {
    builtin_terms(list, &TermOptions::images()).unwrap_or_else(|e| panic!("{e}"))
}

/// Render `scene` with `seed`, as f64 pixels.
pub fn image_of(scene: &Scene, seed: u64) -> Vec<[f64; 3]> {
    let opts = RenderOptions { seed: Some(seed), ..RenderOptions::default() };
    render(scene, &opts).image.to_f64()
}

/// A scene with one diffuse implicit surface (shape 0) of albedo `albedo`, a camera
/// looking from `eye` at `target` with horizontal field of view `fov`, a `res`² film with a
/// tent filter (smooth enough at pixel scale for finite differences of moving edges),
/// and whatever `extra` adds (lights, more shapes).
pub fn single_surface_scene(
    surface: Arc<dyn ImplicitSurface>,
    albedo: Color,
    (eye, target, fov): (DVec3, DVec3, f64),
    res: usize,
    max_depth: i32,
    extra: &dyn Fn(&mut SceneBuilder),
) -> Scene {
    let mut b = SceneBuilder::new();
    b.look_at(eye, target, DVec3::Y, fov)
        .film(res, res, Filter::Tent { radius: 1.0 })
        .sampler(16, 0)
        .integrator(IntegratorSettings { max_depth, ..IntegratorSettings::default() });
    let bsdf = b.add_bsdf(Bsdf::diffuse(albedo));
    b.add_shape(Geometry::Implicit { surface, sphere: None }, bsdf);
    extra(&mut b);
    b.build().expect("test scene")
}

/// The Stanford bunny (data/meshes/bunny.obj) scaled to 0.7 of the unit cube,
/// centred in it, as an N³ tricubic grid SDF over [0, 1]³.
pub fn bunny_grid(n: usize) -> Arc<isopath_sdf::GridSdf> {
    use isopath_sdf::{mesh_to_sdf, MeshToSdfOptions, TriMesh};
    let mesh = TriMesh::load_obj(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/meshes/bunny.obj")).expect("data/meshes/bunny.obj");
    let b = isopath_sdf::Aabb::from_points(mesh.vertices.iter().copied());
    let s = 0.7 / b.size().max_element();
    let to_unit = glam::DAffine3::from_scale(DVec3::splat(s)) * glam::DAffine3::from_translation(-b.center());
    let mesh = TriMesh { vertices: mesh.vertices.iter().map(|&v| to_unit.transform_point3(v) + DVec3::splat(0.5)).collect(), ..mesh };
    Arc::new(mesh_to_sdf(&mesh, glam::DAffine3::IDENTITY, &MeshToSdfOptions::cubic(n)))
}
