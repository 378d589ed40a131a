//! The finite-difference harness: a derivative image against the central difference of
//! two renders at π ± h, over independent batches (docs/math.md, Validation).
//!
//! Each batch uses one seed for the derivative and both renders (common random numbers).
//! Per pixel (or per block of pixels), the batch mean of (derivative − FD) is divided by
//! its standard error, with a floor of `floor_rel` · RMS(FD) for FD truncation and f32
//! rounding (and, for blocks, one edge crossing's jump); a comparison passes when the mean
//! z² over pixels is below `max_z2` and the image sums agree within 4σ (+ `floor_rel`
//! relative). With `ISOPATH_FD_VERBOSE=1` the harness also prints the largest z² and
//! every block whose z² exceeds 20, with its derivative and FD values.
//!
//! The terms compared are any [`TermList`], so a term written outside this crate is
//! validated the same way as the built-in ones.

use std::sync::Arc;

use isopath_render::{render, RenderOptions, Scene};
use isopath_sdf::{GridSdf, ImplicitSurface};

use super::{relative_rmse, BatchStats};
use crate::perturb::Perturbed;
use crate::spec::{replace_surface, ParamSpec};
use crate::{derivative_image, Context, ParamKind, ParamSpace, TermList, TermOptions, TermRegistry};

/// A parameter space with one scalar parameter of shape 0.
pub fn scalar_space(kind: ParamKind) -> ParamSpace {
    let mut space = ParamSpace::new();
    match kind {
        ParamKind::Translate(e) => space.add_translation(0, e),
        ParamKind::Rotate { axis, centre } => space.add_rotation(0, axis, centre),
        ParamKind::Offset => space.add_offset(0),
        ParamKind::GridValues => panic!("scalar_space: grid values are not a scalar parameter"),
    };
    space
}

/// How an FD comparison is run.
#[derive(Clone, Debug)]
pub struct FdSettings {
    /// FD step.
    pub h: f64,
    /// Samples per pixel per batch (derivative and renders).
    pub spp: u32,
    /// Independent batches.
    pub batches: u64,
    /// The terms whose sum is compared with the FD.
    pub terms: TermList,
    /// Pass threshold of the mean per-pixel z².
    pub max_z2: f64,
    /// Relative floor of the per-pixel error (FD truncation and f32 rounding).
    pub floor_rel: f64,
    /// The z-test runs on sums over blocks of `block`² pixels: near a moving edge an FD
    /// pixel sees a sample cross the edge only rarely, and with few crossings per pixel
    /// its batch variance is underestimated (often zero); blocks pool enough crossings.
    /// With blocks > 1 the error floor also includes one crossing's jump per batch count.
    pub block: usize,
}

impl Default for FdSettings {
    fn default() -> Self {
        FdSettings {
            h: 1e-3,
            spp: 16,
            batches: 12,
            terms: TermRegistry::builtin().default_set(&TermOptions::images()),
            max_z2: 3.0,
            floor_rel: 1e-3,
            block: 1,
        }
    }
}

/// What an FD comparison measured.
#[derive(Clone, Debug)]
pub struct FdReport {
    /// Mean of z² over the pixels and channels where the derivative or the FD is non-zero.
    pub mean_z2: f64,
    /// Median over pixels and channels of z² (robust to the heavy tails of FD noise at
    /// moving edges; about 0.5 when the difference is pure noise).
    pub median_z2: f64,
    /// Image sum of the derivative (batch mean).
    pub sum: f64,
    /// Image sum of the FD (batch mean).
    pub fd_sum: f64,
    /// Difference of the sums and its standard error.
    pub sum_diff: (f64, f64),
    /// Relative RMSE of the mean derivative against the mean FD.
    pub relative_rmse: f64,
}

/// A scene around a given implicit surface (shape 0): the harness builds it three times,
/// at π and at π ± h.
pub type SceneOf = dyn Fn(Arc<dyn ImplicitSurface>) -> Scene;

/// Compare the derivative of the scene built by `build` along parameter `kind` of shape 0
/// with finite differences, print the figures and return them without judging them (see
/// [`FdReport::passes`]; [`check_fd`] asserts).
pub fn measure_fd(label: &str, build: &SceneOf, surface: Arc<dyn ImplicitSurface>, kind: ParamKind, settings: &FdSettings) -> FdReport {
    let space = scalar_space(kind);
    let base = build(surface.clone());
    let plus = build(Arc::new(Perturbed::along(surface.clone(), kind, settings.h)));
    let minus = build(Arc::new(Perturbed::along(surface, kind, -settings.h)));
    let report = compare(&base, &space, &|_| 1.0, &plus, &minus, settings);
    println!(
        "{label}: z² mean {:.2} median {:.2}, image sum {:.4} vs FD {:.4} (difference {:.4} ± {:.4}), relative RMSE {:.4}",
        report.mean_z2, report.median_z2, report.sum, report.fd_sum, report.sum_diff.0, report.sum_diff.1, report.relative_rmse
    );
    report
}

/// [`measure_fd`], asserting that the scene has a derivative and that the comparison
/// passes ([`FdReport::passes`]).
pub fn check_fd(label: &str, build: &SceneOf, surface: Arc<dyn ImplicitSurface>, kind: ParamKind, settings: &FdSettings) -> FdReport {
    let report = measure_fd(label, build, surface, kind, settings);
    assert!(report.fd_sum.abs() > 1e-3, "{label}: the test scene must have a derivative");
    assert!(report.mean_z2 < settings.max_z2, "{label}: per-pixel mean z² = {}", report.mean_z2);
    assert!(report.sums_agree(settings), "{label}: image sums differ by {} ± {}", report.sum_diff.0, report.sum_diff.1);
    report
}

impl FdReport {
    /// Whether the image sums agree: within 4σ plus `floor_rel` of the FD sum.
    pub fn sums_agree(&self, s: &FdSettings) -> bool {
        self.sum_diff.0.abs() < 4.0 * self.sum_diff.1 + s.floor_rel * self.fd_sum.abs()
    }

    /// The pass criterion of the harness: mean z² below `max_z2` and the sums agree.
    pub fn passes(&self, s: &FdSettings) -> bool {
        self.mean_z2 < s.max_z2 && self.sums_agree(s)
    }
}

/// The statistics of derivative (along `direction` in `space`, with the terms `s.terms`)
/// minus FD of `plus`/`minus`.
pub fn compare(
    base: &Scene,
    space: &ParamSpace,
    direction: &(dyn Fn(u32) -> f64 + Sync),
    plus: &Scene,
    minus: &Scene,
    s: &FdSettings,
) -> FdReport {
    let (w, h) = (base.film.width, base.film.height);
    let n = w * h;
    let (bw, bh) = (w.div_ceil(s.block), h.div_ceil(s.block));
    let blocks = |img: &[[f64; 3]]| -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; bw * bh];
        for (i, p) in img.iter().enumerate() {
            let b = &mut out[(i / w / s.block) * bw + (i % w) / s.block];
            for c in 0..3 {
                b[c] += p[c];
            }
        }
        out
    };
    let (mut diff, mut deriv, mut fds) = (BatchStats::new(bw * bh), BatchStats::new(n), BatchStats::new(n));
    let opts = |seed| (seed, RenderOptions { seed: Some(seed), spp: Some(s.spp), ..RenderOptions::default() });
    for seed in 0..s.batches {
        let ctx = Context::new(base, space, s.spp, seed);
        let d = derivative_image(&ctx, &s.terms, direction);
        assert!(d.reports.iter().all(|r| r.rejected == 0), "non-finite derivative samples: {:?}", d.reports);
        let (_, o) = opts(seed);
        let p = render(plus, &o).image.to_f64();
        let m = render(minus, &o).image.to_f64();
        let fd: Vec<[f64; 3]> = p.iter().zip(&m).map(|(p, m)| std::array::from_fn(|c| (p[c] - m[c]) / (2.0 * s.h))).collect();
        let dd: Vec<[f64; 3]> = d.pixels.iter().zip(&fd).map(|(a, b)| std::array::from_fn(|c| a[c] - b[c])).collect();
        diff.push(&blocks(&dd));
        deriv.push(&d.pixels);
        fds.push(&fd);
    }
    // One edge crossing in an FD pixel changes it by at most (brightest value) / (spp·2h);
    // a block whose batches saw no crossing reports zero variance, so the mean of a block
    // is known only to about one such jump over the batch count.
    let brightest = render(base, &opts(0).1).image.data.iter().flat_map(|p| p.iter().copied()).fold(0.0f32, f32::max) as f64;
    let spike = brightest / (s.spp as f64 * 2.0 * s.h) / s.batches as f64;
    let fd_blocks = blocks(fds.mean());
    let rms_fd = (fd_blocks.iter().map(|p| p.iter().map(|v| v * v).sum::<f64>()).sum::<f64>() / (3 * bw * bh) as f64).sqrt();
    let floor = (s.floor_rel * rms_fd).hypot(if s.block > 1 { spike } else { 0.0 });
    let se = diff.standard_error();
    let mut z2: Vec<f64> = diff
        .mean()
        .iter()
        .zip(&se)
        .flat_map(|(m, e)| (0..3).filter(|&c| m[c] != 0.0 || e[c] != 0.0).map(move |c| m[c] * m[c] / (e[c] * e[c] + floor * floor)))
        .collect();
    if z2.is_empty() {
        z2.push(0.0);
    }
    if std::env::var_os("ISOPATH_FD_VERBOSE").is_some() {
        let mut top = z2.clone();
        top.sort_by(|a, b| b.partial_cmp(a).unwrap());
        println!("  {} active entries, largest z²: {:?}", z2.len(), &top[..top.len().min(8)]);
        let (db, fb) = (blocks(deriv.mean()), blocks(fds.mean()));
        for (i, (m, e)) in diff.mean().iter().zip(&se).enumerate() {
            for c in 0..3 {
                let z = m[c] * m[c] / (e[c] * e[c] + floor * floor);
                if z > 20.0 {
                    println!(
                        "  block ({}, {}) channel {c}: derivative {:.4} FD {:.4} diff {:.4} ± {:.4}",
                        i % bw,
                        i / bw,
                        db[i][c],
                        fb[i][c],
                        m[c],
                        e[c]
                    );
                }
            }
        }
    }
    let mean_z2 = z2.iter().sum::<f64>() / z2.len() as f64;
    let mid = z2.len() / 2;
    let median_z2 = *z2.select_nth_unstable_by(mid, |a, b| a.partial_cmp(b).unwrap()).1;
    FdReport {
        mean_z2,
        median_z2,
        sum: deriv.sum_with_error().0,
        fd_sum: fds.sum_with_error().0,
        sum_diff: diff.sum_with_error(),
        relative_rmse: relative_rmse(deriv.mean(), fds.mean()),
    }
}

/// Compare the derivative along one grid value `j` of shape 0 (a grid `g`; for an
/// interpolating grid, sample `j`) with finite differences of the grid perturbed by
/// ±`settings.h` at that value, and assert that the
/// voxel changes the image measurably (FD image sum beyond 5σ) and that the comparison
/// passes as in [`check_fd`].
pub fn check_voxel_fd(label: &str, scene: &Scene, g: Arc<GridSdf>, j: usize, settings: &FdSettings) -> FdReport {
    let mut space = ParamSpace::new();
    space.add_grid_values(0, g.as_ref());
    let dir = move |k: u32| if k as usize == j { 1.0 } else { 0.0 };
    // An interpolating grid's parameter is a sample: the perturbed grids are prefiltered
    // again (every coefficient moves), not perturbed in one coefficient.
    let moved = |d: f64| -> Arc<dyn ImplicitSurface> {
        if g.is_interpolating() {
            let mut p = (*g).clone();
            p.modify(|v| v[j] += d as f32);
            Arc::new(p)
        } else {
            Arc::new(Perturbed::param(g.clone(), j, d))
        }
    };
    let plus = replace_surface(scene, 0, moved(settings.h));
    let minus = replace_surface(scene, 0, moved(-settings.h));
    let r = compare(scene, &space, &dir, &plus, &minus, settings);
    println!(
        "{label} (voxel {j}): z² mean {:.2} median {:.2}, sums {:.4} vs FD {:.4} (± {:.4})",
        r.mean_z2, r.median_z2, r.sum, r.fd_sum, r.sum_diff.1
    );
    assert!(r.fd_sum.abs() > 5.0 * r.sum_diff.1, "{label}: the voxel must change the image measurably");
    assert!(r.mean_z2 < settings.max_z2, "{label}: per-pixel mean z² = {}", r.mean_z2);
    assert!(
        r.sum_diff.0.abs() < 4.0 * r.sum_diff.1 + 1e-3 * r.fd_sum.abs(),
        "{label}: image sums differ by {} ± {}",
        r.sum_diff.0,
        r.sum_diff.1
    );
    r
}

/// Compare the derivative along any named parameter `spec` of `scene` (its direction
/// selects every channel it names) with finite differences of the scenes
/// [`ParamSpec::perturbed_scene`] builds at ±`settings.h`, print the figures, and assert
/// as [`check_fd`] does. The one check for parameters that are not a shape's motion
/// (appearance parameters: BSDF values, emission).
pub fn check_spec_fd(label: &str, scene: &Scene, spec: &ParamSpec, settings: &FdSettings) -> FdReport {
    spec.check_differentiable(scene).unwrap_or_else(|e| panic!("{label}: {e}"));
    let (space, selected) = spec.space(scene);
    let dir = move |k: u32| if selected.contains(&k) { 1.0 } else { 0.0 };
    let plus = spec.perturbed_scene(scene, settings.h);
    let minus = spec.perturbed_scene(scene, -settings.h);
    let r = compare(scene, &space, &dir, &plus, &minus, settings);
    println!(
        "{label}: z² mean {:.2} median {:.2}, image sum {:.4} vs FD {:.4} (difference {:.4} ± {:.4}), relative RMSE {:.4}",
        r.mean_z2, r.median_z2, r.sum, r.fd_sum, r.sum_diff.0, r.sum_diff.1, r.relative_rmse
    );
    assert!(r.fd_sum.abs() > 5.0 * r.sum_diff.1.max(1e-6), "{label}: the parameter must change the image measurably");
    assert!(r.mean_z2 < settings.max_z2, "{label}: per-pixel mean z² = {}", r.mean_z2);
    assert!(r.sums_agree(settings), "{label}: image sums differ by {} ± {}", r.sum_diff.0, r.sum_diff.1);
    r
}
