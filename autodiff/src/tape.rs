//! The tape: an arena recording one sample's computation, replayed backwards once.
//!
//! Layout (all reused between samples, so recording allocates nothing once the buffers
//! have grown to a path's size):
//! - `nodes`: one fixed-size record per node with (at most) two partials to earlier nodes.
//!   A unary node points its unused second partial at itself with weight 0, a leaf both;
//!   an operation with k > 2 operands is recorded as a chain of k − 1 binary nodes. One
//!   24-byte push per operation and a branch-free backward step is what makes recording
//!   cheap (see the `tape` benchmark).
//! - `param_rows`: for the few nodes that are *parameter leaves*, a range in `param_index`
//!   / `param_weight` holding their (index, ∂node/∂θ_index) pairs into the global
//!   parameter vector. A tricubic lookup is one node with 64 such pairs; its gradient is
//!   three more nodes sharing the same 64 indices (one row of four weight columns). These
//!   pairs never enter the node graph, which keeps a path's tape at a few hundred nodes
//!   whatever the grid size.
//!
//! A flat arena is used instead of a `SmallVec` of partials per node: clearing a `Vec` of
//! small vectors would free every spilled one, while flat arrays keep their capacity.

use std::cell::UnsafeCell;

use crate::grad::GradSink;
use crate::var::Var;

/// Node index meaning "not on any tape" (a constant).
pub(crate) const CONSTANT: u32 = u32::MAX;

/// Most nodes that can share one parameter row ([`Tape::add_param_partials`]).
pub const MAX_ROW_NODES: usize = 4;

/// A parameter row: up to four nodes sharing one list of parameter indices, with one
/// weight per (index, node). A grid lookup's value and gradient (t, ∂φ/∂x, ∂φ/∂y, ∂φ/∂z)
/// share their 64 indices, so the backward pass scatters 64 sums instead of 256 terms.
#[derive(Clone, Copy, Debug)]
struct ParamRow {
    nodes: [u32; MAX_ROW_NODES],
    /// Number of nodes in use.
    k: u32,
    /// Index range in `param_index`.
    start: u32,
    end: u32,
    /// First weight in `param_weight` (k weights per index, interleaved).
    wstart: u32,
    /// Bit i set when every weight of node i is finite (a column that is not poisons the
    /// gradient only if its node's adjoint is non-zero, checked before scattering).
    finite: u8,
}

impl ParamRow {
    fn nonfinite_used(&self, adj: impl Fn(u32) -> bool) -> Option<u32> {
        (0..self.k as usize).find(|&i| self.finite & (1 << i) == 0 && adj(self.nodes[i])).map(|i| self.nodes[i])
    }
}

/// One recorded operation: ∂node/∂node[src[k]] = weight[k].
#[derive(Clone, Copy, Debug)]
struct Node {
    src: [u32; 2],
    weight: [f64; 2],
}

#[derive(Default)]
struct Arena {
    nodes: Vec<Node>,
    param_rows: Vec<ParamRow>,
    param_index: Vec<u32>,
    param_weight: Vec<f64>,
    adjoint: Vec<f64>,
    tangent: Vec<f64>,
    adjoint_k: Vec<f64>,
}

/// Each node's direct derivative along `direction` from parameter row `row` (indices and
/// weights from the arena's `param_index`, `param_weight`): d_i = Σ_q dir(j_q) w_qi over
/// the row's indices j_q, zero directions and weights skipped.
fn row_direction(index: &[u32], weight: &[f64], row: &ParamRow, direction: &impl Fn(u32) -> f64) -> [f64; MAX_ROW_NODES] {
    let k = row.k as usize;
    let mut d = [0.0f64; MAX_ROW_NODES];
    let weights = &weight[row.wstart as usize..];
    for (q, &j) in index[row.start as usize..row.end as usize].iter().enumerate() {
        let dir = direction(j);
        if dir != 0.0 {
            for i in 0..k {
                let w = weights[q * k + i];
                if w != 0.0 {
                    d[i] += dir * w;
                }
            }
        }
    }
    d
}

/// A reverse-mode tape for one sample at a time (one tape per worker thread).
///
/// Variables ([`Var`]) borrow the tape, so [`Tape::clear`], which needs `&mut self`, can
/// only be called once every variable of the previous sample is gone.
#[derive(Default)]
pub struct Tape {
    // Interior mutability so that `Var` arithmetic (`a + b`) can record through a shared
    // borrow. Sound because `Tape` is `!Sync`, and no method hands out a reference into the
    // arena or calls foreign code while it holds the mutable access.
    arena: UnsafeCell<Arena>,
}

/// The backward pass met a non-finite adjoint: the sample's derivative is undefined
/// (e.g. a division by a number so tiny that its partial overflowed). Nothing was
/// scattered; the caller should drop the sample's derivative and may count it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NonFiniteGradient {
    /// The node whose adjoint was first found non-finite.
    pub node: u32,
}

impl std::fmt::Display for NonFiniteGradient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "non-finite adjoint at tape node {}", self.node)
    }
}

impl std::error::Error for NonFiniteGradient {}

impl Tape {
    /// An empty tape.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty tape with room for `nodes` nodes and `params` parameter pairs.
    pub fn with_capacity(nodes: usize, params: usize) -> Self {
        let tape = Self::default();
        {
            let a = tape.arena_mut();
            a.nodes.reserve(nodes);
            a.adjoint.reserve(nodes);
            a.param_index.reserve(params);
            a.param_weight.reserve(params);
        }
        tape
    }

    #[allow(clippy::mut_from_ref)]
    #[inline]
    fn arena_mut(&self) -> &mut Arena {
        // SAFETY: see the comment on `arena`: single-threaded, non-reentrant access.
        unsafe { &mut *self.arena.get() }
    }

    /// Forget every node, keeping all buffers for the next sample.
    pub fn clear(&mut self) {
        let a = self.arena.get_mut();
        a.nodes.clear();
        a.param_rows.clear();
        a.param_index.clear();
        a.param_weight.clear();
    }

    /// Number of recorded nodes.
    pub fn len(&self) -> usize {
        self.arena_mut().nodes.len()
    }

    /// Whether nothing has been recorded since the last clear.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of (parameter index, weight) pairs recorded by parameter leaves.
    pub fn param_pair_count(&self) -> usize {
        self.arena_mut().param_index.len()
    }

    /// A new independent input variable (its derivative is obtained by seeding or reading
    /// its adjoint after [`Tape::backward`]).
    pub fn input(&self, value: f64) -> Var<'_> {
        let idx = self.push_node(std::iter::empty());
        Var::on_tape(self, idx, value)
    }

    /// A parameter leaf: a value that depends linearly on the global parameter vector θ,
    /// with ∂value/∂θ_index = weight for each pair (e.g. a tricubic lookup: 64 pairs).
    pub fn param(&self, value: f64, pairs: &[(u32, f64)]) -> Var<'_> {
        self.node(value, &[], pairs)
    }

    /// The general node: `value` with partials `∂value/∂v` to earlier variables (constants
    /// among them are skipped) and partials to parameters. This is how an operation whose
    /// derivative is known in closed form (a grid lookup at a recorded point: partials to
    /// the point's coordinates *and* to 64 grid values) enters the tape as one node.
    /// Returns a constant if there is nothing to depend on.
    pub fn node<'t>(&'t self, value: f64, partials: &[(Var<'t>, f64)], pairs: &[(u32, f64)]) -> Var<'t> {
        let has_var = partials.iter().any(|(v, _)| v.is_recorded());
        if !has_var && pairs.is_empty() {
            return Var::constant(value);
        }
        let idx = self.push_node(partials.iter().filter(|(v, _)| v.is_recorded()).map(|(v, w)| (v.index(), *w)));
        let var = Var::on_tape(self, idx, value);
        if !pairs.is_empty() {
            self.add_param_partials([var], pairs.iter().map(|&(i, w)| (i, [w])));
        }
        var
    }

    /// Add parameter partials to up to [`MAX_ROW_NODES`] recorded nodes at once: for each
    /// `(index, w)`, `∂nodes[i]/∂θ_index += w[i]`. Nodes that depend on the same
    /// parameters (a grid value and its gradient at one point) should share a call: their
    /// partials are then combined per index before scattering. Create a pure parameter
    /// leaf with [`Tape::input`] first. Panics if a node is a constant or K > 4.
    pub fn add_param_partials<'t, const K: usize>(&'t self, nodes: [Var<'t>; K], pairs: impl IntoIterator<Item = (u32, [f64; K])>) {
        assert!(K >= 1 && K <= MAX_ROW_NODES, "a parameter row holds 1 to {MAX_ROW_NODES} nodes");
        assert!(nodes.iter().all(|v| v.is_recorded()), "parameter partials need recorded nodes (use Tape::input)");
        let a = self.arena_mut();
        let (start, wstart) = (a.param_index.len() as u32, a.param_weight.len() as u32);
        let pairs = pairs.into_iter();
        let hint = pairs.size_hint().0;
        a.param_index.reserve(hint);
        a.param_weight.reserve(hint * K);
        // Branch-free finiteness bookkeeping: bit c set when some weight of node c is not.
        let mut bad = 0u8;
        for (i, w) in pairs {
            a.param_index.push(i);
            for (c, &wc) in w.iter().enumerate() {
                bad |= (!wc.is_finite() as u8) << c;
            }
            a.param_weight.extend_from_slice(&w);
        }
        let finite = ((1u8 << K) - 1) & !bad;
        let mut ids = [0u32; MAX_ROW_NODES];
        for (slot, v) in ids.iter_mut().zip(nodes.iter()) {
            *slot = v.index();
        }
        let end = a.param_index.len() as u32;
        if end > start {
            a.param_rows.push(ParamRow { nodes: ids, k: K as u32, start, end, wstart, finite });
        }
    }

    /// Append nodes for the given partials (a chain of binary nodes when there are more
    /// than two); returns the index of the last one, which carries the full value.
    #[inline]
    pub(crate) fn push_node(&self, mut partials: impl Iterator<Item = (u32, f64)>) -> u32 {
        let first = partials.next();
        let second = partials.next();
        let mut idx = match (first, second) {
            (None, _) => self.push_raw(None, None),
            (Some(p), None) => self.push_raw(Some(p), None),
            (Some(p), Some(q)) => self.push_raw(Some(p), Some(q)),
        };
        for p in partials {
            idx = self.push_raw(Some((idx, 1.0)), Some(p));
        }
        idx
    }

    #[inline]
    fn push_raw(&self, p: Option<(u32, f64)>, q: Option<(u32, f64)>) -> u32 {
        let a = self.arena_mut();
        let idx = a.nodes.len() as u32;
        assert!(idx < CONSTANT, "tape overflow: more than 2^32 - 1 nodes");
        let (s0, w0) = p.unwrap_or((idx, 0.0));
        let (s1, w1) = q.unwrap_or((idx, 0.0));
        a.nodes.push(Node { src: [s0, s1], weight: [w0, w1] });
        idx
    }

    /// Append a node with one partial (the common unary case).
    #[inline]
    pub(crate) fn push_unary(&self, src: u32, w: f64) -> u32 {
        self.push_raw(Some((src, w)), None)
    }

    /// Append a node with two partials.
    #[inline]
    pub(crate) fn push_binary(&self, s0: u32, w0: f64, s1: u32, w1: f64) -> u32 {
        self.push_raw(Some((s0, w0)), Some((s1, w1)))
    }

    /// Propagate adjoints from `seeds` (output, ∂Loss/∂output) to every node, in one walk
    /// from the last node to the first, then scatter adjoint × weight of every parameter
    /// leaf into `sink`. Constants among the seeds are ignored.
    ///
    /// Rule (as Dr.Jit): a zero adjoint contributes nothing, even through an infinite or
    /// NaN partial, so masked-out branches cannot poison gradients. If an adjoint that
    /// matters is non-finite, nothing is scattered and an error is returned.
    pub fn backward<S: GradSink + ?Sized>(&self, seeds: &[(Var<'_>, f64)], sink: &mut S) -> Result<(), NonFiniteGradient> {
        self.propagate(seeds)?;
        let a = self.arena_mut();
        for row in &a.param_rows {
            if let Some(node) = row.nonfinite_used(|n| a.adjoint[n as usize] != 0.0) {
                return Err(NonFiniteGradient { node });
            }
        }
        for row in &a.param_rows {
            let k = row.k as usize;
            let mut adj = [0.0f64; MAX_ROW_NODES];
            for i in 0..k {
                adj[i] = a.adjoint[row.nodes[i] as usize];
            }
            if adj.iter().all(|&x| x == 0.0) {
                continue;
            }
            let weights = &a.param_weight[row.wstart as usize..];
            for (q, &index) in a.param_index[row.start as usize..row.end as usize].iter().enumerate() {
                let w = &weights[q * k..q * k + k];
                let mut g = 0.0;
                for i in 0..k {
                    if adj[i] != 0.0 && w[i] != 0.0 {
                        g += adj[i] * w[i];
                    }
                }
                if g != 0.0 {
                    sink.add(index, g);
                }
            }
        }
        Ok(())
    }

    /// Like [`Tape::backward`] but returns, instead of scattering, the contraction
    /// Σ_j ∂(Σ seeds)/∂θ_j · direction(j): the directional derivative of the seeded outputs
    /// along a direction in parameter space (a derivative-image pixel value).
    pub fn directional(&self, seeds: &[(Var<'_>, f64)], direction: impl Fn(u32) -> f64) -> Result<f64, NonFiniteGradient> {
        let mut sink = crate::grad::DirectionalSink::new(direction);
        self.backward(seeds, &mut sink)?;
        Ok(sink.total())
    }

    /// Derivatives of K outputs along one parameter direction, with one tape walk carrying
    /// K-vector adjoints (e.g. the R, G, B channels of a derivative image). Uses a buffer
    /// kept in the tape: no allocation once it has grown.
    pub fn directional_k<const K: usize>(
        &self,
        outputs: [Var<'_>; K],
        direction: impl Fn(u32) -> f64,
    ) -> Result<[f64; K], NonFiniteGradient> {
        let a = self.arena_mut();
        let n = a.nodes.len();
        let adj = &mut a.adjoint_k;
        adj.clear();
        adj.resize(n * K, 0.0);
        for (k, out) in outputs.iter().enumerate() {
            if out.is_recorded() {
                adj[out.index() as usize * K + k] += 1.0;
            }
        }
        for i in (0..n).rev() {
            let ai: [f64; K] = std::array::from_fn(|k| adj[i * K + k]);
            if ai.iter().all(|&x| x == 0.0) {
                continue;
            }
            if ai.iter().any(|x| !x.is_finite()) {
                return Err(NonFiniteGradient { node: i as u32 });
            }
            let node = a.nodes[i];
            for p in 0..2 {
                let (src, w) = (node.src[p] as usize * K, node.weight[p]);
                for k in 0..K {
                    if ai[k] != 0.0 {
                        adj[src + k] += ai[k] * w;
                    }
                }
            }
        }
        let mut result = [0.0; K];
        for row in &a.param_rows {
            let k = row.k as usize;
            let used = |n: u32| (0..K).any(|c| adj[n as usize * K + c] != 0.0);
            if !(0..k).any(|i| used(row.nodes[i])) {
                continue;
            }
            if let Some(node) = row.nonfinite_used(used) {
                return Err(NonFiniteGradient { node });
            }
            let d = row_direction(&a.param_index, &a.param_weight, row, &direction);
            for i in 0..k {
                let base = row.nodes[i] as usize * K;
                for c in 0..K {
                    if adj[base + c] != 0.0 && d[i] != 0.0 {
                        result[c] += adj[base + c] * d[i];
                    }
                }
            }
        }
        Ok(result)
    }

    /// Derivatives of K outputs along one parameter direction by a forward (tangent) sweep:
    /// the parameter rows seed each node's direct tangent Σ_q dir(j_q) w_q, then one walk
    /// from the first node to the last carries one tangent per node, t_i = seed_i +
    /// Σ_p w_p t_src(p), and the outputs' tangents are the result. The same value as
    /// [`Tape::directional_k`] up to rounding, with a scalar per node instead of K adjoints.
    ///
    /// Non-finite partials follow the tangent form of the zero rule: a zero tangent
    /// contributes nothing through an infinite or NaN weight, and a column's non-finite
    /// weight matters only for a parameter the direction moves. A sample is refused when an
    /// output's tangent is not finite, so this refuses no more than `directional_k` does.
    pub fn tangent_k<const K: usize>(&self, outputs: [Var<'_>; K], direction: impl Fn(u32) -> f64) -> Result<[f64; K], NonFiniteGradient> {
        let a = self.arena_mut();
        let n = a.nodes.len();
        a.tangent.clear();
        a.tangent.resize(n, 0.0);
        for row in &a.param_rows {
            let d = row_direction(&a.param_index, &a.param_weight, row, &direction);
            for i in 0..row.k as usize {
                a.tangent[row.nodes[i] as usize] += d[i];
            }
        }
        let tangent = &mut a.tangent;
        for i in 0..n {
            let node = a.nodes[i];
            let mut t = tangent[i];
            for p in 0..2 {
                let (src, w) = (node.src[p] as usize, node.weight[p]);
                if src != i {
                    let ts = tangent[src];
                    if ts != 0.0 {
                        t += w * ts;
                    }
                }
            }
            tangent[i] = t;
        }
        let mut result = [0.0; K];
        for (k, out) in outputs.iter().enumerate() {
            if out.is_recorded() {
                let t = tangent[out.index() as usize];
                if !t.is_finite() {
                    return Err(NonFiniteGradient { node: out.index() });
                }
                result[k] = t;
            }
        }
        Ok(result)
    }

    /// The adjoint of `v` left by the last [`Tape::backward`] (0 for constants).
    pub fn adjoint(&self, v: Var<'_>) -> f64 {
        if !v.is_recorded() {
            return 0.0;
        }
        self.arena_mut().adjoint.get(v.index() as usize).copied().unwrap_or(0.0)
    }

    fn propagate(&self, seeds: &[(Var<'_>, f64)]) -> Result<(), NonFiniteGradient> {
        let a = self.arena_mut();
        let n = a.nodes.len();
        a.adjoint.clear();
        a.adjoint.resize(n, 0.0);
        for (v, g) in seeds {
            if v.is_recorded() {
                debug_assert!(std::ptr::eq(v.tape_ptr(), self), "seed from another tape");
                a.adjoint[v.index() as usize] += g;
            }
        }
        for i in (0..n).rev() {
            let adj = a.adjoint[i];
            if adj == 0.0 {
                continue;
            }
            if !adj.is_finite() {
                return Err(NonFiniteGradient { node: i as u32 });
            }
            // A self-reference (unused slot) adds adj · 0 = 0 to a finished adjoint.
            let node = a.nodes[i];
            a.adjoint[node.src[0] as usize] += adj * node.weight[0];
            a.adjoint[node.src[1] as usize] += adj * node.weight[1];
        }
        Ok(())
    }
}
