//! Run-time CPU feature dispatch for the hot kernels.
//!
//! Kernels are written once as `#[inline(always)]` generic code over fixed-size lane arrays;
//! thin wrappers compiled with `#[target_feature]` let LLVM vectorise them for AVX2+FMA or
//! AVX-512 where the CPU has it, with a portable fallback. Results differ between paths only by
//! rounding (FMA contraction).

/// Which instruction set the kernels use on this machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// AVX-512F (with AVX2 and FMA): 8 lanes per register.
    Avx512,
    /// AVX2 with FMA: 4 lanes per register.
    Avx2Fma,
    /// Plain Rust code (no fused multiply-add).
    Portable,
}

impl Isa {
    /// The name `SHTOOL_SIMD` takes and `shtool bench` prints.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2Fma => "avx2",
            Isa::Portable => "portable",
        }
    }
}

thread_local! {
    static FORCED: std::cell::Cell<Option<Isa>> = const { std::cell::Cell::new(None) };
}

/// The kernels' instruction set: the best one the CPU has, unless the environment variable
/// `SHTOOL_SIMD` (or its older name `SHTOOL_ISA`) asks for `avx2`, `portable` or `native`
/// (`avx512` is accepted and means the same as `native` when the CPU has it). A path the CPU
/// lacks falls back to the best one it has, with a warning on stderr; so does an unknown value.
/// Read once per process; [`with_isa`] overrides it on one thread (tests).
pub fn isa() -> Isa {
    if let Some(i) = FORCED.with(|f| f.get()) {
        return i;
    }
    use std::sync::OnceLock;
    static ISA: OnceLock<Isa> = OnceLock::new();
    *ISA.get_or_init(|| {
        let var = std::env::var("SHTOOL_SIMD")
            .ok()
            .or_else(|| std::env::var("SHTOOL_ISA").ok());
        let (chosen, warning) = choose(var.as_deref(), detect());
        if let Some(w) = warning {
            eprintln!("warning: {w}");
        }
        chosen
    })
}

/// The path for a `SHTOOL_SIMD` value on a CPU whose best path is `detected`, and a warning
/// when the request cannot be honoured.
fn choose(request: Option<&str>, detected: Isa) -> (Isa, Option<String>) {
    let want = match request.map(str::trim) {
        None | Some("") | Some("native") => return (detected, None),
        Some("portable") => Isa::Portable,
        Some("avx2") => Isa::Avx2Fma,
        Some("avx512") => Isa::Avx512,
        Some(other) => {
            return (
                detected,
                Some(format!(
                    "SHTOOL_SIMD={other} is not one of native, avx512, avx2, portable; using {}",
                    detected.name()
                )),
            );
        }
    };
    if supported(detected).contains(&want) {
        (want, None)
    } else {
        (
            detected,
            Some(format!(
                "SHTOOL_SIMD={}: this CPU has no {} path; using {}",
                want.name(),
                want.name(),
                detected.name()
            )),
        )
    }
}

/// Every path a CPU whose best path is `best` can run, best first.
fn supported(best: Isa) -> Vec<Isa> {
    match best {
        Isa::Avx512 => vec![Isa::Avx512, Isa::Avx2Fma, Isa::Portable],
        Isa::Avx2Fma => vec![Isa::Avx2Fma, Isa::Portable],
        Isa::Portable => vec![Isa::Portable],
    }
}

/// Every kernel path this CPU can run, best first (the portable one always).
pub fn supported_isas() -> Vec<Isa> {
    supported(detect())
}

/// Runs `f` with the kernels of `isa` on the calling thread (kernels that run on other
/// threads, such as a multi-threaded transform's workers, keep the process-wide choice).
/// Returns `None` when this CPU cannot run `isa`.
pub fn with_isa<R>(isa: Isa, f: impl FnOnce() -> R) -> Option<R> {
    if !supported_isas().contains(&isa) {
        return None;
    }
    let before = FORCED.with(|c| c.replace(Some(isa)));
    struct Restore(Option<Isa>);
    impl Drop for Restore {
        fn drop(&mut self) {
            FORCED.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(before);
    Some(f())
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
    /// 32 vector registers of 8 lanes (AVX-512): kernels may keep twice the state in registers.
    const WIDE: bool = false;
    /// a · b + c (fused where the path has FMA).
    fn fma(a: f64, b: f64, c: f64) -> f64;
}

/// Hardware fused multiply-add (only used where the CPU has FMA).
pub struct HwFma;
/// Hardware fused multiply-add with AVX-512's 32 eight-lane registers.
pub struct HwFmaWide;
/// Separate multiply and add.
pub struct NoFma;

impl MulAdd for HwFma {
    #[inline(always)]
    fn fma(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
}

impl MulAdd for HwFmaWide {
    const WIDE: bool = true;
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
                fn k512($($arg: $ty),*) $(-> $ret)? { $imp::<$crate::math::simd::HwFmaWide>($($arg),*) }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simd_requests_resolve_to_a_path_the_cpu_has() {
        assert_eq!(choose(None, Isa::Avx512), (Isa::Avx512, None));
        assert_eq!(choose(Some("native"), Isa::Avx2Fma), (Isa::Avx2Fma, None));
        assert_eq!(choose(Some("avx2"), Isa::Avx512), (Isa::Avx2Fma, None));
        assert_eq!(
            choose(Some("portable"), Isa::Avx2Fma),
            (Isa::Portable, None)
        );
        let (i, w) = choose(Some("avx512"), Isa::Avx2Fma);
        assert_eq!(i, Isa::Avx2Fma);
        assert!(w.unwrap().contains("no avx512 path"));
        let (i, w) = choose(Some("sse9"), Isa::Portable);
        assert_eq!(i, Isa::Portable);
        assert!(w.unwrap().contains("not one of"));
        assert_eq!(with_isa(Isa::Portable, isa), Some(Isa::Portable));
    }
}
