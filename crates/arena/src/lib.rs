//! # berteam-arena
//!
//! Playing many games reproducibly: seeds split per game ([`Seed`]), rosters of agents
//! ([`Roster`]), round-robin tournaments between teams played in parallel ([`Tournament`]),
//! the one parallel game runner ([`runner`]) and its memo of the fixed agents' deterministic
//! games ([`GameMemo`]), ratings ([`ratings`]: maximum-likelihood
//! Bradley–Terry on the Elo scale, and the online Elo update; [`elo`]: the research's captain
//! Elo). Results never depend on the number of threads.

#![warn(missing_docs)]

pub mod elo;
pub mod memo;
pub mod ratings;
pub mod roster;
pub mod runner;
pub mod seed;
pub mod tournament;

pub use elo::CaptainElo;
pub use memo::GameMemo;
pub use roster::{unordered_teams, FixedRoster, Roster};
pub use runner::{play_round, play_seats};
pub use seed::Seed;
pub use tournament::{play_one, round_robin_games, summarize, GameRecord, TeamSummary, Tournament};
