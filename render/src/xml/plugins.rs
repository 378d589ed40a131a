//! Plugin constructors of the XML reader, one per Mitsuba element type, with
//! Mitsuba's parameter names and defaults (syntax documented in `xml/mod.rs`).

use std::sync::Arc;

use glam::DVec3;
use isopath_sdf::{BoxSdf, CsgOp, GridSdf, ImplicitSurface, Interp, SmoothCsg, Sphere, Torus};
use roxmltree::Node;

use super::props::{parse_numbers, Props};
use super::Reader;
use crate::bsdf::conductor_materials::{conductor_ior, CONDUCTORS};
use crate::bsdf::{
    Bsdf, BsdfModel, BsdfTextures, Diffuse, Material, Microfacet, MicrofacetKind, Plastic, RoughConductor, RoughDielectric, RoughPlastic,
    SmoothConductor, SmoothDielectric,
};
use crate::camera::FovAxis;
use crate::dyn_surface::DynSurface;
use crate::emitter::{Emitter, EnvMap, SpotLight};
use crate::error::SceneError;
use crate::film::Filter;
use crate::math::Transform;
use crate::mesh::{read_obj, read_ply, Mesh};
use crate::scene::{IntegratorKind, IntegratorSettings};
use crate::shape::Geometry;
use crate::spectrum::Color;
use crate::texture::Texture;

/// Largest film accepted (2²⁶ pixels, e.g. 8192²: its f32 RGB accumulation buffers
/// alone take ~1 GiB); a bigger one is a typo, not a render.
const MAX_PIXELS: i64 = 1 << 26;

/// Largest sample_count accepted (2²⁴ per pixel, far beyond any reference render):
/// above it the value is an error, and above u32 it would wrap.
const MAX_SPP: i64 = 1 << 24;

/// Most values of an inline sdfgrid (2³¹: 8 GiB as f32 before any parsing overhead).
const MAX_GRID_VALUES: i64 = 1 << 31;

/// Named indices of refraction (Mitsuba's table).
const IOR: &[(&str, f64)] = &[
    ("vacuum", 1.0),
    ("helium", 1.00004),
    ("hydrogen", 1.00013),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.333),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.47),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.575),
    ("diamond", 2.419),
];

fn plugin_error(line: u32, tag: &str, ty: &str, known: &str) -> SceneError {
    SceneError::at(line, format!("unknown {tag} plugin '{ty}' (supported: {known})"))
}

impl Reader<'_> {
    fn ty(&self, n: Node) -> Result<String, SceneError> {
        self.req(n, "type")
    }

    fn no_objects(&self, objects: &[Node], what: &str) -> Result<(), SceneError> {
        match objects.first() {
            Some(o) => Err(SceneError::at(self.line(*o), format!("unexpected <{}> inside <{what}>", o.tag_name().name()))),
            None => Ok(()),
        }
    }

    fn ior(&self, p: &Props, name: &str, default: f64) -> Result<f64, SceneError> {
        if !p.is_string(name) {
            return p.positive(name, default);
        }
        if let Some((s, line)) = p.string(name)? {
            let key = s.trim().to_ascii_lowercase();
            return IOR
                .iter()
                .find(|(n, _)| *n == key)
                .map(|(_, v)| *v)
                .ok_or_else(|| SceneError::at(line, format!("unknown index of refraction '{s}'")));
        }
        p.positive(name, default)
    }

    pub(super) fn integrator(&mut self, n: Node) -> Result<(), SceneError> {
        let ty = self.ty(n)?;
        let line = self.line(n);
        let Some(kind) = IntegratorKind::from_name(&ty) else {
            return Err(plugin_error(line, "integrator", &ty, "path, direct, bdpt"));
        };
        let (p, objects) = self.props(n)?;
        self.no_objects(&objects, "integrator")?;
        let mut s = IntegratorSettings { kind, ..Default::default() };
        if kind == IntegratorKind::Direct {
            let shading = p.int("shading_samples", 1)?;
            let count = |name: &str| -> Result<u32, SceneError> {
                let v = p.int(name, shading)?;
                u32::try_from(v).map_err(|_| SceneError::at(p.line_of(name), format!("direct: {name} must be in 0..2^32, got {v}")))
            };
            s.emitter_samples = count("emitter_samples")?;
            s.bsdf_samples = count("bsdf_samples")?;
            if s.emitter_samples as u64 + s.bsdf_samples as u64 == 0 {
                return Err(SceneError::at(line, "direct: emitter_samples + bsdf_samples must be positive"));
            }
        } else {
            let (max_depth, rr_depth) = (p.int("max_depth", -1)?, p.int("rr_depth", 5)?);
            s.max_depth = i32::try_from(max_depth).ok().filter(|&d| d >= -1).ok_or_else(|| {
                SceneError::at(p.line_of("max_depth"), format!("max_depth must be -1 (unbounded) or in 0..2^31, got {max_depth}"))
            })?;
            // Mitsuba refuses rr_depth ≤ 0 too.
            s.rr_depth = i32::try_from(rr_depth)
                .ok()
                .filter(|&d| d >= 1)
                .ok_or_else(|| SceneError::at(p.line_of("rr_depth"), format!("rr_depth must be in 1..2^31, got {rr_depth}")))?;
        }
        s.hide_emitters = p.bool("hide_emitters", false)?;
        p.finish()?;
        self.builder.integrator(s);
        Ok(())
    }

    pub(super) fn sensor(&mut self, n: Node) -> Result<(), SceneError> {
        let ty = self.ty(n)?;
        if ty != "perspective" {
            return Err(plugin_error(self.line(n), "sensor", &ty, "perspective"));
        }
        let (p, objects) = self.props(n)?;
        let fov = p.float("fov", f64::NAN)?;
        if p.has("fov") && !(fov > 0.0 && fov < 180.0) {
            return Err(SceneError::at(p.line_of("fov"), format!("fov must be in (0, 180) degrees, got {fov}")));
        }
        if p.has("focal_length") {
            return Err(SceneError::at(p.line_of("focal_length"), "focal_length is not supported: give 'fov'"));
        }
        if fov.is_nan() {
            return Err(SceneError::at(p.line, "perspective sensor needs 'fov'"));
        }
        let axes = [
            ("x", FovAxis::X),
            ("y", FovAxis::Y),
            ("diagonal", FovAxis::Diagonal),
            ("smaller", FovAxis::Smaller),
            ("larger", FovAxis::Larger),
        ];
        let axis = p.choice("fov_axis", &axes)?.unwrap_or(FovAxis::X);
        let to_world = p.transform("to_world")?;
        let near = p.positive("near_clip", 1e-2)?;
        let far = p.positive("far_clip", 1e4)?;
        p.finish()?;
        let (mut w, mut h, mut filter) = (768usize, 576usize, Filter::Gaussian { stddev: 0.5 });
        for o in objects {
            let line = self.line(o);
            match o.tag_name().name() {
                "film" => {
                    let ty = self.ty(o)?;
                    if ty != "hdrfilm" {
                        return Err(plugin_error(line, "film", &ty, "hdrfilm"));
                    }
                    let (fp, fobj) = self.props(o)?;
                    let width = fp.int("width", 768)?;
                    let height = fp.int("height", 576)?;
                    if width <= 0 || height <= 0 || width > 1 << 16 || height > 1 << 16 || width * height > MAX_PIXELS {
                        return Err(SceneError::at(
                            fp.line,
                            format!("film size {width}×{height} is not valid (1 to 65536 per side, at most {MAX_PIXELS} pixels)"),
                        ));
                    }
                    (w, h) = (width as usize, height as usize);
                    for name in ["pixel_format", "component_format", "file_format"] {
                        let _ = fp.string(name)?;
                    }
                    let _ = fp.bool("sample_border", false)?;
                    fp.finish()?;
                    for f in fobj {
                        let fl = self.line(f);
                        if f.tag_name().name() != "rfilter" {
                            return Err(SceneError::at(fl, format!("unexpected <{}> inside <film>", f.tag_name().name())));
                        }
                        let ty = self.ty(f)?;
                        let (rp, robj) = self.props(f)?;
                        self.no_objects(&robj, "rfilter")?;
                        filter = match ty.as_str() {
                            "box" => Filter::Box { radius: rp.positive("radius", 0.5)? },
                            "tent" => Filter::Tent { radius: rp.positive("radius", 1.0)? },
                            "gaussian" => Filter::Gaussian { stddev: rp.positive("stddev", 0.5)? },
                            _ => return Err(plugin_error(fl, "rfilter", &ty, "box, tent, gaussian")),
                        };
                        rp.finish()?;
                    }
                }
                "sampler" => {
                    let ty = self.ty(o)?;
                    if ty != "independent" {
                        return Err(plugin_error(line, "sampler", &ty, "independent"));
                    }
                    let (sp, sobj) = self.props(o)?;
                    self.no_objects(&sobj, "sampler")?;
                    let spp = sp.int("sample_count", 4)?;
                    let seed = sp.int("seed", 0)?;
                    if spp <= 0 {
                        return Err(SceneError::at(sp.line_of("sample_count"), "sample_count must be positive"));
                    }
                    if spp > MAX_SPP {
                        return Err(SceneError::at(
                            sp.line_of("sample_count"),
                            format!("sample_count {spp} is too large (at most {MAX_SPP})"),
                        ));
                    }
                    sp.finish()?;
                    self.builder.sampler(spp as u32, seed as u64);
                }
                other => return Err(SceneError::at(line, format!("unexpected <{other}> inside <sensor>"))),
            }
        }
        self.builder.film(w, h, filter);
        self.builder.camera(to_world, fov, axis);
        self.builder.clip(near, far);
        Ok(())
    }

    /// A BSDF element (`twosided` recurses into its child).
    pub(super) fn bsdf(&mut self, n: Node) -> Result<Material, SceneError> {
        let ty = self.ty(n)?;
        let line = self.line(n);
        let (p, objects) = self.props(n)?;
        if ty == "twosided" {
            p.finish()?;
            if objects.len() != 1 {
                return Err(SceneError::at(
                    line,
                    "twosided needs exactly one nested <bsdf> or <ref> (different front and back BSDFs are not supported)",
                ));
            }
            let mut inner = self.bsdf_object(objects[0])?;
            if inner.bsdf.two_sided {
                return Err(SceneError::at(line, "twosided of a twosided BSDF"));
            }
            if inner.bsdf.is_transmissive() {
                return Err(SceneError::at(
                    line,
                    format!("twosided of a {} (a dielectric has two sides already)", inner.bsdf.plugin_name()),
                ));
            }
            inner.bsdf.two_sided = true;
            return Ok(inner);
        }
        self.no_objects(&objects, &p.what)?;
        let mut textures = BsdfTextures::default();
        // A colour parameter that may be textured: its constant value (the texture's
        // mean when textured) and the texture.
        let colour = |p: &Props, name: &str, default: f64, slot: &mut Option<Texture>| -> Result<Color, SceneError> {
            let t = p.texture(name, Color::splat(default))?;
            let c = t.mean();
            if t.constant().is_none() {
                *slot = Some(t);
            }
            Ok(c)
        };
        let distribution = |p: &Props, alpha_tex: Option<&mut Option<Texture>>| -> Result<Microfacet, SceneError> {
            let kind = p
                .choice("distribution", &[("beckmann", MicrofacetKind::Beckmann), ("ggx", MicrofacetKind::Ggx)])?
                .unwrap_or(MicrofacetKind::Beckmann);
            // Sampling strategy only (variance, not the expected value).
            let _ = p.bool("sample_visible", true)?;
            if let Some(slot) = alpha_tex {
                let t = p.texture("alpha", Color::splat(0.1))?;
                if t.constant().is_none() {
                    let alpha = t.mean();
                    *slot = Some(t);
                    return Ok(Microfacet { kind, alpha: (0.212671 * alpha.r + 0.715160 * alpha.g + 0.072169 * alpha.b).max(1e-4) });
                }
            }
            let alpha = p.positive("alpha", 0.1)?;
            if p.has("alpha_u") || p.has("alpha_v") {
                let (u, v) = (p.positive("alpha_u", alpha)?, p.positive("alpha_v", alpha)?);
                if u != v {
                    return Err(SceneError::at(p.line_of("alpha_u"), "anisotropic roughness (alpha_u ≠ alpha_v) is not supported"));
                }
                return Ok(Microfacet { kind, alpha: u });
            }
            Ok(Microfacet { kind, alpha })
        };
        let conductor_ior = |p: &Props| -> Result<(Color, Color), SceneError> {
            let (name, l) = p.string("material")?.unwrap_or_else(|| ("none".to_string(), line));
            let (e, k) = conductor_ior(&name).ok_or_else(|| {
                let names: Vec<&str> = CONDUCTORS.iter().map(|c| c.0).collect();
                SceneError::at(l, format!("unknown conductor material '{name}' (none, {})", names.join(", ")))
            })?;
            Ok((p.color("eta", Color::new(e[0], e[1], e[2]))?, p.color("k", Color::new(k[0], k[1], k[2]))?))
        };
        let model = match ty.as_str() {
            "diffuse" => BsdfModel::Diffuse(Diffuse { reflectance: colour(&p, "reflectance", 0.5, &mut textures.reflectance)? }),
            "conductor" | "roughconductor" => {
                let (eta, k) = conductor_ior(&p)?;
                let specular_reflectance = colour(&p, "specular_reflectance", 1.0, &mut textures.specular_reflectance)?;
                if ty == "conductor" {
                    BsdfModel::Conductor(SmoothConductor { eta, k, specular_reflectance })
                } else {
                    let distribution = distribution(&p, Some(&mut textures.alpha))?;
                    BsdfModel::RoughConductor(RoughConductor { distribution, eta, k, specular_reflectance })
                }
            }
            "dielectric" | "roughdielectric" => {
                let eta = self.ior(&p, "int_ior", 1.5046)? / self.ior(&p, "ext_ior", 1.000277)?;
                let specular_reflectance = colour(&p, "specular_reflectance", 1.0, &mut textures.specular_reflectance)?;
                let specular_transmittance = p.color("specular_transmittance", Color::splat(1.0))?;
                if ty == "dielectric" {
                    BsdfModel::Dielectric(SmoothDielectric { eta, specular_reflectance, specular_transmittance })
                } else {
                    let distribution = distribution(&p, Some(&mut textures.alpha))?;
                    BsdfModel::RoughDielectric(RoughDielectric { distribution, eta, specular_reflectance, specular_transmittance })
                }
            }
            "plastic" | "roughplastic" => {
                let int_ior = self.ior(&p, "int_ior", 1.49)?;
                let ext_ior = self.ior(&p, "ext_ior", 1.000277)?;
                let diff = colour(&p, "diffuse_reflectance", 0.5, &mut textures.reflectance)?;
                let spec = colour(&p, "specular_reflectance", 1.0, &mut textures.specular_reflectance)?;
                let nonlinear = p.bool("nonlinear", false)?;
                if ty == "plastic" {
                    BsdfModel::Plastic(Plastic::new(diff, spec, int_ior / ext_ior, nonlinear))
                } else {
                    let d = distribution(&p, None)?;
                    BsdfModel::RoughPlastic(RoughPlastic::new(d, diff, spec, int_ior / ext_ior, nonlinear))
                }
            }
            _ => {
                return Err(plugin_error(
                    line,
                    "bsdf",
                    &ty,
                    "diffuse, conductor, roughconductor, dielectric, roughdielectric, plastic, roughplastic, twosided",
                ))
            }
        };
        p.finish()?;
        Material::new(Bsdf::new(model), textures).map_err(|e| SceneError::at(line, e))
    }

    /// A nested `<bsdf>` or a `<ref id>` to a top-level one.
    fn bsdf_object(&mut self, o: Node) -> Result<Material, SceneError> {
        let idx = self.bsdf_index(o)?;
        Ok(self.builder.bsdf(idx).clone())
    }

    fn bsdf_index(&mut self, o: Node) -> Result<u32, SceneError> {
        let line = self.line(o);
        match o.tag_name().name() {
            "ref" => {
                let id = self.req(o, "id")?;
                self.bsdfs
                    .get(&id)
                    .copied()
                    .ok_or_else(|| SceneError::at(line, format!("unknown reference id '{id}' (BSDFs must be defined before use)")))
            }
            "bsdf" => {
                let b = self.bsdf(o)?;
                Ok(self.builder.add_material(b))
            }
            other => Err(SceneError::at(line, format!("expected <bsdf> or <ref>, found <{other}>"))),
        }
    }

    pub(super) fn shape(&mut self, n: Node) -> Result<(), SceneError> {
        let ty = self.ty(n)?;
        let line = self.line(n);
        let (p, objects) = self.props(n)?;
        let to_world = p.transform("to_world")?;
        let flip = p.bool("flip_normals", false)?;
        let mut surface_node = None;
        let mut bsdf = None;
        let mut emitter = None;
        for o in &objects {
            let ol = self.line(*o);
            match o.tag_name().name() {
                "ref" | "bsdf" => {
                    if bsdf.is_some() {
                        return Err(SceneError::at(ol, "a shape can have only one BSDF"));
                    }
                    bsdf = Some(self.bsdf_index(*o)?);
                }
                "emitter" => {
                    let ety = self.ty(*o)?;
                    if ety != "area" {
                        return Err(SceneError::at(ol, format!("a shape can only carry an 'area' emitter, found '{ety}'")));
                    }
                    let (ep, eobj) = self.props(*o)?;
                    self.no_objects(&eobj, "emitter")?;
                    emitter = Some(ep.color("radiance", Color::splat(1.0))?);
                    ep.finish()?;
                }
                "surface" if ty == "implicit" => surface_node = Some(*o),
                other => return Err(SceneError::at(ol, format!("unexpected <{other}> inside <shape type=\"{ty}\">"))),
            }
        }
        let geometry = match ty.as_str() {
            "rectangle" => Geometry::Rectangle(to_world),
            "disk" => Geometry::Disk(to_world),
            "cube" => Geometry::Cube(to_world),
            "sphere" => {
                let c = DVec3::from_array(p.vec3("center", [0.0; 3])?);
                let r = p.positive("radius", 1.0)?;
                let m = to_world.m.matrix3;
                let s = [m.x_axis.length(), m.y_axis.length(), m.z_axis.length()];
                let ortho = m.x_axis.dot(m.y_axis).abs() + m.y_axis.dot(m.z_axis).abs() + m.x_axis.dot(m.z_axis).abs();
                if (s[0] - s[1]).abs() > 1e-9 * s[0] || (s[0] - s[2]).abs() > 1e-9 * s[0] || ortho > 1e-9 * s[0] * s[0] {
                    return Err(SceneError::at(p.line_of("to_world"), "a sphere's to_world must be a similarity (uniform scale)"));
                }
                let (center, radius) = (to_world.point(c), r * s[0]);
                Geometry::Implicit { surface: Arc::new(Sphere::new(center, radius)), sphere: Some((center, radius)) }
            }
            "sdfgrid" => Geometry::Implicit { surface: Arc::new(self.sdfgrid(&p, to_world)?), sphere: None },
            "implicit" => {
                if p.has("to_world") {
                    return Err(SceneError::at(
                        p.line_of("to_world"),
                        "implicit shapes are placed by their surfaces' own parameters, not to_world",
                    ));
                }
                let node = surface_node.ok_or_else(|| SceneError::at(line, "<shape type=\"implicit\"> needs one <surface>"))?;
                let s = self.surface(node)?;
                let sphere = match &s {
                    Built::Sphere(c, r) => Some((*c, *r)),
                    _ => None,
                };
                Geometry::Implicit { surface: s.into_arc(), sphere }
            }
            "obj" | "ply" => Geometry::Mesh(Arc::new(self.mesh(&ty, &p, &to_world)?)),
            _ => return Err(plugin_error(line, "shape", &ty, "sdfgrid, sphere, rectangle, cube, disk, implicit, obj, ply")),
        };
        p.finish()?;
        // Mitsuba's default BSDF: diffuse 0.5, but black on an area emitter (`Shape`'s
        // constructor sets reflectance 0 when the shape emits).
        let bsdf = match bsdf {
            Some(b) => b,
            None => {
                let rho = if emitter.is_some() { 0.0 } else { 0.5 };
                self.builder.add_bsdf(Bsdf::diffuse(Color::splat(rho)))
            }
        };
        let id = self.builder.add_shape(geometry, bsdf);
        let name = self.attr(n, "id")?.unwrap_or_default();
        let s = self.builder.shape_mut(id);
        s.flip_normals = flip;
        s.name = name;
        if let Some(radiance) = emitter {
            if !self.builder.shape(id).can_sample() {
                return Err(SceneError::at(
                    line,
                    format!("an area emitter cannot be attached to a '{ty}' shape (only rectangle, disk, cube, sphere, obj, ply)"),
                ));
            }
            self.builder.area_light(id, radiance);
        }
        Ok(())
    }

    /// An `obj` or `ply` mesh: `filename`, `face_normals` (false), and for `obj`
    /// `flip_tex_coords` (true: v ↦ 1 − v, as Mitsuba).
    fn mesh(&self, ty: &str, p: &Props, to_world: &Transform) -> Result<Mesh, SceneError> {
        let (f, l) = p.string("filename")?.ok_or_else(|| SceneError::at(p.line, format!("a '{ty}' shape needs 'filename'")))?;
        let path = self.file(&f, l)?;
        let face_normals = p.bool("face_normals", false)?;
        let read = if ty == "obj" { read_obj(&path) } else { read_ply(&path) };
        let mut data = read.map_err(|e| SceneError::at(l, format!("{}: {e}", path.display())))?;
        if ty == "obj" && p.bool("flip_tex_coords", true)? {
            data.uvs.iter_mut().for_each(|uv| uv.y = 1.0 - uv.y);
        }
        Mesh::new(data, to_world, face_normals).map_err(|e| SceneError::at(l, format!("{}: {e}", path.display())))
    }

    fn sdfgrid(&self, p: &Props, to_world: Transform) -> Result<GridSdf, SceneError> {
        // (mode, whether the spline interpolates the samples: docs/math.md (M5a)).
        let modes =
            [("cubic", (Interp::Cubic, false)), ("cubic_interpolating", (Interp::Cubic, true)), ("linear", (Interp::Linear, false))];
        let (interp, interpolating) = p.choice("interpolation", &modes)?.unwrap_or((Interp::Cubic, false));
        let (res, data) = if let Some((f, l)) = p.string("filename")? {
            let path = self.file(&f, l)?;
            let v = isopath_sdf::read_vol(&path).map_err(|e| SceneError::at(l, format!("cannot read grid {}: {e}", path.display())))?;
            if v.channels != 1 {
                return Err(SceneError::at(l, format!("{}: an sdfgrid needs 1 channel, found {}", path.display(), v.channels)));
            }
            if v.res.iter().any(|&r| r < 2) {
                return Err(SceneError::at(l, format!("{}: sdfgrid resolution {:?}: every axis needs ≥ 2 samples", path.display(), v.res)));
            }
            (v.res, v.data)
        } else if let Some((d, l)) = p.string("data")? {
            let res = [p.int("res_x", 0)?, p.int("res_y", 0)?, p.int("res_z", 0)?];
            let vals = parse_numbers(&d)
                .map_err(|e| SceneError::at(l, format!("sdfgrid data: {}", e.message(|| "not a list of numbers".into()))))?;
            if res.iter().any(|&r| r < 2) {
                return Err(SceneError::at(p.line, "an inline sdfgrid needs res_x, res_y, res_z ≥ 2"));
            }
            let count = res.iter().try_fold(1i64, |a, &r| a.checked_mul(r)).filter(|&c| c <= MAX_GRID_VALUES).ok_or_else(|| {
                SceneError::at(p.line, format!("an inline sdfgrid of {res:?} values is too large (at most {MAX_GRID_VALUES})"))
            })?;
            let res = res.map(|r| r as usize);
            if vals.len() as i64 != count {
                return Err(SceneError::at(l, format!("sdfgrid data has {} values, res_x·res_y·res_z = {count}", vals.len())));
            }
            (res, vals.into_iter().map(|v| v as f32).collect())
        } else {
            return Err(SceneError::at(p.line, "sdfgrid needs 'filename' (a .vol file) or inline 'data' with res_x, res_y, res_z"));
        };
        if res.iter().any(|&r| r < 2) {
            return Err(SceneError::at(p.line, format!("sdfgrid resolution {res:?}: every axis needs ≥ 2 samples")));
        }
        if data.iter().any(|v| !v.is_finite()) {
            return Err(SceneError::at(p.line, "sdfgrid has non-finite values"));
        }
        // Mitsuba puts sample (i, j, k) at (i, j, k)/(N − 1) of \[0,1\]³ for both
        // interpretations of the file. `GridSdf`'s cubic mode places coefficient i at
        // (i + 0.5)/N of its own local cube, so compose to_world with the per-axis map
        // u' ↦ (u'·N − 0.5)/(N − 1), which sends (i + 0.5)/N to i/(N − 1).
        let m = match interp {
            Interp::Linear => to_world.m,
            Interp::Cubic => {
                let n = DVec3::new(res[0] as f64, res[1] as f64, res[2] as f64);
                let scale = n / (n - DVec3::ONE);
                let shift = -0.5 / (n - DVec3::ONE);
                to_world.m * glam::DAffine3::from_scale_rotation_translation(scale, glam::DQuat::IDENTITY, shift)
            }
        };
        Ok(if interpolating { GridSdf::interpolating(res, data, m) } else { GridSdf::new(res, data, interp, m) })
    }

    fn surface(&self, n: Node) -> Result<Built, SceneError> {
        let ty = self.ty(n)?;
        let line = self.line(n);
        let (p, objects) = self.props(n)?;
        let v3 = |name: &str, d: [f64; 3]| p.vec3(name, d).map(DVec3::from_array);
        let built = match ty.as_str() {
            "sphere" => {
                let (c, r) = (v3("center", [0.0; 3])?, p.positive("radius", 1.0)?);
                Built::Sphere(c, r)
            }
            "box" => {
                let (c, h) = (v3("center", [0.0; 3])?, v3("half_size", [1.0; 3])?);
                if h.min_element() <= 0.0 {
                    return Err(SceneError::at(p.line_of("half_size"), "box half_size must be positive"));
                }
                Built::Other(Arc::new(BoxSdf::new(c, h)))
            }
            "torus" => {
                let c = v3("center", [0.0; 3])?;
                let (maj, min) = (p.positive("major_radius", 1.0)?, p.positive("minor_radius", 0.25)?);
                if min >= maj {
                    return Err(SceneError::at(p.line_of("minor_radius"), "torus minor_radius must be below major_radius"));
                }
                Built::Other(Arc::new(Torus::new(c, maj, min)))
            }
            "csg" => {
                let ops = [("union", CsgOp::Union), ("intersection", CsgOp::Intersection), ("difference", CsgOp::Difference)];
                let op = p.choice("op", &ops)?.ok_or_else(|| SceneError::at(line, "csg needs 'op'"))?;
                let k = p.float("smoothness", 0.0)?;
                if k < 0.0 {
                    return Err(SceneError::at(p.line_of("smoothness"), "smoothness must be ≥ 0"));
                }
                let kids: Vec<&Node> = objects.iter().filter(|o| o.tag_name().name() == "surface").collect();
                if kids.len() != 2 || kids.len() != objects.len() {
                    return Err(SceneError::at(line, "csg needs exactly two nested <surface> elements"));
                }
                let a = self.surface(*kids[0])?.into_arc();
                let b = self.surface(*kids[1])?.into_arc();
                p.finish()?;
                return Ok(Built::Other(Arc::new(SmoothCsg::new(DynSurface(a), DynSurface(b), k, op))));
            }
            _ => return Err(plugin_error(line, "surface", &ty, "sphere, box, torus, csg")),
        };
        self.no_objects(&objects, &p.what)?;
        p.finish()?;
        Ok(built)
    }

    pub(super) fn emitter_top(&mut self, n: Node) -> Result<(), SceneError> {
        let ty = self.ty(n)?;
        let line = self.line(n);
        let (p, objects) = self.props(n)?;
        self.no_objects(&objects, &p.what)?;
        let e = match ty.as_str() {
            "area" => return Err(SceneError::at(line, "an area emitter must be nested inside a <shape>")),
            "point" => {
                let t = p.transform("to_world")?;
                let pos = if p.has("position") { DVec3::from_array(p.vec3("position", [0.0; 3])?) } else { t.point(DVec3::ZERO) };
                Emitter::Point { position: pos, intensity: p.color("intensity", Color::splat(1.0))? }
            }
            "spot" => {
                let t = p.transform("to_world")?;
                let cutoff = p.positive("cutoff_angle", 20.0)?;
                let beam = p.positive("beam_width", cutoff * 0.75)?;
                if cutoff > 90.0 {
                    return Err(SceneError::at(p.line_of("cutoff_angle"), "spot cutoff_angle must be at most 90 degrees"));
                }
                if beam > cutoff {
                    return Err(SceneError::at(p.line_of("beam_width"), "spot beam_width must not exceed cutoff_angle"));
                }
                let intensity = p.color("intensity", Color::splat(1.0))?;
                let spot =
                    SpotLight::new(&t, intensity, cutoff, beam).ok_or_else(|| SceneError::at(line, "spot to_world has no +z axis"))?;
                Emitter::Spot(spot)
            }
            "directional" => {
                let d = if p.has("direction") {
                    if p.has("to_world") {
                        return Err(SceneError::at(p.line_of("direction"), "directional takes 'direction' or 'to_world', not both"));
                    }
                    DVec3::from_array(p.vec3("direction", [0.0, 0.0, 1.0])?)
                } else {
                    p.transform("to_world")?.vector(DVec3::Z)
                };
                let direction = d.normalize();
                if !direction.is_finite() {
                    return Err(SceneError::at(p.line_of("direction"), "directional direction must be a non-zero vector"));
                }
                Emitter::Directional { direction, irradiance: p.color("irradiance", Color::splat(1.0))? }
            }
            "constant" => Emitter::Constant { radiance: p.color("radiance", Color::splat(1.0))? },
            "envmap" => {
                let (f, l) = p.string("filename")?.ok_or_else(|| SceneError::at(line, "envmap needs 'filename'"))?;
                let path = self.file(&f, l)?;
                let img = crate::image_io::read_exr(&path).map_err(|e| SceneError::at(l, e))?;
                if img.width < 2 || img.height < 2 {
                    return Err(SceneError::at(l, "envmap image is smaller than 2×2"));
                }
                let t = p.transform("to_world")?;
                let scale = p.float("scale", 1.0)?;
                Emitter::EnvMap(Box::new(EnvMap::new(img.width, img.height, img.data, t, scale)))
            }
            _ => return Err(plugin_error(line, "emitter", &ty, "area (in a shape), point, spot, directional, constant, envmap")),
        };
        p.finish()?;
        if e.is_infinite() && self.builder.has_infinite_emitter() {
            return Err(SceneError::at(line, "only one infinite emitter (constant or envmap) is supported"));
        }
        let index = self.builder.add_emitter(e);
        if let Some(id) = self.attr(n, "id")? {
            self.builder.name_emitter(index, &id);
        }
        Ok(())
    }
}

/// A surface built from XML: spheres are remembered analytically (area sampling).
enum Built {
    Sphere(DVec3, f64),
    Other(Arc<dyn ImplicitSurface>),
}

impl Built {
    fn into_arc(self) -> Arc<dyn ImplicitSurface> {
        match self {
            Built::Sphere(c, r) => Arc::new(Sphere::new(c, r)),
            Built::Other(a) => a,
        }
    }
}
