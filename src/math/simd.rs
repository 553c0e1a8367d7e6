//! Run-time CPU feature dispatch for the hot kernels.
//!
//! Kernels are written once as `#[inline(always)]` generic code over fixed-size lane arrays;
//! thin wrappers compiled with `#[target_feature]` let LLVM vectorise them for AVX2+FMA or
//! AVX-512 where the CPU has it, with a portable fallback. Results differ between paths only by
//! rounding (FMA contraction).

/// Which instruction set the kernels use on this machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    Avx512,
    Avx2Fma,
    Portable,
}

/// The best ISA available; `SHTOOL_ISA=portable|avx2|avx512` overrides it (for testing).
pub fn isa() -> Isa {
    use std::sync::OnceLock;
    static ISA: OnceLock<Isa> = OnceLock::new();
    *ISA.get_or_init(|| {
        let forced = std::env::var("SHTOOL_ISA").ok();
        let detected = detect();
        match forced.as_deref() {
            Some("portable") => Isa::Portable,
            Some("avx2") if detected != Isa::Portable => Isa::Avx2Fma,
            _ => detected,
        }
    })
}

#[cfg(target_arch = "x86_64")]
fn detect() -> Isa {
    if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma")
    {
        Isa::Avx512
    } else if std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        Isa::Avx2Fma
    } else {
        Isa::Portable
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> Isa {
    Isa::Portable
}

/// Fused multiply-add as the kernels see it: hardware FMA inside the `target_feature` wrappers,
/// a plain multiply and add in the portable path (where `mul_add` would call a slow libm).
pub trait MulAdd {
    fn fma(a: f64, b: f64, c: f64) -> f64;
}

/// Hardware fused multiply-add (only used where the CPU has FMA).
pub struct HwFma;
/// Separate multiply and add.
pub struct NoFma;

impl MulAdd for HwFma {
    #[inline(always)]
    fn fma(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
}

impl MulAdd for NoFma {
    #[inline(always)]
    fn fma(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }
}

/// Define `$name` dispatching to `$impl` compiled for each ISA. The impl must be
/// `#[inline(always)]`, generic over one [`MulAdd`] type parameter, and take only the listed
/// arguments.
#[macro_export]
#[doc(hidden)]
macro_rules! dispatch_kernel {
    ($vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? => $imp:ident) => {
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[allow(clippy::too_many_arguments)]
                #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
                fn k512($($arg: $ty),*) $(-> $ret)? { $imp::<$crate::math::simd::HwFma>($($arg),*) }
                #[allow(clippy::too_many_arguments)]
                #[target_feature(enable = "avx2,fma")]
                fn k256($($arg: $ty),*) $(-> $ret)? { $imp::<$crate::math::simd::HwFma>($($arg),*) }
                match $crate::math::simd::isa() {
                    // SAFETY: the CPU was checked for these features at run time.
                    $crate::math::simd::Isa::Avx512 => return unsafe { k512($($arg),*) },
                    $crate::math::simd::Isa::Avx2Fma => return unsafe { k256($($arg),*) },
                    $crate::math::simd::Isa::Portable => {}
                }
            }
            $imp::<$crate::math::simd::NoFma>($($arg),*)
        }
    };
}
