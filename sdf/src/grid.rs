//! `GridSdf`: a dense grid of f32 values read as a C² uniform cubic B-spline
//! (docs/math.md (M5)) or as Mitsuba's trilinear `sdfgrid` (docs/math.md#tricubic-b-spline-grid),
//! placed in the world by an affine map.
//!
//! A cubic grid holds either its B-spline coefficients as parameters ([`GridSdf::new`],
//! the diffsdf convention: the spline smooths the values) or samples that the spline
//! interpolates ([`GridSdf::interpolating`]: coefficients c = P s, the prefilter of
//! docs/math.md (M5a); the parameters are the samples, and the estimators pull
//! coefficient gradients back with Pᵀ, (M5b)).
//!
//! Coordinates: world x, local u ∈ [0, 1]³ (x = to_world·u), index space s:
//! * [`Interp::Cubic`]: coefficient i sits at u = (i + 0.5)/N, s = u·N − 0.5; a point
//!   with i = ⌊s⌋, a = s − i uses taps i−1 … i+2, indices clamped to [0, N−1];
//! * [`Interp::Linear`]: sample i sits at u = i/(N − 1), s = u·(N − 1); trilinear
//!   between ⌊s⌋ and ⌊s⌋ + 1.
//!
//! With s = A x + b, derivatives map to world units as ∇_x φ = Aᵀ ∇_s φ and
//! H_x = Aᵀ H_s A (the inverse-transpose rule, docs/math.md (M6), since A is the
//! inverse of the index-to-world map; finite-difference tested).
//!
//! Values are world distances by convention (what [`crate::mesh_to_sdf()`] and
//! [`GridSdf::from_fn`] produce). Outside the grid box φ is extended as
//! φ(p) + |x − p| with p the nearest point of the box, and ∇φ, H and the parameter
//! stencil are those at p (the surface must lie inside the box).

use glam::{DAffine3, DMat3, DVec3};
use rayon::prelude::*;

use crate::aabb::Aabb;
use crate::bricks::Bricks;
use crate::bspline;
use crate::grid_bounds::BoundMethod;
use crate::interval::Interval;
use crate::prefilter::Prefilter;
use crate::surface::{ImplicitSurface, Ray, RayHit, Stencil, StencilEntry};
use crate::trace::TraceParams;

/// Why derivatives of trilinear grids are refused ([`ImplicitSurface::derivative_limitation`]).
pub const TRILINEAR_LIMITATION: &str = "a trilinear grid (interpolation=\"linear\") is only C⁰: most of its silhouette and \
shadow boundaries lie on the creases between cells, which the boundary terms do not sample, so its derivatives would miss them; \
use interpolation=\"cubic_interpolating\" (a C² spline through the same samples) or \"cubic\" for derivatives";

/// How grid values are interpolated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interp {
    /// Uniform cubic B-spline, cell-centred coefficients, clamped taps (diffsdf).
    Cubic,
    /// Trilinear, values at voxel corners (Mitsuba `sdfgrid`).
    Linear,
}

/// Taps of one axis: data offsets (already multiplied by the axis stride) and
/// weights with their first and second derivatives per index unit.
#[derive(Clone, Copy)]
pub(crate) struct Axis<const T: usize> {
    pub idx: [usize; T],
    /// Whether idx[i] = idx[0] + i·stride (no clamped tap).
    pub contiguous: bool,
    pub w: [f64; T],
    pub dw: [f64; T],
    pub ddw: [f64; T],
}

#[inline(always)]
fn cubic_axis(s: f64, n: usize, stride: usize) -> Axis<4> {
    // floor without a libm call (s ≥ −0.5 here, so the truncation fix-up suffices).
    let tr = s as isize;
    let i = if (tr as f64) > s { tr - 1 } else { tr };
    let a = s - i as f64;
    let last = n as isize - 1;
    Axis {
        idx: std::array::from_fn(|t| ((i - 1 + t as isize).clamp(0, last) as usize) * stride),
        contiguous: i >= 1 && i + 2 <= last,
        w: bspline::weights(a),
        dw: bspline::dweights(a),
        ddw: bspline::ddweights(a),
    }
}

#[inline(always)]
fn linear_axis(s: f64, n: usize, stride: usize) -> Axis<2> {
    let i = (s.max(0.0) as usize).min(n - 2);
    let a = s - i as f64;
    Axis { idx: [i * stride, (i + 1) * stride], contiguous: true, w: [1.0 - a, a], dw: [-1.0, 1.0], ddw: [0.0, 0.0] }
}

/// Evaluate kernel `$f` (generic over the tap count) at index point `$s` with the
/// grid's interpolation mode.
macro_rules! by_interp {
    ($g:ident, $s:expr, $f:ident $(, $extra:expr)?) => {{
        let s = $g.clamp_index($s);
        match $g.interp {
            Interp::Cubic => {
                let (x, y, z) = $g.axes_cubic(s);
                $g.$f(&x, &y, &z $(, $extra)?)
            }
            Interp::Linear => {
                let (x, y, z) = $g.axes_linear(s);
                $g.$f(&x, &y, &z $(, $extra)?)
            }
        }
    }};
}

/// A dense grid SDF. See the module documentation for coordinates and conventions.
#[derive(Clone, Debug)]
pub struct GridSdf {
    res: [usize; 3],
    data: Vec<f32>,
    interp: Interp,
    to_world: DAffine3,
    to_index: DAffine3,
    from_index: DAffine3,
    a_t: DMat3,
    lo: DVec3,
    hi: DVec3,
    voxel: f64,
    norm_a: f64,
    pub(crate) bricks: Bricks,
    pub(crate) skip_empty: bool,
    pub(crate) bound_method: BoundMethod,
    trace: Option<TraceParams>,
    /// The samples an interpolating grid's coefficients `data` are the prefilter of
    /// (its parameters); `None` when the coefficients are the parameters.
    samples: Option<Vec<f32>>,
    /// Cubic grid on a CPU with AVX2 and FMA: the `avx` kernels are used.
    fast: bool,
}

impl GridSdf {
    /// A grid of resolution `res` (x fastest: value (i, j, k) at
    /// `data[(k·ny + j)·nx + i]`) placed by `to_world` (local \[0,1\]³ → world).
    /// Panics if a resolution is below 2, `data` has the wrong length, a value is
    /// not finite, or `to_world` is not invertible.
    pub fn new(res: [usize; 3], data: Vec<f32>, interp: Interp, to_world: DAffine3) -> Self {
        assert!(res.iter().all(|&n| n >= 2), "GridSdf: every resolution must be ≥ 2, got {res:?}");
        assert_eq!(data.len(), res[0] * res[1] * res[2], "GridSdf: data length does not match {res:?}");
        assert!(data.iter().all(|v| v.is_finite()), "GridSdf: non-finite value");
        let det = to_world.matrix3.determinant();
        assert!(det.is_finite() && det.abs() > 1e-300, "GridSdf: to_world is singular");
        let scale = Self::index_scale(res, interp);
        let to_index = Self::world_to_index(res, interp, to_world);
        let from_index = to_index.inverse();
        let (lo, hi) = match interp {
            Interp::Cubic => (DVec3::splat(-0.5), scale - DVec3::splat(0.5)),
            Interp::Linear => (DVec3::ZERO, scale),
        };
        let voxel = (0..3).map(|d| from_index.matrix3.col(d).length()).fold(f64::INFINITY, f64::min);
        let norm_a = spectral_bound(&to_index.matrix3);
        let bricks = Bricks::build(res, &data, interp);
        Self {
            res,
            data,
            interp,
            to_world,
            to_index,
            from_index,
            a_t: to_index.matrix3.transpose(),
            lo,
            hi,
            voxel,
            norm_a,
            bricks,
            skip_empty: true,
            bound_method: BoundMethod::default(),
            trace: None,
            samples: None,
            fast: interp == Interp::Cubic && simd_available(),
        }
    }

    /// A cubic grid whose C² spline passes through `samples` at the nodes (x fastest,
    /// node (i, j, k) at the coefficient position of [`GridSdf::new`]'s cubic mode):
    /// the coefficients are the prefilter c = P s (docs/math.md (M5a), in f64, stored
    /// as f32), and the parameters ([`GridSdf::params`], [`ImplicitSurface::param_prefilter`])
    /// are the samples. Panics as [`GridSdf::new`].
    pub fn interpolating(res: [usize; 3], samples: Vec<f32>, to_world: DAffine3) -> Self {
        assert!(res.iter().all(|&n| n >= 2), "GridSdf: every resolution must be ≥ 2, got {res:?}");
        assert_eq!(samples.len(), res[0] * res[1] * res[2], "GridSdf: data length does not match {res:?}");
        assert!(samples.iter().all(|v| v.is_finite()), "GridSdf: non-finite value");
        let mut g = Self::new(res, Self::coefficients_of(res, &samples), Interp::Cubic, to_world);
        g.samples = Some(samples);
        g
    }

    /// This cubic grid's values read as samples to interpolate instead of coefficients
    /// (the same nodes, placement and query settings); a trilinear or already
    /// interpolating grid is returned unchanged.
    pub fn to_interpolating(&self) -> Self {
        if self.interp != Interp::Cubic || self.samples.is_some() {
            return self.clone();
        }
        let mut g = Self::interpolating(self.res, self.data.clone(), self.to_world);
        g.copy_settings_from(self);
        g
    }

    /// An interpolating grid's spline as a plain cubic grid of its B-spline
    /// coefficients (the same surface, to rounding of the f32 coefficients; the
    /// parameters become the coefficients); any other grid is returned unchanged.
    pub fn to_coefficients(&self) -> Self {
        if self.samples.is_none() {
            return self.clone();
        }
        let mut g = Self::new(self.res, self.data.clone(), Interp::Cubic, self.to_world);
        g.copy_settings_from(self);
        g
    }

    /// The prefiltered coefficients of `samples` (bounded by 3·max|s|: finite).
    fn coefficients_of(res: [usize; 3], samples: &[f32]) -> Vec<f32> {
        let mut c: Vec<f64> = samples.iter().map(|&v| v as f64).collect();
        Prefilter { res }.apply(&mut c);
        c.into_iter().map(|v| v as f32).collect()
    }

    /// Whether the spline interpolates samples ([`GridSdf::interpolating`]).
    pub fn is_interpolating(&self) -> bool {
        self.samples.is_some()
    }

    /// The parameters: the samples of an interpolating grid, else the values of
    /// [`GridSdf::data`].
    pub fn params(&self) -> &[f32] {
        self.samples.as_deref().unwrap_or(&self.data)
    }

    fn index_scale(res: [usize; 3], interp: Interp) -> DVec3 {
        let r = DVec3::new(res[0] as f64, res[1] as f64, res[2] as f64);
        match interp {
            Interp::Cubic => r,
            Interp::Linear => r - DVec3::ONE,
        }
    }

    /// The world-to-index map s = A x + b of a grid with this resolution, mode and
    /// placement (cubic: s = u·N − 0.5, trilinear: s = u·(N − 1), u = to_world⁻¹ x),
    /// without building one; its inverse gives node positions.
    pub fn world_to_index(res: [usize; 3], interp: Interp, to_world: DAffine3) -> DAffine3 {
        let off = match interp {
            Interp::Cubic => DVec3::splat(-0.5),
            Interp::Linear => DVec3::ZERO,
        };
        DAffine3 { matrix3: DMat3::from_diagonal(Self::index_scale(res, interp)), translation: off } * to_world.inverse()
    }

    /// Sample `f` (world coordinates) at every node: the coefficient positions
    /// (i + 0.5)/N for [`Interp::Cubic`], i/(N − 1) for [`Interp::Linear`], in parallel.
    /// For a cubic grid this uses the samples directly as B-spline coefficients
    /// (as diffsdf does): exact for linear φ, and for a smooth SDF the zero set moves
    /// by about h²·κ/6 (κ the mean-curvature sum, h the voxel size).
    pub fn from_fn(res: [usize; 3], interp: Interp, to_world: DAffine3, f: impl Fn(DVec3) -> f64 + Sync) -> Self {
        let from_index = Self::world_to_index(res, interp, to_world).inverse();
        let data = (0..res[0] * res[1] * res[2])
            .into_par_iter()
            .map(|id| {
                let (i, j, k) = (id % res[0], (id / res[0]) % res[1], id / (res[0] * res[1]));
                f(from_index.transform_point3(DVec3::new(i as f64, j as f64, k as f64))) as f32
            })
            .collect();
        Self::new(res, data, interp, to_world)
    }

    /// World position of node (i, j, k).
    pub fn node_position(&self, i: usize, j: usize, k: usize) -> DVec3 {
        self.from_index.transform_point3(DVec3::new(i as f64, j as f64, k as f64))
    }

    /// Resolution (nx, ny, nz).
    pub fn res(&self) -> [usize; 3] {
        self.res
    }

    /// The values the grid is evaluated with, x fastest: B-spline coefficients (cubic;
    /// for an interpolating grid the prefilter of its samples) or trilinear samples.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Interpolation mode.
    pub fn interp(&self) -> Interp {
        self.interp
    }

    /// The local-to-world map.
    pub fn to_world(&self) -> DAffine3 {
        self.to_world
    }

    /// The world-to-index map s = A x + b.
    pub fn to_index(&self) -> DAffine3 {
        self.to_index
    }

    /// Smallest world length of one index step (the voxel size h that the
    /// tolerances refer to).
    pub fn voxel_size(&self) -> f64 {
        self.voxel
    }

    /// Flat index of node (i, j, k).
    pub fn flat_index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.res[1] + j) * self.res[0] + i
    }

    /// Replace all parameters ([`GridSdf::params`]; same resolution; an interpolating
    /// grid is prefiltered again and brick bounds are rebuilt).
    pub fn set_data(&mut self, data: Vec<f32>) {
        assert_eq!(data.len(), self.data.len(), "GridSdf::set_data: wrong length");
        assert!(data.iter().all(|v| v.is_finite()), "GridSdf::set_data: non-finite value");
        match &mut self.samples {
            Some(s) => {
                self.data = Self::coefficients_of(self.res, &data);
                *s = data;
            }
            None => self.data = data,
        }
        self.bricks = Bricks::build(self.res, &self.data, self.interp);
    }

    /// Edit the parameters ([`GridSdf::params`]) in place (e.g. an optimizer step); an
    /// interpolating grid is prefiltered again and brick bounds are rebuilt afterwards.
    /// Panics if the edit leaves a non-finite value.
    pub fn modify(&mut self, f: impl FnOnce(&mut [f32])) {
        let p = self.samples.as_mut().unwrap_or(&mut self.data);
        f(p);
        assert!(p.iter().all(|v| v.is_finite()), "GridSdf::modify: non-finite value");
        if let Some(s) = &self.samples {
            self.data = Self::coefficients_of(self.res, s);
        }
        self.bricks = Bricks::build(self.res, &self.data, self.interp);
    }

    /// The same parameters ([`GridSdf::params`]) read with another interpolation mode
    /// as plain values (node positions change).
    pub fn with_interp(&self, interp: Interp) -> Self {
        let mut g = Self::new(self.res, self.params().to_vec(), interp, self.to_world);
        g.copy_settings_from(self);
        g
    }

    /// Take over the query settings (empty-space skipping, bound method, trace
    /// parameters) of another grid.
    pub(crate) fn copy_settings_from(&mut self, o: &GridSdf) {
        self.skip_empty = o.skip_empty;
        self.bound_method = o.bound_method;
        self.trace = o.trace;
    }

    /// A grid of resolution `res` representing the same surface (see
    /// [`crate::upsample`]; coarse-to-fine optimization).
    pub fn upsampled(&self, res: [usize; 3]) -> GridSdf {
        crate::redistance::upsample(self, res)
    }

    /// This grid brought back to |∇φ| ≈ 1 with its zero set kept (see
    /// [`crate::redistance()`]).
    pub fn redistanced(&self) -> GridSdf {
        crate::redistance::redistance(self)
    }

    /// Turn empty-space skipping in ray queries on (default) or off (for
    /// benchmarking: every brick is then searched with its own step bounds).
    pub fn set_empty_space_skipping(&mut self, on: bool) {
        self.skip_empty = on;
    }

    /// Override the ray-query tolerances (default [`TraceParams::for_voxel`]).
    pub fn set_trace_params(&mut self, p: TraceParams) {
        self.trace = Some(p);
    }

    /// Choose how range bounds inside B-spline cells are computed.
    pub fn set_bound_method(&mut self, m: BoundMethod) {
        self.bound_method = m;
    }

    /// The index-space domain [lo, hi] (the grid box).
    pub(crate) fn domain(&self) -> (DVec3, DVec3) {
        (self.lo, self.hi)
    }

    #[inline(always)]
    fn get(&self, i: usize) -> f64 {
        // SAFETY: every offset is built from indices clamped to [0, n−1] per axis.
        debug_assert!(i < self.data.len());
        unsafe { *self.data.get_unchecked(i) as f64 }
    }

    #[inline(always)]
    fn axes_cubic(&self, s: DVec3) -> (Axis<4>, Axis<4>, Axis<4>) {
        let [nx, ny, nz] = self.res;
        (cubic_axis(s.x, nx, 1), cubic_axis(s.y, ny, nx), cubic_axis(s.z, nz, nx * ny))
    }

    #[inline(always)]
    fn axes_linear(&self, s: DVec3) -> (Axis<2>, Axis<2>, Axis<2>) {
        let [nx, ny, nz] = self.res;
        (linear_axis(s.x, nx, 1), linear_axis(s.y, ny, nx), linear_axis(s.z, nz, nx * ny))
    }

    /// The T x-taps of the row starting at `base`, as f64.
    #[inline(always)]
    fn row<const T: usize>(&self, base: usize, ax: &Axis<T>) -> [f64; T] {
        if ax.contiguous {
            let b = base + ax.idx[0];
            // SAFETY: contiguous taps are in range by construction (see `get`).
            debug_assert!(b + T <= self.data.len());
            let r: &[f32; T] = unsafe { &*(self.data.as_ptr().add(b) as *const [f32; T]) };
            r.map(|v| v as f64)
        } else {
            std::array::from_fn(|i| self.get(base + ax.idx[i]))
        }
    }

    /// Accumulate rows of x-taps weighted by their (y, z) weights, then contract
    /// with the x weights once at the end: 3 multiply-adds of T-vectors per row for
    /// value and gradient instead of scalar sums per row (vectorizes well).
    #[inline(always)]
    fn sum_v<const T: usize>(&self, ax: &Axis<T>, ay: &Axis<T>, az: &Axis<T>) -> f64 {
        let mut acc = [0.0f64; T];
        for k in 0..T {
            for j in 0..T {
                let w = ay.w[j] * az.w[k];
                let r = self.row(az.idx[k] + ay.idx[j], ax);
                for i in 0..T {
                    acc[i] += w * r[i];
                }
            }
        }
        dot(&acc, &ax.w)
    }

    #[inline(always)]
    fn sum_vg<const T: usize>(&self, ax: &Axis<T>, ay: &Axis<T>, az: &Axis<T>) -> (f64, DVec3) {
        let (mut a, mut by, mut bz) = ([0.0f64; T], [0.0f64; T], [0.0f64; T]);
        for k in 0..T {
            for j in 0..T {
                let (w, wy, wz) = (ay.w[j] * az.w[k], ay.dw[j] * az.w[k], ay.w[j] * az.dw[k]);
                let r = self.row(az.idx[k] + ay.idx[j], ax);
                for i in 0..T {
                    a[i] += w * r[i];
                    by[i] += wy * r[i];
                    bz[i] += wz * r[i];
                }
            }
        }
        (dot(&a, &ax.w), DVec3::new(dot(&a, &ax.dw), dot(&by, &ax.w), dot(&bz, &ax.w)))
    }

    #[inline(always)]
    fn sum_vgh<const T: usize>(&self, ax: &Axis<T>, ay: &Axis<T>, az: &Axis<T>) -> (f64, DVec3, DMat3) {
        // Row accumulators weighted by w_y w_z, w'_y w_z, w_y w'_z, w''_y w_z, w_y w''_z, w'_y w'_z.
        let mut acc = [[0.0f64; T]; 6];
        for k in 0..T {
            for j in 0..T {
                let ws = [
                    ay.w[j] * az.w[k],
                    ay.dw[j] * az.w[k],
                    ay.w[j] * az.dw[k],
                    ay.ddw[j] * az.w[k],
                    ay.w[j] * az.ddw[k],
                    ay.dw[j] * az.dw[k],
                ];
                let r = self.row(az.idx[k] + ay.idx[j], ax);
                for (a, w) in acc.iter_mut().zip(ws) {
                    for i in 0..T {
                        a[i] += w * r[i];
                    }
                }
            }
        }
        let (xx, xy, xz) = (dot(&acc[0], &ax.ddw), dot(&acc[1], &ax.dw), dot(&acc[2], &ax.dw));
        let (yy, zz, yz) = (dot(&acc[3], &ax.w), dot(&acc[4], &ax.w), dot(&acc[5], &ax.w));
        let h = DMat3::from_cols(DVec3::new(xx, xy, xz), DVec3::new(xy, yy, yz), DVec3::new(xz, yz, zz));
        let g = DVec3::new(dot(&acc[0], &ax.dw), dot(&acc[1], &ax.w), dot(&acc[2], &ax.w));
        (dot(&acc[0], &ax.w), g, h)
    }

    /// The taps with their weights and world gradients: ∇w = Aᵀ ∇_s w is split as
    /// (Aᵀ e_x w′_x)·w_y w_z + (Aᵀ e_y w′_y w_z + Aᵀ e_z w_y w′_z)·w_x, with the first
    /// factor per x-tap and the second per row precomputed (6 multiplies per tap
    /// instead of a matrix product).
    fn stencil_t<const T: usize>(&self, ax: &Axis<T>, ay: &Axis<T>, az: &Axis<T>, out: &mut Stencil) {
        let (c0, c1, c2) = (self.a_t.x_axis, self.a_t.y_axis, self.a_t.z_axis);
        let gx: [DVec3; T] = std::array::from_fn(|i| c0 * ax.dw[i]);
        let entries = out.grow(T * T * T);
        for k in 0..T {
            for j in 0..T {
                let wyz = ay.w[j] * az.w[k];
                let u = c1 * (ay.dw[j] * az.w[k]) + c2 * (ay.w[j] * az.dw[k]);
                let base = az.idx[k] + ay.idx[j];
                let row = &mut entries[(k * T + j) * T..(k * T + j + 1) * T];
                for i in 0..T {
                    row[i] = StencilEntry { index: base + ax.idx[i], weight: ax.w[i] * ay.w[j] * az.w[k], grad: gx[i] * wyz + u * ax.w[i] };
                }
            }
        }
    }

    /// Index-space point of `x`, clamped into the domain.
    #[inline(always)]
    pub(crate) fn clamp_index(&self, s: DVec3) -> DVec3 {
        s.clamp(self.lo, self.hi)
    }

    /// φ at an index-space point inside the domain.
    #[inline(always)]
    pub(crate) fn value_index(&self, s: DVec3) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if self.fast {
            // SAFETY: `fast` is set only when the CPU has AVX2 and FMA; taps are clamped in range.
            return unsafe { avx::v_at(&self.data, self.res, self.clamp_index(s)) };
        }
        by_interp!(self, s, sum_v)
    }

    /// (φ, ∇_s φ) at an index-space point inside the domain.
    #[inline(always)]
    pub(crate) fn value_grad_index(&self, s: DVec3) -> (f64, DVec3) {
        #[cfg(target_arch = "x86_64")]
        if self.fast {
            // SAFETY: as in `value_index`.
            let r = unsafe { avx::vg_at(&self.data, self.res, self.clamp_index(s)) };
            return (r[0], DVec3::new(r[1], r[2], r[3]));
        }
        by_interp!(self, s, sum_vg)
    }

    fn value_grad_hess_index(&self, s: DVec3) -> (f64, DVec3, DMat3) {
        #[cfg(target_arch = "x86_64")]
        if self.fast {
            // SAFETY: as in `value_index`.
            let (r, [xx, xy, xz, yy, zz, yz]) = unsafe { avx::vgh_at(&self.data, self.res, self.clamp_index(s)) };
            let h = DMat3::from_cols(DVec3::new(xx, xy, xz), DVec3::new(xy, yy, yz), DVec3::new(xz, yz, zz));
            return (r[0], DVec3::new(r[1], r[2], r[3]), h);
        }
        by_interp!(self, s, sum_vgh)
    }

    /// (index point clamped to the domain, world distance from x to the box).
    #[inline(always)]
    fn locate(&self, x: DVec3) -> (DVec3, f64) {
        let s = self.to_index.transform_point3(x);
        let c = self.clamp_index(s);
        if c == s {
            (s, 0.0)
        } else {
            (c, (self.from_index.transform_point3(c) - x).length())
        }
    }
}

/// Whether the `avx` kernels can run on this CPU (and are not turned off by the
/// environment variable `ISOPATH_SDF_NO_SIMD`, for comparing against the portable
/// kernels; read when a grid is built).
fn simd_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        avx::available() && std::env::var_os("ISOPATH_SDF_NO_SIMD").is_none()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// AVX2 + FMA versions of the tricubic kernels (x86-64, chosen at run time when
/// the CPU has both; the portable kernels above are the fallback and the
/// trilinear path). Same contraction as the portable ones, but staged: per z-slab
/// the rows are first summed with the y weights (x taps in one 4-lane register,
/// converted from f32 once), then the slabs with the z weights, then the x weights:
/// 44 fused multiply-adds for φ+∇φ instead of 48 scalar products, broadcasts and
/// 48 vector multiply-adds. All arithmetic stays in f64.
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::Axis;
    use std::arch::x86_64::*;

    /// Whether the CPU runs this module's kernels.
    pub(super) fn available() -> bool {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }

    /// Power-basis coefficients of the four taps, one lane per tap: row k holds the
    /// a^k coefficients of [`crate::bspline::POWER`].
    const P: [[f64; 4]; 4] = {
        let b = crate::bspline::POWER;
        [
            [b[0][0], b[1][0], b[2][0], b[3][0]],
            [b[0][1], b[1][1], b[2][1], b[3][1]],
            [b[0][2], b[1][2], b[2][2], b[3][2]],
            [b[0][3], b[1][3], b[2][3], b[3][3]],
        ]
    };

    /// The taps of one axis at index coordinate `s` (inside the domain): as
    /// [`super::cubic_axis`], with the weights evaluated by Horner's rule on the
    /// power-basis coefficients, one lane per tap. A macro so that the three axes
    /// are expanded inside the calling kernel (a helper function was not inlined).
    macro_rules! axis {
        ($s:expr, $n:expr, $stride:expr) => {{
            let (s, n, stride): (f64, usize, usize) = ($s, $n, $stride);
            let fl = s.floor();
            let i = fl as isize;
            let a = _mm256_set1_pd(s - fl);
            let (p0, p1, p2, p3) = (load(&P[0]), load(&P[1]), load(&P[2]), load(&P[3]));
            let two_p2 = _mm256_add_pd(p2, p2);
            let three_p3 = _mm256_mul_pd(_mm256_set1_pd(3.0), p3);
            let six_p3 = _mm256_add_pd(three_p3, three_p3);
            let w = _mm256_fmadd_pd(a, _mm256_fmadd_pd(a, _mm256_fmadd_pd(a, p3, p2), p1), p0);
            let dw = _mm256_fmadd_pd(a, _mm256_fmadd_pd(a, three_p3, two_p2), p1);
            let ddw = _mm256_fmadd_pd(a, six_p3, two_p2);
            let last = n as isize - 1;
            let mut ax = Axis { idx: [0; 4], contiguous: i >= 1 && i + 2 <= last, w: [0.0; 4], dw: [0.0; 4], ddw: [0.0; 4] };
            for t in 0..4 {
                ax.idx[t] = ((i - 1 + t as isize).clamp(0, last) as usize) * stride;
            }
            _mm256_storeu_pd(ax.w.as_mut_ptr(), w);
            _mm256_storeu_pd(ax.dw.as_mut_ptr(), dw);
            _mm256_storeu_pd(ax.ddw.as_mut_ptr(), ddw);
            ax
        }};
    }

    /// The three axes at index point `s` (inside the domain) of a grid `res`.
    macro_rules! axes {
        ($s:expr, $res:expr) => {{
            let (s, res): (glam::DVec3, [usize; 3]) = ($s, $res);
            (axis!(s.x, res[0], 1), axis!(s.y, res[1], res[0]), axis!(s.z, res[2], res[0] * res[1]))
        }};
    }

    /// (φ, ∇_s φ) at index point `s` (inside the domain). Safety: as [`v`].
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn vg_at(data: &[f32], res: [usize; 3], s: glam::DVec3) -> [f64; 4] {
        let (x, y, z) = axes!(s, res);
        vg(data, &x, &y, &z)
    }

    /// φ at index point `s` (inside the domain). Safety: as [`v`].
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn v_at(data: &[f32], res: [usize; 3], s: glam::DVec3) -> f64 {
        let (x, y, z) = axes!(s, res);
        v(data, &x, &y, &z)
    }

    /// (φ, ∇_s φ, H_s) at index point `s` (inside the domain). Safety: as [`v`].
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn vgh_at(data: &[f32], res: [usize; 3], s: glam::DVec3) -> ([f64; 4], [f64; 6]) {
        let (x, y, z) = axes!(s, res);
        vgh(data, &x, &y, &z)
    }

    /// The 4 x-taps of the row starting at `base`, as f64 lanes.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn row(data: &[f32], base: usize, ax: &Axis<4>) -> __m256d {
        if ax.contiguous {
            let b = base + ax.idx[0];
            debug_assert!(b + 4 <= data.len());
            _mm256_cvtps_pd(_mm_loadu_ps(data.as_ptr().add(b)))
        } else {
            let g = |i: usize| {
                debug_assert!(base + ax.idx[i] < data.len());
                *data.get_unchecked(base + ax.idx[i])
            };
            _mm256_cvtps_pd(_mm_set_ps(g(3), g(2), g(1), g(0)))
        }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn load(a: &[f64; 4]) -> __m256d {
        _mm256_loadu_pd(a.as_ptr())
    }

    /// [Σa, Σb, Σc, Σd] of four 4-lane vectors.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn hsum4(a: __m256d, b: __m256d, c: __m256d, d: __m256d) -> [f64; 4] {
        let ab = _mm256_hadd_pd(a, b);
        let cd = _mm256_hadd_pd(c, d);
        let lo = _mm256_permute2f128_pd(ab, cd, 0x20);
        let hi = _mm256_permute2f128_pd(ab, cd, 0x31);
        let mut out = [0.0; 4];
        _mm256_storeu_pd(out.as_mut_ptr(), _mm256_add_pd(lo, hi));
        out
    }

    /// φ (index space). Safety: AVX2 and FMA available, taps in range.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn v(data: &[f32], ax: &Axis<4>, ay: &Axis<4>, az: &Axis<4>) -> f64 {
        let mut acc = _mm256_setzero_pd();
        for k in 0..4 {
            let zb = az.idx[k];
            let mut p = _mm256_mul_pd(_mm256_set1_pd(ay.w[0]), row(data, zb + ay.idx[0], ax));
            for j in 1..4 {
                p = _mm256_fmadd_pd(_mm256_set1_pd(ay.w[j]), row(data, zb + ay.idx[j], ax), p);
            }
            acc = _mm256_fmadd_pd(_mm256_set1_pd(az.w[k]), p, acc);
        }
        // The same reduction order as `vg` and `vgh`: φ agrees bit for bit.
        let z = _mm256_setzero_pd();
        hsum4(_mm256_mul_pd(acc, load(&ax.w)), z, z, z)[0]
    }

    /// (φ, ∇_s φ). Safety: as [`v`].
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn vg(data: &[f32], ax: &Axis<4>, ay: &Axis<4>, az: &Axis<4>) -> [f64; 4] {
        let (mut a, mut by, mut bz) = (_mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd());
        for k in 0..4 {
            let zb = az.idx[k];
            let r = row(data, zb + ay.idx[0], ax);
            let mut p = _mm256_mul_pd(_mm256_set1_pd(ay.w[0]), r);
            let mut q = _mm256_mul_pd(_mm256_set1_pd(ay.dw[0]), r);
            for j in 1..4 {
                let r = row(data, zb + ay.idx[j], ax);
                p = _mm256_fmadd_pd(_mm256_set1_pd(ay.w[j]), r, p);
                q = _mm256_fmadd_pd(_mm256_set1_pd(ay.dw[j]), r, q);
            }
            let (wz, dwz) = (_mm256_set1_pd(az.w[k]), _mm256_set1_pd(az.dw[k]));
            a = _mm256_fmadd_pd(wz, p, a);
            by = _mm256_fmadd_pd(wz, q, by);
            bz = _mm256_fmadd_pd(dwz, p, bz);
        }
        let (wx, dwx) = (load(&ax.w), load(&ax.dw));
        hsum4(_mm256_mul_pd(a, wx), _mm256_mul_pd(a, dwx), _mm256_mul_pd(by, wx), _mm256_mul_pd(bz, wx))
    }

    /// (φ, ∇_s φ, H_s entries [xx, xy, xz, yy, zz, yz]). Safety: as [`v`].
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn vgh(data: &[f32], ax: &Axis<4>, ay: &Axis<4>, az: &Axis<4>) -> ([f64; 4], [f64; 6]) {
        // Slab sums over y with w, w′, w″; then acc = (w w, w′ w, w w′, w″ w, w w″, w′ w′) (y, z).
        let mut acc = [_mm256_setzero_pd(); 6];
        for k in 0..4 {
            let zb = az.idx[k];
            let (mut p, mut q, mut r2) = (_mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd());
            for j in 0..4 {
                let r = row(data, zb + ay.idx[j], ax);
                p = _mm256_fmadd_pd(_mm256_set1_pd(ay.w[j]), r, p);
                q = _mm256_fmadd_pd(_mm256_set1_pd(ay.dw[j]), r, q);
                r2 = _mm256_fmadd_pd(_mm256_set1_pd(ay.ddw[j]), r, r2);
            }
            let (wz, dwz, ddwz) = (_mm256_set1_pd(az.w[k]), _mm256_set1_pd(az.dw[k]), _mm256_set1_pd(az.ddw[k]));
            acc[0] = _mm256_fmadd_pd(wz, p, acc[0]);
            acc[1] = _mm256_fmadd_pd(wz, q, acc[1]);
            acc[2] = _mm256_fmadd_pd(dwz, p, acc[2]);
            acc[3] = _mm256_fmadd_pd(wz, r2, acc[3]);
            acc[4] = _mm256_fmadd_pd(ddwz, p, acc[4]);
            acc[5] = _mm256_fmadd_pd(dwz, q, acc[5]);
        }
        let (wx, dwx, ddwx) = (load(&ax.w), load(&ax.dw), load(&ax.ddw));
        let vg = hsum4(_mm256_mul_pd(acc[0], wx), _mm256_mul_pd(acc[0], dwx), _mm256_mul_pd(acc[1], wx), _mm256_mul_pd(acc[2], wx));
        let h1 = hsum4(_mm256_mul_pd(acc[0], ddwx), _mm256_mul_pd(acc[1], dwx), _mm256_mul_pd(acc[2], dwx), _mm256_mul_pd(acc[3], wx));
        let z = _mm256_setzero_pd();
        let h2 = hsum4(_mm256_mul_pd(acc[4], wx), _mm256_mul_pd(acc[5], wx), z, z);
        (vg, [h1[0], h1[1], h1[2], h1[3], h2[0], h2[1]])
    }
}

#[inline(always)]
fn dot<const T: usize>(a: &[f64; T], b: &[f64; T]) -> f64 {
    let mut s = 0.0;
    for i in 0..T {
        s += a[i] * b[i];
    }
    s
}

/// An upper bound of the spectral norm ‖m‖₂: the square root of the largest
/// eigenvalue of mᵀm (closed form for symmetric 3×3, Smith 1961), padded by a
/// relative 1e-9 for rounding, and never above the Frobenius norm.
pub(crate) fn spectral_bound(m: &DMat3) -> f64 {
    let b = m.transpose() * *m;
    let frob2 = m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared();
    let (a00, a11, a22) = (b.x_axis.x, b.y_axis.y, b.z_axis.z);
    let (a01, a02, a12) = (b.y_axis.x, b.z_axis.x, b.z_axis.y);
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let lmax = if p1 <= 1e-30 * frob2 * frob2 {
        a00.max(a11).max(a22)
    } else {
        let q = (a00 + a11 + a22) / 3.0;
        let p2 = (a00 - q).powi(2) + (a11 - q).powi(2) + (a22 - q).powi(2) + 2.0 * p1;
        let p = (p2 / 6.0).sqrt();
        let c = (b - DMat3::from_diagonal(DVec3::splat(q))) * (1.0 / p);
        let r = (0.5 * c.determinant()).clamp(-1.0, 1.0);
        q + 2.0 * p * (r.acos() / 3.0).cos()
    };
    (lmax * (1.0 + 1e-9)).min(frob2).max(0.0).sqrt()
}

impl ImplicitSurface for GridSdf {
    fn as_grid(&self) -> Option<&GridSdf> {
        Some(self)
    }
    fn value(&self, x: DVec3) -> f64 {
        let (s, d) = self.locate(x);
        self.value_index(s) + d
    }
    fn value_grad(&self, x: DVec3) -> (f64, DVec3) {
        let (s, d) = self.locate(x);
        let (v, g) = self.value_grad_index(s);
        (v + d, self.a_t * g)
    }
    fn value_grad_hess(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        let (s, d) = self.locate(x);
        let (v, g, h) = self.value_grad_hess_index(s);
        (v + d, self.a_t * g, self.a_t * h * self.to_index.matrix3)
    }
    fn param_count(&self) -> usize {
        self.data.len()
    }
    fn param_prefilter(&self) -> Option<Prefilter> {
        self.samples.as_ref().map(|_| Prefilter { res: self.res })
    }
    /// A trilinear grid's silhouettes lie mostly on the creases between cells, where ψ
    /// jumps sign without vanishing (docs/math.md#trilinear-grids-and-derivatives).
    fn derivative_limitation(&self) -> Option<&'static str> {
        (self.interp == Interp::Linear).then_some(TRILINEAR_LIMITATION)
    }

    fn grid_resolution(&self) -> Option<[usize; 3]> {
        Some(self.res)
    }
    fn max_stencil_len(&self) -> usize {
        match self.interp {
            Interp::Cubic => 64,
            Interp::Linear => 8,
        }
    }
    /// The 64 (cubic) or 8 (trilinear) taps at x: w_j = product of the axis
    /// weights, ∇w_j = Aᵀ ∇_s w_j. Indices repeat at the clamped border.
    fn param_stencil(&self, x: DVec3, out: &mut Stencil) {
        out.clear();
        let (s, _) = self.locate(x);
        by_interp!(self, s, stencil_t, out)
    }
    fn bounding_box(&self) -> Aabb {
        Aabb::new(DVec3::ZERO, DVec3::ONE).transformed(&self.to_world)
    }
    /// ‖A‖·|bound of ∇_s φ| over the bricks meeting b (+1 outside the box, where
    /// the distance extension adds a unit-gradient term).
    fn lipschitz_bound(&self, b: &Aabb) -> f64 {
        let (lo, hi) = crate::grid_bounds::index_box(self, b);
        let m = self.bricks.merged(lo.to_array(), hi.to_array());
        let g = m.gmag();
        let inside = lo.cmpge(self.lo).all() && hi.cmple(self.hi).all();
        self.norm_a * (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt() + if inside { 0.0 } else { 1.0 }
    }
    /// ‖A‖²·(Frobenius bound of H_s) over the bricks meeting b (cubic only; the
    /// trilinear gradient jumps across cell faces, so infinity there).
    fn hessian_bound(&self, b: &Aabb) -> f64 {
        if self.interp == Interp::Linear {
            return f64::INFINITY;
        }
        let (lo, hi) = crate::grid_bounds::index_box(self, b);
        let inside = lo.cmpge(self.lo).all() && hi.cmple(self.hi).all();
        if !inside {
            return f64::INFINITY;
        }
        self.norm_a * self.norm_a * self.bricks.merged(lo.to_array(), hi.to_array()).hess_frobenius()
    }
    fn value_bounds(&self, b: &Aabb) -> Interval {
        crate::grid_bounds::value_bounds(self, b, self.bound_method)
    }
    fn orientation_bounds(&self, b: &Aabb, c: DVec3) -> Interval {
        crate::grid_bounds::orientation_bounds(self, b, c, self.bound_method)
    }
    fn trace_params(&self) -> TraceParams {
        self.trace.unwrap_or_else(|| TraceParams::for_voxel(self.voxel))
    }
    fn first_hit(&self, ray: &Ray, tmin: f64, tmax: f64) -> Option<RayHit> {
        crate::grid_trace::first_hit(self, ray, tmin, tmax)
    }
    fn line_crossings(&self, ray: &Ray, out: &mut Vec<RayHit>) {
        crate::grid_trace::line_crossings(self, ray, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simd_kernels_match_portable() {
        let res = [7, 9, 6];
        let data: Vec<f32> = (0..res[0] * res[1] * res[2]).map(|i| ((i * 7919 % 1013) as f32) * 0.01 - 5.0).collect();
        let mut g = GridSdf::new(res, data, Interp::Cubic, DAffine3::from_scale(DVec3::new(1.0, 1.3, 0.8)));
        let fast = g.fast;
        let mut r = crate::rng::SplitMix64::new(5);
        let pts: Vec<DVec3> = (0..2000).map(|_| DVec3::new(r.range(-0.2, 1.2), r.range(-0.2, 1.5), r.range(-0.2, 1.0))).collect();
        let a: Vec<_> = pts.iter().map(|&p| (g.value(p), g.value_grad(p), g.value_grad_hess(p))).collect();
        for (v, (v1, _), (v2, _, _)) in &a {
            assert!(v == v1 && v == v2, "φ differs between the kernels: {v} {v1} {v2}");
        }
        g.fast = false;
        for (&p, (v, (v1, g1), (v2, g2, h2))) in pts.iter().zip(a) {
            let (w, (w1, gg1), (w2, gg2, hh2)) = (g.value(p), g.value_grad(p), g.value_grad_hess(p));
            for (x, y) in [(v, w), (v1, w1), (v2, w2)] {
                assert!((x - y).abs() <= 1e-12, "{x} {y} at {p} (fast {fast})");
            }
            assert!((g1 - gg1).abs().max_element() <= 1e-11 && (g2 - gg2).abs().max_element() <= 1e-11);
            assert!((h2 - hh2).to_cols_array().iter().all(|d| d.abs() <= 1e-10));
            assert_eq!(g1, g2);
        }
    }

    #[test]
    fn spectral_bound_is_tight_and_safe() {
        let d = DMat3::from_diagonal(DVec3::new(64.0, 32.0, 16.0));
        assert!((spectral_bound(&d) - 64.0).abs() < 1e-6);
        let m = DMat3::from_cols(DVec3::new(1.0, 2.0, 0.5), DVec3::new(-0.3, 1.0, 2.0), DVec3::new(0.7, 0.1, -1.0));
        let s = spectral_bound(&m);
        // No unit vector is stretched by more than the bound, and some nearly are.
        let mut best: f64 = 0.0;
        for i in 0..2000 {
            let (th, ph) = (i as f64 * 0.137, i as f64 * 0.0731);
            let v = DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
            let l = (m * v).length();
            assert!(l <= s * (1.0 + 1e-12));
            best = best.max(l);
        }
        assert!(best > 0.99 * s);
    }
}
