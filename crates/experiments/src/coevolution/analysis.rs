//! The Figure 2 analysis (spec §7.2, §7.4): every agent's aggression and cluster, BERTeam's
//! mass per team type, and the true Elo of every unordered team of the population from games
//! against the fixed-policy teams.
//!
//! Choices, where the research differs or is buggy:
//!
//! * The fixed teams' ratings come from their own round robin **in the run's game** (keepout
//!   15 and the untag patch by default), `fixed_samples` games per pairing and side, fitted by
//!   maximum-likelihood Bradley–Terry (mean 1000). The research used ratings from a keepout-5
//!   tournament for a keepout-15 population (§9.22).
//! * Each population team's Elo is the maximum-likelihood rating against those fixed ratings
//!   (one virtual tie against a 1000 team keeps all-win and all-loss records finite), not the
//!   research's online updates with step 0.1 (§9.23). Its side is drawn at random per game.
//! * The expected Elo and the most probable team use BERTeam's **unordered** distribution (the
//!   research indexed the ordered one with sorted teams, losing half of every mixed team's
//!   mass, §9.23); every statistic is also given order-compensated.
//! * `AnalysisConfig::scoring = Scoring::Research` puts the teams on the research's scale
//!   instead (`population::scoring`: keepout-5 fixed ratings, always blue, online steps).
//! * Aggression games count wall hits as nothing (`oob_counts_as_tag = false`), the local patch
//!   the research's aggression script requires; PPO agents sample their actions in every
//!   evaluation game, as in the research's trials.

use std::collections::HashMap;

use berteam_arena::ratings::{fit_against_known, online_rating};
use berteam_arena::{play_round, unordered_teams, Seed};
use berteam_selector::ReplayBuffer;
use mctf::GameOptions;
use serde::{Deserialize, Serialize};

use super::in_population::{self, InPopulation};
use super::run::CoevolutionRun;
use super::CoevolutionError;
use crate::population::behaviour::{aggression, is_aggressive, team_type, type_names};
use crate::population::fixed_teams::{
    fixed_team_elo, fixed_teams, games_against_fixed, own_outcome, record_index,
};
use crate::population::Scoring;
use crate::report::{compensate, occurrence_of};
use crate::stats::{first_max, pearson, rank_among, spearman, spearman_brown};

/// The research's bar for a strong team (classic Elo), counted in `count_above_950` and
/// `mass_above_950`.
pub const STRONG_TEAM_ELO: f64 = 950.0;

/// Settings of the analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisConfig {
    /// Games per (team, fixed team) pairing for the true Elo, and per opponent for
    /// aggression. Default 1, as the research.
    pub trials: usize,
    /// Games per pairing and side of the fixed teams' own tournament, which sets the ratings
    /// the population's teams are measured against. Default 5.
    pub fixed_samples: usize,
    /// The rating scale: this project's maximum-likelihood fit (default) or the research's
    /// (`population::scoring`).
    #[serde(default)]
    pub scoring: Scoring,
    /// Games each team starts against a uniformly drawn other team of the population for its
    /// in-population rating ([`InPopulation`]); 0 (the default) plays none.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub population_games: usize,
}

/// The most games one analysis may play (their seats are built before they are played).
pub const MAX_ANALYSIS_GAMES: usize = 100_000_000;

impl AnalysisConfig {
    /// Checks the settings for a population of `population` agents in teams of `team_size`
    /// (the CLI does before training, so that a bad one does not cost a run's hours).
    pub fn validate(&self, population: usize, team_size: usize) -> Result<(), CoevolutionError> {
        let bad = |m: String| Err(CoevolutionError::Config(format!("analysis: {m}")));
        for (name, value) in [
            ("trials", self.trials),
            ("fixed_samples", self.fixed_samples),
        ] {
            if !(1..=1000).contains(&value) {
                return bad(format!("{name} is {value}, it must be in 1..=1000"));
            }
        }
        if self.population_games > 10_000 {
            return bad(format!(
                "population_games is {}, it must be in 0..=10000",
                self.population_games
            ));
        }
        let games = analysis_games(population, team_size, self);
        if games > MAX_ANALYSIS_GAMES {
            return bad(format!(
                "{games} games, more than the {MAX_ANALYSIS_GAMES} an analysis may play \
                 (lower trials or population_games, or analyse a smaller population)"
            ));
        }
        Ok(())
    }
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        Self {
            trials: 1,
            fixed_samples: 5,
            scoring: Scoring::Mle,
            population_games: 0,
        }
    }
}

/// One agent of the population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentRow {
    /// Its slot.
    pub agent: usize,
    /// `ppo` or the fixed agent's label.
    pub kind: String,
    /// Captain Elo (classic, mean 1000).
    pub captain_elo: f64,
    /// The aggression metric.
    pub aggression: f64,
    /// Whether it is in the aggressive cluster.
    pub aggressive: bool,
    /// Generations since it was created or cloned.
    pub age: u64,
}

/// One unordered team of the population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeamRow {
    /// Members, sorted.
    pub team: Vec<usize>,
    /// Fitted classic Elo against the fixed teams.
    pub elo: f64,
    /// BERTeam's unordered occurrence.
    pub occurrence: f64,
    /// The same, order-compensated.
    pub compensated: f64,
    /// Number of aggressive members.
    pub team_type: usize,
    /// Wins, ties and losses against the fixed teams.
    pub record: [usize; 3],
    /// Its share of the (weighted) items of BERTeam's replay buffer, the selector's training
    /// data (absent while the buffer is empty, and in analyses saved before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub buffer_share: Option<f64>,
    /// Its rating from games against the population's teams
    /// ([`AnalysisConfig::population_games`]; absent without them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population_elo: Option<f64>,
    /// The rater's unordered occurrence (absent without a rater, and in analyses saved
    /// before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rater_occurrence: Option<f64>,
}

/// Summary statistics under one of the two occurrences (plain or compensated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OccurrenceStats {
    /// Σ P(team)·Elo(team).
    pub expected_elo: f64,
    /// BERTeam's most probable team.
    pub most_probable: Vec<usize>,
    /// Its Elo.
    pub most_probable_elo: f64,
    /// Its probability.
    pub most_probable_p: f64,
    /// BERTeam's mass on teams above classic 950.
    pub mass_above_950: f64,
    /// Spearman correlation of occurrence with Elo.
    pub spearman: f64,
    /// R² of the least-squares line of occurrence on Elo.
    pub r2: f64,
    /// Slope and intercept of that line.
    pub fit: [f64; 2],
    /// Mass per team type.
    pub type_mass: Vec<f64>,
}

/// The whole Figure 2 analysis of a population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// Generations the population had trained.
    pub generation: usize,
    /// Settings.
    pub config: AnalysisConfig,
    /// Every agent.
    pub agents: Vec<AgentRow>,
    /// Names of the team types.
    pub type_names: Vec<String>,
    /// The fixed teams (agent indices) and their Elo from their own tournament.
    pub fixed_teams: Vec<(Vec<usize>, f64)>,
    /// Every unordered team of the population, in lexicographic order.
    pub teams: Vec<TeamRow>,
    /// Mean Elo over the teams.
    pub mean_elo: f64,
    /// The strongest team.
    pub best_team: Vec<usize>,
    /// Its Elo.
    pub best_elo: f64,
    /// Teams above classic 950.
    pub count_above_950: usize,
    /// Statistics under the plain occurrence.
    pub plain: OccurrenceStats,
    /// Under the compensated occurrence.
    pub compensated: OccurrenceStats,
    /// Under the rater's plain occurrence, when the run has a rater
    /// ([`super::CoevolutionConfig::has_rater`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rater: Option<OccurrenceStats>,
    /// The rater's own games a generation ([`super::CoevolutionConfig::rater_games`]); 0
    /// where it learns from the training games.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rater_games: usize,
    /// The games between uniformly formed teams BERTeam learned from a generation
    /// ([`super::CoevolutionConfig::berteam_games`]); 0 where it learns from the training
    /// games.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub berteam_games: usize,
    /// Fixed teams rated below the best team.
    pub best_beats: Vec<Vec<usize>>,
    /// Fixed teams rated at or above it.
    pub best_trails: Vec<Vec<usize>>,
    /// How repeatable the teams' Elo is (measured with `trials` ≥ 2; absent with one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reliability: Option<Reliability>,
    /// How closely BERTeam's occurrence follows its replay buffer (absent while it is empty;
    /// analyses saved before it existed have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub buffer_fit: Option<BufferFit>,
    /// The teams rated against the population's own teams, beside the true Elo and BERTeam
    /// (with [`AnalysisConfig::population_games`] only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub in_population: Option<InPopulation>,
    /// Games played for the analysis.
    pub games: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// BERTeam's occurrence beside its own training data, the teams of its replay buffer (the
/// winning ones unless `min_outcome` keeps ties), both over the unordered teams: a selector
/// much flatter than its buffer would be underfit, a flat buffer means the population's wins
/// are spread over many teams.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BufferFit {
    /// Items in the buffer (two per win in coevolution: with and without the observation).
    /// An item whose team is not one of the population's (none in a run's own buffer) is
    /// counted here and in no team's share.
    pub items: usize,
    /// The largest share of the buffer's (weighted) items held by one team.
    pub buffer_max: f64,
    /// The perplexity (the exponential of the entropy) of the buffer's team shares: how many
    /// equally shared teams would be as spread.
    pub buffer_perplexity: f64,
    /// The perplexity of BERTeam's occurrence.
    pub occurrence_perplexity: f64,
    /// Spearman correlation of the buffer's team shares with the occurrence, over every team
    /// (none where either is constant).
    pub spearman: Option<f64>,
    /// Spearman correlation of the buffer's team shares with the teams' true Elo: how well the
    /// population's wins, which BERTeam learns from, order the teams by the fixed teams'
    /// yardstick (none where either is constant, and in analyses saved before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elo_spearman: Option<f64>,
}

/// How BERTeam orders the teams of its favourite agent, among which its most probable teams
/// are, beside their true Elo (derived from the team rows).
#[derive(Debug, Clone, PartialEq)]
pub struct PartnerOrder {
    /// BERTeam's favourite agent ([`AgentRanking::favourite`]).
    pub agent: usize,
    /// The teams that hold it.
    pub teams: usize,
    /// Their share of BERTeam's (plain) occurrence.
    pub share: f64,
    /// Spearman correlation, over those teams, of the occurrence with the true Elo (NaN where
    /// either is constant).
    pub occurrence_spearman: f64,
    /// The same for the buffer's shares (`None` where the rows have none).
    pub buffer_spearman: Option<f64>,
}

/// One agent's strength as the population's teams show it (derived from the team rows, so
/// it is there for every saved analysis).
#[derive(Debug, Clone, PartialEq)]
pub struct AgentStrength {
    /// Its slot.
    pub agent: usize,
    /// Mean true Elo of the teams that hold it (NaN if none does).
    pub mean_elo: f64,
    /// BERTeam's (plain) occurrence summed over those teams: its share of the selector's mass.
    pub share: f64,
}

/// The agents ranked by strength ([`AgentStrength::mean_elo`]), with BERTeam's favourite
/// among them.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentRanking {
    /// The agents that are in some team, strongest first (ties: lower slot first).
    pub by_strength: Vec<AgentStrength>,
    /// Position in `by_strength` of BERTeam's favourite, the agent whose teams hold the most
    /// mass (ties: lower slot); its rank is this plus one.
    pub favourite: usize,
    /// Spearman correlation, over the agents, of their shares with their ratings (NaN where
    /// either is constant).
    pub spearman: f64,
}

impl AgentRanking {
    /// BERTeam's favourite agent.
    pub fn favourite(&self) -> &AgentStrength {
        &self.by_strength[self.favourite]
    }
}

impl Analysis {
    /// Every agent's [`AgentStrength`], in slot order; a team that holds an agent twice counts
    /// once for it, and members outside the population (only in an edited file) are skipped.
    pub fn agent_strength(&self) -> Vec<AgentStrength> {
        let n = self.agents.len();
        let (mut elo, mut share, mut count) = (vec![0.0; n], vec![0.0; n], vec![0usize; n]);
        for row in &self.teams {
            let mut members = row.team.clone();
            members.dedup();
            for a in members.into_iter().filter(|&a| a < n) {
                elo[a] += row.elo;
                share[a] += row.occurrence;
                count[a] += 1;
            }
        }
        (0..n)
            .map(|a| AgentStrength {
                agent: a,
                mean_elo: if count[a] == 0 {
                    f64::NAN
                } else {
                    elo[a] / count[a] as f64
                },
                share: share[a],
            })
            .collect()
    }

    /// [`AgentRanking`] of the agents; `None` when no agent is in a team.
    pub fn agent_ranking(&self) -> Option<AgentRanking> {
        let mut by_strength: Vec<AgentStrength> = self
            .agent_strength()
            .into_iter()
            .filter(|s| s.mean_elo.is_finite())
            .collect();
        by_strength.sort_by(|x, y| {
            y.mean_elo
                .total_cmp(&x.mean_elo)
                .then(x.agent.cmp(&y.agent))
        });
        let favourite = (0..by_strength.len()).max_by(|&i, &j| {
            let (x, y) = (&by_strength[i], &by_strength[j]);
            x.share.total_cmp(&y.share).then(y.agent.cmp(&x.agent))
        })?;
        let (share, elo): (Vec<f64>, Vec<f64>) =
            by_strength.iter().map(|s| (s.share, s.mean_elo)).unzip();
        Some(AgentRanking {
            spearman: spearman(&share, &elo),
            by_strength,
            favourite,
        })
    }

    /// The rank (1 = best) among the teams of a team rated `elo`: one more than the teams
    /// rated above it.
    pub fn rank_of(&self, elo: f64) -> usize {
        rank_among(self.teams.iter().map(|t| t.elo), elo)
    }

    /// [`PartnerOrder`] of BERTeam's favourite agent; `None` when no agent is in a team.
    pub fn partner_order(&self) -> Option<PartnerOrder> {
        let agent = self.agent_ranking()?.favourite().agent;
        let rows: Vec<&TeamRow> = self
            .teams
            .iter()
            .filter(|t| t.team.contains(&agent))
            .collect();
        let elo: Vec<f64> = rows.iter().map(|t| t.elo).collect();
        let occurrence: Vec<f64> = rows.iter().map(|t| t.occurrence).collect();
        let buffer: Option<Vec<f64>> = rows.iter().map(|t| t.buffer_share).collect();
        Some(PartnerOrder {
            agent,
            teams: rows.len(),
            share: occurrence.iter().sum(),
            occurrence_spearman: spearman(&occurrence, &elo),
            buffer_spearman: buffer.map(|b| spearman(&b, &elo)),
        })
    }
}

/// The exponential of the entropy of the distribution `p`.
fn perplexity(p: &[f64]) -> f64 {
    let h: f64 = p.iter().filter(|&&x| x > 0.0).map(|&x| -x * x.ln()).sum();
    h.exp()
}

/// Each of `teams`' (sorted member lists) share of `buffer`'s weighted items; `None` when the
/// buffer holds no weight.
fn buffer_shares(buffer: &ReplayBuffer, teams: &[Vec<usize>]) -> Option<Vec<f64>> {
    let index: HashMap<&[usize], usize> = teams
        .iter()
        .enumerate()
        .map(|(i, t)| (t.as_slice(), i))
        .collect();
    let mut share = vec![0.0; teams.len()];
    for item in buffer.items() {
        let mut team = item.team.clone();
        team.sort_unstable();
        if let Some(&i) = index.get(team.as_slice()) {
            share[i] += buffer.weight_of(item);
        }
    }
    let total: f64 = share.iter().sum();
    if total <= 0.0 || total.is_nan() {
        return None;
    }
    share.iter_mut().for_each(|x| *x /= total);
    Some(share)
}

/// [`BufferFit`] of a buffer of `items` whose team shares are `share`, against `occurrence`
/// and the true `elo` (all over the same teams).
fn buffer_fit(items: usize, share: &[f64], occurrence: &[f64], elo: &[f64]) -> BufferFit {
    let finite = |r: f64| Some(r).filter(|r| r.is_finite());
    BufferFit {
        items,
        buffer_max: share.iter().copied().fold(0.0, f64::max),
        buffer_perplexity: perplexity(share),
        occurrence_perplexity: perplexity(occurrence),
        spearman: finite(spearman(share, occurrence)),
        elo_spearman: finite(spearman(share, elo)),
    }
}

/// The split-half repeatability of the teams' true Elo: the trials are split in two halves
/// (even and odd trial numbers; with an odd count the last trial is left out), each team is
/// rated from each half alone, and the two ratings are compared across the teams. The
/// reliability of the full estimate follows by Spearman–Brown; its square root is about the
/// largest correlation any selector's occurrence can have with the estimates (classical test
/// theory: the noise is not predictable), which puts the Spearman target in scale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reliability {
    /// Trials in each half.
    pub trials_per_half: usize,
    /// Pearson correlation of the halves' ratings over the teams.
    pub split_half: f64,
    /// Spearman correlation of the halves' ratings.
    pub split_half_spearman: f64,
    /// Reliability of the estimate from all trials (Spearman–Brown), `k·r / (1 + (k − 1)·r)`
    /// with `k` = trials / trials per half.
    pub full: f64,
}

impl Reliability {
    /// The largest correlation any predictor of true strength can have with the estimates:
    /// `√full` (0 when the estimates are not repeatable at all).
    pub fn ceiling(&self) -> f64 {
        self.full.max(0.0).sqrt()
    }
}

/// Rates each team from two disjoint halves of its `trials` games per pairing (`scores[i]`
/// holds team `i`'s games, pairing-major: game `j` is trial `j % trials`). `None` with one
/// trial, or when the ratings do not vary.
fn reliability(
    scores: &[Vec<(f64, f64)>],
    trials: usize,
    rate: impl Fn(&[(f64, f64)]) -> f64,
) -> Option<Reliability> {
    let half = trials / 2;
    if half == 0 {
        return None;
    }
    let rate_half = |s: &[(f64, f64)], keep: usize| {
        let games: Vec<(f64, f64)> = s
            .iter()
            .enumerate()
            .filter(|(j, _)| j % trials < 2 * half && j % trials % 2 == keep)
            .map(|(_, &g)| g)
            .collect();
        rate(&games)
    };
    let even: Vec<f64> = scores.iter().map(|s| rate_half(s, 0)).collect();
    let odd: Vec<f64> = scores.iter().map(|s| rate_half(s, 1)).collect();
    let r = pearson(&even, &odd);
    if !r.is_finite() {
        return None;
    }
    let k = trials as f64 / half as f64;
    Some(Reliability {
        trials_per_half: half,
        split_half: r,
        split_half_spearman: spearman(&even, &odd),
        full: spearman_brown(r, k),
    })
}

fn linear_fit(x: &[f64], y: &[f64]) -> ([f64; 2], f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let r2 = if sxx > 0.0 && syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        0.0
    };
    ([slope, my - slope * mx], r2)
}

fn occurrence_stats(teams: &[TeamRow], p: &[f64], n_types: usize) -> OccurrenceStats {
    let elo: Vec<f64> = teams.iter().map(|t| t.elo).collect();
    let best = first_max(p).expect("at least one team");
    let (fit, r2) = linear_fit(&elo, p);
    let mut type_mass = vec![0.0; n_types];
    for (t, pi) in teams.iter().zip(p) {
        type_mass[t.team_type] += pi;
    }
    OccurrenceStats {
        expected_elo: elo.iter().zip(p).map(|(e, q)| e * q).sum(),
        most_probable: teams[best].team.clone(),
        most_probable_elo: elo[best],
        most_probable_p: p[best],
        mass_above_950: teams
            .iter()
            .zip(p)
            .filter(|(t, _)| t.elo > STRONG_TEAM_ELO)
            .map(|(_, q)| q)
            .sum(),
        spearman: spearman(&elo, p),
        r2,
        fit,
        type_mass,
    }
}

/// Games the analysis plays for a population of `n` agents with teams of `k` (saturating:
/// counted, not listed, so that a huge analysis is refused rather than built).
pub fn analysis_games(n: usize, k: usize, config: &AnalysisConfig) -> usize {
    let fixed = team_count(mctf::FixedAgent::ALL.len(), k);
    let teams = team_count(n, k);
    let sum = [
        fixed
            .saturating_mul(fixed)
            .saturating_mul(config.fixed_samples),
        (n.saturating_add(teams))
            .saturating_mul(fixed)
            .saturating_mul(config.trials),
        teams.saturating_mul(config.population_games),
    ];
    sum.into_iter().fold(0, usize::saturating_add)
}

/// The number of unordered teams of `k` from `n` agents, repeats allowed (the length of
/// `unordered_teams(n, k)`): `C(n + k − 1, k)`, saturating.
fn team_count(n: usize, k: usize) -> usize {
    // C(n + i − 1, i) for i = 1..=k: each is the last times (n + i − 1) / i, exactly.
    (1..=k).fold(1usize, |c, i| {
        c.checked_mul(n + i - 1).map_or(usize::MAX, |x| x / i)
    })
}

const ANALYSIS_STREAM: u64 = 20;

impl CoevolutionRun {
    /// The Figure 2 analysis of the population as it is now.
    pub fn analyze(
        &self,
        config: &AnalysisConfig,
        on_game: &(dyn Fn() + Sync),
    ) -> Result<Analysis, CoevolutionError> {
        config.validate(self.members().len(), self.config().game.team_size)?;
        let start = std::time::Instant::now();
        let game = &self.config().game;
        let k = game.team_size;
        let seed = Seed(self.config().seed)
            .derive(ANALYSIS_STREAM)
            .derive(self.generation() as u64);
        let members = self.members();
        let fixed = fixed_teams(k);
        let agg = aggression(
            members,
            game,
            &fixed,
            config.trials,
            seed.derive(0),
            on_game,
        )?;
        let fixed_elo = fixed_team_elo(
            game,
            config.fixed_samples,
            config.scoring,
            seed.derive(1),
            on_game,
        )?;
        let teams = unordered_teams(members.len(), k);
        let scores = self.scores_against_fixed(config, &teams, &fixed_elo, seed, on_game)?;
        let occ = self.occurrences(&teams)?;
        let rate = |s: &[(f64, f64)]| match config.scoring {
            Scoring::Mle => fit_against_known(s),
            Scoring::Research => online_rating(s),
        };
        let buffer = self.selector().buffer();
        let shares = buffer_shares(buffer, &teams);
        let mut rows = team_rows(&teams, &scores, rate, &occ, shares.as_deref(), &agg);
        let in_population = match config.population_games {
            0 => None,
            games => Some(in_population::rate_rows(
                members,
                game,
                &mut rows,
                games,
                seed.derive(4),
                on_game,
            )?),
        };
        let elo: Vec<f64> = rows.iter().map(|t| t.elo).collect();
        let best = first_max(&elo).expect("at least one team");
        let fixed_rated: Vec<(Vec<usize>, f64)> = fixed
            .iter()
            .map(|t| t.iter().map(|f| f.index() as usize).collect())
            .zip(fixed_elo)
            .collect();
        let (best_beats, best_trails) = beaten_and_not(&fixed_rated, elo[best]);
        Ok(Analysis {
            generation: self.generation(),
            config: config.clone(),
            agents: self.agent_rows(&agg),
            type_names: type_names(k),
            fixed_teams: fixed_rated,
            mean_elo: elo.iter().sum::<f64>() / elo.len() as f64,
            best_team: rows[best].team.clone(),
            best_elo: elo[best],
            count_above_950: elo.iter().filter(|&&e| e > STRONG_TEAM_ELO).count(),
            plain: occurrence_stats(&rows, &occ.berteam, k + 1),
            compensated: occurrence_stats(&rows, &occ.compensated, k + 1),
            rater: occ
                .rater
                .as_ref()
                .map(|p| occurrence_stats(&rows, p, k + 1)),
            rater_games: self.config().rater_games,
            berteam_games: self.config().berteam_games,
            best_beats,
            best_trails,
            teams: rows,
            reliability: reliability(&scores, config.trials, rate),
            buffer_fit: shares
                .as_ref()
                .map(|b| buffer_fit(buffer.len(), b, &occ.berteam, &elo)),
            in_population,
            games: analysis_games(members.len(), k, config),
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Every team of `teams` against every fixed team, `config.trials` games each, on a
    /// random side (always blue with the research scoring): for each team, its
    /// `(opponent's Elo, own outcome)` of every game, by fixed team and then trial.
    fn scores_against_fixed(
        &self,
        config: &AnalysisConfig,
        teams: &[Vec<usize>],
        fixed_elo: &[f64],
        seed: Seed,
        on_game: &(dyn Fn() + Sync),
    ) -> Result<Vec<Vec<(f64, f64)>>, CoevolutionError> {
        let game = &self.config().game;
        let per_team = fixed_elo.len() * config.trials;
        let mut side_rng = seed.derive(2).rng(0);
        let sides = (config.scoring == Scoring::Mle).then_some(&mut side_rng);
        let (games, blue_side) =
            games_against_fixed(self.members(), game, teams, config.trials, sides)?;
        let played = play_round(
            game,
            GameOptions::default(),
            games,
            seed.derive(3),
            0,
            on_game,
        )?;
        Ok((0..teams.len())
            .map(|i| {
                (0..per_team)
                    .map(|j| {
                        let g = i * per_team + j;
                        let s = own_outcome(played[g].0.blue_outcome, blue_side[g]);
                        (fixed_elo[j / config.trials], s)
                    })
                    .collect()
            })
            .collect())
    }

    /// BERTeam's unordered occurrence of each of `teams`, plain and order-compensated, and
    /// the rater's where the run has one.
    fn occurrences(&self, teams: &[Vec<usize>]) -> Result<Occurrences, CoevolutionError> {
        let k = self.config().game.team_size;
        let dist = self.selector().exact_distribution(k, None, None)?;
        let berteam = occurrence_of(&dist, teams);
        let rater = self
            .rater()
            .map(|r| r.exact_distribution(k, None, None))
            .transpose()?
            .map(|d| occurrence_of(&d, teams));
        Ok(Occurrences {
            compensated: compensate(teams, &berteam),
            berteam,
            rater,
        })
    }

    /// One row per agent: its kind, captain Elo, aggression `agg[i]` and cluster, and age.
    fn agent_rows(&self, agg: &[f64]) -> Vec<AgentRow> {
        let captain_elo = self.agent_elo();
        self.members()
            .iter()
            .enumerate()
            .map(|(i, m)| AgentRow {
                agent: i,
                kind: m.label(),
                captain_elo: captain_elo[i],
                aggression: agg[i],
                aggressive: is_aggressive(agg[i]),
                age: self.slots()[i].age,
            })
            .collect()
    }
}

/// The selectors' unordered occurrence of each team ([`CoevolutionRun::occurrences`]).
struct Occurrences {
    /// BERTeam's.
    berteam: Vec<f64>,
    /// BERTeam's, order-compensated.
    compensated: Vec<f64>,
    /// The rater's, where the run has one.
    rater: Option<Vec<f64>>,
}

/// One row per team of `teams`: its rating (`rate` of its `scores`), the selectors'
/// occurrences (`occ`), its share of the buffer (`shares`), its type by `aggression` and its
/// record; no in-population rating.
fn team_rows(
    teams: &[Vec<usize>],
    scores: &[Vec<(f64, f64)>],
    rate: impl Fn(&[(f64, f64)]) -> f64,
    occ: &Occurrences,
    shares: Option<&[f64]>,
    aggression: &[f64],
) -> Vec<TeamRow> {
    (0..teams.len())
        .map(|i| TeamRow {
            team: teams[i].clone(),
            elo: rate(&scores[i]),
            occurrence: occ.berteam[i],
            compensated: occ.compensated[i],
            team_type: team_type(&teams[i], aggression),
            record: record_of(&scores[i]),
            buffer_share: shares.map(|b| b[i]),
            population_elo: None,
            rater_occurrence: occ.rater.as_ref().map(|r| r[i]),
        })
        .collect()
}

/// Won, tied and lost among a team's `(opponent's Elo, own outcome)` scores.
fn record_of(scores: &[(f64, f64)]) -> [usize; 3] {
    let mut record = [0usize; 3];
    for &(_, outcome) in scores {
        record[record_index(outcome)] += 1;
    }
    record
}

/// The fixed teams rated below `elo`, and those at or above it.
fn beaten_and_not(fixed: &[(Vec<usize>, f64)], elo: f64) -> (Vec<Vec<usize>>, Vec<Vec<usize>>) {
    let (beats, trails): (Vec<_>, Vec<_>) = fixed.iter().partition(|(_, e)| *e < elo);
    let ids = |v: Vec<&(Vec<usize>, f64)>| v.into_iter().map(|(t, _)| t.clone()).collect();
    (ids(beats), ids(trails))
}

#[cfg(test)]
pub(crate) mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn mean_score(s: &[(f64, f64)]) -> f64 {
        s.iter().map(|&(_, x)| x).sum::<f64>() / s.len() as f64
    }

    #[test]
    fn teams_are_counted_without_listing_them_and_a_huge_analysis_is_refused() {
        for n in 1..9 {
            for k in 1..5 {
                assert_eq!(
                    team_count(n, k),
                    unordered_teams(n, k).len(),
                    "n {n}, k {k}"
                );
            }
        }
        assert_eq!(team_count(1000, 32), usize::MAX, "saturates");
        let config = AnalysisConfig::default();
        assert!(config.validate(50, 2).is_ok());
        let err = config.validate(1000, 8).unwrap_err().to_string();
        assert!(err.contains("more than the 100000000"), "{err}");
        let bad = AnalysisConfig {
            trials: 0,
            ..config
        };
        let err = bad.validate(50, 2).unwrap_err().to_string();
        assert!(err.contains("trials is 0"), "{err}");
    }

    #[test]
    fn the_buffer_fit_counts_unordered_teams_and_compares_them_with_the_occurrence() {
        let mut buffer = ReplayBuffer::new(berteam_selector::BufferConfig::default());
        for team in [vec![0, 1], vec![1, 0], vec![2, 2]] {
            assert!(buffer.push(team, 1.0, 1.0));
        }
        assert!(!buffer.push(vec![0, 0], 0.5, 1.0), "a tie is not kept");
        let teams = unordered_teams(3, 2);
        let at = |t: &[usize]| teams.iter().position(|u| u == t).unwrap();
        let share = buffer_shares(&buffer, &teams).unwrap();
        assert!((share[at(&[0, 1])] - 2.0 / 3.0).abs() < 1e-12);
        assert!((share[at(&[2, 2])] - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(share.iter().filter(|&&x| x == 0.0).count(), 4);
        let mut occurrence = vec![0.0; teams.len()];
        occurrence[at(&[0, 1])] = 0.5;
        occurrence[at(&[2, 2])] = 0.3;
        occurrence[at(&[0, 0])] = 0.2;
        // The buffer's order of the teams is the Elo's exactly: {0,1} first, {2,2} second.
        let mut elo = vec![900.0, 950.0, 910.0, 920.0, 930.0, 940.0];
        elo[at(&[0, 1])] = 1100.0;
        elo[at(&[2, 2])] = 1000.0;
        let fit = buffer_fit(buffer.len(), &share, &occurrence, &elo);
        assert_eq!(fit.items, 3);
        assert!((fit.buffer_max - 2.0 / 3.0).abs() < 1e-12);
        let h = -(2.0 / 3.0 * (2.0f64 / 3.0).ln() + 1.0 / 3.0 * (1.0f64 / 3.0).ln());
        assert!((fit.buffer_perplexity - h.exp()).abs() < 1e-12);
        assert!(fit.occurrence_perplexity > fit.buffer_perplexity);
        let rho = fit.spearman.unwrap();
        assert!(rho > 0.5 && rho < 1.0, "{rho}");
        // Ranks of the shares (2.5 ×4, 6, 5) against the Elo's (1, 6, 2, 3, 4, 5).
        let rho_elo = fit.elo_spearman.unwrap();
        assert!(
            (rho_elo - 12.5 / (12.5f64 * 17.5).sqrt()).abs() < 1e-12,
            "{rho_elo}"
        );
        let empty = ReplayBuffer::new(berteam_selector::BufferConfig::default());
        assert!(buffer_shares(&empty, &teams).is_none());
    }

    /// A committed analysis cut to three agents and their six teams, with the given Elo and
    /// occurrence per team (in `unordered_teams(3, 2)` order).
    pub(crate) fn three_agent_analysis(elo: [f64; 6], occurrence: [f64; 6]) -> Analysis {
        let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/coevolve");
        let text = std::fs::read_to_string(docs.join("recorded/results.json")).unwrap();
        let mut a: Analysis = serde_json::from_str(&text).unwrap();
        a.agents.truncate(3);
        let template = a.teams[0].clone();
        a.teams = unordered_teams(3, 2)
            .into_iter()
            .enumerate()
            .map(|(i, team)| TeamRow {
                team,
                elo: elo[i],
                occurrence: occurrence[i],
                ..template.clone()
            })
            .collect();
        a
    }

    #[test]
    fn the_partner_order_ranks_the_favourites_teams() {
        // Teams {0,0}, {0,1}, {0,2}, {1,1}, {1,2}, {2,2}; agent 0's teams hold 0.7, the most.
        let mut a = three_agent_analysis(
            [900.0, 1000.0, 1100.0, 800.0, 950.0, 1200.0],
            [0.1, 0.4, 0.2, 0.0, 0.2, 0.1],
        );
        let order = a.partner_order().unwrap();
        assert_eq!((order.agent, order.teams), (0, 3));
        assert!((order.share - 0.7).abs() < 1e-12);
        // Occurrence ranks 1, 3, 2 against Elo ranks 1, 2, 3: 1 − 6·2/(3·8).
        assert!((order.occurrence_spearman - 0.5).abs() < 1e-12);
        assert_eq!(
            order.buffer_spearman, None,
            "the committed rows have no buffer shares"
        );
        for (row, b) in a.teams.iter_mut().zip([0.1, 0.2, 0.3, 0.0, 0.1, 0.3]) {
            row.buffer_share = Some(b);
        }
        let order = a.partner_order().unwrap();
        assert!((order.buffer_spearman.unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn an_agents_strength_averages_its_teams_and_sums_their_mass() {
        // Teams {0,0}, {0,1}, {0,2}, {1,1}, {1,2}, {2,2}.
        let a = three_agent_analysis(
            [900.0, 1000.0, 1100.0, 800.0, 950.0, 1200.0],
            [0.1, 0.4, 0.2, 0.0, 0.2, 0.1],
        );
        assert_eq!(
            unordered_teams(3, 2)[4],
            vec![1, 2],
            "the order the test assumes"
        );
        let s = a.agent_strength();
        assert_eq!(s.iter().map(|x| x.agent).collect::<Vec<_>>(), [0, 1, 2]);
        // Agent 0 is in {0,0}, {0,1}, {0,2}: (900 + 1000 + 1100) / 3; {0,0} counts once.
        assert!((s[0].mean_elo - 1000.0).abs() < 1e-9);
        assert!((s[0].share - 0.7).abs() < 1e-12);
        assert!((s[1].mean_elo - 2750.0 / 3.0).abs() < 1e-9);
        assert!((s[1].share - 0.6).abs() < 1e-12);
        assert!((s[2].mean_elo - 3250.0 / 3.0).abs() < 1e-9);
        assert!((s[2].share - 0.5).abs() < 1e-12);
        // A member outside the population (an edited file) is skipped, not a panic.
        let mut edited = a.clone();
        edited.teams[5].team = vec![7, 7];
        let s = edited.agent_strength();
        assert!((s[2].mean_elo - 1025.0).abs() < 1e-9);
        assert!((s[2].share - 0.4).abs() < 1e-12);
    }

    #[test]
    fn repeatable_ratings_have_reliability_one_and_the_odd_trial_is_left_out() {
        // Three trials against two fixed teams: trials 0 and 1 agree, trial 2 contradicts them.
        let scores: Vec<Vec<(f64, f64)>> = (0..20)
            .map(|i| {
                let s = i as f64 / 20.0;
                (0..6)
                    .map(|j| (1000.0, if j % 3 == 2 { 1.0 - s } else { s }))
                    .collect()
            })
            .collect();
        let r = reliability(&scores, 3, mean_score).expect("ratings vary");
        assert_eq!(r.trials_per_half, 1);
        assert!((r.split_half - 1.0).abs() < 1e-12, "{r:?}");
        assert!((r.full - 1.0).abs() < 1e-12, "{r:?}");
        assert!((r.ceiling() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn pure_noise_has_no_reliability_and_spearman_brown_lengthens_the_halves() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // 2,000 equal teams, 4 trials against 28 fixed teams, outcomes a fair coin.
        let scores: Vec<Vec<(f64, f64)>> = (0..2000)
            .map(|_| {
                (0..28 * 4)
                    .map(|_| (1000.0, f64::from(u8::from(rng.random_bool(0.5)))))
                    .collect()
            })
            .collect();
        let r = reliability(&scores, 4, fit_against_known).expect("ratings vary");
        assert_eq!(r.trials_per_half, 2);
        assert!(r.split_half.abs() < 0.1, "{r:?}");
        assert!((r.full - 2.0 * r.split_half / (1.0 + r.split_half)).abs() < 1e-12);
        // One trial: nothing to split.
        assert!(reliability(&scores, 1, fit_against_known).is_none());
    }
}
