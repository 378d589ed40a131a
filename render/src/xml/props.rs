//! Typed plugin properties (`<float name=… value=…/>` and friends) with their lines,
//! Mitsuba's "every property must be used" rule, and number parsing.

use std::cell::Cell;

use crate::error::SceneError;
use crate::math::Transform;
use crate::spectrum::Color;
use crate::texture::Texture;

/// A property value as written in the file.
#[derive(Clone, Debug)]
pub(crate) enum Value {
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(String),
    Rgb([f64; 3]),
    /// `point` or `vector`.
    Vec3([f64; 3]),
    Transform(Box<Transform>),
    /// A nested `<texture>`.
    Texture(Box<Texture>),
}

impl Value {
    fn kind(&self) -> &'static str {
        match self {
            Value::Int(_) => "integer",
            Value::Float(_) => "float",
            Value::Bool(_) => "boolean",
            Value::Str(_) => "string",
            Value::Rgb(_) => "rgb",
            Value::Vec3(_) => "point/vector",
            Value::Transform(_) => "transform",
            Value::Texture(_) => "texture",
        }
    }
}

#[derive(Debug)]
struct Prop {
    name: String,
    value: Value,
    line: u32,
    used: Cell<bool>,
}

/// The properties of one plugin element.
#[derive(Debug)]
pub(crate) struct Props {
    /// e.g. `bsdf type="diffuse"` (for messages).
    pub what: String,
    /// Line of the plugin element.
    pub line: u32,
    list: Vec<Prop>,
}

/// Why a number in the file was refused.
#[derive(Debug)]
pub(crate) enum BadNumber {
    /// Not a number at all.
    Syntax,
    /// Parsed, but NaN or infinite: Rust's parser takes "nan", "inf" and overflowing
    /// literals such as "1e400", and no scene quantity may be non-finite.
    NonFinite(String),
}

impl BadNumber {
    /// The message for a refused value: `syntax` when it is not a number, else the
    /// offending token.
    pub fn message(&self, syntax: impl FnOnce() -> String) -> String {
        match self {
            BadNumber::Syntax => syntax(),
            BadNumber::NonFinite(t) => format!("'{t}' is not a finite number"),
        }
    }
}

/// Parse one finite number.
pub(crate) fn parse_number(t: &str) -> Result<f64, BadNumber> {
    let t = t.trim();
    let v = t.parse::<f64>().map_err(|_| BadNumber::Syntax)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(BadNumber::NonFinite(t.to_string()))
    }
}

/// Parse a list of finite numbers separated by commas and/or whitespace.
pub(crate) fn parse_numbers(s: &str) -> Result<Vec<f64>, BadNumber> {
    s.split(|c: char| c == ',' || c.is_whitespace()).filter(|t| !t.is_empty()).map(parse_number).collect()
}

impl Props {
    pub fn new(what: String, line: u32) -> Self {
        Props { what, line, list: Vec::new() }
    }

    pub fn insert(&mut self, name: &str, value: Value, line: u32) -> Result<(), SceneError> {
        if self.list.iter().any(|p| p.name == name) {
            return Err(SceneError::at(line, format!("property '{name}' of <{}> is given twice", self.what)));
        }
        self.list.push(Prop { name: name.to_string(), value, line, used: Cell::new(false) });
        Ok(())
    }

    fn get(&self, name: &str) -> Option<&Prop> {
        let p = self.list.iter().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p)
    }

    /// Whether the property is present (marks it used).
    pub fn has(&self, name: &str) -> bool {
        self.get(name).is_some()
    }

    fn type_error(&self, p: &Prop, want: &str) -> SceneError {
        SceneError::at(p.line, format!("property '{}' of <{}> must be {want}, found {}", p.name, self.what, p.value.kind()))
    }

    /// A float (an integer is accepted).
    pub fn float(&self, name: &str, default: f64) -> Result<f64, SceneError> {
        match self.get(name) {
            None => Ok(default),
            Some(p) => match p.value {
                Value::Float(v) => Ok(v),
                Value::Int(v) => Ok(v as f64),
                _ => Err(self.type_error(p, "a float")),
            },
        }
    }

    /// A positive float.
    pub fn positive(&self, name: &str, default: f64) -> Result<f64, SceneError> {
        let v = self.float(name, default)?;
        if !(v > 0.0 && v.is_finite()) {
            let line = self.list.iter().find(|p| p.name == name).map_or(self.line, |p| p.line);
            return Err(SceneError::at(line, format!("property '{name}' of <{}> must be positive, got {v}", self.what)));
        }
        Ok(v)
    }

    /// An integer.
    pub fn int(&self, name: &str, default: i64) -> Result<i64, SceneError> {
        match self.get(name) {
            None => Ok(default),
            Some(p) => match p.value {
                Value::Int(v) => Ok(v),
                _ => Err(self.type_error(p, "an integer")),
            },
        }
    }

    /// A boolean.
    pub fn bool(&self, name: &str, default: bool) -> Result<bool, SceneError> {
        match self.get(name) {
            None => Ok(default),
            Some(p) => match p.value {
                Value::Bool(v) => Ok(v),
                _ => Err(self.type_error(p, "a boolean")),
            },
        }
    }

    /// A string, with its line.
    pub fn string(&self, name: &str) -> Result<Option<(String, u32)>, SceneError> {
        match self.get(name) {
            None => Ok(None),
            Some(p) => match &p.value {
                Value::Str(s) => Ok(Some((s.clone(), p.line))),
                _ => Err(self.type_error(p, "a string")),
            },
        }
    }

    /// Whether the property is present and a string (does not mark it used).
    pub fn is_string(&self, name: &str) -> bool {
        self.list.iter().any(|p| p.name == name && matches!(p.value, Value::Str(_)))
    }

    /// A string property that must be one of `options` (name → value).
    pub fn choice<T: Copy>(&self, name: &str, options: &[(&str, T)]) -> Result<Option<T>, SceneError> {
        let Some((s, line)) = self.string(name)? else { return Ok(None) };
        match options.iter().find(|(k, _)| *k == s) {
            Some((_, v)) => Ok(Some(*v)),
            None => {
                let names: Vec<&str> = options.iter().map(|(k, _)| *k).collect();
                Err(SceneError::at(line, format!("unknown {name} '{s}' ({})", names.join(", "))))
            }
        }
    }

    /// A colour: `rgb`, or a float/`spectrum` constant for all channels.
    pub fn color(&self, name: &str, default: Color) -> Result<Color, SceneError> {
        match self.get(name) {
            None => Ok(default),
            Some(p) => match p.value {
                Value::Rgb(c) => Ok(Color::new(c[0], c[1], c[2])),
                Value::Float(v) => Ok(Color::splat(v)),
                Value::Int(v) => Ok(Color::splat(v as f64)),
                _ => Err(self.type_error(p, "an rgb or float value")),
            },
        }
    }

    /// A colour that may be a nested `<texture>` (constant colours give
    /// [`Texture::Constant`]).
    pub fn texture(&self, name: &str, default: Color) -> Result<Texture, SceneError> {
        if let Some(Prop { value: Value::Texture(t), .. }) = self.list.iter().find(|p| p.name == name) {
            self.get(name);
            return Ok((**t).clone());
        }
        Ok(Texture::Constant(self.color(name, default)?))
    }

    /// A point or vector.
    pub fn vec3(&self, name: &str, default: [f64; 3]) -> Result<[f64; 3], SceneError> {
        match self.get(name) {
            None => Ok(default),
            Some(p) => match p.value {
                Value::Vec3(v) => Ok(v),
                _ => Err(self.type_error(p, "a point or vector")),
            },
        }
    }

    /// A transform (identity by default).
    pub fn transform(&self, name: &str) -> Result<Transform, SceneError> {
        match self.get(name) {
            None => Ok(Transform::IDENTITY),
            Some(p) => match p.value {
                Value::Transform(ref t) => Ok(**t),
                _ => Err(self.type_error(p, "a transform")),
            },
        }
    }

    /// Line of a property (or of the plugin when absent).
    pub fn line_of(&self, name: &str) -> u32 {
        self.list.iter().find(|p| p.name == name).map_or(self.line, |p| p.line)
    }

    /// Refuse properties the plugin never read (Mitsuba does the same: a typo in a
    /// property name would otherwise silently render with the default).
    pub fn finish(&self) -> Result<(), SceneError> {
        match self.list.iter().find(|p| !p.used.get()) {
            Some(p) => Err(SceneError::at(p.line, format!("unused property '{}' in <{}>", p.name, self.what))),
            None => Ok(()),
        }
    }
}
