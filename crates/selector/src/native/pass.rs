//! The whole network's forward pass (training or evaluation) and the training loss's
//! backward pass, for a model without the observation input: the encoder reads `[CLS2]`
//! alone, so the context is one vector for the batch and every decoder layer's
//! cross-attention takes the single-token form ([`super::blocks::cross_attention`]).
//!
//! Each pass is compiled for AVX-512 and AVX2 as a whole (with every piece of
//! [`super::blocks`] inlined) and chosen at run time.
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
use super::layout::{Layout, Lin};
use crate::model::{sinusoid, Masks};
use berteam_kernels::{matmul, Op};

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
#[inline(always)]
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
    let one = Shape {
        n: 1,
        t: 1,
        d,
        heads,
    };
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
    let (x, positions_drop) = appender(layout, params, &tokens, k, dropout);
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

/// The positional appender: `[e, pe_j]·W + b`, then dropout. The weight is split into its
/// token half and its position half, and each half's product is computed once per
/// vocabulary entry and once per position (`(N + 2)·d²` and `k·d²` instead of `n·k·2d²`).
#[inline(always)]
fn appender(
    layout: &Layout,
    params: &[f32],
    tokens: &[usize],
    k: usize,
    dropout: (Option<&Masks>, f64),
) -> (Vec<f32>, Option<Vec<f32>>) {
    let d = layout.d;
    let (by_token, by_position) = appender_tables(layout, params, k);
    let mut y = Vec::with_capacity(tokens.len() * d);
    for (r, &t) in tokens.iter().enumerate() {
        let start = y.len();
        y.extend_from_slice(&by_token[t * d..(t + 1) * d]);
        add(&mut y[start..], &by_position[(r % k) * d..(r % k + 1) * d]);
    }
    let drop = draw(dropout.0, dropout.1, y.len());
    apply(&mut y, &drop);
    (y, drop)
}

/// `E·W_token + b` for every vocabulary entry (`[N + 2][d]`) and `pe·W_position` for every
/// position (`[k][d]`).
#[inline(always)]
fn appender_tables(layout: &Layout, params: &[f32], k: usize) -> (Vec<f32>, Vec<f32>) {
    let (d, lin, vocab) = (layout.d, layout.positions, layout.agents + 2);
    let table = &params[layout.embedding..layout.embedding + vocab * d];
    let by_token = linear(params, token_half(layout), table, vocab);
    let mut by_position = vec![0.0f32; k * d];
    let position_half = &params[lin.w + d * d..lin.w + 2 * d * d];
    matmul(
        &mut by_position,
        &sinusoid(k, d),
        Op::N,
        position_half,
        Op::N,
        (k, d, d),
        false,
    );
    (by_token, by_position)
}

/// The rows of the appender's `Linear(2d → d)` that multiply the token embedding, with its
/// bias.
fn token_half(layout: &Layout) -> Lin {
    Lin {
        n_in: layout.d,
        ..layout.positions
    }
}

/// Per-position probabilities over agents, `[n][k][N]`, in evaluation mode (no dropout).
pub fn probabilities(layout: &Layout, params: &[f32], tokens: &[i64], k: usize) -> Vec<f32> {
    berteam_kernels::dispatch!(probabilities_pass(layout, params, tokens, k))
}

#[inline(always)]
fn probabilities_pass(layout: &Layout, params: &[f32], tokens: &[i64], k: usize) -> Vec<f32> {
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
    berteam_kernels::dispatch!(loss_and_gradient_pass(
        layout,
        params,
        batch,
        denominator,
        dropout,
        grad
    ))
}

#[inline(always)]
fn loss_and_gradient_pass(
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
    // ∂loss/∂logits = c·(softmax − one-hot), c = counts · weight / (count · denominator).
    let mut loss = 0.0f32;
    let mut d_logits = std::mem::take(&mut f.logits);
    for item in 0..n {
        let counted = &batch.masked[item * k..(item + 1) * k];
        let count: f32 = counted.iter().sum();
        let scale = batch.weights[item] / (count * denominator);
        for (j, &counts) in counted.iter().enumerate() {
            let t = item * k + j;
            let row = &mut d_logits[t * agents..(t + 1) * agents];
            let target = batch.targets[t] as usize;
            let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let sum: f32 = row.iter().map(|v| (v - max).exp()).sum();
            let log_sum = max + sum.ln();
            loss += scale * counts * (log_sum - row[target]);
            for (a, v) in row.iter_mut().enumerate() {
                let p = (*v - log_sum).exp();
                *v = scale * counts * (p - if a == target { 1.0 } else { 0.0 });
            }
        }
    }
    backward(layout, params, d_logits, &f, (n, k), grad);
    loss
}

#[inline(always)]
fn backward(
    layout: &Layout,
    params: &[f32],
    d_logits: Vec<f32>,
    f: &Forward,
    (n, k): (usize, usize),
    grad: &mut [f32],
) {
    let (d, heads, rows) = (layout.d, layout.heads, n * k);
    let mut dx =
        linear_back(params, layout.output, &f.top, &d_logits, rows, grad, true).expect("dx");
    layer_norm_back(
        params,
        layout.decoder_norm,
        &f.decoder_norm,
        &mut dx,
        d,
        grad,
    );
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
    appender_back(layout, params, f, dx, k, grad);
    // The context.
    layer_norm_back(
        params,
        layout.encoder_norm,
        &f.encoder_norm,
        &mut d_memory,
        d,
        grad,
    );
    let one = Shape {
        n: 1,
        t: 1,
        d,
        heads,
    };
    let mut dx = d_memory;
    for (l, c) in layout.encoder.iter().zip(&f.encoder).rev() {
        dx = feed_forward_back(
            params,
            (l.ff_inner, l.ff_outer),
            l.norm_2,
            &c.ff,
            dx,
            1,
            grad,
        );
        dx = self_attention_back(params, l.attn, l.norm_1, &c.attn, dx, one, grad);
    }
    let cls2 = layout.embedding + layout.agents * d;
    add(&mut grad[cls2..cls2 + d], &dx);
}

/// Backward of [`appender`] and of the token embedding: the gradient is summed per
/// vocabulary entry and per position first, then goes through each half of the weight.
#[inline(always)]
fn appender_back(
    layout: &Layout,
    params: &[f32],
    f: &Forward,
    mut dy: Vec<f32>,
    k: usize,
    grad: &mut [f32],
) {
    let (d, lin, vocab) = (layout.d, layout.positions, layout.agents + 2);
    apply(&mut dy, &f.positions_drop);
    let (mut by_token, mut by_position) = (vec![0.0f32; vocab * d], vec![0.0f32; k * d]);
    for (r, (row, &t)) in dy.chunks_exact(d).zip(&f.tokens).enumerate() {
        add(&mut by_token[t * d..(t + 1) * d], row);
        add(&mut by_position[(r % k) * d..(r % k + 1) * d], row);
    }
    let table = &params[layout.embedding..layout.embedding + vocab * d];
    let d_table = linear_back(
        params,
        token_half(layout),
        table,
        &by_token,
        vocab,
        grad,
        true,
    );
    add(
        &mut grad[layout.embedding..layout.embedding + vocab * d],
        &d_table.expect("dx"),
    );
    let position_half = &mut grad[lin.w + d * d..lin.w + 2 * d * d];
    let pe = sinusoid(k, d);
    matmul(
        position_half,
        &pe,
        Op::T,
        &by_position,
        Op::N,
        (d, k, d),
        true,
    );
}
