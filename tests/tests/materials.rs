//! Textured BSDFs and the new materials: forward checks against analytic values and
//! the full derivative (interior + primary + secondary) of a moving implicit sphere
//! over a checkerboard floor next to a gold sphere, against finite differences.

use std::sync::Arc;

use glam::{DAffine3, DVec2, DVec3};
use isopath_estimators::spec::{check_differentiable_material, ParamSpec};
use isopath_estimators::ParamKind;
use isopath_render::bsdf::conductor_materials::conductor_ior;
use isopath_render::bsdf::{Bsdf, BsdfModel, BsdfTextures, Material, SmoothConductor, SmoothDielectric};
use isopath_render::emitter::Emitter;
use isopath_render::film::{Filter, Image};
use isopath_render::scene::{IntegratorKind, IntegratorSettings, Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::texture::{Checkerboard, Texture, UvTransform};
use isopath_render::{render, Color, RenderOptions};
use isopath_sdf::{ImplicitSurface, Sphere};
use isopath_tests::{check_fd, single_surface_scene, terms, FdSettings};

fn checkerboard(scale: f64) -> Texture {
    Texture::Checkerboard(Checkerboard {
        color0: Color::new(0.8, 0.6, 0.4),
        color1: Color::new(0.1, 0.2, 0.3),
        to_uv: UvTransform(DAffine3::from_scale(DVec3::new(scale, scale, 1.0))),
    })
}

fn textured_diffuse(t: Texture) -> Material {
    let mean = t.mean();
    Material::new(Bsdf::diffuse(mean), BsdfTextures { reflectance: Some(t), ..Default::default() }).expect("diffuse reflectance")
}

fn gold() -> Bsdf {
    let (e, k) = conductor_ior("Au").expect("Au");
    Bsdf::new(BsdfModel::Conductor(SmoothConductor {
        eta: Color::new(e[0], e[1], e[2]),
        k: Color::new(k[0], k[1], k[2]),
        specular_reflectance: Color::splat(1.0),
    }))
}

/// A floor (y = 0, half-size 1) seen from straight above under a constant environment of
/// radiance 1: a one-sided diffuse floor with nothing above it reflects exactly its
/// albedo, so every pixel is the texture's value at the point it sees (box filter,
/// pixels wholly inside one texel or checker cell).
fn flat_lit(material: Material, res: usize) -> (Scene, Image) {
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.0, 3.0, 0.0), DVec3::ZERO, DVec3::Z, 2.0 * (1.0f64 / 3.0).atan().to_degrees())
        .film(res, res, Filter::Box { radius: 0.5 })
        .sampler(256, 1)
        .integrator(IntegratorSettings { kind: IntegratorKind::Direct, ..IntegratorSettings::default() });
    let m = b.add_material(material);
    b.add_horizontal_square(0.0, 1.0, true, m);
    b.add_emitter(Emitter::Constant { radiance: Color::splat(1.0) });
    let scene = b.build().expect("flat-lit scene");
    let img = render(&scene, &RenderOptions::default()).image;
    (scene, img)
}

/// The texture value a pixel sees, if the pixel's four corners and centre all see the
/// same value (else `None`: the pixel straddles a texel or cell edge).
fn pixel_truth(scene: &Scene, t: &Texture, x: usize, y: usize, res: usize) -> Option<Color> {
    let mut v: Option<Color> = None;
    for (dx, dy) in [(0.02, 0.02), (0.98, 0.02), (0.02, 0.98), (0.98, 0.98), (0.5, 0.5)] {
        let (dir, tmin, tmax) = scene.camera.clipped_ray((x as f64 + dx) / res as f64, (y as f64 + dy) / res as f64);
        let o = scene.camera.position();
        let hit = scene.intersect(o + dir * tmin, dir, tmax - tmin)?;
        let c = t.eval(hit.uv, hit.p);
        match v {
            Some(p) if (p.r - c.r).abs().max((p.g - c.g).abs()).max((p.b - c.b).abs()) > 1e-9 => return None,
            _ => v = Some(c),
        }
    }
    v
}

fn compare_flat(label: &str, t: Texture, res: usize, tol: f64) {
    let (scene, img) = flat_lit(textured_diffuse(t.clone()), res);
    let (mut n, mut worst, mut mean) = (0, 0.0f64, 0.0f64);
    for y in 0..res {
        for x in 0..res {
            let Some(want) = pixel_truth(&scene, &t, x, y, res) else { continue };
            let got = img.data[y * res + x];
            for (g, w) in got.iter().zip([want.r, want.g, want.b]) {
                let e = (*g as f64 - w).abs() / w.max(0.05);
                worst = worst.max(e);
                mean += e / 3.0;
            }
            n += 1;
        }
    }
    mean /= n.max(1) as f64;
    println!("{label}: {n} interior pixels, relative error mean {mean:.4} worst {worst:.4}");
    assert!(n > res * res / 3, "{label}: too few pixels inside texels ({n})");
    // Noise only (256 spp): a wrong texel or cell would be off by tens of percent.
    assert!(mean < tol && worst < 5.0 * tol, "{label}: relative error mean {mean}, worst {worst}");
}

#[test]
fn checkerboard_floor_shows_its_two_albedos() {
    compare_flat("checkerboard", checkerboard(4.0), 32, 0.02);
}

/// A PNG written with sRGB encoding and read back as a `bitmap` (sRGB-decoded, nearest
/// and bilinear filtering) renders its texel values; `raw` skips the decoding.
#[test]
fn bitmap_round_trip_through_png() {
    let dir = std::env::temp_dir().join(format!("isopath-bitmap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tex.png");
    let mut src = Image::new(4, 4);
    for (i, p) in src.data.iter_mut().enumerate() {
        let (x, y) = (i % 4, i / 4);
        *p = [0.1 + 0.2 * x as f32, 0.05 + 0.25 * y as f32, if (x + y) % 2 == 0 { 0.9 } else { 0.02 }];
    }
    isopath_render::image_io::write_png(&src, &path).unwrap();
    let xml = |filter: &str, raw: bool| {
        format!(
            r#"<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="10"/><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
  <shape type="rectangle"><bsdf type="diffuse"><texture name="reflectance" type="bitmap">
    <string name="filename" value="tex.png"/><string name="filter_type" value="{filter}"/><boolean name="raw" value="{raw}"/>
  </texture></bsdf></shape>
</scene>"#
        )
    };
    for filter in ["nearest", "bilinear"] {
        let scene = isopath_render::xml::load_str(&xml(filter, false), &dir, &[]).expect("bitmap scene");
        let Texture::Bitmap(b) = textured_texture(&scene) else { panic!("bitmap expected") };
        // Texel centres: the decoded value is the original linear value up to 8-bit
        // quantization.
        for y in 0..4 {
            for x in 0..4 {
                let c = b.eval(DVec2::new((x as f64 + 0.5) / 4.0, (y as f64 + 0.5) / 4.0));
                let s = src.data[y * 4 + x];
                for (g, w) in [c.r, c.g, c.b].iter().zip(s) {
                    assert!((g - w as f64).abs() < 0.01 * (w as f64).max(0.05) + 2e-3, "{filter} texel {x},{y}: {g} vs {w}");
                }
            }
        }
        if filter == "nearest" {
            compare_flat("bitmap nearest", Texture::Bitmap(b), 24, 0.02);
        }
    }
    let raw = isopath_render::xml::load_str(&xml("nearest", true), &dir, &[]).expect("raw bitmap scene");
    let Texture::Bitmap(b) = textured_texture(&raw) else { panic!("bitmap expected") };
    let c = b.eval(DVec2::new(0.125, 0.125));
    assert!((c.r - isopath_render::image_io::srgb_encode(0.1) as f64).abs() < 3e-3, "raw keeps the encoded value: {}", c.r);
    std::fs::remove_dir_all(&dir).ok();
}

fn textured_texture(scene: &Scene) -> Texture {
    let m = scene.materials.iter().find(|m| m.is_textured()).expect("a textured material");
    m.textures().and_then(|t| t.reflectance.clone()).expect("reflectance texture")
}

/// The XML reader's errors for the new plugins name the line and the reason.
#[test]
fn xml_errors_for_materials_and_textures() {
    let wrap = |bsdf: &str| {
        format!(
            r#"<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="30"/><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
<shape type="sphere">{bsdf}</shape></scene>"#
        )
    };
    let err = |bsdf: &str| match isopath_render::xml::load_str(&wrap(bsdf), std::path::Path::new("."), &[]) {
        Ok(_) => panic!("accepted: {bsdf}"),
        Err(e) => e.to_string(),
    };
    let e = err(r#"<bsdf type="conductor"><string name="material" value="Xx"/></bsdf>"#);
    assert!(e.contains("unknown conductor material 'Xx'"), "{e}");
    let e = err(r#"<bsdf type="dielectric"><string name="int_ior" value="glassy"/></bsdf>"#);
    assert!(e.contains("unknown index of refraction"), "{e}");
    let e = err(r#"<bsdf type="twosided"><bsdf type="dielectric"/></bsdf>"#);
    assert!(e.contains("twosided of a dielectric"), "{e}");
    let e = err(
        r#"<bsdf type="diffuse"><texture name="reflectance" type="bitmap"><string name="filename" value="missing.png"/></texture></bsdf>"#,
    );
    assert!(e.contains("line 2"), "{e}");
    let e = err(r#"<bsdf type="diffuse"><texture name="reflectance" type="noise"/></bsdf>"#);
    assert!(e.contains("unknown texture plugin 'noise'"), "{e}");
    let e = err(r#"<bsdf type="conductor"><texture name="eta" type="checkerboard"/></bsdf>"#);
    assert!(e.contains("must be an rgb or float value"), "{e}");
    let ok = isopath_render::xml::load_str(
        &wrap(r#"<bsdf type="roughdielectric"><float name="int_ior" value="1.33"/><string name="ext_ior" value="air"/></bsdf>"#),
        std::path::Path::new("."),
        &[],
    );
    assert!(ok.is_ok(), "{:?}", ok.err());
}

/// A moving diffuse sphere (shape 0) above a checkerboard floor (y = 0.15), a small
/// gold sphere in front of it to the right, a rectangle light to the upper left: the
/// layout of the grid self-shadowing test of tests/tests/secondary.rs with a sphere.
/// The sphere's shading, silhouette and shadow move over the textured floor; paths
/// reflect off the gold sphere (delta lobe) on their way.
fn gold_and_checkers(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        let floor = b.add_material(textured_diffuse(checkerboard(4.0)));
        b.add_horizontal_square(0.15, 2.0, true, floor);
        let g = b.add_bsdf(gold());
        let (c, r) = (DVec3::new(1.0, 0.32, 1.0), 0.17);
        b.add_shape(Geometry::Implicit { surface: Arc::new(Sphere::new(c, r)), sphere: Some((c, r)) }, g);
        b.add_rectangle_light(DVec3::new(-0.6, 1.6, 0.9), DVec3::splat(0.5), 0.2, 40.0);
    };
    single_surface_scene(surface, Color::splat(0.6), (DVec3::new(0.5, 0.9, 2.6), DVec3::new(0.6, 0.45, 0.5), 36.0), 24, 2, &extra)
}

#[test]
fn sphere_translation_over_checkerboard_next_to_gold() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.5, 0.5, 0.5), 0.3));
    let s = FdSettings { h: 1e-2, spp: 96, batches: 16, block: 3, terms: terms("interior,primary,secondary"), ..FdSettings::default() };
    check_fd("checkerboard + gold: translation x", &gold_and_checkers, sphere, ParamKind::Translate(DVec3::X), &s);
}

/// Differentiating a glass, mirror or textured shape is refused with the shape's name; the same
/// materials on shapes that do not move are accepted.
#[test]
fn transmissive_and_specular_differentiated_shapes_are_refused() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.5, 0.5, 0.5), 0.3));
    let mut scene = gold_and_checkers(sphere);
    scene.shapes[0].name = "ball".to_string();
    assert!(ParamSpec::parse("translate:ball:x", &scene).is_ok());
    let glass = Bsdf::new(BsdfModel::Dielectric(SmoothDielectric {
        eta: 1.5,
        specular_reflectance: Color::splat(1.0),
        specular_transmittance: Color::splat(1.0),
    }));
    let i = scene.shapes[0].bsdf as usize;
    scene.materials[i] = glass.into();
    let e = ParamSpec::parse("translate:ball:x", &scene).unwrap_err();
    assert!(e.contains("'ball'") && e.contains("dielectric"), "{e}");
    scene.materials[i] = gold().into();
    assert!(check_differentiable_material(&scene, 0).unwrap_err().contains("conductor"));
    scene.materials[i] = textured_diffuse(checkerboard(2.0));
    assert!(check_differentiable_material(&scene, 0).unwrap_err().contains("checkerboard texture"));
    let grid = isopath_render::texture::VolumeTexture::new([2, 2, 2], vec![[0.5; 3]; 8], DAffine3::IDENTITY).unwrap();
    scene.materials[i] = textured_diffuse(Texture::Volume(Arc::new(grid)));
    assert!(check_differentiable_material(&scene, 0).is_ok(), "a volume texture follows the moving point");
}

/// A scene with a mirror-like shape says, in the boundary terms' reports, that
/// boundaries seen only through its delta lobe are not differentiated; a scene without
/// one says nothing.
#[test]
fn boundary_terms_name_the_delta_lobes_they_cannot_see_through() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.5, 0.5, 0.5), 0.3));
    let mut scene = gold_and_checkers(sphere);
    let gold = scene.shapes.iter().position(|s| scene.materials[s.bsdf as usize].bsdf.plugin_name() == "conductor").unwrap();
    scene.shapes[gold].name = "gold".to_string();
    let w = isopath_estimators::spec::delta_lobe_blind_spot(&scene).expect("a conductor is in the scene");
    assert!(w.contains("'gold' (conductor)"), "{w}");
    let mut space = isopath_estimators::ParamSpace::new();
    space.add_translation(0, DVec3::X);
    let ctx = isopath_estimators::Context::new(&scene, &space, 4, 1);
    let reports = isopath_estimators::derivative_image(&ctx, &terms("primary,secondary"), &|_| 1.0).reports;
    assert!(reports.iter().all(|r| r.ran && r.summary.contains("warning") && r.summary.contains("'gold'")), "{reports:?}");
    let diffuse = scene.shapes[gold].bsdf as usize;
    scene.materials[diffuse] = Bsdf::diffuse(Color::splat(0.5)).into();
    assert_eq!(isopath_estimators::spec::delta_lobe_blind_spot(&scene), None);
}

/// render/scenes/glass_gold.xml (glass, gold, rough glass and rough copper spheres on a
/// checkerboard floor) with `path` and `bdpt` against Mitsuba 3.9: image-quadrant means
/// of a 1024-spp `scalar_rgb` render (render/scripts/compare_materials.py compares whole
/// images).
#[test]
fn glass_and_gold_match_mitsuba() {
    const MITSUBA_QUADRANTS: [f64; 4] = [0.06719, 0.12418, 0.21582, 0.27607];
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../render/scenes/glass_gold.xml"));
    for integrator in ["path", "bdpt"] {
        let params = [("integrator".to_string(), integrator.to_string()), ("spp".to_string(), "48".to_string())];
        let scene = isopath_render::xml::load_file(path, &params).expect("glass_gold.xml");
        let img = render(&scene, &RenderOptions::default()).image;
        let (w, h) = (img.width, img.height);
        for (q, want) in MITSUBA_QUADRANTS.iter().enumerate() {
            let (qi, qj) = (q / 2, q % 2);
            let mut sum = 0.0;
            for y in qi * h / 2..(qi + 1) * h / 2 {
                for x in qj * w / 2..(qj + 1) * w / 2 {
                    sum += img.data[y * w + x].iter().map(|&c| c as f64).sum::<f64>() / 3.0;
                }
            }
            let mean = sum / ((w / 2) * (h / 2)) as f64;
            println!("{integrator} quadrant {q}: {mean:.5} (Mitsuba {want:.5})");
            assert!((mean / want - 1.0).abs() < 0.03, "{integrator} quadrant {q}: {mean} vs Mitsuba {want}");
        }
    }
}
