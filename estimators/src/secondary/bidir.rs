//! Bidirectional detection of a boundary segment, for `bdpt` scenes (paper §5.3;
//! docs/math.md#detection; Veach 1997 ch. 10 for the strategies and weights).
//!
//! The detector side of a boundary path is p_D = y_0, y_1, …, y_m, the pinhole: light
//! reaches p_D from +ω (a fixed direction, so p_D acts as a light vertex whose emission
//! is f_s(ω → ·) times the radiance difference of the segment). Strategy i ∈ 0..=m takes
//! y_1…y_i from a detector subpath sampled from p_D (BSDF sampling, as
//! [`super::detect`]) and y_m…y_{i+1} from a camera subpath sampled through a uniform film
//! point (of the film padded by the filter radius), and connects y_i to y_{i+1} (to the pinhole when i = m: light tracing, splatted
//! where y_m projects; otherwise splatted at the camera subpath's film point). All
//! strategies of one path are combined by the balance heuristic over the area densities
//! of y_1…y_m under each strategy (p_D and the pinhole are fixed in all of them; no
//! camera path can reach p_D, so there is no s = 0 strategy); a strategy whose
//! connection would replace a direction sampled from a delta lobe is left out, and delta
//! densities count as 1, as in pbrt. The two ends of a strategy's own connection are
//! evaluated whatever lobe their subpaths left them through (a smooth plastic's diffuse
//! base connects even where the walk took its coating). Russian roulette does not enter
//! the weights. The vertices,
//! densities, connections, random-walk steps and weights are the render crate's
//! (`isopath_render::integrator`), shared with its `bdpt`.

use glam::DVec3;
use isopath_render::bsdf::TransportMode;
use isopath_render::integrator::{
    balance_weight, connect_to_camera, connect_vertices, convert_density, scatter, BdptVertex, BdptVertexKind, MisVertex, MAX_VERTICES,
};
use isopath_render::sampler::SampleStream;
use isopath_render::shape::Hit;
use isopath_render::{Color, Scene};

use super::detect::Detection;

/// Per-worker buffers of [`BidirDetector`].
#[derive(Clone, Debug, Default)]
pub struct BidirScratch {
    det: Vec<BdptVertex>,
    cam: Vec<BdptVertex>,
}

/// Settings of the bidirectional detector side.
#[derive(Clone, Copy, Debug)]
pub struct BidirDetector {
    /// Most intermediate vertices y_1…y_m (the scene's `max_depth` − 2; at most
    /// `MAX_VERTICES` − 2).
    pub max_intermediate: usize,
    /// Segments after which Russian roulette starts (the scene's `rr_depth`).
    pub rr_depth: i32,
}

impl BidirDetector {
    /// Random walk extending `path` (its last vertex set) by up to `extra` vertices.
    /// Light-side vertices carry importance (`mode`).
    fn walk(&self, scene: &Scene, path: &mut Vec<BdptVertex>, extra: usize, mode: TransportMode, stream: &mut SampleStream) {
        for bounces in 1..=extra {
            let Some(next) = scatter(scene, path, bounces as i32, self.rr_depth, stream) else { break };
            let v = path[path.len() - 1];
            let Some(hit) = scene.intersect(scene.offset_origin(v.p, v.n, next.dir), next.dir, f64::INFINITY) else { break };
            let mut w = BdptVertex::surface(scene, &hit, -next.dir, next.beta);
            w.pdf_fwd = convert_density(next.pdf_fwd, &v, &w);
            w.mode = mode;
            path.push(w);
        }
    }

    /// Every strategy's weighted camera contribution for the segment ending at `det`
    /// (light arriving from `wi`), into `out` (cleared); `Detection::vertex` is m.
    pub fn detect(&self, scene: &Scene, det: &Hit, wi: DVec3, stream: &mut SampleStream, s: &mut BidirScratch, out: &mut Vec<Detection>) {
        out.clear();
        let m_max = self.max_intermediate.min(MAX_VERTICES - 2);
        let cam = &scene.camera;
        s.det.clear();
        let mut d0 = BdptVertex::surface(scene, det, wi, Color::splat(1.0));
        d0.mode = TransportMode::Importance;
        s.det.push(d0);
        self.walk(scene, &mut s.det, m_max, TransportMode::Importance, stream);
        // Camera subpath through a uniform point of the film padded by the filter radius
        // (light-tracing splats reach border pixels from outside [0,1]² too; vertex 0:
        // the pinhole). Density: 1/area of the padded film in film units.
        s.cam.clear();
        let padded = padded_film_area(scene);
        let (px, py) = film_padding(scene);
        let u = stream.next_2d();
        let film = [u.x * (1.0 + 2.0 * px) - px, u.y * (1.0 + 2.0 * py) - py];
        let (dir, tmin, tmax) = cam.clipped_ray(film[0], film[1]);
        let pinhole = BdptVertex::new(BdptVertexKind::Camera, cam.position(), DVec3::ZERO, Color::splat(1.0), 1.0);
        s.cam.push(pinhole);
        if m_max >= 1 {
            if let Some(hit) = scene.intersect(cam.position() + dir * tmin, dir, tmax - tmin) {
                let mut v = BdptVertex::surface(scene, &hit, -dir, Color::splat(padded));
                v.pdf_fwd = convert_density(cam.pdf_direction(dir) / padded, &pinhole, &v);
                s.cam.push(v);
                self.walk(scene, &mut s.cam, m_max - 1, TransportMode::Radiance, stream);
            }
        }
        for i in 0..s.det.len() {
            for j in 0..s.cam.len() {
                let m = i + j;
                if m > m_max {
                    break;
                }
                let Some((c, at)) = self.connect(scene, s, i, j) else { continue };
                let weight = c.scale(self.mis_weight(scene, s, i, j, padded));
                if weight.is_finite() && !weight.is_black() {
                    out.push(Detection { film: at.unwrap_or(film), weight, vertex: m });
                }
            }
        }
    }

    /// The unweighted contribution of strategy (i, j) and, for j = 0, where it lands.
    fn connect(&self, scene: &Scene, s: &BidirScratch, i: usize, j: usize) -> Option<(Color, Option<[f64; 2]>)> {
        let d = &s.det[i];
        if j == 0 {
            let BdptVertexKind::Surface { bsdf, .. } = d.kind else { return None };
            let c = connect_to_camera(scene, d.p, d.n, d.ns, bsdf, d.uv, d.wi)?;
            return Some((d.beta * c.weight, Some(c.film)));
        }
        Some((connect_vertices(scene, d, &s.cam[j])?, None))
    }

    /// Balance-heuristic weight of strategy (i, j) among the i' ∈ 0..=m of its path:
    /// the detector subpath y_0…y_i is the light subpath (p_D, whose light arrives
    /// from the fixed +ω, its origin), the camera subpath the pinhole and y_m…y_{i+1}.
    fn mis_weight(&self, scene: &Scene, s: &BidirScratch, i: usize, j: usize, padded: f64) -> f64 {
        if i + j == 0 {
            return 1.0;
        }
        let mut light = [MisVertex::default(); MAX_VERTICES];
        let mut camera = [MisVertex::default(); MAX_VERTICES];
        for (k, v) in s.det[..=i].iter().enumerate() {
            light[k] = MisVertex::from(v);
        }
        for (k, v) in s.cam[..=j].iter().enumerate() {
            camera[k] = MisVertex::from(v);
        }
        // The reverse densities of the connection edge's ends and their predecessors.
        let d = &s.det[i];
        let c = &s.cam[j];
        if j >= 1 {
            camera[j].rev = d.pdf_scatter(scene, d.wi, c);
            if j >= 2 {
                camera[j - 1].rev = c.pdf_scatter(scene, c.direction_to(d), &s.cam[j - 1]);
            }
            light[i].rev = c.pdf_scatter(scene, c.wi, d);
        } else {
            // Light tracing: y_i = y_m seen from the pinhole through the padded film.
            light[i].rev = convert_density(scene.camera.pdf_direction(c.direction_to(d)) / padded, c, d);
        }
        if i >= 1 {
            light[i - 1].rev = d.pdf_scatter(scene, d.direction_to(c), &s.det[i - 1]);
        }
        balance_weight(&light[..=i], &camera[..=j], 1, true)
    }
}

/// The film's padding by the filter radius on each side, in film units (x, y).
fn film_padding(scene: &Scene) -> (f64, f64) {
    let r = scene.film.filter.radius();
    (r / scene.film.width as f64, r / scene.film.height as f64)
}

/// Area, in film units, of the film padded by the filter radius: the inverse density
/// of the camera subpath's film point.
fn padded_film_area(scene: &Scene) -> f64 {
    let (px, py) = film_padding(scene);
    (1.0 + 2.0 * px) * (1.0 + 2.0 * py)
}
