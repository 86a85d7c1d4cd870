//! What Figure 2's coevolution and Table 2's comparison share: one generation loop
//! (`engine`), breeding ([`breeding`]), BERTeam's training settings ([`team_training`]),
//! behaviour ([`behaviour`]) and the fixed teams as a yardstick ([`fixed_teams`], rated on
//! either [`scoring`] scale).
//!
//! The experiments differ only in their rules (how teams are drawn, what fitness is, how
//! they breed, what they measure along the way); `coevolution` and `comparison` each state
//! theirs and implement the engine's `Rules` (crate-private: the engine's contract with the
//! two experiments, not an extension point).

pub mod behaviour;
pub mod breeding;
pub(crate) mod engine;
pub mod fixed_teams;
pub mod scoring;
pub mod team_training;

use thiserror::Error;

pub use breeding::BreedingConfig;
pub use scoring::Scoring;
pub use team_training::TeamTrainingConfig;

/// Checks captain-Elo steps (classic points per game): finite and not negative.
pub(crate) fn check_elo_steps(steps: &[f64]) -> Result<(), String> {
    if steps.iter().all(|k| k.is_finite() && *k >= 0.0) {
        Ok(())
    } else {
        Err(format!(
            "the Elo steps must be finite and not negative, got {steps:?}"
        ))
    }
}

/// The largest population accepted (each PPO agent holds its own networks and buffer).
pub const MAX_POPULATION: usize = 10_000;

/// Why a population's generation, measurement or yardstick failed.
#[derive(Debug, Error)]
pub enum PopulationError {
    /// A learner failed.
    #[error(transparent)]
    Member(#[from] crate::member::MemberError),
    /// A game could not be played.
    #[error(transparent)]
    Game(#[from] mctf::GameError),
    /// The team selector failed.
    #[error(transparent)]
    Selector(#[from] berteam_selector::SelectorError),
    /// The fixed teams' tournament could not be rated.
    #[error("fixed teams' tournament: {0}")]
    Tournament(String),
    /// A network or loss produced a non-finite value; the last checkpoint is the last good
    /// state.
    #[error("generation {generation}: {what} became non-finite (NaN or infinity); the run stops here, and any checkpoint already written is intact")]
    NotFinite {
        /// The generation in which it was found.
        generation: usize,
        /// Which network or loss.
        what: String,
    },
}

/// `From` the errors a [`PopulationError`] carries (a learner's, a game's, the team
/// selector's) for an experiment's error with a `Population` variant, so they arrive in one
/// place whether the engine or the experiment's own code raised them.
macro_rules! population_errors {
    ($error:ty) => {
        $crate::population::population_errors!(@from $error, $crate::member::MemberError);
        $crate::population::population_errors!(@from $error, mctf::GameError);
        $crate::population::population_errors!(@from $error, berteam_selector::SelectorError);
    };
    (@from $error:ty, $source:ty) => {
        impl From<$source> for $error {
            fn from(e: $source) -> Self {
                Self::Population(e.into())
            }
        }
    };
}
pub(crate) use population_errors;
