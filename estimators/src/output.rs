//! Where every estimator's samples go: one interface, two contractions
//! (docs/math.md#derivative-images-and-gradients, (M15) and (M16)).
//!
//! An estimator produces, per sample, RGB outputs recorded on a tape and the pixels they
//! land in (with filter weights). [`SampleOutput::add`] either contracts the outputs'
//! parameter derivatives with a direction δπ and splats Σ_j ∂f/∂π_j δπ_j into the pixels
//! (a **derivative image**, for validation), or seeds the backward pass with the pixels'
//! loss adjoints ∂Loss/∂I and scatters into a gradient shard (a **gradient**, for
//! optimization). Estimators never know which.

use isopath_autodiff::{GradShard, NonFiniteGradient, Tape, Var};

/// One worker's destination for samples: a derivative-image accumulator or a gradient
/// shard, with a counter of rejected samples and a weight applied to every sample.
pub struct SampleOutput<'a, 'g> {
    sink: Sink<'a, 'g>,
    weight: f64,
}

enum Sink<'a, 'g> {
    /// Accumulates a derivative image (RGB, f64, row-major) along the direction δπ.
    Image { direction: &'a (dyn Fn(u32) -> f64 + Sync), image: &'a mut [[f64; 3]], rejected: &'a mut u64 },
    /// Scatters ∂Loss/∂π into a gradient shard, given ∂Loss/∂I per pixel.
    Gradient { adjoint: &'a [[f32; 3]], shard: &'a mut GradShard<'g, f32>, rejected: &'a mut u64 },
}

impl<'a, 'g> SampleOutput<'a, 'g> {
    /// An output that accumulates Σ_j ∂f/∂π_j δπ_j (δπ = `direction`) into `image`,
    /// counting samples whose derivative is not finite (dropped whole) in `rejected`.
    pub fn image(direction: &'a (dyn Fn(u32) -> f64 + Sync), image: &'a mut [[f64; 3]], rejected: &'a mut u64) -> Self {
        SampleOutput { sink: Sink::Image { direction, image, rejected }, weight: 1.0 }
    }

    /// An output that seeds the backward pass with the pixels' adjoints `adjoint`
    /// (∂Loss/∂I) and scatters ∂Loss/∂π into `shard`, counting samples whose derivative
    /// is not finite (dropped whole) in `rejected`.
    pub fn gradient(adjoint: &'a [[f32; 3]], shard: &'a mut GradShard<'g, f32>, rejected: &'a mut u64) -> Self {
        SampleOutput { sink: Sink::Gradient { adjoint, shard, rejected }, weight: 1.0 }
    }

    /// Run `f` with every sample it adds multiplied by `factor` (on top of the current
    /// weight); the weight is restored afterwards.
    pub fn scaled<R>(&mut self, factor: f64, f: impl FnOnce(&mut Self) -> R) -> R {
        let saved = self.weight;
        self.weight *= factor;
        let r = f(self);
        self.weight = saved;
        r
    }

    /// Contribute the sample `rgb` (already divided by its sampling density and by the
    /// number of samples) to the pixels `pixels` = (index, filter weight).
    pub fn add(&mut self, tape: &Tape, pixels: &[(usize, f64)], rgb: [Var<'_>; 3]) {
        if pixels.is_empty() || rgb.iter().all(|c| !c.is_recorded()) {
            return;
        }
        let weight = self.weight;
        let result = match &mut self.sink {
            Sink::Image { direction, image, .. } => tape.tangent_k(rgb, |j| (**direction)(j)).map(|d| {
                for &(p, w) in pixels {
                    for c in 0..3 {
                        image[p][c] += weight * w * d[c];
                    }
                }
            }),
            Sink::Gradient { adjoint, shard, .. } => {
                let mut seed = [0.0f64; 3];
                for &(p, w) in pixels {
                    for c in 0..3 {
                        seed[c] += weight * w * adjoint[p][c] as f64;
                    }
                }
                tape.backward(&[(rgb[0], seed[0]), (rgb[1], seed[1]), (rgb[2], seed[2])], *shard)
            }
        };
        if let Err(NonFiniteGradient { .. }) = result {
            match &mut self.sink {
                Sink::Image { rejected, .. } | Sink::Gradient { rejected, .. } => **rejected += 1,
            }
        }
    }
}
