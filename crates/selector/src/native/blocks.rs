//! The network's pieces, forward and backward, on flat row-major `f32` slices: linear
//! layers, layer norms, and the three residual sub-layers (self-attention, the single-token
//! cross-attention, feed-forward), each `x ↦ LayerNorm(x + dropout(f(x)))`.
//!
//! A forward pass returns its output and a cache; the backward pass takes the gradient of the
//! output and the cache, adds the parameters' gradients into `grad` (the layout of `params`)
//! and returns the gradient of the input. Dropout masks are drawn in the order of the burn
//! model's forward pass (attention weights, then the residual), so the same seed gives the
//! same masks as [`crate::model`]'s training pass.
//!
//! Everything here is `#[inline(always)]`: [`super::pass`] compiles each whole pass for
//! AVX-512 and AVX2 and picks one at run time, and the pieces are compiled into it.

use super::layout::{Attn, Lin, Norm};
use crate::model::Masks;
use berteam_kernels::{matmul, Op};

/// burn's `LayerNorm` epsilon.
const LN_EPS: f32 = 1e-5;

/// The mask of one dropout site, or `None` outside training or with `p = 0` (nothing drawn,
/// as burn's path draws nothing then).
#[inline(always)]
pub fn draw(masks: Option<&Masks>, p: f64, len: usize) -> Option<Vec<f32>> {
    let masks = masks.filter(|_| p > 0.0)?;
    let mut m = vec![0.0; len];
    masks.fill(p, &mut m);
    Some(m)
}

/// `x ⊙ mask` in place (nothing without a mask).
#[inline(always)]
pub fn apply(x: &mut [f32], mask: &Option<Vec<f32>>) {
    if let Some(m) = mask {
        for (v, m) in x.iter_mut().zip(m) {
            *v *= m;
        }
    }
}

/// `y[rows][n_out] = x[rows][n_in]·W + b`.
#[inline(always)]
pub fn linear(params: &[f32], lin: Lin, x: &[f32], rows: usize) -> Vec<f32> {
    let bias = &params[lin.b..lin.b + lin.n_out];
    let mut y = Vec::with_capacity(rows * lin.n_out);
    for _ in 0..rows {
        y.extend_from_slice(bias);
    }
    let w = &params[lin.w..lin.w + lin.n_in * lin.n_out];
    matmul(
        &mut y,
        x,
        Op::N,
        w,
        Op::N,
        (rows, lin.n_in, lin.n_out),
        true,
    );
    y
}

/// Backward of [`linear`]: `∂W += xᵀ·dy`, `∂b += Σ dy`; returns `dy·Wᵀ` when `want_dx`.
#[inline(always)]
pub fn linear_back(
    params: &[f32],
    lin: Lin,
    x: &[f32],
    dy: &[f32],
    rows: usize,
    grad: &mut [f32],
    want_dx: bool,
) -> Option<Vec<f32>> {
    let (n_in, n_out) = (lin.n_in, lin.n_out);
    let gw = &mut grad[lin.w..lin.w + n_in * n_out];
    matmul(gw, x, Op::T, dy, Op::N, (n_in, rows, n_out), true);
    let gb = &mut grad[lin.b..lin.b + n_out];
    for row in dy.chunks_exact(n_out) {
        for (g, v) in gb.iter_mut().zip(row) {
            *g += v;
        }
    }
    want_dx.then(|| {
        let mut dx = vec![0.0; rows * n_in];
        let w = &params[lin.w..lin.w + n_in * n_out];
        matmul(&mut dx, dy, Op::N, w, Op::T, (rows, n_out, n_in), false);
        dx
    })
}

/// What a layer norm keeps for its backward pass.
#[derive(Debug, Default)]
pub struct LnCache {
    xhat: Vec<f32>,
    rstd: Vec<f32>,
}

/// Layer norm of each row of `x` (`[rows][d]`), in place.
#[inline(always)]
pub fn layer_norm(params: &[f32], norm: Norm, x: &mut [f32], d: usize) -> LnCache {
    let gamma = &params[norm.gamma..norm.gamma + d];
    let beta = &params[norm.beta..norm.beta + d];
    let mut cache = LnCache {
        xhat: Vec::with_capacity(x.len()),
        rstd: Vec::with_capacity(x.len() / d),
    };
    for row in x.chunks_exact_mut(d) {
        let mean = sum(row) / d as f32;
        for v in row.iter_mut() {
            *v -= mean;
        }
        let rstd = 1.0 / (dot(row, row) / d as f32 + LN_EPS).sqrt();
        cache.rstd.push(rstd);
        let start = cache.xhat.len();
        cache.xhat.extend(row.iter().map(|v| v * rstd));
        for ((v, xhat), (g, b)) in row
            .iter_mut()
            .zip(&cache.xhat[start..])
            .zip(gamma.iter().zip(beta))
        {
            *v = xhat * g + b;
        }
    }
    cache
}

/// Backward of [`layer_norm`]: `dy` (`[rows][d]`) becomes the input's gradient, in place.
#[inline(always)]
pub fn layer_norm_back(
    params: &[f32],
    norm: Norm,
    cache: &LnCache,
    dy: &mut [f32],
    d: usize,
    grad: &mut [f32],
) {
    let gamma = &params[norm.gamma..norm.gamma + d];
    for ((row, xhat), rstd) in dy
        .chunks_exact_mut(d)
        .zip(cache.xhat.chunks_exact(d))
        .zip(&cache.rstd)
    {
        debug_assert!(norm.gamma + d <= norm.beta, "gamma lies before beta");
        let (g_gamma, g_beta) = grad.split_at_mut(norm.beta);
        let g_gamma = &mut g_gamma[norm.gamma..norm.gamma + d];
        for ((gg, gb), (dy, x)) in g_gamma
            .iter_mut()
            .zip(&mut g_beta[..d])
            .zip(row.iter().zip(xhat))
        {
            *gg += dy * x;
            *gb += dy;
        }
        for (v, g) in row.iter_mut().zip(gamma) {
            *v *= g;
        }
        let mean_g = sum(row) / d as f32;
        let mean_gx = dot(row, xhat) / d as f32;
        for (v, x) in row.iter_mut().zip(xhat) {
            *v = rstd * (*v - mean_g - x * mean_gx);
        }
    }
}

/// `x + dropout(res)` then the norm, in place in `res`; returns the mask and the norm's cache.
#[inline(always)]
fn residual_norm(
    params: &[f32],
    norm: Norm,
    x: &[f32],
    res: &mut [f32],
    d: usize,
    (masks, p): (Option<&Masks>, f64),
) -> (Option<Vec<f32>>, LnCache) {
    let mask = draw(masks, p, res.len());
    apply(res, &mask);
    for (r, v) in res.iter_mut().zip(x) {
        *r += v;
    }
    let ln = layer_norm(params, norm, res, d);
    (mask, ln)
}

/// What the self-attention sub-layer keeps.
#[derive(Debug, Default)]
pub struct AttnCache {
    x: Vec<f32>,
    qkv: Vec<f32>,
    probs: Vec<f32>,
    drop: Option<Vec<f32>>,
    ctx: Vec<f32>,
    res: Option<Vec<f32>>,
    ln: LnCache,
}

/// Shape of a batch of sequences: `n` sequences of `t` tokens, `d` wide, `heads` heads.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    /// Sequences.
    pub n: usize,
    /// Tokens per sequence.
    pub t: usize,
    /// Model size.
    pub d: usize,
    /// Heads.
    pub heads: usize,
}

impl Shape {
    fn rows(&self) -> usize {
        self.n * self.t
    }

    fn d_k(&self) -> usize {
        self.d / self.heads
    }
}

/// `LayerNorm(x + dropout(SelfAttention(x)))` over `x` `[n][t][d]`, no padding, dropout on
/// the attention weights (`[n][heads][t][t]`) and on the residual.
#[inline(always)]
pub fn self_attention(
    params: &[f32],
    attn: Attn,
    norm: Norm,
    x: Vec<f32>,
    s: Shape,
    dropout: (Option<&Masks>, f64),
) -> (Vec<f32>, AttnCache) {
    let rows = s.rows();
    let (t, d, dk) = (s.t, s.d, s.d_k());
    // Q, K and V in one product: qkv[row] = [q | k | v], 3d wide.
    let qkv = qkv_linear(params, attn, &x, rows);
    let (q_at, k_at) = (
        |r: usize, h: usize| r * 3 * d + h * dk,
        |r: usize, h: usize| r * 3 * d + d + h * dk,
    );
    let scale = (dk as f32).sqrt();
    let mut probs = vec![0.0f32; s.n * s.heads * t * t];
    for (blk, p) in probs.chunks_exact_mut(t * t).enumerate() {
        let (seq, h) = (blk / s.heads, blk % s.heads);
        for i in 0..t {
            let qi = &qkv[q_at(seq * t + i, h)..][..dk];
            let row = &mut p[i * t..(i + 1) * t];
            for (j, r) in row.iter_mut().enumerate() {
                let kj = &qkv[k_at(seq * t + j, h)..][..dk];
                *r = dot(qi, kj) / scale;
            }
            softmax_in_place(row);
        }
    }
    let drop = draw(dropout.0, dropout.1, probs.len());
    let mut weights = probs.clone();
    apply(&mut weights, &drop);
    let mut ctx = vec![0.0f32; rows * d];
    for (blk, w) in weights.chunks_exact(t * t).enumerate() {
        let (seq, h) = (blk / s.heads, blk % s.heads);
        for i in 0..t {
            let out = (seq * t + i) * d + h * dk;
            for j in 0..t {
                let vj = &qkv[(seq * t + j) * 3 * d + 2 * d + h * dk..][..dk];
                axpy(&mut ctx[out..out + dk], w[i * t + j], vj);
            }
        }
    }
    let mut y = linear(params, attn.o, &ctx, rows);
    let (res, ln) = residual_norm(params, norm, &x, &mut y, d, dropout);
    let cache = AttnCache {
        x,
        qkv,
        probs,
        drop,
        ctx,
        res,
        ln,
    };
    (y, cache)
}

/// Backward of [`self_attention`]: `dy` is the output's gradient; returns the input's.
#[inline(always)]
pub fn self_attention_back(
    params: &[f32],
    attn: Attn,
    norm: Norm,
    c: &AttnCache,
    mut dy: Vec<f32>,
    s: Shape,
    grad: &mut [f32],
) -> Vec<f32> {
    let (rows, t, d, dk) = (s.rows(), s.t, s.d, s.d_k());
    layer_norm_back(params, norm, &c.ln, &mut dy, d, grad);
    let mut dx = dy.clone(); // the residual path
    apply(&mut dy, &c.res);
    let dctx = linear_back(params, attn.o, &c.ctx, &dy, rows, grad, true).expect("dx");
    // ∂[q | k | v] per row, 3d wide, as in the forward pass.
    let mut dqkv = vec![0.0f32; rows * 3 * d];
    let scale = (dk as f32).sqrt();
    let mut dw = vec![0.0f32; t * t];
    for (blk, p) in c.probs.chunks_exact(t * t).enumerate() {
        let (seq, h) = (blk / s.heads, blk % s.heads);
        let mask = c.drop.as_ref().map(|m| &m[blk * t * t..(blk + 1) * t * t]);
        let at = |i: usize| (seq * t + i) * d + h * dk;
        let part = |i: usize, which: usize| (seq * t + i) * 3 * d + which * d + h * dk;
        // Weights w = p ⊙ mask; ctx_i = Σ_j w_ij v_j.
        for i in 0..t {
            for j in 0..t {
                let keep = mask.map_or(1.0, |m| m[i * t + j]);
                let w = p[i * t + j] * keep;
                axpy(
                    &mut dqkv[part(j, 2)..part(j, 2) + dk],
                    w,
                    &dctx[at(i)..at(i) + dk],
                );
                let g = dot(
                    &dctx[at(i)..at(i) + dk],
                    &c.qkv[part(j, 2)..part(j, 2) + dk],
                );
                dw[i * t + j] = g * keep;
            }
        }
        // Through the softmax, then the scaled scores q·k / √d_k.
        for i in 0..t {
            let row = &p[i * t..(i + 1) * t];
            let dot_dp: f32 = (0..t).map(|j| dw[i * t + j] * row[j]).sum();
            for j in 0..t {
                let ds = row[j] * (dw[i * t + j] - dot_dp) / scale;
                axpy(
                    &mut dqkv[part(i, 0)..part(i, 0) + dk],
                    ds,
                    &c.qkv[part(j, 1)..part(j, 1) + dk],
                );
                axpy(
                    &mut dqkv[part(j, 1)..part(j, 1) + dk],
                    ds,
                    &c.qkv[part(i, 0)..part(i, 0) + dk],
                );
            }
        }
    }
    let part = qkv_linear_back(params, attn, &c.x, &dqkv, rows, grad);
    add(&mut dx, &part);
    dx
}

/// The three projections' weights side by side, `[d][3d]` (row i: `W_q[i] | W_k[i] | W_v[i]`).
#[inline(always)]
fn qkv_weights(params: &[f32], attn: Attn) -> Vec<f32> {
    let d = attn.q.n_in;
    let mut w = Vec::with_capacity(3 * d * d);
    for i in 0..d {
        for lin in [attn.q, attn.k, attn.v] {
            w.extend_from_slice(&params[lin.w + i * d..lin.w + (i + 1) * d]);
        }
    }
    w
}

/// `[q | k | v]` for each row of `x` `[rows][d]`: `[rows][3d]`.
#[inline(always)]
fn qkv_linear(params: &[f32], attn: Attn, x: &[f32], rows: usize) -> Vec<f32> {
    let d = attn.q.n_in;
    let mut y = Vec::with_capacity(rows * 3 * d);
    for _ in 0..rows {
        for lin in [attn.q, attn.k, attn.v] {
            y.extend_from_slice(&params[lin.b..lin.b + d]);
        }
    }
    let w = qkv_weights(params, attn);
    matmul(&mut y, x, Op::N, &w, Op::N, (rows, d, 3 * d), true);
    y
}

/// Backward of [`qkv_linear`]: adds the three projections' gradients, returns `∂x`.
#[inline(always)]
fn qkv_linear_back(
    params: &[f32],
    attn: Attn,
    x: &[f32],
    dy: &[f32],
    rows: usize,
    grad: &mut [f32],
) -> Vec<f32> {
    let d = attn.q.n_in;
    let mut gw = vec![0.0f32; 3 * d * d];
    matmul(&mut gw, x, Op::T, dy, Op::N, (d, rows, 3 * d), false);
    for (i, row) in gw.chunks_exact(3 * d).enumerate() {
        for (which, lin) in [attn.q, attn.k, attn.v].into_iter().enumerate() {
            add(
                &mut grad[lin.w + i * d..lin.w + (i + 1) * d],
                &row[which * d..(which + 1) * d],
            );
        }
    }
    for row in dy.chunks_exact(3 * d) {
        for (which, lin) in [attn.q, attn.k, attn.v].into_iter().enumerate() {
            add(
                &mut grad[lin.b..lin.b + d],
                &row[which * d..(which + 1) * d],
            );
        }
    }
    let mut dx = vec![0.0f32; rows * d];
    let w = qkv_weights(params, attn);
    matmul(&mut dx, dy, Op::N, &w, Op::T, (rows, 3 * d, d), false);
    dx
}

/// What the feed-forward sub-layer keeps.
#[derive(Debug, Default)]
pub struct FfCache {
    x: Vec<f32>,
    hidden: Vec<f32>,
    drop: Option<Vec<f32>>,
    dropped: Vec<f32>,
    res: Option<Vec<f32>>,
    ln: LnCache,
}

/// `LayerNorm(x + dropout(W₂·dropout(ReLU(W₁·x + b₁)) + b₂))` over `x` `[rows][d]`.
#[inline(always)]
pub fn feed_forward(
    params: &[f32],
    (inner, outer): (Lin, Lin),
    norm: Norm,
    x: Vec<f32>,
    rows: usize,
    dropout: (Option<&Masks>, f64),
) -> (Vec<f32>, FfCache) {
    let mut hidden = linear(params, inner, &x, rows);
    for v in &mut hidden {
        *v = v.max(0.0);
    }
    let drop = draw(dropout.0, dropout.1, hidden.len());
    let mut dropped = hidden.clone();
    apply(&mut dropped, &drop);
    let mut y = linear(params, outer, &dropped, rows);
    let (res, ln) = residual_norm(params, norm, &x, &mut y, inner.n_in, dropout);
    let cache = FfCache {
        x,
        hidden,
        drop,
        dropped,
        res,
        ln,
    };
    (y, cache)
}

/// Backward of [`feed_forward`].
#[inline(always)]
pub fn feed_forward_back(
    params: &[f32],
    (inner, outer): (Lin, Lin),
    norm: Norm,
    c: &FfCache,
    mut dy: Vec<f32>,
    rows: usize,
    grad: &mut [f32],
) -> Vec<f32> {
    layer_norm_back(params, norm, &c.ln, &mut dy, inner.n_in, grad);
    let mut dx = dy.clone();
    apply(&mut dy, &c.res);
    let mut dh = linear_back(params, outer, &c.dropped, &dy, rows, grad, true).expect("dx");
    apply(&mut dh, &c.drop);
    for (g, h) in dh.iter_mut().zip(&c.hidden) {
        *g = if *h > 0.0 { *g } else { 0.0 };
    }
    let part = linear_back(params, inner, &c.x, &dh, rows, grad, true).expect("dx");
    add(&mut dx, &part);
    dx
}

/// What the cross-attention sub-layer keeps.
#[derive(Debug, Default)]
pub struct CrossCache {
    value: Vec<f32>,
    drop: Option<Vec<f32>>,
    res: Option<Vec<f32>>,
    ln: LnCache,
}

/// `LayerNorm(x + dropout(CrossAttention(x, memory)))` for a memory of one token shared by
/// every row: attention over one key has weight 1, so the sub-layer adds
/// `Σ_h mask[row][h] · W_o,h(W_v·m + b_v)_h + b_o` — the per-head terms of the output
/// projection, each kept or dropped with the attention-weight mask `[rows][heads]`.
#[inline(always)]
pub fn cross_attention(
    params: &[f32],
    attn: Attn,
    norm: Norm,
    x: Vec<f32>,
    memory: &[f32],
    s: Shape,
    dropout: (Option<&Masks>, f64),
) -> (Vec<f32>, CrossCache) {
    let (rows, d, dk) = (s.rows(), s.d, s.d_k());
    let value = linear(params, attn.v, memory, 1);
    let per_head = head_terms(params, attn.o, &value, s.heads, dk);
    let drop = draw(dropout.0, dropout.1, rows * s.heads);
    let bias = &params[attn.o.b..attn.o.b + d];
    let mut y = Vec::with_capacity(rows * d);
    for r in 0..rows {
        let start = y.len();
        y.extend_from_slice(bias);
        for h in 0..s.heads {
            let g = drop.as_ref().map_or(1.0, |m| m[r * s.heads + h]);
            axpy(&mut y[start..start + d], g, &per_head[h * d..(h + 1) * d]);
        }
    }
    let (res, ln) = residual_norm(params, norm, &x, &mut y, d, dropout);
    (
        y,
        CrossCache {
            value,
            drop,
            res,
            ln,
        },
    )
}

/// `per_head[h][o] = Σ_{i in head h} value[i] · W_o[i][o]`.
#[inline(always)]
fn head_terms(params: &[f32], o: Lin, value: &[f32], heads: usize, dk: usize) -> Vec<f32> {
    let d = o.n_out;
    let mut per_head = vec![0.0f32; heads * d];
    for (i, &vi) in value.iter().enumerate() {
        let h = i / dk;
        axpy(
            &mut per_head[h * d..(h + 1) * d],
            vi,
            &params[o.w + i * d..o.w + (i + 1) * d],
        );
    }
    per_head
}

/// Backward of [`cross_attention`]: returns the input's gradient and adds the memory's into
/// `d_memory`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn cross_attention_back(
    params: &[f32],
    attn: Attn,
    norm: Norm,
    c: &CrossCache,
    memory: &[f32],
    mut dy: Vec<f32>,
    s: Shape,
    grad: &mut [f32],
    d_memory: &mut [f32],
) -> Vec<f32> {
    let (d, dk) = (s.d, s.d_k());
    layer_norm_back(params, norm, &c.ln, &mut dy, d, grad);
    let dx = dy.clone();
    apply(&mut dy, &c.res);
    // ∂b_o and ∂per_head[h] = Σ_rows mask[row][h] · dy[row].
    let mut d_heads = vec![0.0f32; s.heads * d];
    for (r, row) in dy.chunks_exact(d).enumerate() {
        add(&mut grad[attn.o.b..attn.o.b + d], row);
        for h in 0..s.heads {
            let g = c.drop.as_ref().map_or(1.0, |m| m[r * s.heads + h]);
            axpy(&mut d_heads[h * d..(h + 1) * d], g, row);
        }
    }
    // per_head[h] = Σ_{i in h} value[i] · W_o[i]: ∂W_o[i] += value[i]·∂per_head[h],
    // ∂value[i] = W_o[i]·∂per_head[h].
    let mut d_value = vec![0.0f32; d];
    for (i, &vi) in c.value.iter().enumerate() {
        let dh = &d_heads[(i / dk) * d..(i / dk + 1) * d];
        let row = attn.o.w + i * d;
        axpy(&mut grad[row..row + d], vi, dh);
        d_value[i] = dot(&params[row..row + d], dh);
    }
    let dm = linear_back(params, attn.v, memory, &d_value, 1, grad, true).expect("dx");
    add(d_memory, &dm);
    dx
}

/// Softmax of a row, in place (max subtracted first).
#[inline(always)]
pub fn softmax_in_place(row: &mut [f32]) {
    let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for v in row.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    for v in row.iter_mut() {
        *v /= sum;
    }
}

/// `Σ a_i·b_i`, in eight interleaved partial sums (so the compiler can vectorise it).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// `Σ a_i`, in eight interleaved partial sums.
#[inline(always)]
fn sum(a: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let chunks = a.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().sum();
    for x in chunks {
        for l in 0..8 {
            acc[l] += x[l];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// `y += a·x`.
#[inline(always)]
fn axpy(y: &mut [f32], a: f32, x: &[f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// `y += x`.
#[inline(always)]
pub fn add(y: &mut [f32], x: &[f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += xi;
    }
}
