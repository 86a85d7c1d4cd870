//! Row-major single-precision matrix products with `matrixmultiply`'s SGEMM arithmetic
//! (fused multiply-adds chosen at run time as it chooses them), computed without its packing
//! (`crate::gemm`), one thread per call: the callers parallelise over the halves of a
//! minibatch instead.

/// Whether an operand is used as stored or transposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// As stored.
    N,
    /// Transposed.
    T,
}

/// Up to this many rows (with `a` as stored), a product is computed row by row in plain
/// loops (separate multiplies and adds; dot products for `Op::T`), a path kept from when
/// products went through SGEMM, whose packing of the whole right operand cost more than the
/// product itself for so few rows. Either path gives each output row a value that does not
/// depend on the other rows; the two paths differ in the last bits, so a caller that
/// evaluates fewer rows and wants the same bits keeps each product on the same side of this
/// bound.
pub const FEW_ROWS: usize = 4;

/// `c[i] += a[i]·op(b)` for each of the `m` rows: with `b` as stored, a sum of `b`'s rows
/// scaled by `a[i]` (vectorised across the outputs); transposed, one dot product per output.
#[inline(always)]
fn few_rows(c: &mut [f32], a: &[f32], b: &[f32], op_b: Op, (m, k, n): (usize, usize, usize)) {
    for i in 0..m {
        let (row, out) = (&a[i * k..(i + 1) * k], &mut c[i * n..(i + 1) * n]);
        match op_b {
            Op::N => {
                for (&x, b_row) in row.iter().zip(b.chunks_exact(n)) {
                    for (o, w) in out.iter_mut().zip(b_row) {
                        *o += x * w;
                    }
                }
            }
            Op::T => {
                for (o, b_row) in out.iter_mut().zip(b.chunks_exact(k)) {
                    *o += dot(row, b_row);
                }
            }
        }
    }
}

/// `Σ x_i·y_i` in sixteen interleaved partial sums.
#[inline(always)]
fn dot(x: &[f32], y: &[f32]) -> f32 {
    let mut acc = [0.0f32; 16];
    let (cx, cy) = (x.chunks_exact(16), y.chunks_exact(16));
    let tail: f32 = cx
        .remainder()
        .iter()
        .zip(cy.remainder())
        .map(|(a, b)| a * b)
        .sum();
    for (a, b) in cx.zip(cy) {
        for l in 0..16 {
            acc[l] += a[l] * b[l];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// `c[m][n] = op(a)·op(b)` (or `c += op(a)·op(b)` with `accumulate`), where `op(a)` is
/// `[m][k]` and `op(b)` `[k][n]`; `a` is stored `[m][k]` (`Op::N`) or `[k][m]` (`Op::T`), `b`
/// `[k][n]` or `[n][k]`. Panics if a slice is shorter than its shape (or a shape's size
/// overflows `usize`).
#[allow(clippy::too_many_arguments)]
pub fn matmul(
    c: &mut [f32],
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    (m, k, n): (usize, usize, usize),
    accumulate: bool,
) {
    assert!(
        c.len() >= m.saturating_mul(n),
        "output [{m}][{n}] of length {}",
        c.len()
    );
    assert!(
        a.len() >= m.saturating_mul(k),
        "left operand [{m}][{k}] of length {}",
        a.len()
    );
    assert!(
        b.len() >= k.saturating_mul(n),
        "right operand [{k}][{n}] of length {}",
        b.len()
    );
    if m == 0 || n == 0 {
        return;
    }
    if m <= FEW_ROWS && op_a == Op::N {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        crate::dispatch!(few_rows(c, a, b, op_b, (m, k, n)));
        return;
    }
    crate::gemm::product(c, a, op_a, b, op_b, (m, k, n), accumulate);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(
        a: &[f32],
        op_a: Op,
        b: &[f32],
        op_b: Op,
        (m, k, n): (usize, usize, usize),
    ) -> Vec<f32> {
        let at = |i: usize, p: usize| match op_a {
            Op::N => a[i * k + p],
            Op::T => a[p * m + i],
        };
        let bt = |p: usize, j: usize| match op_b {
            Op::N => b[p * n + j],
            Op::T => b[j * k + p],
        };
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| at(i, p) * bt(p, j)).sum();
            }
        }
        c
    }

    #[test]
    fn every_layout_equals_the_naive_product() {
        for (m, k, n) in [(7, 5, 9), (1, 37, 20), (3, 19, 33), (4, 16, 1)] {
            check_every_layout(m, k, n);
        }
    }

    fn check_every_layout(m: usize, k: usize, n: usize) {
        let a: Vec<f32> = (0..m * k)
            .map(|i| ((i * 37) % 11) as f32 / 7.0 - 0.6)
            .collect();
        let b: Vec<f32> = (0..k * n)
            .map(|i| ((i * 13) % 17) as f32 / 9.0 - 0.8)
            .collect();
        for op_a in [Op::N, Op::T] {
            for op_b in [Op::N, Op::T] {
                let want = naive(&a, op_a, &b, op_b, (m, k, n));
                let mut c = vec![1.0; m * n];
                matmul(&mut c, &a, op_a, &b, op_b, (m, k, n), false);
                for (x, y) in c.iter().zip(&want) {
                    assert!((x - y).abs() < 1e-5, "{op_a:?} {op_b:?}: {x} vs {y}");
                }
                matmul(&mut c, &a, op_a, &b, op_b, (m, k, n), true);
                for (x, y) in c.iter().zip(&want) {
                    assert!(
                        (x - 2.0 * y).abs() < 1e-5,
                        "accumulated: {x} vs {}",
                        2.0 * y
                    );
                }
            }
        }
    }
}
