//! Runtime selection of an AVX2 build of the hand-written kernels.
//!
//! The crate is compiled for the baseline x86-64 target (SSE2), so the kernels are written as
//! plain loops that the compiler vectorises, and each is also compiled with AVX2 enabled and
//! chosen at run time when the CPU has it. The loops never use fused multiply-add and keep the
//! same operation order in every lane, so both builds give bit-identical results.

/// Calls `$f($args)` through an AVX2-enabled copy when the CPU supports it.
macro_rules! dispatch {
    ($f:ident($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2(f: impl FnOnce()) {
                f()
            }
            if std::arch::is_x86_feature_detected!("avx2") {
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
