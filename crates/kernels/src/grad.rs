//! Gradient-norm clipping over flat gradient vectors (PyTorch's `clip_grad_norm_`).

/// Scales both gradients so their joint norm is at most `max_norm` (PyTorch
/// `clip_grad_norm_`: factor `max_norm / (norm + 1e-6)` when below 1). Returns the norm.
pub fn clip_grad_norm(a: &mut [f32], b: &mut [f32], max_norm: f32) -> f32 {
    let norm = (crate::dispatch!(sum_of_squares(a)) + crate::dispatch!(sum_of_squares(b))).sqrt();
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        crate::dispatch!(scale(a, coef));
        crate::dispatch!(scale(b, coef));
    }
    norm
}

/// `Σ x²` in sixteen interleaved partial sums (a vectorisable order; one sequential sum is
/// latency-bound).
#[inline(always)]
fn sum_of_squares(x: &[f32]) -> f32 {
    let mut acc = [0.0f32; 16];
    let chunks = x.chunks_exact(16);
    let tail: f32 = chunks.remainder().iter().map(|v| v * v).sum();
    for c in chunks {
        for l in 0..16 {
            acc[l] += c[l] * c[l];
        }
    }
    acc.iter().sum::<f32>() + tail
}

#[inline(always)]
fn scale(x: &mut [f32], coef: f32) {
    for v in x {
        *v *= coef;
    }
}
