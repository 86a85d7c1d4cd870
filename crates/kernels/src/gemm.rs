//! A matrix product with `matrixmultiply::sgemm`'s exact arithmetic and none of its packing.
//!
//! `sgemm` computes every output element as one multiply-add chain over `k` in order, from
//! zero, in blocks of [`KC`] (each block's chain added to the output, the first one to
//! `β·C`), with fused multiply-adds when the CPU has them (its AVX-512, AVX2 + FMA and NEON
//! kernels) and separate ones otherwise. With `α = 1` and `β ∈ {0, 1}` the result does not
//! depend on its tiling but for the sign of a zero: its AVX2 + FMA kernel ends a tile with
//! `fma(1, chain, β·C)`, which turns a chain of −0 into +0 wherever `β·C` is +0 (every
//! element at `β = 0`; at `β = 1` the elements of its masked edge tiles, which it computes at
//! `β = 0` and then adds), and its other kernels keep the chain's sign. Any loop that forms
//! the same chains and repeats that epilogue gives the same bits. This one forms them in
//! register tiles straight from the operands, without copying both into panels first: for
//! the learners' small matrices (tens of rows and columns) that packing cost about as much as
//! the product (`BENCHMARKS.md`, "Matrix products without packing"). Tested bit for bit
//! against `sgemm`.

use crate::matmul::Op;
use std::cell::RefCell;

#[cfg(target_arch = "x86")]
use std::arch::x86 as arch;
#[cfg(target_arch = "x86_64")]
use std::arch::x86_64 as arch;

/// `matrixmultiply`'s `k` block for `f32` (`S_KC`, its default build): chains are this long at
/// most, then added to the output.
const KC: usize = 256;

thread_local! {
    /// `bᵀ` for `Op::T` right operands (rows of the product must be contiguous).
    static TRANSPOSED: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
    /// `a` column by column, for a lone last column (see `lone_column` in the vector kernel).
    static COLUMNS: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// `c[m][n] = op(a)·op(b)`, or `c += op(a)·op(b)` with `accumulate`, with the bits of
/// `matrixmultiply::sgemm(α = 1, β = accumulate as 0/1)`; layouts as [`crate::matmul`].
/// Panics if a slice is shorter than its shape or a shape's size overflows.
pub(crate) fn product(
    c: &mut [f32],
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    shape: (usize, usize, usize),
    accumulate: bool,
) {
    let start = if accumulate {
        Start::Output
    } else {
        Start::Zero
    };
    product_with(fused_dispatch, c, a, op_a, b, op_b, shape, start);
}

/// `c[i][..] = row + (op(a)·op(b))[i]` for every row `i` of the `[m][n]` output (a layer's
/// bias and its product): the bits of copying `row` into every row of `c` and calling
/// [`product`] with `accumulate`, without that copy. `c`'s values are not read. Panics as
/// [`product`] does, and if `row` holds fewer than `n` values.
pub(crate) fn product_onto_row(
    c: &mut [f32],
    row: &[f32],
    a: &[f32],
    b: &[f32],
    shape: (usize, usize, usize),
) {
    product_with(
        fused_dispatch,
        c,
        a,
        Op::N,
        b,
        Op::N,
        shape,
        Start::Row(row),
    );
}

/// What a product's chains are added to.
#[derive(Debug, Clone, Copy)]
enum Start<'a> {
    /// Nothing: the output is overwritten (`β = 0`).
    Zero,
    /// The output (`β = 1`).
    Output,
    /// This row (`n` values) in every row of the output, as if copied there first and
    /// accumulated onto.
    Row(&'a [f32]),
}

impl Start<'_> {
    /// Whether the chains are added to values (`β = 1` in `sgemm`'s epilogue).
    fn adds(self) -> bool {
        !matches!(self, Start::Zero)
    }
}

/// A kernel: `c[m][n] = start + a·b` for `b` row-major `[k][n]` (`n` given); `c` holds at
/// least `a.m × n` values, `b` `a.k × n`, and a [`Start::Row`] `n`.
type Kernel = fn(&mut [f32], &Left, &[f32], usize, Start);

/// `x·y`, panicking with the shape's name when it overflows `usize` (a wrapped size would let
/// the vector kernels' offsets leave the slices).
pub(crate) fn size(x: usize, y: usize, what: &str) -> usize {
    x.checked_mul(y)
        .unwrap_or_else(|| panic!("{what} of {x} × {y} overflows usize"))
}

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
    start: Start,
) {
    let a = Left::new(a, op_a, m, k);
    let (kn, mn) = (size(k, n, "right operand"), size(m, n, "output"));
    let (b, c) = (&b[..kn], &mut c[..mn]);
    if let Start::Row(row) = start {
        assert!(
            row.len() >= n,
            "the start row holds {} of {n} values",
            row.len()
        );
    }
    if mn == 0 {
        return;
    }
    if k == 0 {
        match start {
            Start::Zero => c.fill(0.0),
            Start::Output => {}
            Start::Row(row) => c
                .chunks_exact_mut(n)
                .for_each(|r| r.copy_from_slice(&row[..n])),
        }
        return;
    }
    match op_b {
        Op::N => kernel(c, &a, b, n, start),
        Op::T => TRANSPOSED.with_borrow_mut(|bt| {
            bt.resize(kn, 0.0);
            crate::transpose::transpose(bt, b, n, k);
            kernel(c, &a, bt, n, start);
        }),
    }
}

/// The left operand `op(a)`, `[m][k]`: element `(i, p)` at `i·rs + p·cs`, where
/// `(rs, cs)` is `(k, 1)` (as stored) or `(1, m)` (transposed) and `values` holds exactly
/// `m·k` elements (made so by [`Left::new`]), so every `(i, p)` with `i < m`, `p < k` lies
/// inside.
pub(crate) struct Left<'a> {
    values: &'a [f32],
    rs: usize,
    cs: usize,
    m: usize,
    k: usize,
}

impl<'a> Left<'a> {
    /// The first `m·k` of `values` as `op(a)`; panics if there are fewer, or `m·k` overflows.
    fn new(values: &'a [f32], op: Op, m: usize, k: usize) -> Self {
        let values = &values[..size(m, k, "left operand")];
        let (rs, cs) = match op {
            Op::N => (k, 1),
            Op::T => (1, m),
        };
        Self {
            values,
            rs,
            cs,
            m,
            k,
        }
    }

    /// Element `(i, p)`.
    ///
    /// # Safety
    /// `i < m` and `p < k` (then `i·rs + p·cs < m·k`, the length [`Left::new`] sliced).
    #[inline(always)]
    unsafe fn at(&self, i: usize, p: usize) -> f32 {
        debug_assert!(i < self.m && p < self.k);
        // SAFETY: in bounds by the contract above.
        unsafe { *self.values.get_unchecked(i * self.rs + p * self.cs) }
    }
}

/// Runs the product with fused multiply-adds exactly when `sgemm` would (AVX-512F, AVX2 with
/// FMA, or an AArch64 CPU, whose NEON kernel fuses), with the epilogue of the kernel `sgemm`
/// picks, through the vector kernels compiled for the x86 features; otherwise in plain loops.
fn fused_dispatch(c: &mut [f32], a: &Left, b: &[f32], n: usize, start: Start) {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above; the shapes are the
            // kernel's contract, which `product_with` upholds.
            return unsafe { avx512::blocks(c, a, b, n, start) };
        }
        if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2")
        {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above; shapes as above.
            return unsafe { avx2::blocks(c, a, b, n, start) };
        }
    }
    if cfg!(target_arch = "aarch64") {
        blocks::<true>(c, a, b, n, start)
    } else {
        blocks::<false>(c, a, b, n, start)
    }
}

/// The vector kernel's body, for one instruction set, with its one-instruction helpers from
/// the intrinsics named. The module using it defines `load` / `store` of the first
/// `w ≤ LANES` lanes at a pointer and `finish` (the kernel's epilogue on a finished chain),
/// `#[target_feature]` functions of the module's features.
macro_rules! vector_kernel {
    ($feature:literal, $lanes:expr, $rows:expr, $vector:ty,
     zero: $zero:ident, splat: $splat:ident, fma: $fma:ident, add: $add:ident,
     lone_column: $lone:expr) => {
        /// `f32` lanes of a register.
        const LANES: usize = $lanes;

        /// All lanes +0.
        #[target_feature(enable = $feature)]
        #[inline]
        fn zero() -> $vector {
            $zero()
        }
        /// `x` in every lane.
        #[target_feature(enable = $feature)]
        #[inline]
        fn splat(x: f32) -> $vector {
            $splat(x)
        }
        /// `a·b + c`, rounded once.
        #[target_feature(enable = $feature)]
        #[inline]
        fn fma(a: $vector, b: $vector, c: $vector) -> $vector {
            $fma(a, b, c)
        }
        /// `a + b`.
        #[target_feature(enable = $feature)]
        #[inline]
        fn add(a: $vector, b: $vector) -> $vector {
            $add(a, b)
        }

        /// Rows a tile computes together (their chains share the loads of `b`'s rows); the
        /// accumulators are `ROWS × 2` registers.
        const ROWS: usize = $rows;

        /// [`super::blocks`] in `LANES`-wide registers: tiles of `ROWS` rows (then 4, then
        /// 1 for the last rows) × two registers. Where the module computes a lone last
        /// column apart (`lone_column: true`) and `n` is one more than a multiple of
        /// `LANES` (17 actions, one value), that column goes `LANES` rows at a time through
        /// [`lone_column`] instead of one lane of a register per row.
        ///
        /// # Safety
        /// The CPU has the module's features. (The shapes are checked here.)
        #[target_feature(enable = $feature)]
        pub(super) unsafe fn blocks(c: &mut [f32], a: &Left, b: &[f32], n: usize, start: Start) {
            let lone = $lone && n % LANES == 1;
            if lone && a.rs != 1 {
                // The column's chains read `a` down its columns: copy it column by column.
                return super::COLUMNS.with_borrow_mut(|t| {
                    t.resize(a.values.len(), 0.0);
                    crate::transpose::transpose(t, a.values, a.m, a.k);
                    let columns = Left::new(t, super::Op::T, a.m, a.k);
                    // SAFETY: the same CPU; `columns` has `a`'s shape and values.
                    unsafe { blocks(c, &columns, b, n, start) }
                });
            }
            // What every pointer offset below relies on.
            assert!(c.len() >= a.m * n && b.len() >= a.k * n, "product shapes");
            if let Start::Row(row) = start {
                assert!(row.len() >= n, "start row shape");
            }
            let cols = if lone { n - 1 } else { n };
            let (c, b) = (c.as_mut_ptr(), b.as_ptr());
            let mut add_c = start;
            for p0 in (0..a.k).step_by(KC) {
                let ps = (p0, (p0 + KC).min(a.k));
                let mut i = 0;
                while i + ROWS <= a.m {
                    // SAFETY: rows i..i + ROWS < m; shapes checked above.
                    unsafe { row_tiles::<ROWS>(c, a, b, (n, cols), i, ps, add_c) };
                    i += ROWS;
                }
                while ROWS > 4 && i + 4 <= a.m {
                    // SAFETY: rows i..i + 4 < m; shapes checked above.
                    unsafe { row_tiles::<4>(c, a, b, (n, cols), i, ps, add_c) };
                    i += 4;
                }
                for i in i..a.m {
                    // SAFETY: row i < m; shapes checked above.
                    unsafe { row_tiles::<1>(c, a, b, (n, cols), i, ps, add_c) };
                }
                if lone {
                    // SAFETY: `a.rs == 1` (made so above); shapes checked above.
                    unsafe { lone_column(c, a, b, n, ps, add_c) };
                }
                add_c = Start::Output;
            }
        }

        /// The last column, `n − 1`, over `k` in `ps`: `LANES` rows' chains in one register,
        /// each `fma(a(i, p), b(p, n − 1), chain)` over `p` in order from zero — the
        /// operations of a row tile's lane, so the same bits — then stored, or added to `c`
        /// or the start row (`add_c`). For the kernels whose epilogue keeps a chain as it is.
        ///
        /// # Safety
        /// The CPU has the module's features; `a.rs == 1` (each column of `a` contiguous),
        /// `n ≥ 1`, `ps` within `0..a.k`, `c` holds `a.m × n` values, `b` `a.k × n`, and a
        /// start row `n`.
        #[target_feature(enable = $feature)]
        #[inline]
        unsafe fn lone_column(
            c: *mut f32,
            a: &Left,
            b: *const f32,
            n: usize,
            (p0, p1): (usize, usize),
            add_c: Start,
        ) {
            debug_assert!(a.rs == 1 && n >= 1);
            let (j, column) = (n - 1, a.values.as_ptr());
            let mut i = 0;
            while i < a.m {
                let w = (a.m - i).min(LANES);
                let mut chain = zero();
                for p in p0..p1 {
                    // SAFETY: rows i..i + w ≤ m of column p < k lie at p·cs + i.. (rs = 1),
                    // inside `a`'s m × k values; p·n + j < k·n.
                    let (x, y) = unsafe { (load(column.add(p * a.cs + i), w), *b.add(p * n + j)) };
                    chain = fma(x, splat(y), chain);
                }
                let mut lanes = [0.0f32; LANES];
                // SAFETY: `lanes` holds LANES values.
                unsafe { store(lanes.as_mut_ptr(), LANES, chain) };
                for (r, &v) in lanes[..w].iter().enumerate() {
                    // SAFETY: row i + r < m and column j < n (of the row's n values too).
                    unsafe {
                        let out = &mut *c.add((i + r) * n + j);
                        *out = match add_c {
                            Start::Zero => v,
                            Start::Output => *out + v,
                            Start::Row(row) => *row.get_unchecked(j) + v,
                        };
                    }
                }
                i += w;
            }
        }

        /// `R` rows from `i`, over `k` in `ps`, in tiles of two registers (one at a narrow
        /// end), across the first `cols ≤ n` columns of the `n`.
        ///
        /// # Safety
        /// The CPU has the module's features; `i + R ≤ a.m`, `ps` within `0..a.k`, `c` holds
        /// `a.m × n` values, `b` `a.k × n`, and a start row `n`.
        #[target_feature(enable = $feature)]
        #[inline]
        unsafe fn row_tiles<const R: usize>(
            c: *mut f32,
            a: &Left,
            b: *const f32,
            (n, cols): (usize, usize),
            i: usize,
            ps: (usize, usize),
            add_c: Start,
        ) {
            let mut j = 0;
            while j < cols {
                let width = (cols - j).min(2 * LANES);
                // SAFETY: columns j..j + width ≤ n; the rest is this function's contract.
                unsafe {
                    if width > LANES {
                        tile::<R, 2>(c, a, b, n, (i, j, width), ps, add_c);
                    } else {
                        tile::<R, 1>(c, a, b, n, (i, j, width), ps, add_c);
                    }
                }
                j += width;
            }
        }

        /// One tile: rows `i..i + R`, columns `j..j + width` (`width ≤ H·LANES`, and more
        /// than `(H − 1)·LANES`); each element's chain from zero over `ps`, then stored or
        /// (`add_c`) added to `c` or the start row.
        ///
        /// # Safety
        /// The CPU has the module's features; `i + R ≤ a.m`, `j + width ≤ n`, `ps` within
        /// `0..a.k`, `c` holds `a.m × n` values, `b` `a.k × n`, and a start row `n`.
        #[target_feature(enable = $feature)]
        #[inline]
        unsafe fn tile<const R: usize, const H: usize>(
            c: *mut f32,
            a: &Left,
            b: *const f32,
            n: usize,
            (i, j, width): (usize, usize, usize),
            (p0, p1): (usize, usize),
            add_c: Start,
        ) {
            let mut w = [0usize; H];
            for (h, w) in w.iter_mut().enumerate() {
                *w = width.saturating_sub(h * LANES).min(LANES);
            }
            let mut acc: [[$vector; H]; R] = [[zero(); H]; R];
            for p in p0..p1 {
                let mut bv: [$vector; H] = [zero(); H];
                for h in 0..H {
                    // SAFETY: p < k and j + h·LANES + w[h] ≤ j + width ≤ n, so the lanes read
                    // lie in `b`'s k × n values.
                    bv[h] = unsafe { load(b.add(p * n + j + h * LANES), w[h]) };
                }
                for (r, acc) in acc.iter_mut().enumerate() {
                    // SAFETY: i + r < i + R ≤ m and p < k.
                    let x = splat(unsafe { a.at(i + r, p) });
                    for h in 0..H {
                        acc[h] = fma(x, bv[h], acc[h]);
                    }
                }
            }
            for (r, acc) in acc.iter().enumerate() {
                for h in 0..H {
                    let (row, col) = (i + r, j + h * LANES);
                    let chain = finish(acc[h], (row, col), (a.m, n), add_c.adds());
                    // SAFETY: row < m and col + w[h] ≤ n, so the lanes touched lie in `c`'s
                    // m × n values and the start row's n.
                    unsafe {
                        let out = c.add(row * n + col);
                        let v = match add_c {
                            Start::Zero => chain,
                            Start::Output => add(load(out, w[h]), chain),
                            Start::Row(row) => add(load(row.as_ptr().add(col), w[h]), chain),
                        };
                        store(out, w[h], v);
                    }
                }
            }
        }
    };
}

/// The AVX-512F kernel: 16 lanes, masked loads and stores at the edges; `sgemm`'s AVX-512
/// epilogue keeps a chain's sign (`α·chain`, `β·C + α·chain`).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
mod avx512 {
    use super::arch::*;
    use super::{Left, Start, KC};

    vector_kernel!("avx512f", 16, 8, __m512,
        zero: _mm512_setzero_ps, splat: _mm512_set1_ps, fma: _mm512_fmadd_ps, add: _mm512_add_ps,
        lone_column: true);

    /// The chain as it is: `sgemm`'s AVX-512 kernel multiplies it by `α = 1`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn finish(chain: __m512, _at: (usize, usize), _shape: (usize, usize), _add: bool) -> __m512 {
        chain
    }
    /// The first `w ≤ 16` values at `p` (the other lanes zero).
    ///
    /// # Safety
    /// `p..p + w` are readable `f32`s.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn load(p: *const f32, w: usize) -> __m512 {
        // SAFETY: the contract above; the masked load reads only the first `w` lanes.
        unsafe {
            if w == LANES {
                _mm512_loadu_ps(p)
            } else {
                _mm512_maskz_loadu_ps(((1u32 << w) - 1) as __mmask16, p)
            }
        }
    }
    /// Writes the first `w ≤ 16` lanes of `v` at `p`.
    ///
    /// # Safety
    /// `p..p + w` are writable `f32`s.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn store(p: *mut f32, w: usize, v: __m512) {
        // SAFETY: the contract above; the masked store writes only the first `w` lanes.
        unsafe {
            if w == LANES {
                _mm512_storeu_ps(p, v)
            } else {
                _mm512_mask_storeu_ps(p, ((1u32 << w) - 1) as __mmask16, v)
            }
        }
    }
}

/// The AVX2 + FMA kernel: 8 lanes, masked loads and stores at the edges, and the epilogue of
/// `sgemm`'s AVX2 kernel (tiles of 8 × 8 from the origin): `chain + 0` where `β·C` is +0.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
mod avx2 {
    use super::arch::*;
    use super::{Left, Start, KC};

    // `lone_column: false`: this kernel's epilogue depends on where a chain lies.
    vector_kernel!("avx2,fma", 8, 4, __m256,
        zero: _mm256_setzero_ps, splat: _mm256_set1_ps, fma: _mm256_fmadd_ps, add: _mm256_add_ps,
        lone_column: false);

    /// `sgemm`'s AVX2 kernels' tile: 8 rows × 8 columns.
    const TILE: usize = 8;

    /// `sgemm`'s AVX2 epilogue on the chain of the 8 columns from `col` of row `row` in an
    /// `m × n` output: `fma(1, chain, β·C)`, then stored (`!add`), or, in a full 8 × 8 tile,
    /// added to `C` as `fma(1, chain, C)` (`add`): the chain plus +0 (turning −0 into +0)
    /// except in a full tile with `add`, where it is added to `C` as it is (plus −0: no change).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn finish(
        chain: __m256,
        (row, col): (usize, usize),
        (m, n): (usize, usize),
        add: bool,
    ) -> __m256 {
        if !add || row >= m - m % TILE {
            return self::add(chain, zero());
        }
        // Lanes `< full` lie in full tiles: −0 there, +0 in the edge tile.
        let full = (n - n % TILE).saturating_sub(col).min(LANES);
        let keep = _mm256_blendv_ps(zero(), splat(-0.0), _mm256_castsi256_ps(mask(full)));
        self::add(chain, keep)
    }
    /// Lanes `< w` set (all bits), the rest clear: the mask of `maskload` / `maskstore`
    /// (`w ≤ 8`, so the `i32` comparison is exact).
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
    ///
    /// # Safety
    /// `p..p + w` are readable `f32`s.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn load(p: *const f32, w: usize) -> __m256 {
        // SAFETY: the contract above; the masked load reads only the first `w` lanes.
        unsafe {
            if w == LANES {
                _mm256_loadu_ps(p)
            } else {
                _mm256_maskload_ps(p, mask(w))
            }
        }
    }
    /// Writes the first `w ≤ 8` lanes of `v` at `p`.
    ///
    /// # Safety
    /// `p..p + w` are writable `f32`s.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn store(p: *mut f32, w: usize, v: __m256) {
        // SAFETY: the contract above; the masked store writes only the first `w` lanes.
        unsafe {
            if w == LANES {
                _mm256_storeu_ps(p, v)
            } else {
                _mm256_maskstore_ps(p, mask(w), v)
            }
        }
    }
}

/// `start + a·b` into `c` (`b` row-major `[k][n]`), `k` in blocks of [`KC`] as `sgemm` splits it: the
/// plain-loop version, for CPUs without the vector kernels (fused on AArch64; and, fused, to
/// test the AVX-512 kernel, whose epilogue it shares). A chain of separate multiply-adds from
/// +0 is never −0, so no epilogue of `sgemm`'s unfused kernels changes it.
fn blocks<const FUSED: bool>(c: &mut [f32], a: &Left, b: &[f32], n: usize, start: Start) {
    let mut add = start;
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
                *out = match add {
                    Start::Zero => s,
                    Start::Output => *out + s,
                    Start::Row(row) => row[j] + s,
                };
            }
        }
        add = Start::Output;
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

    /// `matrixmultiply::sgemm` with `matmul`'s layouts, `α = 1` and `β = accumulate`.
    fn reference(
        c: &mut [f32],
        a: &[f32],
        ops: (Op, Op),
        (m, k, n): (usize, usize, usize),
        accumulate: bool,
        b: &[f32],
    ) {
        let (a_rs, a_cs) = match ops.0 {
            Op::N => (k as isize, 1),
            Op::T => (1, m as isize),
        };
        let (b_rs, b_cs) = match ops.1 {
            Op::N => (n as isize, 1),
            Op::T => (1, k as isize),
        };
        assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
        // SAFETY: the slices hold [m·k], [k·n], [m·n] (checked) and the strides stay inside.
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

    /// A deterministic generator of values of mixed signs and magnitudes, times `scale`
    /// (`1e-23` makes products underflow, so chains end in ±0 and subnormals).
    fn values(len: usize, seed: u64, scale: f32) -> Vec<f32> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        (0..len)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let unit = (s >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
                unit * (1.0 + (s & 7) as f32) * scale
            })
            .collect()
    }

    /// Whether `matrixmultiply` may use a feature: its `MMTEST_FEATURE` testing hook (read
    /// when it is compiled, as here) restricts it to the features named.
    fn allowed(feature: &str) -> bool {
        match option_env!("MMTEST_FEATURE") {
            None | Some("") => true,
            Some(list) => list.split(',').any(|f| f == feature),
        }
    }

    /// The kernels this CPU can run that must equal `sgemm` here: those with the epilogue of
    /// the kernel `sgemm` picks (its `detect`, `MMTEST_FEATURE` included); `dispatch`, what
    /// `product` uses, whenever `sgemm` is unrestricted.
    fn kernels() -> Vec<(&'static str, Kernel)> {
        let mut kernels: Vec<(&str, Kernel)> = Vec::new();
        if option_env!("MMTEST_FEATURE").is_none() {
            kernels.push(("dispatch", fused_dispatch));
        }
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        {
            use std::arch::is_x86_feature_detected as has;
            let avx512 = allowed("avx512f") && has!("avx512f");
            let avx2 = !avx512 && allowed("fma") && allowed("avx2") && has!("fma") && has!("avx2");
            if avx512 {
                // SAFETY: the CPU has AVX-512F; `product_with` passes the kernel's shapes.
                kernels.push(("avx512", |c, a, b, n, start| unsafe {
                    avx512::blocks(c, a, b, n, start)
                }));
                kernels.push(("plain fused", blocks::<true>));
            } else if avx2 {
                // SAFETY: the CPU has AVX2 and FMA; shapes as above.
                kernels.push(("avx2", |c, a, b, n, start| unsafe {
                    avx2::blocks(c, a, b, n, start)
                }));
            } else {
                kernels.push(("plain", blocks::<false>));
            }
        }
        #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
        kernels.push((
            "plain",
            if cfg!(target_arch = "aarch64") {
                blocks::<true>
            } else {
                blocks::<false>
            },
        ));
        kernels
    }

    /// Every kernel of [`kernels`] equals `sgemm` bit for bit: all four layouts, with and
    /// without accumulation and onto a start row (against copying it into every row, then
    /// accumulating), `k` across the 256 blocks, both vector widths' edges, lone last
    /// columns (`n` one more than a multiple of 16) over any number of rows, values
    /// whose chains end in ±0 added to outputs holding −0, and an output longer than the
    /// product whose tail must stay untouched. (Run with `MMTEST_FEATURE=avx2,fma`, `avx` or
    /// `sse2` and another `CARGO_TARGET_DIR` to check the AVX2 and unfused kernels on an
    /// AVX-512 machine.)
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
            (17, 256, 9),
            (12, 512, 24),
            (11, 7, 23),
            (21, 300, 17),
            (3, 2, 49),
        ];
        for (s, &(m, k, n)) in shapes.iter().enumerate() {
            for scale in [1.0, 1e-23] {
                let seed = 2 * s as u64 + (scale < 1.0) as u64 * 100;
                let (a, b) = (values(m * k, seed, scale), values(k * n, seed + 1, scale));
                let mut init = values(m * n + 5, 99 + seed, 1.0);
                for v in init.iter_mut().step_by(3) {
                    *v = -0.0;
                }
                for ops in [
                    (Op::N, Op::N),
                    (Op::N, Op::T),
                    (Op::T, Op::N),
                    (Op::T, Op::T),
                ] {
                    // A start row (a bias), −0 in every third lane as `init`.
                    let mut row = values(n, 7 + seed, 1.0);
                    row.iter_mut().step_by(3).for_each(|v| *v = -0.0);
                    for start in [Start::Zero, Start::Output, Start::Row(&row)] {
                        let mut want = init.clone();
                        if let Start::Row(row) = start {
                            want[..m * n]
                                .chunks_exact_mut(n)
                                .for_each(|r| r.copy_from_slice(row));
                        }
                        reference(&mut want, &a, ops, (m, k, n), start.adds(), &b);
                        for (path, kernel) in kernels() {
                            let mut got = init.clone();
                            let (shape, (op_a, op_b)) = ((m, k, n), ops);
                            product_with(kernel, &mut got, &a, op_a, &b, op_b, shape, start);
                            let same = want
                                .iter()
                                .zip(&got)
                                .all(|(x, y)| x.to_bits() == y.to_bits());
                            assert!(
                                same,
                                "{path} {m}×{k}×{n} {ops:?} onto {start:?}, scale {scale}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn empty_products_and_overflowing_shapes() {
        let mut c = vec![7.0f32; 6];
        product(&mut c, &[], Op::N, &[], Op::N, (2, 0, 3), false);
        assert_eq!(c, vec![0.0; 6], "k = 0 without accumulating writes +0");
        let mut c = vec![7.0f32; 6];
        product(&mut c, &[], Op::N, &[], Op::T, (2, 0, 3), true);
        assert_eq!(c, vec![7.0; 6]);
        product(&mut c, &[], Op::T, &[1.0; 12], Op::N, (0, 4, 3), false);
        assert_eq!(c, vec![7.0; 6], "an empty output is left alone");
        product_onto_row(&mut c, &[1.0, -0.0, 3.0], &[], &[], (2, 0, 3));
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&c),
            bits(&[1.0, -0.0, 3.0, 1.0, -0.0, 3.0]),
            "k = 0 onto a row copies it, signs of zero included"
        );
        let short = std::panic::catch_unwind(|| {
            product_onto_row(&mut [0.0; 6], &[1.0; 2], &[0.0; 2], &[0.0; 3], (2, 1, 3))
        });
        assert!(short.is_err(), "a start row shorter than n must panic");
        let huge = std::panic::catch_unwind(|| {
            let mut c = Vec::new();
            product(
                &mut c,
                &[],
                Op::N,
                &[],
                Op::N,
                (1 << 33, 1 << 31, 1 << 33),
                false,
            );
        });
        assert!(
            huge.is_err(),
            "a shape whose size overflows must panic, not wrap"
        );
    }
}
