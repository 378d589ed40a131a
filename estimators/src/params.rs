//! The parameter space π the estimators differentiate with respect to, and the partial
//! derivatives of φ and ∇φ at a point with respect to each active parameter.
//!
//! Every estimator asks the same question at each surface point it touches: which
//! parameters move this point, and how? [`ParamSpace::partials_at`] answers it with
//! entries (global index j, ∂φ/∂π_j, ∂∇φ/∂π_j), from which the normal velocity
//! V_j = −(∂φ/∂π_j)/|∇φ| (docs/math.md (M4); paper eq. 16) and the direct part of the
//! normal's derivative follow. Parameters:
//!
//! | kind | ∂φ/∂π | ∂∇φ/∂π | velocity V |
//! |---|---|---|---|
//! | grid value θ_j | w_j(x) | ∇w_j(x) | −w_j/\|∇φ\| |
//! | translation τ along unit e | −∇φ·e | −H e | n·e |
//! | rotation α about unit a through c (v = a × (x − c)) | −∇φ·v | a × ∇φ − H v | n·v |
//! | offset r (φ − r, dilation) | −1 | 0 | 1/\|∇φ\| (1 for an SDF) |
//!
//! A shape with no active parameter is static: the estimators record no tape for it.
//!
//! **Appearance parameters** ([`AppearanceBlock`]: a BSDF's reflectance, specular
//! reflectance or roughness, an emitter's radiance) move nothing: they change the values
//! a path carries, not where its vertices or the scene's discontinuities are. They have
//! an interior term only (docs/math.md "Appearance parameters"); the boundary terms'
//! planners, which ask [`ParamSpace::moves`], skip them.

use glam::{DMat3, DVec3};
use isopath_render::bsdf::BsdfParam;
use isopath_render::Scene;
use isopath_sdf::{ImplicitSurface, Stencil, StencilEntry};

/// What a scalar or vector parameter does to its shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamKind {
    /// Every coefficient of the shape's grid (`ImplicitSurface::param_count` of them).
    GridValues,
    /// Translation along a unit axis.
    Translate(DVec3),
    /// Rotation (radians) about a unit axis through a centre point.
    Rotate {
        /// Unit rotation axis.
        axis: DVec3,
        /// A point on the axis (the bounding-box centre for the CLI's `rotate:ID:axis`).
        centre: DVec3,
    },
    /// Offset φ − r: positive r dilates the shape.
    Offset,
}

/// One active parameter block: a shape, what the block does to it, and where its values
/// sit in the global parameter vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamBlock {
    /// The scene's index of the shape the block moves.
    pub shape: usize,
    /// What it does.
    pub kind: ParamKind,
    /// Index of its first value in the global parameter vector.
    pub first: u32,
    /// Number of values (the grid size for [`ParamKind::GridValues`], else 1).
    pub len: u32,
}

/// What an appearance parameter is: a value carried along paths, nothing that moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AppearanceKind {
    /// A BSDF parameter of material `material` (an index into `Scene::materials`,
    /// shared by every shape using that BSDF), constant over the surface.
    Bsdf {
        /// The material.
        material: u32,
        /// Which of its parameters.
        param: BsdfParam,
    },
    /// What emitter `emitter` emits, RGB: `radiance` (area, constant), `intensity`
    /// (point, spot), `irradiance` (directional), or an environment map's texels.
    Emission {
        /// The emitter.
        emitter: u32,
    },
}

/// One block of appearance parameters and where its values sit in the global vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AppearanceBlock {
    /// What the block is.
    pub kind: AppearanceKind,
    /// Index of its first value in the global parameter vector.
    pub first: u32,
    /// Number of values (3 for a colour, 1 for a roughness, 3 per texel or voxel).
    pub len: u32,
}

/// The translation of a point or spot light along a unit axis, or the rotation of a
/// spot about an axis through its position: one parameter that moves an emitter, not a
/// surface. The interior term follows it through the connections to the light; a
/// translation also moves the light's shadows, which the secondary term follows through
/// their source endpoint (V_eff, (M24)). A rotation moves no shadow and no discontinuity
/// (the spot's falloff is continuous): interior only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightMotion {
    /// The emitter (a point or spot light; a spot for a rotation).
    pub emitter: u32,
    /// Unit translation or rotation axis.
    pub axis: DVec3,
    /// Whether the motion is a rotation (radians) rather than a translation.
    pub rotation: bool,
    /// Index of the parameter in the global vector.
    pub first: u32,
}

/// The translation of the camera along a unit world axis, or its rotation (radians)
/// about a unit world axis through its position: one parameter that moves the sensor.
/// Every surface point seen through a pixel slides along its moving camera ray (the
/// interior term re-attaches the first vertex to that ray), and every silhouette and
/// crease in view moves across the film (the primary term, for implicit surfaces,
/// meshes and Mitsuba's primitives alike), and the shadows seen in the image slide over
/// their receivers (the secondary term, through the detector endpoint on the moving ray)
/// (docs/math.md "Camera motion", (M57)–(M59)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraMotion {
    /// Unit translation or rotation axis, in world space.
    pub axis: DVec3,
    /// Whether the motion is a rotation rather than a translation.
    pub rotation: bool,
    /// Index of the parameter in the global vector.
    pub first: u32,
}

impl CameraMotion {
    /// The velocity of the world point `p` relative to a camera at `camera`, per unit of
    /// this parameter (M57): moving the camera by δ is moving the world by −δ, so −e for
    /// a translation along e and −a × (p − c) for a rotation about a through c.
    #[inline]
    pub fn relative_velocity(&self, camera: DVec3, p: DVec3) -> DVec3 {
        if self.rotation {
            -self.axis.cross(p - camera)
        } else {
            -self.axis
        }
    }
}

/// The active parameters of one derivative computation, laid out in one flat vector
/// (the layout of the `GradBuffer` and of directions for derivative images).
#[derive(Clone, Debug, Default)]
pub struct ParamSpace {
    blocks: Vec<ParamBlock>,
    appearance: Vec<AppearanceBlock>,
    lights: Vec<LightMotion>,
    camera: Vec<CameraMotion>,
    len: u32,
}

impl ParamSpace {
    /// No parameters: nothing is differentiated.
    pub fn new() -> Self {
        Self::default()
    }

    fn reserve(&mut self, len: usize) -> u32 {
        assert!(self.len as usize + len <= u32::MAX as usize, "parameter space exceeds u32 indices");
        let first = self.len;
        self.len += len as u32;
        first
    }

    fn push(&mut self, shape: usize, kind: ParamKind, len: usize) -> ParamBlock {
        let block = ParamBlock { shape, kind, first: self.reserve(len), len: len as u32 };
        self.blocks.push(block);
        block
    }

    fn push_appearance(&mut self, kind: AppearanceKind, len: usize) -> AppearanceBlock {
        if let Some(b) = self.appearance.iter().find(|b| b.kind == kind) {
            return *b;
        }
        let block = AppearanceBlock { kind, first: self.reserve(len), len: len as u32 };
        self.appearance.push(block);
        block
    }

    /// Make BSDF parameter `param` of material `material` of `scene` a parameter: 3
    /// values for a colour (R, G, B), 1 for the roughness, 3 per texel or voxel for a
    /// bitmap or volume texture (texel t, channel c at `first + 3t + c`); returns the
    /// block (the existing one if it was added before). Check the model has it with
    /// `Bsdf::supports_param`.
    pub fn add_bsdf_param(&mut self, scene: &Scene, material: u32, param: BsdfParam) -> AppearanceBlock {
        let len = crate::appearance::bsdf_param_len(&scene.materials[material as usize], param);
        self.push_appearance(AppearanceKind::Bsdf { material, param }, len)
    }

    /// Make what emitter `emitter` of `scene` emits a parameter: R, G, B, or for an
    /// environment map 3 values per texel (texel t, channel c at `first + 3t + c`);
    /// returns the block.
    pub fn add_emission(&mut self, scene: &Scene, emitter: u32) -> AppearanceBlock {
        let len = match &scene.emitters[emitter as usize] {
            isopath_render::emitter::Emitter::EnvMap(m) => 3 * m.width * m.height,
            _ => 3,
        };
        self.push_appearance(AppearanceKind::Emission { emitter }, len)
    }

    /// Translate point or spot light `emitter` along `axis` (normalized here); returns the
    /// motion.
    pub fn add_light_translation(&mut self, emitter: u32, axis: DVec3) -> LightMotion {
        let m = LightMotion { emitter, axis: axis.normalize(), rotation: false, first: self.reserve(1) };
        self.lights.push(m);
        m
    }

    /// Rotate spot light `emitter` about `axis` (normalized here) through its position;
    /// returns the motion.
    pub fn add_light_rotation(&mut self, emitter: u32, axis: DVec3) -> LightMotion {
        let m = LightMotion { emitter, axis: axis.normalize(), rotation: true, first: self.reserve(1) };
        self.lights.push(m);
        m
    }

    /// Translate the camera along world `axis` (normalized here); returns the motion.
    pub fn add_camera_translation(&mut self, axis: DVec3) -> CameraMotion {
        let m = CameraMotion { axis: axis.normalize(), rotation: false, first: self.reserve(1) };
        self.camera.push(m);
        m
    }

    /// Rotate the camera about world `axis` (normalized here) through its position;
    /// returns the motion.
    pub fn add_camera_rotation(&mut self, axis: DVec3) -> CameraMotion {
        let m = CameraMotion { axis: axis.normalize(), rotation: true, first: self.reserve(1) };
        self.camera.push(m);
        m
    }

    /// The camera's motions, in the order they were added.
    pub fn camera_motions(&self) -> &[CameraMotion] {
        &self.camera
    }

    /// Whether the camera moves.
    #[inline]
    pub fn moves_camera(&self) -> bool {
        !self.camera.is_empty()
    }

    /// Whether any light is translated (moving its shadows).
    #[inline]
    pub fn translates_any_light(&self) -> bool {
        self.lights.iter().any(|m| !m.rotation)
    }

    /// The light motions, in the order they were added.
    pub fn light_motions(&self) -> &[LightMotion] {
        &self.lights
    }

    /// The motions of emitter `emitter` (several axes may move one light).
    #[inline]
    pub fn motions_of_light(&self, emitter: u32) -> impl Iterator<Item = &LightMotion> {
        self.lights.iter().filter(move |m| m.emitter == emitter)
    }

    /// Whether any light moves.
    #[inline]
    pub fn moves_any_light(&self) -> bool {
        !self.lights.is_empty()
    }

    /// The appearance blocks, in the order they were added.
    pub fn appearance(&self) -> &[AppearanceBlock] {
        &self.appearance
    }

    /// Whether any appearance parameter is active.
    pub fn has_appearance(&self) -> bool {
        !self.appearance.is_empty()
    }

    /// The block of BSDF parameter `param` of `material`, if differentiated.
    #[inline]
    pub fn bsdf_block(&self, material: u32, param: BsdfParam) -> Option<&AppearanceBlock> {
        self.appearance.iter().find(|b| b.kind == AppearanceKind::Bsdf { material, param })
    }

    /// Whether any parameter of `material` is differentiated.
    #[inline]
    pub fn differentiates_material(&self, material: u32) -> bool {
        self.appearance.iter().any(|b| matches!(b.kind, AppearanceKind::Bsdf { material: m, .. } if m == material))
    }

    /// The block of emitter `emitter`'s emission, if differentiated.
    #[inline]
    pub fn emission_block(&self, emitter: u32) -> Option<&AppearanceBlock> {
        self.appearance.iter().find(|b| b.kind == AppearanceKind::Emission { emitter })
    }

    /// Make every grid value of `shape` a parameter; returns the block.
    pub fn add_grid_values(&mut self, shape: usize, surface: &dyn ImplicitSurface) -> ParamBlock {
        self.push(shape, ParamKind::GridValues, surface.param_count())
    }

    /// Translation of `shape` along `axis` (normalized here).
    pub fn add_translation(&mut self, shape: usize, axis: DVec3) -> ParamBlock {
        self.push(shape, ParamKind::Translate(axis.normalize()), 1)
    }

    /// Rotation of `shape` about `axis` (normalized here) through `centre`.
    pub fn add_rotation(&mut self, shape: usize, axis: DVec3, centre: DVec3) -> ParamBlock {
        self.push(shape, ParamKind::Rotate { axis: axis.normalize(), centre }, 1)
    }

    /// Offset (dilation) of `shape`.
    pub fn add_offset(&mut self, shape: usize) -> ParamBlock {
        self.push(shape, ParamKind::Offset, 1)
    }

    /// Total number of parameter values.
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// Whether nothing is differentiated.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The geometric blocks, in layout order.
    pub fn blocks(&self) -> &[ParamBlock] {
        &self.blocks
    }

    /// Whether any parameter moves `shape` (if not, its vertices need no tape).
    pub fn moves(&self, shape: usize) -> bool {
        self.blocks.iter().any(|b| b.shape == shape && b.len > 0)
    }

    /// The most entries [`ParamSpace::partials_at`] writes for `shape`.
    pub fn max_partials(&self, shape: usize, surface: &dyn ImplicitSurface) -> usize {
        self.blocks
            .iter()
            .filter(|b| b.shape == shape)
            .map(|b| if b.kind == ParamKind::GridValues { surface.max_stencil_len() } else { 1 })
            .sum()
    }

    /// Write (global index, ∂φ/∂π, ∂∇φ/∂π) at `x` for every active parameter of `shape`
    /// into `out` (cleared first), given φ's gradient `grad` and Hessian `hess` at `x`.
    /// `scratch` receives the surface's own stencil (kept by the caller so that nothing
    /// is allocated).
    #[allow(clippy::too_many_arguments)]
    pub fn partials_at(
        &self,
        shape: usize,
        surface: &dyn ImplicitSurface,
        x: DVec3,
        grad: DVec3,
        hess: DMat3,
        scratch: &mut Stencil,
        out: &mut Stencil,
    ) {
        out.clear();
        for b in self.blocks.iter().filter(|b| b.shape == shape) {
            let entry = |dphi: f64, dgrad: DVec3| StencilEntry { index: b.first as usize, weight: dphi, grad: dgrad };
            match b.kind {
                // The usual case, one grid block and nothing before it: the surface writes
                // its stencil straight into `out` (no copy per entry).
                ParamKind::GridValues if out.is_empty() => {
                    surface.param_stencil(x, out);
                    if b.first != 0 {
                        out.as_mut_slice().iter_mut().for_each(|e| e.index += b.first as usize);
                    }
                }
                ParamKind::GridValues => {
                    surface.param_stencil(x, scratch);
                    for e in scratch.as_slice() {
                        out.push(StencilEntry { index: b.first as usize + e.index, ..*e });
                    }
                }
                ParamKind::Translate(e) => out.push(entry(-grad.dot(e), -(hess * e))),
                ParamKind::Rotate { axis, centre } => {
                    let v = axis.cross(x - centre);
                    out.push(entry(-grad.dot(v), axis.cross(grad) - hess * v));
                }
                ParamKind::Offset => out.push(entry(-1.0, DVec3::ZERO)),
            }
        }
    }
}
