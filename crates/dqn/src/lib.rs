//! DQN agents for Marine Capture-the-Flag: stable-baselines3's `DQN` with its defaults (Table 2
//! of the paper puts two islands of them in its population; spec `docs/spec/algorithms.md`
//! §5.6, §9.15), on the PPO crate's `f32` MLP kernels with ReLU hidden layers.
//!
//! * [`config`]: every setting with SB3's default, and the training mode: SB3's learning loop
//!   (default) or the research's (one gradient step per game, no target sync, ε restarting in
//!   every game);
//! * [`replay`]: the replay buffer; [`update`]: the gradient step (Huber loss, gradient clip,
//!   Adam) and the target update;
//! * [`agent`]: the learner and the ε-greedy [`mctf::Policy`] actors it hands to games.
//!
//! Differences from SB3, all deliberate: random draws come from per-agent and per-game ChaCha8
//! generators; the transitions of a generation's games reach the learner after the games (as
//! under the research's local collection), so ε and the weights are constant within a game.

#![warn(missing_docs)]

pub mod agent;
pub mod config;
pub mod replay;
pub mod update;

pub use agent::{DqnActor, DqnAgent, DqnError, DqnRecord};
pub use config::{DqnConfig, DqnTraining};
pub use replay::{ReplayBuffer, Transition};
