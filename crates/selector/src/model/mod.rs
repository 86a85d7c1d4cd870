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
pub use dropout::Masks;
pub use encoder::{EncoderLayer, EncoderLayerConfig};

use burn::module::Module;
use burn::nn::{
    Embedding, EmbeddingConfig, LayerNorm, LayerNormConfig, Linear, LinearConfig, Lstm, LstmConfig,
};
use burn::tensor::TensorData;

use crate::context::TeamContext;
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
    /// The observation-conditioned input (spec §1.4–1.5): off by default. The experiments
    /// use 45-value observations and 2 LSTM layers.
    #[serde(default)]
    pub observations: Option<ObservationConfig>,
}

/// The observation-conditioned input: an LSTM over each player's observation sequence, whose
/// last output is that player's context token (`LSTEmbedding`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationConfig {
    /// Length of one observation (45 for 2v2 Marine CTF).
    pub obs_dim: usize,
    /// Stacked LSTM layers (hidden size d_model; dropout between layers). Experiments: 2
    /// \[library default 4\].
    pub lstm_layers: usize,
}

/// The most parameters (approximately: weight matrices) a BERTeam network may have: 2^26,
/// fifty times the paper's (about 1.3 million), so that a typo in a width is refused rather
/// than exhausting memory.
pub const MAX_PARAMETERS: u128 = 1 << 26;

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
            observations: None,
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
        if self.d_model == 0 || self.n_heads == 0 || !self.d_model.is_multiple_of(self.n_heads) {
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
        if let Some(o) = &self.observations {
            if o.obs_dim == 0 || o.lstm_layers == 0 {
                return Err("observations: obs_dim and lstm_layers must be at least 1".into());
            }
            if o.obs_dim > 1 << 16 || o.lstm_layers > 64 {
                return Err(
                    "observations: obs_dim is limited to 65536 and lstm_layers to 64".into(),
                );
            }
        }
        // Far beyond the paper's (128, 512, 3 + 3, 4 heads), but small enough not to exhaust
        // memory on construction.
        let limits = [
            ("num_agents", self.num_agents, 100_000),
            ("d_model", self.d_model, 8192),
            ("d_ff", self.d_ff, 32_768),
            ("n_heads", self.n_heads, 256),
            ("encoder_layers", self.encoder_layers, 256),
            ("decoder_layers", self.decoder_layers, 256),
        ];
        for (field, value, limit) in limits {
            if value > limit {
                return Err(format!("{field} {value} is above the limit of {limit}"));
            }
        }
        let params = self.approx_parameters();
        if params > MAX_PARAMETERS {
            return Err(format!(
                "d_model {}, d_ff {}, {} + {} layers and {} agents make about {params} parameters, \
                 more than the limit of {MAX_PARAMETERS}",
                self.d_model, self.d_ff, self.encoder_layers, self.decoder_layers, self.num_agents
            ));
        }
        Ok(())
    }

    /// The weight matrices' parameter count, biases and norms left out: an encoder layer has
    /// 4·d² (attention) + 2·d·d_ff (feed-forward), a decoder layer 8·d² + 2·d·d_ff (self- and
    /// cross-attention), the embeddings and the output layer about 2·(agents + 3)·d.
    fn approx_parameters(&self) -> u128 {
        let (d, ff) = (self.d_model as u128, self.d_ff as u128);
        let enc = self.encoder_layers as u128 * (4 * d * d + 2 * d * ff);
        let dec = self.decoder_layers as u128 * (8 * d * d + 2 * d * ff);
        enc + dec + 2 * (self.num_agents as u128 + 3) * d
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
            lstm: self.observations.map_or_else(Vec::new, |o| {
                (0..o.lstm_layers)
                    .map(|l| {
                        let input = if l == 0 { o.obs_dim } else { d };
                        LstmConfig::new(input, d, true).init(device)
                    })
                    .collect()
            }),
            num_agents: self.num_agents,
            dropout: self.dropout,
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
    lstm: Vec<Lstm>,
    num_agents: usize,
    dropout: f64,
}

impl Berteam {
    /// Number of agents `N`.
    pub fn num_agents(&self) -> usize {
        self.num_agents
    }

    /// The context without observations: the encoded `[CLS2]` token, `[1, 1, d]`, the same for
    /// every sample (computed once per batch; in training, with one dropout draw per batch).
    pub fn empty_context(&self, device: &Device, masks: Option<&Masks>) -> Memory {
        let cls2 = Tensor::<2, Int>::from_ints([[self.num_agents as i64]], device);
        Memory::Single(self.encode(self.embedding.forward(cls2), None, masks))
    }

    /// Encodes context tokens `[batch, s, d]` (padding mask `[batch, s]`, true = padding).
    pub fn encode(
        &self,
        tokens: Tensor<3>,
        pad: Option<Tensor<2, Bool>>,
        masks: Option<&Masks>,
    ) -> Tensor<3> {
        let mut x = tokens;
        for layer in &self.encoder {
            x = layer.forward(x, pad.clone(), masks);
        }
        self.encoder_norm.forward(x)
    }

    /// The context of each sample: `[CLS2]` plus one token per player of its observation
    /// context (none for a sample without one), encoded. All `None` gives the shared
    /// single-token context of [`empty_context`](Self::empty_context). Errors if a context does
    /// not fit the model.
    pub fn contexts(
        &self,
        contexts: &[Option<&TeamContext>],
        device: &Device,
        masks: Option<&Masks>,
    ) -> Result<Memory, String> {
        if contexts.iter().all(Option::is_none) {
            return Ok(self.empty_context(device, masks));
        }
        let obs_dim = match self.lstm.first() {
            Some(l) => l.input_gate.input_transform.weight.shape().dims::<2>()[0],
            None => return Err("this model was built without the observation input".into()),
        };
        let players: Vec<&[f32]> = contexts
            .iter()
            .flatten()
            .flat_map(|c| c.players.iter().map(Vec::as_slice))
            .collect();
        if contexts.iter().flatten().any(|c| c.obs_dim != obs_dim) {
            return Err(format!(
                "a context's obs_dim differs from the model's {obs_dim}"
            ));
        }
        let player_tokens = self.embed_players(&players, obs_dim, device, masks); // [P, d]
        let d = player_tokens.dims()[1];
        let slots = 1 + contexts
            .iter()
            .map(|c| c.map_or(0, |c| c.players.len()))
            .max()
            .unwrap_or(0);
        // Rows of a table: 0 = [CLS2], 1 = padding (zeros), 2 + p = player p's token.
        let cls2 = self
            .embedding
            .forward(Tensor::<2, Int>::from_ints(
                [[self.num_agents as i64]],
                device,
            ))
            .reshape([1, d]);
        let table = Tensor::cat(vec![cls2, Tensor::zeros([1, d], device), player_tokens], 0);
        let (mut index, mut pad, mut next) = (Vec::new(), Vec::new(), 2i64);
        for c in contexts {
            let n = c.map_or(0, |c| c.players.len());
            for slot in 0..slots {
                let (row, padded) = match slot {
                    0 => (0, false),
                    s if s <= n => (next + s as i64 - 1, false),
                    _ => (1, true),
                };
                index.push(row);
                pad.push(padded);
            }
            next += n as i64;
        }
        let b = contexts.len();
        let index = Tensor::<1, Int>::from_data(TensorData::new(index, [b * slots]), device);
        let tokens = table.select(0, index).reshape([b, slots, d]);
        let pad = Tensor::<2, Bool>::from_data(TensorData::new(pad, [b, slots]), device);
        Ok(Memory::Tokens(
            self.encode(tokens, Some(pad.clone()), masks),
            pad,
        ))
    }

    /// Each sequence through the stacked LSTM (dropout between layers in training); its token
    /// is the top layer's output at its last step: `[players, d]`.
    fn embed_players(
        &self,
        players: &[&[f32]],
        obs_dim: usize,
        device: &Device,
        masks: Option<&Masks>,
    ) -> Tensor<2> {
        let steps: Vec<usize> = players.iter().map(|p| p.len() / obs_dim).collect();
        let t_max = steps.iter().copied().max().unwrap_or(1);
        // Zero-padded after each sequence's end: the LSTM is causal, so the output at the last
        // real step does not see the padding.
        let mut flat = vec![0.0f32; players.len() * t_max * obs_dim];
        for (i, p) in players.iter().enumerate() {
            flat[i * t_max * obs_dim..i * t_max * obs_dim + p.len()].copy_from_slice(p);
        }
        let mut x = Tensor::<3>::from_data(
            TensorData::new(flat, [players.len(), t_max, obs_dim]),
            device,
        );
        for (l, lstm) in self.lstm.iter().enumerate() {
            if l > 0 {
                x = dropout::dropout(x, self.dropout, masks);
            }
            x = lstm.forward(x, None).0;
        }
        let d = x.dims()[2];
        let last: Vec<i64> = steps.iter().map(|&s| (s - 1) as i64).collect();
        let last = Tensor::<1, Int>::from_data(TensorData::new(last, [players.len()]), device)
            .reshape([players.len(), 1, 1])
            .expand([players.len(), 1, d]);
        x.gather(1, last).reshape([players.len(), d])
    }

    /// Logits over agents for every team position: teams `[batch, k]` (agent ids or `[MASK]`)
    /// → `[batch, k, N]`. Dropout applies when training (`masks` given).
    pub fn logits(
        &self,
        teams: Tensor<2, Int>,
        memory: &Memory,
        masks: Option<&Masks>,
    ) -> Tensor<3> {
        let mut x = self.positions.forward(self.embedding.forward(teams), masks);
        for layer in &self.decoder {
            x = layer.forward(x, memory, masks);
        }
        self.output.forward(self.decoder_norm.forward(x))
    }

    /// Per-position distributions over agents (softmax of [`logits`](Self::logits)).
    pub fn probabilities(&self, teams: Tensor<2, Int>, memory: &Memory) -> Tensor<3> {
        burn::tensor::activation::softmax(self.logits(teams, memory, None), 2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn networks_beyond_the_parameter_limit_are_refused_by_their_sizes() {
        let paper = BerteamConfig::new(50);
        assert!(paper.validate().is_ok());
        assert!(paper.approx_parameters() < 2_000_000);
        let huge = BerteamConfig {
            d_model: 8192,
            n_heads: 1,
            d_ff: 32_768,
            ..BerteamConfig::new(7)
        };
        let err = huge.validate().unwrap_err();
        assert!(err.contains("d_model 8192, d_ff 32768"), "{err}");
    }
}
