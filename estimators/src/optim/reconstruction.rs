//! What a driver (the `optimize` tool, a cluster rank, a binding) needs of a running
//! optimization, whatever represents the shape: a grid ([`super::Optimizer`]) or a neural
//! network ([`super::NeuralOptimizer`]).

use std::sync::Arc;

use isopath_render::emitter::EnvMap;
use isopath_render::texture::VolumeTexture;
use isopath_render::Image;
use isopath_sdf::ImplicitSurface;

use super::checkpoint::Checkpoint;
use super::{NeuralOptimizer, Optimizer, StepReport, View, ViewShare};

/// A running multi-view optimization of one implicit shape.
pub trait Reconstruction {
    /// One iteration, its views divided among processes by `share`.
    fn step_shared(&mut self, share: &dyn ViewShare) -> Result<StepReport, String>;
    /// The whole state, to resume from.
    fn checkpoint(&self) -> Checkpoint;
    /// Iterations completed.
    fn iteration(&self) -> usize;
    /// Whether all iterations are done.
    fn done(&self) -> bool;
    /// Loss per completed iteration.
    fn losses(&self) -> &[f64];
    /// The views.
    fn views(&self) -> &[View];
    /// Every view rendered at the current shape with `spp` samples, with its L2 loss.
    fn render_views(&self, spp: u32) -> Vec<(Image, f64)>;
    /// Mean L2 loss over all views.
    fn full_loss(&self, spp: u32) -> f64 {
        let r = self.render_views(spp);
        r.iter().map(|v| v.1).sum::<f64>() / r.len().max(1) as f64
    }
    /// The current shape.
    fn surface(&self) -> Arc<dyn ImplicitSurface>;
    /// The optimized parameters (grid values or weights), e.g. to compare ranks.
    fn params(&self) -> &[f32];
    /// What represents the shape now, for progress lines (`64³ grid`, `neural, 104,193 weights`).
    fn describe(&self) -> String;
    /// The albedo grid optimized with the shape, if any.
    fn albedo(&self) -> Option<Arc<VolumeTexture>> {
        None
    }
    /// The environment map estimated with the shape, if any.
    fn environment(&self) -> Option<EnvMap> {
        None
    }
    /// The named appearance parameters optimized with the shape: (name, values).
    fn named_params(&self) -> Vec<(String, Vec<f32>)> {
        Vec::new()
    }
}

impl Reconstruction for Optimizer {
    fn step_shared(&mut self, share: &dyn ViewShare) -> Result<StepReport, String> {
        Optimizer::step_shared(self, share)
    }
    fn checkpoint(&self) -> Checkpoint {
        Optimizer::checkpoint(self)
    }
    fn iteration(&self) -> usize {
        Optimizer::iteration(self)
    }
    fn done(&self) -> bool {
        Optimizer::done(self)
    }
    fn losses(&self) -> &[f64] {
        Optimizer::losses(self)
    }
    fn views(&self) -> &[View] {
        Optimizer::views(self)
    }
    fn render_views(&self, spp: u32) -> Vec<(Image, f64)> {
        Optimizer::render_views(self, spp)
    }
    fn surface(&self) -> Arc<dyn ImplicitSurface> {
        Arc::new(self.grid().clone())
    }
    fn params(&self) -> &[f32] {
        self.grid().params()
    }
    fn describe(&self) -> String {
        format!("{}³ grid", self.grid().res()[0])
    }
    fn albedo(&self) -> Option<Arc<VolumeTexture>> {
        Optimizer::albedo(self).cloned()
    }

    fn environment(&self) -> Option<EnvMap> {
        Optimizer::environment(self).cloned()
    }

    fn named_params(&self) -> Vec<(String, Vec<f32>)> {
        self.param_groups().iter().map(|g| (g.name().to_string(), g.values().to_vec())).collect()
    }
}

impl Reconstruction for NeuralOptimizer {
    fn step_shared(&mut self, share: &dyn ViewShare) -> Result<StepReport, String> {
        NeuralOptimizer::step_shared(self, share)
    }
    fn checkpoint(&self) -> Checkpoint {
        NeuralOptimizer::checkpoint(self)
    }
    fn iteration(&self) -> usize {
        NeuralOptimizer::iteration(self)
    }
    fn done(&self) -> bool {
        NeuralOptimizer::done(self)
    }
    fn losses(&self) -> &[f64] {
        NeuralOptimizer::losses(self)
    }
    fn views(&self) -> &[View] {
        NeuralOptimizer::views(self)
    }
    fn render_views(&self, spp: u32) -> Vec<(Image, f64)> {
        NeuralOptimizer::render_views(self, spp)
    }
    fn surface(&self) -> Arc<dyn ImplicitSurface> {
        Arc::new(self.network().clone())
    }
    fn params(&self) -> &[f32] {
        self.network().params()
    }
    fn describe(&self) -> String {
        format!("neural, {} weights", self.network().param_count())
    }
}
