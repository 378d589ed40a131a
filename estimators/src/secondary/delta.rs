//! Boundary segments that end on a delta light (docs/math.md#delta-lights, (M34)).
//!
//! A point or spot light at y fixes the direction of the segment from a grazing point:
//! ω = u = (y − p_B)/|y − p_B|, and it must lie in the tangent plane, n_B·u = 0. Those
//! p_B form the occluder's terminator curve C = {φ = 0, ψ_y = 0}, ψ_y = ∇φ·(y − x) —
//! the silhouette of the occluder seen from y, which [`Silhouette`] finds and samples
//! (the primary term's machinery with the light in place of the camera). A directional
//! light (fixed u at infinity) uses a far point y = c + D u on its side instead. On C,
//! the light's delta in L_bg turns the (p_B, θ) integral of (M25) into an arc-length
//! integral whose measure factor κ_n(u)/|∇_S(n·u)| is |t_C × u|:
//!
//! ```text
//!   ∫_C W(p_D → camera) · (−L_y) · |t_C × u| · V_eff ds,   L_y = I f(θ)/r² or E,
//! ```
//!
//! with V_eff of (M24) for a static source at distance r (∞ for a directional light).

use glam::DVec3;
use isopath_render::emitter::Emitter;
use isopath_render::sampler::SampleStream;
use isopath_render::scene::EmitterSelection;
use isopath_render::{Color, Scene};

use crate::primary::{feature_size, leaf_depth, Silhouette};

/// Distance of the stand-in point of a directional light, in scene radii: the terminator
/// it gives differs from the one at infinity by about 1/`FAR` of the occluder's size.
const FAR: f64 = 1e5;

/// Where a delta light is.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Place {
    /// A point or spot light at this position.
    At(DVec3),
    /// A directional light: unit direction toward it.
    Toward(DVec3),
}

/// One (delta light, occluder) pair: the occluder's terminator curve from that light.
struct Curve {
    emitter: usize,
    place: Place,
    shape: usize,
    silhouette: Silhouette,
}

/// The terminator curves of a scene's occluders from each of its delta lights.
pub struct DeltaCurves {
    curves: Vec<Curve>,
    /// Pick probabilities of the curves (∝ light power × leaf boxes), the same discrete
    /// distribution as the scene's emitter selection.
    pick: EmitterSelection,
}

/// A point on a terminator curve, with what the boundary estimator needs of it.
#[derive(Clone, Copy, Debug)]
pub struct CurveSample {
    /// The light (emitter index).
    pub emitter: usize,
    /// The occluder (shape index).
    pub shape: usize,
    /// The grazing point p_B.
    pub p: DVec3,
    /// Unit outward normal at p_B.
    pub n: DVec3,
    /// Unit direction from p_B toward the light (in the tangent plane).
    pub u: DVec3,
    /// Distance to the light (∞ for a directional light).
    pub dist: f64,
    /// Radiance the light sends to p_B along −u, as a delta: I f(θ)/r² or E.
    pub radiance: Color,
    /// Arc length per sample times |t_C × u|, over the curve's pick probability.
    pub weight: f64,
}

impl DeltaCurves {
    /// The curves of the implicit shapes `occluders` from every point, spot and
    /// directional light of `scene`; `None` when there are none. With `direct_only`
    /// (paths of two segments: the shadow's receiver p_D is seen by the camera directly),
    /// a light at the camera's pinhole is left out: every point it leaves in shadow is
    /// hidden from the camera by the same occluder, so its curves contribute exactly zero.
    pub fn new(scene: &Scene, occluders: &[usize], direct_only: bool) -> Option<Self> {
        let mut curves = Vec::new();
        let mut weights = Vec::new();
        for (k, place, power) in delta_light_places(scene, direct_only) {
            for &shape in occluders {
                let Some(surface) = scene.shapes[shape].implicit() else { continue };
                let b = surface.bounding_box();
                let y = match place {
                    Place::At(y) => y,
                    Place::Toward(u) => b.center() + u * (FAR * scene.radius),
                };
                let (extent, cell) = feature_size(surface.as_ref());
                let silhouette = Silhouette::find(surface.as_ref(), y, leaf_depth(extent, cell));
                if silhouette.is_empty() {
                    continue;
                }
                weights.push(power * silhouette.boxes().len() as f64);
                curves.push(Curve { emitter: k, place, shape, silhouette });
            }
        }
        if curves.is_empty() {
            return None;
        }
        Some(DeltaCurves { curves, pick: EmitterSelection::from_weights(&weights) })
    }

    /// How many curves there are.
    pub fn len(&self) -> usize {
        self.curves.len()
    }

    /// Whether there are none (never: [`DeltaCurves::new`] returns `None` then).
    pub fn is_empty(&self) -> bool {
        self.curves.is_empty()
    }

    /// A point on one of the curves (three numbers); `None` for a zero-valued sample
    /// (no curve point on the chosen proxy segment, the surface not curving away from
    /// the segment, κ_n(u) ≤ 0, or outside a spot's cone).
    pub fn sample(&self, scene: &Scene, stream: &mut SampleStream) -> Option<CurveSample> {
        let i = self.pick.pick(stream.next_1d())?;
        let c = &self.curves[i as usize];
        let surface = scene.shapes[c.shape].implicit()?;
        let s = c.silhouette.sample(surface.as_ref(), stream.next_2d().to_array())?;
        let (_, g, h) = surface.value_grad_hess(s.point);
        let gl = g.length();
        if gl < crate::attach::MIN_GRADIENT_NORM {
            return None;
        }
        let n = g / gl;
        let (to, dist) = match c.place {
            Place::At(y) => {
                let d = y - s.point;
                let r = d.length();
                (d / r, r)
            }
            Place::Toward(u) => (u, f64::INFINITY),
        };
        // Exactly in the tangent plane (the solve leaves ψ at its tolerance).
        let u = (to - n * n.dot(to)).normalize();
        if !u.is_finite() || u.dot(h * u) <= 0.0 {
            return None;
        }
        let radiance = delta_light_radiance(&scene.emitters[c.emitter], s.point, dist)?;
        let weight = s.tangent.cross(u).length() * s.weight / self.pick.pdf(i);
        weight.is_finite().then_some(CurveSample { emitter: c.emitter, shape: c.shape, p: s.point, n, u, dist, radiance, weight })
    }
}

/// I f(θ)/r² of a spot at distance `dist` from `p`.
impl Place {
    /// Where emitter `e` is, if it is a point, spot or directional light.
    pub(crate) fn of(e: &Emitter) -> Option<Place> {
        match e {
            Emitter::Point { position, .. } => Some(Place::At(*position)),
            Emitter::Spot(s) => Some(Place::At(s.position)),
            Emitter::Directional { direction, .. } => Some(Place::Toward(-*direction)),
            _ => None,
        }
    }

    /// The direction from `p` toward the light, not normalized (the light's direction
    /// for a directional light).
    pub(crate) fn toward(&self, p: DVec3) -> DVec3 {
        match *self {
            Place::At(y) => y - p,
            Place::Toward(u) => u,
        }
    }
}

/// The point, spot and directional lights of `scene` that emit: index, place and power.
/// With `direct_only` (paths of two segments: the shadow's receiver p_D is seen by the
/// camera directly) a light at the camera's pinhole is left out: every point it leaves
/// in shadow is hidden from the camera by the same occluder.
pub(super) fn delta_light_places(scene: &Scene, direct_only: bool) -> Vec<(usize, Place, f64)> {
    let pinhole = scene.camera.position();
    let mut out = Vec::new();
    for (k, e) in scene.emitters.iter().enumerate() {
        let Some(place) = Place::of(e) else { continue };
        if let Place::At(y) = place {
            if direct_only && (y - pinhole).length() <= scene.ray_epsilon(y) {
                continue;
            }
        }
        let power = e.power(&scene.shapes, scene.radius);
        if power > 0.0 {
            out.push((k, place, power));
        }
    }
    out
}

/// What delta light `e` sends to the point `p` at distance `dist` (I/r², I f(θ)/r², or
/// a directional light's irradiance); `None` for other emitters or where it is black.
pub fn delta_light_radiance(e: &Emitter, p: DVec3, dist: f64) -> Option<Color> {
    let radiance = match e {
        Emitter::Point { intensity, .. } => intensity.scale(1.0 / (dist * dist)),
        Emitter::Spot(spot) => intensity_of_spot(spot, p, dist),
        Emitter::Directional { irradiance, .. } => *irradiance,
        _ => return None,
    };
    (!radiance.is_black()).then_some(radiance)
}

fn intensity_of_spot(spot: &isopath_render::emitter::SpotLight, p: DVec3, dist: f64) -> Color {
    spot.intensity.scale(spot.falloff_f64(p - spot.position) / (dist * dist))
}
