//! Helpers of the stress suite (tests/tests/stress*.rs): the "nothing non-finite ever
//! comes out" invariant checked on a render, a derivative image and a gradient at once,
//! and the process's peak memory.

use isopath_autodiff::GradBuffer;
use isopath_estimators::driver::SHARDS;
use isopath_estimators::{derivative_image, gradient, Context, DerivativeImage, ParamSpace};
use isopath_render::scene::Scene;
use isopath_render::{render, RenderOptions};

/// What [`render_derivative_gradient`] computed, all checked finite.
pub struct Outputs {
    /// The image.
    pub image: Vec<[f64; 3]>,
    /// The derivative image along the chosen direction (all terms).
    pub derivative: DerivativeImage,
    /// The gradient of ½‖image − target‖² over the whole space (all terms).
    pub gradient: Vec<f64>,
}

/// Render `scene`, its derivative image along `direction` in `space` and the gradient
/// of the L2 loss against a flat `target` (all terms, `spp` samples, `seed`), and
/// assert the invariant of the stress suite: no NaN or infinity in the image, the
/// derivative image (every term) or the gradient, and no sample that any term had to
/// reject as non-finite (the driver's guard would otherwise hide one).
pub fn render_derivative_gradient(
    label: &str,
    scene: &Scene,
    space: &ParamSpace,
    direction: &(dyn Fn(u32) -> f64 + Sync),
    spp: u32,
    seed: u64,
    target: f32,
) -> Outputs {
    let img = render(scene, &RenderOptions { spp: Some(spp), seed: Some(seed), ..RenderOptions::default() }).image;
    let image = img.to_f64();
    assert!(image.iter().flatten().all(|v| v.is_finite()), "{label}: non-finite pixel in the image");
    let ctx = Context::new(scene, space, spp, seed);
    let derivative = derivative_image(&ctx, &crate::terms("all"), direction);
    assert!(derivative.pixels.iter().flatten().all(|v| v.is_finite()), "{label}: non-finite derivative pixel");
    for (name, p) in &derivative.per_term {
        assert!(p.iter().flatten().all(|v| v.is_finite()), "{label}: non-finite pixel in the {name} derivative");
    }
    assert!(
        derivative.reports.iter().all(|r| r.rejected == 0),
        "{label}: derivative samples rejected as non-finite: {:?}",
        derivative.reports
    );
    let adjoint: Vec<[f32; 3]> = img.data.iter().map(|p| p.map(|c| c - target)).collect();
    let mut grad: GradBuffer<f32> = GradBuffer::new(space.len(), SHARDS);
    let reports = gradient(&ctx, &crate::terms("all"), &adjoint, &mut grad);
    assert!(reports.iter().all(|r| r.rejected == 0), "{label}: gradient samples rejected as non-finite: {reports:?}");
    let gradient = grad.reduce();
    assert!(gradient.iter().all(|v| v.is_finite()), "{label}: non-finite gradient entry");
    Outputs { image, derivative, gradient }
}

/// Peak resident memory of this process (VmHWM of /proc/self/status) in bytes, where
/// the system reports it.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
