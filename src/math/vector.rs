//! Explicit SIMD vectors of f64 for the pointwise kernels: one type per instruction set, the
//! kernels written once over [`Vf`]. With plain lane arrays LLVM's SLP vectoriser sometimes packs
//! a kernel's coefficient dimension instead of its lanes (shuffles and spills in the inner loop);
//! these types fix the vector dimension to the lanes.
//!
//! Each intrinsic type may only be used inside a function compiled with its target features
//! (the dispatch in [`super::eval`] checks the CPU once per process).

/// A vector of [`Vf::LANES`] f64 lanes.
pub(crate) trait Vf: Copy {
    /// Lanes per vector.
    const LANES: usize;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lanes from `s[..LANES]`.
    fn load(s: &[f64]) -> Self;
    /// Lanes into `s[..LANES]`.
    fn store(self, s: &mut [f64]);
    /// Lane-wise sum.
    fn add(self, o: Self) -> Self;
    /// Lane-wise difference.
    fn sub(self, o: Self) -> Self;
    /// Lane-wise product.
    fn mul(self, o: Self) -> Self;
    /// `self · b + c`, fused where the instruction set has it.
    fn fma(self, b: Self, c: Self) -> Self;
}

/// Four lanes in plain Rust (no fused multiply-add), for the portable path.
#[derive(Clone, Copy)]
pub(crate) struct P4([f64; 4]);

impl Vf for P4 {
    const LANES: usize = 4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        P4([v; 4])
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        P4([s[0], s[1], s[2], s[3]])
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        s[..4].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        P4(std::array::from_fn(|k| self.0[k] + o.0[k]))
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        P4(std::array::from_fn(|k| self.0[k] - o.0[k]))
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        P4(std::array::from_fn(|k| self.0[k] * o.0[k]))
    }
    #[inline(always)]
    fn fma(self, b: Self, c: Self) -> Self {
        P4(std::array::from_fn(|k| self.0[k] * b.0[k] + c.0[k]))
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::A2;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Vf;
    use std::arch::x86_64::*;

    /// Four lanes in a 256-bit register (AVX2 and FMA).
    #[derive(Clone, Copy)]
    pub(crate) struct A2(__m256d);

    // SAFETY (all methods): only called from functions compiled with `avx2,fma` enabled, which
    // run only after the CPU was checked for those features; loads and stores stay inside the
    // slices (indexing checks the length first).
    impl Vf for A2 {
        const LANES: usize = 4;
        #[inline(always)]
        fn splat(v: f64) -> Self {
            unsafe { A2(_mm256_set1_pd(v)) }
        }
        #[inline(always)]
        fn load(s: &[f64]) -> Self {
            let s = &s[..4];
            unsafe { A2(_mm256_loadu_pd(s.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, s: &mut [f64]) {
            let s = &mut s[..4];
            unsafe { _mm256_storeu_pd(s.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { A2(_mm256_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { A2(_mm256_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { A2(_mm256_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn fma(self, b: Self, c: Self) -> Self {
            unsafe { A2(_mm256_fmadd_pd(self.0, b.0, c.0)) }
        }
    }
}
