//! The whole network's forward pass (training or evaluation) and the training loss's
//! backward pass, for a model without the observation input: the encoder reads `[CLS2]`
//! alone, so the context is one vector for the batch and every decoder layer's
//! cross-attention takes the single-token form ([`super::blocks::cross_attention`]).
//!
//! Dropout sites are drawn in burn's order: the encoder (per layer: attention weights,
//! residual, feed-forward, residual), the positional appender, then each decoder layer
//! (self-attention weights, residual, cross-attention weights, residual, feed-forward,
//! residual).

use super::blocks::{
    add, apply, cross_attention, cross_attention_back, draw, feed_forward, feed_forward_back,
    layer_norm, layer_norm_back, linear, linear_back, self_attention, self_attention_back,
    softmax_in_place, AttnCache, CrossCache, FfCache, LnCache, Shape,
};
use super::layout::Layout;
use crate::model::{sinusoid, Masks};

/// A masked minibatch: `n` items of `k` positions, flattened item by item.
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a> {
    /// Shown tokens (agent ids or `[MASK]`).
    pub inputs: &'a [i64],
    /// True agents.
    pub targets: &'a [i64],
    /// 1 where the position counts in the loss, else 0.
    pub masked: &'a [f32],
    /// Each item's weight.
    pub weights: &'a [f32],
    /// Items.
    pub n: usize,
    /// Positions per item.
    pub k: usize,
}

struct EncoderCache {
    attn: AttnCache,
    ff: FfCache,
}

struct DecoderCache {
    attn: AttnCache,
    cross: CrossCache,
    ff: FfCache,
}

/// Everything the backward pass needs.
struct Forward {
    encoder: Vec<EncoderCache>,
    encoder_norm: LnCache,
    memory: Vec<f32>,
    tokens: Vec<usize>,
    positions_drop: Option<Vec<f32>>,
    decoder: Vec<DecoderCache>,
    decoder_norm: LnCache,
    top: Vec<f32>,
    logits: Vec<f32>,
}

/// The forward pass of `tokens` (`[n][k]` ids), with dropout `p` from `masks` when training.
fn forward(
    layout: &Layout,
    params: &[f32],
    tokens: &[i64],
    (n, k): (usize, usize),
    dropout: (Option<&Masks>, f64),
) -> Forward {
    let (d, heads) = (layout.d, layout.heads);
    let embedding = |id: usize| &params[layout.embedding + id * d..layout.embedding + (id + 1) * d];
    // The context: [CLS2] through the encoder, one token.
    let one = Shape { n: 1, t: 1, d, heads };
    let mut x = embedding(layout.agents).to_vec();
    let mut encoder = Vec::with_capacity(layout.encoder.len());
    for l in &layout.encoder {
        let (y, attn) = self_attention(params, l.attn, l.norm_1, x, one, dropout);
        let (y, ff) = feed_forward(params, (l.ff_inner, l.ff_outer), l.norm_2, y, 1, dropout);
        encoder.push(EncoderCache { attn, ff });
        x = y;
    }
    let encoder_norm = layer_norm(params, layout.encoder_norm, &mut x, d);
    let memory = x;
    // The team: token embedding, the sinusoid appended, Linear(2d → d), dropout.
    let rows = n * k;
    let tokens: Vec<usize> = tokens.iter().map(|&t| t as usize).collect();
    let embedded: Vec<f32> = tokens.iter().flat_map(|&t| embedding(t)).copied().collect();
    let (x, positions_drop) = appender(layout, params, &embedded, (n, k), dropout);
    let mut x = x;
    let s = Shape { n, t: k, d, heads };
    let mut decoder = Vec::with_capacity(layout.decoder.len());
    for l in &layout.decoder {
        let (y, attn) = self_attention(params, l.self_attn, l.norm_1, x, s, dropout);
        let (y, cross) = cross_attention(params, l.cross_attn, l.norm_2, y, &memory, s, dropout);
        let (y, ff) = feed_forward(params, (l.ff_inner, l.ff_outer), l.norm_3, y, rows, dropout);
        decoder.push(DecoderCache { attn, cross, ff });
        x = y;
    }
    let decoder_norm = layer_norm(params, layout.decoder_norm, &mut x, d);
    let logits = linear(params, layout.output, &x, rows);
    Forward {
        encoder,
        encoder_norm,
        memory,
        tokens,
        positions_drop,
        decoder,
        decoder_norm,
        top: x,
        logits,
    }
}

/// The positional appender: `[e, pe_j]·W + b` with the weight split into its token half and
/// its position half (the position half's product computed once per position), then dropout.
fn appender(
    layout: &Layout,
    params: &[f32],
    embedded: &[f32],
    (n, k): (usize, usize),
    dropout: (Option<&Masks>, f64),
) -> (Vec<f32>, Option<Vec<f32>>) {
    let (d, lin) = (layout.d, layout.positions);
    let token_half = super::layout::Lin {
        w: lin.w,
        b: lin.b,
        n_in: d,
        n_out: d,
    };
    let mut y = linear(params, token_half, embedded, n * k);
    let pe = sinusoid(k, d);
    let position_half = &params[lin.w + d * d..lin.w + 2 * d * d];
    let mut by_position = vec![0.0f32; k * d];
    super::matmul::matmul(
        &mut by_position,
        &pe,
        super::matmul::Op::N,
        position_half,
        super::matmul::Op::N,
        (k, d, d),
        false,
    );
    for (r, row) in y.chunks_exact_mut(d).enumerate() {
        add(row, &by_position[(r % k) * d..(r % k + 1) * d]);
    }
    let drop = draw(dropout.0, dropout.1, y.len());
    apply(&mut y, &drop);
    (y, drop)
}

/// Per-position probabilities over agents, `[n][k][N]`, in evaluation mode (no dropout).
pub fn probabilities(layout: &Layout, params: &[f32], tokens: &[i64], k: usize) -> Vec<f32> {
    let n = tokens.len() / k;
    let mut probs = forward(layout, params, tokens, (n, k), (None, 0.0)).logits;
    for row in probs.chunks_exact_mut(layout.agents) {
        softmax_in_place(row);
    }
    probs
}

/// The training loss of `batch` (each item's mean cross-entropy over its counted positions,
/// times its weight, summed, divided by `denominator`), with dropout `p` from `masks`; adds
/// the loss's gradient into `grad` (the layout of `params`) and returns the loss.
pub fn loss_and_gradient(
    layout: &Layout,
    params: &[f32],
    batch: Batch<'_>,
    denominator: f32,
    dropout: (&Masks, f64),
    grad: &mut [f32],
) -> f32 {
    let (n, k, agents) = (batch.n, batch.k, layout.agents);
    let mut f = forward(
        layout,
        params,
        batch.inputs,
        (n, k),
        (Some(dropout.0), dropout.1),
    );
    // ∂loss/∂logits = coefficient · (softmax − one-hot), coefficient = counted · w / (count · denominator).
    let mut loss = 0.0f32;
    let mut d_logits = std::mem::take(&mut f.logits);
    for item in 0..n {
        let counted = &batch.masked[item * k..(item + 1) * k];
        let count: f32 = counted.iter().sum();
        let scale = batch.weights[item] / (count * denominator);
        for j in 0..k {
            let t = item * k + j;
            let row = &mut d_logits[t * agents..(t + 1) * agents];
            let target = batch.targets[t] as usize;
            let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let sum: f32 = row.iter().map(|v| (v - max).exp()).sum();
            let log_sum = max + sum.ln();
            loss += scale * counted[j] * (log_sum - row[target]);
            for (a, v) in row.iter_mut().enumerate() {
                let p = (*v - log_sum).exp();
                *v = scale * counted[j] * (p - if a == target { 1.0 } else { 0.0 });
            }
        }
    }
    backward(layout, params, d_logits, &f, (n, k), grad);
    loss
}

fn backward(
    layout: &Layout,
    params: &[f32],
    d_logits: Vec<f32>,
    f: &Forward,
    (n, k): (usize, usize),
    grad: &mut [f32],
) {
    let (d, heads, rows) = (layout.d, layout.heads, n * k);
    let mut dx = linear_back(params, layout.output, &f.top, &d_logits, rows, grad, true).expect("dx");
    layer_norm_back(params, layout.decoder_norm, &f.decoder_norm, &mut dx, d, grad);
    let s = Shape { n, t: k, d, heads };
    let mut d_memory = vec![0.0f32; d];
    for (l, c) in layout.decoder.iter().zip(&f.decoder).rev() {
        let (ff, norm) = ((l.ff_inner, l.ff_outer), l.norm_3);
        dx = feed_forward_back(params, ff, norm, &c.ff, dx, rows, grad);
        dx = cross_attention_back(
            params,
            l.cross_attn,
            l.norm_2,
            &c.cross,
            &f.memory,
            dx,
            s,
            grad,
            &mut d_memory,
        );
        dx = self_attention_back(params, l.self_attn, l.norm_1, &c.attn, dx, s, grad);
    }
    appender_back(layout, params, f, dx, (n, k), grad);
    // The context.
    layer_norm_back(params, layout.encoder_norm, &f.encoder_norm, &mut d_memory, d, grad);
    let one = Shape { n: 1, t: 1, d, heads };
    let mut dx = d_memory;
    for (l, c) in layout.encoder.iter().zip(&f.encoder).rev() {
        dx = feed_forward_back(params, (l.ff_inner, l.ff_outer), l.norm_2, &c.ff, dx, 1, grad);
        dx = self_attention_back(params, l.attn, l.norm_1, &c.attn, dx, one, grad);
    }
    let cls2 = layout.embedding + layout.agents * d;
    add(&mut grad[cls2..cls2 + d], &dx);
}

/// Backward of [`appender`] and of the token embedding.
fn appender_back(
    layout: &Layout,
    params: &[f32],
    f: &Forward,
    mut dy: Vec<f32>,
    (n, k): (usize, usize),
    grad: &mut [f32],
) {
    let (d, lin) = (layout.d, layout.positions);
    apply(&mut dy, &f.positions_drop);
    let embedded: Vec<f32> = f
        .tokens
        .iter()
        .flat_map(|&t| &params[layout.embedding + t * d..layout.embedding + (t + 1) * d])
        .copied()
        .collect();
    let token_half = super::layout::Lin {
        w: lin.w,
        b: lin.b,
        n_in: d,
        n_out: d,
    };
    let d_embedded = linear_back(params, token_half, &embedded, &dy, n * k, grad, true).expect("dx");
    // The position half: ∂W[d + i][o] += Σ_j pe[j][i] · Σ_{rows at position j} dy[row][o].
    let pe = sinusoid(k, d);
    let mut by_position = vec![0.0f32; k * d];
    for (r, row) in dy.chunks_exact(d).enumerate() {
        add(&mut by_position[(r % k) * d..(r % k + 1) * d], row);
    }
    let position_half = &mut grad[lin.w + d * d..lin.w + 2 * d * d];
    super::matmul::matmul(
        position_half,
        &pe,
        super::matmul::Op::T,
        &by_position,
        super::matmul::Op::N,
        (d, k, d),
        true,
    );
    for (&t, row) in f.tokens.iter().zip(d_embedded.chunks_exact(d)) {
        add(&mut grad[layout.embedding + t * d..layout.embedding + (t + 1) * d], row);
    }
}
