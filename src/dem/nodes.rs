//! Surface nodes of Sec. 3.3: the uniform discretisation of Eq. 7 (N_p points on the equator,
//! rings Δθ = π/K apart, n_p(θ) = NINT(N_p sin θ) points on each), refined where the surface is
//! steep by the NINT rule with the neighbour of Eq. 8.
//!
//! Every node stands for a cell of directions — θ ∈ [θ_k − Δθ/2, θ_k + Δθ/2],
//! φ ∈ [φ_i − π/n_k, φ_i + π/n_k] — and the cells tile the sphere. Where the NINT rule asks for
//! p extra points towards a neighbour, the node's cell is split into p + 1 equal parts in that
//! direction (the extra points are the centres of the parts), so the tiling and the areas stay
//! exact. The poles are one cap cell each (no extra points there).
//!
//! Each node carries its direction, surface point and outward normal (SH frame: the file's axes
//! about the SH origin), the area of the surface over its cell (midpoint rule:
//! r·sqrt(r² + |∇r|²)·Ω_cell), the angular covering radius δ of its cell, and a ball that
//! certainly contains the part of the degree-N surface over the cell (see [`cell_ball`]).

use crate::math::PointEvaluator;
use crate::math::eval::{RGrad, SurfacePoint};
use crate::math::ring_eval::{Longitudes, RingEvaluator, RingValues};
use crate::math::simd::MulAdd;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex, OnceLock};

/// A cell of directions: θ range and (unwrapped) φ range, radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// θ range [θ₀, θ₁] (rad, 0 ≤ θ₀ < θ₁ ≤ π).
    pub theta: [f64; 2],
    /// φ range [φ₀, φ₁] (rad, unwrapped: may leave (−π, π]).
    pub phi: [f64; 2],
}

impl Cell {
    /// Centre direction (θ, φ); a cap cell at a pole has its centre at the pole.
    pub fn centre(&self) -> (f64, f64) {
        if self.theta[0] <= 0.0 {
            (0.0, 0.0)
        } else if self.theta[1] >= PI {
            (PI, 0.0)
        } else {
            (
                0.5 * (self.theta[0] + self.theta[1]),
                0.5 * (self.phi[0] + self.phi[1]),
            )
        }
    }

    /// Whether the cell is a polar cap or a sector of one (touches θ = 0 or θ = π).
    pub fn is_cap(&self) -> bool {
        self.theta[0] <= 0.0 || self.theta[1] >= PI
    }

    /// Geodesic covering radius from [`Self::centre`]: a cap's angular radius, else
    /// Δθ/2 + max sin θ · Δφ/2 (along a parallel, then a meridian).
    pub fn covering_radius(&self) -> f64 {
        if self.theta[0] <= 0.0 {
            return self.theta[1];
        }
        if self.theta[1] >= PI {
            return PI - self.theta[0];
        }
        0.5 * (self.theta[1] - self.theta[0]) + self.sin_max() * 0.5 * (self.phi[1] - self.phi[0])
    }

    /// max sin θ over [θ₀, θ₁]: 1 when the range holds π/2, else the larger end's sin θ.
    pub fn sin_max(&self) -> f64 {
        if self.theta[0] <= 0.5 * PI && self.theta[1] >= 0.5 * PI {
            1.0
        } else {
            self.theta[0].sin().max(self.theta[1].sin())
        }
    }

    /// Solid angle.
    pub fn solid_angle(&self) -> f64 {
        (self.theta[0].cos() - self.theta[1].cos()) * (self.phi[1] - self.phi[0])
    }

    /// The four quarters (a cap: four sectors).
    pub fn quarters(&self) -> [Cell; 4] {
        let tm = 0.5 * (self.theta[0] + self.theta[1]);
        let pm = 0.5 * (self.phi[0] + self.phi[1]);
        if self.is_cap() {
            let span = self.phi[1] - self.phi[0];
            if span >= 2.0 * PI - 1e-12 {
                let q = 0.25 * span;
                let p0 = self.phi[0];
                return [0, 1, 2, 3].map(|i| Cell {
                    theta: self.theta,
                    phi: [p0 + i as f64 * q, p0 + (i + 1) as f64 * q],
                });
            }
            // a sector of a cap: inner sector halves and the outer band's halves
            let (inner, outer) = if self.theta[0] <= 0.0 {
                ([0.0, tm], [tm, self.theta[1]])
            } else {
                ([tm, PI], [self.theta[0], tm])
            };
            return [
                Cell {
                    theta: inner,
                    phi: [self.phi[0], pm],
                },
                Cell {
                    theta: inner,
                    phi: [pm, self.phi[1]],
                },
                Cell {
                    theta: outer,
                    phi: [self.phi[0], pm],
                },
                Cell {
                    theta: outer,
                    phi: [pm, self.phi[1]],
                },
            ];
        }
        [
            Cell {
                theta: [self.theta[0], tm],
                phi: [self.phi[0], pm],
            },
            Cell {
                theta: [self.theta[0], tm],
                phi: [pm, self.phi[1]],
            },
            Cell {
                theta: [tm, self.theta[1]],
                phi: [self.phi[0], pm],
            },
            Cell {
                theta: [tm, self.theta[1]],
                phi: [pm, self.phi[1]],
            },
        ]
    }

    /// Centre for sub-cells of a cap (sectors): the middle of the sector.
    pub fn sample_direction(&self) -> (f64, f64) {
        if self.is_cap() && self.phi[1] - self.phi[0] < 2.0 * PI - 1e-12 {
            let t = if self.theta[0] <= 0.0 {
                0.5 * self.theta[1]
            } else {
                0.5 * (self.theta[0] + PI)
            };
            (t, 0.5 * (self.phi[0] + self.phi[1]))
        } else {
            self.centre()
        }
    }

    /// Covering radius about [`Self::sample_direction`].
    pub fn sample_covering_radius(&self) -> f64 {
        if self.is_cap() && self.phi[1] - self.phi[0] < 2.0 * PI - 1e-12 {
            // sector of a cap of radius a: from its mid-radius point, ≤ a/2 + a·Δφ/2
            let a = if self.theta[0] <= 0.0 {
                self.theta[1]
            } else {
                PI - self.theta[0]
            };
            0.5 * a + a * 0.5 * (self.phi[1] - self.phi[0])
        } else {
            self.covering_radius()
        }
    }
}

/// Unit vector of (θ, φ).
#[inline]
pub fn direction(theta: f64, phi: f64) -> [f64; 3] {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    [st * cp, st * sp, ct]
}

/// (θ, φ) of a non-zero vector, φ in (−π, π].
#[inline]
pub fn angles(v: [f64; 3]) -> (f64, f64) {
    (v[0].hypot(v[1]).atan2(v[2]), v[1].atan2(v[0]))
}

/// √(a² + b²) by a plain square root when a² + b² lies in [1e-290, 1e290] (no libm call;
/// about 1 ulp from `hypot`), else by `hypot` (no overflow or underflow).
#[inline(always)]
pub fn hypot_fast(a: f64, b: f64) -> f64 {
    let s = a * a + b * b;
    if (1e-290..=1e290).contains(&s) {
        s.sqrt()
    } else {
        a.hypot(b)
    }
}

/// Surface point, outward unit normal and |∇_S r| from r and its (θ, φ) derivatives.
/// `pole_grad`: at a pole (sin θ = 0) the gradient as r_θ at φ = 0 and at φ = π/2.
#[inline]
pub fn surface_from_grad(
    theta: f64,
    phi: f64,
    g: RGrad,
    pole_grad: Option<(f64, f64)>,
) -> ([f64; 3], [f64; 3], f64) {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    surface_from_trig(st, ct, sp, cp, g, pole_grad)
}

/// [`surface_from_grad`] from sin θ, cos θ, sin φ, cos φ.
#[inline]
pub fn surface_from_trig(
    st: f64,
    ct: f64,
    sp: f64,
    cp: f64,
    g: RGrad,
    pole_grad: Option<(f64, f64)>,
) -> ([f64; 3], [f64; 3], f64) {
    let u = [st * cp, st * sp, ct];
    let (grad, gn) = match pole_grad {
        Some((g0, g1)) => {
            // θ̂ at φ = 0 and at φ = π/2 on this pole
            let t0 = [ct, 0.0, 0.0];
            let t1 = [0.0, ct, 0.0];
            (
                [g0 * t0[0] + g1 * t1[0], g0 * t0[1] + g1 * t1[1], 0.0],
                hypot_fast(g0, g1),
            )
        }
        None => {
            let th = [ct * cp, ct * sp, -st];
            let ph = [-sp, cp, 0.0];
            let gp = g.dr_dphi / st;
            (
                [
                    g.dr_dtheta * th[0] + gp * ph[0],
                    g.dr_dtheta * th[1] + gp * ph[1],
                    g.dr_dtheta * th[2] + gp * ph[2],
                ],
                hypot_fast(g.dr_dtheta, gp),
            )
        }
    };
    let r = g.r;
    let n = [r * u[0] - grad[0], r * u[1] - grad[1], r * u[2] - grad[2]];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    (
        [r * u[0], r * u[1], r * u[2]],
        [n[0] / l, n[1] / l, n[2] / l],
        gn,
    )
}

/// Value, gradient and pole gradient at (θ, φ) through the batch API (one direction).
pub fn eval_point(ev: &PointEvaluator, theta: f64, phi: f64) -> (RGrad, Option<(f64, f64)>) {
    let s = theta.sin();
    if s.abs() < 1e-12 {
        let t = if theta < 1.0 { 0.0 } else { PI };
        let mut out = [RGrad::default(); 2];
        ev.eval_grad_batch(&[(t, 0.0), (t, 0.5 * PI)], &mut out);
        (out[0], Some((out[0].dr_dtheta, out[1].dr_dtheta)))
    } else {
        let mut out = [RGrad::default()];
        ev.eval_grad_batch(&[(theta, phi)], &mut out);
        (out[0], None)
    }
}

/// The surface of `ev` at `n` directions (`dir(i)`, in the file frame, any length), eight per
/// kernel call: `sink(i, r, point, outward unit normal, |∇_S r|)`. Allocates nothing.
pub fn surface_batch(
    ev: &PointEvaluator,
    n: usize,
    dir: impl Fn(usize) -> [f64; 3],
    mut sink: impl FnMut(usize, f64, [f64; 3], [f64; 3], f64),
) {
    let mut ds = [[0.0; 3]; 8];
    let mut sp = [SurfacePoint::default(); 8];
    for start in (0..n).step_by(8) {
        let len = (n - start).min(8);
        for (k, d) in ds[..len].iter_mut().enumerate() {
            *d = dir(start + k);
        }
        ev.eval_surface_dirs(&ds[..len], &mut sp[..len]);
        for k in 0..len {
            let p = &sp[k];
            if p.sin_theta <= 1e-12 {
                // at and next to a pole: the gradient from the pole's two meridians
                let (t, ph) = angles(ds[k]);
                let (g1, pole) = eval_point(ev, t, ph);
                let (xs, nrm, gn) = surface_from_grad(t, ph, g1, pole);
                sink(start + k, g1.r, xs, nrm, gn);
            } else {
                sink(start + k, p.r, p.point, p.normal, p.grad_norm);
            }
        }
    }
}

/// Bounds of a level over a cell, for [`cell_ball`].
#[derive(Debug, Clone, Copy)]
pub struct LevelBounds {
    /// Σ_n n² ‖r_n‖∞ of the (scaled) level: bound of the second derivative along great circles.
    pub second: f64,
    /// r_N ≥ `lower_factor` · r_level everywhere (certified; 1 for the top level).
    pub lower_factor: f64,
}

/// A ball (centre along the cell's sample direction u at distance t_m, radius ρ) that contains
/// every point t·x, x in the cell (geodesic radius δ about u), with
/// `lower_factor`·r_lo ≤ t ≤ r_hi, r_lo/hi = r(u) ∓ (δ|∇r(u)| + ½δ²·second) — so it contains
/// the degree-N surface over the cell (Taylor along great circles, Bernstein's inequality).
#[inline]
pub fn cell_ball(r: f64, gn: f64, delta: f64, b: LevelBounds) -> (f64, f64) {
    let e = delta * gn + 0.5 * delta * delta * b.second;
    if b.lower_factor >= 1.0 {
        // the surface itself: |t x − r y| ≤ |t − r| + r |x − y| ≤ e + r δ
        return (r, e + r * delta * (1.0 + 1e-12) + 1e-15 * r);
    }
    let hi = r + e;
    let lo = (b.lower_factor * (r - e)).max(0.0);
    let tm = 0.5 * (hi + lo);
    (
        tm,
        0.5 * (hi - lo) + tm * delta * (1.0 + 1e-12) + 1e-15 * hi,
    )
}

/// [`cell_ball`] from a certified range `[lo, hi]` of the level's r over the cell (r: its value
/// at the sample direction, δ the cell's covering radius about it): the ball contains every
/// point t·x, x in the cell, `lower_factor`·lo ≤ t ≤ hi.
#[inline]
pub fn cell_ball_range(lo: f64, hi: f64, r: f64, delta: f64, lower_factor: f64) -> (f64, f64) {
    if lower_factor >= 1.0 {
        let e = (hi - r).max(r - lo).max(0.0);
        return (r, e + r * delta * (1.0 + 1e-12) + 1e-15 * hi.abs());
    }
    let lo = (lower_factor * lo).max(0.0);
    let tm = 0.5 * (hi + lo);
    (
        tm,
        0.5 * (hi - lo) + tm * delta * (1.0 + 1e-12) + 1e-15 * hi.abs(),
    )
}

/// Radii j·b (b the bin size) of the caps [`RadialMap::max_over_cap`] answers from a table.
const CAP_STEPS: [usize; 5] = [1, 2, 4, 8, 16];

/// The f32 nearest `v` rounded up: the least f32 ≥ `v` (∞ above f32::MAX, NaN stays NaN).
#[inline]
fn f32_up(v: f64) -> f32 {
    let f = v as f32;
    if (f as f64) < v { f.next_up() } else { f }
}

/// Neighbourhood of a row of bins in [`RadialMap::dilate`]: source rows r0..=r1 and the column
/// window (lo, hi) relative to the bin's column, `None` for every column.
type DilationRow = (usize, usize, Option<(i64, i64)>);

/// The bound of one ring of sub-cells in [`RadialMap::build`]: covering radius `d` of its
/// sub-cells, `curv` = ½d²·S2, 1/sin θ of the ring.
#[derive(Debug, Clone, Copy)]
struct RingBounds {
    d: f64,
    curv: f64,
    inv_s: f64,
}

/// One ring of [`RadialMap::build`]: at each of its samples (r, ∂θr, ∂φr in `g`), the range
/// r ∓ ((d|∇r| + ½d²S2)(1 + 1e-12) + 1e-15|r|) folded into `lo`/`hi` of that longitude
/// (sample by sample: the bins' folds come after the bin's rings).
// F only names the dispatch path: the kernel wants its target features, not its fma
#[allow(clippy::extra_unused_type_parameters)]
fn ring_bounds_impl<F: MulAdd>(g: &RingValues, b: RingBounds, lo: &mut [f64], hi: &mut [f64]) {
    let n = lo.len();
    let (r, rt, rp) = (&g.r[..n], &g.r_t[..n], &g.r_p[..n]);
    let hi = &mut hi[..n];
    for j in 0..n {
        let gp = rp[j] * b.inv_s;
        let gn = (rt[j] * rt[j] + gp * gp).sqrt() * (1.0 + 1e-15);
        let e = (b.d * gn + b.curv) * (1.0 + 1e-12) + 1e-15 * r[j].abs();
        lo[j] = lo[j].min(r[j] - e);
        hi[j] = hi[j].max(r[j] + e);
    }
}

crate::dispatch_kernel!(fn ring_bounds(g: &RingValues, b: RingBounds, lo: &mut [f64], hi: &mut [f64]) => ring_bounds_impl);

/// The neighbourhood of each row of an `nt` × 2`nt` [`RadialMap`] for [`RadialMap::dilate`]:
/// (r0, r1, None) when it takes every column of rows r0..=r1, else the column window (lo, hi)
/// relative to the bin's own column (the union over the row's bins of the windows `for_cols`
/// gives for [p0 − Δφ, p1 + Δφ]). The same for every shape: planned once per `nt`.
fn dilation_rows(nt: usize) -> Arc<Vec<DilationRow>> {
    type Cache = Mutex<HashMap<usize, Arc<Vec<DilationRow>>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(r) = cache.lock().ok().and_then(|m| m.get(&nt).cloned()) {
        return r;
    }
    let nph = 2 * nt;
    let bin = PI / nt as f64;
    let dph = 2.0 * PI / nph as f64;
    let r = bin;
    let rows: Vec<DilationRow> = (0..nt)
        .map(|it| {
            let t0 = it as f64 * bin;
            let t1 = t0 + bin;
            let r0 = ((t0 - r) / bin).floor().max(0.0) as usize;
            let r1 = (((t1 + r) / bin).floor() as usize).min(nt - 1);
            let smin = t0.sin().min(t1.sin());
            if t0 - r <= 0.0 || t1 + r >= PI || r.sin() >= smin {
                return (r0, r1, None);
            }
            let dphi = (r.sin() / smin).asin();
            let (mut lo, mut hi) = (i64::MAX, i64::MIN);
            for ip in 0..nph {
                let p0 = -PI + ip as f64 * dph;
                let i0 = ((p0 - dphi + PI) / dph).floor() as i64;
                let i1 = ((p0 + dph + dphi + PI) / dph).floor() as i64;
                lo = lo.min(i0 - ip as i64);
                hi = hi.max(i1 - ip as i64);
            }
            if hi - lo + 1 >= nph as i64 {
                (r0, r1, None)
            } else {
                (r0, r1, Some((lo, hi)))
            }
        })
        .collect();
    let rows = Arc::new(rows);
    if let Ok(mut m) = cache.lock() {
        if m.len() > 64 {
            m.clear();
        }
        m.insert(nt, rows.clone());
    }
    rows
}

/// Widest column window [`RadialMap::dilate`] takes as shifted maxima (w − 1 passes over the
/// row) rather than by van Herk's prefix and suffix maxima (three passes, sequential).
const NARROW_WINDOW: usize = 12;

/// (min, max) of a row, in four running lanes (exact: min and max do not round).
#[inline]
fn row_min_max(v: &[f64]) -> (f64, f64) {
    let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    for &x in chunks.remainder() {
        lo[0] = lo[0].min(x);
        hi[0] = hi[0].max(x);
    }
    (
        lo[0].min(lo[1]).min(lo[2].min(lo[3])),
        hi[0].max(hi[1]).max(hi[2].max(hi[3])),
    )
}

/// [`RadialMap::dilate`] on rows of `nph` bins.
// F only names the dispatch path: the kernel wants its target features, not its fma
#[allow(clippy::extra_unused_type_parameters)]
fn dilate_rows_impl<F: MulAdd>(
    nph: usize,
    rows: &[DilationRow],
    src: &[f64],
    out: &mut [f64],
    scratch: &mut DilateScratch,
) {
    for (row, (m, flat)) in scratch
        .rowmax
        .iter_mut()
        .zip(scratch.flat.iter_mut())
        .enumerate()
    {
        let (lo, hi) = row_min_max(&src[row * nph..(row + 1) * nph]);
        *m = hi;
        *flat = lo == hi;
    }
    for (it, &(r0, r1, win)) in rows.iter().enumerate() {
        let orow = &mut out[it * nph..(it + 1) * nph];
        let all_rows = || {
            scratch.rowmax[r0..=r1]
                .iter()
                .fold(f64::NEG_INFINITY, |a, &b| a.max(b))
        };
        let Some((lo, hi)) = win else {
            // every column of rows r0..=r1
            orow.fill(all_rows());
            continue;
        };
        if scratch.flat[r0..=r1].iter().all(|&f| f) {
            orow.fill(all_rows());
            continue;
        }
        let w = (hi - lo + 1) as usize;
        let col = &mut scratch.col[..nph];
        col.copy_from_slice(&src[r0 * nph..(r0 + 1) * nph]);
        for row in r0 + 1..=r1 {
            for (c, &v) in col.iter_mut().zip(&src[row * nph..(row + 1) * nph]) {
                *c = c.max(v);
            }
        }
        // ext[k] = col[(k + lo) mod nph], k < nph + w − 1
        let n = nph + w - 1;
        let (mut k, mut c) = (0, lo.rem_euclid(nph as i64) as usize);
        while k < n {
            let len = (nph - c).min(n - k);
            scratch.ext[k..k + len].copy_from_slice(&col[c..c + len]);
            k += len;
            c = 0;
        }
        let ext = &scratch.ext[..n];
        if w <= NARROW_WINDOW {
            orow.copy_from_slice(&ext[..nph]);
            for s in 1..w {
                for (o, &e) in orow.iter_mut().zip(&ext[s..s + nph]) {
                    *o = o.max(e);
                }
            }
            continue;
        }
        // van Herk / Gil–Werman: prefix and suffix maxima within blocks of w
        let (g, h) = (&mut scratch.pre[..n], &mut scratch.suf[..n]);
        for b0 in (0..n).step_by(w) {
            let b1 = (b0 + w).min(n);
            g[b0] = ext[b0];
            for k in b0 + 1..b1 {
                g[k] = g[k - 1].max(ext[k]);
            }
            h[b1 - 1] = ext[b1 - 1];
            for k in (b0..b1 - 1).rev() {
                h[k] = h[k + 1].max(ext[k]);
            }
        }
        for (ip, o) in orow.iter_mut().enumerate() {
            *o = h[ip].max(g[ip + w - 1]);
        }
    }
}

crate::dispatch_kernel!(fn dilate_rows(nph: usize, rows: &[DilationRow], src: &[f64], out: &mut [f64], scratch: &mut DilateScratch) => dilate_rows_impl);

/// Scratch rows of [`RadialMap::dilate`].
struct DilateScratch {
    rowmax: Vec<f64>,
    /// Whether the row is one value.
    flat: Vec<bool>,
    col: Vec<f64>,
    ext: Vec<f64>,
    pre: Vec<f64>,
    suf: Vec<f64>,
}

/// Certified bounds of a level's r over bins of directions (a uniform θ × φ grid, planned
/// once per shape and level), and of its maximum over caps of directions.
///
/// Each bin is sampled at the centres of `sub × sub` sub-cells; over a sub-cell of covering
/// radius h about its sample s, |r(v) − r(s)| ≤ h|∇r(s)| + ½h²·S2 (Taylor along the great
/// circle from s, |d²r/dt²| ≤ S2 = Σ n²‖r_n‖∞ by Bernstein's inequality), so the bin's
/// `[lo, hi]` holds r over the whole bin. The cap table holds, for each bin and each radius
/// R = j·b, the largest `hi` over the bins that meet the R-neighbourhood of the bin (computed by
/// repeated dilation by b: the b-neighbourhood of the (j·b)-neighbourhood contains the
/// ((j + 1)·b)-neighbourhood on the sphere); the queries read it in f32, each entry rounded up.
#[derive(Debug, Clone)]
pub struct RadialMap {
    nt: usize,
    nph: usize,
    bin: f64,
    dph: f64,
    lo: Vec<f64>,
    hi: Vec<f64>,
    global_hi: f64,
    /// sin of each cap radius j·b (shrunk by 4e-12 relative; ∞ past π/2): a cap of angular
    /// radius asin(s)·(1 + 1e-12) fits in radius j·b when s ≤ this.
    cap_sin: [f64; CAP_STEPS.len()],
    /// cos(k·b), k = 1..nt − 1 (descending): the row of a direction from its cos θ.
    row_cos: Vec<f64>,
    /// tan(k·Δφ), k = 1..nph/4 − 1: the column inside a quadrant (empty when nph % 4 ≠ 0).
    col_tan: Vec<f64>,
    /// The query tables ([`Self::pack_cap_queries`], made at the end of [`Self::build`]).
    query: CapQuery,
}

/// What the cap queries read: the cap tables in f32 and the bin lookup's starting points.
#[derive(Debug, Clone, Default)]
struct CapQuery {
    /// Cap table k (radius `CAP_STEPS[k]`·b) at `[k·nb, (k + 1)·nb)`, each entry the f64 bound
    /// of `RadialMap::cap_tables` rounded UP to f32 (never below it: an upper bound still).
    caps: Vec<f32>,
    /// Per cell i of cos θ ∈ (1 − 2(i + 1)/M, 1 − 2i/M] (M = `row_start.len()`): a row index
    /// ≤ the row of every direction in the cell (the count of `row_cos` ≥ 1 − 2i/M + 1e-9).
    row_start: Vec<u16>,
    /// Per cell j of t = b/(a + b) ∈ [j/M, (j + 1)/M) inside a quadrant (M = `col_start.len()`):
    /// a column ≤ the column of every direction in the cell.
    col_start: Vec<u16>,
}

impl RadialMap {
    /// The map of the surface `ev` (S2 = `second`) on `nt` × 2`nt` bins, `sub` × `sub`
    /// samples per bin.
    pub fn build(ev: &PointEvaluator, second: f64, nt: usize, sub: usize) -> Self {
        let nt = nt.max(4);
        let sub = sub.max(1);
        let nph = 2 * nt;
        let bin = PI / nt as f64;
        let dph = 2.0 * PI / nph as f64;
        let (st, sp) = (bin / sub as f64, dph / sub as f64);
        let nb = nt * nph;
        let mut lo = vec![f64::INFINITY; nb];
        let mut hi = vec![f64::NEG_INFINITY; nb];
        if ev.degree() == 0 {
            // a sphere: r is its mean everywhere, ∇r = 0
            let r = ev.eval(0.5 * PI, 0.0);
            let e = 1e-15 * r.abs();
            lo.fill(r - e);
            hi.fill(r + e);
        } else {
            // the samples are a regular grid: the sub-cell centres, row by row (a ring at a
            // time: math::ring_eval's Fourier coefficients per ring, the longitudes' tables
            // shared by every shape), the bounds sample by sample and into the bins per bin row
            let ncol = nph * sub;
            let lon = Longitudes::centred(ncol, ev.degree(), true);
            let mut ring = RingEvaluator::new(ev.coeffs());
            let mut g = RingValues::default();
            let (mut acc_lo, mut acc_hi) =
                (vec![f64::INFINITY; ncol], vec![f64::NEG_INFINITY; ncol]);
            for a in 0..nt * sub {
                let t0 = a as f64 * st;
                let t1 = (t0 + st).min(PI);
                let t = 0.5 * (t0 + t1);
                let (s, c) = t.sin_cos();
                // covering radius of the sub-cell about its centre (Cell::sample_covering_radius)
                let d = if t0 <= 0.0 {
                    0.5 * t1 + t1 * 0.5 * sp
                } else if t1 >= PI {
                    0.5 * (PI - t0) + (PI - t0) * 0.5 * sp
                } else {
                    let smax = if t0 <= 0.5 * PI && t1 >= 0.5 * PI {
                        1.0
                    } else {
                        t0.sin().max(t1.sin())
                    };
                    0.5 * (t1 - t0) + smax * 0.5 * sp
                };
                let row = (a / sub) * nph;
                ring.ring(c, s, &lon, false, &mut g);
                let bounds = RingBounds {
                    d,
                    curv: 0.5 * d * d * second,
                    inv_s: 1.0 / s,
                };
                ring_bounds(&g, bounds, &mut acc_lo, &mut acc_hi);
                if (a + 1) % sub == 0 {
                    // the bin row's last ring: fold its sub × sub samples into the bins
                    let bins = lo[row..row + nph].iter_mut().zip(&mut hi[row..row + nph]);
                    for ((l, h), (al, ah)) in
                        bins.zip(acc_lo.chunks_exact(sub).zip(acc_hi.chunks_exact(sub)))
                    {
                        *l = al.iter().fold(*l, |x, &y| x.min(y));
                        *h = ah.iter().fold(*h, |x, &y| x.max(y));
                    }
                    acc_lo.fill(f64::INFINITY);
                    acc_hi.fill(f64::NEG_INFINITY);
                }
            }
        }
        let global_hi = hi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut m = RadialMap {
            nt,
            nph,
            bin,
            dph,
            lo,
            hi,
            global_hi,
            cap_sin: CAP_STEPS.map(|j| {
                let a = j as f64 * bin;
                if a >= 1.58 {
                    f64::INFINITY
                } else {
                    (a * (1.0 - 4e-12)).min(0.5 * PI).sin()
                }
            }),
            row_cos: (1..nt).map(|k| (k as f64 * bin).cos()).collect(),
            col_tan: if nph.is_multiple_of(4) {
                (1..nph / 4).map(|k| (k as f64 * dph).tan()).collect()
            } else {
                vec![]
            },
            query: CapQuery::default(),
        };
        let caps = if ev.degree() == 0 {
            // a constant map: every maximum over bins is the constant (what dilate gives)
            vec![m.hi.clone(); CAP_STEPS.len()]
        } else {
            m.cap_tables()
        };
        m.pack_cap_queries(&caps);
        m
    }

    /// The cap tables: `hi` dilated 1, 2, 4, 8, 16 times (each dilation writes the next
    /// table or a scratch table: nothing is copied).
    fn cap_tables(&self) -> Vec<Vec<f64>> {
        let nb = self.nt * self.nph;
        let rows = dilation_rows(self.nt);
        let mut scratch = DilateScratch {
            rowmax: vec![0.0; self.nt],
            flat: vec![false; self.nt],
            col: vec![0.0; self.nph],
            ext: vec![0.0; 2 * self.nph],
            pre: vec![0.0; 2 * self.nph],
            suf: vec![0.0; 2 * self.nph],
        };
        let mut caps: Vec<Vec<f64>> = Vec::with_capacity(CAP_STEPS.len());
        // the last dilation when it is not a cap table, and the next one's output
        let (mut last, mut next) = (vec![], vec![]);
        let mut j = 0;
        for &step in &CAP_STEPS {
            while j < step {
                let src: &[f64] = match (j, caps.len()) {
                    (0, _) => &self.hi,
                    (_, k) if k > 0 && CAP_STEPS[k - 1] == j => &caps[k - 1],
                    _ => &last,
                };
                j += 1;
                if j == step {
                    let mut out = vec![0.0; nb];
                    self.dilate(&rows, src, &mut out, &mut scratch);
                    caps.push(out);
                } else {
                    next.resize(nb, 0.0);
                    self.dilate(&rows, src, &mut next, &mut scratch);
                    std::mem::swap(&mut last, &mut next);
                }
            }
        }
        caps
    }

    /// The cap tables in f32 rounded outward and the bin lookup's tables ([`CapQuery`]), from
    /// the f64 cap tables `tables` (one per cap radius) and `row_cos`, `col_tan`.
    fn pack_cap_queries(&mut self, tables: &[Vec<f64>]) {
        let mut caps = Vec::with_capacity(tables.iter().map(Vec::len).sum());
        for t in tables {
            caps.extend(t.iter().map(|&v| f32_up(v)));
        }
        // a start may be any index ≤ the true one: saturating to u16 keeps it valid
        let m = 4 * self.nt;
        let row_start = (0..m)
            .map(|i| {
                let c_max = 1.0 - 2.0 * i as f64 / m as f64 + 1e-9;
                let n = self.row_cos.partition_point(|&t| t >= c_max);
                n.min(u16::MAX as usize) as u16
            })
            .collect();
        let mc = 2 * self.col_tan.len().max(1);
        let col_start = (0..mc)
            .map(|j| {
                let t_min = j as f64 / mc as f64 - 1e-9;
                let n = self.col_tan.partition_point(|&t| t / (1.0 + t) <= t_min);
                n.min(u16::MAX as usize) as u16
            })
            .collect();
        self.query = CapQuery {
            caps,
            row_start,
            col_start,
        };
    }

    /// Bins of row `it` whose φ range meets [p0, p1] (unwrapped): `f(bin index)`.
    #[inline]
    fn for_cols(&self, it: usize, p0: f64, p1: f64, full: bool, mut f: impl FnMut(usize)) {
        let row = it * self.nph;
        let i0 = ((p0 + PI) / self.dph).floor() as i64;
        let i1 = ((p1 + PI) / self.dph).floor() as i64;
        if full || i1 - i0 + 1 >= self.nph as i64 {
            (0..self.nph).for_each(|i| f(row + i));
        } else {
            let mut i = i0.rem_euclid(self.nph as i64) as usize;
            for _ in i0..=i1 {
                f(row + i);
                i += 1;
                if i == self.nph {
                    i = 0;
                }
            }
        }
    }

    /// out[b] = max of `src` over the bins meeting the b-neighbourhood of bin b (`rows`:
    /// [`dilation_rows`]). Maxima are exact, so their order is free: per row of bins the max
    /// over its source rows first, then one circular window max over the columns (shifted
    /// maxima for narrow windows, van Herk / Gil–Werman for wide ones); a row whose source
    /// rows are each one value is their max.
    fn dilate(
        &self,
        rows: &[DilationRow],
        src: &[f64],
        out: &mut [f64],
        scratch: &mut DilateScratch,
    ) {
        dilate_rows(self.nph, rows, src, out, scratch);
    }

    /// Certified (min, max) of r over the directions of `c`.
    pub fn range_over_cell(&self, c: &Cell) -> (f64, f64) {
        let r0 = ((c.theta[0] / self.bin).floor().max(0.0) as usize).min(self.nt - 1);
        let r1 = ((c.theta[1] / self.bin).floor().max(0.0) as usize).min(self.nt - 1);
        let full = c.phi[1] - c.phi[0] >= 2.0 * PI - 1e-12;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for row in r0..=r1 {
            self.for_cols(row, c.phi[0], c.phi[1], full, |k| {
                lo = lo.min(self.lo[k]);
                hi = hi.max(self.hi[k]);
            });
        }
        (lo, hi)
    }

    /// Certified upper bound of r over the directions within angle `a` of `u` (any length).
    #[inline]
    pub fn max_over_cap(&self, u: &[f64; 3], a: f64) -> f64 {
        let Some(k) = CAP_STEPS.iter().position(|&j| j as f64 * self.bin >= a) else {
            return self.global_hi;
        };
        let (t, p) = angles(*u);
        let it = ((t / self.bin) as usize).min(self.nt - 1);
        let ip = (((p + PI) / self.dph) as usize).min(self.nph - 1);
        self.cap_entry(k, it * self.nph + ip)
    }

    /// Entry `bin` of cap table `k` (f32, rounded up), as f64.
    #[inline(always)]
    fn cap_entry(&self, k: usize, bin: usize) -> f64 {
        self.query.caps[k * self.nt * self.nph + bin] as f64
    }

    /// Bin of the direction `u` (any length, not zero) by comparisons with the bin edges'
    /// cosines and tangents (no inverse trigonometry); a direction on an edge may go to either
    /// side (both bins' closures hold it).
    #[inline]
    fn bin_of(&self, u: &[f64; 3]) -> usize {
        let [x, y, z] = *u;
        self.bin_of_len(u, (x * x + y * y + z * z).sqrt())
    }

    /// [`Self::bin_of`] for `u` of length `l` (computed as √(x² + y² + z²), left to right).
    /// The row and column are the counts of `row_cos` ≥ cos θ and of `col_tan` under the
    /// quadrant's tangent (the same comparisons as a binary search, so the same bin), each
    /// counted up from a start read from [`CapQuery`] (≤ 3 steps on the 64 × 128 grid).
    #[inline]
    fn bin_of_len(&self, u: &[f64; 3], l: f64) -> usize {
        let [x, y, z] = *u;
        if self.col_tan.is_empty() {
            let (t, p) = angles(*u);
            let it = ((t / self.bin) as usize).min(self.nt - 1);
            let ip = (((p + PI) / self.dph) as usize).min(self.nph - 1);
            return it * self.nph + ip;
        }
        let q = &self.query;
        let c = z / l;
        let m = q.row_start.len();
        let cell = (((1.0 - c) * (0.5 * m as f64)) as usize).min(m - 1);
        let mut it = q.row_start[cell] as usize;
        while it < self.row_cos.len() && c <= self.row_cos[it] {
            it += 1;
        }
        // ψ = φ + π is the angle of (−x, −y) in [0, 2π); quadrant, then (a, b) rotated into it
        let (xx, yy) = (-x, -y);
        let (qd, a, b) = if yy >= 0.0 {
            if xx > 0.0 { (0, xx, yy) } else { (1, yy, -xx) }
        } else if xx < 0.0 {
            (2, -xx, -yy)
        } else {
            (3, -yy, xx)
        };
        let mc = q.col_start.len();
        let cell = ((b / (a + b) * mc as f64) as usize).min(mc - 1);
        let mut col = q.col_start[cell] as usize;
        while col < self.col_tan.len() && self.col_tan[col] * a <= b {
            col += 1;
        }
        it * self.nph + qd * (self.nph / 4) + col
    }

    /// Index of the smallest tabled cap radius whose sine is ≥ `s` (`CAP_STEPS.len()`: none).
    #[inline(always)]
    fn cap_index(&self, s: f64) -> usize {
        // cap_sin ascends: the entries s is within are a suffix (NaN: none, the global bound)
        CAP_STEPS.len()
            - self
                .cap_sin
                .iter()
                .map(|&t| (s <= t) as usize)
                .sum::<usize>()
    }

    /// [`Self::max_over_cap`] for the cap of angular radius asin(`s`) (0 ≤ s < 1) about `u`,
    /// without inverse trigonometry.
    #[inline]
    pub fn max_over_cap_sin(&self, u: &[f64; 3], s: f64) -> f64 {
        let k = self.cap_index(s);
        if k == CAP_STEPS.len() {
            return self.global_hi;
        }
        self.cap_entry(k, self.bin_of(u))
    }

    /// [`Self::max_over_cap_sin`] for `u` of length `l` = √(x² + y² + z²) (left to right, as
    /// `Vector3::norm`).
    #[inline]
    pub fn max_over_cap_sin_len(&self, u: &[f64; 3], l: f64, s: f64) -> f64 {
        match self.cap_slot(u, l, s) {
            Some(i) => self.cap_at(i),
            None => self.global_hi,
        }
    }

    /// Where [`Self::max_over_cap_sin_len`] reads its bound: an index for [`Self::cap_at`], or
    /// `None` for the global bound [`Self::max`]. Split from the load so that a caller can
    /// find several indices before it loads (the loads, often cache misses, then overlap).
    #[inline]
    pub fn cap_slot(&self, u: &[f64; 3], l: f64, s: f64) -> Option<usize> {
        let k = self.cap_index(s);
        (k < CAP_STEPS.len()).then(|| k * self.nt * self.nph + self.bin_of_len(u, l))
    }

    /// The table entry at `slot` ([`Self::cap_slot`]), as f64.
    #[inline(always)]
    pub fn cap_at(&self, slot: usize) -> f64 {
        self.query.caps[slot] as f64
    }

    /// Certified upper bound of r over the sphere.
    pub fn max(&self) -> f64 {
        self.global_hi
    }
}

/// One node.
#[derive(Debug, Clone, Copy)]
pub struct Node {
    /// The cell of directions the node stands for.
    pub cell: Cell,
    /// Sample direction (unit, SH frame).
    pub dir: [f64; 3],
    /// r at the sample direction (length units of the shape).
    pub radius: f64,
    /// Surface point r·dir (SH frame).
    pub point: [f64; 3],
    /// Outward unit normal (SH frame).
    pub normal: [f64; 3],
    /// |∇_S r| at the node.
    pub grad_norm: f64,
    /// Area of the surface over the cell.
    pub area: f64,
    /// Centre of the covering ball (SH frame) and its radius ([`cell_ball`]).
    pub ball_centre: [f64; 3],
    /// Radius of the covering ball.
    pub ball_radius: f64,
    /// The cell's covering radius about `dir` ([`Cell::sample_covering_radius`], the same f64).
    pub delta: f64,
    /// max sin θ over the cell's θ range (1 when it spans the equator), as the detection's
    /// linear term uses it; made once here so that no test calls `sin`.
    pub sin_max: f64,
}

/// A node's covering ball alone ([`Node::ball_centre`], [`Node::ball_radius`], the same f64
/// values): the cap tests scan these, 32 bytes a node instead of a whole [`Node`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct Ball {
    /// Centre (SH frame).
    pub centre: [f64; 3],
    /// Radius.
    pub radius: f64,
}

impl Ball {
    /// The ball of `n`.
    pub fn of(n: &Node) -> Self {
        Ball {
            centre: n.ball_centre,
            radius: n.ball_radius,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Ring {
    count: u32,
    first_slot: u32,
}

/// Source of [`NodeSet::id`].
static NEXT_SET_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// The nodes of one level.
#[derive(Debug, Clone)]
pub struct NodeSet {
    /// N_p of Eq. 7.
    pub equator_points: usize,
    /// d_p = 2π r̄ / N_p (r̄: mean radius of the level).
    pub spacing: f64,
    dtheta: f64,
    rings: Vec<Ring>,
    /// Node range of each base slot (a base node and its NINT extras).
    slots: Vec<[u32; 2]>,
    /// The nodes, ring by ring (a base node followed by its NINT extras).
    pub nodes: Vec<Node>,
    /// `balls[j]` = the ball of `nodes[j]` ([`NodeSet::balls`]); made with the nodes.
    balls: Vec<Ball>,
    /// [`NodeSet::id`].
    id: u64,
}

impl NodeSet {
    /// Nodes of the surface `ev` with `np` points on the equator (≥ 4); `nint`: add the extra
    /// points of the NINT rule (at most `max_extra` per direction).
    pub fn build(
        ev: &PointEvaluator,
        mean_radius: f64,
        np: usize,
        b: LevelBounds,
        nint: bool,
        map: Option<&RadialMap>,
    ) -> Self {
        let np = np.max(4);
        let k_rings = (np / 2).max(2);
        let dtheta = PI / k_rings as f64;
        let dp = 2.0 * PI * mean_radius / np as f64;
        let counts: Vec<usize> = (0..=k_rings)
            .map(|k| {
                if k == 0 || k == k_rings {
                    1
                } else {
                    ((np as f64 * (k as f64 * dtheta).sin()).round() as usize).max(1)
                }
            })
            .collect();
        // base node radii for the NINT rule
        let mut base_dirs = Vec::new();
        for (k, &n) in counts.iter().enumerate() {
            for i in 0..n {
                base_dirs.push(direction(k as f64 * dtheta, 2.0 * PI * i as f64 / n as f64));
            }
        }
        let mut base_r = vec![0.0; base_dirs.len()];
        ev.eval_dirs(&base_dirs, &mut base_r);
        let mut ring_start = Vec::with_capacity(counts.len());
        let mut acc = 0;
        for &n in &counts {
            ring_start.push(acc);
            acc += n;
        }
        let max_extra = 6usize;
        let mut cells = Vec::new();
        let mut slots = Vec::with_capacity(base_dirs.len());
        let mut rings = Vec::with_capacity(counts.len());
        for (k, &n) in counts.iter().enumerate() {
            rings.push(Ring {
                count: n as u32,
                first_slot: slots.len() as u32,
            });
            let tk = k as f64 * dtheta;
            for i in 0..n {
                let start = cells.len() as u32;
                if n == 1 {
                    let theta = if k == 0 {
                        [0.0, 0.5 * dtheta]
                    } else {
                        [PI - 0.5 * dtheta, PI]
                    };
                    cells.push(Cell {
                        theta,
                        phi: [-PI, PI],
                    });
                } else {
                    let r0 = base_r[ring_start[k] + i];
                    let (mut pt, mut pp) = (0usize, 0usize);
                    if nint && dp > 0.0 {
                        let r1 = base_r[ring_start[k] + (i + 1) % n];
                        pp = (((r1 - r0).abs() / dp).round() as usize).min(max_extra);
                        if k + 1 < counts.len() {
                            let n2 = counts[k + 1];
                            // Eq. 8: the nearest node on the next ring
                            let j = ((i as f64 * n2 as f64 / n as f64).round() as usize) % n2;
                            let r2 = base_r[ring_start[k + 1] + j];
                            pt = (((r2 - r0).abs() / dp).round() as usize).min(max_extra);
                        }
                    }
                    let th = [(tk - 0.5 * dtheta).max(0.0), (tk + 0.5 * dtheta).min(PI)];
                    let w = 2.0 * PI / n as f64;
                    let ph = [(i as f64 - 0.5) * w, (i as f64 + 0.5) * w];
                    for a in 0..=pt {
                        for c in 0..=pp {
                            let fa = (th[1] - th[0]) / (pt + 1) as f64;
                            let fc = (ph[1] - ph[0]) / (pp + 1) as f64;
                            cells.push(Cell {
                                theta: [th[0] + a as f64 * fa, th[0] + (a + 1) as f64 * fa],
                                phi: [ph[0] + c as f64 * fc, ph[0] + (c + 1) as f64 * fc],
                            });
                        }
                    }
                }
                slots.push([start, cells.len() as u32]);
            }
        }
        let mut nodes = Vec::with_capacity(cells.len());
        make_nodes(ev, &cells, b, map, |_, n| nodes.push(n));
        let balls = nodes.iter().map(Ball::of).collect();
        NodeSet {
            equator_points: np,
            spacing: dp,
            dtheta,
            rings,
            slots,
            nodes,
            balls,
            id: NEXT_SET_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }

    /// An identity of this set, unique among the sets built in the process (a clone keeps it:
    /// it holds the same nodes). Caches of things made from a set's cells key on it.
    #[inline]
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The nodes' covering balls, in the order of [`NodeSet::nodes`] (same values).
    #[inline]
    pub fn balls(&self) -> &[Ball] {
        debug_assert_eq!(self.balls.len(), self.nodes.len());
        &self.balls
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the set has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Calls `f` with the index of every node whose cell may intersect `c` (a superset: whole
    /// base slots whose range meets `c`). Indices may repeat across calls, not within one.
    pub fn for_each_meeting(&self, c: &Cell, mut f: impl FnMut(usize)) {
        let eps = 1e-12;
        let nr = self.rings.len() as i64;
        let k0 = ((c.theta[0] / self.dtheta - 0.5 - eps).floor() as i64 + 1).max(0);
        let k1 = ((c.theta[1] / self.dtheta + 0.5 + eps).ceil() as i64 - 1).min(nr - 1);
        let full = c.phi[1] - c.phi[0] >= 2.0 * PI - 1e-12;
        for k in k0..=k1 {
            let ring = self.rings[k as usize];
            let n = ring.count as i64;
            let (i0, i1) = if full || n == 1 {
                (0, n - 1)
            } else {
                let w = 2.0 * PI / n as f64;
                let i0 = (c.phi[0] / w - 0.5 - eps).floor() as i64 + 1;
                let i1 = (c.phi[1] / w + 0.5 + eps).ceil() as i64 - 1;
                if i1 - i0 + 1 >= n {
                    (0, n - 1)
                } else {
                    (i0, i1)
                }
            };
            for i in i0..=i1 {
                let s = ring.first_slot as usize + i.rem_euclid(n) as usize;
                let [a, b] = self.slots[s];
                for j in a..b {
                    f(j as usize);
                }
            }
        }
    }
}

/// A node of `ev` over cell `c`.
pub fn make_node(ev: &PointEvaluator, c: Cell, b: LevelBounds, map: Option<&RadialMap>) -> Node {
    let (t, p) = c.sample_direction();
    let (g, pole) = eval_point(ev, t, p);
    node_from_eval(c, t, p, g, pole, b, map)
}

fn node_from_eval(
    c: Cell,
    t: f64,
    p: f64,
    g: RGrad,
    pole: Option<(f64, f64)>,
    b: LevelBounds,
    map: Option<&RadialMap>,
) -> Node {
    let (point, normal, gn) = surface_from_grad(t, p, g, pole);
    let delta = c.sample_covering_radius();
    let (tm, rho) = match map {
        Some(m) => {
            let e = delta * gn + 0.5 * delta * delta * b.second;
            let (lo, hi) = m.range_over_cell(&c);
            cell_ball_range(
                (g.r - e).max(lo),
                (g.r + e).min(hi),
                g.r,
                delta,
                b.lower_factor,
            )
        }
        None => cell_ball(g.r, gn, delta, b),
    };
    let dir = direction(t, p);
    let jac = g.r * (g.r * g.r + gn * gn).sqrt();
    Node {
        cell: c,
        dir,
        radius: g.r,
        point,
        normal,
        grad_norm: gn,
        area: jac * c.solid_angle(),
        ball_centre: [tm * dir[0], tm * dir[1], tm * dir[2]],
        ball_radius: rho,
        delta,
        sin_max: c.sin_max(),
    }
}

/// [`make_node`] for many cells, eight directions per kernel call (cells whose sample
/// direction is a pole go one by one): `sink(i, node of cells[i])`. With `map`, each ball is
/// built from the tighter of the Taylor range and the map's range over the cell. Allocates
/// nothing.
pub fn make_nodes(
    ev: &PointEvaluator,
    cells: &[Cell],
    b: LevelBounds,
    map: Option<&RadialMap>,
    mut sink: impl FnMut(usize, Node),
) {
    let mut ang = [(0.0, 0.0); 8];
    let mut idx = [0usize; 8];
    let mut g = [RGrad::default(); 8];
    let mut len = 0;
    let flush =
        |ang: &[(f64, f64)], idx: &[usize], g: &mut [RGrad], sink: &mut dyn FnMut(usize, Node)| {
            ev.eval_grad_batch(ang, g);
            for k in 0..ang.len() {
                let (t, p) = ang[k];
                sink(
                    idx[k],
                    node_from_eval(cells[idx[k]], t, p, g[k], None, b, map),
                );
            }
        };
    for (i, c) in cells.iter().enumerate() {
        let (t, p) = c.sample_direction();
        if t.sin().abs() < 1e-12 {
            sink(i, make_node(ev, *c, b, map));
            continue;
        }
        ang[len] = (t, p);
        idx[len] = i;
        len += 1;
        if len == 8 {
            flush(&ang, &idx, &mut g, &mut sink);
            len = 0;
        }
    }
    if len > 0 {
        flush(&ang[..len], &idx[..len], &mut g[..len], &mut sink);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ShCoeffs;

    #[test]
    fn sphere_nodes_tile_the_sphere() {
        let ev = PointEvaluator::new(&ShCoeffs::sphere(2.0, 0));
        let b = LevelBounds {
            second: 0.0,
            lower_factor: 1.0,
        };
        for np in [8, 17, 40] {
            let s = NodeSet::build(&ev, 2.0, np, b, true, None);
            let area: f64 = s.nodes.iter().map(|n| n.area).sum();
            assert!((area / (16.0 * PI) - 1.0).abs() < 1e-12, "np {np}: {area}");
            let omega: f64 = s.nodes.iter().map(|n| n.cell.solid_angle()).sum();
            assert!((omega / (4.0 * PI) - 1.0).abs() < 1e-12);
            // every node is found from its own cell
            for (i, n) in s.nodes.iter().enumerate() {
                let mut hit = false;
                s.for_each_meeting(&n.cell, |j| hit |= j == i);
                assert!(hit, "node {i}");
            }
        }
    }

    #[test]
    fn cap_tables_are_the_windowed_maxima_bin_by_bin() {
        // the production grid (64 × 128): its rows take every column, wide windows (van Herk)
        // and narrow ones (shifted maxima)
        let nt = 64;
        let rows = dilation_rows(nt);
        let widths: Vec<i64> = rows
            .iter()
            .filter_map(|&(_, _, w)| w.map(|(lo, hi)| hi - lo + 1))
            .collect();
        assert!(widths.len() < nt, "no row takes every column");
        assert!(widths.iter().any(|&w| w as usize > NARROW_WINDOW));
        assert!(widths.iter().any(|&w| w as usize <= NARROW_WINDOW));
        let c = crate::dem::reference::bumpy_sphere(12);
        let ev = PointEvaluator::new(&c);
        let map = RadialMap::build(&ev, 1.0, nt, 2);
        let nph = map.nph;
        let tables = map.cap_tables();
        // out[b] = max of src over rows r0..=r1, columns c + lo..=c + hi (mod nph), one bin
        // at a time: every cap table must be exactly this, applied 1, 2, 4, 8, 16 times
        let mut cur = map.hi.clone();
        let mut flat_rows = 0;
        let mut j = 0;
        for (k, &step) in CAP_STEPS.iter().enumerate() {
            while j < step {
                let mut next = vec![f64::NEG_INFINITY; cur.len()];
                for (it, &(r0, r1, win)) in rows.iter().enumerate() {
                    for ip in 0..nph {
                        let v = &mut next[it * nph + ip];
                        for row in r0..=r1 {
                            let (lo, hi) = win.unwrap_or((0, nph as i64 - 1));
                            for dc in lo..=hi {
                                let col = if win.is_some() {
                                    (ip as i64 + dc).rem_euclid(nph as i64) as usize
                                } else {
                                    dc as usize
                                };
                                *v = v.max(cur[row * nph + col]);
                            }
                        }
                    }
                    let row = &next[it * nph..(it + 1) * nph];
                    flat_rows += (win.is_some() && row.iter().all(|&x| x == row[0])) as usize;
                }
                cur = next;
                j += 1;
            }
            // the f64 tables build makes (dropped after packing) and the packed ones read
            let equal = tables[k].iter().zip(&cur).all(|(a, b)| a == b);
            assert!(equal, "cap table {k} (radius {step} bins) differs");
            let packed = (0..cur.len()).all(|b| map.cap_entry(k, b) == f32_up(cur[b]) as f64);
            assert!(
                packed,
                "packed cap table {k} is not the f64 table rounded up"
            );
        }
        // the flat-row shortcut was taken (windowed rows that became one value)
        assert!(flat_rows > 0);
        // a degree-0 map skips the dilations: its caps are its (constant) hi
        let sphere = RadialMap::build(&PointEvaluator::new(&ShCoeffs::sphere(2.0, 0)), 0.0, 8, 1);
        let nb = sphere.nt * sphere.nph;
        assert!(
            (0..CAP_STEPS.len())
                .all(|k| (0..nb).all(|b| sphere.cap_entry(k, b) == f32_up(sphere.hi[b]) as f64))
        );
    }

    #[test]
    fn radial_map_bounds_hold_on_dense_samples() {
        // a bumpy degree-12 surface with deterministic coefficients
        let c = crate::dem::reference::bumpy_sphere(12);
        let ev = PointEvaluator::new(&c);
        let sup = crate::shape::truncations::degree_sup_bounds(&c);
        let s2: f64 = sup
            .iter()
            .enumerate()
            .map(|(n, v)| (n * n) as f64 * v)
            .sum();
        let map = RadialMap::build(&ev, s2, 16, 3);
        let (nt, np) = (160, 320);
        let mut worst_gap = f64::INFINITY;
        for it in 0..nt {
            let t = (it as f64 + 0.3) * PI / nt as f64;
            for ip in 0..np {
                let p = -PI + (ip as f64 + 0.7) * 2.0 * PI / np as f64;
                let r = ev.eval(t, p);
                let cell = Cell {
                    theta: [t - 1e-9, t + 1e-9],
                    phi: [p - 1e-9, p + 1e-9],
                };
                let (lo, hi) = map.range_over_cell(&cell);
                assert!(lo <= r && r <= hi, "({t}, {p}): {r} not in [{lo}, {hi}]");
                worst_gap = worst_gap.min(hi - r);
                // caps: the maximum over the cap about a nearby direction bounds r here
                for a in [0.05, 0.2, 0.7] {
                    let (t2, p2) = ((t + 0.5 * a).min(PI), p - 0.3 * a);
                    let u = direction(t2, p2);
                    let v = direction(t, p);
                    let ang = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2])
                        .clamp(-1.0, 1.0)
                        .acos();
                    if ang <= a {
                        assert!(map.max_over_cap(&u, a) >= r);
                        assert!(map.max_over_cap_sin(&u, a.sin()) >= r);
                    }
                }
            }
        }
        assert!(worst_gap >= 0.0);
        // the windowed dilation against the bin-by-bin one (every bin meeting the
        // b-neighbourhood, the rule of the cap table): never below it, equal almost everywhere
        let nb = map.nt * map.nph;
        let mut cur = map.hi.clone();
        let mut next = vec![0.0; nb];
        let mut j = 0;
        let mut equal = 0;
        for (k, &step) in CAP_STEPS.iter().enumerate() {
            while j < step {
                for it in 0..map.nt {
                    let t0 = it as f64 * map.bin;
                    let t1 = t0 + map.bin;
                    let r = map.bin;
                    let r0 = ((t0 - r) / map.bin).floor().max(0.0) as usize;
                    let r1 = (((t1 + r) / map.bin).floor() as usize).min(map.nt - 1);
                    let smin = t0.sin().min(t1.sin());
                    let full = t0 - r <= 0.0 || t1 + r >= PI || r.sin() >= smin;
                    let dphi = if full { PI } else { (r.sin() / smin).asin() };
                    for ip in 0..map.nph {
                        let p0 = -PI + ip as f64 * map.dph;
                        let mut v = f64::NEG_INFINITY;
                        for row in r0..=r1 {
                            map.for_cols(row, p0 - dphi, p0 + map.dph + dphi, full, |b| {
                                v = v.max(cur[b])
                            });
                        }
                        next[it * map.nph + ip] = v;
                    }
                }
                std::mem::swap(&mut cur, &mut next);
                j += 1;
            }
            // the tables are read in f32 rounded up (monotone: equal f64 entries stay equal)
            for (bin, b) in cur.iter().enumerate() {
                let a = map.cap_entry(k, bin);
                assert!(a >= *b, "cap {k}: {a} < {b}");
                equal += (a == f32_up(*b) as f64) as usize;
            }
        }
        assert!(
            equal * 100 >= 99 * nb * CAP_STEPS.len(),
            "{equal} of {}",
            nb * 5
        );
    }

    #[test]
    fn bin_lookup_without_atan_matches_the_angles() {
        let ev = PointEvaluator::new(&ShCoeffs::sphere(1.0, 0));
        for nt in [16, 64] {
            let map = RadialMap::build(&ev, 0.0, nt, 1);
            let mut x = 0.61f64;
            let mut differ = 0;
            for _ in 0..200_000 {
                let mut v = [0.0; 3];
                for c in v.iter_mut() {
                    x = (x * 997.0 + 0.123).fract();
                    *c = 2.0 * x - 1.0;
                }
                let (t, p) = angles(v);
                let it = ((t / map.bin) as usize).min(map.nt - 1);
                let ip = (((p + PI) / map.dph) as usize).min(map.nph - 1);
                let k = map.bin_of(&v);
                if k != it * map.nph + ip {
                    // only on an edge (to round-off)
                    let (kt, kp) = (k / map.nph, k % map.nph);
                    let et = (t - kt as f64 * map.bin).min((kt + 1) as f64 * map.bin - t);
                    let pp = p + PI;
                    let ep = (pp - kp as f64 * map.dph).min((kp + 1) as f64 * map.dph - pp);
                    assert!(et.min(ep) > -1e-13, "{v:?}: bin {k}, angles give {it} {ip}");
                    differ += 1;
                }
            }
            assert!(differ < 5, "{differ}");
            // on the axes and the poles
            for v in [
                [1.0, 0.0, 0.0],
                [0.0, -1.0, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, -2.0],
            ] {
                assert!(map.bin_of(&v) < map.nt * map.nph);
            }
        }
    }

    /// The bin by binary searches over the edges' cosines and tangents (the lookup before
    /// [`CapQuery`]'s starts).
    fn bin_by_search(map: &RadialMap, u: &[f64; 3]) -> usize {
        let [x, y, z] = *u;
        let l = (x * x + y * y + z * z).sqrt();
        let it = map.row_cos.partition_point(|&t| z / l <= t);
        let (xx, yy) = (-x, -y);
        let (q, a, b) = if yy >= 0.0 {
            if xx > 0.0 { (0, xx, yy) } else { (1, yy, -xx) }
        } else if xx < 0.0 {
            (2, -xx, -yy)
        } else {
            (3, -yy, xx)
        };
        let col = map.col_tan.partition_point(|&t| t * a <= b);
        it * map.nph + q * (map.nph / 4) + col
    }

    #[test]
    fn bin_lookup_from_starts_is_the_binary_search() {
        let ev = PointEvaluator::new(&ShCoeffs::sphere(1.0, 0));
        for nt in [4, 16, 64, 100] {
            let map = RadialMap::build(&ev, 0.0, nt, 1);
            let mut x = 0.29f64;
            let mut rnd = || {
                x = (x * 997.0 + 0.123).fract();
                x
            };
            let mut dirs = Vec::new();
            for _ in 0..100_000 {
                let v = [2.0 * rnd() - 1.0, 2.0 * rnd() - 1.0, 2.0 * rnd() - 1.0];
                dirs.push(v.map(|c| c * 3.7e-4));
            }
            // on and next to the row and column edges, and at their corners
            for k in 0..=map.nt {
                for j in 0..=map.nph {
                    for (dt, dp) in [(0.0, 0.0), (1e-15, -1e-15), (-1e-15, 1e-15), (0.0, 0.3)] {
                        let t = k as f64 * map.bin + dt;
                        let p = -PI + (j as f64 + dp) * map.dph;
                        dirs.push(direction(t, p));
                        dirs.push(direction(t, p).map(|c| -c));
                    }
                }
            }
            for v in [
                [0.0, 0.0, 1.0],
                [0.0, 0.0, -1.0],
                [-0.0, 0.0, 2.0],
                [1.0, 0.0, 0.0],
            ] {
                dirs.push(v);
            }
            for v in &dirs {
                let [x, y, z] = *v;
                let l = (x * x + y * y + z * z).sqrt();
                let want = bin_by_search(&map, v);
                assert_eq!(map.bin_of(v), want, "nt {nt}: {v:?}");
                assert_eq!(map.bin_of_len(v, l), want, "nt {nt}: {v:?}");
            }
        }
        // the length cap_clear passes is Vector3::norm, the same bits
        let mut x = 0.71f64;
        for _ in 0..10_000 {
            let mut v = [0.0; 3];
            for c in v.iter_mut() {
                x = (x * 997.0 + 0.123).fract();
                *c = (2.0 * x - 1.0) * 1e-3;
            }
            let [a, b, c] = v;
            let n = nalgebra::Vector3::from(v).norm();
            assert_eq!(n.to_bits(), (a * a + b * b + c * c).sqrt().to_bits());
        }
    }

    #[test]
    fn f32_cap_tables_never_fall_below_the_f64_bounds() {
        // f32_up: the least f32 ≥ v
        let mut x = 0.37f64;
        let mut vals = vec![
            0.0,
            -0.0,
            1.0,
            1e-4,
            0.1,
            f32::MAX as f64,
            1e39,
            -1e39,
            1e-45,
            1e-320,
            -2.5e-5,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for i in 0..100_000 {
            x = (x * 997.0 + 0.123).fract();
            vals.push((x - 0.5) * 10f64.powi(i % 24 - 12));
        }
        let mut above = 0;
        for &v in &vals {
            let f = f32_up(v);
            assert!(f as f64 >= v, "{v}: {f}");
            if f != f32::NEG_INFINITY {
                assert!((f.next_down() as f64) < v, "{v}: {f} is not the least");
            }
            above += (f as f64 > v) as usize;
        }
        assert!(above * 2 > vals.len(), "{above}");
        // the packed tables of a map: every entry ≥ its f64 bound, and the queries read them
        let c = crate::dem::reference::bumpy_sphere(8);
        let ev = PointEvaluator::new(&c);
        let mut map = RadialMap::build(&ev, 50.0, 16, 2);
        let nb = map.nt * map.nph;
        let tables: Vec<Vec<f64>> = (0..CAP_STEPS.len())
            .map(|k| {
                (0..nb)
                    .map(|b| {
                        x = (x * 997.0 + 0.123).fract();
                        map.hi[b] * (1.0 + 0.01 * k as f64) + 1e-9 * x
                    })
                    .collect()
            })
            .collect();
        map.pack_cap_queries(&tables);
        let mut strictly = 0;
        for (k, t) in tables.iter().enumerate() {
            for (b, &v) in t.iter().enumerate() {
                let e = map.cap_entry(k, b);
                assert!(e >= v, "table {k} bin {b}: {e} < {v}");
                assert!(e - v <= 1.2e-7 * v.abs(), "table {k} bin {b}: {e} ≫ {v}");
                strictly += (e > v) as usize;
            }
        }
        assert!(strictly * 2 > nb * CAP_STEPS.len(), "{strictly}");
        for _ in 0..10_000 {
            let mut u = [0.0; 3];
            for c in u.iter_mut() {
                x = (x * 997.0 + 0.123).fract();
                *c = 2.0 * x - 1.0;
            }
            x = (x * 997.0 + 0.123).fract();
            let s = 0.3 * x;
            let k = map.cap_sin.iter().position(|&t| s <= t).unwrap();
            let want = tables[k][bin_by_search(&map, &u)];
            assert!(map.max_over_cap_sin(&u, s) >= want);
        }
    }

    #[test]
    fn radial_map_of_a_sphere_is_its_radius() {
        let ev = PointEvaluator::new(&ShCoeffs::sphere(2.5, 0));
        let map = RadialMap::build(&ev, 0.0, 8, 2);
        let (lo, hi) = map.range_over_cell(&Cell {
            theta: [0.3, 0.4],
            phi: [1.0, 1.1],
        });
        let r = ev.eval(0.35, 1.05);
        assert!(lo <= r && r <= hi && hi - lo < 1e-13 * r, "{lo} {r} {hi}");
        assert!(map.max_over_cap(&[0.0, 0.0, 1.0], 3.0) >= r);
    }
}
