//! AVX-512 analysis kernel for up to two adjacent blocks (V vectors of 8 lanes, V ≤ 2 LA / 8)
//! at once, with explicit intrinsics: with V = 4 (32 lanes) four independent recurrence chains
//! hide the FMA latency, and each accumulator row is loaded and stored once per 32 lanes instead
//! of once per 16; smaller V serve the last, partly padded block. Written out by hand because the
//! generic lane-array code at 32 lanes makes LLVM keep the recurrence state in memory.

use super::{AnalysisBlock, BlockSeeds, LA, R, block_start, next_after};
use core::arch::x86_64::*;

#[inline]
#[target_feature(enable = "avx512f")]
fn load(s: &[f64]) -> __m512d {
    assert!(s.len() >= 8);
    // SAFETY: at least 8 doubles are readable from s (checked above).
    unsafe { _mm512_loadu_pd(s.as_ptr()) }
}

#[inline]
#[target_feature(enable = "avx512f")]
fn store(d: &mut [f64], v: __m512d) {
    assert!(d.len() >= 8);
    // SAFETY: at least 8 doubles are writable at d (checked above).
    unsafe { _mm512_storeu_pd(d.as_mut_ptr(), v) }
}

/// The first V vectors of lanes of the blocks' 16-lane arrays `f(block)`.
#[inline]
#[target_feature(enable = "avx512f")]
fn gather<const V: usize>(
    blocks: &[AnalysisBlock],
    f: impl Fn(&AnalysisBlock) -> &[f64; LA],
) -> [__m512d; V] {
    let mut v = [_mm512_setzero_pd(); V];
    for (i, v) in v.iter_mut().enumerate() {
        let h = (i % 2) * 8;
        *v = load(&f(&blocks[i / 2])[h..h + 8]);
    }
    v
}

/// Recurrence state of the lanes: Q at the previous and the current degree.
struct State<const V: usize> {
    x: [__m512d; V],
    prev: [__m512d; V],
    cur: [__m512d; V],
}

impl<const V: usize> State<V> {
    /// Q at the next degree (coefficient `a`).
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn step(&mut self, a: f64) {
        let a = _mm512_set1_pd(a);
        for v in 0..V {
            let nx = _mm512_fmsub_pd(_mm512_mul_pd(a, self.x[v]), self.cur[v], self.prev[v]);
            self.prev[v] = self.cur[v];
            self.cur[v] = nx;
        }
    }

    /// Lanes whose recurrence starts at degree `n` take their seeds.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn seed<const L: usize>(&mut self, n: usize, s: &BlockSeeds<L>) {
        for v in 0..V {
            let mut mask: u8 = 0;
            for l in 0..8 {
                mask |= ((s.n0[8 * v + l] as usize == n) as u8) << l;
            }
            if mask != 0 {
                let r = 8 * v..8 * v + 8;
                self.prev[v] = _mm512_mask_mov_pd(self.prev[v], mask, load(&s.prev[r.clone()]));
                self.cur[v] = _mm512_mask_mov_pd(self.cur[v], mask, load(&s.cur[r]));
            }
        }
    }
}

/// Row (R real parts, R imaginary parts) += Σ_lanes (gr, gi) × Q, folded to R lanes.
#[inline]
#[target_feature(enable = "avx512f")]
fn fold<const V: usize>(row: &mut [f64], q: &[__m512d; V], gr: &[__m512d; V], gi: &[__m512d; V]) {
    let (mut re, mut im) = (load(&row[..R]), load(&row[R..2 * R]));
    for v in 0..V {
        re = _mm512_fmadd_pd(q[v], gr[v], re);
        im = _mm512_fmadd_pd(q[v], gi[v], im);
    }
    store(&mut row[..R], re);
    store(&mut row[R..2 * R], im);
}

/// [`super::analysis_block_impl`] for the first `V` vectors of lanes (L = 8 V) of `blocks`
/// (lanes `x`, seeds `seeds`) together; the blocks' remaining lanes must be padding.
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
pub(super) fn analysis_lanes<const V: usize, const L: usize>(
    m: usize,
    al: &[f64],
    n_from: usize,
    n_to: usize,
    x: &[f64; L],
    seeds: BlockSeeds<L>,
    blocks: &mut [AnalysisBlock],
    acc: &mut [f64],
) {
    assert!(L == 8 * V && V <= 2 * blocks.len());
    let rows = &mut acc[..al.len() * 2 * R];
    let (ge_r, ge_i) = (
        gather::<V>(blocks, |b| &b.g[0]),
        gather::<V>(blocks, |b| &b.g[1]),
    );
    let (go_r, go_i) = (
        gather::<V>(blocks, |b| &b.g[2]),
        gather::<V>(blocks, |b| &b.g[3]),
    );
    let mut xv = [_mm512_setzero_pd(); V];
    for (v, xv) in xv.iter_mut().enumerate() {
        *xv = load(&x[8 * v..]);
    }
    let mut st = State {
        x: xv,
        prev: gather::<V>(blocks, |b| &b.state[0]),
        cur: gather::<V>(blocks, |b| &b.state[1]),
    };
    let mut n = n_from.max(block_start(&seeds));
    while n < n_to {
        let k = n - m;
        st.step(al[k]);
        st.seed(n, &seeds);
        let r = &mut rows[k * 2 * R..(k + 1) * 2 * R];
        if k.is_multiple_of(2) {
            fold(r, &st.cur, &ge_r, &ge_i);
        } else {
            fold(r, &st.cur, &go_r, &go_i);
        }
        let end = next_after(seeds.n0, n).min(n_to);
        let (mut k, kend) = (k + 1, end - m);
        if k < kend && k % 2 == 1 {
            st.step(al[k]);
            fold(&mut rows[k * 2 * R..(k + 1) * 2 * R], &st.cur, &go_r, &go_i);
            k += 1;
        }
        // two degrees per iteration: even then odd
        let pairs = (kend - k) / 2;
        let (al2, rows2) = (
            &al[k..k + 2 * pairs],
            &mut rows[k * 2 * R..(k + 2 * pairs) * 2 * R],
        );
        for (a, r) in al2.chunks_exact(2).zip(rows2.chunks_exact_mut(4 * R)) {
            st.step(a[0]);
            fold(&mut r[..2 * R], &st.cur, &ge_r, &ge_i);
            st.step(a[1]);
            fold(&mut r[2 * R..], &st.cur, &go_r, &go_i);
        }
        k += 2 * pairs;
        if k < kend {
            st.step(al[k]);
            fold(&mut rows[k * 2 * R..(k + 1) * 2 * R], &st.cur, &ge_r, &ge_i);
        }
        n = end;
    }
    for v in 0..V {
        let (b, h) = (&mut blocks[v / 2], (v % 2) * 8);
        store(&mut b.state[0][h..h + 8], st.prev[v]);
        store(&mut b.state[1][h..h + 8], st.cur[v]);
    }
}

/// The sums of the 8 lanes of each of `v[0..8]`, as one vector (a transposing reduction).
#[inline]
#[target_feature(enable = "avx512f")]
fn sums8(v: [__m512d; 8]) -> __m512d {
    // pairs of adjacent lanes: [v0 01, v1 01, v0 23, v1 23, …] and likewise for v2..v7
    let p =
        |a: __m512d, b: __m512d| _mm512_add_pd(_mm512_unpacklo_pd(a, b), _mm512_unpackhi_pd(a, b));
    let (a0, a1, a2, a3) = (p(v[0], v[1]), p(v[2], v[3]), p(v[4], v[5]), p(v[6], v[7]));
    // then the 128-bit lanes: even ones plus odd ones, twice
    let q = |a: __m512d, b: __m512d| {
        _mm512_add_pd(
            _mm512_shuffle_f64x2::<0x88>(a, b),
            _mm512_shuffle_f64x2::<0xDD>(a, b),
        )
    };
    q(q(a0, a1), q(a2, a3))
}

/// The final sums of an order: (re, im) of row k (see [`fold`]) times `sc[k]` into `re[k]`,
/// `im[k]`, 8 rows at a time; returns how many rows were done (the rest are for the caller).
#[target_feature(enable = "avx512f")]
pub(super) fn reduce_rows(acc: &[f64], sc: &[f64], re: &mut [f64], im: &mut [f64]) -> usize {
    let n = sc
        .len()
        .min(re.len())
        .min(im.len())
        .min(acc.len() / (2 * R))
        / 8
        * 8;
    for k in (0..n).step_by(8) {
        let rows = &acc[k * 2 * R..(k + 8) * 2 * R];
        let part = |off: usize| {
            let mut v = [_mm512_setzero_pd(); 8];
            for (i, v) in v.iter_mut().enumerate() {
                *v = load(&rows[i * 2 * R + off..]);
            }
            v
        };
        let s = load(&sc[k..]);
        store(&mut re[k..], _mm512_mul_pd(sums8(part(0)), s));
        store(&mut im[k..], _mm512_mul_pd(sums8(part(R)), s));
    }
    n
}
