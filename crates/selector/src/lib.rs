//! # berteam-selector
//!
//! Team selectors for multi-agent adversarial games, behind one [`TeamSelector`] interface:
//!
//! * [`BerteamSelector`] — BERTeam (AAMAS 2025): a transformer encoder–decoder over agent
//!   tokens, trained BERT-style (masked-token prediction) on the teams that won, with
//!   inverse-probability weights, that generates teams by filling masked positions one at a
//!   time in random order. Network in [`model`], training and sampling in [`berteam`], the
//!   replay buffer in [`buffer`].
//! * [`McaaSelector`] — MCAA's mainland (spec §6.1): an island per position from learnt
//!   proportions, then an agent uniformly within it.
//! * [`UniformSelector`] — every member uniformly at random.
//!
//! Exact distributions over ordered and unordered teams are [`TeamDistribution`]s; the
//! experiments' exploration noise is a [`NoiseModel`].
//!
//! "spec §N" in this crate refers to `docs/spec/algorithms.md` in the repository.
//!
//! ## The model ([`model`], spec §1)
//!
//! Vocabulary: the `N` agents, `[CLS2]` (id `N`) and `[MASK]` (id `N + 1`). The encoder reads
//! the context — without observations only `[CLS2]` — and the decoder reads the team, one token
//! per position: token embedding, a sinusoid appended and `Linear(2d → d)` (the
//! "PositionalAppender"), then post-norm decoder layers (self-attention, cross-attention to the
//! encoded context, ReLU feed-forward, each `x = LayerNorm(x + dropout(f(x)))`, no causal mask),
//! a final LayerNorm and `Linear(d → N)`; a softmax over the agents gives each position's
//! distribution.
//!
//! | [`BerteamConfig`] field | default = the paper's experiments | original library default |
//! |---|---|---|
//! | `d_model` | 128 | 512 |
//! | `n_heads` | 4 | 8 |
//! | `encoder_layers` / `decoder_layers` | 3 / 3 | 16 / 16 |
//! | `d_ff` | 512 (4·d) | 4·d |
//! | `dropout` | 0.1 | 0.1 |
//!
//! Without observations the encoder output is one vector for the whole batch, so each decoder
//! layer's cross-attention (weight 1 on the single key) is `W_o(W_v m + b_v) + b_o`: computed
//! once per batch, attention dropout reproduced per sample and head
//! (`TrainConfig::single_token_shortcut`, default on; it saved 12 % of an update on burn, and
//! the native kernels implement only this form).
//!
//! ## The training step ([`BerteamSelector::update`], spec §2.1)
//!
//! An update draws `batch` items from the buffer (with replacement, each with its weight: IPW ×
//! age decay) and takes `⌈batch / minibatch⌉` Adam steps (paper: 1024 in minibatches of 256,
//! 4 steps). Per item: a mask rate drawn uniformly from {0, 1/k, …, 1}, each position masked
//! with that probability, one random position always masked; a masked position shows `[MASK]`
//! (80 %), a random agent (10 %) or the true agent (10 %) (`TrainConfig::replacement`). Loss:
//! the mean cross-entropy over the item's masked positions, times its weight, summed and
//! divided by the minibatch size as the original does (`LossNormalization::SampleCount`; the
//! weights then scale the step size) or by the weights' sum (`WeightSum`). Adam, lr 1e-3
//! (`TrainConfig::learning_rate`), ε 1e-8 (PyTorch's defaults).
//!
//! Each minibatch runs in two halves, side by side on two threads when rayon has them; the
//! summed half-gradients are the minibatch's gradient, summed in a fixed order. Dropout masks
//! come from a generator seeded per half from the selector's generator, so training is
//! reproducible and independent of the thread count.
//!
//! ## Two computations of the same network ([`TrainBackend`])
//!
//! By default ([`TrainBackend::Native`]) a model without the observation input trains and
//! evaluates on the crate's own kernels ([`native`]): the parameters in one flat `f32`
//! vector, hand-written forward and backward passes on `berteam-kernels`' products, Adam
//! with burn's update rule.
//! They compute what the burn model of [`model`] computes — same weights, same dropout masks
//! from the same seed, same loss — in another floating-point order; the tests hold losses,
//! gradients and trained weights to burn's within 1e-4 relative. The observation-conditioned
//! model, the full cross-attention (`single_token_shortcut: false`) and
//! [`TrainBackend::Burn`] run on burn's autodiff, as every result recorded before the native
//! kernels did.

//! ## The replay buffer ([`buffer`], spec §4)
//!
//! | [`BufferConfig`] field | default | paper / experiments |
//! |---|---|---|
//! | `capacity` | 5000 | 5000 |
//! | `min_outcome`, `max_outcome` (kept: `(min, max]`) | 0.5, 1 (wins only) | wins only |
//! | `half_life` (age decay, in later pushes) | none | capacity / 8 = 625 in the fixed-policy run |
//!
//! Inverse-probability weights are the caller's: the fixed-policy experiment uses
//! `min(1/(p·N^k), 13)` with the *exact* probability of the ordered team (not the original's
//! single-path probability); coevolution's optional IPW (`--ipw-cap`) inverts the sampled
//! path's probability, as the original.
//!
//! ## Generation (spec §3)
//!
//! [`TeamSelector::sample`] fills the masked positions one at a time in uniformly random order,
//! each from the network's distribution at that position (eval mode: no dropout), optionally
//! around a captain already placed at a random position, optionally through the experiments'
//! per-agent noise `(1 − t_i)·p_i + t_i/N` renormalised. [`BerteamSelector::exact_distribution`]
//! and the observation-conditioned `sample_given` can also restrict each position to a mask of
//! valid members (the original's `valid_members`, spec §3.4; the experiments never restrict).
//! [`TeamSelector::distribution`] (and [`BerteamSelector::exact_distribution`]) enumerates the same process exactly, batching every
//! partial team of one tree level into one forward pass.
//!
//! ## Deviations from the original, by choice
//!
//! * Inference runs in eval mode (no dropout); the original never switched to it and averaged
//!   30 dropout-noisy evaluations for its tables.
//! * In training, the encoder's dropout over the `[CLS2]` context is drawn once per half
//!   minibatch, not once per sample as the original's one-sample-at-a-time loop does (drawing
//!   it per sample would cost a third more arithmetic); the decoder's dropout is per sample.
//! * The observation-conditioned input (an LSTM over each player's observations, spec §1.4,
//!   `BerteamConfig::observations`) is off by default: the research queries it only in a retry
//!   path that fails at its HEAD, and this project's experiments never do.

#![warn(missing_docs)]

pub mod berteam;
pub mod buffer;
pub mod checkpoint;
pub mod context;
pub mod distribution;
pub mod mcaa;
pub mod model;
pub mod native;
pub mod selector;

pub use berteam::{BerteamSelector, LossNormalization, TrainBackend, TrainConfig};
pub use buffer::{BufferConfig, ReplayBuffer, TrainItem};
pub use context::TeamContext;
pub use distribution::{NoiseModel, TeamDistribution};
pub use mcaa::McaaSelector;
pub use model::{Berteam, BerteamConfig, ObservationConfig};
pub use selector::{
    validate_record, SampledTeam, SelectorError, SelectorRng, TeamSelector, UniformSelector,
    MAX_ENUMERATED_TEAMS,
};
