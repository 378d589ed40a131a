//! Automatic budgets ([`isopath_estimators::allocate`]): the allocated derivative image
//! is the same quantity as the fixed-budget one (no bias from spreading samples over
//! terms and pixels), its predicted error matches the error it has, and a per-pixel
//! budget equal to a uniform one changes nothing.

use isopath_estimators::spec::ParamSpec;
use isopath_estimators::validate::{relative_rmse, BatchStats};
use isopath_estimators::{
    derivative_image, derivative_image_auto, AllocationSettings, Context, Goal, ParamSpace, TermOptions, TermRegistry,
};
use isopath_render::{xml, Scene};

/// The sphere-on-a-floor scene under its area light at `res`², with the parameter space
/// of the sphere's translation along x and that parameter's index: interior, primary and
/// secondary terms all contribute.
fn translated_ball(res: usize) -> (Scene, ParamSpace, u32) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/scenes/sphere_floor.xml");
    let scene = xml::load_file(path, &[("res".into(), res.to_string())]).expect("sphere_floor.xml");
    let (space, index) = ParamSpec::parse("translate:ball:x", &scene).unwrap().space(&scene);
    (scene, space, index.first())
}

/// Settings aiming at a relative error of 0.1 (small test images).
fn settings() -> AllocationSettings {
    AllocationSettings { goal: Goal::RelativeError(0.1), ..AllocationSettings::default() }
}

/// Sums over `block`² pixel blocks (channels summed): moving edges pool their rare
/// crossings, as the FD harness's blocks do.
fn blocks(img: &[[f64; 3]], width: usize, block: usize) -> Vec<f64> {
    let height = img.len() / width;
    let (bw, bh) = (width.div_ceil(block), height.div_ceil(block));
    let mut out = vec![0.0; bw * bh];
    for (k, p) in img.iter().enumerate() {
        let (x, y) = (k % width, k / width);
        out[(y / block) * bw + x / block] += p[0] + p[1] + p[2];
    }
    out
}

#[test]
fn the_allocated_image_agrees_with_the_fixed_budget_one() {
    let (scene, space, index) = translated_ball(24);
    let direction = move |j: u32| if j == index { 1.0 } else { 0.0 };
    let terms = TermRegistry::builtin().default_set(&TermOptions::images());
    let settings = settings();
    let pixels = 24 * 24;
    let (mut auto, mut fixed) = (BatchStats::new(pixels / 9), BatchStats::new(pixels / 9));
    let to_blocks = |img: &[[f64; 3]]| blocks(img, 24, 3).into_iter().map(|v| [v, 0.0, 0.0]).collect::<Vec<_>>();
    for seed in 0..10u64 {
        let ctx = Context::new(&scene, &space, 64, 100 + seed);
        let (d, allocation) = derivative_image_auto(&ctx, &terms, &direction, &settings);
        assert!(d.pixels.iter().flatten().all(|v| v.is_finite()));
        assert!(allocation.terms.iter().all(|t| t.ran && t.spp >= 1.0), "{:?}", allocation.terms);
        assert!(allocation.terms[0].adaptive, "the interior term honours per-pixel budgets");
        auto.push(&to_blocks(&d.pixels));
        fixed.push(&to_blocks(&derivative_image(&ctx, &terms, &direction).pixels));
    }
    let (sa, sf) = (auto.standard_error(), fixed.standard_error());
    let mut z2 = Vec::new();
    for k in 0..pixels / 9 {
        let se2 = sa[k][0].powi(2) + sf[k][0].powi(2);
        let diff = auto.mean()[k][0] - fixed.mean()[k][0];
        if se2 > 0.0 {
            z2.push(diff * diff / se2);
        }
    }
    let mean_z2 = z2.iter().sum::<f64>() / z2.len() as f64;
    let ((sum_a, se_a), (sum_f, se_f)) = (auto.sum_with_error(), fixed.sum_with_error());
    let sum_z = (sum_a - sum_f) / (se_a * se_a + se_f * se_f).sqrt();
    eprintln!(
        "allocated against fixed budgets: mean z² {mean_z2:.2} over {} blocks; sums {sum_a:.3} ± {se_a:.3} against {sum_f:.3} ± {se_f:.3}",
        z2.len()
    );
    assert!(mean_z2 < 2.0, "mean z² {mean_z2:.2}");
    assert!(sum_z.abs() < 4.0, "image sums differ by {sum_z:.1} σ");
}

#[test]
fn the_predicted_error_is_the_error_between_independent_runs() {
    let (scene, space, index) = translated_ball(32);
    let direction = move |j: u32| if j == index { 1.0 } else { 0.0 };
    let terms = TermRegistry::builtin().default_set(&TermOptions::images());
    let settings = settings();
    let run = |seed| derivative_image_auto(&Context::new(&scene, &space, 1, seed), &terms, &direction, &settings);
    let mut ratios = Vec::new();
    for pair in 0..3u64 {
        let ((a, pa), (b, pb)) = (run(10 + 2 * pair), run(11 + 2 * pair));
        // Two independent images with errors e_a, e_b: ‖a − b‖² ≈ e_a² + e_b² (relative to
        // the signal, which b's norm approximates).
        let measured = relative_rmse(&a.pixels, &b.pixels);
        let predicted = (pa.predicted_error.powi(2) + pb.predicted_error.powi(2)).sqrt();
        ratios.push(measured / predicted);
    }
    ratios.sort_by(f64::total_cmp);
    eprintln!("measured / predicted error between independent runs: {ratios:.2?}");
    assert!(ratios[1] > 0.6 && ratios[1] < 1.6, "median ratio {:.2}", ratios[1]);
}

#[test]
fn a_uniform_pixel_budget_is_the_plain_spp() {
    let (scene, space, index) = translated_ball(16);
    let direction = move |j: u32| if j == index { 1.0 } else { 0.0 };
    let terms = TermRegistry::builtin().parse("interior", &TermOptions::images()).unwrap();
    let map = vec![5u32; 16 * 16];
    let plain = derivative_image(&Context::new(&scene, &space, 5, 3), &terms, &direction);
    let mapped = derivative_image(&Context { pixel_spp: Some(&map), ..Context::new(&scene, &space, 1, 3) }, &terms, &direction);
    assert_eq!(plain.pixels, mapped.pixels);
}

#[test]
fn the_allocated_gradient_agrees_with_the_fixed_budget_one() {
    use isopath_autodiff::GradBuffer;
    use isopath_estimators::driver::SHARDS;
    use isopath_estimators::{gradient, gradient_auto};
    use isopath_render::{render, RenderOptions};
    let (scene, _, _) = translated_ball(24);
    let ball = scene.shapes.iter().position(|s| s.name == "ball").unwrap();
    let mut space = ParamSpace::new();
    for axis in [glam::DVec3::X, glam::DVec3::Y, glam::DVec3::Z] {
        space.add_translation(ball, axis);
    }
    // ½‖I − T‖² against a target 10% darker: ∂L/∂I = 0.1 I.
    let image = render(&scene, &RenderOptions { spp: Some(64), seed: Some(1), ..Default::default() }).image;
    let adjoint: Vec<[f32; 3]> = image.data.iter().map(|p| p.map(|c| 0.1 * c)).collect();
    let terms = TermRegistry::builtin().default_set(&TermOptions::gradients());
    let (mut auto, mut fixed) = (BatchStats::new(3), BatchStats::new(3));
    let mut predicted = Vec::new();
    for seed in 0..10u64 {
        let ctx = Context::new(&scene, &space, 16, 300 + seed);
        let mut g = GradBuffer::<f32>::new(3, SHARDS);
        let allocation = gradient_auto(&ctx, &terms, &adjoint, &mut g, &settings());
        predicted.push(allocation.predicted_error);
        auto.push(&g.reduce().iter().map(|&v| [v, 0.0, 0.0]).collect::<Vec<_>>());
        let mut g = GradBuffer::<f32>::new(3, SHARDS);
        gradient(&ctx, &terms, &adjoint, &mut g);
        fixed.push(&g.reduce().iter().map(|&v| [v, 0.0, 0.0]).collect::<Vec<_>>());
    }
    let (sa, sf) = (auto.standard_error(), fixed.standard_error());
    for k in 0..3 {
        let (a, f) = (auto.mean()[k][0], fixed.mean()[k][0]);
        let z = (a - f) / (sa[k][0].powi(2) + sf[k][0].powi(2)).sqrt();
        eprintln!("∂L/∂t[{k}]: allocated {a:.4e} ± {:.1e}, fixed {f:.4e} ± {:.1e} (z {z:.2})", sa[k][0], sf[k][0]);
        assert!(z.abs() < 4.0, "component {k}: z = {z:.2}");
    }
    // The spread of the allocated gradients is what the allocation predicted (relative to
    // the gradient's norm), within the noise of ten runs.
    let norm = auto.mean().iter().map(|v| v[0] * v[0]).sum::<f64>().sqrt();
    let spread = (sa.iter().map(|s| s[0] * s[0]).sum::<f64>() * 10.0).sqrt() / norm;
    predicted.sort_by(f64::total_cmp);
    eprintln!("relative spread of one allocated gradient {spread:.3}, predicted {:.3}", predicted[5]);
    assert!(spread > 0.4 * predicted[5] && spread < 2.5 * predicted[5], "spread {spread:.3} against predicted {:.3}", predicted[5]);
}
