//! The transform kernels: the Legendre sums of one order over blocks of ring pairs (synthesis
//! and analysis, the recurrence between seed degrees), the FFT packing of two real rings into
//! one complex transform, and the coefficient layout transposes.

// Lane loops index several fixed-size arrays at once; that is what the vectoriser wants.
#![allow(clippy::needless_range_loop)]

use super::*;

/// Synthesis, Legendre part, of order `m`: the Fourier coefficients of every ring in column m of
/// `spec` (ring-major here, `spec[ring * (lmax + 1) + m]`: in synthesis the strided writes cost
/// less than a transpose), from the order-major coefficients (times s_n).
#[inline(always)]
pub(super) fn synth_order_impl<F: MulAdd>(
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
pub(super) fn analysis_order_impl<F: MulAdd>(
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
pub(super) fn sum_tree(v: &[f64; R]) -> f64 {
    let mut h = [0.0; R / 2];
    for i in 0..R / 2 {
        h[i] = v[i] + v[i + R / 2];
    }
    (h[0] + h[2]) + (h[1] + h[3])
}

/// The analysis data of order m for the LA ring pairs from `base`: symmetric (re, im) and
/// antisymmetric (re, im) parts of the north and south ring spectra.
#[inline(always)]
pub(super) fn gather_block(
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

/// Whether the AVX-512 analysis kernel ([`analysis_kernel_wide`], up to 32 lanes) can run.
pub(super) fn wide_kernel() -> bool {
    cfg!(target_arch = "x86_64") && crate::math::simd::isa() == crate::math::simd::Isa::Avx512
}

/// Analysis of `v` vectors of 8 lanes from block `b` (up to two blocks; only where
/// [`wide_kernel`]).
#[allow(clippy::too_many_arguments)]
pub(super) fn analysis_kernel_wide(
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
pub(super) fn reduce_rows_wide(acc: &[f64], sc: &[f64], re: &mut [f64], im: &mut [f64]) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        assert!(wide_kernel());
        // SAFETY: the CPU has AVX-512F (checked at run time by `isa`).
        unsafe { avx512::reduce_rows(acc, sc, re, im) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("no wide kernel on this architecture")
}

crate::dispatch_kernel!(pub(super) fn analysis_kernel(m: usize, al: &[f64], n_from: usize, n_to: usize, x: &[f64; LA], seeds: BlockSeeds<LA>, blk: &mut AnalysisBlock, acc: &mut [f64]) => analysis_block_impl);
crate::dispatch_kernel!(pub(super) fn synth_order(plan: &ShtPlan, m: usize, coef_a: &[f64], coef_b: &[f64], spec: SyncPtr<Complex<f64>>) => synth_order_impl);
crate::dispatch_kernel!(pub(super) fn analysis_order(plan: &ShtPlan, m: usize, spec: SyncPtr<Complex<f64>>, acc: &mut [f64], blocks: &mut [AnalysisBlock], ap: SyncPtr<f64>, bp: SyncPtr<f64>) => analysis_order_impl);

/// Two real rings in one complex FFT: with z = x + i y the spectrum is Z[k] = X[k] + i Y[k] and
/// Z[n − k] = conj(X[k]) + i conj(Y[k]) (X, Y are Hermitian). Fills `buf` (length n > 2 lmax)
/// from the half spectra `x`, `y` (orders 0..=lmax, higher ones zero; `None`: y = 0). The DC
/// terms are real by construction (b_n^0 = 0); their imaginary parts are dropped.
#[inline(always)]
// F selects the ISA wrapper of `dispatch_kernel!`; the body has no FMA of its own.
#[allow(clippy::extra_unused_type_parameters)]
pub(super) fn pack_two_spectra_impl<F: MulAdd>(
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
pub(super) fn unpack_group_impl<F: MulAdd>(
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
pub(super) fn weigh_rings_impl<F: MulAdd>(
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

crate::dispatch_kernel!(pub(super) fn weigh_rings(r0: &[f64], f0: f64, r1: Option<(&[f64], f64)>, buf: &mut [Complex<f64>]) => weigh_rings_impl);
crate::dispatch_kernel!(pub(super) fn unpack_group(bufs: &[Complex<f64>], n: usize, ns: usize, spec: SyncPtr<Complex<f64>>, nlat: usize, rings: std::ops::Range<usize>) => unpack_group_impl);

// Vectorised for the machine like the kernels (F is unused).
crate::dispatch_kernel!(pub(super) fn pack_two_spectra(x: &[Complex<f64>], y: Option<&[Complex<f64>]>, buf: &mut [Complex<f64>]) => pack_two_spectra_impl);

/// Degrees per tile of the layout transposes: the reads of one tile come from TB rows of the
/// triangular layout at once, so both sides stream through cache lines instead of striding.
pub(super) const TB: usize = 16;

/// Triangular (degree-major) coefficients of degree `deg` → order-major `dst` of degree `lmax`
/// (`dst[off[m] + n − m]`), times `scale` (same layout as `dst`), zero above `deg`.
pub(super) fn to_order_major(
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
pub(super) fn from_order_major(src: &[f64], lmax: usize, off: &[usize], dst: &mut [f64]) {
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
pub(super) fn lanes<const L: usize>(s: &[f64]) -> &[f64; L] {
    s.try_into().expect("block of L lanes")
}

/// The first degree at which any lane of a block starts (NEVER if none does).
#[inline(always)]
pub(super) fn block_start<const L: usize>(s: &BlockSeeds<L>) -> usize {
    s.n0.iter().copied().min().unwrap_or(NEVER) as usize
}

/// The rescaled three-term recurrence of one block of L lanes: Q at the last two degrees of every
/// lane (zero in lanes whose seed degree has not been reached yet). With P̄_n^m = s_n Q_n and
/// s_n = β_n s_{n−2} (see [`rescaled_recurrence`]) the recurrence is Q_n = a_n x Q_{n−1} − Q_{n−2}:
/// one multiply and one FMA per lane and degree instead of two multiplies and an FMA.
pub(super) struct Recurrence<'a, const L: usize> {
    pub(super) x: &'a [f64; L],
    pub(super) prev: [f64; L],
    pub(super) cur: [f64; L],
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
pub(super) struct BlockSeeds<'a, const L: usize> {
    pub(super) n0: &'a [u32; L],
    pub(super) prev: &'a [f64; L],
    pub(super) cur: &'a [f64; L],
}

/// What a Legendre sum does with the values Q_n, n = m + k, of a block: synthesis accumulates
/// coefficient × Q into the lanes, analysis accumulates data × Q into rows per degree. Even k
/// feed the part symmetric about the equator, odd k the antisymmetric part.
pub(super) trait Sink<const L: usize> {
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
pub(super) fn legendre_block<F: MulAdd, S: Sink<L>, const L: usize>(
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
pub(super) struct SynthSink<'a> {
    pub(super) ca: &'a [f64],
    pub(super) cb: &'a [f64],
    /// even a, even b, odd a, odd b
    pub(super) acc: [[f64; LS]; 4],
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
pub(super) struct AnalysisSink<'a> {
    pub(super) g: &'a [[f64; LA]; 4],
    pub(super) acc: &'a mut [f64],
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
pub(super) fn synth_block_impl<F: MulAdd>(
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
pub(super) fn analysis_block_impl<F: MulAdd>(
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
pub(super) struct AnalysisBlock {
    pub(super) g: [[f64; LA]; 4],
    pub(super) state: [[f64; LA]; 2],
    pub(super) start: usize,
}

/// Degrees per chunk in analysis: all blocks of an order run through one chunk before the next,
/// so the chunk's accumulator rows (DCHUNK × 2R doubles, 16 KB) stay in L1 instead of streaming
/// the whole order's rows (128 KB at degree 1000) through L2 once per block.
pub(super) const DCHUNK: usize = 128;
