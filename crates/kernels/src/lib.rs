//! # berteam-kernels
//!
//! The few hand-written `f32` kernels the learners share:
//!
//! * [`dispatch!`] runs a plain loop through an AVX-512F- or AVX2-enabled copy of itself,
//!   the widest the CPU has, chosen at run time. The crates are compiled for the baseline
//!   x86-64 target (SSE2), so kernels are written as loops the compiler vectorises; they never
//!   use fused multiply-add and keep one operation order in every lane, so every build gives
//!   bit-identical results.
//! * [`matmul`](mod@matmul) is a row-major single-precision matrix product with the bits of
//!   `matrixmultiply`'s SGEMM (fused multiply-adds where its runtime-selected AVX-512 and
//!   AVX2 + FMA kernels use them) without its packing, one thread per call.
//! * [`mlp`]: the learners' multi-layer perceptron (forward and backward on flat parameters),
//!   [`adam`]: Adam on flat vectors, [`grad`]: gradient-norm clipping, [`tanh`]: a vectorisable
//!   `tanh` and softmax exponentials. PPO and DQN both build on them.

pub mod adam;
mod gemm;
pub mod grad;
pub mod matmul;
pub mod mlp;
pub mod tanh;
mod transpose;

pub use adam::{AdamConfig, AdamState};
pub use matmul::{matmul, Op};

/// Calls `$f($args)` (and returns its value) through an AVX-512F-enabled copy when the CPU supports it, else an
/// AVX2-enabled copy when it supports that, else the baseline build.
#[macro_export]
macro_rules! dispatch {
    ($f:ident($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
                f()
            }
            #[target_feature(enable = "avx2")]
            unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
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
