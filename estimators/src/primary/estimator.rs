//! The primary boundary term: camera silhouettes (paper §5.1;
//! docs/math.md#primary-boundary-term, (M19) and (M21)).
//!
//! For a silhouette point p_B with ω = (p_B − c)/r, the image derivative is
//!
//! ```text
//!   dI_j/dπ = ∫_S W_j(ω) (L_obj − L_bg) V_B |t_S × ω| / r² ds,
//! ```
//!
//! W_j(ω) = f_j(ξ(ω)) · W·H · W_e(ω) the pixel filter in solid-angle measure, V_B the
//! outward normal velocity (the same −∂φ/|∇φ| as the interior term's motion), L_obj the
//! radiance along a ray that just hits the surface at p_B and L_bg along one that just
//! passes it, each estimated by the scene's integrator along that fixed camera ray
//! ([`RayRadiance`]: a path trace, or for `bdpt` light subpaths connected to the ray's
//! camera-side vertices with MIS over the strategies consistent with it). Points are drawn by [`Silhouette::sample`] (arc length per sample included);
//! points hidden from the camera, behind it or off the film contribute nothing.

use std::fmt;
use std::sync::{Arc, Mutex};

use isopath_autodiff::{Tape, Var};
use isopath_render::sampler::SampleStream;
use isopath_sdf::{ImplicitSurface, Stencil};
use smallvec::SmallVec;

use super::silhouette::{leaf_depth, Silhouette};
use crate::output::SampleOutput;
use crate::radiance::RayRadiance;
use crate::term::{Budget, Context, DerivativeTerm, PreparedTerm};

/// Silhouette samples per block of work (small enough that a 64×64 gradient's 1024
/// samples spread over every shard and core).
const BLOCK: usize = 128;

/// Fewest silhouette samples drawn per evaluation.
const MIN_SAMPLES: usize = 1024;

/// Random-stream tag of this term (keeps its streams apart from the pixel streams).
const STREAM_TAG: u64 = 0x5052_494d_0000_0000; // "PRIM"

/// The primary boundary term.
#[derive(Clone, Debug)]
pub struct PrimaryTerm {
    /// Silhouette samples per pixel of the image (the total budget is this times the
    /// pixel count).
    pub budget: Budget,
    /// The silhouettes of the last preparation, reused while neither the surface nor the
    /// camera changes (budget allocation prepares the term once per batch).
    cache: SilhouetteCache,
}

impl PrimaryTerm {
    /// The term with this budget.
    pub fn with_budget(budget: Budget) -> PrimaryTerm {
        PrimaryTerm { budget, cache: SilhouetteCache::default() }
    }
}

impl Default for PrimaryTerm {
    /// Half as many silhouette samples per pixel as the interior's spp.
    fn default() -> Self {
        PrimaryTerm::with_budget(Budget::PerSpp(0.5))
    }
}

/// Silhouettes found by [`Silhouette::find`], keyed by the surface (by identity: the entry
/// holds the surface, so it stays alive and unchanged while the entry does), the camera
/// position and the leaf depth. Only the last preparation's entries are kept.
#[derive(Clone, Default)]
struct SilhouetteCache(Arc<Mutex<Vec<CacheEntry>>>);

struct CacheEntry {
    surface: Arc<dyn ImplicitSurface>,
    camera: glam::DVec3,
    depth: u32,
    silhouette: Arc<Silhouette>,
}

impl fmt::Debug for SilhouetteCache {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.0.lock().map_or(0, |v| v.len());
        write!(f, "SilhouetteCache({n} entries)")
    }
}

/// The silhouette of `surface` seen from `camera`, from the entries of the last
/// preparation or found now.
fn cached_silhouette(previous: &[CacheEntry], surface: &Arc<dyn ImplicitSurface>, camera: glam::DVec3, depth: u32) -> Arc<Silhouette> {
    previous
        .iter()
        .find(|e| Arc::ptr_eq(&e.surface, surface) && e.camera == camera && e.depth == depth)
        .map(|e| e.silhouette.clone())
        .unwrap_or_else(|| Arc::new(Silhouette::find(surface.as_ref(), camera, depth)))
}

struct ShapeSilhouette {
    shape: usize,
    silhouette: Arc<Silhouette>,
    /// Probability of choosing this shape for a sample.
    pick: f64,
}

/// The term prepared for one camera: the silhouettes of every moving implicit shape.
pub struct PreparedPrimary<'a> {
    ctx: &'a Context<'a>,
    shapes: Vec<ShapeSilhouette>,
    /// Cumulative pick probabilities.
    cdf: Vec<f64>,
    samples: usize,
    /// ΔL's estimator: the scene's integrator along the fixed camera rays.
    radiance: RayRadiance,
}

/// The feature size of a surface for the octree depth: the voxel of a grid, 1/32 of the
/// box for analytic shapes.
pub(crate) fn feature_size(surface: &dyn ImplicitSurface) -> (f64, f64) {
    let b = surface.bounding_box();
    let extent = b.size().max_element();
    let n = surface.param_count();
    let cell = if n > 0 { b.size().min_element() / (n as f64).cbrt() } else { extent / 32.0 };
    (extent, cell)
}

impl DerivativeTerm for PrimaryTerm {
    fn name(&self) -> &str {
        "primary"
    }

    fn prepare<'a>(&self, ctx: &'a Context<'a>) -> Option<Box<dyn PreparedTerm + 'a>> {
        let camera = ctx.scene.camera.position();
        let mut shapes = Vec::new();
        let mut cache = self.cache.0.lock().unwrap_or_else(|e| e.into_inner());
        let mut entries = Vec::new();
        for (i, s) in ctx.scene.shapes.iter().enumerate() {
            let Some(surface) = s.implicit() else { continue };
            if !ctx.space.moves(i) {
                continue;
            }
            let (extent, cell) = feature_size(surface.as_ref());
            let depth = leaf_depth(extent, cell);
            let silhouette = cached_silhouette(&cache, surface, camera, depth);
            entries.push(CacheEntry { surface: surface.clone(), camera, depth, silhouette: silhouette.clone() });
            if !silhouette.is_empty() {
                shapes.push(ShapeSilhouette { shape: i, silhouette, pick: 0.0 });
            }
        }
        *cache = entries;
        drop(cache);
        if shapes.is_empty() {
            return None;
        }
        // Pick shapes in proportion to their number of leaf boxes (a proxy for length).
        let total: f64 = shapes.iter().map(|s| s.silhouette.boxes().len() as f64).sum();
        let mut acc = 0.0;
        let mut cdf = Vec::new();
        for s in &mut shapes {
            s.pick = s.silhouette.boxes().len() as f64 / total;
            acc += s.pick;
            cdf.push(acc);
        }
        let pixels = ctx.scene.film.pixel_count() as f64;
        let spp = self.budget.samples_per_pixel(ctx.spp);
        let samples = ((pixels * spp).ceil() as usize).max(MIN_SAMPLES);
        let radiance = RayRadiance::for_settings(&ctx.scene.integrator);
        Some(Box::new(PreparedPrimary { ctx, shapes, cdf, samples, radiance }))
    }
}

impl PreparedPrimary<'_> {
    /// Whether the camera sees p_B: nothing in front of it (its own surface is given a
    /// margin of 1e-3·r, since the grazing ray touches it at p_B itself).
    fn visible(&self, own: usize, dir: glam::DVec3, r: f64) -> bool {
        let scene = self.ctx.scene;
        let c = scene.camera.position();
        let inv = dir.recip();
        let near = scene.camera.near_clip;
        scene.shapes.iter().enumerate().all(|(i, s)| {
            let tmax = if i == own { r * (1.0 - 1e-3) } else { r * (1.0 - 1e-7) };
            s.intersect(c, dir, inv, near, tmax).is_none()
        })
    }

    /// Radiance along the camera ray toward `target`, started 1% of the distance before it,
    /// by the scene's integrator (for `bdpt`: light subpaths connected to this fixed
    /// camera ray, [`RayRadiance`]).
    fn radiance_toward(&self, target: glam::DVec3, stream: &mut SampleStream) -> [f64; 3] {
        let scene = self.ctx.scene;
        let c = scene.camera.position();
        let d = target - c;
        let r = d.length();
        self.radiance.along(scene, c, d / r, 0.99 * r, scene.camera.far_clip, stream)
    }
}

impl PreparedTerm for PreparedPrimary<'_> {
    fn blocks(&self) -> usize {
        self.samples.div_ceil(BLOCK)
    }

    fn run_block(&self, block: usize, tape: &mut Tape, out: &mut SampleOutput<'_, '_>) {
        let scene = self.ctx.scene;
        let camera = &scene.camera;
        let c = camera.position();
        let film = &scene.film;
        let norm = (film.width * film.height) as f64 / self.samples as f64;
        let (mut scratch, mut partials) = (Stencil::new(), Stencil::new());
        let mut pixels: SmallVec<[(usize, f64); 32]> = SmallVec::new();
        let first = block * BLOCK;
        for k in first..(first + BLOCK).min(self.samples) {
            let mut stream = SampleStream::new(self.ctx.seed, STREAM_TAG, k as u64, 1);
            let u = stream.next_1d();
            let which = self.cdf.partition_point(|&p| p <= u).min(self.shapes.len() - 1);
            let shape = &self.shapes[which];
            let surface = scene.shapes[shape.shape].implicit().expect("prepared shapes are implicit");
            let Some(s) = shape.silhouette.sample(surface.as_ref(), stream.next_2d().to_array()) else { continue };
            let to = s.point - c;
            let r = to.length();
            let omega = to / r;
            let Some(proj) = camera.project(omega) else { continue };
            if r * proj.cos_theta < camera.near_clip || !self.visible(shape.shape, omega, r) {
                continue;
            }
            pixels.clear();
            let geometric = s.tangent.cross(omega).length() / (r * r) * s.weight / shape.pick;
            let scale = geometric * proj.importance * norm;
            film.footprint(proj.film, |j, w| pixels.push((j, w * scale)));
            if pixels.is_empty() {
                continue;
            }
            let gnorm = s.grad.length();
            if gnorm < crate::attach::MIN_GRADIENT_NORM {
                continue;
            }
            let n = s.grad / gnorm;
            let eps = 1e-4 * surface.bounding_box().radius();
            let l_obj = self.radiance_toward(s.point - n * eps, &mut stream);
            let l_bg = self.radiance_toward(s.point + n * eps, &mut stream);
            let delta = [l_obj[0] - l_bg[0], l_obj[1] - l_bg[1], l_obj[2] - l_bg[2]];
            if delta == [0.0; 3] {
                continue;
            }
            let (_, grad, hess) = surface.value_grad_hess(s.point);
            self.ctx.space.partials_at(shape.shape, surface.as_ref(), s.point, grad, hess, &mut scratch, &mut partials);
            tape.clear();
            let pairs = partials.as_slice().iter().map(|e| (e.index as u32, [-e.weight / gnorm]));
            let v = tape.input(0.0);
            tape.add_param_partials([v], pairs);
            let rgb: [Var<'_>; 3] = std::array::from_fn(|ch| v * delta[ch]);
            out.add(tape, &pixels, rgb);
        }
    }

    fn summary(&self) -> String {
        let boxes: usize = self.shapes.iter().map(|s| s.silhouette.boxes().len()).sum();
        let by = match self.radiance {
            RayRadiance::Path(_) => "path tracing",
            RayRadiance::Bdpt(_) => "bdpt",
        };
        let caveat = crate::spec::delta_lobe_blind_spot(self.ctx.scene).map_or(String::new(), |w| format!("; warning: {w}"));
        format!("{} silhouette leaf boxes on {} shape(s), {} samples, ΔL by {by}{caveat}", boxes, self.shapes.len(), self.samples)
    }
}
