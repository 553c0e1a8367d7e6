//! Spherical-harmonic transforms on a Gauss–Legendre grid: synthesis (coefficients → grid) and
//! analysis by quadrature of Eq. 3 (grid → coefficients), exact for band-limited data.
//!
//! Plan once, transform many times: [`ShtPlan::new`] computes the Gauss–Legendre nodes, the
//! coefficients of a rescaled Legendre recurrence (P̄_n^m = s_n Q_n with
//! Q_n = a_n x Q_{n−1} − Q_{n−2}, see `rescaled_recurrence`), the extended-range seed of every
//! (m, ring pair) (where the values first exceed 2^-400, see `seed_degree`: smaller terms are
//! left out, "polar skipping"), the FFT plans and an optional thread pool. Calls with a
//! [`ShtWorkspace`] then allocate nothing (single thread).
//!
//! Algorithm: for each order m, the Legendre sums over n run for blocks of 16 ring pairs
//! (north/south symmetric rings share the recurrence; even and odd n − m give the symmetric and
//! antisymmetric parts), vectorised by the compiler for AVX2/AVX-512 with run-time dispatch
//! (`SHTOOL_ISA=portable|avx2` forces the plain or AVX2 path); between the start degrees of a
//! block the recurrence loop has no tests. With AVX-512 the analysis runs two blocks at once in
//! an intrinsics kernel (`sht/avx512.rs`). One complex FFT (rustfft) per pair of rings.
//! Coefficients are transposed once per call to order-major so the kernels read them
//! contiguously; in analysis the spectra are order-major too. Work O(N³), memory O(N²). Speed
//! and how it was measured: `docs/performance.md`.

// Lane loops index several fixed-size arrays at once; that is what the vectoriser wants.
#![allow(clippy::needless_range_loop)]

use super::MathError;
use super::coeffs::{ShCoeffs, tri_index};
use super::extended_range::{BIG_INV, XNum};
use super::grid::{GlGeometry, GlGrid};
use super::legendre::{P00, alpha, beta, sectoral_factor};
use super::simd::MulAdd;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::f64::consts::PI;
use std::sync::Arc;

#[cfg(target_arch = "x86_64")]
mod avx512;
mod kernels;
mod seeds;

use kernels::*;
use seeds::*;

/// Lanes (ring pairs processed together) per synthesis block: two AVX-512 vectors, whose
/// recurrence chains together fill the FMA latency. 32 lanes were tried: LLVM then keeps the
/// recurrence state in memory (the arrays are no longer split into registers) and it is slower.
const LS: usize = 16;
/// Lanes per analysis block (32 tried, slower for the same reason as for LS).
const LA: usize = 16;
/// Width of the analysis accumulator rows (the LA lanes are folded into them).
const R: usize = 8;
/// The per-lane plan arrays are padded to a multiple of this (a multiple of LS and LA).
const LANE_PAD: usize = 32;
const NEVER: u32 = u32::MAX;
/// Rings per group in the FFT phase. In analysis the group's spectra go to the order-major
/// layout together: RG consecutive values (eight cache lines) per order instead of two.
const RG: usize = 32;
const SQRT_BIG: f64 = f64::from_bits(((1023 + 480) as u64) << 52);
/// Legendre values below this are left out of the sums (2^-400 ≈ 3.9e-121; see [`seed_degree`]).
const SKIP_BELOW: f64 = f64::from_bits(((1023 - 400) as u64) << 52);
/// Start degrees are aligned to multiples of this where the skipping allows (see [`seed_degree`]).
const SEED_ALIGN: usize = 16;

/// Options of a plan.
#[derive(Debug, Clone, Copy)]
pub struct ShtOptions {
    /// Band limit of the grid (≥ the transform degree): oversampling for analysis of data that are
    /// not band-limited (for example ray-cast scans). `None`: the transform degree.
    pub grid_band_limit: Option<usize>,
    /// Threads for the transforms (1 = the calling thread only).
    pub threads: usize,
}

impl Default for ShtOptions {
    fn default() -> Self {
        ShtOptions {
            grid_band_limit: None,
            threads: 1,
        }
    }
}

/// Where the recurrence of each (m, ring pair) starts: degree `n0` and the rescaled values
/// Q = P̄/s at n0 − 1, n0 (layout `m * npad + pair`).
struct Seeds {
    n0: Vec<u32>,
    prev: Vec<f64>,
    cur: Vec<f64>,
}

/// A planned transform of degree `lmax` on a fixed Gauss–Legendre grid.
pub struct ShtPlan {
    lmax: usize,
    geometry: Arc<GlGeometry>,
    npairs: usize,
    /// `npairs` rounded up to a multiple of LANE_PAD: the row length of the seed arrays.
    npad: usize,
    /// cos θ of the northern ring of each pair, padded with zeros.
    x: Vec<f64>,
    /// Start of order m in `alpha`/`scale` (index n − m).
    rec_offset: Vec<usize>,
    /// Coefficients a_n of the rescaled recurrence (see [`rescaled_recurrence`]).
    alpha: Vec<f64>,
    /// s_n: P̄_n^m = s_n Q_n.
    scale: Vec<f64>,
    seeds: Seeds,
    /// Complex FFTs of length nlon, forward and inverse: each transforms two real rings at once
    /// (see [`pack_two_spectra`]).
    fft_fwd: Arc<dyn Fft<f64>>,
    fft_inv: Arc<dyn Fft<f64>>,
    pool: Option<rayon::ThreadPool>,
    threads: usize,
}

/// Scratch of one worker.
struct Scratch {
    acc: Vec<f64>,
    /// Analysis: one entry per block of LA lanes.
    blocks: Vec<AnalysisBlock>,
    /// One ring pair as a complex signal (length nlon).
    ring_buf: Vec<Complex<f64>>,
    /// Analysis: the spectra of the RG / 2 ring pairs of one group (RG / 2 complex FFTs of
    /// length nlon, one after the other).
    group: Vec<Complex<f64>>,
    fft_scratch: Vec<Complex<f64>>,
}

/// Reusable buffers for [`ShtPlan`] calls; make one with [`ShtPlan::workspace`].
pub struct ShtWorkspace {
    /// Fourier coefficients m = 0..=lmax: order-major in analysis (`spec[m * nlat + ring]`, so the
    /// kernels of one order read contiguous columns), ring-major in synthesis.
    spec: Vec<Complex<f64>>,
    /// The coefficients a, b order-major (m, then n − m; offsets as `ShtPlan::rec_offset`), so
    /// the kernels of one order read them contiguously.
    coef_a: Vec<f64>,
    coef_b: Vec<f64>,
    scratch: Vec<Scratch>,
}

#[derive(Clone, Copy)]
struct SyncPtr<T>(*mut T);
unsafe impl<T> Send for SyncPtr<T> {}
unsafe impl<T> Sync for SyncPtr<T> {}
impl<T> SyncPtr<T> {
    #[inline(always)]
    fn at(&self, i: usize) -> *mut T {
        // SAFETY: callers stay inside the allocation.
        unsafe { self.0.add(i) }
    }
}

impl ShtPlan {
    /// Plan for degree `lmax` on the smallest exact grid, single thread.
    pub fn new(lmax: usize) -> Result<Self, MathError> {
        Self::with_options(lmax, ShtOptions::default())
    }

    /// Plan for degree `lmax` with the grid, thread count and polar threshold of `opts`.
    pub fn with_options(lmax: usize, opts: ShtOptions) -> Result<Self, MathError> {
        super::check_degree(lmax)?;
        let gl = opts.grid_band_limit.unwrap_or(lmax);
        if gl < lmax {
            return Err(MathError::GridTooSmall {
                grid: gl,
                needed: lmax,
                needed_lat: lmax + 1,
                needed_lon: 2 * lmax + 1,
            });
        }
        super::check_degree(gl)?;
        Self::with_geometry(lmax, Arc::new(GlGeometry::for_band_limit(gl)), opts.threads)
    }

    /// Plan on a given grid (must be exact for `lmax`).
    pub fn with_geometry(
        lmax: usize,
        geometry: Arc<GlGeometry>,
        threads: usize,
    ) -> Result<Self, MathError> {
        super::check_degree(lmax)?;
        let nlat = geometry.nlat();
        if nlat < lmax + 1 || geometry.nlon < 2 * lmax + 1 {
            return Err(MathError::GridTooSmall {
                grid: geometry.band_limit,
                needed: lmax,
                needed_lat: lmax + 1,
                needed_lon: 2 * lmax + 1,
            });
        }
        let npairs = nlat.div_ceil(2);
        let npad = npairs.div_ceil(LANE_PAD) * LANE_PAD;
        let mut x = vec![0.0; npad];
        x[..npairs].copy_from_slice(&geometry.gl.cos_theta[..npairs]);

        let mut rec_offset = Vec::with_capacity(lmax + 2);
        let mut alpha_v = Vec::new();
        let mut scale_v = Vec::new();
        for m in 0..=lmax {
            rec_offset.push(alpha_v.len());
            rescaled_recurrence(m, lmax, &mut alpha_v, &mut scale_v);
        }
        rec_offset.push(alpha_v.len());

        let seeds = compute_seeds(lmax, &geometry, npairs, npad, &rec_offset, &alpha_v);

        let mut planner = FftPlanner::<f64>::new();
        let fft_fwd = planner.plan_fft_forward(geometry.nlon);
        let fft_inv = planner.plan_fft_inverse(geometry.nlon);
        let threads = threads.max(1);
        let pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| {
                        MathError::Invalid(format!("cannot start {threads} threads: {e}"))
                    })?,
            )
        } else {
            None
        };
        Ok(ShtPlan {
            lmax,
            geometry,
            npairs,
            npad,
            x,
            rec_offset,
            alpha: alpha_v,
            scale: scale_v,
            seeds,
            fft_fwd,
            fft_inv,
            pool,
            threads,
        })
    }

    /// Degree limit of the plan.
    pub fn lmax(&self) -> usize {
        self.lmax
    }

    /// The Gauss–Legendre grid of the plan.
    pub fn geometry(&self) -> &Arc<GlGeometry> {
        &self.geometry
    }

    /// Threads a transform uses.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Buffers for repeated calls.
    pub fn workspace(&self) -> ShtWorkspace {
        let nlat = self.geometry.nlat();
        let nlon = self.geometry.nlon;
        let fft_len = self
            .fft_fwd
            .get_inplace_scratch_len()
            .max(self.fft_inv.get_inplace_scratch_len());
        let scratch = (0..self.threads)
            .map(|_| Scratch {
                acc: vec![0.0; (self.lmax + 1) * 2 * R],
                blocks: vec![
                    AnalysisBlock {
                        g: [[0.0; LA]; 4],
                        state: [[0.0; LA]; 2],
                        start: 0,
                    };
                    self.npairs.div_ceil(LA)
                ],
                ring_buf: vec![Complex::new(0.0, 0.0); nlon],
                group: vec![Complex::new(0.0, 0.0); RG / 2 * nlon],
                fft_scratch: vec![Complex::new(0.0, 0.0); fft_len],
            })
            .collect();
        let ncoef = self.rec_offset[self.lmax + 1];
        ShtWorkspace {
            spec: vec![Complex::new(0.0, 0.0); (self.lmax + 1) * nlat],
            coef_a: vec![0.0; ncoef],
            coef_b: vec![0.0; ncoef],
            scratch,
        }
    }

    /// Synthesis: r(θ_i, φ_j) = Σ P̄_n^m (a cos mφ + b sin mφ). Coefficients of degree below the
    /// plan's are zero-padded; above it is an error.
    pub fn synthesis(&self, c: &ShCoeffs) -> Result<GlGrid, MathError> {
        let mut g = GlGrid::zeros(self.geometry.clone());
        let mut ws = self.workspace();
        self.synthesis_into(c, &mut g, &mut ws)?;
        Ok(g)
    }

    /// Analysis by Gauss–Legendre quadrature: a_n^m = ∫ r Ȳ_n^m dΩ (Eq. 3), degree `lmax`.
    pub fn analysis(&self, g: &GlGrid) -> Result<ShCoeffs, MathError> {
        let mut c = ShCoeffs::zeros(self.lmax);
        let mut ws = self.workspace();
        self.analysis_into(g, &mut c, &mut ws)?;
        Ok(c)
    }

    fn check_grid(&self, g: &GlGrid) -> Result<(), MathError> {
        let (nl, no) = (self.geometry.nlat(), self.geometry.nlon);
        if g.nlat() != nl || g.nlon() != no || g.values.len() != nl * no {
            return Err(MathError::GridShapeMismatch {
                got_lat: g.nlat(),
                got_lon: g.nlon(),
                want_lat: nl,
                want_lon: no,
            });
        }
        Ok(())
    }

    /// Run `f(worker, m)` for every order, spread over the workers (zig-zag for balance).
    fn for_each_order(&self, ws_scratch: &mut [Scratch], f: impl Fn(&mut Scratch, usize) + Sync) {
        let lmax = self.lmax;
        match &self.pool {
            None => {
                let s = &mut ws_scratch[0];
                for m in 0..=lmax {
                    f(s, m);
                }
            }
            Some(pool) => {
                let t = self.threads;
                pool.scope(|scope| {
                    for (w, s) in ws_scratch.iter_mut().enumerate() {
                        let f = &f;
                        scope.spawn(move |_| {
                            let mut m0 = 0;
                            while m0 <= lmax {
                                // zig-zag: orders w, 2t−1−w, 2t+w, …
                                let m = if (m0 / t).is_multiple_of(2) {
                                    m0 + w
                                } else {
                                    m0 + t - 1 - w
                                };
                                if m <= lmax {
                                    f(s, m);
                                }
                                m0 += t;
                            }
                        });
                    }
                });
            }
        }
    }

    /// Run `f(worker, rings)` for every group of RG consecutive rings (fewer in the last one),
    /// contiguous ranges of groups per worker.
    fn for_each_ring_group(
        &self,
        ws_scratch: &mut [Scratch],
        f: impl Fn(&mut Scratch, std::ops::Range<usize>) + Sync,
    ) {
        let nlat = self.geometry.nlat();
        let ngroup = nlat.div_ceil(RG);
        let group = |q: usize| q * RG..((q + 1) * RG).min(nlat);
        match &self.pool {
            None => {
                let s = &mut ws_scratch[0];
                for q in 0..ngroup {
                    f(s, group(q));
                }
            }
            Some(pool) => {
                let t = self.threads;
                let per = ngroup.div_ceil(t);
                pool.scope(|scope| {
                    for (w, s) in ws_scratch.iter_mut().enumerate() {
                        let f = &f;
                        scope.spawn(move |_| {
                            for q in (w * per)..((w + 1) * per).min(ngroup) {
                                f(s, group(q));
                            }
                        });
                    }
                });
            }
        }
    }

    /// Synthesis into a preallocated grid on the plan's geometry (coefficients → values).
    pub fn synthesis_into(
        &self,
        c: &ShCoeffs,
        out: &mut GlGrid,
        ws: &mut ShtWorkspace,
    ) -> Result<(), MathError> {
        if c.degree() > self.lmax {
            return Err(MathError::Invalid(format!(
                "coefficients of degree {} given to a plan of degree {}; truncate them or plan a higher degree",
                c.degree(),
                self.lmax
            )));
        }
        self.check_grid(out)?;
        let lmax = self.lmax;
        let nlon = self.geometry.nlon;
        let ns = lmax + 1;
        let off = &self.rec_offset;
        let sc = &self.scale;
        to_order_major(c.a_slice(), c.degree(), lmax, off, sc, &mut ws.coef_a);
        to_order_major(c.b_slice(), c.degree(), lmax, off, sc, &mut ws.coef_b);
        let (coef_a, coef_b) = (&ws.coef_a, &ws.coef_b);
        let spec = SyncPtr(ws.spec.as_mut_ptr());
        self.for_each_order(&mut ws.scratch, |_, m| {
            synth_order(self, m, coef_a, coef_b, spec);
        });
        let outp = SyncPtr(out.values.as_mut_ptr());
        let spec = &ws.spec;
        self.for_each_ring_group(&mut ws.scratch, |s, rings| {
            let nr = rings.len();
            let group = &spec[rings.start * ns..rings.end * ns];
            for r in (0..nr).step_by(2) {
                let row_spec = |r: usize| &group[r * ns..(r + 1) * ns];
                let second = (r + 1 < nr).then(|| row_spec(r + 1));
                pack_two_spectra(row_spec(r), second, &mut s.ring_buf);
                self.fft_inv
                    .process_with_scratch(&mut s.ring_buf, &mut s.fft_scratch);
                let i0 = rings.start + r;
                // SAFETY: the group owns its output rows.
                let row =
                    |i: usize| unsafe { std::slice::from_raw_parts_mut(outp.at(i * nlon), nlon) };
                for (d, z) in row(i0).iter_mut().zip(&s.ring_buf) {
                    *d = z.re;
                }
                if r + 1 < nr {
                    for (d, z) in row(i0 + 1).iter_mut().zip(&s.ring_buf) {
                        *d = z.im;
                    }
                }
            }
        });
        Ok(())
    }

    /// Analysis into preallocated coefficients (grid values → coefficients, Gauss–Legendre quadrature).
    pub fn analysis_into(
        &self,
        g: &GlGrid,
        out: &mut ShCoeffs,
        ws: &mut ShtWorkspace,
    ) -> Result<(), MathError> {
        self.check_grid(g)?;
        if out.degree() != self.lmax {
            *out = ShCoeffs::zeros(self.lmax);
        }
        let lmax = self.lmax;
        let nlon = self.geometry.nlon;
        let ns = lmax + 1;
        let dphi = 2.0 * PI / nlon as f64;
        let spec = SyncPtr(ws.spec.as_mut_ptr());
        let w = &self.geometry.gl.weights;
        let nlat = self.geometry.nlat();
        self.for_each_ring_group(&mut ws.scratch, |s, rings| {
            let nr = rings.len();
            let group = &mut s.group[..nr.div_ceil(2) * nlon];
            for (r, buf) in (0..nr).step_by(2).zip(group.chunks_exact_mut(nlon)) {
                // ring i0 as the real part, i0 + 1 as the imaginary part, times the weights
                let i0 = rings.start + r;
                let second = (r + 1 < nr).then(|| (g.row(i0 + 1), w[i0 + 1] * dphi));
                weigh_rings(g.row(i0), w[i0] * dphi, second, buf);
            }
            // the group's FFTs one after the other
            self.fft_fwd.process_with_scratch(group, &mut s.fft_scratch);
            unpack_group(group, nlon, ns, spec, nlat, rings);
        });
        let off = &self.rec_offset;
        let ap = SyncPtr(ws.coef_a.as_mut_ptr());
        let bp = SyncPtr(ws.coef_b.as_mut_ptr());
        self.for_each_order(&mut ws.scratch, |s, m| {
            analysis_order(self, m, spec, &mut s.acc, &mut s.blocks, ap, bp);
        });
        let (a_out, b_out) = out.slices_mut();
        from_order_major(&ws.coef_a, lmax, off, a_out);
        from_order_major(&ws.coef_b, lmax, off, b_out);
        Ok(())
    }
}

impl ShtPlan {
    /// Seeds of order `m` for the L lanes from ring pair `base`.
    #[inline(always)]
    fn block_seeds<const L: usize>(&self, m: usize, base: usize) -> BlockSeeds<'_, L> {
        let r = m * self.npad + base..m * self.npad + base + L;
        BlockSeeds {
            n0: self.seeds.n0[r.clone()]
                .try_into()
                .expect("block of L lanes"),
            prev: lanes(&self.seeds.prev[r.clone()]),
            cur: lanes(&self.seeds.cur[r]),
        }
    }
}

#[cfg(test)]
mod tests;
