//! Inverse rendering end to end at a tiny size: a sphere grid (12³ then 16³) recovers the
//! bunny from four 24×24 views in 24 iterations with the default (3-level multiscale)
//! image loss. The loss must drop at least 1.6x and the Chamfer distance 1.7x; a second
//! run, interrupted by a checkpoint (written, read back and resumed before a
//! coarse-to-fine stage change), must end bit for bit where the uninterrupted one does
//! (so two runs agree, and resuming changes nothing).

use std::sync::Arc;

use glam::DVec3;
use isopath_estimators::optim::checkpoint::Checkpoint;
use isopath_estimators::optim::inverse::{cube_placement, sphere_grid};
use isopath_estimators::optim::views::Studio;
use isopath_estimators::optim::{Alone, LearningRate, Optimizer, Settings, ViewGradient, ViewShare};
use isopath_sdf::{extract_mesh, mesh_chamfer, mesh_to_sdf, Aabb, GridSdf, ImplicitSurface, MeshToSdfOptions, TriMesh};

const BUNNY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/meshes/bunny.obj");

struct Job {
    studio: Studio,
    reference: Arc<dyn ImplicitSurface>,
    reference_mesh: TriMesh,
    initial: GridSdf,
    settings: Settings,
}

fn job() -> Job {
    let placement = cube_placement(DVec3::ZERO, 0.5);
    let mesh = TriMesh::load_obj(BUNNY).expect("bunny.obj").normalized_into(&Aabb::cube(DVec3::ZERO, 0.5), 0.8);
    let reference: Arc<dyn ImplicitSurface> = Arc::new(mesh_to_sdf(&mesh, placement, &MeshToSdfOptions::cubic(32)));
    let studio = Studio { views: 4, distance: 1.6, size: (24, 24), ..Studio::default() };
    let settings = Settings {
        iterations: 24,
        batch: 2,
        spp: 2,
        render_spp: 2,
        seed: 5,
        stages: vec![(0, 12), (12, 16)],
        warmup: 4,
        lr: LearningRate { base: 4e-2, decay: 0.01, reference_res: 32.0 },
        ..Settings::default()
    };
    Job { studio, reference, reference_mesh: mesh, initial: sphere_grid(12, placement, 0.3), settings }
}

fn optimizer(j: &Job) -> Optimizer {
    let views = j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 64, 1);
    Optimizer::new(views, 0, j.initial.clone(), j.settings.clone()).expect("optimizer")
}

fn chamfer(g: &GridSdf, reference: &TriMesh) -> f64 {
    mesh_chamfer(&extract_mesh(g, &g.bounding_box(), [32; 3]), reference, 4000, 3)
}

#[test]
fn short_optimization_reduces_loss_and_chamfer_deterministically_and_resumes_exactly() {
    let j = job();
    let mut a = optimizer(&j);
    let loss0 = a.full_loss(64);
    let chamfer0 = chamfer(a.grid(), &j.reference_mesh);
    while !a.done() {
        a.step();
    }
    let loss1 = a.full_loss(64);
    let chamfer1 = chamfer(a.grid(), &j.reference_mesh);
    println!(
        "loss {loss0:.4e} -> {loss1:.4e} ({:.2}x), chamfer {chamfer0:.4} -> {chamfer1:.4} ({:.2}x)",
        loss0 / loss1,
        chamfer0 / chamfer1
    );
    assert_eq!(a.grid().res(), [16; 3], "the coarse-to-fine schedule ends at 16³");
    // Measured at this commit: loss 2.11x, Chamfer 2.19x smaller (the loss includes the
    // noise of 64-spp renders and targets, which no shape removes). Over seeds 0–5 the
    // Chamfer factor is 1.84x–2.45x with this loss and 1.42x–1.74x with plain L2
    // (`loss_levels: 1`, which fails here: 1.47x), so the bounds leave room for another
    // realization of the noise and still require what the multiscale loss buys.
    assert!(loss1 < loss0 / 1.6, "loss {loss0} -> {loss1}: less than a 1.6x reduction");
    assert!(chamfer1 < chamfer0 / 1.7, "chamfer {chamfer0} -> {chamfer1}: less than a 1.7x reduction");

    // Interrupted before the stage change, checkpointed through a file, resumed.
    let mut b = optimizer(&j);
    for _ in 0..10 {
        b.step();
    }
    let dir = std::env::temp_dir().join(format!("isopath-optimize-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt");
    b.checkpoint().save(&path).unwrap();
    drop(b);
    let views = j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 64, 1);
    let mut b = Optimizer::resume(views, 0, j.settings.clone(), Checkpoint::load(&path).unwrap()).expect("resume");
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(b.iteration(), 10);
    while !b.done() {
        b.step();
    }
    assert_eq!(a.losses(), b.losses(), "resumed run's losses differ from the uninterrupted run");
    assert!(a.grid().data() == b.grid().data(), "resumed run's grid differs from the uninterrupted run");

    // A resume with another seed is refused.
    let other = Settings { seed: 6, ..j.settings.clone() };
    assert!(Optimizer::resume(b.views().to_vec(), 0, other, a.checkpoint()).is_err());
}

/// The gradient the loop descends (L2 adjoint of an independent render, then
/// [`isopath_estimators::gradient`]) against a finite difference of the loss along it:
/// for each term alone, the FD of the loss along g must be a positive fraction of g·g
/// (g·g itself is inflated by the estimator's variance, so the ratio is below 1; a wrong
/// sign or scale of the adjoint or of the parameter layout fails).
#[test]
fn loss_gradient_matches_finite_difference_along_itself() {
    use isopath_autodiff::GradBuffer;
    use isopath_estimators::optim::loss::l2;
    use isopath_estimators::{builtin_terms, gradient, Context, ParamSpace, TermOptions};
    use isopath_render::{render, RenderOptions};
    let j = job();
    let view = &j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 64, 1)[0];
    let grid = sphere_grid(12, cube_placement(DVec3::ZERO, 0.5), 0.3);
    for list in ["interior", "primary"] {
        let terms = builtin_terms(list, &TermOptions::gradients()).unwrap();
        let scene = j.studio.scene(0, Arc::new(grid.clone()));
        let loss_at = |g: &GridSdf| {
            let s = j.studio.scene(0, Arc::new(g.clone()));
            let img = render(&s, &RenderOptions { spp: Some(256), seed: Some(9), ..Default::default() }).image;
            l2(&img, &view.target)
        };
        let (_, adjoint) = loss_at(&grid);
        let mut space = ParamSpace::new();
        space.add_grid_values(0, &grid);
        let mut buf = GradBuffer::<f32>::new(space.len(), 8);
        gradient(&Context::new(&scene, &space, 64, 3), &terms, &adjoint, &mut buf);
        let g = buf.reduce();
        let norm2: f64 = g.iter().map(|v| v * v).sum();
        let eps = 0.01 / norm2.sqrt();
        let moved = |s: f64| {
            let mut m = grid.clone();
            m.modify(|v| v.iter_mut().zip(&g).for_each(|(x, d)| *x += (s * eps * d) as f32));
            loss_at(&m).0
        };
        let fd = (moved(1.0) - moved(-1.0)) / (2.0 * eps);
        println!("{terms:?}: g·g = {norm2:.4e}, FD along g = {fd:.4e} (ratio {:.2})", fd / norm2);
        assert!(fd > 0.25 * norm2 && fd < 1.5 * norm2, "{terms:?}: FD of the loss along g is {fd:.4e}, g·g is {norm2:.4e}");
    }
}

/// Redistancing inside the loop keeps the coefficients near the surface (so repeated
/// passes cannot drift the zero set, which full redistancing of a 16³ spline does: this
/// test prints both) and repairs the far field.
#[test]
fn far_field_redistancing_keeps_the_surface_and_repairs_the_far_field() {
    use isopath_estimators::optim::inverse::redistance_far_field;
    let start = sphere_grid(16, cube_placement(DVec3::ZERO, 0.5), 0.3);
    let mesh = |g: &GridSdf| extract_mesh(g, &g.bounding_box(), [32; 3]);
    let m0 = mesh(&start);
    let (mut band, mut full) = (start.clone(), start.clone());
    for _ in 0..20 {
        band = redistance_far_field(&band, 3.0);
        full = redistance_far_field(&full, 0.0);
    }
    let (drift_band, drift_full) = (mesh_chamfer(&mesh(&band), &m0, 4000, 1), mesh_chamfer(&mesh(&full), &m0, 4000, 1));
    println!("zero-set drift after 20 passes: band kept {drift_band:.2e}, full {drift_full:.2e}");
    assert!(drift_band < 1e-6, "far-field redistancing moved the surface by {drift_band}");
    // A corrupted far-field coefficient (a corner, 0.6 from the sphere) is repaired.
    let mut bad = start.clone();
    bad.modify(|v| v[0] = -0.2);
    let fixed = redistance_far_field(&bad, 3.0);
    assert!((fixed.data()[0] - start.data()[0]).abs() < 0.05, "corner value {} (was {})", fixed.data()[0], start.data()[0]);
}

/// A `cubic_interpolating` grid (a Mitsuba grid read so that the spline passes through its
/// samples) starts the optimizer as its own B-spline coefficients: the same surface. A
/// trilinear grid is refused, naming why.
#[test]
fn an_interpolating_grid_is_optimized_as_its_coefficients_and_a_trilinear_one_is_refused() {
    let j = job();
    let samples = sphere_grid(12, cube_placement(DVec3::ZERO, 0.5), 0.3).params().to_vec();
    let interpolating = GridSdf::interpolating([12; 3], samples.clone(), j.initial.to_world());
    let views = j.studio.views_of(j.reference.clone(), Arc::new(interpolating.clone()), 16, 1);
    let opt = Optimizer::new(views.clone(), 0, interpolating.clone(), j.settings.clone()).expect("an interpolating grid is accepted");
    assert!(!opt.grid().is_interpolating());
    for p in [DVec3::ZERO, DVec3::new(0.2, -0.1, 0.05), DVec3::new(0.29, 0.02, 0.0), DVec3::new(-0.1, 0.25, -0.12)] {
        let (a, b) = (opt.grid().value(p), interpolating.value(p));
        assert!((a - b).abs() < 1e-5, "at {p:?}: coefficients {a} against the interpolating grid {b}");
    }
    let linear = GridSdf::new([12; 3], samples, isopath_sdf::Interp::Linear, j.initial.to_world());
    let err = Optimizer::new(views, 0, linear, j.settings.clone()).err().expect("a trilinear grid is refused");
    assert!(err.contains("cannot be optimized"), "{err}");
}

/// Records the views' results of a process that computes them all.
struct Recording(std::cell::RefCell<Vec<Vec<ViewGradient>>>);

impl ViewShare for Recording {
    fn owns(&self, _position: usize, _batch_len: usize) -> bool {
        true
    }
    fn share(&self, batch_len: usize, mine: Vec<(usize, ViewGradient)>) -> Result<Vec<ViewGradient>, String> {
        let all = Alone.share(batch_len, mine)?;
        self.0.borrow_mut().push(all.clone());
        Ok(all)
    }
}

/// Computes nothing and is handed the recorded results, as a rank whose peers computed
/// every view would be; the results of the views it owns are checked against the record.
struct Replaying {
    record: Vec<Vec<ViewGradient>>,
    owned: usize,
    iteration: std::cell::Cell<usize>,
}

impl ViewShare for Replaying {
    fn owns(&self, position: usize, _batch_len: usize) -> bool {
        position == self.owned
    }
    fn share(&self, _batch_len: usize, mine: Vec<(usize, ViewGradient)>) -> Result<Vec<ViewGradient>, String> {
        let i = self.iteration.replace(self.iteration.get() + 1);
        for (p, g) in &mine {
            assert_eq!(g, &self.record[i][*p], "iteration {i}: an owned view's result differs from the single process's");
        }
        Ok(self.record[i].clone())
    }
}

#[test]
fn a_step_depends_only_on_the_shared_view_results_so_any_division_of_the_views_takes_the_same_step() {
    let j = job();
    let settings = Settings { iterations: 14, ..j.settings.clone() };
    let views = j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 64, 1);
    let mut single = Optimizer::new(views.clone(), 0, j.initial.clone(), settings.clone()).unwrap();
    let recording = Recording(Default::default());
    while !single.done() {
        single.step_shared(&recording).unwrap();
    }
    for owned in [0, 1] {
        let share = Replaying { record: recording.0.borrow().clone(), owned, iteration: 0.into() };
        let mut rank = Optimizer::new(views.clone(), 0, j.initial.clone(), settings.clone()).unwrap();
        while !rank.done() {
            rank.step_shared(&share).unwrap();
        }
        assert_eq!(rank.grid().data(), single.grid().data(), "the rank owning position {owned} took another step");
        assert_eq!(rank.losses(), single.losses());
    }
    // And the plain step is the single process's.
    let mut plain = Optimizer::new(views, 0, j.initial.clone(), settings).unwrap();
    while !plain.done() {
        plain.step();
    }
    assert_eq!(plain.grid().data(), single.grid().data());
    // A share that loses a view stops the step with an error.
    let mut broken =
        Optimizer::new(j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 8, 1), 0, j.initial.clone(), j.settings.clone())
            .unwrap();
    let err = broken.step_shared(&Replaying { record: vec![vec![]], owned: usize::MAX, iteration: 0.into() }).unwrap_err();
    assert!(err.contains("do not match the batch"), "{err}");
}

/// A neural SDF optimized for a few iterations at 16² pixels: the loss drops, and a run
/// interrupted by a checkpoint (through a file) and resumed ends bit for bit where the
/// uninterrupted one does; a checkpoint of another network is refused.
#[test]
fn a_neural_optimization_descends_and_resumes_exactly() {
    use isopath_estimators::optim::{NeuralOptimizer, NeuralSettings};
    use isopath_sdf::{NeuralConfig, NeuralSdf, Sphere};
    let j = job();
    let studio = Studio { size: (16, 16), ..j.studio.clone() };
    let domain = Aabb::cube(DVec3::ZERO, 0.5);
    let config = NeuralConfig { levels: vec![4, 8], hidden: vec![8, 8], seed: 2, ..NeuralConfig::default() };
    let net = NeuralSdf::new(domain, Arc::new(Sphere::new(DVec3::ZERO, 0.3)), config.clone()).unwrap();
    let settings = Settings { iterations: 8, warmup: 2, ..j.settings.clone() };
    let neural = NeuralSettings { lr: 2e-2, eikonal_points: 64, ..NeuralSettings::default() };
    let views = || studio.views_of(j.reference.clone(), Arc::new(net.clone()), 32, 1);
    let mut a = NeuralOptimizer::new(views(), 0, net.clone(), settings.clone(), neural.clone()).unwrap();
    let loss0 = a.full_loss(32);
    while !a.done() {
        a.step();
    }
    let loss1 = a.full_loss(32);
    println!("neural: loss {loss0:.4e} -> {loss1:.4e}");
    assert!(loss1 < loss0, "loss {loss0} -> {loss1}");
    assert!(a.network().params() != net.params());

    let mut b = NeuralOptimizer::new(views(), 0, net.clone(), settings.clone(), neural.clone()).unwrap();
    for _ in 0..3 {
        b.step();
    }
    let dir = std::env::temp_dir().join(format!("isopath-neural-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt");
    b.checkpoint().save(&path).unwrap();
    let mut b =
        NeuralOptimizer::resume(views(), 0, net.clone(), settings.clone(), neural.clone(), Checkpoint::load(&path).unwrap()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    while !b.done() {
        b.step();
    }
    assert_eq!(a.losses(), b.losses(), "resumed run's losses differ from the uninterrupted run");
    assert!(a.network().params() == b.network().params(), "resumed run's weights differ");
    let other = NeuralSdf::new(domain, Arc::new(Sphere::new(DVec3::ZERO, 0.3)), NeuralConfig { hidden: vec![8], ..config }).unwrap();
    assert!(NeuralOptimizer::resume(views(), 0, other, settings, neural, a.checkpoint()).is_err());
}

/// Shape and a volumetric albedo recovered together ([`Settings::albedo`]): the bunny is
/// coloured by a smooth RGB field over the grid cube, the optimization starts from a grey
/// sphere. Over 20 iterations (12³, then 16³ from iteration 8) the loss must drop, the
/// albedo at points of the reference surface must come closer to the truth by at least
/// 4 dB of PSNR, and a run interrupted by a checkpoint before the stage change must end
/// bit for bit where the uninterrupted one does, albedo included.
#[test]
fn shape_and_albedo_descend_together_and_resume_exactly() {
    use isopath_estimators::optim::albedo::with_albedo;
    use isopath_estimators::optim::{AlbedoSettings, View};
    use isopath_estimators::spec::replace_surface;
    use isopath_render::texture::VolumeTexture;
    use isopath_render::{render, Color, RenderOptions};

    let j = job();
    let placement = cube_placement(DVec3::ZERO, 0.5);
    let colour = |u: DVec3| Color::new(0.15 + 0.7 * u.x, 0.85 - 0.7 * u.y, 0.5 + 0.35 * (6.0 * u.z).sin());
    let res = 16;
    let data = (0..res * res * res)
        .map(|i| {
            let u = (DVec3::new((i % res) as f64, ((i / res) % res) as f64, (i / (res * res)) as f64) + 0.5) / res as f64;
            let c = colour(u);
            [c.r as f32, c.g as f32, c.b as f32]
        })
        .collect();
    let truth = Arc::new(VolumeTexture::new([res; 3], data, placement).unwrap());
    let views = || -> Vec<View> {
        let mut views = j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 64, 1);
        for (v, view) in views.iter_mut().enumerate() {
            let coloured = with_albedo(replace_surface(&view.scene, 0, j.reference.clone()), 0, &truth).unwrap();
            view.target = render(&coloured, &RenderOptions { spp: Some(64), seed: Some(100 + v as u64), ..Default::default() }).image;
        }
        views
    };
    let settings = Settings {
        iterations: 20,
        stages: vec![(0, 12), (8, 16)],
        albedo: Some(AlbedoSettings { lr: 0.05, initial: Color::splat(0.5) }),
        ..j.settings.clone()
    };
    let mut a = Optimizer::new(views(), 0, j.initial.clone(), settings.clone()).expect("optimizer with albedo");
    let loss0 = a.full_loss(64);
    while !a.done() {
        a.step();
    }
    let loss1 = a.full_loss(64);
    let points = isopath_sdf::chamfer::sample_surface_points(&j.reference_mesh, 4000, 7);
    let psnr = |albedo: &dyn Fn(DVec3) -> Color| {
        let se: f64 =
            points.iter().map(|&p| (0..3).map(|c| (truth.eval(p).to_array()[c] - albedo(p).to_array()[c]).powi(2)).sum::<f64>()).sum();
        -10.0 * (se / (3 * points.len()) as f64).log10()
    };
    let (before, after) = (psnr(&|_| Color::splat(0.5)), psnr(&|p| a.albedo().unwrap().eval(p)));
    println!("loss {loss0:.4e} -> {loss1:.4e}; albedo PSNR {before:.2} -> {after:.2} dB");
    assert_eq!(a.albedo().unwrap().res(), [16; 3], "the albedo grid follows the stages");
    assert!(loss1 < loss0 / 1.5, "loss {loss0} -> {loss1}");
    assert!(after > before + 4.0, "albedo PSNR {before:.2} -> {after:.2} dB");

    let mut b = Optimizer::new(views(), 0, j.initial.clone(), settings.clone()).unwrap();
    for _ in 0..5 {
        b.step();
    }
    let dir = std::env::temp_dir().join(format!("isopath-optimize-albedo-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt");
    b.checkpoint().save(&path).unwrap();
    drop(b);
    let mut b = Optimizer::resume(views(), 0, settings.clone(), Checkpoint::load(&path).unwrap()).expect("resume with albedo");
    std::fs::remove_dir_all(&dir).unwrap();
    while !b.done() {
        b.step();
    }
    assert_eq!(a.losses(), b.losses(), "resumed run's losses differ");
    assert!(a.grid().data() == b.grid().data(), "resumed run's grid differs");
    assert!(a.albedo().unwrap().data() == b.albedo().unwrap().data(), "resumed run's albedo differs");
    // A checkpoint without an albedo cannot resume a job that optimizes one.
    let plain = Settings { albedo: None, ..settings.clone() };
    let refused = Optimizer::resume(views(), 0, plain, a.checkpoint()).err().expect("refused");
    assert!(refused.contains("does not optimize one"), "{refused}");
}

/// Lighting estimation with the shape ([`Settings::environment`]): the targets are lit by
/// a 8×4 environment map with a bright warm quadrant, the views start from a uniform map.
/// Over 16 iterations the loss must drop, the map must come closer to the truth (its
/// solid-angle-weighted relative RMSE at least 1.3× smaller), and a run interrupted by a
/// checkpoint must end bit for bit where the uninterrupted one does.
#[test]
fn shape_and_environment_descend_together_and_resume_exactly() {
    use isopath_estimators::optim::environment::with_environment;
    use isopath_estimators::optim::{EnvironmentSettings, View};
    use isopath_estimators::spec::replace_surface;
    use isopath_render::emitter::EnvMap;
    use isopath_render::math::Transform;
    use isopath_render::{render, RenderOptions};

    let j = job();
    let (w, h) = (8, 4);
    let truth_data: Vec<[f32; 3]> =
        (0..w * h).map(|i| if i % w < 3 && i / w < 2 { [2.5, 2.0, 1.2] } else { [0.2 + 0.05 * (i % w) as f32, 0.3, 0.5] }).collect();
    let truth = EnvMap::new(w, h, truth_data, Transform::IDENTITY, 1.0);
    let start = EnvMap::new(w, h, vec![[0.5; 3]; w * h], Transform::IDENTITY, 1.0);
    let views = || -> Vec<View> {
        let mut views = j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 64, 1);
        for (v, view) in views.iter_mut().enumerate() {
            let lit = with_environment(replace_surface(&view.scene, 0, j.reference.clone()), &truth);
            view.target = render(&lit, &RenderOptions { spp: Some(64), seed: Some(200 + v as u64), ..Default::default() }).image;
            view.scene = with_environment(view.scene.clone(), &start);
        }
        views
    };
    let settings = Settings { iterations: 16, environment: Some(EnvironmentSettings { lr: 0.1 }), ..j.settings.clone() };
    let mut a = Optimizer::new(views(), 0, j.initial.clone(), settings.clone()).expect("optimizer with an environment");
    let loss0 = a.full_loss(64);
    while !a.done() {
        a.step();
    }
    let loss1 = a.full_loss(64);
    let error = |m: &EnvMap| {
        let (mut num, mut den) = (0.0, 0.0);
        for (i, (p, q)) in m.data.iter().zip(&truth.data).enumerate() {
            let s = (std::f64::consts::PI * (i / w) as f64 / (h - 1) as f64).sin().max(1e-3);
            for c in 0..3 {
                num += s * (p[c] as f64 - q[c] as f64).powi(2);
                den += s * (q[c] as f64).powi(2);
            }
        }
        (num / den).sqrt()
    };
    let (before, after) = (error(&start), error(a.environment().unwrap()));
    println!("loss {loss0:.4e} -> {loss1:.4e}; environment relative RMSE {before:.3} -> {after:.3}");
    assert!(loss1 < loss0 / 1.5, "loss {loss0} -> {loss1}");
    assert!(after < before / 1.3, "environment error {before:.3} -> {after:.3}");

    let mut b = Optimizer::new(views(), 0, j.initial.clone(), settings.clone()).unwrap();
    for _ in 0..6 {
        b.step();
    }
    let dir = std::env::temp_dir().join(format!("isopath-optimize-env-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt");
    b.checkpoint().save(&path).unwrap();
    drop(b);
    let mut b = Optimizer::resume(views(), 0, settings.clone(), Checkpoint::load(&path).unwrap()).expect("resume with an environment");
    std::fs::remove_dir_all(&dir).unwrap();
    while !b.done() {
        b.step();
    }
    assert_eq!(a.losses(), b.losses(), "resumed run's losses differ");
    assert!(a.grid().data() == b.grid().data(), "resumed run's grid differs");
    assert!(a.environment().unwrap().data == b.environment().unwrap().data, "resumed run's environment differs");
}

/// A named appearance parameter optimized with the shape ([`Settings::params`]): the
/// studio's constant sky (named "sky") lights the targets at 0.5, the views start at
/// 0.25. After 16 iterations its error must have shrunk at least 2.5×, and a run
/// interrupted by a checkpoint must end bit for bit where the uninterrupted one does.
#[test]
fn a_named_emission_descends_with_the_shape_and_resumes_exactly() {
    use isopath_estimators::optim::{ParamGroupSettings, View};
    use isopath_estimators::spec::{appearance_values, with_appearance_values, ParamSpec};

    let j = job();
    let name = |mut s: isopath_render::Scene| {
        let k = s.environment.expect("the studio's sky") as usize;
        s.emitter_names[k] = "sky".into();
        s
    };
    let views = || -> Vec<View> {
        let mut views = j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 64, 1);
        for v in views.iter_mut() {
            let s = name(v.scene.clone());
            let Ok(ParamSpec::Appearance(a)) = ParamSpec::parse("emitter:sky", &s) else { panic!("emitter:sky") };
            assert_eq!(appearance_values(&s, a.kind), vec![0.5; 3], "the studio's sky");
            v.scene = with_appearance_values(&s, a.kind, &[0.25; 3]).unwrap();
        }
        views
    };
    let group = ParamGroupSettings::new("emitter:sky", 0.03, &views()[0].scene).unwrap();
    assert_eq!((group.min, group.max), (0.0, f64::INFINITY), "an emission's box");
    let settings = Settings { iterations: 16, params: vec![group], ..j.settings.clone() };
    let mut a = Optimizer::new(views(), 0, j.initial.clone(), settings.clone()).expect("optimizer with a named group");
    while !a.done() {
        a.step();
    }
    let sky = a.param_groups()[0].values().to_vec();
    println!("sky 0.25 -> {sky:?} (targets 0.5)");
    assert!(sky.iter().all(|&v| (v - 0.5).abs() < 0.25 / 2.5), "sky {sky:?}");

    let mut b = Optimizer::new(views(), 0, j.initial.clone(), settings.clone()).unwrap();
    for _ in 0..7 {
        b.step();
    }
    let ckpt = b.checkpoint();
    drop(b);
    let mut b = Optimizer::resume(views(), 0, settings.clone(), ckpt).expect("resume with a named group");
    while !b.done() {
        b.step();
    }
    assert_eq!(a.losses(), b.losses(), "resumed run's losses differ");
    assert!(a.grid().data() == b.grid().data() && a.param_groups()[0].values() == b.param_groups()[0].values(), "resumed run differs");
    let none = Settings { params: Vec::new(), ..settings };
    assert!(Optimizer::resume(views(), 0, none, a.checkpoint()).err().expect("refused").contains("named parameter groups"));
}
