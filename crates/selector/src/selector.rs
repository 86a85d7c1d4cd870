//! The team-selector interface the rest of the project uses, and the uniform baseline.

use rand::Rng;
use serde::Serialize;
use thiserror::Error;

use crate::distribution::{NoiseModel, TeamDistribution};

/// The generator every random draw of a selector comes from (the run's, split per use).
pub type SelectorRng = rand_chacha::ChaCha8Rng;

/// The most ordered teams (`N^k`) an exact distribution or an analysis enumerates.
pub const MAX_ENUMERATED_TEAMS: f64 = 1e7;

/// Why a selector refused a request.
#[derive(Debug, Error, PartialEq)]
pub enum SelectorError {
    /// The architecture or settings are invalid.
    #[error("selector config: {0}")]
    Config(String),
    /// A team has the wrong size or names an unknown agent.
    #[error("a team has the wrong size or names an agent outside the population")]
    BadTeam,
    /// An empty minibatch.
    #[error("cannot train on an empty minibatch")]
    EmptyBatch,
    /// The number of teams `N^k` is above [`MAX_ENUMERATED_TEAMS`] (or `k` is 0).
    #[error("{num_agents}^{team_size} teams are too many to enumerate (limit {MAX_ENUMERATED_TEAMS:e}; team size must be >= 1)")]
    TooManyTeams {
        /// Agents.
        num_agents: usize,
        /// Team size.
        team_size: usize,
    },
    /// The network's output is not a distribution (NaN): it diverged or was loaded damaged.
    #[error("the network's output is not finite (NaN): it diverged, or its file is damaged")]
    NotFinite,
    /// A checkpoint could not be read or written.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

/// A sampled team and the probability of the path that produced it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledTeam {
    /// Members by position.
    pub members: Vec<usize>,
    /// The position filled first: the required captain's, or the first sampled member's
    /// (whom the fixed-policy experiment makes captain, spec §5.3).
    pub first: usize,
    /// Log-probability of the sampled fill path under the noisy distribution (excluding the
    /// choice of fill order, as the original's "formation probability").
    pub path_log_prob: f64,
    /// The same without noise.
    pub path_log_prob_clean: f64,
}

/// What a team selector does.
pub trait TeamSelector {
    /// Number of agents it chooses from.
    fn num_agents(&self) -> usize;

    /// `count` teams of size `k`, optionally each containing `captain`, under an optional
    /// exploration noise.
    fn sample(
        &mut self,
        count: usize,
        k: usize,
        captain: Option<usize>,
        noise: Option<&NoiseModel>,
        rng: &mut SelectorRng,
    ) -> Result<Vec<SampledTeam>, SelectorError>;

    /// The exact distribution over ordered teams of size `k` (unordered: see
    /// [`TeamDistribution::unordered`]).
    fn distribution(
        &self,
        k: usize,
        noise: Option<&NoiseModel>,
    ) -> Result<TeamDistribution, SelectorError>;

    /// Learns from a game result of `team` (outcome 1 / ½ / 0, weight e.g. inverse
    /// probability). Returns whether it was kept; an empty team, an agent outside the
    /// population, or an outcome outside `[0, 1]` or a weight that is negative or not finite
    /// is refused with [`SelectorError::BadTeam`] / [`SelectorError::Config`].
    fn record(
        &mut self,
        team: Vec<usize>,
        outcome: f64,
        weight: f64,
    ) -> Result<bool, SelectorError>;

    /// One training update from what was recorded; the mean loss if there was anything to
    /// learn from.
    fn update(
        &mut self,
        batch: usize,
        minibatch: usize,
        rng: &mut SelectorRng,
    ) -> Result<Option<f32>, SelectorError>;
}

/// The most teams one call samples.
pub const MAX_TEAMS_PER_CALL: usize = 1 << 20;

/// Refuses a request for more than [`MAX_TEAMS_PER_CALL`] teams.
pub fn check_count(count: usize) -> Result<(), SelectorError> {
    if count > MAX_TEAMS_PER_CALL {
        return Err(SelectorError::Config(format!(
            "{count} teams in one call is above the limit of {MAX_TEAMS_PER_CALL}"
        )));
    }
    Ok(())
}

/// Checks a game result before a selector takes it in (see [`TeamSelector::record`]).
pub fn validate_record(
    team: &[usize],
    num_agents: usize,
    outcome: f64,
    weight: f64,
) -> Result<(), SelectorError> {
    if team.is_empty() || team.iter().any(|&a| a >= num_agents) {
        return Err(SelectorError::BadTeam);
    }
    if !(0.0..=1.0).contains(&outcome) {
        return Err(SelectorError::Config(format!(
            "an outcome of {outcome}; outcomes lie in [0, 1]"
        )));
    }
    if !(weight.is_finite() && weight >= 0.0) {
        return Err(SelectorError::Config(format!(
            "a weight of {weight}; weights are finite and non-negative"
        )));
    }
    Ok(())
}

/// Every member uniformly at random, independently.
#[derive(Debug, Clone, PartialEq)]
pub struct UniformSelector {
    /// Agents.
    pub num_agents: usize,
}

impl TeamSelector for UniformSelector {
    fn num_agents(&self) -> usize {
        self.num_agents
    }

    fn sample(
        &mut self,
        count: usize,
        k: usize,
        captain: Option<usize>,
        _noise: Option<&NoiseModel>,
        rng: &mut SelectorRng,
    ) -> Result<Vec<SampledTeam>, SelectorError> {
        if k == 0 || captain.is_some_and(|c| c >= self.num_agents) {
            return Err(SelectorError::BadTeam);
        }
        check_count(count)?;
        if k > 1 << 16 {
            return Err(SelectorError::Config(format!("teams of {k} are too large")));
        }
        let lp = -(k as f64) * (self.num_agents as f64).ln();
        Ok((0..count)
            .map(|_| {
                let mut members: Vec<usize> = (0..k)
                    .map(|_| rng.random_range(0..self.num_agents))
                    .collect();
                let first = rng.random_range(0..k);
                if let Some(c) = captain {
                    members[first] = c;
                }
                SampledTeam {
                    members,
                    first,
                    path_log_prob: lp,
                    path_log_prob_clean: lp,
                }
            })
            .collect())
    }

    fn distribution(
        &self,
        k: usize,
        _noise: Option<&NoiseModel>,
    ) -> Result<TeamDistribution, SelectorError> {
        Ok(TeamDistribution::uniform(self.num_agents, k))
    }

    fn record(
        &mut self,
        team: Vec<usize>,
        outcome: f64,
        weight: f64,
    ) -> Result<bool, SelectorError> {
        validate_record(&team, self.num_agents, outcome, weight)?;
        Ok(false)
    }

    fn update(
        &mut self,
        _batch: usize,
        _minibatch: usize,
        _rng: &mut SelectorRng,
    ) -> Result<Option<f32>, SelectorError> {
        Ok(None)
    }
}
