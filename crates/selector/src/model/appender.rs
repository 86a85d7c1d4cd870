//! The team positional encoding used by every BERTeam experiment: a sinusoid appended to the
//! token embedding, then `Linear(2d → d)` and dropout (`PositionalAppender`, spec §1.3).

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};

use super::dropout::Masks;
use burn::prelude::*;

/// Configuration of a [`PositionalAppender`].
#[derive(Config, Debug)]
pub struct PositionalAppenderConfig {
    /// Embedding size `d`.
    pub d_model: usize,
    /// Dropout after the projection. Default 0.1.
    #[config(default = 0.1)]
    pub dropout: f64,
}

/// Appends the `d`-dimensional sinusoid of each position to its embedding and projects back
/// to `d`. Input and output: `[batch, positions, d]`.
#[derive(Module, Debug)]
pub struct PositionalAppender {
    projection: Linear,
    dropout: f64,
    d_model: usize,
}

impl PositionalAppenderConfig {
    /// Builds the module.
    pub fn init(&self, device: &Device) -> PositionalAppender {
        PositionalAppender {
            projection: LinearConfig::new(2 * self.d_model, self.d_model).init(device),
            dropout: self.dropout,
            d_model: self.d_model,
        }
    }
}

/// The classic sinusoid: `sin(p·ω_i)` on even dimensions, `cos(p·ω_i)` on odd ones, with
/// `ω_i = 10000^(−2i/d)`. Shape `[positions, d]`, row-major.
pub fn sinusoid(positions: usize, d: usize) -> Vec<f32> {
    let mut pe = vec![0.0f32; positions * d];
    for p in 0..positions {
        for i in 0..d.div_ceil(2) {
            let omega = (-(2.0 * i as f64) * (10000f64).ln() / d as f64).exp();
            let angle = p as f64 * omega;
            pe[p * d + 2 * i] = angle.sin() as f32;
            if 2 * i + 1 < d {
                pe[p * d + 2 * i + 1] = angle.cos() as f32;
            }
        }
    }
    pe
}

impl PositionalAppender {
    /// `[batch, t, d]` → `[batch, t, d]`; dropout when training (`masks` given).
    pub fn forward(&self, x: Tensor<3>, masks: Option<&Masks>) -> Tensor<3> {
        let [batch, t, d] = x.dims();
        let device = x.device();
        let pe = Tensor::<1>::from_floats(sinusoid(t, d).as_slice(), &device)
            .reshape([1, t, d])
            .expand([batch, t, d]);
        let x = Tensor::cat(vec![x, pe], 2);
        super::dropout::dropout(self.projection.forward(x), self.dropout, masks)
    }

    /// Embedding size.
    pub fn d_model(&self) -> usize {
        self.d_model
    }
}
