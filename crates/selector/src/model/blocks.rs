//! Forward passes of the transformer blocks on the weights of burn's `MultiHeadAttention` and
//! `PositionWiseFeedForward`: the same arithmetic as burn's own `forward`, but every dropout
//! draws from the training step's mask generator ([`super::dropout`]).

use burn::nn::attention::MultiHeadAttention;
use burn::nn::transformer::PositionWiseFeedForward;
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::{relu, softmax};

use super::dropout::{dropout, Masks};

/// Multi-head attention of `query` `[batch, t, d]` over `keys` `[batch, s, d]` (keys and values
/// are the same tensor here), `pad` `[batch, s]` marking padded keys; dropout `p` on the
/// attention weights when training (`masks` given).
pub fn attention(
    mha: &MultiHeadAttention,
    query: Tensor<3>,
    keys: Tensor<3>,
    pad: Option<Tensor<2, Bool>>,
    p: f64,
    masks: Option<&Masks>,
) -> Tensor<3> {
    let [batch, t, d] = query.dims();
    let [_, s, _] = keys.dims();
    let (h, d_k) = (mha.n_heads, mha.d_k);
    let heads = |x: Tensor<3>, len: usize, linear: &Linear| {
        linear
            .forward(x)
            .reshape([batch, len, h, d_k])
            .swap_dims(1, 2)
    };
    let q = heads(query, t, &mha.query);
    let k = heads(keys.clone(), s, &mha.key);
    let v = heads(keys, s, &mha.value);
    let mut scores = q.matmul(k.transpose()).div_scalar((d_k as f32).sqrt());
    if let Some(pad) = pad {
        scores = scores.mask_fill(pad.reshape([batch, 1, 1, s]), mha.min_float);
    }
    let weights = dropout(softmax(scores, 3), p, masks);
    let context = weights.matmul(v).swap_dims(1, 2).reshape([batch, t, d]);
    mha.output.forward(context)
}

/// `Linear(d → d_ff)`, ReLU, dropout `p` when training, `Linear(d_ff → d)`.
pub fn feed_forward(
    pwff: &PositionWiseFeedForward,
    x: Tensor<3>,
    p: f64,
    masks: Option<&Masks>,
) -> Tensor<3> {
    let inner = relu(pwff.linear_inner.forward(x));
    pwff.linear_outer.forward(dropout(inner, p, masks))
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::attention::{MhaInput, MultiHeadAttentionConfig};
    use burn::nn::transformer::PositionWiseFeedForwardConfig;
    use burn::tensor::Distribution;

    #[test]
    fn blocks_equal_burns_own_forward() {
        let device = Device::flex();
        let tol = burn::tensor::Tolerance::absolute(1e-5);
        // Every use of burn's global generator goes through the lock (see `with_seeded_backend`).
        let (mha, pwff, x, m) = super::super::with_seeded_backend(&device, 3, || {
            (
                MultiHeadAttentionConfig::new(16, 4).init(&device),
                PositionWiseFeedForwardConfig::new(16, 32)
                    .with_activation(burn::nn::activation::ActivationConfig::Relu)
                    .init(&device),
                Tensor::<3>::random([5, 3, 16], Distribution::Normal(0.0, 1.0), &device),
                Tensor::<3>::random([5, 4, 16], Distribution::Normal(0.0, 1.0), &device),
            )
        });
        let pad = Tensor::<2, Bool>::from_data(
            [
                [false, false, true, true],
                [false; 4],
                [false, true, true, true],
                [false; 4],
                [false; 4],
            ],
            &device,
        );
        let ours = attention(&mha, x.clone(), m.clone(), Some(pad.clone()), 0.1, None);
        let burns = mha
            .forward(MhaInput::new(x.clone(), m.clone(), m).mask_pad(pad))
            .context;
        ours.into_data()
            .assert_approx_eq::<f32>(&burns.into_data(), tol);
        let ours = attention(&mha, x.clone(), x.clone(), None, 0.1, None);
        let burns = mha.forward(MhaInput::self_attn(x.clone())).context;
        ours.into_data()
            .assert_approx_eq::<f32>(&burns.into_data(), tol);
        let ours = feed_forward(&pwff, x.clone(), 0.1, None);
        ours.into_data()
            .assert_approx_eq::<f32>(&pwff.forward(x).into_data(), tol);
    }
}
