//! Spherical-harmonic transforms on a Gauss–Legendre grid: synthesis (coefficients → grid) and
//! analysis by quadrature of Eq. 3 (grid → coefficients), exact for band-limited data.
//!
//! Plan once, transform many times: [`ShtPlan::new`] computes the Gauss–Legendre nodes,
//! the Legendre recurrence coefficients α_nm, β_nm, the extended-range seeds of every
//! (m, ring) (where the recurrence first leaves the range below 2^-480, so nothing underflows
//! up to very high degree), the FFT plans and an optional thread pool. Calls with a
//! [`ShtWorkspace`] then allocate nothing (single thread).
//!
//! Algorithm: for each order m, the Legendre sums over n run for blocks of 8 ring pairs
//! (north/south symmetric rings share the recurrence; even and odd n − m give the symmetric and
//! antisymmetric parts), vectorised by the compiler for AVX2/AVX-512 with run-time dispatch;
//! then one real FFT per ring (realfft/rustfft). Work O(N³), memory O(N²).

// Lane loops index several fixed-size arrays at once; that is what the vectoriser wants.
#![allow(clippy::needless_range_loop)]

use super::MathError;
use super::coeffs::{ShCoeffs, tri_index};
use super::grid::{GlGeometry, GlGrid};
use super::legendre::{P00, alpha, beta, sectoral_factor};
use super::simd::MulAdd;
use super::xnum::{BIG_INV, XNum};
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::f64::consts::PI;
use std::sync::Arc;

/// Lanes per kernel block (ring pairs processed together).
const B: usize = 16;
/// Width of the analysis accumulator rows (lanes are folded pairwise into them).
const R: usize = B / 2;
const NEVER: u32 = u32::MAX;
const SQRT_BIG: f64 = f64::from_bits(((1023 + 480) as u64) << 52);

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

/// Where the recurrence of each (m, ring pair) starts: degree `n0` and the values at n0 − 1, n0.
struct Seeds {
    n0: Vec<u32>,
    prev: Vec<f64>,
    cur: Vec<f64>,
    /// Smallest n0 of each (m, block).
    block_start: Vec<u32>,
}

/// A planned transform of degree `lmax` on a fixed Gauss–Legendre grid.
pub struct ShtPlan {
    lmax: usize,
    geometry: Arc<GlGeometry>,
    npairs: usize,
    nblocks: usize,
    /// cos θ of the northern ring of each pair, padded to a multiple of B with zeros.
    x: Vec<f64>,
    /// Start of order m in `alpha`/`beta` (index n − m).
    rec_offset: Vec<usize>,
    alpha: Vec<f64>,
    beta: Vec<f64>,
    seeds: Seeds,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    pool: Option<rayon::ThreadPool>,
    threads: usize,
}

/// Scratch of one worker.
struct Scratch {
    acc: Vec<f64>,
    ring_real: Vec<f64>,
    fft_scratch: Vec<Complex<f64>>,
}

/// Reusable buffers for [`ShtPlan`] calls; make one with [`ShtPlan::workspace`].
pub struct ShtWorkspace {
    /// Fourier coefficients, ring-major: `spec[ring * nfreq + m]`, so each ring's FFT works in
    /// place on its row.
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
        let nblocks = npairs.div_ceil(B);
        let npad = nblocks * B;
        let mut x = vec![0.0; npad];
        x[..npairs].copy_from_slice(&geometry.gl.cos_theta[..npairs]);

        let mut rec_offset = Vec::with_capacity(lmax + 2);
        let mut alpha_v = Vec::new();
        let mut beta_v = Vec::new();
        for m in 0..=lmax {
            rec_offset.push(alpha_v.len());
            alpha_v.push(0.0);
            beta_v.push(0.0);
            for n in m + 1..=lmax {
                alpha_v.push(alpha(n, m));
                beta_v.push(beta(n, m));
            }
        }
        rec_offset.push(alpha_v.len());

        let seeds = compute_seeds(
            lmax,
            &geometry,
            npairs,
            nblocks,
            &rec_offset,
            &alpha_v,
            &beta_v,
        );

        let mut planner = RealFftPlanner::<f64>::new();
        let r2c = planner.plan_fft_forward(geometry.nlon);
        let c2r = planner.plan_fft_inverse(geometry.nlon);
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
            nblocks,
            x,
            rec_offset,
            alpha: alpha_v,
            beta: beta_v,
            seeds,
            r2c,
            c2r,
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
        let nfreq = nlon / 2 + 1;
        let fft_len = self.r2c.get_scratch_len().max(self.c2r.get_scratch_len());
        let scratch = (0..self.threads)
            .map(|_| Scratch {
                acc: vec![0.0; (self.lmax + 1) * 2 * R],
                ring_real: vec![0.0; nlon],
                fft_scratch: vec![Complex::new(0.0, 0.0); fft_len],
            })
            .collect();
        let ncoef = self.rec_offset[self.lmax + 1];
        ShtWorkspace {
            spec: vec![Complex::new(0.0, 0.0); nfreq * nlat],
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

    /// Run `f(worker, ring)` for every ring, contiguous ranges per worker.
    fn for_each_ring(&self, ws_scratch: &mut [Scratch], f: impl Fn(&mut Scratch, usize) + Sync) {
        let nlat = self.geometry.nlat();
        match &self.pool {
            None => {
                let s = &mut ws_scratch[0];
                for i in 0..nlat {
                    f(s, i);
                }
            }
            Some(pool) => {
                let t = self.threads;
                let per = nlat.div_ceil(t);
                pool.scope(|scope| {
                    for (w, s) in ws_scratch.iter_mut().enumerate() {
                        let f = &f;
                        scope.spawn(move |_| {
                            for i in (w * per)..((w + 1) * per).min(nlat) {
                                f(s, i);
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
        let nlat = self.geometry.nlat();
        let nlon = self.geometry.nlon;
        let nfreq = nlon / 2 + 1;
        let off = &self.rec_offset;
        to_order_major(c.a_slice(), c.degree(), lmax, off, &mut ws.coef_a);
        to_order_major(c.b_slice(), c.degree(), lmax, off, &mut ws.coef_b);
        let (coef_a, coef_b) = (&ws.coef_a, &ws.coef_b);
        let spec = SyncPtr(ws.spec.as_mut_ptr());
        let npad = self.nblocks * B;
        self.for_each_order(&mut ws.scratch, |_, m| {
            let kmax = lmax - m;
            let scale = if m == 0 { 1.0 } else { 0.5 };
            let (r0, r1) = (off[m], off[m + 1]);
            let (al, be) = (&self.alpha[r0..r1], &self.beta[r0..r1]);
            for blk in 0..self.nblocks {
                let base = blk * B;
                let start = self.seeds.block_start[m * self.nblocks + blk];
                let mut acc = [[0.0; B]; 4];
                if (start as usize) <= lmax {
                    let so = m * npad + base;
                    synth_kernel(
                        m,
                        lmax,
                        al,
                        be,
                        &coef_a[r0..r1],
                        &coef_b[r0..r1],
                        lanes(&self.x[base..base + B]),
                        lanes_u(&self.seeds.n0[so..so + B]),
                        lanes(&self.seeds.prev[so..so + B]),
                        lanes(&self.seeds.cur[so..so + B]),
                        &mut acc,
                    );
                }
                debug_assert!(kmax + 1 == r1 - r0);
                let [ea, eb, oa, ob] = acc;
                for l in 0..B.min(self.npairs - base) {
                    let j = base + l;
                    let north = Complex::new(ea[l] + oa[l], -(eb[l] + ob[l])) * scale;
                    let south = Complex::new(ea[l] - oa[l], -(eb[l] - ob[l])) * scale;
                    // SAFETY: order m owns column m of every ring row.
                    unsafe {
                        *spec.at(j * nfreq + m) = north;
                        let js = nlat - 1 - j;
                        if js != j {
                            *spec.at(js * nfreq + m) = south;
                        }
                    }
                }
            }
        });
        let outp = SyncPtr(out.values.as_mut_ptr());
        self.for_each_ring(&mut ws.scratch, |s, i| {
            // SAFETY: ring i owns its spectrum row and its output row.
            let (ring_spec, row) = unsafe {
                (
                    std::slice::from_raw_parts_mut(spec.at(i * nfreq), nfreq),
                    std::slice::from_raw_parts_mut(outp.at(i * nlon), nlon),
                )
            };
            // The inverse FFT uses its input as scratch: clear the orders above lmax every call.
            ring_spec[lmax + 1..].fill(Complex::new(0.0, 0.0));
            // Imaginary parts of DC (b_n^0 = 0) and Nyquist (> lmax) are exactly zero.
            self.c2r
                .process_with_scratch(ring_spec, row, &mut s.fft_scratch)
                .expect("FFT sizes fixed by the plan");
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
        let nlat = self.geometry.nlat();
        let nlon = self.geometry.nlon;
        let nfreq = nlon / 2 + 1;
        let dphi = 2.0 * PI / nlon as f64;
        let spec = SyncPtr(ws.spec.as_mut_ptr());
        let w = &self.geometry.gl.weights;
        self.for_each_ring(&mut ws.scratch, |s, i| {
            // quadrature weight folded into the samples; the FFT overwrites its input
            let f = w[i] * dphi;
            for (d, v) in s.ring_real.iter_mut().zip(g.row(i)) {
                *d = v * f;
            }
            // SAFETY: ring i owns its spectrum row.
            let ring_spec = unsafe { std::slice::from_raw_parts_mut(spec.at(i * nfreq), nfreq) };
            self.r2c
                .process_with_scratch(&mut s.ring_real, ring_spec, &mut s.fft_scratch)
                .expect("FFT sizes fixed by the plan");
        });
        let off = &self.rec_offset;
        let ap = SyncPtr(ws.coef_a.as_mut_ptr());
        let bp = SyncPtr(ws.coef_b.as_mut_ptr());
        let npad = self.nblocks * B;
        self.for_each_order(&mut ws.scratch, |s, m| {
            let kmax = lmax - m;
            let acc = &mut s.acc[..(kmax + 1) * 2 * R];
            acc.fill(0.0);
            let (r0, r1) = (off[m], off[m + 1]);
            let (al, be) = (&self.alpha[r0..r1], &self.beta[r0..r1]);
            for blk in 0..self.nblocks {
                let base = blk * B;
                let start = self.seeds.block_start[m * self.nblocks + blk];
                if start as usize > lmax {
                    continue;
                }
                let mut gs = [[0.0; B]; 4];
                for l in 0..B.min(self.npairs - base) {
                    let j = base + l;
                    let js = nlat - 1 - j;
                    // SAFETY: read-only in this phase.
                    let gn = unsafe { *spec.at(j * nfreq + m) };
                    let (sym, anti) = if js != j {
                        let gsouth = unsafe { *spec.at(js * nfreq + m) };
                        (gn + gsouth, gn - gsouth)
                    } else {
                        (gn, gn)
                    };
                    gs[0][l] = sym.re;
                    gs[1][l] = sym.im;
                    gs[2][l] = anti.re;
                    gs[3][l] = anti.im;
                }
                let so = m * npad + base;
                analysis_kernel(
                    m,
                    lmax,
                    al,
                    be,
                    lanes(&self.x[base..base + B]),
                    lanes_u(&self.seeds.n0[so..so + B]),
                    lanes(&self.seeds.prev[so..so + B]),
                    lanes(&self.seeds.cur[so..so + B]),
                    &gs,
                    acc,
                );
            }
            for k in 0..=kmax {
                let re: f64 = acc[k * 2 * R..k * 2 * R + R].iter().sum();
                let im: f64 = acc[k * 2 * R + R..(k + 1) * 2 * R].iter().sum();
                // SAFETY: order m owns its range r0..r1 of the order-major buffers.
                unsafe {
                    *ap.at(r0 + k) = re;
                    *bp.at(r0 + k) = if m == 0 { 0.0 } else { -im };
                }
            }
        });
        let (a_out, b_out) = out.slices_mut();
        from_order_major(&ws.coef_a, lmax, off, a_out);
        from_order_major(&ws.coef_b, lmax, off, b_out);
        Ok(())
    }
}

/// Degrees per tile of the layout transposes: the reads of one tile come from TB rows of the
/// triangular layout at once, so both sides stream through cache lines instead of striding.
const TB: usize = 16;

/// Triangular (degree-major) coefficients of degree `deg` → order-major `dst` of degree `lmax`
/// (`dst[off[m] + n − m]`), zero above `deg`.
fn to_order_major(src: &[f64], deg: usize, lmax: usize, off: &[usize], dst: &mut [f64]) {
    for nb in (0..=lmax).step_by(TB) {
        let ne = (nb + TB).min(lmax + 1);
        for m in 0..ne {
            for n in m.max(nb)..ne {
                dst[off[m] + n - m] = if n <= deg { src[tri_index(n, m)] } else { 0.0 };
            }
        }
    }
}

/// The inverse of [`to_order_major`] for degree `lmax`.
fn from_order_major(src: &[f64], lmax: usize, off: &[usize], dst: &mut [f64]) {
    for nb in (0..=lmax).step_by(TB) {
        let ne = (nb + TB).min(lmax + 1);
        for m in 0..ne {
            for n in m.max(nb)..ne {
                dst[tri_index(n, m)] = src[off[m] + n - m];
            }
        }
    }
}

#[inline(always)]
fn lanes(s: &[f64]) -> &[f64; B] {
    s.try_into().expect("block of B lanes")
}

#[inline(always)]
fn lanes_u(s: &[u32]) -> &[u32; B] {
    s.try_into().expect("block of B lanes")
}

/// Where each (m, ring pair) recurrence reaches 2^-480; extended-range seeds (Fukushima 2012).
fn compute_seeds(
    lmax: usize,
    geom: &GlGeometry,
    npairs: usize,
    nblocks: usize,
    rec_offset: &[usize],
    al: &[f64],
    be: &[f64],
) -> Seeds {
    let npad = nblocks * B;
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
            if sect.e == 0 {
                n0[idx] = m as u32;
                cur[idx] = sect.f;
                continue;
            }
            let (mut pv, mut cv, mut e) = (0.0f64, sect.f, sect.e);
            let off = rec_offset[m];
            for n in m + 1..=lmax {
                let k = n - m;
                let nv = al[off + k] * x * cv - be[off + k] * pv;
                pv = cv;
                cv = nv;
                if cv.abs() >= SQRT_BIG {
                    cv *= BIG_INV;
                    pv *= BIG_INV;
                    e += 1;
                    if e == 0 {
                        n0[idx] = n as u32;
                        prev[idx] = pv;
                        cur[idx] = cv;
                        break;
                    }
                }
            }
        }
    }
    let mut block_start = vec![NEVER; (lmax + 1) * nblocks];
    for m in 0..=lmax {
        for b in 0..nblocks {
            block_start[m * nblocks + b] = (0..B)
                .map(|l| n0[m * npad + b * B + l])
                .min()
                .unwrap_or(NEVER);
        }
    }
    Seeds {
        n0,
        prev,
        cur,
        block_start,
    }
}

/// The next injection degree after `n` in a block (NEVER if none).
#[inline(always)]
fn next_after(n0: &[u32; B], n: usize) -> usize {
    let mut best = NEVER as usize;
    for &v in n0 {
        let v = v as usize;
        if v > n && v < best {
            best = v;
        }
    }
    best
}

/// The three-term recurrence of one block of lanes: P̄ at the last two degrees of every lane
/// (zero in lanes whose seed degree has not been reached yet).
struct Recurrence<'a> {
    x: &'a [f64; B],
    prev: [f64; B],
    cur: [f64; B],
}

impl<'a> Recurrence<'a> {
    #[inline(always)]
    fn new(x: &'a [f64; B]) -> Self {
        Recurrence {
            x,
            prev: [0.0; B],
            cur: [0.0; B],
        }
    }

    /// P̄ at the next degree for all lanes, from α_nm = `a`, β_nm = `b`. Branch-free and without
    /// per-lane indexing, so the block stays in vector registers.
    #[inline(always)]
    fn step<F: MulAdd>(&mut self, a: f64, b: f64) -> [f64; B] {
        let mut nx = [0.0; B];
        for l in 0..B {
            // one FMA on the dependency chain through `cur`
            nx[l] = F::fma(a * self.x[l], self.cur[l], -(b * self.prev[l]));
        }
        self.prev = self.cur;
        self.cur = nx;
        nx
    }

    /// [`Self::step`] to degree `n`, then the lanes whose recurrence starts at `n` take their seeds
    /// (values at n − 1 and n).
    #[inline(always)]
    fn step_seeded<F: MulAdd>(&mut self, a: f64, b: f64, n: usize, s: &BlockSeeds) -> [f64; B] {
        self.step::<F>(a, b);
        for l in 0..B {
            let hit = s.n0[l] as usize == n;
            self.prev[l] = if hit { s.prev[l] } else { self.prev[l] };
            self.cur[l] = if hit { s.cur[l] } else { self.cur[l] };
        }
        self.cur
    }
}

/// Seeds of one block of lanes: start degree and P̄ at n0 − 1, n0 of every lane.
#[derive(Clone, Copy)]
struct BlockSeeds<'a> {
    n0: &'a [u32; B],
    prev: &'a [f64; B],
    cur: &'a [f64; B],
}

/// What a Legendre sum does with the values P̄_n^m, n = m + k, of a block: synthesis
/// accumulates coefficient × P̄ into the lanes, analysis accumulates data × P̄ into rows per
/// degree. Even k feed the part symmetric about the equator, odd k the antisymmetric part.
trait Sink {
    fn even<F: MulAdd>(&mut self, k: usize, p: &[f64; B]);
    fn odd<F: MulAdd>(&mut self, k: usize, p: &[f64; B]);

    #[inline(always)]
    fn put<F: MulAdd>(&mut self, k: usize, p: &[f64; B]) {
        if k % 2 == 0 {
            self.even::<F>(k, p)
        } else {
            self.odd::<F>(k, p)
        }
    }
}

/// Run the recurrence of order `m` over one block up to degree `lmax`, feeding every degree to
/// `sink`. Seeds are injected at their start degrees; between two start degrees the loop is
/// plain (no per-degree test), two degrees per iteration so the even/odd sinks alternate
/// without a branch.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn legendre_block<F: MulAdd, S: Sink>(
    m: usize,
    lmax: usize,
    al: &[f64],
    be: &[f64],
    x: &[f64; B],
    seeds: BlockSeeds,
    sink: &mut S,
) {
    let mut rec = Recurrence::new(x);
    let mut n = seeds.n0.iter().copied().min().unwrap_or(NEVER) as usize;
    while n <= lmax {
        let k = n - m;
        let p = rec.step_seeded::<F>(al[k], be[k], n, &seeds);
        sink.put::<F>(k, &p);
        let end = next_after(seeds.n0, n).min(lmax + 1);
        let (mut k, kend) = (k + 1, end - m);
        if k < kend && k % 2 == 1 {
            let p = rec.step::<F>(al[k], be[k]);
            sink.odd::<F>(k, &p);
            k += 1;
        }
        while k + 1 < kend {
            let p = rec.step::<F>(al[k], be[k]);
            sink.even::<F>(k, &p);
            let q = rec.step::<F>(al[k + 1], be[k + 1]);
            sink.odd::<F>(k + 1, &q);
            k += 2;
        }
        if k < kend {
            let p = rec.step::<F>(al[k], be[k]);
            sink.even::<F>(k, &p);
        }
        n = end;
    }
}

/// Synthesis: Σ_k (a_k, b_k) P̄_{m+k} per lane, split into even and odd k.
struct SynthSink<'a> {
    ca: &'a [f64],
    cb: &'a [f64],
    /// even a, even b, odd a, odd b
    acc: [[f64; B]; 4],
}

impl Sink for SynthSink<'_> {
    #[inline(always)]
    fn even<F: MulAdd>(&mut self, k: usize, p: &[f64; B]) {
        let (c, d) = (self.ca[k], self.cb[k]);
        for l in 0..B {
            self.acc[0][l] = F::fma(c, p[l], self.acc[0][l]);
            self.acc[1][l] = F::fma(d, p[l], self.acc[1][l]);
        }
    }

    #[inline(always)]
    fn odd<F: MulAdd>(&mut self, k: usize, p: &[f64; B]) {
        let (c, d) = (self.ca[k], self.cb[k]);
        for l in 0..B {
            self.acc[2][l] = F::fma(c, p[l], self.acc[2][l]);
            self.acc[3][l] = F::fma(d, p[l], self.acc[3][l]);
        }
    }
}

/// Analysis: row k (2R values: real then imaginary parts) += Σ_lanes g × P̄_{m+k}, the B lanes
/// folded pairwise into R. `g` holds the symmetric (re, im) and antisymmetric (re, im) data.
struct AnalysisSink<'a> {
    g: &'a [[f64; B]; 4],
    acc: &'a mut [f64],
}

impl AnalysisSink<'_> {
    #[inline(always)]
    fn fold<F: MulAdd>(&mut self, k: usize, p: &[f64; B], gr: &[f64; B], gi: &[f64; B]) {
        let row: &mut [f64; 2 * R] = (&mut self.acc[k * 2 * R..(k + 1) * 2 * R])
            .try_into()
            .expect("row");
        for l in 0..R {
            let h = l + R;
            row[l] = F::fma(p[l], gr[l], F::fma(p[h], gr[h], row[l]));
            row[R + l] = F::fma(p[l], gi[l], F::fma(p[h], gi[h], row[R + l]));
        }
    }
}

impl Sink for AnalysisSink<'_> {
    #[inline(always)]
    fn even<F: MulAdd>(&mut self, k: usize, p: &[f64; B]) {
        let g = self.g;
        self.fold::<F>(k, p, &g[0], &g[1]);
    }

    #[inline(always)]
    fn odd<F: MulAdd>(&mut self, k: usize, p: &[f64; B]) {
        let g = self.g;
        self.fold::<F>(k, p, &g[2], &g[3]);
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn synth_block_impl<F: MulAdd>(
    m: usize,
    lmax: usize,
    al: &[f64],
    be: &[f64],
    ca: &[f64],
    cb: &[f64],
    x: &[f64; B],
    n0: &[u32; B],
    sp: &[f64; B],
    sc: &[f64; B],
    out: &mut [[f64; B]; 4],
) {
    let kmax = lmax - m;
    let mut sink = SynthSink {
        ca: &ca[..=kmax],
        cb: &cb[..=kmax],
        acc: [[0.0; B]; 4],
    };
    let seeds = BlockSeeds {
        n0,
        prev: sp,
        cur: sc,
    };
    legendre_block::<F, _>(m, lmax, &al[..=kmax], &be[..=kmax], x, seeds, &mut sink);
    *out = sink.acc;
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn analysis_block_impl<F: MulAdd>(
    m: usize,
    lmax: usize,
    al: &[f64],
    be: &[f64],
    x: &[f64; B],
    n0: &[u32; B],
    sp: &[f64; B],
    sc: &[f64; B],
    g: &[[f64; B]; 4],
    acc: &mut [f64],
) {
    let kmax = lmax - m;
    let mut sink = AnalysisSink {
        g,
        acc: &mut acc[..(kmax + 1) * 2 * R],
    };
    let seeds = BlockSeeds {
        n0,
        prev: sp,
        cur: sc,
    };
    legendre_block::<F, _>(m, lmax, &al[..=kmax], &be[..=kmax], x, seeds, &mut sink);
}

crate::dispatch_kernel!(fn synth_kernel(m: usize, lmax: usize, al: &[f64], be: &[f64], ca: &[f64], cb: &[f64], x: &[f64; B], n0: &[u32; B], sp: &[f64; B], sc: &[f64; B], out: &mut [[f64; B]; 4]) => synth_block_impl);
crate::dispatch_kernel!(fn analysis_kernel(m: usize, lmax: usize, al: &[f64], be: &[f64], x: &[f64; B], n0: &[u32; B], sp: &[f64; B], sc: &[f64; B], g: &[[f64; B]; 4], acc: &mut [f64]) => analysis_block_impl);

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
