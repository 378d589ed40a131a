//! Triangle meshes: `obj` and `ply` (ascii, binary) load to the same mesh and image,
//! normals and texture coordinates follow Mitsuba's conventions, corrupt files are
//! refused, the hierarchies find the same hits as brute force, and mesh area lights
//! are sampled consistently by every strategy.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use common::*;
use glam::{DAffine3, DVec2, DVec3};
use isopath_render::bsdf::Bsdf;
use isopath_render::film::Filter;
use isopath_render::math::Transform;
use isopath_render::mesh::{parse_ply, Mesh, MeshData};
use isopath_render::scene::{IntegratorKind, IntegratorSettings};
use isopath_render::shape::{Geometry, Hit, Shape};
use isopath_render::{render, xml, Color, Image, RenderOptions, Scene, SceneBuilder};
use proptest::prelude::*;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isopath-meshes-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An octahedron of radius 0.5 above the origin (z-up) plus a quad floor: 6 + 4 vertices
/// (coordinates exact in f32), 8 triangles and 1 quad, with texture coordinates.
struct TestMesh {
    v: Vec<[f64; 3]>,
    uv: Vec<[f64; 2]>,
    faces: Vec<Vec<u32>>,
}

fn test_mesh() -> TestMesh {
    let c = [0.0, 0.0, 0.75];
    let r = 0.5;
    let mut v = vec![
        [c[0] + r, c[1], c[2]],
        [c[0] - r, c[1], c[2]],
        [c[0], c[1] + r, c[2]],
        [c[0], c[1] - r, c[2]],
        [c[0], c[1], c[2] + r],
        [c[0], c[1], c[2] - r],
    ];
    v.extend([[-2.0, -2.0, 0.0], [2.0, -2.0, 0.0], [2.0, 2.0, 0.0], [-2.0, 2.0, 0.0]]);
    let uv = (0..v.len()).map(|i| [i as f64 / 16.0, 1.0 - i as f64 / 32.0]).collect();
    // Outward (counter-clockwise seen from outside) faces.
    let mut faces: Vec<Vec<u32>> =
        vec![vec![0, 2, 4], vec![2, 1, 4], vec![1, 3, 4], vec![3, 0, 4], vec![2, 0, 5], vec![1, 2, 5], vec![3, 1, 5], vec![0, 3, 5]];
    faces.push(vec![6, 7, 8, 9]);
    TestMesh { v, uv, faces }
}

fn write_obj(m: &TestMesh, path: &Path) {
    let mut s = String::from("# test\n");
    for p in &m.v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in &m.uv {
        // Mitsuba flips v of OBJ files: store 1 − v so that all files carry the same uv.
        s += &format!("vt {} {}\n", t[0], 1.0 - t[1]);
    }
    for f in &m.faces {
        s += "f";
        for i in f {
            s += &format!(" {}/{}", i + 1, i + 1);
        }
        s += "\n";
    }
    std::fs::write(path, s).unwrap();
}

fn ply_header(m: &TestMesh, format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment test\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property float u\nproperty float v\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.v.len(),
        m.faces.len()
    )
}

fn write_ply_ascii(m: &TestMesh, path: &Path) {
    let mut s = ply_header(m, "ascii");
    for (p, t) in m.v.iter().zip(&m.uv) {
        s += &format!("{} {} {} {} {}\n", p[0], p[1], p[2], t[0], t[1]);
    }
    for f in &m.faces {
        s += &format!("{} {}\n", f.len(), f.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" "));
    }
    std::fs::write(path, s).unwrap();
}

fn ply_binary(m: &TestMesh) -> Vec<u8> {
    let mut b = ply_header(m, "binary_little_endian").into_bytes();
    for (p, t) in m.v.iter().zip(&m.uv) {
        for x in [p[0], p[1], p[2], t[0], t[1]] {
            b.extend((x as f32).to_le_bytes());
        }
    }
    for f in &m.faces {
        b.push(f.len() as u8);
        for &i in f {
            b.extend((i as i32).to_le_bytes());
        }
    }
    b
}

/// A z-up scene: the mesh file (octahedron on a floor) lit by a rectangle light above.
fn scene_xml(ty: &str, file: &Path, shape_extra: &str, integrator: &str, spp: u32) -> String {
    format!(
        r#"<scene version="3.0.0">
  <integrator type="{integrator}"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, -4, 2.5" target="0, 0, 0.6" up="0, 0, 1"/></transform>
    <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
    <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/><rfilter type="box"/></film>
  </sensor>
  <shape type="{ty}">
    <string name="filename" value="{}"/>
    {shape_extra}
    <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="180"/><scale value="0.6"/><translate value="0, 0, 2.5"/></transform>
    <emitter type="area"><rgb name="radiance" value="8, 8, 8"/></emitter>
  </shape>
</scene>"#,
        file.display()
    )
}

fn render_xml(s: &str, dir: &Path) -> Image {
    let scene = xml::load_str(s, dir, &[]).unwrap();
    let out = render(&scene, &RenderOptions::default());
    assert_eq!(out.stats.nonfinite, 0);
    out.image
}

fn write_all(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let m = test_mesh();
    let (obj, ascii, bin) = (dir.join("m.obj"), dir.join("m_ascii.ply"), dir.join("m_bin.ply"));
    write_obj(&m, &obj);
    write_ply_ascii(&m, &ascii);
    std::fs::write(&bin, ply_binary(&m)).unwrap();
    (obj, ascii, bin)
}

/// The same mesh as OBJ, ascii PLY and binary PLY renders the same image (same seed:
/// identical geometry gives identical samples), and not a black one.
#[test]
fn obj_and_ply_ascii_and_binary_render_the_same_image() {
    let dir = tmp("formats");
    let (obj, ascii, bin) = write_all(&dir);
    let a = render_xml(&scene_xml("obj", &obj, "", "path", 4), &dir);
    let b = render_xml(&scene_xml("ply", &ascii, "", "path", 4), &dir);
    let c = render_xml(&scene_xml("ply", &bin, "", "path", 4), &dir);
    assert!(a.mean()[0] > 0.05, "{:?}", a.mean());
    assert_eq!(a.data, b.data, "obj vs ascii ply");
    assert_eq!(b.data, c.data, "ascii vs binary ply");
}

fn load_mesh(xml_shape: &str, dir: &Path) -> Scene {
    xml::load_str(&scene_xml("ply", &dir.join("m_bin.ply"), xml_shape, "path", 1), dir, &[]).unwrap()
}

fn mesh_of(scene: &Scene) -> &Mesh {
    match &scene.shapes[0].geometry {
        Geometry::Mesh(m) => m,
        g => panic!("not a mesh: {g:?}"),
    }
}

/// Hits report the face normal ((p1 − p0) × (p2 − p0)), inverted by `flip_normals`, and
/// the file's texture coordinates interpolated; without `face_normals` the shading
/// normals are the area-weighted vertex normals (at the octahedron's top vertex: +z).
#[test]
fn normals_flip_and_uvs_follow_mitsuba() {
    let dir = tmp("normals");
    write_all(&dir);
    let ray = |s: &Scene| s.intersect(DVec3::new(0.1, 0.1, 2.0), DVec3::NEG_Z, f64::INFINITY).unwrap();
    let plain = load_mesh("", &dir);
    let h = ray(&plain);
    assert!((h.t - (2.0 - (1.25 - 0.2))).abs() < 1e-9, "t = {}", h.t);
    assert!((h.n - DVec3::ONE.normalize()).length() < 1e-9, "n = {:?}", h.n);
    let m = test_mesh();
    let p = h.p;
    let (v0, v2, v4) = (DVec3::from_array(m.v[0]), DVec3::from_array(m.v[2]), DVec3::from_array(m.v[4]));
    let (b1, b2) = {
        // p = v0 + b1 (v2 − v0) + b2 (v4 − v0): least squares on x, y.
        let (e1, e2, d) = (v2 - v0, v4 - v0, p - v0);
        let det = e1.x * e2.y - e1.y * e2.x;
        ((d.x * e2.y - d.y * e2.x) / det, (e1.x * d.y - e1.y * d.x) / det)
    };
    let uv = |i: usize| DVec2::from_array(m.uv[i]);
    let want = (1.0 - b1 - b2) * uv(0) + b1 * uv(2) + b2 * uv(4);
    assert!((h.uv - want).length() < 1e-6, "uv {:?} vs {want:?}", h.uv);
    let flipped = load_mesh(r#"<boolean name="flip_normals" value="true"/>"#, &dir);
    assert!((ray(&flipped).n + h.n).length() < 1e-12);
    assert!((ray(&flipped).ns + h.ns).length() < 1e-12);
    // Just beside the top vertex the interpolated normal is the vertex normal, +z (the
    // mean of the four top faces' normals); with face_normals, the face normal.
    let (o, d) = (DVec3::new(1e-4, 2e-4, 2.0), DVec3::NEG_Z);
    let near_top = |s: &Scene| {
        let m = mesh_of(s);
        let mh = m.intersect(o, d, d.recip(), 0.0, f64::INFINITY).unwrap();
        (m.shading_normal(mh.tri, mh.bary), m.face_normal(mh.tri))
    };
    let (smooth, face) = near_top(&plain);
    assert!((smooth - DVec3::Z).length() < 1e-3 && (face - DVec3::Z).length() > 0.5, "vertex normal {smooth:?}, face {face:?}");
    let faceted = load_mesh(r#"<boolean name="face_normals" value="true"/>"#, &dir);
    let (smooth, face) = near_top(&faceted);
    assert_eq!(smooth, face);
    // The hit's shading normal is the interpolated one, unless face_normals.
    let m = mesh_of(&plain);
    let mh = m.intersect(DVec3::new(0.1, 0.1, 2.0), DVec3::NEG_Z, DVec3::NEG_Z.recip(), 0.0, f64::INFINITY).unwrap();
    assert_eq!(h.ns, m.shading_normal(mh.tri, mh.bary));
    assert!((h.ns - h.n).length() > 0.1, "shading {:?} and face normal {:?} should differ here", h.ns, h.n);
    assert_eq!(ray(&faceted), Hit { ns: h.n, ..h });
}

/// Corrupt files are refused with the file and the reason, never half-read.
#[test]
fn corrupt_ply_and_obj_are_refused() {
    let dir = tmp("corrupt");
    let m = test_mesh();
    let full = ply_binary(&m);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated.ply", full[..full.len() - 3].to_vec(), "truncated"),
        ("trailing.ply", [full.clone(), vec![0u8; 5]].concat(), "after the data"),
        ("no_header.ply", b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec(), "end_header"),
        ("bad_type.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n0\n".to_vec(), "unknown property type"),
        (
            "bad_index.ply",
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"
                .to_vec(),
            "refers to vertex 7",
        ),
        ("text.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 zero 0\n".to_vec(), "not a number"),
        ("bad.obj", b"v 0 0 0\nv 1 0 0\nf 1 2 9\n".to_vec(), "not a valid OBJ"),
    ];
    for (name, bytes, reason) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let ty = if name.ends_with(".obj") { "obj" } else { "ply" };
        let err = xml::load_str(&scene_xml(ty, &path, "", "path", 1), &dir, &[]).err().unwrap_or_else(|| panic!("{name} was accepted"));
        let msg = err.to_string();
        assert!(msg.contains(name) && msg.contains(reason), "{name}: {msg}");
        assert!(err.line.is_some(), "{name}: {msg}");
    }
    // Big-endian data and `vertex_index` lists are read too.
    let be = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n";
    let mut bytes = be.to_vec();
    for x in [0.0f64, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bytes.extend(x.to_be_bytes());
    }
    bytes.push(3);
    for i in [0u32, 1, 2] {
        bytes.extend(i.to_be_bytes());
    }
    let d = parse_ply(&bytes).unwrap();
    assert_eq!(d.positions[1], DVec3::X);
    assert_eq!(d.triangles, vec![[0, 1, 2]]);
}

fn soup(seed: u64, n: usize) -> MeshData {
    let mut rng = isopath_render::sampler::SampleStream::new(seed, 0, 0, 0);
    let mut d = MeshData::default();
    for i in 0..n {
        let c = DVec3::new(rng.next_1d(), rng.next_1d(), rng.next_1d()) * 4.0 - 2.0;
        for _ in 0..3 {
            d.positions.push(c + (DVec3::new(rng.next_1d(), rng.next_1d(), rng.next_1d()) - 0.5) * 0.8);
        }
        let b = 3 * i as u32;
        d.triangles.push([b, b + 1, b + 2]);
    }
    d
}

/// A ray with a NaN or infinite direction or origin hits nothing and is blocked (a NaN
/// passes every slab test: without the check each such ray visits every node of a mesh's
/// hierarchy; 10⁶ of them against a 1.7 M-triangle mesh ran for over 15 minutes).
#[test]
fn non_finite_rays_hit_nothing_at_once() {
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.0, -6.0, 0.0), DVec3::ZERO, DVec3::Z, 45.0).film(4, 4, Filter::Box { radius: 0.5 });
    let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
    b.add_shape(Geometry::Mesh(Arc::new(Mesh::new(soup(7, 20_000), &Transform::default(), true).unwrap())), white);
    let scene = b.build().unwrap();
    for k in 0..100_000 {
        let (o, d) =
            if k % 2 == 0 { (DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 1.0)) } else { (DVec3::new(0.0, f64::INFINITY, 0.0), DVec3::Z) };
        assert!(scene.intersect(o, d, f64::INFINITY).is_none());
        assert!(scene.occluded(o, d, f64::INFINITY));
    }
    assert!(scene.intersect(DVec3::new(0.0, 0.0, -5.0), DVec3::Z, f64::INFINITY).is_some(), "a finite ray through the soup hits it");
}

/// The triangles the hierarchy offers as near a plane include every triangle the plane
/// cuts, and are far fewer than all of them.
#[test]
fn triangles_near_a_plane_include_every_cut_one() {
    let mesh = Mesh::new(soup(5, 2000), &Transform::default(), true).unwrap();
    let mut rng = isopath_render::sampler::SampleStream::new(6, 0, 0, 0);
    let mut offered_total = 0;
    for _ in 0..50 {
        let p = DVec3::new(rng.next_1d(), rng.next_1d(), rng.next_1d()) * 4.0 - 2.0;
        let n = (DVec3::new(rng.next_1d(), rng.next_1d(), rng.next_1d()) - 0.5).normalize();
        let mut offered = vec![false; mesh.triangle_count()];
        mesh.for_each_near_plane(p, n, |t| offered[t as usize] = true);
        for t in 0..mesh.triangle_count() as u32 {
            let d = mesh.triangle(t).map(|v| n.dot(v - p));
            let cut = d.iter().any(|&x| x > 0.0) && d.iter().any(|&x| x < 0.0);
            assert!(!cut || offered[t as usize], "triangle {t} is cut but not offered");
        }
        offered_total += offered.iter().filter(|&&o| o).count();
    }
    assert!(offered_total < 50 * 2000 / 3, "the hierarchy culls little: {offered_total} of {}", 50 * 2000);
}

/// A scene of a triangle soup, analytic shapes and implicit spheres, and the same
/// geometry with one single-triangle mesh per triangle (the brute-force reference).
fn hierarchy_scenes(seed: u64) -> (Scene, Vec<Shape>) {
    let data = soup(seed, 120);
    let id = Transform::default();
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.0, -6.0, 0.0), DVec3::ZERO, DVec3::Z, 40.0);
    let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
    b.add_shape(Geometry::Mesh(Arc::new(Mesh::new(data.clone(), &id, false).unwrap())), white);
    b.add_shape(implicit_sphere(DVec3::new(0.5, 0.2, -0.3), 0.6), white);
    b.add_shape(implicit_sphere(DVec3::new(-1.2, 0.9, 1.0), 0.4), white);
    b.add_shape(Geometry::Cube(t(DAffine3::from_translation(DVec3::new(1.5, -1.0, 1.2)) * DAffine3::from_scale(DVec3::splat(0.3)))), white);
    b.add_shape(
        Geometry::Rectangle(t(DAffine3::from_translation(DVec3::new(0.0, 0.0, -2.5)) * DAffine3::from_scale(DVec3::splat(3.0)))),
        white,
    );
    let scene = b.build().unwrap();
    let mut brute: Vec<Shape> = data
        .triangles
        .iter()
        .map(|tri| {
            let one = MeshData {
                positions: tri.iter().map(|&i| data.positions[i as usize]).collect(),
                triangles: vec![[0, 1, 2]],
                ..Default::default()
            };
            Shape::new(Geometry::Mesh(Arc::new(Mesh::new(one, &id, false).unwrap())), 0)
        })
        .collect();
    brute.extend(scene.shapes[1..].iter().cloned());
    (scene, brute)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
    /// The hierarchies (top level over shapes, per-mesh over triangles) find the nearest
    /// hit of brute force (every triangle and shape tested), and agree on occlusion.
    #[test]
    fn hierarchy_matches_brute_force(seed in 0u64..1000, rays in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 64)) {
        let (scene, brute) = hierarchy_scenes(seed);
        for (ox, oy, oz, dx, dy, dz) in rays {
            let d = DVec3::new(dx, dy, dz);
            if d.length() < 1e-3 { continue; }
            let (o, d) = (DVec3::new(ox, oy, oz), d.normalize());
            let inv = d.recip();
            let want = brute.iter().filter_map(|s| s.intersect(o, d, inv, 0.0, f64::INFINITY).map(|h| h.t)).fold(f64::INFINITY, f64::min);
            let got = scene.intersect(o, d, f64::INFINITY).map_or(f64::INFINITY, |h| h.t);
            prop_assert!(got == want || (got - want).abs() < 1e-9 * (1.0 + want.abs()), "t {got} vs brute force {want}");
            for tmax in [0.5 * want, 0.999 * want, 4.0] {
                if tmax.is_finite() {
                    prop_assert_eq!(scene.occluded(o, d, tmax), want < tmax, "occluded up to {} (nearest {})", tmax, want);
                }
            }
        }
    }
}

/// A z-up scene with a mesh area light (the octahedron, emitting) over a mesh floor,
/// beside an implicit sphere.
fn mesh_light_scene(settings: IntegratorSettings, spp: u32, seed: u64) -> Scene {
    let m = test_mesh();
    let light = MeshData {
        positions: m.v[..6].iter().map(|p| DVec3::from_array(*p) * 0.6 + DVec3::new(0.0, 0.0, 1.0)).collect(),
        triangles: m.faces[..8].iter().map(|f| [f[0], f[1], f[2]]).collect(),
        ..Default::default()
    };
    let floor = MeshData {
        positions: m.v[6..].iter().map(|p| DVec3::from_array(*p)).collect(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    };
    let id = Transform::default();
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.0, -4.0, 2.5), DVec3::new(0.0, 0.0, 0.6), DVec3::Z, 45.0);
    b.film(16, 16, Filter::Box { radius: 0.5 });
    b.sampler(spp, seed);
    b.integrator(settings);
    let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.6)));
    let black = b.add_bsdf(Bsdf::diffuse(Color::splat(0.0)));
    b.add_shape(Geometry::Mesh(Arc::new(Mesh::new(floor, &id, false).unwrap())), white);
    let l = b.add_shape(Geometry::Mesh(Arc::new(Mesh::new(light, &id, false).unwrap())), black);
    b.area_light(l, Color::new(4.0, 3.0, 2.0));
    b.add_shape(implicit_sphere(DVec3::new(1.0, 0.3, 0.4), 0.4), white);
    b.build().unwrap()
}

fn mean_of(scene: &Scene) -> [f64; 3] {
    let out = render(scene, &RenderOptions::default());
    assert_eq!(out.stats.nonfinite, 0);
    out.image.mean()
}

fn assert_close(a: [f64; 3], b: [f64; 3], rel: f64, what: &str) {
    for c in 0..3 {
        assert!((a[c] - b[c]).abs() <= rel * b[c].abs().max(1e-3), "{what}: {a:?} vs {b:?}");
    }
}

/// Direct light from a mesh emitter: emitter sampling (the per-triangle area CDF) and
/// BSDF sampling (hitting the triangles, pdf_direct for MIS) estimate the same image.
#[test]
fn mesh_area_light_nee_and_bsdf_sampling_agree() {
    let direct =
        |e: u32, b: u32| IntegratorSettings { kind: IntegratorKind::Direct, emitter_samples: e, bsdf_samples: b, ..Default::default() };
    let nee = mean_of(&mesh_light_scene(direct(1, 0), 256, 1));
    let bsdf = mesh_light_scene(direct(0, 1), 1024, 2);
    let bs = mean_of(&bsdf);
    let mis = mean_of(&mesh_light_scene(direct(1, 1), 256, 3));
    eprintln!("nee {nee:?} bsdf {bs:?} mis {mis:?}");
    assert!(nee[0] > 0.02);
    assert_close(nee, bs, 0.03, "nee vs bsdf sampling");
    assert_close(mis, bs, 0.03, "mis vs bsdf sampling");
}

/// Global illumination with a mesh light, mesh floor and implicit sphere: path and
/// bdpt (emission sampling of the mesh light, light-tracing connections) agree.
#[test]
fn mesh_light_path_and_bdpt_agree() {
    let path = mean_of(&mesh_light_scene(settings(IntegratorKind::Path, 4), 256, 4));
    let bdpt = mean_of(&mesh_light_scene(settings(IntegratorKind::Bdpt, 4), 256, 5));
    eprintln!("path {path:?} bdpt {bdpt:?}");
    assert_close(path, bdpt, 0.03, "path vs bdpt");
}
