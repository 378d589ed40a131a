//! Mitsuba's `.vol` grid format, read and written.
//!
//! Layout (little endian): bytes 0–2 `"VOL"`, byte 3 version = 3, i32 encoding
//! (1 = dense float32), i32 xres, yres, zres, i32 channel count, 6 × f32 bounding
//! box (xmin, ymin, zmin, xmax, ymax, zmax), then xres·yres·zres·channels f32
//! values with x fastest: index ((z·yres + y)·xres + x)·channels + channel.
//!
//! Reading validates the whole file before returning anything: a file that is
//! truncated, too long, of another version or encoding, has a non-positive or
//! overflowing resolution, or holds NaN/infinite values is refused with a
//! [`VolError`] saying which; nothing is ever half-read.

use std::fmt;
use std::io::{Read, Write};
use std::path::Path;

use glam::{DAffine3, DVec3};

use crate::aabb::Aabb;
use crate::grid::{GridSdf, Interp};
use crate::surface::ImplicitSurface;

const HEADER: usize = 48;

/// The contents of a `.vol` file.
#[derive(Clone, Debug, PartialEq)]
pub struct VolGrid {
    /// (xres, yres, zres).
    pub res: [usize; 3],
    /// Channels per voxel.
    pub channels: usize,
    /// The bounding box stored in the header (f32 in the file).
    pub bbox: [f32; 6],
    /// Values, x fastest, channels interleaved.
    pub data: Vec<f32>,
}

/// Why a `.vol` file was refused.
#[derive(Debug)]
pub enum VolError {
    /// The underlying read or write failed.
    Io(std::io::Error),
    /// The first three bytes are not "VOL".
    BadMagic,
    /// A version other than 3.
    UnsupportedVersion(u8),
    /// An encoding other than 1 (dense float32).
    UnsupportedEncoding(i32),
    /// A resolution or channel count ≤ 0, or a size that overflows.
    BadDimensions(String),
    /// The file is shorter or longer than its header says.
    WrongSize {
        /// Bytes the header implies.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// A NaN or infinite value at the given flat index.
    NonFinite(usize),
    /// A grid with more than one channel cannot become a `GridSdf`.
    NotScalar(usize),
}

impl fmt::Display for VolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VolError::Io(e) => write!(f, ".vol I/O error: {e}"),
            VolError::BadMagic => write!(f, ".vol: file does not start with \"VOL\""),
            VolError::UnsupportedVersion(v) => write!(f, ".vol: version {v} is not supported (only 3)"),
            VolError::UnsupportedEncoding(e) => write!(f, ".vol: encoding {e} is not supported (only 1 = float32)"),
            VolError::BadDimensions(s) => write!(f, ".vol: bad dimensions: {s}"),
            VolError::WrongSize { expected, found } => {
                write!(f, ".vol: file has {found} bytes but its header implies {expected} (truncated or padded)")
            }
            VolError::NonFinite(i) => write!(f, ".vol: value {i} is NaN or infinite"),
            VolError::NotScalar(c) => write!(f, ".vol: {c} channels, a signed distance grid needs 1"),
        }
    }
}

impl std::error::Error for VolError {}

impl From<std::io::Error> for VolError {
    fn from(e: std::io::Error) -> Self {
        VolError::Io(e)
    }
}

fn i32_at(b: &[u8], o: usize) -> i32 {
    i32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

fn f32_at(b: &[u8], o: usize) -> f32 {
    f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

impl VolGrid {
    /// Parse a whole file held in memory.
    pub fn parse(bytes: &[u8]) -> Result<Self, VolError> {
        if bytes.len() < 4 {
            return Err(VolError::WrongSize { expected: HEADER as u64, found: bytes.len() as u64 });
        }
        if &bytes[0..3] != b"VOL" {
            return Err(VolError::BadMagic);
        }
        if bytes[3] != 3 {
            return Err(VolError::UnsupportedVersion(bytes[3]));
        }
        if bytes.len() < HEADER {
            return Err(VolError::WrongSize { expected: HEADER as u64, found: bytes.len() as u64 });
        }
        let enc = i32_at(bytes, 4);
        if enc != 1 {
            return Err(VolError::UnsupportedEncoding(enc));
        }
        let dims: [i32; 4] = std::array::from_fn(|i| i32_at(bytes, 8 + 4 * i));
        if dims.iter().any(|&d| d <= 0) {
            return Err(VolError::BadDimensions(format!("{dims:?}")));
        }
        let count = dims
            .iter()
            .try_fold(1u64, |acc, &d| acc.checked_mul(d as u64))
            .filter(|&c| c <= (u64::MAX - HEADER as u64) / 4)
            .ok_or_else(|| VolError::BadDimensions(format!("{dims:?} overflows")))?;
        let expected = HEADER as u64 + 4 * count;
        if bytes.len() as u64 != expected {
            return Err(VolError::WrongSize { expected, found: bytes.len() as u64 });
        }
        let bbox = std::array::from_fn(|i| f32_at(bytes, 24 + 4 * i));
        let data: Vec<f32> = bytes[HEADER..].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(VolError::NonFinite(i));
        }
        Ok(Self { res: [dims[0] as usize, dims[1] as usize, dims[2] as usize], channels: dims[3] as usize, bbox, data })
    }

    /// Serialize to bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, VolError> {
        let dims = [self.res[0], self.res[1], self.res[2], self.channels];
        if dims.iter().any(|&d| d == 0 || d > i32::MAX as usize) {
            return Err(VolError::BadDimensions(format!("{dims:?}")));
        }
        let count: usize = dims.iter().product();
        if count != self.data.len() {
            return Err(VolError::BadDimensions(format!("{dims:?} but {} values", self.data.len())));
        }
        if let Some(i) = self.data.iter().position(|v| !v.is_finite()) {
            return Err(VolError::NonFinite(i));
        }
        let mut out = Vec::with_capacity(HEADER + 4 * count);
        out.extend_from_slice(b"VOL");
        out.push(3);
        out.extend_from_slice(&1i32.to_le_bytes());
        for d in dims {
            out.extend_from_slice(&(d as i32).to_le_bytes());
        }
        for v in self.bbox {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in &self.data {
            out.extend_from_slice(&v.to_le_bytes());
        }
        Ok(out)
    }

    /// The header's box as an [`Aabb`].
    pub fn aabb(&self) -> Aabb {
        let b = self.bbox.map(|v| v as f64);
        Aabb::new(DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5]))
    }

    /// A single-channel grid as a [`GridSdf`] placed in the header's box (local
    /// \[0,1\]³ mapped onto it by scale and translation).
    pub fn to_grid(&self, interp: Interp) -> Result<GridSdf, VolError> {
        if self.channels != 1 {
            return Err(VolError::NotScalar(self.channels));
        }
        if self.res.iter().any(|&n| n < 2) {
            return Err(VolError::BadDimensions(format!("{:?}: a grid needs at least 2 values per axis", self.res)));
        }
        let b = self.aabb();
        let size = b.size();
        if !(size.cmpgt(DVec3::ZERO).all() && size.is_finite()) {
            return Err(VolError::BadDimensions(format!("degenerate bounding box {:?}", self.bbox)));
        }
        let to_world = DAffine3::from_translation(b.min) * DAffine3::from_scale(size);
        Ok(GridSdf::new(self.res, self.data.clone(), interp, to_world))
    }

    /// A grid's values with the bounding box of its unit cube in the world (the
    /// `.vol` header can hold only an axis-aligned box: a rotated placement is
    /// refused).
    pub fn from_grid(g: &GridSdf) -> Result<Self, VolError> {
        let m = g.to_world().matrix3;
        if m.x_axis.y != 0.0 || m.x_axis.z != 0.0 || m.y_axis.x != 0.0 || m.y_axis.z != 0.0 || m.z_axis.x != 0.0 || m.z_axis.y != 0.0 {
            return Err(VolError::BadDimensions("grid placement is not scale + translation".into()));
        }
        let b = g.bounding_box();
        Ok(Self {
            res: g.res(),
            channels: 1,
            bbox: [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z].map(|v| v as f32),
            data: g.data().to_vec(),
        })
    }
}

/// Read a `.vol` file (whole file validated before returning).
pub fn read_vol(path: impl AsRef<Path>) -> Result<VolGrid, VolError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)?.read_to_end(&mut bytes)?;
    VolGrid::parse(&bytes)
}

/// Write a `.vol` file (validated before anything is written).
pub fn write_vol(path: impl AsRef<Path>, v: &VolGrid) -> Result<(), VolError> {
    let bytes = v.to_bytes()?;
    let mut f = std::fs::File::create(path)?;
    f.write_all(&bytes)?;
    Ok(())
}
