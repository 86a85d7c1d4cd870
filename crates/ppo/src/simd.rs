//! Runtime selection of AVX-512 or AVX2 builds of the hand-written kernels.
//!
//! The crate is compiled for the baseline x86-64 target (SSE2), so the kernels are written as
//! plain loops that the compiler vectorises, and each is also compiled with AVX-512F and with
//! AVX2 enabled, the widest the CPU has chosen at run time. The loops never use fused
//! multiply-add and keep the same operation order in every lane, so the three builds give
//! bit-identical results.

/// Calls `$f($args)` through an AVX-512F-enabled copy when the CPU supports it, else an
/// AVX2-enabled copy when it supports that, else the baseline build.
macro_rules! dispatch {
    ($f:ident($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            unsafe fn avx512(f: impl FnOnce()) {
                f()
            }
            #[target_feature(enable = "avx2")]
            unsafe fn avx2(f: impl FnOnce()) {
                f()
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F, checked just above.
                unsafe { avx512(|| $f($($arg),*)) }
            } else if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                unsafe { avx2(|| $f($($arg),*)) }
            } else {
                $f($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $f($($arg),*)
        }
    }};
}
pub(crate) use dispatch;
