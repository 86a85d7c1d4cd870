//! A post-norm transformer encoder layer (ReLU): `x = norm₁(x + dropout(attn(x)))`, then
//! `x = norm₂(x + dropout(ff(x)))` — PyTorch's `TransformerEncoderLayer` with `norm_first =
//! False`, as the original uses, with the crate's dropout masks.

use burn::module::Module;
use burn::nn::activation::ActivationConfig;
use burn::nn::attention::{MultiHeadAttention, MultiHeadAttentionConfig};
use burn::nn::transformer::{PositionWiseFeedForward, PositionWiseFeedForwardConfig};
use burn::nn::{LayerNorm, LayerNormConfig};
use burn::prelude::*;

use super::blocks::{attention, feed_forward};
use super::dropout::{dropout, Masks};

/// Configuration of an [`EncoderLayer`].
#[derive(Config, Debug)]
pub struct EncoderLayerConfig {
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

/// Self-attention then feed-forward, each with a residual and a LayerNorm after it.
#[derive(Module, Debug)]
pub struct EncoderLayer {
    self_attn: MultiHeadAttention,
    pwff: PositionWiseFeedForward,
    norm_1: LayerNorm,
    norm_2: LayerNorm,
    dropout: f64,
}

impl EncoderLayerConfig {
    /// Builds the layer.
    pub fn init(&self, device: &Device) -> EncoderLayer {
        EncoderLayer {
            self_attn: MultiHeadAttentionConfig::new(self.d_model, self.n_heads).init(device),
            pwff: PositionWiseFeedForwardConfig::new(self.d_model, self.d_ff)
                .with_activation(ActivationConfig::Relu)
                .init(device),
            norm_1: LayerNormConfig::new(self.d_model).init(device),
            norm_2: LayerNormConfig::new(self.d_model).init(device),
            dropout: self.dropout,
        }
    }
}

impl EncoderLayer {
    /// `x` `[batch, s, d]`, `pad` `[batch, s]` (true = padding) → `[batch, s, d]`.
    pub fn forward(
        &self,
        x: Tensor<3>,
        pad: Option<Tensor<2, Bool>>,
        masks: Option<&Masks>,
    ) -> Tensor<3> {
        let p = self.dropout;
        let res = attention(&self.self_attn, x.clone(), x.clone(), pad, p, masks);
        let x = self.norm_1.forward(x + dropout(res, p, masks));
        let res = feed_forward(&self.pwff, x.clone(), p, masks);
        self.norm_2.forward(x + dropout(res, p, masks))
    }
}
