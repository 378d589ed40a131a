//! Stanford PLY files (Mitsuba's `ply` shape): `ascii`, `binary_little_endian` and
//! `binary_big_endian`; element `vertex` with `x y z`, optional `nx ny nz` and texture
//! coordinates (`u v`, `s t` or `texture_u texture_v`), element `face` with a
//! `vertex_indices` (or `vertex_index`) list, polygons fanned into triangles. Other
//! elements and properties are skipped. A truncated or malformed file is refused whole.

use std::path::Path;

use glam::{DVec2, DVec3};

use super::MeshData;

/// Most elements of one kind accepted (a typo'd header, not a mesh, beyond it).
const MAX_COUNT: usize = 1 << 31;

/// Read `path`.
pub fn read_ply(path: &Path) -> Result<MeshData, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    parse_ply(&bytes)
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Result<Scalar, String> {
        Ok(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return Err(format!("unknown property type '{s}'")),
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

struct Property {
    name: String,
    /// Count type of a list property.
    list: Option<Scalar>,
    ty: Scalar,
}

struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Binary { little: bool },
}

/// Values of one element's records, read one scalar at a time.
trait Source {
    fn scalar(&mut self, ty: Scalar) -> Result<f64, String>;
}

struct Ascii<'a> {
    tokens: std::str::SplitAsciiWhitespace<'a>,
}

impl Source for Ascii<'_> {
    fn scalar(&mut self, ty: Scalar) -> Result<f64, String> {
        let tok = self.tokens.next().ok_or("the file ends before the data the header announces (truncated)")?;
        let v: f64 = tok.parse().map_err(|_| format!("'{tok}' is not a number"))?;
        if !matches!(ty, Scalar::F32 | Scalar::F64) && v.fract() != 0.0 {
            return Err(format!("'{tok}' is not an integer"));
        }
        Ok(v)
    }
}

struct Binary<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl Source for Binary<'_> {
    fn scalar(&mut self, ty: Scalar) -> Result<f64, String> {
        let n = ty.size();
        let b = self.data.get(self.pos..self.pos + n).ok_or("the file ends before the data the header announces (truncated)")?;
        self.pos += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if !self.little {
            a[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => a[0] as i8 as f64,
            Scalar::U8 => a[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }
}

/// Parse a whole PLY file held in memory.
pub fn parse_ply(bytes: &[u8]) -> Result<MeshData, String> {
    let (format, elements, body) = header(bytes)?;
    match format {
        Format::Ascii => {
            let text = std::str::from_utf8(&bytes[body..]).map_err(|_| "ascii PLY data is not text")?;
            let mut src = Ascii { tokens: text.split_ascii_whitespace() };
            let mesh = body_of(&elements, &mut src)?;
            if src.tokens.next().is_some() {
                return Err("more data than the header announces".into());
            }
            Ok(mesh)
        }
        Format::Binary { little } => {
            let mut src = Binary { data: bytes, pos: body, little };
            let mesh = body_of(&elements, &mut src)?;
            if src.pos != bytes.len() {
                return Err(format!("{} bytes after the data the header announces", bytes.len() - src.pos));
            }
            Ok(mesh)
        }
    }
}

/// The header: format, elements, and where the data starts.
fn header(bytes: &[u8]) -> Result<(Format, Vec<Element>, usize), String> {
    const END: &[u8] = b"end_header";
    let at = bytes.windows(END.len()).position(|w| w == END).ok_or("not a PLY file (no end_header)")?;
    let mut body = at + END.len();
    // The header line ends with "\n" or "\r\n".
    if bytes.get(body) == Some(&b'\r') {
        body += 1;
    }
    if bytes.get(body) != Some(&b'\n') {
        return Err("end_header is not followed by a line break".into());
    }
    body += 1;
    let text = std::str::from_utf8(&bytes[..at]).map_err(|_| "the PLY header is not text")?;
    let mut lines = text.lines().map(str::trim);
    if lines.next() != Some("ply") {
        return Err("not a PLY file (it does not start with 'ply')".into());
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in lines.enumerate() {
        let line_no = i + 2;
        let w: Vec<&str> = line.split_ascii_whitespace().collect();
        let bad = |what: &str| format!("header line {line_no}: {what}: '{line}'");
        match w.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                format = Some(match w.get(1).copied() {
                    Some("ascii") => Format::Ascii,
                    Some("binary_little_endian") => Format::Binary { little: true },
                    Some("binary_big_endian") => Format::Binary { little: false },
                    _ => return Err(bad("unknown format")),
                });
            }
            Some("element") => {
                let (Some(name), Some(count), None) = (w.get(1), w.get(2), w.get(3)) else {
                    return Err(bad("expected 'element NAME COUNT'"));
                };
                let count: usize = count.parse().ok().filter(|&c| c <= MAX_COUNT).ok_or_else(|| bad("bad element count"))?;
                elements.push(Element { name: name.to_string(), count, props: Vec::new() });
            }
            Some("property") => {
                let e = elements.last_mut().ok_or_else(|| bad("property before any element"))?;
                let p = match w[1..] {
                    ["list", c, t, name] => Property {
                        name: name.into(),
                        list: Some(Scalar::parse(c).map_err(|m| bad(&m))?),
                        ty: Scalar::parse(t).map_err(|m| bad(&m))?,
                    },
                    [t, name] => Property { name: name.into(), list: None, ty: Scalar::parse(t).map_err(|m| bad(&m))? },
                    _ => return Err(bad("expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'")),
                };
                e.props.push(p);
            }
            Some(_) => return Err(bad("unknown header keyword")),
        }
    }
    let format = format.ok_or("the PLY header has no 'format' line")?;
    Ok((format, elements, body))
}

/// Indices of the vertex properties a mesh uses.
struct VertexLayout {
    pos: [usize; 3],
    normal: Option<[usize; 3]>,
    uv: Option<[usize; 2]>,
}

fn vertex_layout(e: &Element) -> Result<VertexLayout, String> {
    let find = |name: &str| e.props.iter().position(|p| p.name == name && p.list.is_none());
    let all = |names: &[&str]| names.iter().map(|n| find(n)).collect::<Option<Vec<usize>>>();
    let pos = all(&["x", "y", "z"]).ok_or("element 'vertex' needs properties x, y, z")?;
    let normal = all(&["nx", "ny", "nz"]).map(|v| [v[0], v[1], v[2]]);
    let uv = [["u", "v"], ["s", "t"], ["texture_u", "texture_v"]].iter().find_map(|n| all(n)).map(|v| [v[0], v[1]]);
    Ok(VertexLayout { pos: [pos[0], pos[1], pos[2]], normal, uv })
}

fn body_of(elements: &[Element], src: &mut dyn Source) -> Result<MeshData, String> {
    let mut mesh = MeshData::default();
    let mut seen_vertex = false;
    let mut record = Vec::new();
    for e in elements {
        match e.name.as_str() {
            "vertex" => {
                let layout = vertex_layout(e)?;
                seen_vertex = true;
                mesh.positions.reserve(e.count.min(1 << 24));
                for _ in 0..e.count {
                    read_record(e, src, &mut record, None)?;
                    let v3 = |i: [usize; 3]| DVec3::new(record[i[0]], record[i[1]], record[i[2]]);
                    mesh.positions.push(v3(layout.pos));
                    if let Some(n) = layout.normal {
                        mesh.normals.push(v3(n));
                    }
                    if let Some(t) = layout.uv {
                        mesh.uvs.push(DVec2::new(record[t[0]], record[t[1]]));
                    }
                }
            }
            "face" => {
                let list = e
                    .props
                    .iter()
                    .position(|p| p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index"))
                    .ok_or("element 'face' needs a list property vertex_indices")?;
                let mut poly = Vec::new();
                for _ in 0..e.count {
                    poly.clear();
                    read_record(e, src, &mut record, Some((list, &mut poly)))?;
                    if poly.len() < 3 {
                        return Err(format!("a face has {} vertices (at least 3 needed)", poly.len()));
                    }
                    for k in 1..poly.len() - 1 {
                        mesh.triangles.push([poly[0], poly[k], poly[k + 1]]);
                    }
                }
            }
            _ => {
                for _ in 0..e.count {
                    read_record(e, src, &mut record, None)?;
                }
            }
        }
    }
    if !seen_vertex {
        return Err("the file has no 'vertex' element".into());
    }
    Ok(mesh)
}

/// Read one record of `e`: scalar properties into `out` (lists as NaN), the list at
/// index `keep.0` (vertex indices) into `keep.1`.
fn read_record(e: &Element, src: &mut dyn Source, out: &mut Vec<f64>, mut keep: Option<(usize, &mut Vec<u32>)>) -> Result<(), String> {
    out.clear();
    for (i, p) in e.props.iter().enumerate() {
        match p.list {
            None => out.push(src.scalar(p.ty)?),
            Some(ct) => {
                let n = src.scalar(ct)?;
                if !(0.0..=1e6).contains(&n) {
                    return Err(format!("list '{}' has a bad length {n}", p.name));
                }
                for _ in 0..n as usize {
                    let v = src.scalar(p.ty)?;
                    if let Some((k, ref mut idx)) = keep {
                        if k == i {
                            if !(0.0..=u32::MAX as f64).contains(&v) {
                                return Err(format!("vertex index {v} is out of range"));
                            }
                            idx.push(v as u32);
                        }
                    }
                }
                out.push(f64::NAN);
            }
        }
    }
    Ok(())
}
