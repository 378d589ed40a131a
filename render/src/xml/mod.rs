//! Mitsuba 3 scene XML (the subset isopath renders): `scene`, `default` and `$name`
//! substitution, `ref`/`id`, `integrator` (`path`, `bdpt`, `direct`), `sensor`
//! `perspective` with `film` `hdrfilm` (`rfilter` `box`/`tent`/`gaussian`) and
//! `sampler` `independent`, shapes `sdfgrid`, `sphere`, `rectangle`, `cube`, `disk`,
//! `obj`, `ply` and isopath's `implicit` (an analytic implicit surface or smooth CSG tree, below),
//! BSDFs `diffuse`, `conductor`, `roughconductor`, `dielectric`, `roughdielectric`,
//! `plastic`, `roughplastic`, `twosided` (named conductors and indices of refraction as
//! Mitsuba's), textures `bitmap`, `checkerboard` and `volume` (over a `gridvolume`) nested in a BSDF under the name of
//! the parameter they give, emitters `area`, `point`, `spot`, `directional`, `constant`,
//! `envmap`.
//!
//! Anything else — a malformed file, an unknown element or plugin, a property of the
//! wrong type or one the plugin does not use, a missing file — is refused with a
//! [`SceneError`] naming the line and the reason.
//!
//! `sdfgrid` follows Mitsuba: a `.vol` file (`filename`) — or isopath's inline `data`
//! with `res_x`, `res_y`, `res_z`, x fastest — whose sample (i, j, k) sits at
//! (i, j, k)/(N − 1) of \[0,1\]³, placed by `to_world`. `interpolation` is `cubic`
//! (default: the C² B-spline of `isopath-sdf`, differentiable, with the values as
//! coefficients at the sample positions: the spline smooths them, thin parts shrink),
//! `cubic_interpolating` (the C² spline through the samples: their prefilter is the
//! coefficients, docs/math.md (M5a); differentiable with respect to the samples; the
//! closest differentiable match of Mitsuba's surface) or `linear` (trilinear, Mitsuba's
//! surface; forward rendering only: derivatives of it are refused, see
//! `isopath_sdf::grid::TRILINEAR_LIMITATION`).
//! `sphere` is an implicit analytic sphere (differentiable later).
//!
//! `obj` and `ply` are triangle meshes ([`crate::mesh`]): `filename`, `to_world`,
//! `face_normals` (default false), `flip_normals`, for `obj` `flip_tex_coords` (default
//! true, v ↦ 1 − v); the file's texture coordinates reach the hits' `uv`, a nested
//! `area` emitter samples the surface uniformly. BSDFs are evaluated in the frame of the
//! interpolated vertex normals (from the file, else area-weighted, as Mitsuba) unless
//! `face_normals` is true.
//!
//! isopath extension: `<shape type="implicit">` holds one `<surface>` element, a tree
//! of analytic implicit surfaces, e.g.
//!
//! ```xml
//! <shape type="implicit">
//!     <surface type="csg">
//!         <string name="op" value="difference"/>   <!-- union | intersection | difference -->
//!         <float name="smoothness" value="0.05"/>  <!-- blend radius k, 0 = sharp -->
//!         <surface type="box"><point name="center" value="0,0,0"/><vector name="half_size" value="0.5,0.5,0.5"/></surface>
//!         <surface type="sphere"><point name="center" value="0,0,0"/><float name="radius" value="0.6"/></surface>
//!     </surface>
//! </shape>
//! ```
//!
//! with `sphere` (`center`, `radius`), `box` (`center`, `half_size`), `torus`
//! (`center`, `major_radius`, `minor_radius`, axis +y) and `csg` (two children).

mod plugins;
mod props;
mod texture;
mod transform;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use roxmltree::{Document, Node};

use crate::error::SceneError;
use crate::scene::{Scene, SceneBuilder};
use props::{parse_number, parse_numbers, BadNumber, Props, Value};

/// Load a scene file; `params` play the role of Mitsuba's `-D name=value` (they
/// override `<default>`s). Relative file names in the scene are resolved against the
/// scene file's folder.
pub fn load_file(path: impl AsRef<Path>, params: &[(String, String)]) -> Result<Scene, SceneError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| SceneError::new(format!("cannot read {}: {e}", path.display())))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_str(&text, &base, params).map_err(|mut e| {
        e.file = Some(path.display().to_string());
        e
    })
}

/// Load a scene from XML text; relative file names resolve against `base_dir`.
pub fn load_str(text: &str, base_dir: &Path, params: &[(String, String)]) -> Result<Scene, SceneError> {
    let doc = Document::parse(text).map_err(|e| {
        let pos = e.pos();
        SceneError::at(pos.row, format!("malformed XML: {e}"))
    })?;
    let mut r = Reader {
        doc: &doc,
        base: base_dir.to_path_buf(),
        params: params.iter().cloned().collect(),
        bsdfs: HashMap::new(),
        builder: SceneBuilder::new(),
        have_sensor: false,
        have_integrator: false,
    };
    r.scene(doc.root_element())?;
    if !r.have_sensor {
        return Err(SceneError::new("the scene has no <sensor>"));
    }
    r.builder.build()
}

/// Walks one document.
pub(crate) struct Reader<'a> {
    doc: &'a Document<'a>,
    base: PathBuf,
    params: HashMap<String, String>,
    /// Top-level BSDFs by id.
    bsdfs: HashMap<String, u32>,
    builder: SceneBuilder,
    have_sensor: bool,
    have_integrator: bool,
}

impl Reader<'_> {
    /// 1-based line of a node.
    pub(crate) fn line(&self, n: Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }

    /// An attribute after `$name` substitution.
    pub(crate) fn attr(&self, n: Node, name: &str) -> Result<Option<String>, SceneError> {
        let Some(raw) = n.attribute(name) else { return Ok(None) };
        if !raw.contains('$') {
            return Ok(Some(raw.to_string()));
        }
        let mut out = String::new();
        let mut rest = raw;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let len = after.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(after.len());
            let key = &after[..len];
            let v = self
                .params
                .get(key)
                .ok_or_else(|| SceneError::at(self.line(n), format!("undefined parameter ${key} (no <default name=\"{key}\">)")))?;
            out.push_str(v);
            rest = &after[len..];
        }
        out.push_str(rest);
        Ok(Some(out))
    }

    /// A required attribute.
    pub(crate) fn req(&self, n: Node, name: &str) -> Result<String, SceneError> {
        self.attr(n, name)?
            .ok_or_else(|| SceneError::at(self.line(n), format!("<{}> is missing the attribute '{name}'", n.tag_name().name())))
    }

    /// A numeric attribute.
    pub(crate) fn number(&self, n: Node, name: &str) -> Result<Option<f64>, SceneError> {
        match self.attr(n, name)? {
            None => Ok(None),
            Some(s) => parse_number(&s).map(Some).map_err(|e| {
                let tag = n.tag_name().name();
                SceneError::at(self.line(n), e.message(|| format!("attribute '{name}' of <{tag}> is not a number: '{s}'")))
            }),
        }
    }

    /// A list of numbers in an attribute (required).
    pub(crate) fn numbers(&self, n: Node, name: &str) -> Result<Vec<f64>, SceneError> {
        let s = self.req(n, name)?;
        parse_numbers(&s).map_err(|e| {
            let tag = n.tag_name().name();
            SceneError::at(self.line(n), e.message(|| format!("attribute '{name}' of <{tag}> is not a list of numbers: '{s}'")))
        })
    }

    /// Resolve a file name relative to the scene's folder; refuse missing files.
    pub(crate) fn file(&self, name: &str, line: u32) -> Result<PathBuf, SceneError> {
        let p = Path::new(name);
        let p = if p.is_absolute() { p.to_path_buf() } else { self.base.join(p) };
        if !p.is_file() {
            return Err(SceneError::at(line, format!("file not found: {}", p.display())));
        }
        Ok(p)
    }

    fn scene(&mut self, root: Node) -> Result<(), SceneError> {
        if root.tag_name().name() != "scene" {
            return Err(SceneError::at(self.line(root), format!("the root element must be <scene>, found <{}>", root.tag_name().name())));
        }
        for c in root.children().filter(|c| c.is_element()) {
            let line = self.line(c);
            match c.tag_name().name() {
                "default" => {
                    let name = self.req(c, "name")?;
                    let value = self.req(c, "value")?;
                    self.params.entry(name).or_insert(value);
                }
                "integrator" => {
                    if self.have_integrator {
                        return Err(SceneError::at(line, "only one <integrator> is supported"));
                    }
                    self.integrator(c)?;
                    self.have_integrator = true;
                }
                "sensor" => {
                    if self.have_sensor {
                        return Err(SceneError::at(line, "only one <sensor> is supported"));
                    }
                    self.sensor(c)?;
                    self.have_sensor = true;
                }
                "bsdf" => {
                    let id = self.attr(c, "id")?;
                    let b = self.bsdf(c)?;
                    let idx = self.builder.add_material(b);
                    if let Some(id) = id {
                        if self.bsdfs.insert(id.clone(), idx).is_some() {
                            return Err(SceneError::at(line, format!("duplicate id '{id}'")));
                        }
                    }
                }
                "shape" => self.shape(c)?,
                "emitter" => self.emitter_top(c)?,
                other => {
                    return Err(SceneError::at(line, format!("unsupported element <{other}> in <scene>")));
                }
            }
        }
        Ok(())
    }

    /// Read the property children of plugin element `n`; returns the properties and
    /// the nested object elements (bsdf, emitter, film, …, ref).
    pub(crate) fn props<'b>(&self, n: Node<'b, 'b>) -> Result<(Props, Vec<Node<'b, 'b>>), SceneError> {
        let what = format!("{} type=\"{}\"", n.tag_name().name(), n.attribute("type").unwrap_or(""));
        let mut props = Props::new(what, self.line(n));
        let mut objects = Vec::new();
        for c in n.children().filter(|c| c.is_element()) {
            let tag = c.tag_name().name();
            let line = self.line(c);
            let value = match tag {
                "integer" | "float" | "boolean" | "string" | "rgb" | "spectrum" | "point" | "vector" => {
                    let name = self.req(c, "name")?;
                    let v = self.value(c, tag)?;
                    props.insert(&name, v, line)?;
                    continue;
                }
                "transform" => Value::Transform(Box::new(self.transform(c)?)),
                "ref" | "bsdf" | "emitter" | "film" | "sampler" | "rfilter" | "surface" | "volume" => {
                    objects.push(c);
                    continue;
                }
                "texture" => Value::Texture(Box::new(self.texture(c)?)),
                other => return Err(SceneError::at(line, format!("unsupported element <{other}> in <{}>", props.what))),
            };
            let name = self.req(c, "name")?;
            props.insert(&name, value, line)?;
        }
        Ok((props, objects))
    }

    fn value(&self, c: Node, tag: &str) -> Result<Value, SceneError> {
        let line = self.line(c);
        let bad = |s: &str| SceneError::at(line, format!("<{tag}> value is not valid: '{s}'"));
        let bad_number = |s: &str, e: BadNumber| SceneError::at(line, e.message(|| format!("<{tag}> value is not valid: '{s}'")));
        if tag == "point" || tag == "vector" {
            if self.attr(c, "value")?.is_some() {
                let v = self.numbers(c, "value")?;
                if v.len() != 3 {
                    return Err(SceneError::at(line, format!("<{tag}> needs 3 numbers")));
                }
                return Ok(Value::Vec3([v[0], v[1], v[2]]));
            }
            return Ok(Value::Vec3([
                self.number(c, "x")?.unwrap_or(0.0),
                self.number(c, "y")?.unwrap_or(0.0),
                self.number(c, "z")?.unwrap_or(0.0),
            ]));
        }
        let s = self.req(c, "value")?;
        Ok(match tag {
            "integer" => Value::Int(s.trim().parse().map_err(|_| bad(&s))?),
            "float" => Value::Float(parse_number(&s).map_err(|e| bad_number(&s, e))?),
            "boolean" => match s.trim() {
                "true" => Value::Bool(true),
                "false" => Value::Bool(false),
                _ => return Err(bad(&s)),
            },
            "string" => Value::Str(s),
            "rgb" => {
                let v = parse_numbers(&s).map_err(|e| bad_number(&s, e))?;
                match v.len() {
                    1 => Value::Rgb([v[0]; 3]),
                    3 => Value::Rgb([v[0], v[1], v[2]]),
                    _ => return Err(bad(&s)),
                }
            }
            "spectrum" => {
                let constant = || format!("only constant <spectrum> values are supported, found '{s}'");
                let v = parse_numbers(&s).map_err(|e| SceneError::at(line, e.message(constant)))?;
                if v.len() != 1 {
                    return Err(SceneError::at(line, constant()));
                }
                Value::Float(v[0])
            }
            _ => unreachable!("value() is called for property tags only"),
        })
    }
}
