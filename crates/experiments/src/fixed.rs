//! The fixed-policy experiment (paper Table 1; the research's `pyquaticus_teams_from_basic_v3.py`,
//! spec §5 and §8): BERTeam learns which teams of the seven fixed agents win, from games it
//! schedules itself.
//!
//! Each epoch: the exploration noise `t_i = 2^(−age/400)` (all agents age one per epoch);
//! 25 games, each between two whole teams sampled from the noisy BERTeam, the first member
//! sampled being the team's captain; the games run in parallel, each on its own generator;
//! then, in game order, the captain Elo update and one buffer push per team, kept if it won,
//! weighted by the inverse of the team's exact probability under the noisy sampler
//! (`min(1 / (p · N^k), 13)`; `p` is the ordered team's probability as in the original, or the
//! unordered team's with [`IpwTeam::Unordered`]). Every 10 epochs one BERTeam update (1024 samples in minibatches
//! of 256). The buffer's age decay has a half-life of capacity/8 pushes.
//!
//! The game is [`FixedConfig::game`] (the research's by default) for the training games and
//! the true-strength tournament alike, and its team size is the size of BERTeam's teams (the
//! research has only teams of two: 28 unordered teams of the seven agents, 84 of three).
//!
//! One deviation: the original also pushes a second copy of every winning team with its
//! players' observation sequences (spec §4.1) and trains the LSTM input on them, although
//! nothing in this experiment queries BERTeam with observations. Here only the copy without
//! observations is pushed (the observation-conditioned model exists,
//! `BerteamConfig::observations`, but an LSTM over 2 × 420 steps for half of every 1024-sample
//! update would multiply the run's cost many times over for a part of the model that the
//! table never uses).

use std::time::Instant;

use crate::population::team_training::wins_only;
use berteam_arena::{CaptainElo, GameMemo, Seed};
use berteam_io::{frame, unframe};
use berteam_selector::{
    BerteamConfig, BerteamSelector, BufferConfig, NoiseModel, SampledTeam, SelectorRng,
    TrainBackend, TrainConfig,
};
use burn::prelude::Device;
use mctf::{CtfConfig, FixedAgent, GameOptions};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Generator streams derived from the run's seed.
const SELECTOR_STREAM: u64 = 0;
const GAME_STREAM: u64 = 1;
/// Stream of the true-strength tournament.
pub const TRUTH_STREAM: u64 = 2;

/// Why the experiment stopped.
#[derive(Debug, Error)]
pub enum FixedError {
    /// Invalid settings.
    #[error("fixed experiment: {0}")]
    Config(String),
    /// The team selector failed.
    #[error(transparent)]
    Selector(#[from] berteam_selector::SelectorError),
    /// A game could not be played.
    #[error(transparent)]
    Game(#[from] mctf::GameError),
    /// A checkpoint could not be used.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

/// Which probability of a sampled team its inverse-probability weight uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IpwTeam {
    /// The ordered team's probability, as the original (`p_form` of the sequence, spec §4.2).
    /// The learned unordered occurrence then tracks `(orderings of the team) × win rate`, which
    /// halves repeated-member teams such as {2, 2} relative to the rest; the original corrects
    /// for it afterwards (`order_compensate_dist`, the report's compensated columns).
    #[default]
    Ordered,
    /// The unordered team's probability (sum over its distinct orderings). The learned
    /// unordered occurrence then tracks the win rate itself, without the ordering factor.
    Unordered,
}

/// Every setting of the run, with the research's values as defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedConfig {
    /// Games in all. Default 15 000 (600 epochs of 25).
    pub games: usize,
    /// Games per epoch. Default 25.
    pub games_per_epoch: usize,
    /// Seed of the run.
    pub seed: u64,
    /// Samples per BERTeam update. Default 1024.
    pub batch_size: usize,
    /// Minibatch size. Default 256.
    pub minibatch: usize,
    /// Epochs between updates. Default 10.
    pub train_freq: usize,
    /// Buffer capacity. Default 5000.
    pub capacity: usize,
    /// Outcomes kept in the buffer are those above this. Default 0.5: wins only, as the
    /// original; below 0.5 keeps ties too.
    #[serde(default = "wins_only")]
    pub min_outcome: f64,
    /// Age-decay half-life of buffer items, in pushes; `None` (the default) is capacity / 8
    /// (625 at the default capacity), whatever the capacity ([`Self::buffer_half_life`]).
    pub buffer_half_life: Option<f64>,
    /// Exploration-noise half-life in epochs. Default 400.
    pub noise_half_life: f64,
    /// Upper bound of the inverse-probability weights. Default 13.
    pub ipw_cap: f64,
    /// Which team probability the weights invert. Default: ordered, as the original.
    #[serde(default)]
    pub ipw_team: IpwTeam,
    /// Classic Elo step of the captain. Default 32.
    pub k_captain: f64,
    /// Classic Elo step of every member. Default 1.
    pub k_member: f64,
    /// Adam learning rate. Default 1e-3.
    pub learning_rate: f64,
    /// Which computation trains BERTeam. Default the native kernels; `Burn` gives the
    /// results recorded before them (the README's earlier Table 1), bit for bit.
    #[serde(default)]
    pub backend: TrainBackend,
    /// The network (N = 7 agents).
    pub model: BerteamConfig,
    /// Games per pairing and side in the true-strength tournament. Default 5.
    pub truth_samples: usize,
    /// The game, for the training games and the true-strength tournament alike; its
    /// `team_size` is the size of the teams BERTeam builds. Default: the research's
    /// (`CtfConfig::default()`: teams of 2, keepout 5).
    #[serde(default)]
    pub game: CtfConfig,
}

impl Default for FixedConfig {
    fn default() -> Self {
        Self {
            games: 15_000,
            games_per_epoch: 25,
            seed: 0,
            batch_size: 1024,
            minibatch: 256,
            train_freq: 10,
            capacity: 5000,
            min_outcome: 0.5,
            buffer_half_life: None,
            noise_half_life: 400.0,
            ipw_cap: 13.0,
            ipw_team: IpwTeam::Ordered,
            k_captain: 32.0,
            k_member: 1.0,
            learning_rate: 1e-3,
            backend: TrainBackend::Native,
            model: BerteamConfig::new(FixedAgent::ALL.len()),
            truth_samples: 5,
            game: CtfConfig::default(),
        }
    }
}

impl FixedConfig {
    /// The buffer's age-decay half-life: the one set, else capacity / 8.
    pub fn buffer_half_life(&self) -> f64 {
        self.buffer_half_life.unwrap_or(self.capacity as f64 / 8.0)
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), FixedError> {
        let bad = |m: &str| Err(FixedError::Config(m.to_string()));
        if self.games > 100_000_000 || self.games_per_epoch > 1_000_000 {
            return bad("games are limited to 100,000,000 and games_per_epoch to 1,000,000");
        }
        if self.games == 0 || self.games_per_epoch == 0 {
            return bad("games and games_per_epoch must be at least 1");
        }
        if self.batch_size == 0 || self.minibatch == 0 || self.train_freq == 0 || self.capacity == 0
        {
            return bad("batch_size, minibatch, train_freq and capacity must be at least 1");
        }
        if !(0.0..1.0).contains(&self.min_outcome) {
            return bad("min_outcome must lie in [0, 1)");
        }
        if !(self.buffer_half_life() > 0.0
            && self.noise_half_life > 0.0
            && self.ipw_cap > 0.0
            && self.learning_rate > 0.0
            && self.learning_rate.is_finite())
        {
            return bad(
                "half-lives, the weight bound and the learning rate must be positive, the \
                 learning rate finite",
            );
        }
        if self.model.num_agents != FixedAgent::ALL.len() {
            return bad("the fixed population has 7 agents");
        }
        if self.model.observations.is_some() {
            return bad(
                "the fixed experiment records no observations: model.observations must be unset",
            );
        }
        if self.truth_samples == 0 {
            return bad("truth_samples must be at least 1");
        }
        self.game
            .validate()
            .map_err(|e| FixedError::Config(format!("game: {e}")))?;
        berteam_arena::round_robin_games(
            FixedAgent::ALL.len(),
            self.team_size(),
            self.truth_samples,
        )
        .map_err(|e| FixedError::Config(format!("the true-strength tournament: {e}")))?;
        self.model.validate().map_err(FixedError::Config)
    }

    /// Members of a team: the game's team size.
    pub fn team_size(&self) -> usize {
        self.game.team_size
    }

    /// Number of epochs (the last one may have fewer games).
    pub fn epochs(&self) -> usize {
        self.games.div_ceil(self.games_per_epoch)
    }
}

/// What the run records as it goes, at every update.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// Games played at each record.
    pub games: Vec<usize>,
    /// Unordered total distribution (teams in sorted order) at each record.
    pub unordered: Vec<Vec<f64>>,
    /// Empty-team marginal per agent at each record.
    pub empty_marginal: Vec<Vec<f64>>,
    /// Mean training loss of each update.
    pub loss: Vec<f32>,
}

impl History {
    /// Checks a loaded history: one entry of each kind per record, `teams` unordered teams
    /// and `agents` agents in each, every number finite. Names the first disagreement.
    fn check(&self, agents: usize, teams: usize) -> Result<(), String> {
        let records = self.games.len();
        if self.unordered.len() != records || self.empty_marginal.len() != records {
            return Err(format!(
                "the history has {} distributions and {} marginals for {records} records",
                self.unordered.len(),
                self.empty_marginal.len()
            ));
        }
        let rows = self.unordered.iter().map(|r| (r, teams, "distribution"));
        let rows = rows.chain(self.empty_marginal.iter().map(|r| (r, agents, "marginal")));
        for (row, want, name) in rows {
            if row.len() != want || row.iter().any(|p| !p.is_finite()) {
                return Err(format!(
                    "a {name} of the history has {} entries (expected {want} finite ones)",
                    row.len()
                ));
            }
        }
        Ok(())
    }
}

/// Seconds spent, by part.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Playing games.
    pub simulation: f64,
    /// Sampling teams, exact distributions, updates.
    pub training: f64,
}

/// A run in progress: everything needed to continue it exactly.
pub struct FixedRun {
    config: FixedConfig,
    selector: BerteamSelector,
    rng: SelectorRng,
    elo: CaptainElo,
    epoch: usize,
    games_played: usize,
    history: History,
    timings: Timings,
    /// The deterministic training games played so far (not saved: a resumed run replays
    /// each once, with the same results).
    memo: GameMemo,
}

impl FixedRun {
    /// A fresh run.
    pub fn new(config: FixedConfig) -> Result<Self, FixedError> {
        config.validate()?;
        let train = TrainConfig {
            learning_rate: config.learning_rate,
            backend: config.backend,
            ..TrainConfig::default()
        };
        let buffer = BufferConfig {
            capacity: config.capacity,
            min_outcome: config.min_outcome,
            half_life: Some(config.buffer_half_life()),
            ..BufferConfig::default()
        };
        let weights_seed = Seed(config.seed).derive(SELECTOR_STREAM).derive(0).0;
        let selector = BerteamSelector::new(
            config.model.clone(),
            train,
            buffer,
            &Device::flex(),
            weights_seed,
        )?;
        let rng = SelectorRng::seed_from_u64(Seed(config.seed).derive(SELECTOR_STREAM).0);
        let elo = CaptainElo::new(config.model.num_agents, config.k_captain, config.k_member);
        let memo = GameMemo::new(config.game.clone(), GameOptions::default());
        let mut run = Self {
            memo,
            config,
            selector,
            rng,
            elo,
            epoch: 0,
            games_played: 0,
            history: History::default(),
            timings: Timings::default(),
        };
        run.record(None)?;
        Ok(run)
    }

    /// The settings.
    pub fn config(&self) -> &FixedConfig {
        &self.config
    }

    /// Epochs completed.
    pub fn epoch(&self) -> usize {
        self.epoch
    }

    /// Games played so far.
    pub fn games_played(&self) -> usize {
        self.games_played
    }

    /// Whether every game has been played.
    pub fn finished(&self) -> bool {
        self.games_played >= self.config.games
    }

    /// The history so far.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// Time spent so far.
    pub fn timings(&self) -> Timings {
        self.timings
    }

    /// Captain Elo per agent (classic, mean 1000).
    pub fn agent_elo(&self) -> Vec<f64> {
        self.elo.classic()
    }

    /// The selector.
    pub fn selector(&self) -> &BerteamSelector {
        &self.selector
    }

    fn record(&mut self, loss: Option<f32>) -> Result<(), FixedError> {
        let k = self.config.team_size();
        let dist = self.selector.exact_distribution(k, None, None)?;
        self.history.games.push(self.games_played);
        self.history
            .unordered
            .push(dist.unordered().into_iter().map(|(_, p)| p).collect());
        self.history
            .empty_marginal
            .push(self.selector.empty_team_marginal(k)?);
        if let Some(l) = loss {
            self.history.loss.push(l);
        }
        Ok(())
    }

    /// Plays the epochs up to the next update (or to the last game) as one round of games,
    /// then the update. Returns whether the selector was updated (false once finished).
    ///
    /// The selector does not change between updates, so every epoch's teams can be drawn
    /// before any of the round's games is played: the draws, the games' streams and the
    /// order of the records are those of playing the epochs one by one, and one round of
    /// `train_freq` epochs keeps both cores busy where one of 25 games left them idle.
    pub fn step_round(&mut self) -> Result<bool, FixedError> {
        let start = Instant::now();
        let epochs = self.draw_round()?;
        self.timings.training += start.elapsed().as_secs_f64();
        if epochs.is_empty() {
            return Ok(false);
        }

        let start = Instant::now();
        let game_seed = Seed(self.config.seed).derive(GAME_STREAM);
        let seats: Vec<Vec<_>> = epochs
            .iter()
            .flat_map(|teams| teams.chunks(2))
            .map(|pair| {
                let members = pair[0].0.members.iter().chain(&pair[1].0.members);
                members.map(|&a| FixedAgent::ALL[a]).collect()
            })
            .collect();
        let results = self
            .memo
            .play_round(&seats, game_seed, self.games_played as u64, &|| {})?;
        self.timings.simulation += start.elapsed().as_secs_f64();

        let start = Instant::now();
        let mut results = results.iter();
        for teams in &epochs {
            for (pair, result) in teams.chunks(2).zip(results.by_ref()) {
                self.absorb(&pair[0], &pair[1], result.blue_outcome)?;
            }
            self.games_played += teams.len() / 2;
            self.epoch += 1;
        }
        let loss =
            self.selector
                .update(self.config.batch_size, self.config.minibatch, &mut self.rng)?;
        self.record(loss)?;
        self.timings.training += start.elapsed().as_secs_f64();
        Ok(true)
    }

    /// Every epoch's teams (blue, red, blue, red, …), each with its inverse-probability
    /// weight under the epoch's exact distribution, from this epoch to the next that ends
    /// with an update.
    fn draw_round(&mut self) -> Result<Vec<Vec<(SampledTeam, f64)>>, FixedError> {
        let (n, k) = (self.config.model.num_agents, self.config.team_size());
        let all_teams = (n as f64).powi(k as i32);
        let mut epochs = Vec::new();
        let (mut epoch, mut played) = (self.epoch, self.games_played);
        loop {
            let games = self.config.games_per_epoch.min(self.config.games - played);
            if games == 0 {
                return Ok(epochs);
            }
            let noise = NoiseModel::from_ages(&vec![epoch as f64; n], self.config.noise_half_life);
            let sampler = self.selector.exact_distribution(k, Some(&noise), None)?;
            let teams = self
                .selector
                .sample(2 * games, k, None, Some(&noise), &mut self.rng)?;
            let weighed = |team: SampledTeam| {
                let p = match self.config.ipw_team {
                    IpwTeam::Ordered => sampler.prob(&team.members),
                    IpwTeam::Unordered => sampler.unordered_prob(&team.members),
                };
                (team, (1.0 / (p * all_teams)).min(self.config.ipw_cap))
            };
            epochs.push(teams.into_iter().map(weighed).collect());
            (epoch, played) = (epoch + 1, played + games);
            if epoch.is_multiple_of(self.config.train_freq) || played == self.config.games {
                return Ok(epochs);
            }
        }
    }

    /// One game's outcome `s` for blue: the captains' Elo, and both teams into the buffer
    /// with their weights.
    fn absorb(
        &mut self,
        (blue, blue_weight): &(SampledTeam, f64),
        (red, red_weight): &(SampledTeam, f64),
        s: f64,
    ) -> Result<(), FixedError> {
        self.elo
            .update(&blue.members, blue.first, &red.members, red.first, s);
        for (team, &weight, outcome) in [(blue, blue_weight, s), (red, red_weight, 1.0 - s)] {
            self.selector
                .record(team.members.clone(), outcome, weight)?;
        }
        Ok(())
    }
}

/// Magic number of a run checkpoint (version 2: the [`berteam_io::frame`] layout of
/// every checkpoint; version-1 files are refused with their version named).
const MAGIC: &[u8; 8] = b"BTFIXED\x02";

#[derive(Serialize, Deserialize)]
struct RunHeader {
    config: FixedConfig,
    elo: CaptainElo,
    epoch: usize,
    games_played: usize,
    history: History,
    timings: Timings,
}

impl FixedRun {
    /// The whole run state as bytes (selector, generator, Elo, history).
    pub fn to_bytes(&self) -> Result<Vec<u8>, FixedError> {
        let header = RunHeader {
            config: self.config.clone(),
            elo: self.elo.clone(),
            epoch: self.epoch,
            games_played: self.games_played,
            history: self.history.clone(),
            timings: self.timings,
        };
        let header =
            serde_json::to_vec(&header).map_err(|e| FixedError::Checkpoint(e.to_string()))?;
        let selector = self.selector.to_bytes(Some(&self.rng))?;
        Ok(frame(MAGIC, &[&header, &selector]))
    }

    /// Restores a run. `config` is what the caller asks for now: it must equal the saved one
    /// except for `games`, which may grow to extend the run.
    pub fn from_bytes(bytes: &[u8], config: &FixedConfig) -> Result<Self, FixedError> {
        let bad = |m: String| FixedError::Checkpoint(m);
        let sections =
            unframe(MAGIC, bytes).map_err(|e| bad(format!("fixed-experiment checkpoint: {e}")))?;
        let [header_bytes, selector_bytes] = sections[..] else {
            return Err(bad("a fixed-experiment checkpoint has two sections".into()));
        };
        let header: RunHeader =
            serde_json::from_slice(header_bytes).map_err(|e| bad(format!("bad header: {e}")))?;
        let saved = FixedConfig {
            games: config.games,
            ..header.config.clone()
        };
        if saved != *config {
            return Err(bad(
                "the checkpoint was made with other settings (only --games may change on --resume)"
                    .into(),
            ));
        }
        if config.games < header.games_played {
            return Err(bad(format!(
                "the checkpoint has already played {} games",
                header.games_played
            )));
        }
        let agents = config.model.num_agents;
        if header.elo.ratings.len() != agents || header.elo.ratings.iter().any(|r| !r.is_finite()) {
            return Err(bad(format!(
                "the checkpoint has {} Elo ratings (expected {agents} finite ones)",
                header.elo.ratings.len()
            )));
        }
        let teams = berteam_arena::unordered_teams(agents, config.team_size()).len();
        header.history.check(agents, teams).map_err(bad)?;
        let (selector, rng) =
            BerteamSelector::from_bytes(selector_bytes, &Device::flex(), Some(&config.model))?;
        Ok(Self {
            memo: GameMemo::new(config.game.clone(), GameOptions::default()),
            config: config.clone(),
            selector,
            rng: rng.ok_or_else(|| bad("the checkpoint has no generator state".into()))?,
            elo: header.elo,
            epoch: header.epoch,
            games_played: header.games_played,
            history: header.history,
            timings: header.timings,
        })
    }
}

/// Runs the whole experiment in memory, without checkpoints or progress (for sweeps: the
/// `berteam fixed` command adds both), and compares BERTeam with the true strengths.
pub fn run_in_memory(config: FixedConfig) -> Result<crate::FixedResults, FixedError> {
    let started = std::time::Instant::now();
    let mut run = FixedRun::new(config)?;
    while !run.finished() {
        run.step_round()?;
    }
    let t0 = std::time::Instant::now();
    let truth = crate::true_strength(run.config(), &|| {})?;
    let tournament = t0.elapsed().as_secs_f64();
    crate::compare(&run, &truth, tournament, started.elapsed().as_secs_f64())
}
