//! The top-level acceleration structure: one [`Bvh`] over the bounding boxes of all of a
//! scene's shapes (meshes, analytic shapes, implicit surfaces), so that a query costs
//! O(log n) in the number of shapes, each mesh then descending its own hierarchy.
//!
//! Implicit surfaces are costly (sphere tracing): their leaves are not tested when the
//! traversal reaches them but deferred, and tested after every cheap shape, nearest box
//! first, against the interval the cheap hits have already shortened (often to nothing).

use glam::DVec3;

use crate::bvh::Bvh;
use crate::shape::{ray_box, Shape, ShapeHit};

/// Implicit shapes deferred per query; beyond, they are tested when reached.
const DEFERRED: usize = 16;

/// The hierarchy over a scene's shapes.
#[derive(Clone, Debug, Default)]
pub struct ShapeAccel {
    bvh: Bvh,
    /// How many shapes it was built over (shapes added later are tested one by one).
    count: usize,
}

/// The nearest hit of a query and the index of its shape.
pub(super) type Nearest = (ShapeHit, usize);

/// The implicit leaves a query has set aside: (entry distance into the shape's box, shape).
struct Deferred {
    items: [(f64, u32); DEFERRED],
    len: usize,
}

impl Deferred {
    fn new() -> Self {
        Deferred { items: [(0.0, 0); DEFERRED], len: 0 }
    }

    /// Set shape `i` aside if it is implicit and there is room (true: the caller skips it
    /// for now; a ray that misses its box is dropped).
    #[inline]
    fn offer(&mut self, s: &Shape, i: u32, o: DVec3, inv_d: DVec3, tmax: f64) -> bool {
        if !s.is_implicit() || self.len == DEFERRED {
            return false;
        }
        if let Some((lo, _)) = ray_box(&s.bbox, o, inv_d, tmax) {
            self.items[self.len] = (lo, i);
            self.len += 1;
        }
        true
    }

    /// The shapes set aside, nearest box first.
    fn nearest_first(&mut self) -> &[(f64, u32)] {
        let items = &mut self.items[..self.len];
        items.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        items
    }
}

impl ShapeAccel {
    /// Build over `shapes`' bounding boxes (one shape per leaf).
    pub fn build(shapes: &[Shape]) -> ShapeAccel {
        let boxes: Vec<_> = shapes.iter().map(|s| s.bbox).collect();
        ShapeAccel { bvh: Bvh::build(&boxes, 1), count: shapes.len() }
    }

    /// Nearest hit along o + t d, t ∈ (0, tmax].
    #[inline]
    pub(super) fn nearest(&self, shapes: &[Shape], o: DVec3, d: DVec3, tmax: f64) -> Option<Nearest> {
        let inv_d = d.recip();
        let mut best: Option<Nearest> = None;
        let mut deferred = Deferred::new();
        let test = |i: usize, tcur: f64, best: &mut Option<Nearest>| -> Option<f64> {
            let h = shapes[i].intersect(o, d, inv_d, 0.0, tcur)?;
            *best = Some((h, i));
            Some(h.t)
        };
        let mut tbest = self
            .bvh
            .traverse(o, inv_d, tmax, false, |i, tcur| {
                if deferred.offer(&shapes[i as usize], i, o, inv_d, tcur) {
                    return None;
                }
                test(i as usize, tcur, &mut best)
            })
            .unwrap_or(tmax);
        for i in self.count..shapes.len() {
            if let Some(t) = test(i, tbest, &mut best) {
                tbest = t;
            }
        }
        for &(lo, i) in deferred.nearest_first() {
            if lo > tbest {
                break;
            }
            if let Some(t) = test(i as usize, tbest, &mut best) {
                tbest = t;
            }
        }
        best
    }

    /// Whether anything blocks o + t d for t ∈ (0, tmax).
    #[inline]
    pub(super) fn any(&self, shapes: &[Shape], o: DVec3, d: DVec3, tmax: f64) -> bool {
        let inv_d = d.recip();
        let mut deferred = Deferred::new();
        let hit = self.bvh.traverse(o, inv_d, tmax, true, |i, _| {
            let s = &shapes[i as usize];
            if deferred.offer(s, i, o, inv_d, tmax) {
                return None;
            }
            s.occludes(o, d, inv_d, 0.0, tmax).then_some(0.0)
        });
        if hit.is_some() || shapes[self.count.min(shapes.len())..].iter().any(|s| s.occludes(o, d, inv_d, 0.0, tmax)) {
            return true;
        }
        deferred.nearest_first().iter().any(|&(_, i)| shapes[i as usize].occludes(o, d, inv_d, 0.0, tmax))
    }
}
