//! Image files, environment maps, grid shapes from XML and .vol files, and path
//! recording for the estimators.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use glam::{DAffine3, DVec3};
use isopath_render::emitter::{Emitter, EnvMap};
use isopath_render::image_io::{read_exr, write_exr, write_png};
use isopath_render::integrator::{generate_camera_sample, Integrator, NoRecord, PathIntegrator, PathRecord, SplatSink};
use isopath_render::math::Transform;
use isopath_render::sampler::SampleStream;
use isopath_render::scene::IntegratorKind;
use isopath_render::xml::load_str;
use isopath_render::{render, Image, RenderOptions};
use isopath_sdf::{write_vol, GridSdf, Interp, VolGrid};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("isopath-render-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn exr_round_trip_and_png() {
    let mut img = Image::new(5, 3);
    for (i, p) in img.data.iter_mut().enumerate() {
        *p = [i as f32 * 0.25, -1.5, 1e4];
    }
    let path = tmp("rt.exr");
    write_exr(&img, &path).unwrap();
    assert_eq!(read_exr(&path).unwrap(), img);
    let png = tmp("rt.png");
    write_png(&img, &png).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 0);
}

fn sky(w: usize, h: usize) -> Image {
    let mut img = Image::new(w, h);
    for y in 0..h {
        for x in 0..w {
            img.data[y * w + x] = [1.0 + 4.0 * (y as f32 / h as f32), 0.5 + (x as f32 / w as f32), 0.2];
        }
    }
    img
}

/// The envmap's sampling density integrates to 1 and matches `pdf()` at its samples.
#[test]
fn envmap_density_is_normalized_and_consistent() {
    let s = sky(32, 16);
    let env = EnvMap::new(32, 16, s.data.clone(), Transform::IDENTITY, 1.0);
    let mut rng = SampleStream::new(1, 1, 1, 0);
    for _ in 0..1000 {
        let (d, pdf) = env.sample([rng.next_1d(), rng.next_1d()]).unwrap();
        assert!((d.length() - 1.0).abs() < 1e-9);
        assert!((env.pdf(d) - pdf).abs() < 1e-6 * pdf, "pdf {pdf} vs {}", env.pdf(d));
    }
    let n = 400;
    let mut total = 0.0;
    for i in 0..n {
        for j in 0..2 * n {
            let z = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
            let phi = std::f64::consts::PI * (j as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            total += env.pdf(DVec3::new(r * phi.cos(), r * phi.sin(), z));
        }
    }
    total *= 4.0 * std::f64::consts::PI / (2 * n * n) as f64;
    assert!((total - 1.0).abs() < 5e-3, "∫ pdf = {total}");
}

/// White furnace with an envmap of constant value: a diffuse albedo-1 sphere renders
/// the constant (path and bdpt); the envmap is loaded from an EXR through the XML.
#[test]
fn envmap_furnace_from_xml() {
    let mut img = Image::new(16, 8);
    img.data.iter_mut().for_each(|p| *p = [0.7, 0.7, 0.7]);
    let path = tmp("const.exr");
    write_exr(&img, &path).unwrap();
    for kind in ["path", "bdpt"] {
        let text = format!(
            r#"<scene version="3.0.0"><integrator type="{kind}"/>
            <sensor type="perspective"><float name="fov" value="30"/>
              <transform name="to_world"><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
              <sampler type="independent"><integer name="sample_count" value="32"/></sampler>
              <film type="hdrfilm"><integer name="width" value="12"/><integer name="height" value="12"/></film></sensor>
            <shape type="sphere"><float name="radius" value="0.6"/><bsdf type="diffuse"><rgb name="reflectance" value="1"/></bsdf></shape>
            <emitter type="envmap"><string name="filename" value="{}"/></emitter></scene>"#,
            path.file_name().unwrap().to_str().unwrap()
        );
        let scene = load_str(&text, path.parent().unwrap(), &[]).unwrap();
        assert!(matches!(scene.emitters[0], Emitter::EnvMap(_)));
        let m = render(&scene, &RenderOptions::default()).image.mean();
        assert!((m[0] - 0.7).abs() < 0.01, "{kind}: envmap furnace {m:?}");
    }
}

fn sphere_grid_scene(shape_xml: &str, dir: &Path) -> isopath_render::Scene {
    let text = format!(
        r#"<scene version="3.0.0"><integrator type="direct"/>
        <sensor type="perspective"><float name="fov" value="35"/>
          <transform name="to_world"><lookat origin="0.5,0.5,3" target="0.5,0.5,0.5" up="0,1,0"/></transform>
          <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
          <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/><rfilter type="box"/></film></sensor>
        {shape_xml}
        <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="180"/><scale value="0.5"/><translate x="0.5" y="0.5" z="3"/></transform>
          <emitter type="area"><rgb name="radiance" value="5"/></emitter></shape></scene>"#
    );
    load_str(&text, dir, &[]).unwrap()
}

/// An `sdfgrid` read from a .vol file (both interpolations) and written inline renders
/// like the analytic sphere it samples (same seeds; differences only from the
/// grid's approximation of the surface near the silhouette).
#[test]
fn sdfgrid_from_vol_and_inline_match_the_analytic_sphere() {
    let c = DVec3::splat(0.5);
    let f = |x: DVec3| (x - c).length() - 0.3;
    let n = 24;
    let g = GridSdf::from_fn([n; 3], Interp::Linear, DAffine3::IDENTITY, f);
    let vol = VolGrid::from_grid(&g).unwrap();
    let path = tmp("sphere.vol");
    write_vol(&path, &vol).unwrap();
    let dir = path.parent().unwrap();
    let analytic = render(
        &sphere_grid_scene(
            r#"<shape type="sphere"><point name="center" value="0.5,0.5,0.5"/><float name="radius" value="0.3"/></shape>"#,
            dir,
        ),
        &RenderOptions::default(),
    )
    .image;
    let am = analytic.mean()[0];
    assert!(am > 0.01);
    for interp in ["linear", "cubic"] {
        let xml = format!(
            r#"<shape type="sdfgrid"><string name="filename" value="sphere.vol"/><string name="interpolation" value="{interp}"/></shape>"#
        );
        let img = render(&sphere_grid_scene(&xml, dir), &RenderOptions::default()).image;
        let m = img.mean()[0];
        assert!((m - am).abs() < 0.03 * am, "{interp}: grid image mean {m} vs analytic {am}");
    }
    // Inline data: the same values, x fastest.
    let data: Vec<String> = (0..n * n * n)
        .map(|i| {
            let (x, y, z) = (i % n, (i / n) % n, i / (n * n));
            let p = DVec3::new(x as f64, y as f64, z as f64) / (n - 1) as f64;
            format!("{}", f(p) as f32)
        })
        .collect();
    let xml = format!(
        r#"<shape type="sdfgrid"><string name="interpolation" value="linear"/><integer name="res_x" value="{n}"/><integer name="res_y" value="{n}"/><integer name="res_z" value="{n}"/><string name="data" value="{}"/></shape>"#,
        data.join(" ")
    );
    let img = render(&sphere_grid_scene(&xml, dir), &RenderOptions::default()).image;
    assert!((img.mean()[0] - am).abs() < 0.03 * am, "inline grid mean {} vs analytic {am}", img.mean()[0]);
}

/// Recording a path does not change it: the recorded contributions sum to the plain
/// estimate, vertices carry positive detached densities, and vertices on the implicit
/// sphere are flagged.
#[test]
fn path_record_replays_the_forward_estimate() {
    let scene = test_scene(IntegratorKind::Path, 5, 16, 1, 11);
    let integ = PathIntegrator::from_settings(&scene.integrator);
    let mut rec = PathRecord::new();
    let (mut n_implicit, mut n_events) = (0, 0);
    for pixel in 0..256u64 {
        let (x, y) = ((pixel % 16) as u32, (pixel / 16) as u32);
        let mut s1 = SampleStream::new(11, pixel, 0, 0);
        let cam = generate_camera_sample(&scene, x, y, &mut s1);
        let plain = integ.trace(&scene, &cam, &mut s1, &mut NoRecord);
        let mut s2 = SampleStream::new(11, pixel, 0, 0);
        let cam2 = generate_camera_sample(&scene, x, y, &mut s2);
        let recorded = integ.trace(&scene, &cam2, &mut s2, &mut rec);
        assert_eq!(plain, recorded);
        let total = rec.total();
        assert!((total.r - plain.r).abs() <= 1e-12 * plain.r.max(1.0), "record total {total:?} vs {plain:?}");
        let mut s3 = SampleStream::new(11, pixel, 0, 0);
        let cam3 = generate_camera_sample(&scene, x, y, &mut s3);
        let via_trait = integ.sample(&scene, &cam3, &mut s3, &mut SplatSink::none(&scene.film));
        assert_eq!(via_trait, plain);
        for (i, v) in rec.vertices.iter().enumerate() {
            assert!(v.pdf_dir > 0.0);
            if i > 0 && !v.delta_in {
                assert!(v.pdf_area > 0.0);
            }
            n_implicit += v.implicit as usize;
        }
        for c in &rec.connections {
            assert!(c.pdf_emitter > 0.0 && (c.vertex as usize) < rec.vertices.len());
        }
        n_events += rec.connections.len() + rec.emissions.len();
    }
    assert!(n_implicit > 0 && n_events > 100, "implicit vertices {n_implicit}, events {n_events}");
}

/// Recording a BDPT sample does not change it: the camera-side strategies sum to the
/// returned estimate, every strategy has a weight in (0, 1], light-tracing strategies
/// (t = 1) carry a film position, and subpath vertices on the implicit sphere are
/// flagged.
#[test]
fn bdpt_record_replays_the_forward_estimate() {
    use isopath_render::integrator::{BdptIntegrator, BdptRecord, BdptVertexKind};
    let scene = test_scene(IntegratorKind::Bdpt, 5, 16, 1, 13);
    let integ = BdptIntegrator::from_settings(&scene.integrator);
    let mut rec = BdptRecord::default();
    let (mut n_splat, mut n_implicit, mut n_inner) = (0, 0, 0);
    for pixel in 0..256u64 {
        let (x, y) = ((pixel % 16) as u32, (pixel / 16) as u32);
        let mut s1 = SampleStream::new(13, pixel, 0, 0);
        let cam = generate_camera_sample(&scene, x, y, &mut s1);
        let plain = integ.trace(&scene, &cam, &mut s1, &mut SplatSink::none(&scene.film), &mut NoRecord);
        let mut s2 = SampleStream::new(13, pixel, 0, 0);
        let cam2 = generate_camera_sample(&scene, x, y, &mut s2);
        let recorded = integ.trace(&scene, &cam2, &mut s2, &mut SplatSink::none(&scene.film), &mut rec);
        assert_eq!(plain, recorded);
        let mut sum = isopath_render::Color::zero();
        for e in &rec.strategies {
            assert!(e.mis_weight > 0.0 && e.mis_weight <= 1.0 + 1e-12, "weight {}", e.mis_weight);
            assert_eq!(e.splat.is_some(), e.t == 1);
            assert!((e.s as usize) <= rec.light.len() && (e.t as usize) <= rec.camera.len());
            if e.t == 1 {
                n_splat += 1;
            } else {
                sum += e.contribution;
            }
            n_inner += (e.s >= 2 && e.t >= 2) as usize;
        }
        assert!((sum.g - plain.g).abs() <= 1e-12 * plain.g.max(1.0), "strategies {sum:?} vs {plain:?}");
        n_implicit +=
            rec.camera.iter().chain(&rec.light).filter(|v| matches!(v.kind, BdptVertexKind::Surface { implicit: true, .. })).count();
    }
    assert!(n_splat > 0 && n_implicit > 0 && n_inner > 0, "splats {n_splat}, implicit {n_implicit}, inner {n_inner}");
}

#[test]
fn hits_carry_mitsubas_uv_parameterization() {
    let scene = load_str(
        r#"<scene version="3.0.0">
            <sensor type="perspective"><float name="fov" value="40"/><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
            <shape type="rectangle"><transform name="to_world"><scale value="2"/><translate value="0, 0, -5"/></transform></shape>
            <shape type="sphere"><point name="center" value="0, 0, 5"/><float name="radius" value="1"/></shape>
        </scene>"#,
        Path::new("."),
        &[],
    )
    .unwrap();
    // Rectangle [-2, 2]² at z = -5: the point (1, -1) is at local (0.5, -0.5).
    let hit = scene.intersect(DVec3::new(1.0, -1.0, 0.0), DVec3::NEG_Z, f64::INFINITY).unwrap();
    assert!((hit.uv - glam::DVec2::new(0.75, 0.25)).length() < 1e-12, "{:?}", hit.uv);
    // Sphere seen from below along +z, off-axis in +y: φ = π/2, v = θ/π of the hit.
    let hit = scene.intersect(DVec3::new(0.0, 0.6, 0.0), DVec3::Z, f64::INFINITY).unwrap();
    let d = (hit.p - DVec3::new(0.0, 0.0, 5.0)).normalize();
    assert!((hit.uv.x - 0.25).abs() < 1e-12 && (hit.uv.y - d.z.acos() / std::f64::consts::PI).abs() < 1e-12, "{:?}", hit.uv);
}
