//! Checkpoints: everything an optimization needs to resume exactly where it stopped.
//!
//! Format (little-endian): magic `ISOPATH-CKPT`, version u32, iteration u64, seed u64,
//! Adam step u64, resolution 3 × u32, placement 12 × f64 (column-major 3×3 then
//! translation), value count u64, loss count u64, then grid values, Adam m and v (f32
//! each), the loss history (f64); from version 2 the parameter groups optimized with the
//! shape (count u32, then per group: kind u32 — 1 albedo grid, 2 environment map, 3 a
//! named appearance parameter —,
//! dimensions 3 × u32, Adam step u64, value count u64, then its values, Adam m and v, f32
//! each); and an FNV-1a 64 checksum of everything before it. Version 1 files (no groups)
//! are still read.
//!
//! Writing goes to a temporary file in the same folder, synced, then renamed over the
//! target: an interruption leaves either the old checkpoint or the new one, never half
//! of one. Reading refuses a file whose magic, version, sizes or checksum are wrong.

use std::fs::{self, File};
use std::io::{self, Read, Write};
use std::path::Path;

const MAGIC: &[u8; 12] = b"ISOPATH-CKPT";
const VERSION: u32 = 2;

/// The state of an optimization.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Iterations completed.
    pub iteration: u64,
    /// Base seed of the random streams (streams are keyed by iteration, so resuming
    /// reproduces the uninterrupted run).
    pub seed: u64,
    /// Grid resolution.
    pub res: [usize; 3],
    /// Grid placement: 3×3 matrix (column-major) then translation.
    pub placement: [f64; 12],
    /// Grid values.
    pub values: Vec<f32>,
    /// Adam first moments.
    pub adam_m: Vec<f32>,
    /// Adam second moments.
    pub adam_v: Vec<f32>,
    /// Adam step count.
    pub adam_step: u64,
    /// Loss per completed iteration.
    pub losses: Vec<f64>,
    /// The parameter groups optimized with the shape (albedo grid, environment map).
    pub groups: Vec<GroupState>,
}

/// What a parameter group optimized with the shape is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GroupKind {
    /// A volumetric albedo (dimensions: voxels per axis).
    Albedo,
    /// An environment map's texels (dimensions: width, height, 1).
    Environment,
    /// A named appearance parameter (dimensions: its index among the job's groups, its
    /// value count, 1).
    Param,
}

impl GroupKind {
    fn tag(self) -> u32 {
        match self {
            GroupKind::Albedo => 1,
            GroupKind::Environment => 2,
            GroupKind::Param => 3,
        }
    }

    fn from_tag(t: u32) -> Option<GroupKind> {
        match t {
            1 => Some(GroupKind::Albedo),
            2 => Some(GroupKind::Environment),
            3 => Some(GroupKind::Param),
            _ => None,
        }
    }
}

/// The state of one parameter group optimized jointly with the shape.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupState {
    /// What the group is.
    pub kind: GroupKind,
    /// Its dimensions (voxels per axis; or width, height, 1).
    pub dims: [usize; 3],
    /// Values, 3 per voxel or texel (R, G, B), x fastest.
    pub values: Vec<f32>,
    /// Adam first moments.
    pub adam_m: Vec<f32>,
    /// Adam second moments.
    pub adam_v: Vec<f32>,
    /// Adam step count.
    pub adam_step: u64,
}

impl Checkpoint {
    /// The state of the group of kind `kind`, if the checkpoint has one.
    pub fn group(&self, kind: GroupKind) -> Option<&GroupState> {
        self.groups.iter().find(|g| g.kind == kind)
    }
}

/// Why a checkpoint could not be read.
#[derive(Debug)]
pub enum CheckpointError {
    /// The file could not be read.
    Io(io::Error),
    /// Not a checkpoint, or a damaged one; the message says what is wrong.
    Corrupt(String),
}

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckpointError::Io(e) => write!(f, "cannot read checkpoint: {e}"),
            CheckpointError::Corrupt(m) => write!(f, "corrupt checkpoint: {m}"),
        }
    }
}

impl std::error::Error for CheckpointError {}

impl From<io::Error> for CheckpointError {
    fn from(e: io::Error) -> Self {
        CheckpointError::Io(e)
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

impl Checkpoint {
    fn encode(&self) -> Vec<u8> {
        let n = self.values.len();
        assert!(self.adam_m.len() == n && self.adam_v.len() == n, "checkpoint: moment length mismatch");
        assert_eq!(n, self.res.iter().product::<usize>(), "checkpoint: values do not match the resolution");
        let mut b = Vec::with_capacity(128 + 12 * n + 8 * self.losses.len());
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        for x in [self.iteration, self.seed, self.adam_step] {
            b.extend_from_slice(&x.to_le_bytes());
        }
        for r in self.res {
            b.extend_from_slice(&(r as u32).to_le_bytes());
        }
        for x in self.placement {
            b.extend_from_slice(&x.to_le_bytes());
        }
        b.extend_from_slice(&(n as u64).to_le_bytes());
        b.extend_from_slice(&(self.losses.len() as u64).to_le_bytes());
        for arr in [&self.values, &self.adam_m, &self.adam_v] {
            for x in arr.iter() {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        for x in &self.losses {
            b.extend_from_slice(&x.to_le_bytes());
        }
        b.extend_from_slice(&(self.groups.len() as u32).to_le_bytes());
        for g in &self.groups {
            let m = g.values.len();
            assert!(g.adam_m.len() == m && g.adam_v.len() == m, "checkpoint: group moment length mismatch");
            b.extend_from_slice(&g.kind.tag().to_le_bytes());
            for d in g.dims {
                b.extend_from_slice(&(d as u32).to_le_bytes());
            }
            b.extend_from_slice(&g.adam_step.to_le_bytes());
            b.extend_from_slice(&(m as u64).to_le_bytes());
            for arr in [&g.values, &g.adam_m, &g.adam_v] {
                for x in arr.iter() {
                    b.extend_from_slice(&x.to_le_bytes());
                }
            }
        }
        let sum = fnv1a(&b);
        b.extend_from_slice(&sum.to_le_bytes());
        b
    }

    /// Write atomically to `path` (temporary file, sync, rename).
    pub fn save(&self, path: &Path) -> io::Result<()> {
        let tmp = path.with_extension("ckpt.partial");
        {
            let mut f = File::create(&tmp)?;
            f.write_all(&self.encode())?;
            f.sync_all()?;
        }
        fs::rename(&tmp, path)
    }

    /// Read and verify a checkpoint.
    pub fn load(path: &Path) -> Result<Checkpoint, CheckpointError> {
        let mut bytes = Vec::new();
        File::open(path)?.read_to_end(&mut bytes)?;
        Self::decode(&bytes)
    }

    fn decode(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
        let bad = |m: &str| CheckpointError::Corrupt(m.to_string());
        if bytes.len() < MAGIC.len() + 4 || &bytes[..MAGIC.len()] != MAGIC {
            return Err(bad("not an isopath checkpoint (wrong magic)"));
        }
        if bytes.len() < 8 + MAGIC.len() {
            return Err(bad("truncated"));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let mut r = Reader { b: body, at: MAGIC.len() };
        let version = r.u32().ok_or_else(|| bad("truncated header"))?;
        if version == 0 || version > VERSION {
            return Err(CheckpointError::Corrupt(format!("unsupported version {version} (this build reads 1 to {VERSION})")));
        }
        if fnv1a(body) != u64::from_le_bytes(tail.try_into().unwrap()) {
            return Err(bad("checksum mismatch (the file is damaged or truncated)"));
        }
        let header = (|| {
            let (iteration, seed, adam_step) = (r.u64()?, r.u64()?, r.u64()?);
            let res = [r.u32()? as usize, r.u32()? as usize, r.u32()? as usize];
            let mut placement = [0.0; 12];
            for p in placement.iter_mut() {
                *p = r.f64()?;
            }
            Some((iteration, seed, adam_step, res, placement, r.u64()? as usize, r.u64()? as usize))
        })();
        let (iteration, seed, adam_step, res, placement, n, nl) = header.ok_or_else(|| bad("truncated header"))?;
        if n != res.iter().product::<usize>() {
            return Err(bad("value count does not match the resolution"));
        }
        let grid_bytes = n.checked_mul(12).and_then(|x| x.checked_add(nl.checked_mul(8)?)).ok_or_else(|| bad("sizes overflow"))?;
        let fits = if version == 1 { body.len() - r.at == grid_bytes } else { body.len() - r.at >= grid_bytes + 4 };
        if !fits {
            return Err(bad("payload size does not match the header"));
        }
        let values = r.f32s(n);
        let adam_m = r.f32s(n);
        let adam_v = r.f32s(n);
        let losses = (0..nl).map(|_| r.f64().unwrap()).collect();
        if values.iter().any(|v| !v.is_finite()) {
            return Err(bad("non-finite grid value"));
        }
        let mut groups = Vec::new();
        if version >= 2 {
            let count = r.u32().ok_or_else(|| bad("truncated group count"))?;
            for _ in 0..count {
                let head = (|| Some((r.u32()?, [r.u32()? as usize, r.u32()? as usize, r.u32()? as usize], r.u64()?, r.u64()? as usize)))();
                let (tag, dims, step, m) = head.ok_or_else(|| bad("truncated group header"))?;
                let kind = GroupKind::from_tag(tag).ok_or_else(|| bad("unknown parameter group"))?;
                if m.checked_mul(12).is_none_or(|bytes| body.len() - r.at < bytes) {
                    return Err(bad("group payload size does not match its header"));
                }
                let (values, adam_m, adam_v) = (r.f32s(m), r.f32s(m), r.f32s(m));
                if values.iter().any(|v| !v.is_finite()) {
                    return Err(bad("non-finite value in a parameter group"));
                }
                groups.push(GroupState { kind, dims, values, adam_m, adam_v, adam_step: step });
            }
            if r.at != body.len() {
                return Err(bad("payload size does not match the header"));
            }
        }
        Ok(Checkpoint { iteration, seed, res, placement, values, adam_m, adam_v, adam_step, losses, groups })
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let s = self.b.get(self.at..self.at + N)?;
        self.at += N;
        s.try_into().ok()
    }
    fn u32(&mut self) -> Option<u32> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Option<u64> {
        self.take().map(u64::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.take().map(f64::from_le_bytes)
    }
    fn f32s(&mut self, n: usize) -> Vec<f32> {
        (0..n).map(|_| f32::from_le_bytes(self.take().unwrap())).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        let n = 2 * 3 * 4;
        Checkpoint {
            iteration: 17,
            seed: 99,
            res: [2, 3, 4],
            placement: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -0.5, -0.5, -0.5],
            values: (0..n).map(|i| i as f32 * 0.1 - 1.0).collect(),
            adam_m: (0..n).map(|i| i as f32 * 1e-3).collect(),
            adam_v: (0..n).map(|i| i as f32 * 1e-6).collect(),
            adam_step: 17,
            losses: vec![1.0, 0.5, 0.25],
            groups: Vec::new(),
        }
    }

    #[test]
    fn parameter_groups_round_trip() {
        let dir = std::env::temp_dir().join(format!("isopath-ckpt-albedo-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("state.ckpt");
        let m = 3 * 8;
        let c = Checkpoint {
            groups: vec![
                GroupState {
                    kind: GroupKind::Albedo,
                    dims: [2, 2, 2],
                    values: (0..m).map(|i| i as f32 / m as f32).collect(),
                    adam_m: vec![0.01; m],
                    adam_v: vec![1e-4; m],
                    adam_step: 5,
                },
                GroupState {
                    kind: GroupKind::Environment,
                    dims: [4, 2, 1],
                    values: vec![0.5; m],
                    adam_m: vec![0.0; m],
                    adam_v: vec![0.0; m],
                    adam_step: 5,
                },
            ],
            ..sample()
        };
        c.save(&path).unwrap();
        assert_eq!(Checkpoint::load(&path).unwrap(), c);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn round_trips_and_refuses_damage() {
        let dir = std::env::temp_dir().join(format!("isopath-ckpt-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("state.ckpt");
        let c = sample();
        c.save(&path).unwrap();
        assert_eq!(Checkpoint::load(&path).unwrap(), c);
        let bytes = fs::read(&path).unwrap();
        for (name, damaged) in [
            ("truncated", bytes[..bytes.len() - 9].to_vec()),
            ("flipped bit", {
                let mut b = bytes.clone();
                b[60] ^= 4;
                b
            }),
            ("wrong magic", {
                let mut b = bytes.clone();
                b[0] = b'X';
                b
            }),
        ] {
            fs::write(&path, &damaged).unwrap();
            let err = Checkpoint::load(&path).unwrap_err();
            assert!(matches!(err, CheckpointError::Corrupt(_)), "{name}: {err}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }
}
