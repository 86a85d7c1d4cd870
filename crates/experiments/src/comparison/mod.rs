//! The paper's Table 2 (the research's `comparison_experiment.py` and
//! `comparision_pair_tests.py`, spec `docs/spec/algorithms.md` §6, §7.3): four hybrids of a team
//! selector (BERTeam or MCAA's mainland) and a breeder (coevolution's fitness rule or the
//! research's "MAP-Elites"), each evolving 4 islands × 15 learners (PPO `[64,64]`, PPO `[96,96]`,
//! DQN `[64,64]`, DQN `[96,96]`), then rated against each other and the fixed teams.
//!
//! One generation ([`ComparisonRun::step_generation`]):
//!
//! 1. **Teams** — BERTeam runs: 16 games, each with two distinct captains drawn uniformly and
//!    a team built around each by the noisy BERTeam (half-life 400); MCAA runs: both teams of
//!    each game drawn from the mainland (no captains, no noise). Team 0 is blue.
//! 2. **Games** in parallel on the generation's starting weights; every learner records its
//!    own `custom_rew2` transitions.
//! 3. **In game order** — fitness: captain Elo (K 32, BERTeam runs) or every member's
//!    `f ← 0.01·outcome + 0.99·f` from 0.5 (MCAA runs); then both teams into the selector's
//!    buffer (BERTeam keeps winners; MCAA counts the islands of members of teams that won).
//!    Then every learner takes in its records (PPO: an update per 2048 transitions; DQN: as its
//!    training mode says).
//! 4. **Breeding** — islands visited in random order until `clone_replacements` clones are
//!    made; clones only within an island. The fitness breeder is coevolution's rule (§5.5);
//!    the niche-protected breeder first measures the behaviour of every agent that played or
//!    was cloned since its last measurement (only on islands with an agent old enough to be
//!    replaced), then protects agents alone in their niche and weighs targets by comparative
//!    fitness ([`niche`]); the grid-archive breeder keeps each behaviour cell's fittest agent
//!    and clones only those. Targets ∝ softmax(−Elo) or `1 − f`, sources ∝ softmax(Elo) or `f`;
//!    elite 1, protect 500 by default. A clone takes its source's fitness and behaviour. Elo is
//!    re-centred; everyone ages by one.
//! 5. **The team selector's update** every `train_freq` (10) generations.
//!
//! Choices where the research is ambiguous or buggy: the DQN islands learn with SB3's loop by
//! default (the research's untrained-target DQN is `DqnTraining::Research`, §9.15); BERTeam's
//! buffer gets no observation-carrying copies (as in the coevolution module); a clone does not
//! get the replaced agent's buffer; an agent never measured counts as aggression 1.0 (it
//! cannot be replaced before it is measured anyway: measuring precedes the first possible
//! replacement); the algorithm Elo is a maximum-likelihood fit with bootstrap intervals
//! ([`algorithm_elo`]).
//!
//! Determinism: as in the coevolution module, every draw of generation `g` comes from
//! generators derived from the run's seed and `g`, each game's from its own, and every
//! learner's from its own saved generator; results do not depend on the thread count, and a
//! resumed run equals an uninterrupted one.

pub mod algorithm_elo;
pub mod checkpoint;
pub mod config;
pub mod niche;
pub mod report;
pub mod run;

use thiserror::Error;

pub use algorithm_elo::{evaluate, AlgorithmElo, EvalConfig};
pub use config::{
    research_islands, AgentKind, Algorithm, BreederKind, ComparisonConfig, IslandConfig,
    NicheConfig, SelectorKind,
};
pub use run::{ComparisonRun, ComparisonStats, Fitness, Selector};

/// Why a comparison run stopped.
#[derive(Debug, Error)]
pub enum ComparisonError {
    /// Invalid settings.
    #[error("comparison: {0}")]
    Config(String),
    /// A learner, a game, a team selector, the generation loop, the behaviour games or the
    /// fixed teams' yardstick failed.
    #[error(transparent)]
    Population(#[from] crate::population::PopulationError),
    /// A checkpoint could not be used.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

crate::population::population_errors!(ComparisonError);

/// One seed's part of Table 2: the algorithm Elo of `runs` (played on generators derived from
/// `seed`) and each run's summary (timings, decisive training games).
pub fn evaluate_seed(
    runs: &[ComparisonRun],
    eval: &EvalConfig,
    seed: u64,
    on_game: &(dyn Fn() + Sync),
) -> Result<(AlgorithmElo, Vec<report::RunSummary>), ComparisonError> {
    let refs: Vec<&ComparisonRun> = runs.iter().collect();
    let result = evaluate(&refs, eval, berteam_arena::Seed(seed).derive(30), on_game)?;
    let summaries = runs
        .iter()
        .map(|r| report::summarize(r.history(), r.config().team_training.train_freq))
        .collect();
    Ok((result, summaries))
}

/// Runs one algorithm's config to its `generations` in memory (a sweep's training task; no
/// checkpoints or progress, which `berteam compare` adds).
pub fn train(config: &ComparisonConfig) -> Result<ComparisonRun, ComparisonError> {
    let mut run = ComparisonRun::new(config.clone())?;
    while !run.finished() {
        run.step_generation(&|| {})?;
    }
    Ok(run)
}

/// Table 2 of one seed from its trained runs (one per algorithm, in order): the algorithm Elo
/// on generators derived from `seed`, and each run's summary.
pub fn table_of_runs(
    runs: &[ComparisonRun],
    eval: &EvalConfig,
    seed: u64,
) -> Result<report::Table2, ComparisonError> {
    if runs.is_empty() {
        return Err(ComparisonError::Config("no algorithm to run".into()));
    }
    let (result, summaries) = evaluate_seed(runs, eval, seed, &|| {})?;
    let algorithms: Vec<Algorithm> = runs.iter().map(|r| r.config().algorithm).collect();
    let generations = runs.iter().map(|r| r.generation()).min().unwrap_or(0);
    Ok(report::table2(
        &algorithms,
        generations,
        &[seed],
        vec![result],
        &[summaries],
        runs[0].config().dqn.training,
    )
    .with_setup(runs[0].config()))
}

/// Runs every config (one seed's algorithms, each to its `generations`) in memory, then the
/// algorithm Elo, and builds Table 2: [`train`] for each, then [`table_of_runs`].
pub fn run_in_memory(
    configs: &[ComparisonConfig],
    eval: &EvalConfig,
    seed: u64,
) -> Result<report::Table2, ComparisonError> {
    let runs = configs.iter().map(train).collect::<Result<Vec<_>, _>>()?;
    table_of_runs(&runs, eval, seed)
}
