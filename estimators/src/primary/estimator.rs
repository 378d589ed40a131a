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

use glam::DVec3;

use super::edges::EdgeSet;
use super::silhouette::{leaf_depth, Silhouette};
use crate::output::SampleOutput;
use crate::radiance::RayRadiance;
use crate::term::{Budget, Context, DerivativeTerm, PreparedTerm};

/// Silhouette samples per block of work (small enough that a 64×64 gradient's 1024
/// samples spread over every shard and core).
const BLOCK: usize = 128;

/// Fewest silhouette samples drawn per evaluation.
const MIN_SAMPLES: usize = 1024;

/// The radiance rays either side of a mesh or primitive edge pass it at this fraction of
/// its distance, and at least [`EDGE_OFFSET_RAYS`] ray offsets away: a point nearer to a
/// concave crease than the offset its shading rays start from would see its next-event
/// rays start behind the other face, and the jump would be measured in that artefact.
const EDGE_OFFSET: f64 = 1e-4;

/// The least offset of the radiance rays from an edge, in [`Scene::ray_epsilon`]s.
///
/// [`Scene::ray_epsilon`]: isopath_render::Scene::ray_epsilon
const EDGE_OFFSET_RAYS: f64 = 10.0;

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
}

/// The term prepared for one camera: the silhouettes of every moving implicit shape (of
/// every implicit shape when the camera moves), and when the camera moves the edges of
/// every mesh and primitive.
pub struct PreparedPrimary<'a> {
    ctx: &'a Context<'a>,
    shapes: Vec<ShapeSilhouette>,
    /// The edges of meshes and primitives (empty unless the camera moves).
    edges: EdgeSet,
    /// Cumulative pick probabilities of the sources: the shapes, then the edges.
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
        let camera_moves = ctx.space.moves_camera();
        let mut shapes = Vec::new();
        let mut cache = self.cache.0.lock().unwrap_or_else(|e| e.into_inner());
        let mut entries = Vec::new();
        for (i, s) in ctx.scene.shapes.iter().enumerate() {
            let Some(surface) = s.implicit() else { continue };
            if !camera_moves && !ctx.space.moves(i) {
                continue;
            }
            let (extent, cell) = feature_size(surface.as_ref());
            let depth = leaf_depth(extent, cell);
            let silhouette = cached_silhouette(&cache, surface, camera, depth);
            entries.push(CacheEntry { surface: surface.clone(), camera, depth, silhouette: silhouette.clone() });
            if !silhouette.is_empty() {
                shapes.push(ShapeSilhouette { shape: i, silhouette });
            }
        }
        *cache = entries;
        drop(cache);
        let edges = if camera_moves { EdgeSet::find(ctx.scene, camera) } else { EdgeSet::default() };
        // Pick sources in proportion to the angle they subtend at the camera.
        let masses: Vec<f64> = shapes.iter().map(|s| s.silhouette.angular_mass()).chain([edges.angular_mass()]).collect();
        let total: f64 = masses.iter().sum();
        if !(total > 0.0) {
            return None;
        }
        let mut acc = 0.0;
        let cdf = masses
            .iter()
            .map(|m| {
                acc += m / total;
                acc
            })
            .collect();
        let pixels = ctx.scene.film.pixel_count() as f64;
        let spp = self.budget.samples_per_pixel(ctx.spp);
        let samples = ((pixels * spp).ceil() as usize).max(MIN_SAMPLES);
        let radiance = RayRadiance::for_settings(&ctx.scene.integrator);
        Some(Box::new(PreparedPrimary { ctx, shapes, edges, cdf, samples, radiance }))
    }
}

/// A point of a discontinuity curve seen from the camera, whichever source drew it.
struct BoundaryPoint {
    shape: usize,
    point: DVec3,
    tangent: DVec3,
    /// Unit normal of the curve across the line of sight: ΔL = L(p − ε m) − L(p + ε m),
    /// and the curve's relative velocity counts along it (M59). For an implicit
    /// silhouette the outward normal, so that ΔL = L_obj − L_bg.
    side: DVec3,
    /// The offset ε of the two radiance rays.
    eps: f64,
    /// Arc length per sample over the source's pick probability.
    weight: f64,
    /// ∇φ at the point of an implicit silhouette (for the surface's own motion).
    grad: Option<DVec3>,
}

impl PreparedPrimary<'_> {
    /// A point on one of the prepared curves: a source picked by `u`, a point on it by `v`.
    fn draw(&self, u: f64, v: [f64; 2]) -> Option<BoundaryPoint> {
        let which = self.cdf.partition_point(|&p| p <= u).min(self.cdf.len() - 1);
        let pick = self.cdf[which] - if which == 0 { 0.0 } else { self.cdf[which - 1] };
        if pick <= 0.0 {
            return None;
        }
        let c = self.ctx.scene.camera.position();
        match self.shapes.get(which) {
            Some(shape) => {
                let surface = self.ctx.scene.shapes[shape.shape].implicit().expect("prepared shapes are implicit");
                let s = shape.silhouette.sample(surface.as_ref(), v)?;
                let gnorm = s.grad.length();
                if gnorm < crate::attach::MIN_GRADIENT_NORM {
                    return None;
                }
                Some(BoundaryPoint {
                    shape: shape.shape,
                    point: s.point,
                    tangent: s.tangent,
                    side: s.grad / gnorm,
                    eps: 1e-4 * surface.bounding_box().radius(),
                    weight: s.weight / pick,
                    grad: Some(s.grad),
                })
            }
            None => {
                let e = self.edges.sample(v)?;
                let r = (e.point - c).length();
                let side = ((e.point - c) / r).cross(e.tangent);
                let sl = side.length();
                if sl < 1e-9 {
                    return None;
                }
                Some(BoundaryPoint {
                    shape: e.shape,
                    point: e.point,
                    tangent: e.tangent,
                    side: side / sl,
                    eps: (EDGE_OFFSET * r).max(EDGE_OFFSET_RAYS * self.ctx.scene.ray_epsilon(e.point)),
                    weight: e.weight / pick,
                    grad: None,
                })
            }
        }
    }

    /// Whether the camera sees p_B: nothing in front of it (its own surface is given a
    /// margin of 1e-3·r, since the grazing ray touches it at p_B itself).
    fn visible(&self, own: usize, dir: glam::DVec3, r: f64) -> bool {
        let scene = self.ctx.scene;
        let c = scene.camera.position();
        let inv = dir.recip();
        let near = scene.camera.near_clip;
        // An implicit surface's own margin covers the sphere tracer's tolerance at the
        // grazing point; a mesh's or primitive's hits are exact.
        let own_margin = if scene.shapes[own].is_implicit() { 1e-3 } else { 1e-7 };
        scene.shapes.iter().enumerate().all(|(i, s)| {
            let tmax = if i == own { r * (1.0 - own_margin) } else { r * (1.0 - 1e-7) };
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
        let mut velocities: SmallVec<[(u32, [f64; 1]); 8]> = SmallVec::new();
        let first = block * BLOCK;
        for k in first..(first + BLOCK).min(self.samples) {
            let mut stream = SampleStream::new(self.ctx.seed, STREAM_TAG, k as u64, 1);
            let Some(b) = self.draw(stream.next_1d(), stream.next_2d().to_array()) else { continue };
            let to = b.point - c;
            let r = to.length();
            let omega = to / r;
            let Some(proj) = camera.project(omega) else { continue };
            if r * proj.cos_theta < camera.near_clip || !self.visible(b.shape, omega, r) {
                continue;
            }
            pixels.clear();
            let geometric = b.tangent.cross(omega).length() / (r * r) * b.weight;
            let scale = geometric * proj.importance * norm;
            film.footprint(proj.film, |j, w| pixels.push((j, w * scale)));
            if pixels.is_empty() {
                continue;
            }
            let l_obj = self.radiance_toward(b.point - b.side * b.eps, &mut stream);
            let l_bg = self.radiance_toward(b.point + b.side * b.eps, &mut stream);
            let delta = [l_obj[0] - l_bg[0], l_obj[1] - l_bg[1], l_obj[2] - l_bg[2]];
            if delta == [0.0; 3] {
                continue;
            }
            // The curve's velocity along `side` per unit of each parameter: the surface's
            // own V_j = −(∂φ/∂π_j)/|∇φ| (M21), the camera's (v·m, (M57), (M59)).
            velocities.clear();
            if let (Some(grad), Some(surface)) = (b.grad, scene.shapes[b.shape].implicit()) {
                if self.ctx.space.moves(b.shape) {
                    let (_, g, hess) = surface.value_grad_hess(b.point);
                    self.ctx.space.partials_at(b.shape, surface.as_ref(), b.point, g, hess, &mut scratch, &mut partials);
                    let gnorm = grad.length();
                    velocities.extend(partials.as_slice().iter().map(|e| (e.index as u32, [-e.weight / gnorm])));
                }
            }
            for m in self.ctx.space.camera_motions() {
                velocities.push((m.first, [m.relative_velocity(c, b.point).dot(b.side)]));
            }
            tape.clear();
            let v = tape.input(0.0);
            tape.add_param_partials([v], velocities.iter().copied());
            let rgb: [Var<'_>; 3] = std::array::from_fn(|ch| v * delta[ch]);
            out.add(tape, &pixels, rgb);
        }
    }

    fn summary(&self) -> String {
        let boxes: usize = self.shapes.iter().map(|s| s.silhouette.boxes().len()).sum();
        let edges = if self.edges.is_empty() { String::new() } else { format!(", {} mesh and primitive edges", self.edges.len()) };
        let by = match self.radiance {
            RayRadiance::Path(_) => "path tracing",
            RayRadiance::Bdpt(_) => "bdpt",
        };
        let caveat = crate::spec::delta_lobe_blind_spot(self.ctx.scene).map_or(String::new(), |w| format!("; warning: {w}"));
        format!("{} silhouette leaf boxes on {} shape(s){edges}, {} samples, ΔL by {by}{caveat}", boxes, self.shapes.len(), self.samples)
    }
}
