//! PPO agents for Marine Capture-the-Flag, equivalent to stable-baselines3's `PPO` with its
//! defaults as the BERTeam research uses them (spec `docs/spec/algorithms.md` §5.6), fast enough for a
//! population of 50.
//!
//! * [`mlp`] (from `berteam-kernels`, shared with DQN): the networks' forward and backward
//!   passes, hand-written in `f32` on its matrix products (batched) and a vectorised
//!   matrix–vector loop (one sample); Adam (`AdamState`) and gradient clipping live there too;
//! * [`init`]: SB3's orthogonal initialisation;
//! * [`rollout`]: the rollout buffer and GAE; [`ppo`]: the update;
//! * [`agent`]: the learner and the [`mctf::Policy`] actors it hands to games;
//! * [`reference`](mod@reference): the same network and loss in `burn`, to test the kernels against and to
//!   measure them by.
//!
//! Differences from SB3, all deliberate: random draws come from per-agent and per-game ChaCha8
//! generators, not NumPy/PyTorch; the buffer boundary bootstraps from the real next
//! observation; the hidden-layer `tanh` is a vectorised one (absolute error < 3e-7).

#![warn(missing_docs)]

pub mod actor_critic;
pub mod agent;
pub mod init;
pub mod ppo;
pub mod reference;
pub mod rollout;

pub use actor_critic::{ActOutput, ActorCritic, NetConfig, Scratch};
pub use agent::{EpisodeRecord, PpoActor, PpoAgent, PpoError};
pub use berteam_kernels::adam::{AdamConfig, AdamState};
pub use berteam_kernels::{mlp, tanh};
pub use ppo::{update, Potential, PpoConfig, UpdateStats};
pub use rollout::{BufferEnd, RolloutBuffer, Step};
