//! The secondary boundary term against finite differences on scenes where it is the whole
//! derivative: the camera sees only a floor with the moving shape's shadow.

use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3};
use isopath_estimators::ParamKind;
use isopath_render::bsdf::Bsdf;
use isopath_render::math::Transform;
use isopath_render::scene::{Scene, SceneBuilder};
use isopath_render::shape::Geometry;
use isopath_render::Color;
use isopath_sdf::{ImplicitSurface, Sphere};
use isopath_tests::terms;
use isopath_tests::{check_fd, measure_fd, single_surface_scene, FdSettings};

/// A floor (y = 0), a square light above it facing down, the shape between them out of
/// the camera's view, direct lighting only: the shape changes the image only through its
/// shadow.
fn shadow_scene(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        let floor = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        let t = Transform::new(DAffine3::from_scale_rotation_translation(
            DVec3::splat(2.0),
            DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
            DVec3::ZERO,
        ))
        .unwrap();
        b.add_shape(Geometry::Rectangle(t), floor);
        b.add_rectangle_light(DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, 0.3, 20.0);
    };
    single_surface_scene(surface, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, 0.1), 40.0), 24, 2, &extra)
}

fn secondary(h: f64) -> FdSettings {
    FdSettings { h, spp: 64, batches: 16, block: 3, terms: terms("secondary"), ..FdSettings::default() }
}

#[test]
fn sphere_shadow_translation_rotation_dilation() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.2, 0.0), 0.3));
    let s = secondary(5e-3);
    check_fd("shadow: offset", &shadow_scene, sphere.clone(), ParamKind::Offset, &s);
    check_fd("shadow: translation x", &shadow_scene, sphere.clone(), ParamKind::Translate(DVec3::X), &s);
    check_fd("shadow: translation toward the light", &shadow_scene, sphere.clone(), ParamKind::Translate(DVec3::Y), &s);
    check_fd("shadow: rotation", &shadow_scene, sphere, ParamKind::Rotate { axis: DVec3::Z, centre: DVec3::new(0.4, 1.0, 0.0) }, &s);
}

/// A static sphere shadows an implicit floor that moves along its normal: the boundary
/// lies on the static sphere (V_B = 0) and only the detector endpoint moves (the lever-arm
/// term of V_eff), plus the interior term from the floor's changing distance to the light.
fn moving_receiver_scene(floor: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
        let ball: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.2, 0.0), 0.3));
        b.add_shape(Geometry::Implicit { surface: ball, sphere: None }, white);
        b.add_rectangle_light(DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, 0.3, 20.0);
    };
    // Looking down steeply enough that the floor's far edge (at 8) stays off screen: an
    // open surface's rim is a boundary of its own, which this test is not about.
    single_surface_scene(floor, Color::splat(0.5), (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, -0.3), 40.0), 24, 2, &extra)
}

#[test]
fn moving_receiver_under_a_static_occluder() {
    let floor: Arc<dyn ImplicitSurface> =
        Arc::new(isopath_sdf::Plane::new(DVec3::Y, 0.0, isopath_sdf::Aabb::new(DVec3::new(-8.0, -0.05, -8.0), DVec3::new(8.0, 0.05, 8.0))));
    let s = FdSettings { terms: terms("interior,secondary"), ..secondary(5e-3) };
    check_fd("moving receiver", &moving_receiver_scene, floor, ParamKind::Offset, &s);
}

/// The harness has the power to reject an incomplete estimator: without the endpoints'
/// motion in V_eff (the lever-arm term), the secondary term misses the whole boundary
/// derivative of the moving receiver and fails.
#[test]
fn a_secondary_term_without_its_endpoint_velocities_fails() {
    use isopath_estimators::secondary::SecondaryTerm;
    let floor: Arc<dyn ImplicitSurface> =
        Arc::new(isopath_sdf::Plane::new(DVec3::Y, 0.0, isopath_sdf::Aabb::new(DVec3::new(-8.0, -0.05, -8.0), DVec3::new(8.0, 0.05, 8.0))));
    let mut terms = terms("interior");
    terms.push(Arc::new(SecondaryTerm { endpoint_velocities: false, ..SecondaryTerm::default() }));
    let s = FdSettings { terms, ..secondary(5e-3) };
    let r = measure_fd("moving receiver, no endpoint velocities", &moving_receiver_scene, floor, ParamKind::Offset, &s);
    assert!(!r.passes(&s), "dropping the endpoint terms must fail the harness: {r:?}");
}

// ---------------------------------------------------------------------------------------
// Guiding, indirect light, grid shapes, environment lighting.

use isopath_estimators::perturb::Perturbed;
use isopath_estimators::secondary::{Guiding, SecondaryTerm};
use isopath_estimators::{derivative_image, Budget, Context, TermList};
use isopath_render::emitter::{Emitter, EnvMap};
use isopath_sdf::{GridSdf, Interp};
use isopath_tests::{bunny_grid, check_voxel_fd, compare, scalar_space};

/// Looking down at the floor: the top of the (square, 40°) view is 6.6° below the
/// horizontal, so every point above the eye's height (0.6) is out of view; a shape there
/// changes the image only through the light it blocks.
const LOW_VIEW: (DVec3, DVec3, f64) = (DVec3::new(0.0, 0.6, -1.6), DVec3::new(0.0, 0.0, -0.4), 40.0);

/// A horizontal rectangle at height `y` (half-size `half`) facing up or down.
fn floor(b: &mut SceneBuilder, y: f64, half: f64, up: bool) {
    let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.5)));
    b.add_horizontal_square(y, half, up, white);
}

/// Indirect lighting: a floor and a ceiling (y = 2), a small one-sided light at y = 1.5
/// facing the ceiling, the shape (out of view, below the light's plane so it sees only
/// the light's black back) between the floor and the ceiling, three segments at most:
/// the floor is lit only by the ceiling, and the shape's effect on the image is the
/// indirect shadow on the floor (boundary segments ceiling → floor).
fn indirect_scene(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        floor(b, 0.0, 2.0, true);
        floor(b, 2.0, 2.0, false);
        b.add_rectangle_light(DVec3::new(0.3, 1.5, 0.6), DVec3::new(0.3, 2.0, 0.6), 0.25, 60.0);
    };
    single_surface_scene(surface, Color::splat(0.5), LOW_VIEW, 24, 3, &extra)
}

#[test]
fn indirect_shadow_translation_and_dilation() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 0.9, 0.3), 0.25));
    let s = FdSettings { spp: 96, batches: 12, ..secondary(1e-2) };
    check_fd("indirect: translation x", &indirect_scene, sphere.clone(), ParamKind::Translate(DVec3::X), &s);
    check_fd("indirect: offset", &indirect_scene, sphere, ParamKind::Offset, &s);
}

/// A lit sphere over a floor under a rectangle light, in view, with three and four path
/// segments: the floor also receives the light the sphere reflects, and along the lines
/// that graze the lit sphere only the source side's radiance jumps (docs/math.md (M25)).
/// Counting the sphere's own radiance as a jump too made this fail with mean z² 5.5.
fn lit_occluder_scene(depth: i32) -> impl Fn(Arc<dyn ImplicitSurface>) -> Scene {
    move |surface| {
        let extra = |b: &mut SceneBuilder| {
            floor(b, 0.15, 2.0, true);
            b.add_rectangle_light(DVec3::new(1.3, 1.6, 0.55), DVec3::new(0.6, 0.45, 0.5), 0.25, 30.0);
        };
        single_surface_scene(surface, Color::splat(0.6), (DVec3::new(0.5, 0.9, 2.6), DVec3::new(0.6, 0.45, 0.5), 36.0), 24, depth, &extra)
    }
}

#[test]
fn a_lit_occluder_with_three_and_four_segments() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.5, 0.5, 0.5), 0.3));
    let s = FdSettings { h: 5e-3, spp: 96, batches: 16, block: 3, terms: terms("interior,primary,secondary"), ..FdSettings::default() };
    for depth in [3, 4] {
        check_fd(
            &format!("lit occluder, {depth} segments: translation x"),
            &lit_occluder_scene(depth),
            sphere.clone(),
            ParamKind::Translate(DVec3::X),
            &s,
        );
    }
}

/// A constant environment (or an environment map) over the floor, the shape above it out
/// of view, direct lighting: the shape's soft shadow. The tangent directions are uniform
/// here (NEE on the tangent plane is for rectangle lights only).
fn env_scene(env: Emitter) -> impl Fn(Arc<dyn ImplicitSurface>) -> Scene {
    move |surface| {
        let env = env.clone();
        let extra = move |b: &mut SceneBuilder| {
            floor(b, 0.0, 2.0, true);
            b.add_emitter(env.clone());
        };
        single_surface_scene(surface, Color::splat(0.5), LOW_VIEW, 24, 2, &extra)
    }
}

/// An equirectangular map: dim blue sky, a bright patch (the "sun") toward +y+x.
fn sky_map() -> Emitter {
    let (w, h) = (32, 16);
    let data = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if y < 4 && (4..10).contains(&x) {
                [12.0, 11.0, 9.0]
            } else {
                [0.3, 0.4, 0.6]
            }
        })
        .collect();
    Emitter::EnvMap(Box::new(EnvMap::new(w, h, data, Transform::IDENTITY, 1.0)))
}

#[test]
fn environment_shadows_constant_and_map() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 0.9, 0.3), 0.25));
    let s = FdSettings { spp: 96, batches: 12, ..secondary(1e-2) };
    let constant = env_scene(Emitter::Constant { radiance: Color::splat(1.0) });
    check_fd("constant environment: translation y", &constant, sphere.clone(), ParamKind::Translate(DVec3::Y), &s);
    let map = env_scene(sky_map());
    check_fd("environment map: translation x", &map, sphere, ParamKind::Translate(DVec3::X), &s);
}

/// A grid shape in the unit cube under a rectangle light to its upper left, on a floor,
/// seen by the camera: self-shadows and the shadow on the floor (all three terms).
fn self_shadow_scene(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        floor(b, 0.15, 2.0, true);
        b.add_rectangle_light(DVec3::new(-0.6, 1.6, 0.9), DVec3::splat(0.5), 0.2, 40.0);
    };
    single_surface_scene(surface, Color::splat(0.6), (DVec3::new(0.5, 0.9, 2.6), DVec3::new(0.5, 0.45, 0.5), 32.0), 24, 2, &extra)
}

fn all_terms(h: f64) -> FdSettings {
    FdSettings { h, spp: 32, batches: 12, block: 3, terms: terms("interior,primary,secondary"), ..FdSettings::default() }
}

#[test]
fn grid_bunny_self_shadowing_translation() {
    let g: Arc<dyn ImplicitSurface> = bunny_grid(32);
    check_fd("bunny self-shadow: translation x", &self_shadow_scene, g, ParamKind::Translate(DVec3::X), &all_terms(4e-3));
}

#[test]
fn grid_bunny_self_shadowing_rotation() {
    let g: Arc<dyn ImplicitSurface> = bunny_grid(32);
    let kind = ParamKind::Rotate { axis: DVec3::Y, centre: DVec3::splat(0.5) };
    check_fd("bunny self-shadow: rotation", &self_shadow_scene, g, kind, &all_terms(4e-3));
}

/// The secondary term alone must carry the derivative of the floor shadow: the same scene
/// without it fails the FD test (guards against the test passing on the other terms).
#[test]
fn grid_bunny_shadow_needs_the_secondary_term() {
    let g: Arc<dyn ImplicitSurface> = bunny_grid(32);
    let space = scalar_space(ParamKind::Translate(DVec3::X));
    let kind = ParamKind::Translate(DVec3::X);
    let base = self_shadow_scene(g.clone());
    let plus = self_shadow_scene(Arc::new(Perturbed::along(g.clone(), kind, 4e-3)));
    let minus = self_shadow_scene(Arc::new(Perturbed::along(g, kind, -4e-3)));
    let s = FdSettings { terms: terms("interior,primary"), batches: 6, ..all_terms(4e-3) };
    let r = compare(&base, &space, &|_| 1.0, &plus, &minus, &s);
    println!("bunny without secondary: z² mean {:.2}, sums {:.4} vs FD {:.4} ± {:.4}", r.mean_z2, r.sum, r.fd_sum, r.sum_diff.1);
    assert!(r.mean_z2 > 2.0 * s.max_z2, "without the secondary term the bunny's shadows must fail: z² {}", r.mean_z2);
}

/// A voxel of a grid sphere whose basis function straddles the shadow terminator seen
/// from the light: it moves the floor shadow's edge.
#[test]
fn single_voxel_of_a_grid_sphere_shadow() {
    let n = 16;
    let centre = DVec3::new(0.05, 1.2, 0.0);
    let to_world = DAffine3::from_scale_rotation_translation(DVec3::splat(0.8), DQuat::IDENTITY, centre - DVec3::splat(0.4));
    let g = Arc::new(GridSdf::from_fn([n, n, n], Interp::Cubic, to_world, |x| (x - centre).length() - 0.3));
    let scene = shadow_scene(g.clone());
    // The terminator seen from the light (straight above) is the sphere's equator: a rim
    // point on it toward −z (the camera's side), and its stencil tap of largest weight.
    let rim = centre + DVec3::new(0.0, 0.0, -0.3);
    let mut st = isopath_sdf::Stencil::new();
    g.param_stencil(rim, &mut st);
    let j = st.as_slice().iter().max_by(|a, b| a.weight.partial_cmp(&b.weight).unwrap()).unwrap().index;
    let h = 2e-2;
    check_voxel_fd("shadow voxel", &scene, g, j, &FdSettings { spp: 32, batches: 12, ..secondary(h) });
}

/// Guiding changes only the variance: the guided and unguided derivative images of the
/// shadow scene agree within their batch errors, and a guide built once and passed in
/// ([`Guiding::Fixed`]) gives an estimate as valid as a fresh pilot's.
#[test]
fn guided_unguided_and_reused_guide_agree() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.2, 0.0), 0.3));
    let scene = shadow_scene(sphere);
    let space = scalar_space(ParamKind::Translate(DVec3::X));
    let term = |guiding: Guiding| -> TermList {
        vec![Arc::new(SecondaryTerm { budget: Budget::PerPixel(32.0), nee_fraction: 0.5, guiding, ..SecondaryTerm::default() })]
    };
    let guide = {
        let ctx = Context::new(&scene, &space, 32, 1000);
        SecondaryTerm::default().build_guide(&ctx).expect("a guide")
    };
    assert!(guide.pilot_lines > 0 && guide.occluders() == 1);
    let batches = 10;
    let mut sums = Vec::new();
    for guiding in [Guiding::Off, Guiding::pilot(), Guiding::Fixed(guide)] {
        let terms = term(guiding);
        let v: Vec<f64> = (0..batches)
            .map(|seed| {
                let ctx = Context::new(&scene, &space, 32, seed);
                derivative_image(&ctx, &terms, &|_| 1.0).pixels.iter().map(|p| p[0] + p[1] + p[2]).sum()
            })
            .collect();
        let m = v.iter().sum::<f64>() / batches as f64;
        let se = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / ((batches - 1) * batches) as f64).sqrt();
        sums.push((m, se));
    }
    println!("image sums (off, pilot, fixed): {sums:?}");
    assert!(sums[0].0.abs() > 5.0 * sums[0].1, "the scene must have a derivative");
    for &(m, se) in &sums[1..] {
        let (m0, se0) = sums[0];
        assert!((m - m0).abs() < 4.0 * se.hypot(se0), "guided {m} ± {se} vs unguided {m0} ± {se0}");
    }
}

/// A 24³ tricubic grid sphere of radius `r` around `centre` (grid box 2.6 r wide).
fn grid_sphere(centre: DVec3, r: f64) -> Arc<dyn ImplicitSurface> {
    let to_world = DAffine3::from_scale_rotation_translation(DVec3::splat(2.6 * r), DQuat::IDENTITY, centre - DVec3::splat(1.3 * r));
    Arc::new(GridSdf::from_fn([24, 24, 24], Interp::Cubic, to_world, move |x| (x - centre).length() - r))
}

fn grid_settings() -> FdSettings {
    FdSettings { spp: 96, batches: 12, ..secondary(1e-2) }
}

/// Rotation about an axis off the sphere's centre: the shape moves and turns.
const GRID_ROTATION: ParamKind = ParamKind::Rotate { axis: DVec3::Z, centre: DVec3::new(0.5, 0.7, 0.3) };

#[test]
fn indirect_shadow_of_a_grid_sdf_translation() {
    let g = grid_sphere(DVec3::new(0.05, 0.9, 0.3), 0.25);
    check_fd("indirect, grid sphere: translation z", &indirect_scene, g, ParamKind::Translate(DVec3::Z), &grid_settings());
}

/// Rotation about an off-centre axis. Its FD reference needs more care than the
/// translations': this scene's floor samples are heavy-tailed (a floor → ceiling bounce
/// that lands on the bright spot right above the light carries ~15× a pixel's mean), so a
/// shadow-edge crossing in an FD render is a rare, large jump; with 12 batches the FD of
/// a block was typically slightly negative with rare big positive batches (seeds 0–23,
/// block (3, 3): the derivative 0.11–0.37 every seed, the FD −0.36…+1.54, mean 0.11 and
/// rising), the batch SE missed the tail and the test failed (z² 3.8). The rotated
/// surface itself renders right: `Perturbed::along(.., Rotate, ±h)` gives images
/// bit-identical to the translation by ±h·ω×(c − pivot), its first hits equal a
/// `GridSdf` with the rotated placement on 200k rays, and the translation along
/// ω×(c − pivot) failed the same way (z² 3.7). Hence 48 batches of 24 spp (the tail is
/// then sampled in the SE) and a step of 6e-2 rad: a displacement of 0.03 at the sphere
/// (|ω×(c − pivot)| = 0.49), small against this indirect shadow's penumbra (≈ 0.3), so
/// more crossings per FD render. Power: a zero derivative fails (z² 6.0, sums 8σ apart);
/// a derivative scaled by 0.8 still passes here (the scale is checked on the shadow scene).
#[test]
fn indirect_shadow_of_a_grid_sdf_rotation() {
    let g = grid_sphere(DVec3::new(0.05, 0.9, 0.3), 0.25);
    let s = FdSettings { spp: 24, batches: 48, ..secondary(6e-2) };
    check_fd("indirect, grid sphere: rotation", &indirect_scene, g, GRID_ROTATION, &s);
}

#[test]
fn environment_map_shadow_of_a_grid_sdf_rotation() {
    let g = grid_sphere(DVec3::new(0.05, 0.9, 0.3), 0.25);
    check_fd("environment map, grid sphere: rotation", &env_scene(sky_map()), g, GRID_ROTATION, &grid_settings());
}

/// A rotation of a sphere about an off-centre axis is a translation of its centre plus a
/// spin that does not move the surface: with the same random numbers the derivative image
/// of the rotation must equal the same combination of the translations' (the velocity is
/// the only thing that differs, and it enters linearly).
#[test]
fn indirect_rotation_is_the_combination_of_translations() {
    use isopath_estimators::derivative_image;
    let g: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 0.9, 0.3), 0.25));
    let scene = indirect_scene(g);
    // ω × (c − pivot) for ω = e_z, c = (0.05, 0.9, 0.3), pivot = (0.5, 0.7, 0.3).
    let v = DVec3::Z.cross(DVec3::new(0.05, 0.9, 0.3) - DVec3::new(0.5, 0.7, 0.3));
    let t = terms("secondary");
    for seed in 0..2 {
        let img = |kind| derivative_image(&Context::new(&scene, &scalar_space(kind), 32, seed), &t, &|_| 1.0).pixels;
        let (r, x, y) = (img(GRID_ROTATION), img(ParamKind::Translate(DVec3::X)), img(ParamKind::Translate(DVec3::Y)));
        let scale = r.iter().map(|p| p[0].abs()).fold(0.0, f64::max);
        assert!(scale > 0.0, "the rotation must have a derivative");
        for i in 0..r.len() {
            let comb = v.x * x[i][0] + v.y * y[i][0];
            assert!((r[i][0] - comb).abs() <= 1e-6 * scale, "pixel {i}: rotation {} vs combination {comb}", r[i][0]);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Indirect detection: a shadow seen only through a bounce.

/// A floor lit by a square light straight above, a black sphere between them, and a wall
/// (z = −1, facing +z) that the camera looks at from in front; the camera sees neither the
/// floor, nor the sphere, nor the light. The wall is lit directly and by the floor, so the
/// floor's shadow reaches the image only through the wall (paths camera → wall → floor →
/// light, three segments): its boundary segments end on the floor (p_D), out of the
/// camera's view, and are detected only by continuing the detector subpath from p_D.
/// The wall (z = −1, facing +z) and the square light of [`wall_scene`].
fn wall_and_light(b: &mut SceneBuilder) {
    let white = b.add_bsdf(Bsdf::diffuse(Color::splat(0.7)));
    let t =
        Transform::new(DAffine3::from_scale_rotation_translation(DVec3::splat(2.0), DQuat::IDENTITY, DVec3::new(0.0, 1.0, -1.0))).unwrap();
    b.add_shape(Geometry::Rectangle(t), white);
    b.add_rectangle_light(DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO, 0.3, 20.0);
}

/// The camera of [`wall_scene`]: in front of the wall, looking at it.
const WALL_VIEW: (DVec3, DVec3, f64) = (DVec3::new(0.0, 0.5, 0.2), DVec3::new(0.0, 0.5, -1.0), 30.0);

fn wall_scene(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        floor(b, 0.0, 2.0, true);
        wall_and_light(b);
    };
    single_surface_scene(surface, Color::splat(0.0), WALL_VIEW, 24, 3, &extra)
}

fn wall_settings() -> FdSettings {
    FdSettings { spp: 64, batches: 12, ..secondary(5e-3) }
}

#[test]
fn indirectly_seen_shadow_translation_and_dilation() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.0, 0.0), 0.3));
    check_fd("shadow seen through a wall: translation x", &wall_scene, sphere.clone(), ParamKind::Translate(DVec3::X), &wall_settings());
    check_fd("shadow seen through a wall: offset", &wall_scene, sphere, ParamKind::Offset, &wall_settings());
}

/// The same scene with detection direct only (p_D connected to the camera, no bounce)
/// fails the FD comparison: the test above passes because of indirect detection.
#[test]
fn indirectly_seen_shadow_needs_indirect_detection() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.0, 0.0), 0.3));
    let kind = ParamKind::Offset;
    let s = FdSettings { batches: 6, ..wall_settings() };
    let (base, plus, minus) = (
        wall_scene(sphere.clone()),
        wall_scene(Arc::new(Perturbed::along(sphere.clone(), kind, s.h))),
        wall_scene(Arc::new(Perturbed::along(sphere, kind, -s.h))),
    );
    let direct: TermList = vec![Arc::new(SecondaryTerm { indirect_detection: false, ..SecondaryTerm::default() })];
    let s = FdSettings { terms: direct, ..s };
    let r = compare(&base, &scalar_space(kind), &|_| 1.0, &plus, &minus, &s);
    println!("direct detection only: z² mean {:.2}, sums {:.4} vs FD {:.4} ± {:.4}", r.mean_z2, r.sum, r.fd_sum, r.sum_diff.1);
    assert!(r.mean_z2 > 2.0 * s.max_z2, "without indirect detection the wall's shadow must fail: z² {}", r.mean_z2);
    assert!(r.sum_diff.0.abs() > 10.0 * r.sum_diff.1, "without indirect detection the image sums must differ");
}

/// The radiance by path length that serves every detector vertex: its sum up to k
/// segments equals, with the same random numbers, what the tracer with room for exactly
/// k segments returns (so a detector vertex x_i gets the radiance of paths that fit in
/// `max_depth`, nothing longer).
#[test]
fn radiance_by_path_length_equals_truncated_traces() {
    use isopath_estimators::secondary::source::{DepthRadiance, SourceTracer};
    use isopath_render::integrator::{NoRecord, PathIntegrator, PathStart};
    use isopath_render::sampler::SampleStream;
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 0.9, 0.3), 0.25));
    let extra = |b: &mut SceneBuilder| {
        floor(b, 0.0, 2.0, true);
        floor(b, 2.0, 2.0, false);
        b.add_rectangle_light(DVec3::new(0.3, 1.5, 0.6), DVec3::new(0.3, 2.0, 0.6), 0.25, 60.0);
    };
    let scene = single_surface_scene(sphere, Color::splat(0.5), LOW_VIEW, 8, 7, &extra);
    let tracer = |max_depth| PathIntegrator { max_depth, rr_depth: 3, hide_emitters: false };
    let (mut bins, mut known) = (DepthRadiance::default(), DepthRadiance::default());
    let mut nonzero = [0usize; 6];
    for k in 0..400u64 {
        let u = ((k as f64 + 0.5) / 400.0, (k * 37 % 400) as f64 / 400.0);
        let (origin, dir) = (DVec3::new(u.0 * 2.0 - 1.0, 0.01, u.1 * 2.0 - 1.0), DVec3::new(0.3 * (u.1 - 0.5), 1.0, 0.2).normalize());
        bins.trace(&SourceTracer::Path(tracer(7)), &scene, origin, dir, None, &mut SampleStream::new(3, k, 0, 9));
        // Handing over the first hit (as the secondary term does) gives the same bins.
        let first = Some(scene.intersect(origin, dir, f64::INFINITY));
        known.trace(&SourceTracer::Path(tracer(7)), &scene, origin, dir, first, &mut SampleStream::new(3, k, 0, 9));
        assert_eq!(known.up_to(None), bins.up_to(None), "ray {k}: a known first hit changes the source radiance");
        for segments in 1..=6usize {
            let start = PathStart { origin, dir, tmax: f64::INFINITY, depth: 1, pdf_dir: 1.0, delta: true, throughput: Color::splat(1.0) };
            let l = tracer(segments as i32 + 1).trace_from(&scene, &start, &mut SampleStream::new(3, k, 0, 9), &mut NoRecord);
            let b = bins.up_to(Some(segments));
            for (c, v) in [l.r, l.g, l.b].into_iter().enumerate() {
                assert!((b[c] - v).abs() <= 1e-9 * (1.0 + v.abs()), "ray {k}, {segments} segments: binned {} vs traced {v}", b[c]);
            }
            nonzero[segments - 1] += (l.r > 0.0) as usize;
        }
    }
    // The light faces the ceiling: one segment reaches it from the floor only by hitting
    // its black back; two and more segments carry light.
    assert!(nonzero[1..].iter().all(|&n| n > 50), "paths of every length must carry light: {nonzero:?}");
}

/// [`wall_scene`] with the floor as a moving implicit plane under a static black sphere:
/// the floor's shadow boundary has V_B = 0, and the detector endpoint p_D (on the floor,
/// reached from the camera through the wall: a material-form vertex of the interior
/// term's paths) carries the whole boundary velocity, plus the interior term.
fn moving_floor_wall_scene(floor_surface: Arc<dyn ImplicitSurface>) -> Scene {
    let extra = |b: &mut SceneBuilder| {
        let black = b.add_bsdf(Bsdf::diffuse(Color::splat(0.0)));
        let ball: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.0, 0.0), 0.3));
        b.add_shape(Geometry::Implicit { surface: ball, sphere: None }, black);
        wall_and_light(b);
    };
    single_surface_scene(floor_surface, Color::splat(0.5), WALL_VIEW, 24, 3, &extra)
}

#[test]
fn indirectly_seen_moving_receiver() {
    let plane: Arc<dyn ImplicitSurface> =
        Arc::new(isopath_sdf::Plane::new(DVec3::Y, 0.0, isopath_sdf::Aabb::new(DVec3::new(-8.0, -0.05, -8.0), DVec3::new(8.0, 0.05, 8.0))));
    let s = FdSettings { terms: terms("interior,secondary"), ..wall_settings() };
    check_fd("moving floor seen through a wall", &moving_floor_wall_scene, plane, ParamKind::Offset, &s);
}

// ---------------------------------------------------------------------------------------
// Bidirectional secondary term (bdpt scenes).

/// [`wall_scene`] rendered and differentiated with `bdpt`.
fn wall_scene_bdpt(surface: Arc<dyn ImplicitSurface>) -> Scene {
    let mut s = wall_scene(surface);
    s.set_integrator(isopath_render::scene::IntegratorKind::Bdpt);
    s
}

#[test]
fn indirectly_seen_shadow_bidirectional() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.0, 0.0), 0.3));
    check_fd(
        "bdpt, shadow seen through a wall: translation x",
        &wall_scene_bdpt,
        sphere.clone(),
        ParamKind::Translate(DVec3::X),
        &wall_settings(),
    );
    check_fd("bdpt, shadow seen through a wall: offset", &wall_scene_bdpt, sphere, ParamKind::Offset, &wall_settings());
}

/// Batch mean and standard error of the image sum of the secondary derivative along
/// `kind` (secondary term only) over `batches` seeds.
fn secondary_sum(scene: &Scene, kind: ParamKind, spp: u32, batches: u64) -> (f64, f64) {
    use isopath_estimators::derivative_image;
    let space = scalar_space(kind);
    let t = terms("secondary");
    let v: Vec<f64> = (0..batches)
        .map(|seed| derivative_image(&Context::new(scene, &space, spp, seed), &t, &|_| 1.0).pixels.iter().map(|p| p[0] + p[1] + p[2]).sum())
        .collect();
    let m = v.iter().sum::<f64>() / batches as f64;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / ((batches - 1) * batches) as f64).sqrt())
}

/// The bidirectional detector (every split of the detector side between a subpath from
/// p_D and a camera subpath, balance heuristic) and the unidirectional one estimate the
/// same derivative: image sums of the wall scene agree. At 12² a sixth of the image sum
/// is in border pixels, whose filters reach past the film: camera subpaths through
/// [0,1]² only, not the padded film, made the bidirectional sum 3% low (fails here).
#[test]
fn bidirectional_and_unidirectional_detection_agree() {
    let sphere: Arc<dyn ImplicitSurface> = Arc::new(Sphere::new(DVec3::new(0.05, 1.0, 0.0), 0.3));
    let small = |bdpt: bool| {
        let mut s = single_surface_scene(sphere.clone(), Color::splat(0.0), WALL_VIEW, 12, 3, &|b: &mut SceneBuilder| {
            floor(b, 0.0, 2.0, true);
            wall_and_light(b);
        });
        if bdpt {
            s.set_integrator(isopath_render::scene::IntegratorKind::Bdpt);
        }
        s
    };
    let kind = ParamKind::Offset;
    let (u, su) = secondary_sum(&small(false), kind, 512, 32);
    let (b, sb) = secondary_sum(&small(true), kind, 128, 24);
    println!("path {u:.4} ± {su:.4}, bdpt {b:.4} ± {sb:.4}");
    assert!((u - b).abs() < 4.0 * su.hypot(sb), "path {u} ± {su} vs bdpt {b} ± {sb}");
}

/// Environment NEE through the plane–sphere table (`EnvTable`) against uniform tangent
/// directions on the env-map shadow (translation x, same line budget, 48 seeds each): both
/// estimate the same derivative image (image sums within 4σ — a weak check, the uniform
/// estimate is heavy-tailed; the sampler's densities are checked exactly by the unit tests
/// of `secondary::tangent` and `secondary::env_table`, and the FD tests above run with the
/// table), and the table lowers the summed per-pixel variance (measured 3.1×; fails if the
/// table is not used).
#[test]
fn environment_nee_agrees_with_uniform_directions_and_lowers_the_variance() {
    let scene = env_scene(sky_map())(Arc::new(Sphere::new(DVec3::new(0.0, 0.25, -0.4), 0.25)));
    let space = scalar_space(ParamKind::Translate(DVec3::X));
    let run = |nee_fraction: f64| {
        let term = SecondaryTerm { nee_fraction, guiding: Guiding::Off, ..SecondaryTerm::default() };
        let terms: TermList = vec![Arc::new(term)];
        let start = std::time::Instant::now();
        let imgs: Vec<Vec<f64>> = (0..48)
            .map(|seed| {
                let ctx = Context::new(&scene, &space, 4, seed);
                derivative_image(&ctx, &terms, &|_| 1.0).pixels.iter().map(|p| p[0] + p[1] + p[2]).collect()
            })
            .collect();
        let secs = start.elapsed().as_secs_f64();
        let n = imgs.len() as f64;
        let sums: Vec<f64> = imgs.iter().map(|i| i.iter().sum()).collect();
        let mean = sums.iter().sum::<f64>() / n;
        let se = (sums.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n * (n - 1.0))).sqrt();
        let var: f64 = (0..imgs[0].len())
            .map(|j| {
                let m = imgs.iter().map(|i| i[j]).sum::<f64>() / n;
                imgs.iter().map(|i| (i[j] - m).powi(2)).sum::<f64>() / (n - 1.0)
            })
            .sum();
        (mean, se, var, secs)
    };
    let (mu, su, vu, tu) = run(0.0);
    let (mt, st, vt, tt) = run(0.5);
    println!("uniform: sum {mu:.3} ± {su:.3}, variance {vu:.4e}, {tu:.2} s; table: sum {mt:.3} ± {st:.3}, variance {vt:.4e}, {tt:.2} s; variance ratio {:.2}", vu / vt);
    assert!((mu - mt).abs() < 4.0 * su.hypot(st), "uniform {mu} ± {su} vs table {mt} ± {st}");
    assert!(vt < vu, "the table does not lower the variance: {vt} vs uniform {vu}");
}
