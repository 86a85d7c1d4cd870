//! Matrix transposition for the products' `Op::T` right operands (`bᵀ` made row-major).
//!
//! Data movement only, so every path gives the same values; the AVX path moves 8 × 8 blocks
//! through registers, which the products' backward passes need (a strided scalar copy of a
//! 64 × 64 weight matrix cost about as much as the product it feeds).

use std::ops::Range;

use crate::gemm::size;

/// `out[p][j] = b[j][p]` for `b` row-major `[rows][cols]` and `out` `[cols][rows]`.
/// Panics if a slice holds fewer than `rows × cols` values or that size overflows `usize`.
pub(crate) fn transpose(out: &mut [f32], b: &[f32], rows: usize, cols: usize) {
    let len = size(rows, cols, "transposed operand");
    let (out, b) = (&mut out[..len], &b[..len]);
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX, checked just above; both slices hold
            // `rows × cols` values, as `avx::transpose` requires.
            return unsafe { avx::transpose(out, b, rows, cols) };
        }
    }
    part(out, b, (rows, cols), 0..rows, 0..cols);
}

/// [`transpose`] of the elements `(j, p)` with `j` in `js` and `p` in `ps`, one at a time.
fn part(
    out: &mut [f32],
    b: &[f32],
    (rows, cols): (usize, usize),
    js: Range<usize>,
    ps: Range<usize>,
) {
    for p in ps {
        for j in js.clone() {
            out[p * rows + j] = b[j * cols + p];
        }
    }
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
mod avx {
    #[cfg(target_arch = "x86")]
    use std::arch::x86::*;
    #[cfg(target_arch = "x86_64")]
    use std::arch::x86_64::*;

    /// Side of the blocks moved through registers.
    const B: usize = 8;

    /// [`super::transpose`]: whole 8 × 8 blocks in registers, the ragged right and bottom
    /// edges one element at a time.
    ///
    /// # Safety
    /// The CPU supports AVX. (The slices' lengths are checked here.)
    #[target_feature(enable = "avx")]
    pub(super) unsafe fn transpose(out: &mut [f32], b: &[f32], rows: usize, cols: usize) {
        // What every pointer offset below relies on.
        let len = crate::gemm::size(rows, cols, "transposed operand");
        assert!(out.len() >= len && b.len() >= len, "transpose shapes");
        let (rows8, cols8) = (rows - rows % B, cols - cols % B);
        for j in (0..rows8).step_by(B) {
            for p in (0..cols8).step_by(B) {
                // SAFETY: rows j..j + 8 ≤ rows and columns p..p + 8 ≤ cols, so the block's
                // reads lie in `b`'s and its writes in `out`'s rows × cols values.
                unsafe {
                    block(
                        b.as_ptr().add(j * cols + p),
                        cols,
                        out.as_mut_ptr().add(p * rows + j),
                        rows,
                    )
                };
            }
        }
        super::part(out, b, (rows, cols), 0..rows8, cols8..cols);
        super::part(out, b, (rows, cols), rows8..rows, 0..cols);
    }

    /// One 8 × 8 block: `dst[p·dst_stride + j] = src[j·src_stride + p]` for `j, p < 8`.
    ///
    /// # Safety
    /// The CPU supports AVX; the 8 rows of 8 values at `src` (stride `src_stride`) are
    /// readable and those at `dst` (stride `dst_stride`) writable.
    #[target_feature(enable = "avx")]
    #[inline]
    unsafe fn block(src: *const f32, src_stride: usize, dst: *mut f32, dst_stride: usize) {
        // SAFETY: the rows read and written are this function's contract.
        let r: [__m256; B] =
            std::array::from_fn(|j| unsafe { _mm256_loadu_ps(src.add(j * src_stride)) });
        // Pairs of rows interleaved, then pairs of pairs, then the 128-bit halves swapped.
        let t: [__m256; B] = std::array::from_fn(|i| {
            let (x, y) = (r[2 * (i / 2)], r[2 * (i / 2) + 1]);
            if i % 2 == 0 {
                _mm256_unpacklo_ps(x, y)
            } else {
                _mm256_unpackhi_ps(x, y)
            }
        });
        // s[q] = column q mod 4 of rows 4h..4h + 4 (low half) and column q mod 4 + 4 (high
        // half), for q = 4h + 2u + v: lanes (2v, 2v + 1) of t[4h + u] and of t[4h + u + 2].
        let s: [__m256; B] = std::array::from_fn(|q| {
            let (h, u, v) = (q / 4, (q / 2) % 2, q % 2);
            let (x, y) = (t[4 * h + u], t[4 * h + u + 2]);
            if v == 0 {
                _mm256_shuffle_ps::<0x44>(x, y)
            } else {
                _mm256_shuffle_ps::<0xEE>(x, y)
            }
        });
        for p in 0..B {
            // Output row p: column p of the block, rows 0–3 from s[p % 4], 4–7 from s[p % 4 + 4].
            let (x, y) = (s[p % 4], s[p % 4 + 4]);
            let row = if p < 4 {
                _mm256_permute2f128_ps::<0x20>(x, y)
            } else {
                _mm256_permute2f128_ps::<0x31>(x, y)
            };
            // SAFETY: the rows written are this function's contract.
            unsafe { _mm256_storeu_ps(dst.add(p * dst_stride), row) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shape_moves_every_element() {
        for (rows, cols) in [
            (0, 5),
            (5, 0),
            (1, 1),
            (8, 8),
            (64, 64),
            (17, 64),
            (64, 17),
            (9, 23),
            (45, 96),
            (3, 16),
        ] {
            let b: Vec<f32> = (0..rows * cols).map(|i| i as f32 + 0.5).collect();
            let mut out = vec![f32::NAN; rows * cols];
            transpose(&mut out, &b, rows, cols);
            for j in 0..rows {
                for p in 0..cols {
                    assert_eq!(
                        out[p * rows + j].to_bits(),
                        b[j * cols + p].to_bits(),
                        "{rows}×{cols} at ({j}, {p})"
                    );
                }
            }
        }
    }
}
