//! Smooth shading normals on meshes: a coarse mesh sphere with its exact vertex normals
//! shades like the sphere it approximates (and its facets show with `face_normals`),
//! and the unidirectional and bidirectional integrators agree on a scene where light
//! reaches the camera through smooth-shaded facets (bdpt's light subpaths need the
//! adjoint shading-normal factor for that).

mod common;

use std::sync::Arc;

use common::*;
use glam::DVec3;
use isopath_render::bsdf::Bsdf;
use isopath_render::film::Filter;
use isopath_render::integrator::{generate_camera_sample, BdptIntegrator, BdptRecorder, SplatSink, StrategyEvent};
use isopath_render::mesh::{Mesh, MeshData};
use isopath_render::sampler::SampleStream;
use isopath_render::scene::IntegratorKind;
use isopath_render::shape::Geometry;
use isopath_render::{render, Color, Image, RenderOptions, Scene, SceneBuilder};

/// A latitude–longitude sphere of `rings` × `segments` quads (split into triangles,
/// outward), with the exact sphere normals at its vertices.
fn lat_long_sphere(centre: DVec3, radius: f64, rings: u32, segments: u32) -> MeshData {
    let mut data = MeshData::default();
    for i in 0..=rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            let n = DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            data.positions.push(centre + radius * n);
            data.normals.push(n);
        }
    }
    let at = |i: u32, j: u32| i * segments + j % segments;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            if i > 0 {
                data.triangles.push([a, b, d]);
            }
            if i + 1 < rings {
                data.triangles.push([b, c, d]);
            }
        }
    }
    data
}

/// The floor z = 0, |x|, |y| ≤ 3, as two triangles whose shading normals all lean 40°
/// toward +x: shading and geometric normal far apart everywhere.
fn leaning_floor() -> Mesh {
    let lean = 40f64.to_radians();
    let n = DVec3::new(lean.sin(), 0.0, lean.cos());
    let data = MeshData {
        positions: [(-3.0, -3.0), (3.0, -3.0), (3.0, 3.0), (-3.0, 3.0)].map(|(x, y)| DVec3::new(x, y, 0.0)).to_vec(),
        normals: vec![n; 4],
        uvs: Vec::new(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    };
    Mesh::new(data, &Default::default(), false).unwrap()
}

/// A z-up floor under a rectangle light with one sphere on it: the implicit sphere, or a
/// coarse mesh of it (smooth-shaded unless `face_normals`). With `leaning`, the floor is
/// [`leaning_floor`].
fn sphere_scene(mesh: Option<bool>, kind: IntegratorKind, max_depth: i32, spp: u32, seed: u64) -> Scene {
    scene_with(mesh, false, kind, max_depth, spp, seed)
}

fn scene_with(mesh: Option<bool>, leaning: bool, kind: IntegratorKind, max_depth: i32, spp: u32, seed: u64) -> Scene {
    let mut b = SceneBuilder::new();
    b.look_at(DVec3::new(0.0, -3.0, 1.4), DVec3::new(0.0, 0.0, 0.5), DVec3::Z, 35.0);
    b.film(24, 24, Filter::Box { radius: 0.5 });
    b.sampler(spp, seed);
    b.integrator(settings(kind, max_depth));
    let white = b.add_bsdf(Bsdf::diffuse(Color::new(0.7, 0.6, 0.5)));
    if leaning {
        b.add_shape(Geometry::Mesh(Arc::new(leaning_floor())), white);
    } else {
        b.add_shape(Geometry::Rectangle(t(glam::DAffine3::from_scale(DVec3::new(3.0, 3.0, 1.0)))), white);
    }
    let (c, r) = (DVec3::new(0.0, 0.0, 0.55), 0.5);
    match mesh {
        None => b.add_shape(implicit_sphere(c, r), white),
        Some(face_normals) => {
            let m = Mesh::new(lat_long_sphere(c, r, 8, 12), &Default::default(), face_normals).unwrap();
            b.add_shape(Geometry::Mesh(Arc::new(m)), white)
        }
    };
    let black = b.add_bsdf(Bsdf::diffuse(Color::zero()));
    let l = b.add_shape(down_light(0.4, 0.4, 2.2), black);
    b.area_light(l, Color::splat(8.0));
    b.build().unwrap()
}

fn image(scene: &Scene) -> Image {
    let out = render(scene, &RenderOptions::default());
    assert_eq!(out.stats.nonfinite, 0);
    out.image
}

/// Pixels whose whole footprint (corners and centre) sees the sphere (shape 1) in every
/// one of `scenes`: the silhouette, a polygon for the meshes, is left out.
fn inside_sphere(scenes: &[&Scene]) -> Vec<bool> {
    let film = &scenes[0].film;
    let (w, h) = (film.width, film.height);
    let sees = |s: &Scene, fx: f64, fy: f64| {
        let (d, tmin, tmax) = s.camera.clipped_ray(fx, fy);
        let o = s.camera.position() + d * tmin;
        s.intersect(o, d, tmax - tmin).is_some_and(|hit| hit.shape == 1)
    };
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let pts = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)];
            scenes.iter().all(|s| pts.iter().all(|&(u, v)| sees(s, (x + u) / w as f64, (y + v) / h as f64)))
        })
        .collect()
}

fn rms_difference(a: &Image, b: &Image, mask: &[bool]) -> f64 {
    let sum: f64 = a
        .data
        .iter()
        .zip(&b.data)
        .zip(mask)
        .filter(|(_, &m)| m)
        .map(|((p, q), _)| (0..3).map(|c| (p[c] as f64 - q[c] as f64).powi(2)).sum::<f64>())
        .sum();
    let n = mask.iter().filter(|&&m| m).count();
    (sum / (3 * n) as f64).sqrt()
}

#[test]
fn a_smooth_shaded_coarse_sphere_shades_like_the_sphere() {
    let scenes = [None, Some(false), Some(true)].map(|m| sphere_scene(m, IntegratorKind::Path, 2, 256, 1));
    let mask = inside_sphere(&scenes.each_ref());
    assert!(mask.iter().filter(|&&m| m).count() > 60, "too few pixels inside the sphere");
    let [reference, smooth, faceted] = scenes.each_ref().map(image);
    let noise = rms_difference(&reference, &image(&sphere_scene(None, IntegratorKind::Path, 2, 256, 4)), &mask);
    let (e_smooth, e_faceted) = (rms_difference(&smooth, &reference, &mask), rms_difference(&faceted, &reference, &mask));
    eprintln!("rms against the implicit sphere inside it: smooth {e_smooth:.4}, faceted {e_faceted:.4}, noise {noise:.4}");
    assert!(e_smooth < 0.5 * e_faceted, "smooth shading is not closer to the sphere: {e_smooth} vs {e_faceted}");
    assert!(e_smooth < 3.0 * noise, "smooth shading differs from the sphere by more than noise: {e_smooth} vs {noise}");
}

#[test]
fn path_and_bdpt_agree_through_smooth_shaded_facets() {
    // Four segments: light reaches the camera after bounces on the smooth facets and the
    // leaning floor, where bdpt's light tracing and inner connections carry importance.
    for face_normals in [false, true] {
        let path = image(&scene_with(Some(face_normals), true, IntegratorKind::Path, 4, 512, 5)).mean();
        let bdpt = image(&scene_with(Some(face_normals), true, IntegratorKind::Bdpt, 4, 256, 6)).mean();
        eprintln!("face_normals {face_normals}: path {path:?} bdpt {bdpt:?}");
        for c in 0..3 {
            assert!((path[c] - bdpt[c]).abs() <= 0.01 * path[c], "face_normals {face_normals}: path {path:?} vs bdpt {bdpt:?}");
        }
    }
}

/// Sums of each BDPT strategy's unweighted contribution (its estimate alone), by (s, t).
#[derive(Default)]
struct PerStrategy {
    sums: std::collections::BTreeMap<(u32, u32), [f64; 3]>,
}

impl BdptRecorder for PerStrategy {
    fn strategy(&mut self, e: StrategyEvent) {
        // Light tracing also connects points outside the field of view (their splats
        // fall off the film): only those on it estimate the image.
        let on_film = e.splat.is_none_or(|f| f.iter().all(|v| (0.0..=1.0).contains(v)));
        if e.mis_weight > 0.0 && on_film {
            let c = e.contribution.scale(1.0 / e.mis_weight);
            let sum = self.sums.entry((e.s, e.t)).or_default();
            for (k, v) in [c.r, c.g, c.b].into_iter().enumerate() {
                sum[k] += v;
            }
        }
    }
}

#[test]
fn every_bidirectional_strategy_alone_sees_the_same_smooth_shading() {
    // Each strategy (s, t) on its own estimates all paths of s + t − 1 segments; with
    // shading normals the light-side ones (t = 1: light tracing) agree with the
    // camera-side ones only through the adjoint factor. A floor whose shading normals
    // lean 40° and a smooth coarse sphere; up to three segments.
    let scene = scene_with(Some(false), true, IntegratorKind::Bdpt, 3, 1, 7);
    let integrator = BdptIntegrator::from_settings(&scene.integrator);
    let mut rec = PerStrategy::default();
    let (w, h, spp) = (scene.film.width, scene.film.height, 192u64);
    for pixel in 0..(w * h) as u64 {
        for s in 0..spp {
            let mut stream = SampleStream::new(7, pixel, s, 0);
            let cam = generate_camera_sample(&scene, (pixel % w as u64) as u32, (pixel / w as u64) as u32, &mut stream);
            integrator.trace(&scene, &cam, &mut stream, &mut SplatSink::none(&scene.film), &mut rec);
        }
    }
    let n = (w * h) as f64 * spp as f64;
    let mean = |s: u32, t: u32| rec.sums.get(&(s, t)).map_or(0.0, |v| v.iter().sum::<f64>() / n);
    // Two segments (camera, one surface, the light) check the camera connection alone,
    // three the light subpath's scattering too. Tolerances: a few times the spread over
    // seeds (±1% and ±4%); without the factor the three-segment strategies with t ≤ 2
    // are 22–25% too bright.
    for (k, tolerance) in [(3, 0.03), (4, 0.10)] {
        let estimates: Vec<((u32, u32), f64)> = (0..=k).filter(|&s| k - s >= 1).map(|s| ((s, k - s), mean(s, k - s))).collect();
        eprintln!("{} segments: {estimates:?}", k - 1);

        let reference = mean(1, k - 1);
        assert!(reference > 0.0);
        for &((s, t), m) in &estimates {
            // s = 0 (a BSDF-sampled ray hitting the small light) is left out: far noisier.
            if s >= 1 {
                assert!((m - reference).abs() <= tolerance * reference, "strategy (s {s}, t {t}) = {m} against next-event {reference}");
            }
        }
    }
}
