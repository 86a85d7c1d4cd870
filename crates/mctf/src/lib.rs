//! # mctf — Marine Capture-the-Flag
//!
//! A headless port of the Pyquaticus simulator at commit 847b53b, as configured by the
//! BERTeam research (2v2 in a 200 × 100 m field), reproducing the reference step for step —
//! its quirks included — together with its fixed-policy agents.
//!
//! * [`CtfEnv`]: PettingZoo-style `reset` / `step` with per-agent observations (45 values for
//!   2v2, normalised), rewards (`custom_rew2`, `sparse`), `terminated` / `truncated`.
//! * [`FixedAgent`]: the seven research agents (attacker / defender × easy / medium / hard,
//!   random), indices 0–6.
//! * [`play_game`]: one game between two teams of [`Policy`] objects.
//!
//! ```
//! use mctf::{play_game, CtfConfig, FixedAgent, GameOptions, GameRng, Policy};
//! use rand::SeedableRng;
//!
//! let cfg = CtfConfig::default();
//! let mut players: Vec<_> = [2, 5, 2, 2].map(|i| FixedAgent::from_index(i).unwrap().policy(&cfg)).into();
//! let mut refs: Vec<&mut dyn Policy> = players.iter_mut().map(|p| p as &mut dyn Policy).collect();
//! let result = play_game(&cfg, &mut refs, &mut GameRng::seed_from_u64(0), GameOptions::default()).unwrap();
//! assert!(result.steps <= 420);
//! ```
//!
//! The specification is `docs/spec/marine-ctf.md` in the repository; section numbers in comments refer to it.

#![warn(missing_docs)]

pub mod action;
pub mod config;
pub mod dynamics;
pub mod env;
pub mod field;
pub mod game;
pub mod geometry;
pub mod heuristics;
mod keepout;
pub mod observation;
pub mod policy;
pub mod render;
pub mod reward;
pub mod score;
pub mod team;
pub mod trajectory;

pub use action::{Action, NUM_ACTIONS};
pub use config::{ConfigError, CtfConfig};
pub use env::{CtfEnv, Flag, Status, StepError};
pub use game::{play_game, GameError, GameOptions, GameResult, ObservationRecord};
pub use heuristics::{Difficulty, FixedAgent, FixedPolicy};
pub use policy::{Decision, Feedback, GameRng, Policy};
pub use reward::RewardFn;
pub use score::Score;
pub use team::{PlayerId, Team};
pub use trajectory::{PlayerState, Snapshot, Trajectory};
