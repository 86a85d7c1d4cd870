//! A multi-layer perceptron with `tanh` (PPO) or ReLU (DQN) hidden layers and a linear output,
//! its forward pass (batched and single-sample) and its backward pass, in plain `f32`.
//!
//! Parameters live in one flat vector, layer by layer: the weight `[n_in][n_out]` (row-major,
//! the transpose of PyTorch's `[out][in]`, the layout of burn's `Linear`), then the bias
//! `[n_out]`. Gradients and optimiser moments use the same layout, so Adam and gradient-norm
//! clipping work on flat slices.

use serde::{Deserialize, Serialize};

use crate::dispatch;
use crate::gemm::{product, product_onto_row};
use crate::matmul::Op;
use crate::tanh::tanh_in_place;

/// Offsets of one layer's parameters in the flat vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerShape {
    /// Inputs.
    pub n_in: usize,
    /// Outputs.
    pub n_out: usize,
    /// Offset of the weight `[n_in][n_out]`.
    pub w: usize,
    /// Offset of the bias `[n_out]`.
    pub b: usize,
}

/// The nonlinearity after every hidden layer.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// `tanh` (SB3's actor-critic policies).
    #[default]
    Tanh,
    /// `max(x, 0)` (SB3's Q-networks).
    Relu,
}

/// An MLP `sizes[0] → sizes[1] → … → sizes[L]`, the activation after every layer but the last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    /// Layer widths, input first.
    pub sizes: Vec<usize>,
    /// All parameters, layer by layer (weight then bias).
    pub params: Vec<f32>,
    /// The hidden layers' nonlinearity (files written before it existed are `tanh`).
    #[serde(default)]
    pub activation: Activation,
}

/// The activations a batched forward pass keeps for the backward pass.
#[derive(Debug, Clone, Default)]
pub struct ForwardCache {
    /// Batch size.
    pub batch: usize,
    /// `acts[0]` is the input `[batch][sizes[0]]`; `acts[l]` the output of layer `l − 1`
    /// (after `tanh` for hidden layers).
    pub acts: Vec<Vec<f32>>,
}

impl ForwardCache {
    /// The network's output `[batch][sizes[L]]`.
    pub fn output(&self) -> &[f32] {
        self.acts.last().map_or(&[], |v| v)
    }
}

/// The most parameters a network built from user settings may have (2^24, 64 MiB of `f32`;
/// its optimiser's moments take twice that again). Far above the paper's networks (about
/// 8,000 parameters), low enough that a typo in a width is refused instead of exhausting
/// memory.
pub const MAX_PARAMETERS: usize = 1 << 24;

/// Checks that an MLP of `sizes` (input first) has at most [`MAX_PARAMETERS`] parameters,
/// naming the sizes when not (`what` names the network).
pub fn check_size(what: &str, sizes: &[usize]) -> Result<(), String> {
    let mut total: u128 = 0;
    for w in sizes.windows(2) {
        total = total.saturating_add((w[0] as u128 + 1) * w[1] as u128);
    }
    if total > MAX_PARAMETERS as u128 {
        return Err(format!(
            "the {what} of widths {sizes:?} has {total} parameters, more than the limit of {MAX_PARAMETERS}"
        ));
    }
    Ok(())
}

impl Mlp {
    /// A `tanh` MLP with every parameter 0.
    pub fn zeros(sizes: &[usize]) -> Self {
        Self::zeros_with(sizes, Activation::Tanh)
    }

    /// An MLP with the given hidden activation and every parameter 0.
    pub fn zeros_with(sizes: &[usize], activation: Activation) -> Self {
        let n = sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum();
        Self {
            sizes: sizes.to_vec(),
            params: vec![0.0; n],
            activation,
        }
    }

    /// Panics unless `params` has exactly the length `sizes` implies (the fields are public;
    /// the passes' products rely on it).
    fn check_params(&self) {
        let n: usize = self.sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum();
        assert!(self.sizes.len() >= 2, "an MLP has at least one layer");
        assert_eq!(
            self.params.len(),
            n,
            "parameters do not match the layer sizes"
        );
    }

    /// Number of layers.
    pub fn layers(&self) -> usize {
        self.sizes.len() - 1
    }

    /// Shape and offsets of layer `l`.
    pub fn layer(&self, l: usize) -> LayerShape {
        let mut off = 0;
        for w in self.sizes.windows(2).take(l) {
            off += w[0] * w[1] + w[1];
        }
        let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
        LayerShape {
            n_in,
            n_out,
            w: off,
            b: off + n_in * n_out,
        }
    }

    /// Output width.
    pub fn n_out(&self) -> usize {
        *self.sizes.last().expect("at least one layer")
    }

    /// Forward pass of one input; `out` receives the output (`scratch` is reused memory).
    pub fn forward_one(&self, x: &[f32], out: &mut Vec<f32>, scratch: &mut Vec<f32>) {
        let layers = self.layers();
        let (mut cur, mut next) = (scratch, out);
        cur.clear();
        cur.extend_from_slice(x);
        for l in 0..layers {
            let s = self.layer(l);
            next.clear();
            next.extend_from_slice(&self.params[s.b..s.b + s.n_out]);
            let w = &self.params[s.w..s.b];
            let act = (l + 1 < layers).then_some(self.activation);
            dispatch!(dense_one(next, cur, w, act));
            std::mem::swap(&mut cur, &mut next);
        }
        // `cur` holds the output; make sure it ends in `out`.
        if layers.is_multiple_of(2) {
            std::mem::swap(cur, next);
        }
    }

    /// Batched forward pass of `x = [batch][sizes[0]]`, keeping what the backward pass needs.
    pub fn forward(&self, x: &[f32], batch: usize, cache: &mut ForwardCache) {
        self.check_params();
        assert_eq!(x.len(), batch * self.sizes[0], "input shape");
        cache.batch = batch;
        cache.acts.resize(self.sizes.len(), Vec::new());
        cache.acts[0].clear();
        cache.acts[0].extend_from_slice(x);
        for l in 0..self.layers() {
            let s = self.layer(l);
            let (before, after) = cache.acts.split_at_mut(l + 1);
            let (input, y) = (&before[l], &mut after[0]);
            // Every value is written below: a resize, not a fill.
            y.resize(batch * s.n_out, 0.0);
            // y[batch][out] = bias + input[batch][in] · W[in][out]
            product_onto_row(
                y,
                &self.params[s.b..s.b + s.n_out],
                input,
                &self.params[s.w..],
                (batch, s.n_in, s.n_out),
            );
            if l + 1 < self.layers() {
                match self.activation {
                    Activation::Tanh => tanh_in_place(y),
                    Activation::Relu => dispatch!(relu(y)),
                }
            }
        }
    }

    /// Backward pass: given `d_out = ∂loss/∂output` `[batch][sizes[L]]` for the batch of
    /// `cache`, writes `∂loss/∂params` into `grad` (same layout as `params`, overwritten).
    /// `d_out` is used as scratch.
    pub fn backward(&self, cache: &ForwardCache, d_out: &mut Vec<f32>, grad: &mut [f32]) {
        let batch = cache.batch;
        self.check_params();
        assert_eq!(grad.len(), self.params.len(), "gradient shape");
        // Checked here so that another network's cache fails with a message.
        assert_eq!(
            cache.acts.len(),
            self.sizes.len(),
            "cache of another network"
        );
        for (l, (act, &width)) in cache.acts.iter().zip(&self.sizes).enumerate() {
            assert_eq!(act.len(), batch * width, "cache activation {l} shape");
        }
        assert_eq!(d_out.len(), batch * self.n_out(), "output-gradient shape");
        let mut d = std::mem::take(d_out);
        let mut d_prev = Vec::new();
        for l in (0..self.layers()).rev() {
            let s = self.layer(l);
            let input = &cache.acts[l];
            // ∂W[in][out] = inputᵀ · d
            product(
                &mut grad[s.w..],
                input,
                Op::T,
                &d,
                Op::N,
                (s.n_in, batch, s.n_out),
                false,
            );
            let db = &mut grad[s.b..s.b + s.n_out];
            db.fill(0.0);
            for row in d.chunks_exact(s.n_out) {
                dispatch!(add_assign(db, row));
            }
            if l == 0 {
                break;
            }
            // ∂input[batch][in] = d · Wᵀ, then through the activation: tanh · (1 − h²),
            // ReLU · [h > 0].
            // Every value is written by the product: a resize, not a fill.
            d_prev.resize(batch * s.n_in, 0.0);
            product(
                &mut d_prev,
                &d,
                Op::N,
                &self.params[s.w..],
                Op::T,
                (batch, s.n_out, s.n_in),
                false,
            );
            match self.activation {
                Activation::Tanh => dispatch!(tanh_grad(&mut d_prev, input)),
                Activation::Relu => dispatch!(relu_grad(&mut d_prev, input)),
            }
            std::mem::swap(&mut d, &mut d_prev);
        }
        *d_out = d;
    }
}

/// `y ← y + x·W`, then the activation of a hidden layer.
#[inline(always)]
fn dense_one(y: &mut [f32], x: &[f32], w: &[f32], activation: Option<Activation>) {
    axpy_rows(y, x, w);
    match activation {
        Some(Activation::Tanh) => crate::tanh::tanh_loop(y),
        Some(Activation::Relu) => relu(y),
        None => {}
    }
}

#[inline(always)]
fn relu(y: &mut [f32]) {
    for v in y {
        *v = v.max(0.0);
    }
}

#[inline(always)]
fn relu_grad(d: &mut [f32], h: &[f32]) {
    for (di, hi) in d.iter_mut().zip(h) {
        if *hi <= 0.0 {
            *di = 0.0;
        }
    }
}

/// `y[o] += Σ_i x[i] · w[i][o]`, accumulated over `i` in order (vectorised across `o`).
///
/// Outputs go in blocks of 64, then one block of the 48, 32 or 16 left, each block's sums
/// held in registers over the whole input; a last single output (17 actions, one value)
/// rides along in the last block's pass, more are summed one by one after it. The chains of
/// a pass are independent, so their additions overlap instead of waiting on each other; each
/// output's sum is the same sequence of operations whatever the blocking.
#[inline(always)]
fn axpy_rows(y: &mut [f32], x: &[f32], w: &[f32]) {
    let n_out = y.len();
    let mut o = 0;
    while o + 64 <= n_out {
        axpy_block::<64, 0>(y, x, w, o);
        o += 64;
    }
    let tail = (n_out - o) % 16;
    let with_one = tail == 1;
    match n_out - o - tail {
        48 => axpy_last::<48>(y, x, w, o, with_one),
        32 => axpy_last::<32>(y, x, w, o, with_one),
        16 => axpy_last::<16>(y, x, w, o, with_one),
        _ => axpy_last::<0>(y, x, w, o, with_one),
    }
    if !with_one {
        for k in n_out - tail..n_out {
            axpy_block::<0, 1>(y, x, w, k);
        }
    }
}

/// The last block of [`axpy_rows`], `B` wide, with the single output after it when `with_one`.
#[inline(always)]
fn axpy_last<const B: usize>(y: &mut [f32], x: &[f32], w: &[f32], o: usize, with_one: bool) {
    if with_one {
        axpy_block::<B, 1>(y, x, w, o);
    } else if B > 0 {
        axpy_block::<B, 0>(y, x, w, o);
    }
}

/// One pass of [`axpy_rows`]: outputs `o..o + B + T` in registers (`w` is
/// `[x.len()][y.len()]`).
#[inline(always)]
fn axpy_block<const B: usize, const T: usize>(y: &mut [f32], x: &[f32], w: &[f32], o: usize) {
    let n_out = y.len();
    let mut acc = [0.0f32; B];
    acc.copy_from_slice(&y[o..o + B]);
    let mut rest = [0.0f32; T];
    rest.copy_from_slice(&y[o + B..o + B + T]);
    for (xi, row) in x.iter().zip(w.chunks_exact(n_out)) {
        let r: &[f32; B] = row[o..o + B].try_into().expect("block inside the row");
        for k in 0..B {
            acc[k] += xi * r[k];
        }
        let t: &[f32; T] = row[o + B..o + B + T]
            .try_into()
            .expect("tail inside the row");
        for k in 0..T {
            rest[k] += xi * t[k];
        }
    }
    y[o..o + B].copy_from_slice(&acc);
    y[o + B..o + B + T].copy_from_slice(&rest);
}

#[inline(always)]
fn add_assign(acc: &mut [f32], row: &[f32]) {
    for (a, r) in acc.iter_mut().zip(row) {
        *a += r;
    }
}

#[inline(always)]
fn tanh_grad(d: &mut [f32], h: &[f32]) {
    for (di, hi) in d.iter_mut().zip(h) {
        *di *= 1.0 - hi * hi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn network_sizes_are_checked_against_the_parameter_limit() {
        assert!(check_size("net", &[45, 64, 64, 17]).is_ok());
        // (4095 + 1) · 4096 = 2^24 exactly is allowed; one more output is not.
        assert!(check_size("net", &[4095, 4096]).is_ok());
        let err = check_size("net", &[4095, 4097]).unwrap_err();
        assert!(err.contains("widths [4095, 4097]"), "{err}");
        assert!(check_size("net", &[usize::MAX, usize::MAX, usize::MAX]).is_err());
    }

    fn net_with(activation: Activation) -> Mlp {
        let mut m = Mlp::zeros_with(&[3, 4, 2], activation);
        // The ReLU net is shifted so no pre-activation sits on the kink at 0 (where the
        // derivative is taken as 0, as PyTorch does, and finite differences see half a slope).
        let shift = if activation == Activation::Relu {
            0.013
        } else {
            0.0
        };
        for (i, p) in m.params.iter_mut().enumerate() {
            *p = ((i * 7919) % 23) as f32 / 23.0 - 0.5 + shift;
        }
        m
    }

    #[test]
    fn batched_and_single_forward_agree() {
        for activation in [Activation::Tanh, Activation::Relu] {
            batched_and_single_agree(net_with(activation));
        }
    }

    fn batched_and_single_agree(m: Mlp) {
        let x = [0.3, -0.2, 0.9, -1.0, 0.5, 0.1];
        let mut cache = ForwardCache::default();
        m.forward(&x, 2, &mut cache);
        for b in 0..2 {
            let (mut y, mut scratch) = (Vec::new(), Vec::new());
            m.forward_one(&x[3 * b..3 * b + 3], &mut y, &mut scratch);
            for (a, c) in y.iter().zip(&cache.output()[2 * b..2 * b + 2]) {
                assert!((a - c).abs() < 1e-6);
            }
        }
    }

    /// `forward_one` sums every output in input order with separate multiplies and adds,
    /// whatever the widths (blocks of 64 / 48 / 32 / 16, one or several outputs left over):
    /// bit for bit the plain loop.
    #[test]
    fn single_forward_is_the_plain_sum_bit_for_bit() {
        for (sizes, activation) in [
            (&[7, 100, 50, 19, 2][..], Activation::Tanh),
            (&[45, 64, 64, 17][..], Activation::Tanh),
            (&[45, 96, 33, 1][..], Activation::Relu),
        ] {
            let mut m = Mlp::zeros_with(sizes, activation);
            for (i, p) in m.params.iter_mut().enumerate() {
                *p = ((i * 7919) % 29) as f32 / 29.0 - 0.5;
            }
            let x: Vec<f32> = (0..sizes[0]).map(|i| (i as f32 * 0.37).sin()).collect();
            let mut want = x.clone();
            for l in 0..m.layers() {
                let s = m.layer(l);
                let w = &m.params[s.w..s.b];
                let mut y = m.params[s.b..s.b + s.n_out].to_vec();
                for (o, y) in y.iter_mut().enumerate() {
                    for (i, xi) in want.iter().enumerate() {
                        *y += xi * w[i * s.n_out + o];
                    }
                }
                if l + 1 < m.layers() {
                    match activation {
                        Activation::Tanh => crate::tanh::tanh_loop(&mut y),
                        Activation::Relu => relu(&mut y),
                    }
                }
                want = y;
            }
            let (mut got, mut scratch) = (Vec::new(), Vec::new());
            m.forward_one(&x, &mut got, &mut scratch);
            let same = want.len() == got.len()
                && want
                    .iter()
                    .zip(&got)
                    .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{sizes:?}: {got:?} against {want:?}");
        }
    }

    #[test]
    fn backward_matches_finite_differences() {
        for (activation, h) in [(Activation::Tanh, 1e-2), (Activation::Relu, 1e-3)] {
            backward_matches_differences(net_with(activation), h);
        }
    }

    fn backward_matches_differences(mut m: Mlp, h: f32) {
        let x = [0.3, -0.2, 0.9, -1.0, 0.5, 0.1];
        // loss = Σ output · c for fixed c.
        let c = [0.7f32, -1.3, 0.2, 0.9];
        let loss = |m: &Mlp| -> f64 {
            let mut cache = ForwardCache::default();
            m.forward(&x, 2, &mut cache);
            cache
                .output()
                .iter()
                .zip(&c)
                .map(|(o, c)| (o * c) as f64)
                .sum()
        };
        let mut cache = ForwardCache::default();
        m.forward(&x, 2, &mut cache);
        let mut d = c.to_vec();
        let mut grad = vec![0.0; m.params.len()];
        m.backward(&cache, &mut d, &mut grad);
        for (i, &g) in grad.iter().enumerate() {
            let p = m.params[i];
            m.params[i] = p + h;
            let up = loss(&m);
            m.params[i] = p - h;
            let down = loss(&m);
            m.params[i] = p;
            let numeric = (up - down) / (2.0 * h as f64);
            assert!(
                (numeric - g as f64).abs() < 2e-3,
                "param {i}: {numeric} vs {g}"
            );
        }
    }
}

#[cfg(test)]
mod shape_checks {
    use super::*;

    #[test]
    #[should_panic(expected = "cache activation 1 shape")]
    fn backward_refuses_a_tampered_cache() {
        let net = Mlp::zeros(&[3, 4, 2]);
        let mut cache = ForwardCache::default();
        net.forward(&[0.0; 6], 2, &mut cache);
        cache.acts[1].truncate(1);
        let mut grad = vec![0.0; net.params.len()];
        net.backward(&cache, &mut vec![0.0; 4], &mut grad);
    }

    #[test]
    #[should_panic(expected = "parameters do not match")]
    fn forward_refuses_short_parameters() {
        let mut net = Mlp::zeros(&[3, 4, 2]);
        net.params.truncate(5);
        net.forward(&[0.0; 3], 1, &mut ForwardCache::default());
    }
}
