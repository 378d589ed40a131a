//! A bounding volume hierarchy over boxed primitives: binned SAH build, flattened
//! depth-first binary layout, ordered (near child first) traversal in f64. The same
//! structure indexes the triangles of a mesh ([`crate::mesh::Mesh`]) and the shapes of a
//! scene (the top-level structure of [`crate::scene::Scene`]).
//!
//! The primitive test is a closure: the hierarchy knows boxes only.

use glam::DVec3;
use isopath_sdf::Aabb;

/// Number of SAH bins per axis.
const BINS: usize = 16;
/// Ranges at least this large build their two halves in parallel.
const PARALLEL_MIN: usize = 16 * 1024;
/// Depth below which splits fall back to the object median (so that the depth, and the
/// traversal stack, stay below MEDIAN_DEPTH + 32 for up to 2³² primitives).
const MEDIAN_DEPTH: usize = 48;
/// Traversal stack size.
const STACK: usize = MEDIAN_DEPTH + 40;

/// One node (32 bytes, two per cache line): its box, rounded outward to f32, and
/// either a leaf's primitive range or an interior node's second child (the first child
/// is the next node).
#[derive(Clone, Copy, Debug)]
struct Node {
    min: [f32; 3],
    max: [f32; 3],
    /// Leaf: first index into [`Bvh::order`]; interior: index of the second child.
    offset: u32,
    /// Primitives in the leaf (0 for an interior node).
    count: u32,
}

/// A BVH over primitives given by their boxes.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Primitive indices in leaf order.
    order: Vec<u32>,
}

/// A primitive's box and centroid during the build.
#[derive(Clone, Copy)]
struct Item {
    min: DVec3,
    max: DVec3,
    c: DVec3,
    id: u32,
}

impl Bvh {
    /// Build over `boxes` (primitive i has box `boxes[i]`), leaves holding at most
    /// `max_leaf` primitives (a leaf also stops splitting where the SAH finds no gain).
    pub fn build(boxes: &[Aabb], max_leaf: usize) -> Bvh {
        let mut items: Vec<Item> =
            boxes.iter().enumerate().map(|(i, b)| Item { min: b.min, max: b.max, c: 0.5 * (b.min + b.max), id: i as u32 }).collect();
        if items.is_empty() {
            return Bvh::default();
        }
        let tree = build_range(&mut items, max_leaf.max(1), 0);
        let mut nodes = Vec::with_capacity(tree.node_count());
        tree.flatten(&mut nodes, 0);
        Bvh { nodes, order: items.iter().map(|it| it.id).collect() }
    }

    /// Number of nodes (0 for an empty hierarchy).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Primitive indices in leaf order: the primitives of a leaf are consecutive here.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Declare that the caller stored its primitives in [`Bvh::order`]: primitive
    /// `order[k]` is now primitive k (contiguous leaves, no indirection in memory).
    pub fn renumber_in_leaf_order(&mut self) {
        self.order.iter_mut().enumerate().for_each(|(k, o)| *o = k as u32);
    }

    /// Visit the primitives whose leaves the ray o + t d (`inv_d` = 1/d) enters before
    /// `tmax`, near leaves first. `hit(prim, tmax)` tests one primitive against the
    /// current interval and returns a closer hit parameter, which shrinks it; with
    /// `any`, the first hit ends the traversal. Returns the closest parameter found.
    #[inline]
    pub fn traverse(&self, o: DVec3, inv_d: DVec3, mut tmax: f64, any: bool, mut hit: impl FnMut(u32, f64) -> Option<f64>) -> Option<f64> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut found = None;
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut idx = 0u32;
        slab(&self.nodes[0], o, inv_d, tmax)?;
        loop {
            let node = &self.nodes[idx as usize];
            if node.count > 0 {
                for k in node.offset..node.offset + node.count {
                    if let Some(t) = hit(self.order[k as usize], tmax) {
                        if t <= tmax {
                            tmax = t;
                            found = Some(t);
                            if any {
                                return found;
                            }
                        }
                    }
                }
            } else {
                let (a, b) = (idx + 1, node.offset);
                let ta = slab(&self.nodes[a as usize], o, inv_d, tmax);
                let tb = slab(&self.nodes[b as usize], o, inv_d, tmax);
                match (ta, tb) {
                    (Some(ta), Some(tb)) => {
                        let (near, far) = if ta <= tb { (a, b) } else { (b, a) };
                        // The build bounds the depth below STACK.
                        stack[sp] = far;
                        sp += 1;
                        idx = near;
                        continue;
                    }
                    (Some(_), None) => {
                        idx = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        idx = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop the next subtree still in range.
            loop {
                if sp == 0 {
                    return found;
                }
                sp -= 1;
                let n = stack[sp];
                if slab(&self.nodes[n as usize], o, inv_d, tmax).is_some() {
                    idx = n;
                    break;
                }
            }
        }
    }
}

/// Entry parameter of the ray into a node's box within [0, tmax], if it enters.
impl Bvh {
    /// Every primitive in a leaf whose box `enter` accepts, reached through interior
    /// boxes it accepts too (`enter(min, max)`; boxes rounded outward): for queries that
    /// are not rays, such as the primitives a plane may cut.
    pub fn visit(&self, mut enter: impl FnMut(DVec3, DVec3) -> bool, mut leaf: impl FnMut(u32)) {
        let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        if self.nodes.is_empty() {
            return;
        }
        stack[0] = 0;
        sp += 1;
        while sp > 0 {
            sp -= 1;
            let idx = stack[sp];
            let node = &self.nodes[idx as usize];
            if !enter(v(node.min), v(node.max)) {
                continue;
            }
            if node.count > 0 {
                for k in node.offset..node.offset + node.count {
                    leaf(self.order[k as usize]);
                }
            } else {
                stack[sp] = node.offset;
                stack[sp + 1] = idx + 1;
                sp += 2;
            }
        }
    }
}

#[inline(always)]
fn slab(n: &Node, o: DVec3, inv_d: DVec3, tmax: f64) -> Option<f64> {
    let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    let t0 = (v(n.min) - o) * inv_d;
    let t1 = (v(n.max) - o) * inv_d;
    // NaN (0·∞ on a box face) compares false: min/max of glam pick the other operand.
    let lo = t0.min(t1).max_element().max(0.0);
    let hi = t0.max(t1).min_element().min(tmax);
    (lo <= hi).then_some(lo)
}

fn half_area(min: DVec3, max: DVec3) -> f64 {
    let e = (max - min).max(DVec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// A built subtree before flattening: subtrees built in parallel are joined here so
/// that every node is copied once, into the final array.
enum Built {
    /// A sequentially built subtree: nodes with interior offsets from its first node
    /// and leaf offsets from its first item.
    Flat(Vec<Node>),
    /// A node whose two halves were built in parallel; `mid` items go to the left.
    Split { node: Node, left: Box<Built>, right: Box<Built>, mid: u32 },
}

impl Built {
    fn node_count(&self) -> usize {
        match self {
            Built::Flat(v) => v.len(),
            Built::Split { left, right, .. } => 1 + left.node_count() + right.node_count(),
        }
    }

    /// Append to `out`, shifting leaf offsets by `first_item`.
    fn flatten(self, out: &mut Vec<Node>, first_item: u32) {
        match self {
            Built::Flat(v) => {
                let base = out.len() as u32;
                out.extend(v.into_iter().map(|mut nd| {
                    nd.offset += if nd.count == 0 { base } else { first_item };
                    nd
                }));
            }
            Built::Split { mut node, left, right, mid } => {
                let at = out.len();
                out.push(node);
                left.flatten(out, first_item);
                node.offset = out.len() as u32;
                out[at] = node;
                right.flatten(out, first_item + mid);
            }
        }
    }
}

/// Outward-rounded f32 box of [min, max].
fn node_box(min: DVec3, max: DVec3) -> ([f32; 3], [f32; 3]) {
    let down = |x: f64| {
        let f = x as f32;
        if f as f64 > x {
            f.next_down()
        } else {
            f
        }
    };
    let up = |x: f64| {
        let f = x as f32;
        if (f as f64) < x {
            f.next_up()
        } else {
            f
        }
    };
    (min.to_array().map(down), max.to_array().map(up))
}

/// Bounds of `items` and of their centroids.
fn bounds(items: &[Item]) -> (DVec3, DVec3, DVec3, DVec3) {
    let (mut min, mut max) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let (mut cmin, mut cmax) = (min, max);
    for it in items {
        min = min.min(it.min);
        max = max.max(it.max);
        cmin = cmin.min(it.c);
        cmax = cmax.max(it.c);
    }
    (min, max, cmin, cmax)
}

/// Where to split `items` (reordering them), or None for a leaf.
fn split_of(items: &mut [Item], max_leaf: usize, depth: usize, bounds: (DVec3, DVec3, DVec3, DVec3)) -> Option<usize> {
    let (min, max, cmin, cmax) = bounds;
    let n = items.len();
    let extent = cmax - cmin;
    let axis = extent.max_position();
    if n <= 1 || (extent[axis] <= 0.0 && n <= max_leaf) {
        return None;
    }
    if extent[axis] <= 0.0 {
        // All centroids equal: split by count.
        return Some(n / 2);
    }
    if depth >= MEDIAN_DEPTH {
        // Deep in a degenerate distribution: the object median bounds the depth.
        items.select_nth_unstable_by(n / 2, |a, b| a.c[axis].total_cmp(&b.c[axis]));
        return Some(n / 2);
    }
    sah_split(items, axis, cmin[axis], extent[axis], min, max, max_leaf)
}

/// Build the subtree of `items`: in parallel halves while large, then sequentially.
fn build_range(items: &mut [Item], max_leaf: usize, depth: usize) -> Built {
    if items.len() < PARALLEL_MIN {
        let mut nodes = Vec::with_capacity(2 * items.len() / max_leaf + 1);
        build_seq(items, 0, max_leaf, depth, &mut nodes);
        return Built::Flat(nodes);
    }
    let b = bounds(items);
    let (bmin, bmax) = node_box(b.0, b.1);
    let n = items.len() as u32;
    let Some(mid) = split_of(items, max_leaf, depth, b) else {
        return Built::Flat(vec![Node { min: bmin, max: bmax, offset: 0, count: n }]);
    };
    let (l, r) = items.split_at_mut(mid);
    let (left, right) = rayon::join(|| build_range(l, max_leaf, depth + 1), || build_range(r, max_leaf, depth + 1));
    Built::Split { node: Node { min: bmin, max: bmax, offset: 0, count: 0 }, left: Box::new(left), right: Box::new(right), mid: mid as u32 }
}

/// Append the subtree of `items` (its first item at `first` of the sequential range) to
/// `nodes`, depth first.
fn build_seq(items: &mut [Item], first: u32, max_leaf: usize, depth: usize, nodes: &mut Vec<Node>) {
    let b = bounds(items);
    let (bmin, bmax) = node_box(b.0, b.1);
    let n = items.len();
    let Some(mid) = split_of(items, max_leaf, depth, b) else {
        nodes.push(Node { min: bmin, max: bmax, offset: first, count: n as u32 });
        return;
    };
    let at = nodes.len();
    nodes.push(Node { min: bmin, max: bmax, offset: 0, count: 0 });
    let (l, r) = items.split_at_mut(mid);
    build_seq(l, first, max_leaf, depth + 1, nodes);
    nodes[at].offset = nodes.len() as u32;
    build_seq(r, first + mid as u32, max_leaf, depth + 1, nodes);
}

/// The binned-SAH split of `items` along `axis` (centroids in [c0, c0 + extent]):
/// reorders them and returns the size of the left part, or None where a leaf is
/// cheaper (and allowed: at most `max_leaf` primitives).
fn sah_split(items: &mut [Item], axis: usize, c0: f64, extent: f64, min: DVec3, max: DVec3, max_leaf: usize) -> Option<usize> {
    let n = items.len();
    let scale = BINS as f64 / extent;
    let bin_of = |c: f64| (((c - c0) * scale) as usize).min(BINS - 1);
    let mut bmin = [DVec3::splat(f64::INFINITY); BINS];
    let mut bmax = [DVec3::splat(f64::NEG_INFINITY); BINS];
    let mut bcount = [0usize; BINS];
    for it in items.iter() {
        let b = bin_of(it.c[axis]);
        bcount[b] += 1;
        bmin[b] = bmin[b].min(it.min);
        bmax[b] = bmax[b].max(it.max);
    }
    let mut right_cost = [0.0; BINS];
    let (mut rmin, mut rmax, mut rc) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY), 0usize);
    for b in (1..BINS).rev() {
        rmin = rmin.min(bmin[b]);
        rmax = rmax.max(bmax[b]);
        rc += bcount[b];
        right_cost[b] = if rc > 0 { half_area(rmin, rmax) * rc as f64 } else { 0.0 };
    }
    let (mut lmin, mut lmax, mut lc) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY), 0usize);
    let (mut best, mut best_cost) = (0usize, f64::INFINITY);
    for b in 0..BINS - 1 {
        lmin = lmin.min(bmin[b]);
        lmax = lmax.max(bmax[b]);
        lc += bcount[b];
        if lc == 0 || lc == n {
            continue;
        }
        let cost = half_area(lmin, lmax) * lc as f64 + right_cost[b + 1];
        if cost < best_cost {
            best_cost = cost;
            best = b;
        }
    }
    // A leaf costs n intersections, a split one traversal step plus its two sides
    // (relative to the box's area).
    let area = half_area(min, max);
    if n <= max_leaf && best_cost >= (n as f64 - 1.0) * area {
        return None;
    }
    if !best_cost.is_finite() {
        items.select_nth_unstable_by(n / 2, |a, b| a.c[axis].total_cmp(&b.c[axis]));
        return Some(n / 2);
    }
    let mut i = 0;
    for j in 0..n {
        if bin_of(items[j].c[axis]) <= best {
            items.swap(i, j);
            i += 1;
        }
    }
    Some(i.clamp(1, n - 1))
}
