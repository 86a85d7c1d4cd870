//! # berteam-selector
//!
//! Team selectors for multi-agent adversarial games, behind one [`TeamSelector`] interface:
//!
//! * [`BerteamSelector`] — BERTeam (AAMAS 2025): a transformer encoder–decoder over agent
//!   tokens, trained BERT-style (masked-token prediction) on the teams that won, with
//!   inverse-probability weights, that generates teams by filling masked positions one at a
//!   time in random order. Network in [`model`], training and sampling in [`berteam`], the
//!   replay buffer in [`buffer`].
//! * [`UniformSelector`] — every member uniformly at random.
//!
//! Exact distributions over ordered and unordered teams are [`TeamDistribution`]s; the
//! experiments' exploration noise is a [`NoiseModel`].

#![warn(missing_docs)]

pub mod berteam;
pub mod buffer;
pub mod checkpoint;
pub mod distribution;
pub mod model;
pub mod selector;

pub use berteam::{BerteamSelector, LossNormalization, TrainConfig};
pub use buffer::{BufferConfig, ReplayBuffer};
pub use distribution::{NoiseModel, TeamDistribution};
pub use model::{Berteam, BerteamConfig};
pub use selector::{SampledTeam, SelectorError, SelectorRng, TeamSelector, UniformSelector};
