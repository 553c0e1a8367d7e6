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

    pub fn lmax(&self) -> usize {
        self.lmax
    }

    pub fn geometry(&self) -> &Arc<GlGeometry> {
        &self.geometry
    }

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

/// Synthesis, Legendre part, of order `m`: the Fourier coefficients of every ring in column m of
/// `spec` (ring-major here, `spec[ring * (lmax + 1) + m]`: in synthesis the strided writes cost
/// less than a transpose), from the order-major coefficients (times s_n).
#[inline(always)]
fn synth_order_impl<F: MulAdd>(
    plan: &ShtPlan,
    m: usize,
    coef_a: &[f64],
    coef_b: &[f64],
    spec: SyncPtr<Complex<f64>>,
) {
    let (lmax, nlat, ns) = (plan.lmax, plan.geometry.nlat(), plan.lmax + 1);
    let scale = if m == 0 { 1.0 } else { 0.5 };
    let (r0, r1) = (plan.rec_offset[m], plan.rec_offset[m + 1]);
    let al = &plan.alpha[r0..r1];
    for base in (0..plan.npairs).step_by(LS) {
        let seeds = plan.block_seeds::<LS>(m, base);
        let mut acc = [[0.0; LS]; 4];
        if block_start(&seeds) <= lmax {
            let x = lanes(&plan.x[base..base + LS]);
            synth_block_impl::<F>(m, al, &coef_a[r0..r1], &coef_b[r0..r1], x, seeds, &mut acc);
        }
        let [ea, eb, oa, ob] = acc;
        for l in 0..LS.min(plan.npairs - base) {
            let j = base + l;
            let north = Complex::new(ea[l] + oa[l], -(eb[l] + ob[l])) * scale;
            let south = Complex::new(ea[l] - oa[l], -(eb[l] - ob[l])) * scale;
            // SAFETY: order m owns column m (ring-major spectra).
            unsafe {
                *spec.at(j * ns + m) = north;
                let js = nlat - 1 - j;
                if js != j {
                    *spec.at(js * ns + m) = south;
                }
            }
        }
    }
}

/// Analysis, Legendre part, of order `m`: the coefficients (n, m) into the order-major buffers
/// `ap`, `bp` from column m of the weighted ring spectra `spec`. `acc`: scratch rows.
#[inline(always)]
// F selects the ISA wrapper of `dispatch_kernel!`; the body has no FMA of its own.
#[allow(clippy::extra_unused_type_parameters)]
fn analysis_order_impl<F: MulAdd>(
    plan: &ShtPlan,
    m: usize,
    spec: SyncPtr<Complex<f64>>,
    acc: &mut [f64],
    blocks: &mut [AnalysisBlock],
    ap: SyncPtr<f64>,
    bp: SyncPtr<f64>,
) {
    let lmax = plan.lmax;
    let kmax = lmax - m;
    let acc = &mut acc[..(kmax + 1) * 2 * R];
    acc.fill(0.0);
    let (r0, r1) = (plan.rec_offset[m], plan.rec_offset[m + 1]);
    let al = &plan.alpha[r0..r1];
    // One chunk when the order's rows fit in L1 anyway.
    let chunk = if kmax < 2 * DCHUNK { kmax + 1 } else { DCHUNK };
    let nblocks = plan.npairs.div_ceil(LA);
    let blocks = &mut blocks[..nblocks];
    for (b, blk) in blocks.iter_mut().enumerate() {
        blk.start = block_start(&plan.block_seeds::<LA>(m, b * LA));
    }
    let wide = wide_kernel();
    for n_from in (m..=lmax).step_by(chunk) {
        let n_to = (n_from + chunk).min(lmax + 1);
        // a block's data and state are set up in its first chunk
        for (b, blk) in blocks.iter_mut().enumerate() {
            if (n_from..n_to).contains(&blk.start) {
                blk.state = [[0.0; LA]; 2];
                gather_block(plan, m, b * LA, spec, &mut blk.g);
            }
        }
        let mut b = 0;
        while b < nblocks {
            if wide {
                // blocks b, b + 1 together, without the vectors of lanes that are all padding
                let vecs = |b: usize| (plan.npairs - b * LA).min(LA).div_ceil(8);
                let on0 = blocks[b].start < n_to;
                let on1 = b + 1 < nblocks && blocks[b + 1].start < n_to;
                let (first, v) = match (on0, on1) {
                    (true, true) => (b, 2 + vecs(b + 1)),
                    (true, false) => (b, vecs(b)),
                    (false, true) => (b + 1, vecs(b + 1)),
                    (false, false) => (b, 0),
                };
                if v > 0 {
                    analysis_kernel_wide(plan, m, al, n_from, n_to, first, v, blocks, acc);
                }
                b += 2;
            } else {
                if blocks[b].start < n_to {
                    let base = b * LA;
                    let (x, seeds) = (
                        lanes(&plan.x[base..base + LA]),
                        plan.block_seeds::<LA>(m, base),
                    );
                    // a call, not inlined: inlined here LLVM allocates the kernel's registers worse
                    analysis_kernel(m, al, n_from, n_to, x, seeds, &mut blocks[b], acc);
                }
                b += 1;
            }
        }
    }
    let sc = &plan.scale[r0..r1];
    // SAFETY: order m owns its range r0..r1 of the order-major buffers.
    let (a_m, b_m) = unsafe {
        (
            std::slice::from_raw_parts_mut(ap.at(r0), r1 - r0),
            std::slice::from_raw_parts_mut(bp.at(r0), r1 - r0),
        )
    };
    // back from Q to P̄: times s_k
    let done = if wide {
        reduce_rows_wide(acc, sc, a_m, b_m)
    } else {
        0
    };
    for k in done..=kmax {
        let row = &acc[k * 2 * R..(k + 1) * 2 * R];
        a_m[k] = sum_tree(row[..R].try_into().expect("R")) * sc[k];
        b_m[k] = sum_tree(row[R..].try_into().expect("R")) * sc[k];
    }
    for b in b_m.iter_mut() {
        *b = if m == 0 { 0.0 } else { -*b };
    }
}

/// Σ v, pairwise (three dependent additions instead of seven; vectorises).
#[inline(always)]
fn sum_tree(v: &[f64; R]) -> f64 {
    let mut h = [0.0; R / 2];
    for i in 0..R / 2 {
        h[i] = v[i] + v[i + R / 2];
    }
    (h[0] + h[2]) + (h[1] + h[3])
}

/// The analysis data of order m for the LA ring pairs from `base`: symmetric (re, im) and
/// antisymmetric (re, im) parts of the north and south ring spectra.
#[inline(always)]
fn gather_block(
    plan: &ShtPlan,
    m: usize,
    base: usize,
    spec: SyncPtr<Complex<f64>>,
    gs: &mut [[f64; LA]; 4],
) {
    let nlat = plan.geometry.nlat();
    // SAFETY: read-only in this phase.
    let col = unsafe { std::slice::from_raw_parts(spec.at(m * nlat), nlat) };
    *gs = [[0.0; LA]; 4];
    for l in 0..LA.min(plan.npairs - base) {
        let j = base + l;
        let js = nlat - 1 - j;
        let gn = col[j];
        let (sym, anti) = if js != j {
            let gsouth = col[js];
            (gn + gsouth, gn - gsouth)
        } else {
            (gn, gn)
        };
        gs[0][l] = sym.re;
        gs[1][l] = sym.im;
        gs[2][l] = anti.re;
        gs[3][l] = anti.im;
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512;

/// Whether the AVX-512 analysis kernel ([`analysis_kernel_wide`], up to 32 lanes) can run.
fn wide_kernel() -> bool {
    cfg!(target_arch = "x86_64") && super::simd::isa() == super::simd::Isa::Avx512
}

/// Analysis of `v` vectors of 8 lanes from block `b` (up to two blocks; only where
/// [`wide_kernel`]).
#[allow(clippy::too_many_arguments)]
fn analysis_kernel_wide(
    plan: &ShtPlan,
    m: usize,
    al: &[f64],
    n_from: usize,
    n_to: usize,
    b: usize,
    v: usize,
    blocks: &mut [AnalysisBlock],
    acc: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    {
        assert!(wide_kernel());
        let base = b * LA;
        let blocks = &mut blocks[b..b + v.div_ceil(2)];
        macro_rules! run {
            ($v:literal) => {{
                const L: usize = 8 * $v;
                let x = lanes::<L>(&plan.x[base..base + L]);
                let seeds = plan.block_seeds::<L>(m, base);
                // SAFETY: the CPU has AVX-512F (checked at run time by `isa`).
                unsafe {
                    avx512::analysis_lanes::<$v, L>(m, al, n_from, n_to, x, seeds, blocks, acc)
                }
            }};
        }
        match v {
            1 => run!(1),
            2 => run!(2),
            3 => run!(3),
            4 => run!(4),
            _ => unreachable!("1 to 4 vectors"),
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("no wide kernel on this architecture")
}

/// [`avx512::reduce_rows`] (only where [`wide_kernel`]).
fn reduce_rows_wide(acc: &[f64], sc: &[f64], re: &mut [f64], im: &mut [f64]) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        assert!(wide_kernel());
        // SAFETY: the CPU has AVX-512F (checked at run time by `isa`).
        unsafe { avx512::reduce_rows(acc, sc, re, im) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("no wide kernel on this architecture")
}

crate::dispatch_kernel!(fn analysis_kernel(m: usize, al: &[f64], n_from: usize, n_to: usize, x: &[f64; LA], seeds: BlockSeeds<LA>, blk: &mut AnalysisBlock, acc: &mut [f64]) => analysis_block_impl);
crate::dispatch_kernel!(fn synth_order(plan: &ShtPlan, m: usize, coef_a: &[f64], coef_b: &[f64], spec: SyncPtr<Complex<f64>>) => synth_order_impl);
crate::dispatch_kernel!(fn analysis_order(plan: &ShtPlan, m: usize, spec: SyncPtr<Complex<f64>>, acc: &mut [f64], blocks: &mut [AnalysisBlock], ap: SyncPtr<f64>, bp: SyncPtr<f64>) => analysis_order_impl);

/// Two real rings in one complex FFT: with z = x + i y the spectrum is Z[k] = X[k] + i Y[k] and
/// Z[n − k] = conj(X[k]) + i conj(Y[k]) (X, Y are Hermitian). Fills `buf` (length n > 2 lmax)
/// from the half spectra `x`, `y` (orders 0..=lmax, higher ones zero; `None`: y = 0). The DC
/// terms are real by construction (b_n^0 = 0); their imaginary parts are dropped.
#[inline(always)]
// F selects the ISA wrapper of `dispatch_kernel!`; the body has no FMA of its own.
#[allow(clippy::extra_unused_type_parameters)]
fn pack_two_spectra_impl<F: MulAdd>(
    x: &[Complex<f64>],
    y: Option<&[Complex<f64>]>,
    buf: &mut [Complex<f64>],
) {
    let (n, ns) = (buf.len(), x.len());
    let times_i = |c: Complex<f64>| Complex::new(-c.im, c.re);
    buf[ns..n + 1 - ns].fill(Complex::new(0.0, 0.0));
    match y {
        Some(y) => {
            buf[0] = Complex::new(x[0].re, y[0].re);
            for k in 1..ns {
                buf[k] = x[k] + times_i(y[k]);
                buf[n - k] = x[k].conj() + times_i(y[k].conj());
            }
        }
        None => {
            buf[0] = Complex::new(x[0].re, 0.0);
            for k in 1..ns {
                buf[k] = x[k];
                buf[n - k] = x[k].conj();
            }
        }
    }
}

/// The inverse of [`pack_two_spectra`] after the forward FFTs of a group of ring pairs (`bufs`,
/// FFTs of length `n` one after the other), written to the order-major `spec` (`nlat` values per
/// order) at the group's `rings`: X[k] = (Z[k] + conj Z[n − k]) / 2,
/// Y[k] = (Z[k] − conj Z[n − k]) / (2i), k < `ns`, for the two rings of each pair.
#[inline(always)]
// F selects the ISA wrapper of `dispatch_kernel!`; the body has no FMA of its own.
#[allow(clippy::extra_unused_type_parameters)]
fn unpack_group_impl<F: MulAdd>(
    bufs: &[Complex<f64>],
    n: usize,
    ns: usize,
    spec: SyncPtr<Complex<f64>>,
    nlat: usize,
    rings: std::ops::Range<usize>,
) {
    let nr = rings.len();
    for k in 0..ns {
        // SAFETY: the group owns its rings of every column k.
        let col = unsafe { std::slice::from_raw_parts_mut(spec.at(k * nlat + rings.start), nr) };
        let mirror = if k == 0 { 0 } else { n - k };
        for (two, z) in col.chunks_mut(2).zip(bufs.chunks_exact(n)) {
            let (a, b) = (z[k], z[mirror].conj());
            two[0] = (a + b) * 0.5;
            if let Some(y) = two.get_mut(1) {
                let d = a - b;
                *y = Complex::new(d.im, -d.re) * 0.5;
            }
        }
    }
}

/// The weighted rings `r0`, `r1` (optional) as the real and imaginary parts of `buf`.
#[inline(always)]
// F selects the ISA wrapper of `dispatch_kernel!`; the body has no FMA of its own.
#[allow(clippy::extra_unused_type_parameters)]
fn weigh_rings_impl<F: MulAdd>(
    r0: &[f64],
    f0: f64,
    r1: Option<(&[f64], f64)>,
    buf: &mut [Complex<f64>],
) {
    match r1 {
        Some((r1, f1)) => {
            for ((d, u), v) in buf.iter_mut().zip(r0).zip(r1) {
                *d = Complex::new(u * f0, v * f1);
            }
        }
        None => {
            for (d, u) in buf.iter_mut().zip(r0) {
                *d = Complex::new(u * f0, 0.0);
            }
        }
    }
}

crate::dispatch_kernel!(fn weigh_rings(r0: &[f64], f0: f64, r1: Option<(&[f64], f64)>, buf: &mut [Complex<f64>]) => weigh_rings_impl);
crate::dispatch_kernel!(fn unpack_group(bufs: &[Complex<f64>], n: usize, ns: usize, spec: SyncPtr<Complex<f64>>, nlat: usize, rings: std::ops::Range<usize>) => unpack_group_impl);

// Vectorised for the machine like the kernels (F is unused).
crate::dispatch_kernel!(fn pack_two_spectra(x: &[Complex<f64>], y: Option<&[Complex<f64>]>, buf: &mut [Complex<f64>]) => pack_two_spectra_impl);

/// Degrees per tile of the layout transposes: the reads of one tile come from TB rows of the
/// triangular layout at once, so both sides stream through cache lines instead of striding.
const TB: usize = 16;

/// Triangular (degree-major) coefficients of degree `deg` → order-major `dst` of degree `lmax`
/// (`dst[off[m] + n − m]`), times `scale` (same layout as `dst`), zero above `deg`.
fn to_order_major(
    src: &[f64],
    deg: usize,
    lmax: usize,
    off: &[usize],
    scale: &[f64],
    dst: &mut [f64],
) {
    for nb in (0..=lmax).step_by(TB) {
        let ne = (nb + TB).min(lmax + 1);
        for m in 0..ne {
            let n0 = m.max(nb);
            let r = off[m] + n0 - m..off[m] + ne - m;
            // tri_index(n + 1, m) = tri_index(n, m) + n + 1
            let mut i = tri_index(n0, m);
            for ((d, &s), n) in dst[r.clone()].iter_mut().zip(&scale[r]).zip(n0..) {
                *d = if n <= deg { src[i] * s } else { 0.0 };
                i += n + 1;
            }
        }
    }
}

/// The inverse of [`to_order_major`] for degree `lmax`.
fn from_order_major(src: &[f64], lmax: usize, off: &[usize], dst: &mut [f64]) {
    for nb in (0..=lmax).step_by(TB) {
        let ne = (nb + TB).min(lmax + 1);
        for m in 0..ne {
            let n0 = m.max(nb);
            let mut i = tri_index(n0, m);
            for (&v, n) in src[off[m] + n0 - m..off[m] + ne - m].iter().zip(n0..) {
                dst[i] = v;
                i += n + 1;
            }
        }
    }
}

#[inline(always)]
fn lanes<const L: usize>(s: &[f64]) -> &[f64; L] {
    s.try_into().expect("block of L lanes")
}

/// The first degree at which any lane of a block starts (NEVER if none does).
#[inline(always)]
fn block_start<const L: usize>(s: &BlockSeeds<L>) -> usize {
    s.n0.iter().copied().min().unwrap_or(NEVER) as usize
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

/// Append the rescaled recurrence of order `m` to `a`, `s` (index k = n − m, k = 0..=lmax − m).
///
/// The normalised recurrence is P̄_n = α_n x P̄_{n−1} − β_n P̄_{n−2}. With P̄_n = s_n Q_n and
/// s_n = β_n s_{n−2} it becomes Q_n = a_n x Q_{n−1} − Q_{n−2}, a_n = α_n s_{n−1} / s_n, which
/// saves one multiply per lane and degree in the kernels; the coefficients are multiplied by s_n
/// once per call instead. s_m = s_{m+1} = 1 (β_{m+1} = 0: that step has no P̄_{m−1} term). Each
/// β_n ≈ 1 and s_n stays within [0.1, 1.2] up to degree 10 000 (a slowly varying product), so the
/// rescaling neither overflows nor costs accuracy: the rounding per step is that of a_n x, as
/// before that of α_n x and β_n P̄_{n−2}.
fn rescaled_recurrence(m: usize, lmax: usize, a: &mut Vec<f64>, s: &mut Vec<f64>) {
    let k0 = s.len();
    for n in m..=lmax {
        let k = n - m;
        let sn = if k < 2 {
            1.0
        } else {
            beta(n, m) * s[k0 + k - 2]
        };
        s.push(sn);
        a.push(if k == 0 {
            0.0
        } else {
            alpha(n, m) * s[k0 + k - 1] / sn
        });
    }
}

/// Where each (m, ring pair) recurrence reaches 2^-480; extended-range seeds (Fukushima 2012).
/// Runs the rescaled recurrence (coefficients `al`, layout `rec_offset`) in X-number form, so
/// the seeds are Q = P̄ / s directly; the start is where |Q| (within a factor 10 of |P̄|) reaches
/// 2^-480.
fn compute_seeds(
    lmax: usize,
    geom: &GlGeometry,
    npairs: usize,
    npad: usize,
    rec_offset: &[usize],
    al: &[f64],
) -> Seeds {
    let total = (lmax + 1) * npad;
    let mut n0 = vec![NEVER; total];
    let mut prev = vec![0.0; total];
    let mut cur = vec![0.0; total];
    for j in 0..npairs {
        let x = geom.gl.cos_theta[j];
        let s = geom.gl.sin_theta[j];
        let mut sect = XNum::new(P00);
        for m in 0..=lmax {
            if m > 0 {
                sect = sect.mul_f64(sectoral_factor(m) * s);
            }
            let idx = m * npad + j;
            if sect.f == 0.0 {
                break;
            }
            let off = rec_offset[m];
            let al = &al[off..off + lmax + 1 - m];
            // Q_m = P̄_m^m (s_m = 1)
            let first = if sect.e == 0 {
                Some((m, 0.0, sect.f))
            } else {
                first_representable(m, x, sect, al)
            };
            if let Some((n, p, c)) = first.and_then(|f| seed_degree(m, x, f, al)) {
                n0[idx] = n as u32;
                prev[idx] = p;
                cur[idx] = c;
            }
        }
    }
    Seeds { n0, prev, cur }
}

/// The first degree n at which the X-number recurrence of order m from the sectoral value
/// `sect` (exponent < 0) reaches |Q_n| ≥ 2^-480, with (n, Q_{n−1}, Q_n) as plain doubles.
fn first_representable(m: usize, x: f64, sect: XNum, al: &[f64]) -> Option<(usize, f64, f64)> {
    let (mut pv, mut cv, mut e) = (0.0f64, sect.f, sect.e);
    for (k, &a) in al.iter().enumerate().skip(1) {
        let nv = a * x * cv - pv;
        pv = cv;
        cv = nv;
        if cv.abs() >= SQRT_BIG {
            cv *= BIG_INV;
            pv *= BIG_INV;
            e += 1;
            if e == 0 {
                return Some((m + k, pv, cv));
            }
        }
    }
    None
}

/// Polar skipping: where the kernels start the recurrence of one (m, ring pair), given the first
/// representable degree `first` = (n, Q_{n−1}, Q_n). Every degree before the returned start has
/// |P̄_n^m| < SKIP_BELOW (|Q| < SKIP_BELOW / 2 and s_n ≤ 1.2, see [`rescaled_recurrence`]), so
/// the terms left out change each ring value by less than SKIP_BELOW · Σ|c| ≈ 4e-121 · Σ|c|,
/// far below the rounding of the sum (≥ 1e-16 · max|c|) for any degree this code accepts. Within
/// that freedom the start is moved to a multiple of SEED_ALIGN degrees where possible, so the
/// lanes of a block share few start degrees (each distinct one costs a break in the kernel's
/// plain loop). `None`: the lane stays below SKIP_BELOW up to `lmax` and is skipped entirely.
fn seed_degree(
    m: usize,
    x: f64,
    first: (usize, f64, f64),
    al: &[f64],
) -> Option<(usize, f64, f64)> {
    let lmax = m + al.len() - 1;
    let below = SKIP_BELOW / 2.0;
    let mut start = first;
    let (mut n, mut p, mut c) = first;
    while c.abs() < below {
        // every degree ≤ n is below the threshold: the recurrence may start at n + 1
        if n == lmax {
            return None;
        }
        n += 1;
        let nv = al[n - m] * x * c - p;
        p = c;
        c = nv;
        if n % SEED_ALIGN == 0 {
            start = (n, p, c);
        }
    }
    Some(start)
}

/// The next seed degree after `n` in a block (NEVER if none).
#[inline(always)]
fn next_after<const L: usize>(n0: &[u32; L], n: usize) -> usize {
    let mut best = NEVER as usize;
    for &v in n0 {
        let v = v as usize;
        if v > n && v < best {
            best = v;
        }
    }
    best
}

/// The rescaled three-term recurrence of one block of L lanes: Q at the last two degrees of every
/// lane (zero in lanes whose seed degree has not been reached yet). With P̄_n^m = s_n Q_n and
/// s_n = β_n s_{n−2} (see [`rescaled_recurrence`]) the recurrence is Q_n = a_n x Q_{n−1} − Q_{n−2}:
/// one multiply and one FMA per lane and degree instead of two multiplies and an FMA.
struct Recurrence<'a, const L: usize> {
    x: &'a [f64; L],
    prev: [f64; L],
    cur: [f64; L],
}

impl<'a, const L: usize> Recurrence<'a, L> {
    #[inline(always)]
    fn new(x: &'a [f64; L]) -> Self {
        Self::with_state(x, &[[0.0; L]; 2])
    }

    /// Resume from `state` = (Q at the previous degree, Q at the current one).
    #[inline(always)]
    fn with_state(x: &'a [f64; L], state: &[[f64; L]; 2]) -> Self {
        Recurrence {
            x,
            prev: state[0],
            cur: state[1],
        }
    }

    /// Q at the next degree for all lanes, from its coefficient `a`. Branch-free and without
    /// per-lane indexing, so the block stays in vector registers.
    #[inline(always)]
    fn step<F: MulAdd>(&mut self, a: f64) -> [f64; L] {
        let mut nx = [0.0; L];
        for l in 0..L {
            // one FMA on the dependency chain through `cur`
            nx[l] = F::fma(a * self.x[l], self.cur[l], -self.prev[l]);
        }
        self.prev = self.cur;
        self.cur = nx;
        nx
    }

    /// [`Self::step`] to degree `n`, then the lanes whose recurrence starts at `n` take their seeds
    /// (values at n − 1 and n).
    #[inline(always)]
    fn step_seeded<F: MulAdd>(&mut self, a: f64, n: usize, s: &BlockSeeds<L>) -> [f64; L] {
        self.step::<F>(a);
        for l in 0..L {
            let hit = s.n0[l] as usize == n;
            self.prev[l] = if hit { s.prev[l] } else { self.prev[l] };
            self.cur[l] = if hit { s.cur[l] } else { self.cur[l] };
        }
        self.cur
    }
}

/// Seeds of one block of lanes: start degree and Q at n0 − 1, n0 of every lane.
#[derive(Clone, Copy)]
struct BlockSeeds<'a, const L: usize> {
    n0: &'a [u32; L],
    prev: &'a [f64; L],
    cur: &'a [f64; L],
}

/// What a Legendre sum does with the values Q_n, n = m + k, of a block: synthesis accumulates
/// coefficient × Q into the lanes, analysis accumulates data × Q into rows per degree. Even k
/// feed the part symmetric about the equator, odd k the antisymmetric part.
trait Sink<const L: usize> {
    fn even<F: MulAdd>(&mut self, k: usize, p: &[f64; L]);
    fn odd<F: MulAdd>(&mut self, k: usize, p: &[f64; L]);

    #[inline(always)]
    fn put<F: MulAdd>(&mut self, k: usize, p: &[f64; L]) {
        if k.is_multiple_of(2) {
            self.even::<F>(k, p)
        } else {
            self.odd::<F>(k, p)
        }
    }
}

/// Run the recurrence of order `m` (coefficients `al`, index n − m) over one block for the
/// `degrees` (from the state `rec` at degrees.start − 1), feeding every degree to `sink`. Seeds are injected at their start degrees;
/// between two start degrees the loop is plain (no per-degree test), two degrees per iteration
/// so the even/odd sinks alternate without a branch.
#[inline(always)]
fn legendre_block<F: MulAdd, S: Sink<L>, const L: usize>(
    m: usize,
    al: &[f64],
    degrees: std::ops::Range<usize>,
    rec: &mut Recurrence<L>,
    seeds: BlockSeeds<L>,
    sink: &mut S,
) {
    debug_assert!(degrees.end <= m + al.len());
    // Resuming at degrees.start: lanes seeded before it carry on from `rec`, the others are
    // still zero and are seeded on the way (a seeded step where no lane starts is a plain one).
    let mut n = degrees.start.max(block_start(&seeds));
    while n < degrees.end {
        let k = n - m;
        let p = rec.step_seeded::<F>(al[k], n, &seeds);
        sink.put::<F>(k, &p);
        let end = next_after(seeds.n0, n).min(degrees.end);
        let (mut k, kend) = (k + 1, end - m);
        if k < kend && k % 2 == 1 {
            let p = rec.step::<F>(al[k]);
            sink.odd::<F>(k, &p);
            k += 1;
        }
        while k + 1 < kend {
            let p = rec.step::<F>(al[k]);
            sink.even::<F>(k, &p);
            let q = rec.step::<F>(al[k + 1]);
            sink.odd::<F>(k + 1, &q);
            k += 2;
        }
        if k < kend {
            let p = rec.step::<F>(al[k]);
            sink.even::<F>(k, &p);
        }
        n = end;
    }
}

/// Synthesis: Σ_k (a_k s_k, b_k s_k) Q_{m+k} per lane, split into even and odd k.
struct SynthSink<'a> {
    ca: &'a [f64],
    cb: &'a [f64],
    /// even a, even b, odd a, odd b
    acc: [[f64; LS]; 4],
}

impl Sink<LS> for SynthSink<'_> {
    #[inline(always)]
    fn even<F: MulAdd>(&mut self, k: usize, p: &[f64; LS]) {
        let (c, d) = (self.ca[k], self.cb[k]);
        for l in 0..LS {
            self.acc[0][l] = F::fma(c, p[l], self.acc[0][l]);
            self.acc[1][l] = F::fma(d, p[l], self.acc[1][l]);
        }
    }

    #[inline(always)]
    fn odd<F: MulAdd>(&mut self, k: usize, p: &[f64; LS]) {
        let (c, d) = (self.ca[k], self.cb[k]);
        for l in 0..LS {
            self.acc[2][l] = F::fma(c, p[l], self.acc[2][l]);
            self.acc[3][l] = F::fma(d, p[l], self.acc[3][l]);
        }
    }
}

/// Analysis: row k (2R values: real then imaginary parts) += Σ_lanes g × Q_{m+k}, the LA lanes
/// folded into R. `g` holds the symmetric (re, im) and antisymmetric (re, im) data.
struct AnalysisSink<'a> {
    g: &'a [[f64; LA]; 4],
    acc: &'a mut [f64],
}

impl AnalysisSink<'_> {
    #[inline(always)]
    fn fold<F: MulAdd>(&mut self, k: usize, p: &[f64; LA], gr: &[f64; LA], gi: &[f64; LA]) {
        let row: &mut [f64; 2 * R] = (&mut self.acc[k * 2 * R..(k + 1) * 2 * R])
            .try_into()
            .expect("row");
        let (mut re, mut im) = ([0.0; R], [0.0; R]);
        re.copy_from_slice(&row[..R]);
        im.copy_from_slice(&row[R..]);
        for q in 0..LA / R {
            for l in 0..R {
                let h = q * R + l;
                re[l] = F::fma(p[h], gr[h], re[l]);
                im[l] = F::fma(p[h], gi[h], im[l]);
            }
        }
        row[..R].copy_from_slice(&re);
        row[R..].copy_from_slice(&im);
    }
}

impl Sink<LA> for AnalysisSink<'_> {
    #[inline(always)]
    fn even<F: MulAdd>(&mut self, k: usize, p: &[f64; LA]) {
        let g = self.g;
        self.fold::<F>(k, p, &g[0], &g[1]);
    }

    #[inline(always)]
    fn odd<F: MulAdd>(&mut self, k: usize, p: &[f64; LA]) {
        let g = self.g;
        self.fold::<F>(k, p, &g[2], &g[3]);
    }
}

/// One synthesis block: `out` = (even a, even b, odd a, odd b) sums of the LS lanes; `ca`, `cb`
/// are the coefficients of order m times s_n.
#[inline(always)]
fn synth_block_impl<F: MulAdd>(
    m: usize,
    al: &[f64],
    ca: &[f64],
    cb: &[f64],
    x: &[f64; LS],
    seeds: BlockSeeds<LS>,
    out: &mut [[f64; LS]; 4],
) {
    let mut sink = SynthSink {
        ca: &ca[..al.len()],
        cb: &cb[..al.len()],
        acc: [[0.0; LS]; 4],
    };
    let mut rec = Recurrence::new(x);
    legendre_block::<F, _, LS>(m, al, m..m + al.len(), &mut rec, seeds, &mut sink);
    *out = sink.acc;
}

/// One analysis block over the degrees n_from..n_to: adds the block's data `blk.g` × Q_n into
/// the rows `acc` (see [`AnalysisSink`]), resuming from and updating `blk.state`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn analysis_block_impl<F: MulAdd>(
    m: usize,
    al: &[f64],
    n_from: usize,
    n_to: usize,
    x: &[f64; LA],
    seeds: BlockSeeds<LA>,
    blk: &mut AnalysisBlock,
    acc: &mut [f64],
) {
    let mut sink = AnalysisSink {
        g: &blk.g,
        acc: &mut acc[..al.len() * 2 * R],
    };
    let mut rec = Recurrence::with_state(x, &blk.state);
    legendre_block::<F, _, LA>(m, al, n_from..n_to, &mut rec, seeds, &mut sink);
    blk.state = [rec.prev, rec.cur];
}

/// Per-block data of one order in analysis: the ring data (symmetric re, im, antisymmetric re,
/// im), the recurrence state between degree chunks and the block's first degree.
#[derive(Clone, Copy)]
struct AnalysisBlock {
    g: [[f64; LA]; 4],
    state: [[f64; LA]; 2],
    start: usize,
}

/// Degrees per chunk in analysis: all blocks of an order run through one chunk before the next,
/// so the chunk's accumulator rows (DCHUNK × 2R doubles, 16 KB) stay in L1 instead of streaming
/// the whole order's rows (128 KB at degree 1000) through L2 once per block.
const DCHUNK: usize = 128;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::legendre::pbar;

    fn random_coeffs(l: usize, seed: u64) -> ShCoeffs {
        let mut c = ShCoeffs::zeros(l);
        let mut s = seed;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for n in 0..=l {
            for m in 0..=n {
                c.set(n, m as i64, rnd()).unwrap();
                if m > 0 {
                    c.set(n, -(m as i64), rnd()).unwrap();
                }
            }
        }
        c
    }

    #[test]
    fn synthesis_matches_direct_sum() {
        let l = 13;
        let c = random_coeffs(l, 3);
        let plan = ShtPlan::new(l).unwrap();
        let g = plan.synthesis(&c).unwrap();
        let geom = plan.geometry();
        for &(i, j) in &[(0usize, 0usize), (3, 5), (7, 11), (13, 26)] {
            let (t, p) = (geom.gl.theta[i], geom.phi[j]);
            let mut r = 0.0;
            for n in 0..=l {
                for m in 0..=n {
                    r += pbar(n, m, t)
                        * (c.a(n, m) * (m as f64 * p).cos() + c.b(n, m) * (m as f64 * p).sin());
                }
            }
            let got = g.values[i * geom.nlon + j];
            assert!((got - r).abs() < 1e-12, "({i},{j}) got {got} want {r}");
        }
    }

    #[test]
    fn round_trip_exact() {
        for &l in &[0usize, 1, 2, 7, 16, 33, 64] {
            let c = random_coeffs(l, l as u64 + 1);
            for threads in [1, 2] {
                let plan = ShtPlan::with_options(
                    l,
                    ShtOptions {
                        grid_band_limit: None,
                        threads,
                    },
                )
                .unwrap();
                let back = plan.analysis(&plan.synthesis(&c).unwrap()).unwrap();
                let err = back.max_abs_diff(&c);
                assert!(err < 1e-13, "l={l} threads={threads} err={err}");
            }
        }
    }

    /// High enough that polar skipping and the seed alignment are active (the lanes nearest the
    /// poles start late or not at all for m near the degree).
    #[test]
    fn round_trip_with_polar_skipping() {
        let l = 400;
        let c = random_coeffs(l, 5);
        let plan = ShtPlan::new(l).unwrap();
        let skipped = (0..=l)
            .flat_map(|m| (0..plan.npairs).map(move |j| m * plan.npad + j))
            .filter(|&i| plan.seeds.n0[i] == NEVER)
            .count();
        assert!(skipped > plan.npairs, "skipping inactive: {skipped}");
        let back = plan.analysis(&plan.synthesis(&c).unwrap()).unwrap();
        let err = back.max_abs_diff(&c);
        // rounding of ~400-term sums of values up to ~20 (|c| ≤ 1): ~2e-13
        assert!(err < 1e-12, "err={err}");
    }

    /// Ring-pair counts whose last block is partly padding (51, 101 pairs: the AVX-512 kernel then
    /// runs 3 and 1 vectors of lanes), with two threads too.
    #[test]
    fn round_trip_partial_blocks() {
        for &l in &[100usize, 201] {
            let c = random_coeffs(l, l as u64 + 7);
            for threads in [1, 2] {
                let opts = ShtOptions {
                    grid_band_limit: None,
                    threads,
                };
                let plan = ShtPlan::with_options(l, opts).unwrap();
                let back = plan.analysis(&plan.synthesis(&c).unwrap()).unwrap();
                let err = back.max_abs_diff(&c);
                assert!(err < 1e-12, "l={l} threads={threads} err={err}");
            }
        }
    }

    /// Coefficients of a lower degree than the plan's are zero-padded.
    #[test]
    fn synthesis_of_lower_degree() {
        let (l, deg) = (40, 23);
        let c = random_coeffs(deg, 11);
        let mut padded = ShCoeffs::zeros(l);
        for n in 0..=deg {
            for m in -(n as i64)..=n as i64 {
                padded.set(n, m, c.get(n, m).unwrap()).unwrap();
            }
        }
        let plan = ShtPlan::new(l).unwrap();
        let (g, h) = (
            plan.synthesis(&c).unwrap(),
            plan.synthesis(&padded).unwrap(),
        );
        assert_eq!(g.values, h.values);
    }

    #[test]
    fn oversampled_grid_analysis() {
        let c = random_coeffs(10, 9);
        let plan = ShtPlan::with_options(
            10,
            ShtOptions {
                grid_band_limit: Some(25),
                threads: 1,
            },
        )
        .unwrap();
        let back = plan.analysis(&plan.synthesis(&c).unwrap()).unwrap();
        let err = back
            .a_slice()
            .iter()
            .zip(c.a_slice())
            .map(|(u, v)| (u - v).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-13);
    }
}
