//! The processes an optimization runs on: one, or with the `mpi` feature, every rank of
//! `mpirun -n N` (MPI through the `mpi` crate over the system's MPICH or Open MPI).
//!
//! Each rank computes the views of an iteration's batch that fall to it (position k to
//! rank k mod N) and broadcasts each view's gradient from its owner, in batch order, so
//! that every rank holds every view's gradient and takes the identical step
//! ([`isopath_estimators::optim::share`]). A view's gradient travels dense (every value,
//! f64) or as the 1024-value spans that hold a non-zero entry, whichever is smaller; the
//! decoded values are the same either way. Rank 0 alone writes outputs.

use isopath_estimators::optim::{ViewGradient, ViewShare};

/// Values per span of the sparse encoding.
pub const SPAN: usize = 1024;

/// Bytes moved by the gradient exchange so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Traffic {
    /// Payload bytes actually broadcast (the smaller encoding of each view).
    pub sent: u64,
    /// What the dense encoding of the same views would have been.
    pub dense: u64,
    /// Views exchanged.
    pub views: u64,
}

/// The encoding of one view's result: a header (loss, rejected, kind, length), then the
/// values densely or as (span index, span values) pairs.
pub fn encode(g: &ViewGradient) -> Vec<u8> {
    let n = g.gradient.len();
    let spans: Vec<usize> =
        (0..n.div_ceil(SPAN)).filter(|&s| g.gradient[s * SPAN..((s + 1) * SPAN).min(n)].iter().any(|v| *v != 0.0)).collect();
    let sparse_bytes = spans.iter().map(|&s| 8 + 8 * (((s + 1) * SPAN).min(n) - s * SPAN)).sum::<usize>();
    let sparse = sparse_bytes < 8 * n;
    let mut out = Vec::with_capacity(32 + if sparse { sparse_bytes } else { 8 * n });
    out.extend(g.loss.to_le_bytes());
    out.extend(g.rejected.to_le_bytes());
    out.extend((sparse as u64).to_le_bytes());
    out.extend((n as u64).to_le_bytes());
    if sparse {
        for s in spans {
            out.extend((s as u64).to_le_bytes());
            for v in &g.gradient[s * SPAN..((s + 1) * SPAN).min(n)] {
                out.extend(v.to_le_bytes());
            }
        }
    } else {
        for v in &g.gradient {
            out.extend(v.to_le_bytes());
        }
    }
    out
}

/// The inverse of [`encode`]; an error for a truncated or inconsistent message.
pub fn decode(bytes: &[u8]) -> Result<ViewGradient, String> {
    let word = |i: usize| -> Result<[u8; 8], String> {
        bytes.get(8 * i..8 * i + 8).map(|b| b.try_into().expect("8 bytes")).ok_or_else(|| "truncated gradient message".to_string())
    };
    let loss = f64::from_le_bytes(word(0)?);
    let rejected = u64::from_le_bytes(word(1)?);
    let sparse = u64::from_le_bytes(word(2)?) != 0;
    let n = u64::from_le_bytes(word(3)?) as usize;
    let mut gradient = vec![0.0f64; n];
    let mut i = 4;
    if sparse {
        while 8 * i < bytes.len() {
            let s = u64::from_le_bytes(word(i)?) as usize;
            i += 1;
            if s * SPAN >= n {
                return Err(format!("span {s} outside a gradient of {n} values"));
            }
            for slot in &mut gradient[s * SPAN..((s + 1) * SPAN).min(n)] {
                *slot = f64::from_le_bytes(word(i)?);
                i += 1;
            }
        }
    } else {
        for slot in &mut gradient {
            *slot = f64::from_le_bytes(word(i)?);
            i += 1;
        }
    }
    if 8 * i != bytes.len() {
        return Err("gradient message of the wrong length".into());
    }
    Ok(ViewGradient { loss, gradient, rejected })
}

/// The processes of this run.
pub struct Cluster {
    rank: usize,
    size: usize,
    traffic: std::cell::Cell<Traffic>,
    #[cfg(feature = "mpi")]
    mpi: Option<(mpi::environment::Universe, mpi::topology::SimpleCommunicator)>,
}

impl Cluster {
    /// This process alone.
    pub fn single() -> Cluster {
        Cluster {
            rank: 0,
            size: 1,
            traffic: Default::default(),
            #[cfg(feature = "mpi")]
            mpi: None,
        }
    }

    /// With the `mpi` feature, MPI's world (one rank when not started by `mpirun`);
    /// without it, this process alone.
    pub fn start() -> Cluster {
        #[cfg(feature = "mpi")]
        {
            use mpi::traits::Communicator;
            if let Some(universe) = mpi::initialize() {
                let world = universe.world();
                let (rank, size) = (world.rank() as usize, world.size() as usize);
                return Cluster { rank, size, traffic: Default::default(), mpi: Some((universe, world)) };
            }
        }
        Cluster::single()
    }

    /// This process's rank.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// Number of processes.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Whether this process writes the outputs (rank 0).
    pub fn is_root(&self) -> bool {
        self.rank == 0
    }

    /// The bytes exchanged so far.
    pub fn traffic(&self) -> Traffic {
        self.traffic.get()
    }

    /// Wait until every process gets here.
    pub fn barrier(&self) {
        #[cfg(feature = "mpi")]
        if let Some((_, world)) = &self.mpi {
            use mpi::traits::CommunicatorCollectives;
            world.barrier();
        }
    }

    /// Every process's `value`, in rank order.
    pub fn all_gather(&self, value: u64) -> Vec<u64> {
        #[cfg(feature = "mpi")]
        if let Some((_, world)) = &self.mpi {
            use mpi::traits::CommunicatorCollectives;
            let mut all = vec![0u64; self.size];
            world.all_gather_into(&value, &mut all[..]);
            return all;
        }
        vec![value]
    }

    /// `bytes` of rank `owner`, on every rank (`bytes` is ignored elsewhere).
    #[cfg_attr(not(feature = "mpi"), allow(unused_variables))]
    fn broadcast(&self, owner: usize, bytes: Vec<u8>) -> Vec<u8> {
        #[cfg(feature = "mpi")]
        if let Some((_, world)) = &self.mpi {
            use mpi::traits::{Communicator, Root};
            let root = world.process_at_rank(owner as i32);
            let mut len = bytes.len() as u64;
            root.broadcast_into(&mut len);
            let mut buf = if owner == self.rank { bytes } else { vec![0u8; len as usize] };
            root.broadcast_into(&mut buf[..]);
            return buf;
        }
        bytes
    }
}

impl ViewShare for Cluster {
    fn owns(&self, position: usize, _batch_len: usize) -> bool {
        isopath_estimators::optim::share::round_robin_owner(position, self.size) == self.rank
    }

    fn share(&self, batch_len: usize, mine: Vec<(usize, ViewGradient)>) -> Result<Vec<ViewGradient>, String> {
        let mut mine = mine.into_iter().peekable();
        let mut all = Vec::with_capacity(batch_len);
        let mut t = self.traffic.get();
        for position in 0..batch_len {
            let owner = isopath_estimators::optim::share::round_robin_owner(position, self.size);
            let own = if owner == self.rank {
                match mine.next() {
                    Some((p, g)) if p == position => Some(g),
                    _ => return Err(format!("rank {} has no result for its view at position {position}", self.rank)),
                }
            } else {
                None
            };
            let view = if self.size == 1 {
                own.expect("a single rank owns every view")
            } else {
                let bytes = self.broadcast(owner, own.as_ref().map(encode).unwrap_or_default());
                let g = decode(&bytes)?;
                t.sent += bytes.len() as u64;
                t.dense += 32 + 8 * g.gradient.len() as u64;
                t.views += 1;
                g
            };
            all.push(view);
        }
        self.traffic.set(t);
        Ok(all)
    }
}

/// A checksum of parameter values (FNV-1a over their bits), compared across ranks to
/// catch diverging parameters.
pub fn checksum(values: &[f32]) -> u64 {
    values.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
        v.to_bits().to_le_bytes().iter().fold(h, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_encodings_decode_to_the_same_values() {
        let mut g = vec![0.0f64; 5000];
        g[3] = 1.5;
        g[4500] = -2.25e-7;
        let sparse = ViewGradient { loss: 0.125, gradient: g.clone(), rejected: 3 };
        let bytes = encode(&sparse);
        assert!(bytes.len() < 8 * 5000, "two touched spans should travel sparse");
        assert_eq!(decode(&bytes).unwrap(), sparse);
        let dense = ViewGradient { loss: 1.0, gradient: (0..5000).map(|i| i as f64 * 0.5 - 7.0).collect(), rejected: 0 };
        let bytes = encode(&dense);
        assert_eq!(bytes.len(), 32 + 8 * 5000);
        assert_eq!(decode(&bytes).unwrap(), dense);
        assert!(decode(&bytes[..bytes.len() - 1]).is_err());
    }

    #[test]
    fn a_single_process_owns_every_view_and_returns_them_in_order() {
        let c = Cluster::single();
        let views: Vec<(usize, ViewGradient)> =
            (0..3).map(|k| (k, ViewGradient { loss: k as f64, gradient: vec![k as f64], rejected: 0 })).collect();
        assert!((0..3).all(|k| c.owns(k, 3)));
        let all = c.share(3, views).unwrap();
        assert_eq!(all.iter().map(|g| g.loss).collect::<Vec<_>>(), vec![0.0, 1.0, 2.0]);
        assert_eq!(checksum(&[1.0, 2.0]), checksum(&[1.0, 2.0]));
        assert_ne!(checksum(&[1.0, 2.0]), checksum(&[2.0, 1.0]));
    }
}
