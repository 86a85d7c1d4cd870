//! A matrix product with `matrixmultiply::sgemm`'s exact arithmetic and none of its packing.
//!
//! `sgemm` computes every output element as one multiply-add chain over `k` in order, from
//! zero, in blocks of [`KC`] (each block's chain added to the output, the first one to
//! `β·C`), with fused multiply-adds when the CPU has them (its AVX-512, AVX2 + FMA and NEON
//! kernels) and separate ones otherwise. With `α = 1` and `β ∈ {0, 1}` its edge tiles and
//! full tiles round alike, so the result does not depend on its tiling: any loop that
//! forms the same chains gives the same bits. This one forms them row by row straight from
//! the operands, without copying both into panels first — for the learners' small
//! matrices (tens of rows and columns) that packing cost about as much as the product
//! (`BENCHMARKS.md`, "Matrix products without packing"). Tested bit for bit against `sgemm`.

use crate::matmul::Op;
use std::cell::RefCell;

/// `matrixmultiply`'s `k` block for `f32` (`S_KC`, its default build): chains are this long at
/// most, then added to the output.
const KC: usize = 256;

thread_local! {
    /// `bᵀ` for `Op::T` right operands (rows of the product must be contiguous).
    static TRANSPOSED: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// `c[m][n] = op(a)·op(b)`, or `c += op(a)·op(b)` with `accumulate`, with the bits of
/// `matrixmultiply::sgemm(α = 1, β = accumulate as 0/1)`; layouts as [`crate::matmul`]. The
/// caller has checked the slices' lengths (`a ≥ m·k`, `b ≥ k·n`, `c ≥ m·n`).
pub(crate) fn product(
    c: &mut [f32],
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    shape: (usize, usize, usize),
    accumulate: bool,
) {
    product_with(fused_dispatch, c, a, op_a, b, op_b, shape, accumulate);
}

/// A kernel: `c[m][n] (+)= a·b` for `b` row-major `[k][n]` (`n` given), `accumulate` last.
type Kernel = fn(&mut [f32], &Left, &[f32], usize, bool);

/// [`product`] through `kernel`: the empty cases, `a`'s layout, and `b` made row-major.
#[allow(clippy::too_many_arguments)]
fn product_with(
    kernel: Kernel,
    c: &mut [f32],
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    (m, k, n): (usize, usize, usize),
    accumulate: bool,
) {
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    let (rs, cs) = match op_a {
        Op::N => (k, 1),
        Op::T => (1, m),
    };
    let a = Left {
        values: &a[..m * k],
        rs,
        cs,
        m,
        k,
    };
    let c = &mut c[..m * n];
    match op_b {
        Op::N => kernel(c, &a, &b[..k * n], n, accumulate),
        Op::T => TRANSPOSED.with_borrow_mut(|bt| {
            bt.resize(k * n, 0.0);
            let b = &b[..k * n];
            for (p, row) in bt.chunks_exact_mut(n).enumerate() {
                for (j, out) in row.iter_mut().enumerate() {
                    *out = b[j * k + p];
                }
            }
            kernel(c, &a, bt, n, accumulate);
        }),
    }
}

/// The left operand `op(a)`, `[m][k]`: element `(i, p)` at `i·rs + p·cs`.
pub(crate) struct Left<'a> {
    values: &'a [f32],
    rs: usize,
    cs: usize,
    m: usize,
    k: usize,
}

impl Left<'_> {
    /// Element `(i, p)`.
    ///
    /// # Safety
    /// `i < m` and `p < k` (`values` holds `m·k` elements, checked when `Left` is built).
    #[inline(always)]
    unsafe fn at(&self, i: usize, p: usize) -> f32 {
        debug_assert!(i < self.m && p < self.k);
        *self.values.get_unchecked(i * self.rs + p * self.cs)
    }
}

/// Runs the product with fused multiply-adds exactly when `sgemm` would (AVX-512F, AVX2 with
/// FMA, or an AArch64 CPU, whose NEON kernel fuses), through the vector kernels compiled for
/// the x86 features; otherwise in plain loops.
fn fused_dispatch(c: &mut [f32], a: &Left, b: &[f32], n: usize, accumulate: bool) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above; `c` is `[m][n]` and `b`
            // `[k][n]` for the `m × k` of `a` (sliced so by `product`).
            return unsafe { avx512::blocks(c, a, b, n, accumulate) };
        }
        if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2")
        {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above; shapes as above.
            return unsafe { avx2::blocks(c, a, b, n, accumulate) };
        }
    }
    if cfg!(target_arch = "aarch64") {
        blocks::<true>(c, a, b, n, accumulate)
    } else {
        blocks::<false>(c, a, b, n, accumulate)
    }
}

/// The vector kernel's body, for one instruction set: `lanes`-wide registers, `zero`,
/// `splat`, `fma` (`a·b + c` rounded once), `add`, and `load` / `store` of the first `w`
/// lanes at a pointer (`w ≤ lanes`), all `#[target_feature]` functions of the module using it.
macro_rules! vector_kernel {
    ($feature:literal, $lanes:expr, $rows:expr, $vector:ty) => {
        const LANES: usize = $lanes;
        /// Rows a tile computes together (their chains share the loads of `b`'s rows); the
        /// accumulators are `ROWS × 2` registers.
        const ROWS: usize = $rows;

        /// [`super::blocks`] in `LANES`-wide registers: tiles of `ROWS` rows × two registers.
        ///
        /// # Safety
        /// The CPU has the module's features; `c` holds `a.m × n` values and `b` `a.k × n`.
        #[target_feature(enable = $feature)]
        pub(super) unsafe fn blocks(
            c: &mut [f32],
            a: &Left,
            b: &[f32],
            n: usize,
            accumulate: bool,
        ) {
            assert!(c.len() >= a.m * n && b.len() >= a.k * n, "product shapes");
            let (c, b) = (c.as_mut_ptr(), b.as_ptr());
            let mut add_c = accumulate;
            for p0 in (0..a.k).step_by(KC) {
                let ps = (p0, (p0 + KC).min(a.k));
                let mut i = 0;
                while i + ROWS <= a.m {
                    row_tiles::<ROWS>(c, a, b, n, i, ps, add_c);
                    i += ROWS;
                }
                while i + 4 <= a.m {
                    row_tiles::<4>(c, a, b, n, i, ps, add_c);
                    i += 4;
                }
                for i in i..a.m {
                    row_tiles::<1>(c, a, b, n, i, ps, add_c);
                }
                add_c = true;
            }
        }

        /// `R` rows from `i`, over `k` in `ps`, in tiles of two registers (one at a narrow end).
        #[target_feature(enable = $feature)]
        #[inline]
        unsafe fn row_tiles<const R: usize>(
            c: *mut f32,
            a: &Left,
            b: *const f32,
            n: usize,
            i: usize,
            ps: (usize, usize),
            add_c: bool,
        ) {
            let mut j = 0;
            while j < n {
                let width = (n - j).min(2 * LANES);
                if width > LANES {
                    tile::<R, 2>(c, a, b, n, (i, j, width), ps, add_c);
                } else {
                    tile::<R, 1>(c, a, b, n, (i, j, width), ps, add_c);
                }
                j += width;
            }
        }

        /// One tile: rows `i..i + R`, columns `j..j + width` (`width ≤ H·LANES`); each element's
        /// chain from zero over `ps`, then stored or (`add_c`) added to `c`.
        #[target_feature(enable = $feature)]
        #[inline]
        unsafe fn tile<const R: usize, const H: usize>(
            c: *mut f32,
            a: &Left,
            b: *const f32,
            n: usize,
            (i, j, width): (usize, usize, usize),
            (p0, p1): (usize, usize),
            add_c: bool,
        ) {
            let mut w = [0usize; H];
            for (h, w) in w.iter_mut().enumerate() {
                *w = width.saturating_sub(h * LANES).min(LANES);
            }
            let mut acc: [[$vector; H]; R] = [[zero(); H]; R];
            for p in p0..p1 {
                let mut bv: [$vector; H] = [zero(); H];
                for h in 0..H {
                    // In bounds: p < k and j + h·LANES + w[h] ≤ n.
                    bv[h] = load(b.add(p * n + j + h * LANES), w[h]);
                }
                for (r, acc) in acc.iter_mut().enumerate() {
                    // In bounds: i + r < m (a whole tile of rows) and p < k.
                    let x = splat(a.at(i + r, p));
                    for h in 0..H {
                        acc[h] = fma(x, bv[h], acc[h]);
                    }
                }
            }
            for (r, acc) in acc.iter().enumerate() {
                for h in 0..H {
                    // In bounds: i + r < m and j + h·LANES + w[h] ≤ n.
                    let out = c.add((i + r) * n + j + h * LANES);
                    let v = if add_c {
                        add(load(out, w[h]), acc[h])
                    } else {
                        acc[h]
                    };
                    store(out, w[h], v);
                }
            }
        }
    };
}

/// The AVX-512F kernel: 16 lanes, masked loads and stores at the edges.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Left, KC};
    use std::arch::x86_64::*;

    vector_kernel!("avx512f", 16, 8, __m512);

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn zero() -> __m512 {
        _mm512_setzero_ps()
    }
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn splat(x: f32) -> __m512 {
        _mm512_set1_ps(x)
    }
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn fma(a: __m512, b: __m512, c: __m512) -> __m512 {
        _mm512_fmadd_ps(a, b, c)
    }
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn add(a: __m512, b: __m512) -> __m512 {
        _mm512_add_ps(a, b)
    }
    /// The first `w ≤ 16` values at `p` (the other lanes zero).
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn load(p: *const f32, w: usize) -> __m512 {
        if w == LANES {
            _mm512_loadu_ps(p)
        } else {
            _mm512_maskz_loadu_ps(((1u32 << w) - 1) as __mmask16, p)
        }
    }
    /// Writes the first `w ≤ 16` lanes of `v` at `p`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn store(p: *mut f32, w: usize, v: __m512) {
        if w == LANES {
            _mm512_storeu_ps(p, v)
        } else {
            _mm512_mask_storeu_ps(p, ((1u32 << w) - 1) as __mmask16, v)
        }
    }
}

/// The AVX2 + FMA kernel: 8 lanes, masked loads and stores at the edges.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Left, KC};
    use std::arch::x86_64::*;

    vector_kernel!("avx2,fma", 8, 4, __m256);

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn zero() -> __m256 {
        _mm256_setzero_ps()
    }
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn splat(x: f32) -> __m256 {
        _mm256_set1_ps(x)
    }
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn fma(a: __m256, b: __m256, c: __m256) -> __m256 {
        _mm256_fmadd_ps(a, b, c)
    }
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn add(a: __m256, b: __m256) -> __m256 {
        _mm256_add_ps(a, b)
    }
    /// Lanes `< w` set (all bits), the rest clear: the mask of `maskload` / `maskstore`.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn mask(w: usize) -> __m256i {
        let w = w as i32;
        _mm256_cmpgt_epi32(
            _mm256_set1_epi32(w),
            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
        )
    }
    /// The first `w ≤ 8` values at `p` (the other lanes zero).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn load(p: *const f32, w: usize) -> __m256 {
        if w == LANES {
            _mm256_loadu_ps(p)
        } else {
            _mm256_maskload_ps(p, mask(w))
        }
    }
    /// Writes the first `w ≤ 8` lanes of `v` at `p`.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn store(p: *mut f32, w: usize, v: __m256) {
        if w == LANES {
            _mm256_storeu_ps(p, v)
        } else {
            _mm256_maskstore_ps(p, mask(w), v)
        }
    }
}

/// `a·b` into `c` (`b` row-major `[k][n]`), `k` in blocks of [`KC`] as `sgemm` splits it: the
/// plain-loop version, for CPUs without the vector kernels (and, fused, to test them).
fn blocks<const FUSED: bool>(c: &mut [f32], a: &Left, b: &[f32], n: usize, accumulate: bool) {
    let mut add = accumulate;
    for p0 in (0..a.k).step_by(KC) {
        let p1 = (p0 + KC).min(a.k);
        for i in 0..a.m {
            for j in 0..n {
                let mut s = 0.0;
                for p in p0..p1 {
                    // SAFETY: i < m and p < k.
                    s = madd::<FUSED>(unsafe { a.at(i, p) }, b[p * n + j], s);
                }
                let out = &mut c[i * n + j];
                *out = if add { *out + s } else { s };
            }
        }
        add = true;
    }
}

/// `s + x·w`, rounded once (`FUSED`) or twice, as `sgemm`'s kernel on this CPU.
#[inline(always)]
fn madd<const FUSED: bool>(x: f32, w: f32, s: f32) -> f32 {
    if FUSED {
        x.mul_add(w, s)
    } else {
        s + x * w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(
        c: &mut [f32],
        a: &[f32],
        op_a: Op,
        b: &[f32],
        op_b: Op,
        (m, k, n): (usize, usize, usize),
        accumulate: bool,
    ) {
        let (a_rs, a_cs) = match op_a {
            Op::N => (k as isize, 1),
            Op::T => (1, m as isize),
        };
        let (b_rs, b_cs) = match op_b {
            Op::N => (n as isize, 1),
            Op::T => (1, k as isize),
        };
        // SAFETY: the slices are exactly [m·k], [k·n], [m·n] and the strides stay inside.
        unsafe {
            matrixmultiply::sgemm(
                m,
                k,
                n,
                1.0,
                a.as_ptr(),
                a_rs,
                a_cs,
                b.as_ptr(),
                b_rs,
                b_cs,
                if accumulate { 1.0 } else { 0.0 },
                c.as_mut_ptr(),
                n as isize,
                1,
            );
        }
    }

    /// A small deterministic generator of values of mixed signs and magnitudes.
    fn values(len: usize, seed: u64) -> Vec<f32> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        (0..len)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let unit = (s >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
                unit * (1.0 + (s & 7) as f32)
            })
            .collect()
    }

    /// Every kernel this CPU can run, each forming the chains `sgemm` forms here (fused
    /// where it has AVX-512F or AVX2 + FMA); `dispatch` is what `product` uses.
    fn kernels() -> Vec<(&'static str, Kernel)> {
        let mut kernels: Vec<(&str, Kernel)> = vec![("dispatch", fused_dispatch)];
        #[cfg(not(target_arch = "x86_64"))]
        kernels.push((
            "plain",
            if cfg!(target_arch = "aarch64") {
                blocks::<true>
            } else {
                blocks::<false>
            },
        ));
        #[cfg(target_arch = "x86_64")]
        {
            let fused = std::arch::is_x86_feature_detected!("avx512f")
                || std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma");
            kernels.push((
                "plain",
                if fused {
                    blocks::<true>
                } else {
                    blocks::<false>
                },
            ));
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F; `product_with` passes `[m][n]` and `[k][n]`.
                kernels.push(("avx512", |c, a, b, n, acc| unsafe {
                    avx512::blocks(c, a, b, n, acc)
                }));
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU has AVX2 and FMA; shapes as above.
                kernels.push(("avx2", |c, a, b, n, acc| unsafe {
                    avx2::blocks(c, a, b, n, acc)
                }));
            }
        }
        kernels
    }

    #[test]
    fn equals_sgemm_bit_for_bit() {
        let shapes = [
            (1, 1, 1),
            (5, 45, 64),
            (64, 45, 64),
            (64, 64, 17),
            (64, 96, 1),
            (45, 64, 64),
            (13, 300, 31),
            (3, 600, 16),
            (70, 257, 33),
            (9, 1, 40),
        ];
        for (s, &(m, k, n)) in shapes.iter().enumerate() {
            let (a, b) = (values(m * k, 2 * s as u64), values(k * n, 2 * s as u64 + 1));
            let init = values(m * n, 99 + s as u64);
            for op_a in [Op::N, Op::T] {
                for op_b in [Op::N, Op::T] {
                    for accumulate in [false, true] {
                        let mut want = init.clone();
                        reference(&mut want, &a, op_a, &b, op_b, (m, k, n), accumulate);
                        for (path, kernel) in kernels() {
                            let mut got = init.clone();
                            let shape = (m, k, n);
                            product_with(kernel, &mut got, &a, op_a, &b, op_b, shape, accumulate);
                            let same = want
                                .iter()
                                .zip(&got)
                                .all(|(x, y)| x.to_bits() == y.to_bits());
                            assert!(same, "{path} {m}×{k}×{n} {op_a:?}{op_b:?} +{accumulate}");
                        }
                    }
                }
            }
        }
    }
}
