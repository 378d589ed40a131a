//! The top-level acceleration structure: one [`Bvh`] over the bounding boxes of all of a
//! scene's shapes (meshes, analytic shapes, implicit surfaces), so that a query costs
//! O(log n) in the number of shapes, each mesh then descending its own hierarchy.
//!
//! Implicit surfaces are costly (sphere tracing): their leaves are not tested when the
//! traversal reaches them but deferred, and tested after every cheap shape, nearest box
//! first, against the interval the cheap hits have already shortened (often to nothing).

use glam::DVec3;

use crate::bvh::Bvh;
use crate::shape::{ray_box, Shape};

/// Implicit shapes deferred per query; beyond, they are tested when reached.
const DEFERRED: usize = 16;

/// The hierarchy over a scene's shapes.
#[derive(Clone, Debug, Default)]
pub struct ShapeAccel {
    bvh: Bvh,
    /// How many shapes it was built over (shapes added later are tested one by one).
    count: usize,
}

/// The nearest hit of a query: (t, normal before `flip_normals`, mesh uv, shape index).
pub(super) type Nearest = (f64, DVec3, Option<glam::DVec2>, usize);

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
        let mut deferred = [(0.0f64, 0u32); DEFERRED];
        let mut nd = 0;
        let test = |i: usize, tcur: f64, best: &mut Option<Nearest>| -> Option<f64> {
            let (t, n, uv) = shapes[i].intersect(o, d, inv_d, 0.0, tcur)?;
            *best = Some((t, n, uv, i));
            Some(t)
        };
        let mut tbest = self
            .bvh
            .traverse(o, inv_d, tmax, false, |i, tcur| {
                let s = &shapes[i as usize];
                if s.is_implicit() && nd < DEFERRED {
                    if let Some((lo, _)) = ray_box(&s.bbox, o, inv_d, tcur) {
                        deferred[nd] = (lo, i);
                        nd += 1;
                    }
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
        let deferred = &mut deferred[..nd];
        deferred.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        for &(lo, i) in deferred.iter() {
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
        let mut deferred = [(0.0f64, 0u32); DEFERRED];
        let mut nd = 0;
        let hit = self.bvh.traverse(o, inv_d, tmax, true, |i, _| {
            let s = &shapes[i as usize];
            if s.is_implicit() && nd < DEFERRED {
                if let Some((lo, _)) = ray_box(&s.bbox, o, inv_d, tmax) {
                    deferred[nd] = (lo, i);
                    nd += 1;
                }
                return None;
            }
            s.occludes(o, d, inv_d, 0.0, tmax).then_some(0.0)
        });
        if hit.is_some() || shapes[self.count.min(shapes.len())..].iter().any(|s| s.occludes(o, d, inv_d, 0.0, tmax)) {
            return true;
        }
        let deferred = &mut deferred[..nd];
        deferred.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        deferred.iter().any(|&(_, i)| shapes[i as usize].occludes(o, d, inv_d, 0.0, tmax))
    }
}
