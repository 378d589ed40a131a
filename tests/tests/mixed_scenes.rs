//! Scenes a user brings: triangle meshes beside implicit surfaces, textured floors and
//! mesh area lights. The meshes do not move, but they occlude, receive shadows, bounce
//! light and emit, so every derivative term must see them. Each test checks the full
//! derivative (interior, primary and secondary terms) against finite differences.

use std::sync::Arc;

use glam::{DAffine3, DVec2, DVec3};
use isopath_estimators::ParamKind;
use isopath_render::bsdf::{Bsdf, BsdfTextures, Material};
use isopath_render::emitter::Emitter;
use isopath_render::math::Transform;
use isopath_render::mesh::{Mesh, MeshData};
use isopath_render::scene::{Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::texture::{Checkerboard, Texture, UvTransform};
use isopath_render::Color;
use isopath_sdf::{GridSdf, ImplicitSurface, Interp, Sphere};
use isopath_tests::{check_fd, check_voxel_fd, single_surface_scene, terms, FdSettings};

/// A mesh from corner positions and triangles, placed by `to_world`.
fn mesh(positions: &[DVec3], uvs: &[DVec2], triangles: &[[u32; 3]], to_world: DAffine3) -> Geometry {
    let data = MeshData { positions: positions.to_vec(), normals: Vec::new(), uvs: uvs.to_vec(), triangles: triangles.to_vec() };
    Geometry::Mesh(Arc::new(Mesh::new(data, &Transform::new(to_world).expect("invertible"), true).expect("valid mesh")))
}

/// The unit square [−1, 1]² of the plane y = 0 as two triangles, facing +y, with uv.
fn floor_quad(half: f64, y: f64) -> Geometry {
    let p = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, z)| DVec3::new(x, 0.0, z));
    let uv = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)].map(|(u, v)| DVec2::new(u, v));
    let to_world = DAffine3::from_translation(DVec3::new(0.0, y, 0.0)) * DAffine3::from_scale(DVec3::new(half, 1.0, half));
    mesh(&p, &uv, &[[0, 2, 1], [0, 3, 2]], to_world)
}

/// A regular octahedron of "radius" `r` at `c` (8 triangles, outward).
fn octahedron(c: DVec3, r: f64) -> Geometry {
    let p = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];
    let tris = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    mesh(&p, &[], &tris, DAffine3::from_translation(c) * DAffine3::from_scale(DVec3::splat(r)))
}

fn checkers() -> Material {
    let t = Texture::Checkerboard(Checkerboard {
        color0: Color::splat(0.25),
        color1: Color::splat(0.75),
        to_uv: UvTransform(DAffine3::from_scale(DVec3::new(4.0, 4.0, 1.0))),
    });
    Material::new(Bsdf::diffuse(Color::splat(0.5)), BsdfTextures { reflectance: Some(t), ..Default::default() }).expect("diffuse")
}

/// A point light's hard shadow of the moving shape on a triangle-mesh floor.
fn point_lit_mesh_floor(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        b.add_shape(floor_quad(2.0, 0.0), floor);
        b.add_emitter(Emitter::Point { position: DVec3::new(0.1, 2.0, 0.1), intensity: Color::splat(7.0) });
    };
    single_surface_scene(surface, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, 0.1), 40.0), 24, 2, &extra)
}

#[test]
fn point_light_shadow_on_a_mesh_floor() {
    let ball: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.2, 0.0), 0.3));
    let s = FdSettings { h: 2e-3, spp: 64, batches: 16, block: 3, terms: terms("interior,primary,secondary"), ..FdSettings::default() };
    check_fd("point light, mesh floor: translation x", &point_lit_mesh_floor, ball, ParamKind::Translate(DVec3::X), &s);
}

/// The mixed scene: the moving shape (shape 0) on a checkerboard mesh floor next to a
/// mesh octahedron, lit from above by a mesh area light (a downward-facing quad), so
/// that the shape's shadow falls on the octahedron and the octahedron's on the shape.
/// Three segments: the shape and the octahedron also light each other.
fn mixed(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        let floor = b.add_material(checkers());
        b.add_shape(floor_quad(2.0, 0.15), floor);
        let grey = b.add_bsdf(Bsdf::diffuse(Color::new(0.7, 0.6, 0.5)));
        b.add_shape(octahedron(DVec3::new(1.1, 0.42, 0.55), 0.25), grey);
        let black = b.add_bsdf(Bsdf::diffuse(Color::splat(0.0)));
        let p = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, z)| DVec3::new(x, 0.0, z));
        let light = DAffine3::from_translation(DVec3::new(1.3, 1.6, 0.55)) * DAffine3::from_scale(DVec3::splat(0.25));
        let id = b.add_shape(mesh(&p, &[], &[[0, 1, 2], [0, 2, 3]], light), black);
        b.area_light(id, Color::splat(30.0));
    };
    single_surface_scene(surface, Color::splat(0.6), (DVec3::new(0.5, 0.9, 2.6), DVec3::new(0.6, 0.45, 0.5), 36.0), 24, 3, &extra)
}

fn full(h: f64) -> FdSettings {
    FdSettings { h, spp: 96, batches: 16, block: 3, terms: terms("interior,primary,secondary"), ..FdSettings::default() }
}

#[test]
fn mixed_scene_translation_of_an_sdf() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.5, 0.5, 0.5), 0.3));
    check_fd("mixed scene: translation x", &mixed, sphere, ParamKind::Translate(DVec3::X), &full(5e-3));
}

#[test]
fn mixed_scene_one_grid_value() {
    let g = Arc::new(GridSdf::from_fn([16, 16, 16], Interp::Cubic, DAffine3::IDENTITY, |x| (x - DVec3::new(0.5, 0.5, 0.5)).length() - 0.3));
    let scene = mixed(g.clone());
    // The voxel whose basis function has the largest weight at the point of the sphere
    // nearest the octahedron, where shading, silhouette and shadows all meet.
    let p = DVec3::new(0.5, 0.5, 0.5) + (DVec3::new(1.1, 0.42, 0.55) - DVec3::new(0.5, 0.5, 0.5)).normalize() * 0.3;
    let mut st = isopath_sdf::Stencil::new();
    g.param_stencil(p, &mut st);
    let j = st.as_slice().iter().max_by(|a, b| a.weight.partial_cmp(&b.weight).unwrap()).unwrap().index;
    check_voxel_fd("mixed scene: one grid value", &scene, g, j, &full(2e-2));
}
