//! A post-norm transformer decoder layer (ReLU, no causal mask) whose cross-attention has a
//! shortcut for a memory of one token.
//!
//! With no observation the encoder sees only `[CLS2]`: the memory is one vector, identical for
//! every sample, and attention over a single key puts weight 1 on it. Cross-attention then
//! returns `W_o · (W_v · m + b_v) + b_o` whatever the query — a constant per layer, computed
//! once per batch instead of per sample and position. Attention dropout (applied to the
//! weight 1) is reproduced exactly: per sample, position and head the value is kept, scaled
//! by `1/(1−p)`, or dropped, as the full computation would do.
//!
//! The attention and feed-forward blocks run the forward passes of [`super::blocks`], so every
//! dropout of a training step draws from the step's mask generator ([`super::dropout`]).

use burn::module::Module;
use burn::nn::activation::ActivationConfig;
use burn::nn::attention::{MultiHeadAttention, MultiHeadAttentionConfig};
use burn::nn::transformer::{PositionWiseFeedForward, PositionWiseFeedForwardConfig};
use burn::nn::{LayerNorm, LayerNormConfig};
use burn::prelude::*;

use super::blocks::{attention, feed_forward};
use super::dropout::{dropout, mask, Masks};

/// The encoder output the decoder attends to.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // built once per batch; boxing would buy nothing
pub enum Memory {
    /// One token shared by the whole batch: `[1, 1, d]`.
    Single(Tensor<3>),
    /// Per-sample tokens `[batch, s, d]` with a padding mask `[batch, s]` (true = padding).
    Tokens(Tensor<3>, Tensor<2, Bool>),
}

impl Memory {
    /// The memory of a batch of one, repeated for `rows` samples.
    pub fn repeat(self, rows: usize) -> Memory {
        match self {
            Memory::Tokens(m, pad) => {
                let [_, s, d] = m.dims();
                Memory::Tokens(m.expand([rows, s, d]), pad.expand([rows, s]))
            }
            single => single,
        }
    }

    /// The same memory as explicit per-sample tokens (no padding): the full attention path.
    pub fn per_sample(self, batch: usize) -> Memory {
        match self {
            Memory::Single(m) => {
                let [_, s, d] = m.dims();
                let device = m.device();
                let no_padding = burn::tensor::TensorData::new(vec![false; batch * s], [batch, s]);
                Memory::Tokens(
                    m.expand([batch, s, d]),
                    Tensor::<2, Bool>::from_data(no_padding, &device),
                )
            }
            tokens => tokens,
        }
    }
}

/// Configuration of a [`DecoderLayer`].
#[derive(Config, Debug)]
pub struct DecoderLayerConfig {
    /// Model size.
    pub d_model: usize,
    /// Attention heads.
    pub n_heads: usize,
    /// Feed-forward size.
    pub d_ff: usize,
    /// Dropout (residuals, attention weights, feed-forward). Default 0.1.
    #[config(default = 0.1)]
    pub dropout: f64,
}

/// Self-attention, cross-attention, feed-forward; each `x = norm(x + dropout(f(x)))`.
#[derive(Module, Debug)]
pub struct DecoderLayer {
    self_attn: MultiHeadAttention,
    cross_attn: MultiHeadAttention,
    pwff: PositionWiseFeedForward,
    norm_1: LayerNorm,
    norm_2: LayerNorm,
    norm_3: LayerNorm,
    dropout: f64,
    n_heads: usize,
}

impl DecoderLayerConfig {
    /// Builds the layer.
    pub fn init(&self, device: &Device) -> DecoderLayer {
        let mha = || MultiHeadAttentionConfig::new(self.d_model, self.n_heads).init(device);
        DecoderLayer {
            self_attn: mha(),
            cross_attn: mha(),
            pwff: PositionWiseFeedForwardConfig::new(self.d_model, self.d_ff)
                .with_activation(ActivationConfig::Relu)
                .init(device),
            norm_1: LayerNormConfig::new(self.d_model).init(device),
            norm_2: LayerNormConfig::new(self.d_model).init(device),
            norm_3: LayerNormConfig::new(self.d_model).init(device),
            dropout: self.dropout,
            n_heads: self.n_heads,
        }
    }
}

impl DecoderLayer {
    /// `x`: `[batch, t, d]` → `[batch, t, d]`; every dropout applies when training (`masks`
    /// given).
    pub fn forward(&self, x: Tensor<3>, memory: &Memory, masks: Option<&Masks>) -> Tensor<3> {
        let p = self.dropout;
        let res = attention(&self.self_attn, x.clone(), x.clone(), None, p, masks);
        let x = self.norm_1.forward(x + dropout(res, p, masks));
        let res = match memory {
            Memory::Single(m) => self.single_token_cross_attention(&x, m, masks),
            Memory::Tokens(m, pad) => attention(
                &self.cross_attn,
                x.clone(),
                m.clone(),
                Some(pad.clone()),
                p,
                masks,
            ),
        };
        let x = self.norm_2.forward(x + dropout(res, p, masks));
        let res = feed_forward(&self.pwff, x.clone(), p, masks);
        self.norm_3.forward(x + dropout(res, p, masks))
    }

    /// Cross-attention over one memory token (see the module docs).
    fn single_token_cross_attention(
        &self,
        x: &Tensor<3>,
        memory: &Tensor<3>,
        masks: Option<&Masks>,
    ) -> Tensor<3> {
        let [batch, t, d] = x.dims();
        let device = x.device();
        let value = self
            .cross_attn
            .value
            .forward(memory.clone())
            .reshape([1, d]); // [1, d]
        let output = &self.cross_attn.output;
        let Some(masks) = masks.filter(|_| self.dropout > 0.0) else {
            return output
                .forward(value.reshape([1, 1, d]))
                .expand([batch, t, d]);
        };
        // Per-head contributions: U[h] = W_o restricted to head h's inputs, applied to v_h.
        let h = self.n_heads;
        let d_k = d / h;
        let block: Vec<f32> = (0..h * d)
            .map(|i| if (i % d) / d_k == i / d { 1.0 } else { 0.0 })
            .collect();
        let block = Tensor::<1>::from_floats(block.as_slice(), &device).reshape([h, d]);
        let per_head = (block * value.expand([h, d])).matmul(output.weight.val()); // [h, d]
        let mut out = mask([batch * t, h], self.dropout, masks, &device).matmul(per_head); // [batch·t, d]
        if let Some(bias) = &output.bias {
            out = out + bias.val().reshape([1, d]);
        }
        out.reshape([batch, t, d])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    #[test]
    fn single_token_shortcut_equals_full_cross_attention() {
        let device = Device::flex();
        // Every use of burn's global generator goes through the lock (see `with_seeded_backend`).
        let (layer, x, m) = super::super::with_seeded_backend(&device, 1, || {
            let layer = DecoderLayerConfig::new(16, 4, 32)
                .with_dropout(0.0)
                .init(&device);
            let x = Tensor::<3>::random([5, 3, 16], Distribution::Normal(0.0, 1.0), &device);
            let m = Tensor::<3>::random([1, 1, 16], Distribution::Normal(0.0, 1.0), &device);
            (layer, x, m)
        });
        let fast = layer.forward(x.clone(), &Memory::Single(m.clone()), None);
        let pad = Tensor::<2, Bool>::from_data([[false]; 5], &device);
        let full = layer.forward(x, &Memory::Tokens(m.expand([5, 1, 16]), pad), None);
        fast.into_data()
            .assert_approx_eq::<f32>(&full.into_data(), burn::tensor::Tolerance::absolute(1e-5));
    }

    #[test]
    fn attention_dropout_shortcut_keeps_the_expected_value() {
        // With dropout, each (sample, head) keeps the value scaled by 1/(1-p) or drops it;
        // averaged over many samples the result is the dropout-free value.
        let device = Device::flex().autodiff();
        let (layer, m) = super::super::with_seeded_backend(&device, 2, || {
            let layer = DecoderLayerConfig::new(8, 2, 16)
                .with_dropout(0.5)
                .init(&device);
            let m = Tensor::<3>::random([1, 1, 8], Distribution::Normal(0.0, 1.0), &device);
            (layer, m)
        });
        let x = Tensor::<3>::zeros([4000, 1, 8], &device);
        let noisy = layer
            .single_token_cross_attention(&x, &m, Some(&Masks::new(3)))
            .mean_dim(0);
        let clean = layer.single_token_cross_attention(&x, &m, None).mean_dim(0);
        noisy
            .into_data()
            .assert_approx_eq::<f32>(&clean.into_data(), burn::tensor::Tolerance::absolute(0.1));
    }
}
