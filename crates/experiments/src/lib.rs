//! # berteam-experiments
//!
//! The paper's experiments, each a library entry point the `berteam` binary drives ("spec §N"
//! refers to `docs/spec/algorithms.md` in the repository):
//!
//! * [`fixed`] — the fixed-policy experiment (Table 1): BERTeam trained from games among the
//!   seven fixed agents, compared with the teams' true strength ([`report`]), with plots
//!   ([`plots`]) and exact resume from checkpoints;
//! * [`train_ppo`](mod@train_ppo) — one PPO agent trained against a fixed team, with a learning curve;
//! * [`coevolution`] — a population of PPO agents trained from the games BERTeam schedules
//!   (Figure 2), with its analysis;
//! * [`comparison`] — the four hybrids of BERTeam or MCAA with coevolution or MAP-Elites on
//!   islands of PPO and DQN agents, and the algorithm Elo (Table 2);
//! * [`population`] — what the two population experiments share: the generation loop,
//!   breeding, behaviour, the fixed teams as a yardstick;
//! * [`member`] — the population's members (PPO, DQN, fixed) and the players they send to
//!   games.

#![warn(missing_docs)]

pub mod coevolution;
pub mod comparison;
pub mod fixed;
pub mod member;
pub mod plots;
pub mod population;
pub mod report;
pub mod stats;
pub mod train_ppo;

pub use fixed::{FixedConfig, FixedError, FixedRun, History, IpwTeam};
pub use report::{
    compare, markdown, true_strength, truth_games, FixedResults, TeamRow, TrueStrength,
};
pub use train_ppo::{
    train_ppo, Outcomes, Teammate, TrainPpoConfig, TrainPpoError, TrainPpoReport, TrainPpoRun,
};
