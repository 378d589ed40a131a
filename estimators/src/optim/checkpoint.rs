//! Checkpoints: everything an optimization needs to resume exactly where it stopped.
//!
//! Format (little-endian): magic `ISOPATH-CKPT`, version u32, iteration u64, seed u64,
//! Adam step u64, resolution 3 × u32, placement 12 × f64 (column-major 3×3 then
//! translation), value count u64, loss count u64, then grid values, Adam m and v (f32
//! each), the loss history (f64); from version 2 the albedo grid optimized with the shape
//! (resolution 3 × u32, all 0 when there is none, its Adam step u64, then its 3 values per
//! voxel, Adam m and v, f32 each); and an FNV-1a 64 checksum of everything before it.
//! Version 1 files (no albedo) are still read.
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
    /// The albedo grid optimized with the shape, if any.
    pub albedo: Option<AlbedoState>,
}

/// The state of an albedo grid optimized jointly with the shape.
#[derive(Clone, Debug, PartialEq)]
pub struct AlbedoState {
    /// Voxels per axis.
    pub res: [usize; 3],
    /// Values, 3 per voxel (R, G, B), x fastest.
    pub values: Vec<f32>,
    /// Adam first moments.
    pub adam_m: Vec<f32>,
    /// Adam second moments.
    pub adam_v: Vec<f32>,
    /// Adam step count.
    pub adam_step: u64,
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
        let (res, step) = self.albedo.as_ref().map_or(([0; 3], 0), |a| (a.res, a.adam_step));
        for r in res {
            b.extend_from_slice(&(r as u32).to_le_bytes());
        }
        b.extend_from_slice(&step.to_le_bytes());
        if let Some(a) = &self.albedo {
            let m = 3 * a.res.iter().product::<usize>();
            assert!(a.values.len() == m && a.adam_m.len() == m && a.adam_v.len() == m, "checkpoint: albedo length mismatch");
            for arr in [&a.values, &a.adam_m, &a.adam_v] {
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
        let fits = if version == 1 { body.len() - r.at == grid_bytes } else { body.len() - r.at >= grid_bytes + 20 };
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
        let albedo = if version == 1 {
            None
        } else {
            let ares = [r.u32().unwrap() as usize, r.u32().unwrap() as usize, r.u32().unwrap() as usize];
            let astep = r.u64().unwrap();
            let m = ares.iter().try_fold(3usize, |a, &x| a.checked_mul(x)).ok_or_else(|| bad("sizes overflow"))?;
            if body.len() - r.at != m.checked_mul(12).ok_or_else(|| bad("sizes overflow"))? {
                return Err(bad("albedo payload size does not match its header"));
            }
            if m == 0 {
                None
            } else {
                let (values, adam_m, adam_v) = (r.f32s(m), r.f32s(m), r.f32s(m));
                if values.iter().any(|v| !v.is_finite()) {
                    return Err(bad("non-finite albedo value"));
                }
                Some(AlbedoState { res: ares, values, adam_m, adam_v, adam_step: astep })
            }
        };
        Ok(Checkpoint { iteration, seed, res, placement, values, adam_m, adam_v, adam_step, losses, albedo })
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
            albedo: None,
        }
    }

    #[test]
    fn an_albedo_grid_round_trips() {
        let dir = std::env::temp_dir().join(format!("isopath-ckpt-albedo-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("state.ckpt");
        let m = 3 * 8;
        let c = Checkpoint {
            albedo: Some(AlbedoState {
                res: [2, 2, 2],
                values: (0..m).map(|i| i as f32 / m as f32).collect(),
                adam_m: vec![0.01; m],
                adam_v: vec![1e-4; m],
                adam_step: 5,
            }),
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
