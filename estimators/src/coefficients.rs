//! Parameters that are not the coefficients the surfaces' stencils index: the samples
//! of an interpolating cubic grid, whose coefficients are c = P s (docs/math.md (M5a)).
//! Every estimator works with coefficients; the drivers map a derivative image's
//! direction δs onto δc = P δs and pull a gradient ∂L/∂c back to ∂L/∂s = Pᵀ ∂L/∂c
//! (docs/math.md (M5b)), block by block of the parameter space.

use isopath_autodiff::{GradBuffer, GradSink};
use isopath_sdf::Prefilter;

use crate::params::{ParamBlock, ParamKind};
use crate::term::Context;

/// The grid-value blocks of `ctx.space` whose surface has a prefilter, with it.
pub fn prefiltered_blocks(ctx: &Context<'_>) -> Vec<(ParamBlock, Prefilter)> {
    ctx.space
        .blocks()
        .iter()
        .filter(|b| b.kind == ParamKind::GridValues)
        .filter_map(|b| Some((*b, ctx.scene.shapes.get(b.shape)?.implicit()?.param_prefilter()?)))
        .collect()
}

fn range(b: &ParamBlock) -> std::ops::Range<usize> {
    b.first as usize..(b.first + b.len) as usize
}

/// The direction over coefficients, δc = P δs on every prefiltered block and δπ
/// elsewhere, as a dense vector over the whole parameter space.
pub fn coefficient_direction(len: usize, blocks: &[(ParamBlock, Prefilter)], direction: &(dyn Fn(u32) -> f64 + Sync)) -> Vec<f64> {
    let mut d: Vec<f64> = (0..len as u32).map(direction).collect();
    for (b, p) in blocks {
        p.apply(&mut d[range(b)]);
    }
    d
}

/// Run `f` with `direction` mapped onto the coefficients of `ctx`'s prefiltered blocks
/// ([`coefficient_direction`]), or with `direction` itself when there are none: what a
/// driver of derivative images does before its terms see the direction.
pub fn with_coefficient_direction<R>(
    ctx: &Context<'_>,
    direction: &(dyn Fn(u32) -> f64 + Sync),
    f: impl FnOnce(&(dyn Fn(u32) -> f64 + Sync)) -> R,
) -> R {
    let blocks = prefiltered_blocks(ctx);
    if blocks.is_empty() {
        return f(direction);
    }
    let d = coefficient_direction(ctx.space.len(), &blocks, direction);
    f(&|j| d[j as usize])
}

/// Add Pᵀ applied to the coefficient gradient held by `coef` into `grad` (the
/// gradient with respect to the parameters; other blocks are added unchanged).
pub fn add_pulled_back(coef: &GradBuffer<f32>, blocks: &[(ParamBlock, Prefilter)], grad: &mut GradBuffer<f32>) {
    let mut g = coef.reduce();
    for (b, p) in blocks {
        p.adjoint(&mut g[range(b)]);
    }
    let mut shard = grad.shard(0);
    for (i, v) in g.iter().enumerate() {
        if *v != 0.0 {
            shard.add(i as u32, *v);
        }
    }
}
