//! `cargo run --release -p berteam-kernels --example products`: the learners' matrix products
//! through [`berteam_kernels::matmul`] beside `matrixmultiply::sgemm` (the same bits, with its
//! packing), interleaved, best of 15 rounds each, microseconds per product, one thread.

use berteam_kernels::{matmul, Op};
use std::time::Instant;

/// `sgemm` with the layouts and `α = 1`, `β = 0 / 1` of `matmul`.
fn sgemm(c: &mut [f32], a: &[f32], ops: (Op, Op), (m, k, n): (usize, usize, usize), add: bool) {
    let (b, op_a, op_b) = (&a[m * k..], ops.0, ops.1);
    let (a_rs, a_cs) = match op_a {
        Op::N => (k as isize, 1),
        Op::T => (1, m as isize),
    };
    let (b_rs, b_cs) = match op_b {
        Op::N => (n as isize, 1),
        Op::T => (1, k as isize),
    };
    assert!(c.len() >= m * n && b.len() >= k * n);
    // SAFETY: `a` holds `m·k + k·n` values (the left operand, then the right), `c` `m·n`
    // (checked above); the strides stay inside them.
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
            if add { 1.0 } else { 0.0 },
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

fn main() {
    // (what, layouts, (m, k, n), accumulate): the MLPs' forward (bias pre-filled), weight
    // gradient and input gradient at minibatch 64, and the selector's QKV shapes.
    let cases = [
        ("MLP forward 64×45×64", (Op::N, Op::N), (64, 45, 64), true),
        ("MLP forward 64×64×64", (Op::N, Op::N), (64, 64, 64), true),
        ("MLP forward 64×64×17", (Op::N, Op::N), (64, 64, 17), true),
        ("MLP forward 64×96×96", (Op::N, Op::N), (64, 96, 96), true),
        ("MLP ∂W 45×64×64", (Op::T, Op::N), (45, 64, 64), false),
        ("MLP ∂W 64×64×64", (Op::T, Op::N), (64, 64, 64), false),
        ("MLP ∂x 64×64×64", (Op::N, Op::T), (64, 64, 64), false),
        ("MLP ∂x 64×17×64", (Op::N, Op::T), (64, 17, 64), false),
        (
            "BERTeam QKV 768×64×192",
            (Op::N, Op::N),
            (768, 64, 192),
            true,
        ),
        (
            "BERTeam ∂W 64×768×192",
            (Op::T, Op::N),
            (64, 768, 192),
            false,
        ),
    ];
    println!("{:26} {:>10} {:>10}", "product", "sgemm µs", "matmul µs");
    for (what, ops, (m, k, n), add) in cases {
        let ab: Vec<f32> = (0..m * k + k * n)
            .map(|i| (i % 7) as f32 * 0.1 - 0.3)
            .collect();
        let mut c = vec![0.0f32; m * n];
        let reps = (20_000_000 / (m * k * n)).max(10);
        let mut best = [f64::MAX; 2];
        for _ in 0..15 {
            for (which, best) in best.iter_mut().enumerate() {
                let start = Instant::now();
                for _ in 0..reps {
                    if which == 0 {
                        sgemm(&mut c, &ab, ops, (m, k, n), add);
                    } else {
                        let (a, b) = ab.split_at(m * k);
                        matmul(&mut c, a, ops.0, b, ops.1, (m, k, n), add);
                    }
                }
                *best = best.min(start.elapsed().as_secs_f64() * 1e6 / reps as f64);
            }
        }
        println!("{what:26} {:>10.2} {:>10.2}", best[0], best[1]);
    }
}
