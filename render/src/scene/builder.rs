//! [`SceneBuilder`]: the Rust API for building the scenes the XML format describes.

use glam::DVec3;

use super::{EmitterSelection, IntegratorSettings, SamplerSettings, Scene};
use crate::bsdf::{Bsdf, Material};
use crate::camera::{FovAxis, PerspectiveCamera};
use crate::emitter::Emitter;
use crate::error::SceneError;
use crate::film::{Film, Filter};
use crate::math::Transform;
use crate::shape::{Geometry, Shape, ShapeId};
use crate::spectrum::Color;

/// Builds a [`Scene`] step by step. Defaults follow Mitsuba: film 768×576 with a
/// gaussian filter, 4 spp, `path` integrator with unbounded depth.
#[derive(Clone, Debug)]
pub struct SceneBuilder {
    camera: Option<(Transform, f64, FovAxis)>,
    clip: (f64, f64),
    film: Film,
    sampler: SamplerSettings,
    integrator: IntegratorSettings,
    shapes: Vec<Shape>,
    materials: Vec<Material>,
    emitters: Vec<Emitter>,
    emitter_names: Vec<String>,
}

impl Default for SceneBuilder {
    fn default() -> Self {
        Self::new()
    }
}

/// Mitsuba's `lookat` transform: camera +z toward `target`, +y near `up`, +x = up × dir.
pub fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<Transform> {
    let dir = (target - origin).normalize();
    let left = up.cross(dir);
    if !dir.is_finite() || left.length() < 1e-12 {
        return None;
    }
    let left = left.normalize();
    let new_up = dir.cross(left);
    Transform::new(glam::DAffine3::from_cols(left, new_up, dir, origin))
}

impl SceneBuilder {
    /// An empty scene with Mitsuba's defaults.
    pub fn new() -> Self {
        SceneBuilder {
            camera: None,
            clip: (1e-2, 1e4),
            film: Film::new(768, 576, Filter::Gaussian { stddev: 0.5 }),
            sampler: SamplerSettings::default(),
            integrator: IntegratorSettings::default(),
            shapes: Vec::new(),
            materials: Vec::new(),
            emitters: Vec::new(),
            emitter_names: Vec::new(),
        }
    }
    /// A perspective camera placed by `to_world` with `fov` degrees along `axis`.
    pub fn camera(&mut self, to_world: Transform, fov_deg: f64, axis: FovAxis) -> &mut Self {
        self.camera = Some((to_world, fov_deg, axis));
        self
    }
    /// A perspective camera looking from `origin` at `target` with horizontal fov.
    pub fn look_at(&mut self, origin: DVec3, target: DVec3, up: DVec3, fov_x_deg: f64) -> &mut Self {
        let t = look_at(origin, target, up).unwrap_or_default();
        self.camera(t, fov_x_deg, FovAxis::X)
    }
    /// Near and far clip distances (Mitsuba `near_clip` 1e-2, `far_clip` 1e4).
    pub fn clip(&mut self, near: f64, far: f64) -> &mut Self {
        self.clip = (near, far);
        self
    }
    /// Film size and filter.
    pub fn film(&mut self, width: usize, height: usize, filter: Filter) -> &mut Self {
        self.film = Film::new(width, height, filter);
        self
    }
    /// Samples per pixel and seed.
    pub fn sampler(&mut self, spp: u32, seed: u64) -> &mut Self {
        self.sampler = SamplerSettings { spp, seed };
        self
    }
    /// Integrator settings.
    pub fn integrator(&mut self, settings: IntegratorSettings) -> &mut Self {
        self.integrator = settings;
        self
    }
    /// Add a BSDF; returns its index.
    pub fn add_bsdf(&mut self, bsdf: Bsdf) -> u32 {
        self.add_material(bsdf.into())
    }
    /// Add a (possibly textured) material; returns its index.
    pub fn add_material(&mut self, material: Material) -> u32 {
        self.materials.push(material);
        (self.materials.len() - 1) as u32
    }
    /// Add a shape with geometry and BSDF index; returns its id.
    pub fn add_shape(&mut self, geometry: Geometry, bsdf: u32) -> ShapeId {
        self.shapes.push(Shape::new(geometry, bsdf));
        (self.shapes.len() - 1) as ShapeId
    }
    /// An added BSDF.
    pub fn bsdf(&self, index: u32) -> &Material {
        &self.materials[index as usize]
    }
    /// An added shape.
    pub fn shape(&self, id: ShapeId) -> &Shape {
        &self.shapes[id as usize]
    }
    /// Whether a constant or environment emitter was added.
    pub fn has_infinite_emitter(&self) -> bool {
        self.emitters.iter().any(Emitter::is_infinite)
    }
    /// Mutable access to an added shape (to set `flip_normals`, a name, …).
    pub fn shape_mut(&mut self, id: ShapeId) -> &mut Shape {
        &mut self.shapes[id as usize]
    }
    /// Make shape `id` an area emitter of the given radiance; returns the emitter index.
    pub fn area_light(&mut self, id: ShapeId, radiance: Color) -> u32 {
        self.emitters.push(Emitter::Area { shape: id, radiance });
        let e = (self.emitters.len() - 1) as u32;
        self.shapes[id as usize].emitter = Some(e);
        e
    }
    /// Add a one-sided square area light of half-size `half` centred at `position`,
    /// facing `target`, black on its back, emitting grey `radiance`; returns the emitter
    /// index. The lights of the test and benchmark scenes.
    pub fn add_rectangle_light(&mut self, position: DVec3, target: DVec3, half: f64, radiance: f64) -> u32 {
        let black = self.add_bsdf(Bsdf::diffuse(Color::splat(0.0)));
        let up = if (target - position).cross(DVec3::Y).length() < 1e-6 { DVec3::Z } else { DVec3::Y };
        let t = look_at(position, target, up).expect("rectangle light placement: position equals target");
        let t = t.after(&Transform::new(glam::DAffine3::from_scale(DVec3::splat(half))).expect("rectangle light size"));
        let id = self.add_shape(Geometry::Rectangle(t), black);
        self.area_light(id, Color::splat(radiance))
    }
    /// Add the square [−half, half]² in the plane y = `y` (y-up scenes), its normal +y
    /// when `facing_up`, −y otherwise; returns its id. Floors and ceilings of the test
    /// and benchmark scenes.
    pub fn add_horizontal_square(&mut self, y: f64, half: f64, facing_up: bool, bsdf: u32) -> ShapeId {
        let angle = if facing_up { -std::f64::consts::FRAC_PI_2 } else { std::f64::consts::FRAC_PI_2 };
        let m = glam::DAffine3::from_scale_rotation_translation(
            DVec3::splat(half),
            glam::DQuat::from_rotation_x(angle),
            DVec3::new(0.0, y, 0.0),
        );
        self.add_shape(Geometry::Rectangle(Transform::new(m).expect("square placement")), bsdf)
    }
    /// Add a point, spot, directional, constant or environment emitter (use [`SceneBuilder::area_light`]
    /// for area lights); returns its index.
    pub fn add_emitter(&mut self, emitter: Emitter) -> u32 {
        self.emitters.push(emitter);
        (self.emitters.len() - 1) as u32
    }
    /// Give emitter `index` the id by which parameters name it ([`Scene::emitter_names`]).
    pub fn name_emitter(&mut self, index: u32, name: &str) -> &mut Self {
        let i = index as usize;
        if self.emitter_names.len() <= i {
            self.emitter_names.resize(i + 1, String::new());
        }
        self.emitter_names[i] = name.to_string();
        self
    }

    /// Check and assemble the scene.
    pub fn build(&self) -> Result<Scene, SceneError> {
        let (t, fov, axis) = self.camera.ok_or_else(|| SceneError::new("the scene has no sensor"))?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(SceneError::new(format!("fov must be in (0, 180) degrees, got {fov}")));
        }
        if self.film.width == 0 || self.film.height == 0 {
            return Err(SceneError::new("film width and height must be positive"));
        }
        if self.sampler.spp == 0 {
            return Err(SceneError::new("sample_count must be positive"));
        }
        let mut environment = None;
        for (i, e) in self.emitters.iter().enumerate() {
            match e {
                Emitter::Area { shape, .. } => {
                    let s = self.shapes.get(*shape as usize).ok_or_else(|| SceneError::new("area emitter without shape"))?;
                    if !s.can_sample() {
                        return Err(SceneError::new("an area emitter can only be attached to a rectangle, disk, cube, sphere or mesh"));
                    }
                }
                Emitter::Constant { .. } | Emitter::EnvMap(_) => {
                    if environment.is_some() {
                        return Err(SceneError::new("at most one infinite emitter (constant or envmap) is supported"));
                    }
                    environment = Some(i as u32);
                }
                Emitter::Point { .. } | Emitter::Spot(_) | Emitter::Directional { .. } => {}
            }
        }
        for s in &self.shapes {
            if s.bsdf as usize >= self.materials.len() {
                return Err(SceneError::new("a shape refers to a missing BSDF"));
            }
        }
        let mut camera = PerspectiveCamera::new(t, fov, axis, self.film.aspect());
        if !(self.clip.0 > 0.0 && self.clip.1 > self.clip.0) {
            return Err(SceneError::new("near_clip must be positive and below far_clip"));
        }
        (camera.near_clip, camera.far_clip) = self.clip;
        let (mut lo, mut hi) = (camera.position(), camera.position());
        for s in &self.shapes {
            lo = lo.min(s.bbox.min);
            hi = hi.max(s.bbox.max);
        }
        let center = 0.5 * (lo + hi);
        let radius = (0.5 * (hi - lo).length()).max(1e-3) * 1.01;
        let selection = EmitterSelection::new(&self.emitters, &self.shapes, radius);
        Ok(Scene {
            selection,
            camera,
            film: self.film.clone(),
            sampler: self.sampler,
            integrator: self.integrator,
            shapes: self.shapes.clone(),
            materials: self.materials.clone(),
            emitters: self.emitters.clone(),
            emitter_names: (0..self.emitters.len()).map(|i| self.emitter_names.get(i).cloned().unwrap_or_default()).collect(),
            environment,
            center,
            radius,
            accel: super::ShapeAccel::build(&self.shapes),
        })
    }
}
