//! The BERTeam network (spec §1, paper-era semantics of BERTeam commit eb7ac2c).
//!
//! A team of size `k` is a sequence of `k` tokens over a vocabulary of the `N` agents plus
//! `[CLS2]` (id `N`) and `[MASK]` (id `N + 1`); the eb7ac2c `[CLS]` token is never used and
//! is left out. The encoder reads the context — just `[CLS2]` without observations — and the
//! decoder reads the (partly masked) team with its positional encoding; a linear layer and a
//! softmax over the agents give one distribution per position.

mod appender;
mod blocks;
mod decoder;
mod dropout;
mod encoder;

pub use appender::{sinusoid, PositionalAppender, PositionalAppenderConfig};
pub use decoder::{DecoderLayer, DecoderLayerConfig, Memory};
pub use dropout::seed_masks;
pub use encoder::{EncoderLayer, EncoderLayerConfig};

use burn::module::Module;
use burn::nn::{Embedding, EmbeddingConfig, LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

/// Serialises use of burn's process-wide random generator, which initialises weights.
static BACKEND_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs `f` holding burn's global generator, seeded with `seed`: every module built (and
/// initialised) inside gets the same weights whatever other threads do with burn meanwhile,
/// provided they also go through here.
pub fn with_seeded_backend<T>(device: &Device, seed: u64, f: impl FnOnce() -> T) -> T {
    let _guard = BACKEND_RNG
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    device.seed(seed);
    f()
}

/// Architecture of a [`Berteam`] network. Defaults are the experiments' values (spec §1.6);
/// the library defaults of the original are in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BerteamConfig {
    /// Number of agents `N`.
    pub num_agents: usize,
    /// Embedding size `d`. Default 128 \[512\].
    pub d_model: usize,
    /// Attention heads. Default 4 \[8\].
    pub n_heads: usize,
    /// Encoder layers. Default 3 \[16\].
    pub encoder_layers: usize,
    /// Decoder layers. Default 3 \[16\].
    pub decoder_layers: usize,
    /// Feed-forward size. Default 512 = 4d.
    pub d_ff: usize,
    /// Dropout everywhere. Default 0.1.
    pub dropout: f64,
}

impl BerteamConfig {
    /// The experiments' architecture for `num_agents` agents.
    pub fn new(num_agents: usize) -> Self {
        Self {
            num_agents,
            d_model: 128,
            n_heads: 4,
            encoder_layers: 3,
            decoder_layers: 3,
            d_ff: 512,
            dropout: 0.1,
        }
    }

    /// Id of the `[CLS2]` token.
    pub fn cls2(&self) -> usize {
        self.num_agents
    }

    /// Id of the `[MASK]` token.
    pub fn mask(&self) -> usize {
        self.num_agents + 1
    }

    /// Checks the sizes.
    pub fn validate(&self) -> Result<(), String> {
        if self.num_agents < 1 {
            return Err("num_agents must be at least 1".into());
        }
        if self.d_model == 0 || self.n_heads == 0 || self.d_model % self.n_heads != 0 {
            return Err(format!(
                "d_model ({}) must be a positive multiple of n_heads ({})",
                self.d_model, self.n_heads
            ));
        }
        if self.d_ff == 0 || self.decoder_layers == 0 {
            return Err("d_ff and decoder_layers must be at least 1".into());
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(format!("dropout must be in [0, 1), got {}", self.dropout));
        }
        Ok(())
    }

    /// Builds the network.
    pub fn init(&self, device: &Device) -> Berteam {
        let d = self.d_model;
        Berteam {
            embedding: EmbeddingConfig::new(self.num_agents + 2, d).init(device),
            encoder: (0..self.encoder_layers)
                .map(|_| {
                    EncoderLayerConfig::new(d, self.n_heads, self.d_ff)
                        .with_dropout(self.dropout)
                        .init(device)
                })
                .collect(),
            encoder_norm: LayerNormConfig::new(d).init(device),
            positions: PositionalAppenderConfig::new(d)
                .with_dropout(self.dropout)
                .init(device),
            decoder: (0..self.decoder_layers)
                .map(|_| {
                    DecoderLayerConfig::new(d, self.n_heads, self.d_ff)
                        .with_dropout(self.dropout)
                        .init(device)
                })
                .collect(),
            decoder_norm: LayerNormConfig::new(d).init(device),
            output: LinearConfig::new(d, self.num_agents).init(device),
            num_agents: self.num_agents,
        }
    }
}

/// The BERTeam encoder–decoder (post-norm, ReLU, final LayerNorms, no causal mask).
#[derive(Module, Debug)]
pub struct Berteam {
    embedding: Embedding,
    encoder: Vec<EncoderLayer>,
    encoder_norm: LayerNorm,
    positions: PositionalAppender,
    decoder: Vec<DecoderLayer>,
    decoder_norm: LayerNorm,
    output: Linear,
    num_agents: usize,
}

impl Berteam {
    /// Number of agents `N`.
    pub fn num_agents(&self) -> usize {
        self.num_agents
    }

    /// The context without observations: the encoded `[CLS2]` token, `[1, 1, d]`, the same for
    /// every sample (computed once per batch; in training, with one dropout draw per batch).
    pub fn empty_context(&self, device: &Device, training: bool) -> Memory {
        let cls2 = Tensor::<2, Int>::from_ints([[self.num_agents as i64]], device);
        Memory::Single(self.encode(self.embedding.forward(cls2), None, training))
    }

    /// Encodes context tokens `[batch, s, d]` (padding mask `[batch, s]`, true = padding).
    pub fn encode(
        &self,
        tokens: Tensor<3>,
        pad: Option<Tensor<2, Bool>>,
        training: bool,
    ) -> Tensor<3> {
        let mut x = tokens;
        for layer in &self.encoder {
            x = layer.forward(x, pad.clone(), training);
        }
        self.encoder_norm.forward(x)
    }

    /// Logits over agents for every team position: teams `[batch, k]` (agent ids or `[MASK]`)
    /// → `[batch, k, N]`. `training` switches every dropout on (on an autodiff device).
    pub fn logits(&self, teams: Tensor<2, Int>, memory: &Memory, training: bool) -> Tensor<3> {
        let mut x = self
            .positions
            .forward(self.embedding.forward(teams), training);
        for layer in &self.decoder {
            x = layer.forward(x, memory, training);
        }
        self.output.forward(self.decoder_norm.forward(x))
    }

    /// Per-position distributions over agents (softmax of [`logits`](Self::logits)).
    pub fn probabilities(&self, teams: Tensor<2, Int>, memory: &Memory) -> Tensor<3> {
        burn::tensor::activation::softmax(self.logits(teams, memory, false), 2)
    }
}
