//! Coevolution with BERTeam (the paper's Figure 2; the research's
//! `pyquaticus_teams_coevolution.py`, spec `docs/spec/algorithms.md` §5): a population of PPO agents,
//! each learning from every game BERTeam puts it in, with captain Elo as fitness and clones of
//! strong agents replacing weak ones.
//!
//! One generation ([`CoevolutionRun::step_generation`]):
//!
//! 1. **Matchmaking** — a random perfect matching of the population: every agent is captain
//!    exactly once, `N/2` games (spec §5.3). BERTeam builds each team around its captain: the
//!    captain's position ∝ `P(captain at j | empty team)`, then the other positions filled one
//!    at a time in random order from the noisy distribution (§3.2), with the per-agent noise
//!    `t_i = 2^(−age_i/400)`, ages in generations since creation or cloning (§3.3).
//! 2. **Games** — all played in parallel on the weights of the generation's start, each on its
//!    own generator; every PPO seat samples its actions and records its own `custom_rew2`
//!    transitions (§5.6). Team 0 is blue.
//! 3. **In game order** — the captain-Elo update (K 32 on the captains' ratings, member K 0 by
//!    default, §5.4) and one BERTeam buffer push per team (kept if it won, §4.1); then every
//!    PPO agent takes in the records of its copies, in game and seat order, running a PPO
//!    update each time its rollout buffer reaches `n_steps`. Agents are independent, so they
//!    absorb in parallel, with exactly the result of the sequential order.
//! 4. **Breeding** ([`breeding`](crate::population::breeding), §5.5): `conservative_breed` —
//!    at most `clone_replacements` clones of strong agents over weak ones, none younger than
//!    `protect_new`, never the elite; a clone copies weights, Adam state and rollout buffer and takes its source's Elo;
//!    then the ratings are re-centred and every agent ages by one; then mutation.
//! 5. **BERTeam update** every `train_freq` generations.
//!
//! Choices where the research is ambiguous or buggy (stated here once):
//!
//! * The BERTeam buffer gets one item per winning team, without the copy carrying the team's
//!   observations that the original also pushes (nothing in this experiment queries BERTeam
//!   with observations; retries, the only place that would, are off and broken in the
//!   original, §5.8 and §9.20). Retries are not implemented.
//! * No inverse-probability weights and no age decay by default (the recorded run predates
//!   both); both are options. With IPW on, the weight inverts the sampled path's probability
//!   including the captain's position, as the original.
//! * A clone's own generator (its minibatch order) is reseeded from the run's seed instead of
//!   repeating its source's stream. Pushing the replaced agent's rollout into its clone
//!   (`update_with_old_buffer`, §9.17) is an option, off by default.
//! * Duplicates are allowed within and across teams; every copy's experience trains the same
//!   agent (§5.3, §9.19). With an odd population one agent, drawn at random, is not captain
//!   that generation.
//! * Two presets ([`Preset`]): `capture`, the default, plays the research tournament's game
//!   (keepout 5, no untag patch) with the timeout terminal and potential-based shaping (the
//!   study in `docs/coevolve/study.md`: the only setting whose populations kept capturing);
//!   `recorded` plays keepout 15 with the untag-radius patch the recorded run assumed
//!   (`CtfConfig::untag_radius_patch`), timeout bootstrapped, no shaping, as this project ran
//!   it before. Fixed defenders take the keepout and catch radius of the game, as the research
//!   constructs them.
//! * DQN members (`dqn_agents`) follow the PPO agents; a clone's source is of its target's
//!   kind. Every clone is logged in `History::clones`.
//! * Fixed-policy members age like everyone (as the original) but are never cloned, cloned
//!   over or mutated.
//!
//! Determinism: every draw of generation `g` comes from generators derived from the run's
//! seed and `g` (matchmaking, team sampling, breeding and the BERTeam update share one, in
//! that order; each game has its own), and each PPO agent's minibatch order from its own
//! saved generator. A run is therefore the same for any thread count, and a run resumed from
//! a checkpoint (written at generation boundaries) ends exactly as an uninterrupted one.

pub mod analysis;
pub mod checkpoint;
pub mod config;
pub mod in_population;
pub mod report;
pub mod run;
pub mod summary;
pub mod timeline;

use thiserror::Error;

pub use crate::member::Member;
pub use analysis::{Analysis, AnalysisConfig, OccurrenceStats};
pub use config::{CoevolutionConfig, Preset};
pub use run::{CloneEvent, CoevolutionRun, GenerationStats, History, Partner, Probe, Snapshot};

/// Why a coevolution run stopped.
#[derive(Debug, Error)]
pub enum CoevolutionError {
    /// Invalid settings.
    #[error("coevolution: {0}")]
    Config(String),
    /// A PPO agent failed.
    #[error(transparent)]
    Ppo(#[from] berteam_ppo::PpoError),
    /// A checkpoint could not be used.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A learner, a game, the team selector, the generation loop, a measurement or the
    /// fixed teams' yardstick failed.
    #[error(transparent)]
    Population(#[from] crate::population::PopulationError),
}

crate::population::population_errors!(CoevolutionError);
