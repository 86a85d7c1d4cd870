//! Every setting of a coevolution run, with the recorded run's values as defaults (spec
//! `docs/spec/algorithms.md` §8: `--ppo-agents 50 --protect-new 1000 --mutation-prob 0
//! --clone-replacements 1 --elite-protection 3 --flag-keepout 15 --train-freq 5 --batch-size 512
//! --minibatch-size 64`, everything else at its default).

use berteam_dqn::DqnConfig;
use berteam_ppo::{Potential, PpoConfig};
use berteam_selector::{BerteamConfig, MAX_ENUMERATED_TEAMS};
use mctf::{CtfConfig, FixedAgent};
use serde::{Deserialize, Serialize};

use super::CoevolutionError;
use crate::population::{BreedingConfig, TeamTrainingConfig, MAX_POPULATION};

/// Every setting of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoevolutionConfig {
    /// Generations to run. Default 8000 (the paper's count).
    pub generations: usize,
    /// Seed of the run: every random draw comes from generators derived from it.
    pub seed: u64,
    /// Learning (PPO) agents. Default 50.
    pub ppo_agents: usize,
    /// Learning DQN agents, after the PPO agents: a kind that explores differently
    /// (ε-greedy), as Table 2's DQN islands. A clone's source is always of its target's
    /// kind. Default 0 (the recorded run has none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub dqn_agents: usize,
    /// The last this-many PPO agents shape their rewards with [`Potential::Defence`] (the
    /// opponents' team potential negated: keeping the opponents from the own flag pays)
    /// instead of `ppo.shaping_potential`, and a clone's source is always of its target's
    /// role, as of its kind: a fixed share of the population is paid for defending. Needs
    /// `ppo.potential_shaping` > 0. Default 0 (the research has none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub defence_agents: usize,
    /// Fixed-policy members, after the learners (never cloned or replaced). Default none.
    pub fixed: Vec<FixedAgent>,
    /// The PPO agents' settings. Default stable-baselines3's, for the game's observation.
    pub ppo: PpoConfig,
    /// The DQN agents' settings; `None` (the default) is [`DqnConfig::new`] for the game's
    /// observation, as Table 2's islands ([`CoevolutionConfig::dqn_config`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dqn: Option<DqnConfig>,
    /// The game: the preset's (the default [`Preset::Capture`]: the research configuration,
    /// keepout 5, no untag patch; [`Preset::Recorded`]: keepout 15 with the untag patch the
    /// recorded run assumed).
    pub game: CtfConfig,
    /// Breeding and mutation.
    pub breeding: BreedingConfig,
    /// BERTeam's schedule and buffer.
    pub team_training: TeamTrainingConfig,
    /// Classic Elo step of the captains. Default 32.
    pub k_captain: f64,
    /// Classic Elo step of every member, the captain included. Default 0.
    pub k_member: f64,
    /// BERTeam's network (`num_agents` = PPO agents + fixed members). Default: the paper's.
    pub model: BerteamConfig,
    /// Generations between the aggression snapshots of the training curves (each plays two
    /// copies of every agent against every fixed team). 0 disables them. Default 100.
    pub snapshot_every: usize,
    /// Generations between the probes against the fixed teams (`History::probes`). 0
    /// disables them. Default 100.
    #[serde(default = "probe_every")]
    pub probe_every: usize,
    /// Teams a probe samples from BERTeam (without noise), each playing every fixed team once
    /// on a random side. Default 8 (8 × 28 games in 2v2).
    #[serde(default = "probe_teams")]
    pub probe_teams: usize,
    /// BERTeam's favourite partners recorded at the last this-many probes
    /// (`History::partners`, one agent a probe) are never replaced, besides this generation's
    /// ([`BreedingConfig::protect_partners`]): a slot that was the partner until recently
    /// stays when the selector's distribution flattens and the favourite changes from one
    /// generation to the next. Needs `probe_every` > 0. Default 0 (the research protects only
    /// the captain-Elo elite).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub protect_probed_partners: usize,
    /// A second BERTeam, the rater, trained on the same schedule on every team's outcome
    /// weighted by its inverse formation probability with this cap (the weight of
    /// [`TeamTrainingConfig::ipw_cap`]), from streams of its own. It forms no teams, so the
    /// run's training is the same with it or without it; the analysis reports its selection
    /// beside BERTeam's. BERTeam's buffer counts wins, so the partners it favours, which play
    /// most, win most (`docs/coevolve/study.md`); the rater's weights count how often a team
    /// wins when it plays. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rater_ipw_cap: Option<f64>,
    /// A rater (as [`CoevolutionConfig::rater_ipw_cap`]'s) that learns instead from this many
    /// extra games a generation between uniformly formed teams: every member of both teams
    /// drawn uniformly and independently from the population (so every ordered team is as
    /// likely, the IPW's uniform team), played on the generation's starting weights, on streams
    /// of their own, each team's outcome weighted 1. Nobody learns from these games, so the
    /// run's training is the same with them or without them; their winners are free of the
    /// formation bias of BERTeam's buffer (`docs/coevolve/study.md`). Default 0: none.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rater_games: usize,
    /// BERTeam learns from this many extra games a generation between uniformly formed teams
    /// (drawn and played as [`CoevolutionConfig::rater_games`]'s) instead of from the
    /// training games, which it still forms: its buffer counts how often a team wins when it
    /// plays, not how often it was formed. Nobody learns from these games, but BERTeam's
    /// choices, and so the training, change. Default 0: BERTeam learns from the training
    /// games, as the research's.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub berteam_games: usize,
    /// The rater's buffer capacity; `None` (the default) is BERTeam's
    /// ([`TeamTrainingConfig::capacity`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rater_capacity: Option<usize>,
    /// Samples per rater update; `None` (the default) is BERTeam's
    /// ([`TeamTrainingConfig::batch_size`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rater_batch_size: Option<usize>,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn probe_every() -> usize {
    100
}

fn probe_teams() -> usize {
    8
}

/// The most teams one probe may sample.
const MAX_PROBE_TEAMS: usize = 10_000;

/// The most games between uniformly formed teams a generation may play (for the rater or
/// BERTeam).
const MAX_UNIFORM_GAMES: usize = 10_000;

/// The largest buffer and batch a rater may have.
const MAX_RATER_BUFFER: usize = 10_000_000;

/// The game of the recorded coevolution run: the research configuration with keepout 15 and
/// the untag-radius patch it assumed (spec §5.9).
pub fn recorded_run_game() -> CtfConfig {
    CtfConfig {
        flag_keepout: 15.0,
        untag_radius_patch: true,
        ..CtfConfig::default()
    }
}

/// A named starting point for a run's settings (`berteam coevolve --preset`); every option
/// given beside it overrides the preset's value.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The research's recorded coevolution run as this project has always run it (spec §8):
    /// keepout 15 with the untag patch, SB3's timeout bootstrap, no shaping. Its state
    /// digests are kept from one version to the next.
    Recorded,
    /// The study's setting (`docs/coevolve/study.md`): the recorded run with the research
    /// tournament's game (keepout 5, no untag patch), the 420-step timeout terminal (as the
    /// research's rollouts saw it) and potential-based shaping of weight 1. The default: the
    /// only setting of the study whose populations kept capturing (two seeds of two).
    #[default]
    Capture,
}

impl Preset {
    /// Every preset, for listings.
    pub const ALL: [Preset; 2] = [Preset::Recorded, Preset::Capture];

    /// The name the command line uses.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Recorded => "recorded",
            Preset::Capture => "capture",
        }
    }

    /// The preset's settings.
    pub fn config(self) -> CoevolutionConfig {
        match self {
            Preset::Recorded => CoevolutionConfig::new(50, Vec::new(), recorded_run_game()),
            Preset::Capture => {
                let mut c = CoevolutionConfig::new(50, Vec::new(), CtfConfig::default());
                c.ppo.timeout_bootstrap = false;
                c.ppo.potential_shaping = 1.0;
                c
            }
        }
    }
}

impl Default for CoevolutionConfig {
    /// The default preset's settings ([`Preset::Capture`]).
    fn default() -> Self {
        Preset::default().config()
    }
}

impl CoevolutionConfig {
    /// The recorded run's settings (SB3's PPO: timeout bootstrapped, no shaping) for a
    /// population of `ppo_agents` learners plus `fixed` members playing `game`; the presets
    /// ([`Preset::config`]) start from it.
    pub fn new(ppo_agents: usize, fixed: Vec<FixedAgent>, game: CtfConfig) -> Self {
        Self {
            generations: 8000,
            seed: 0,
            ppo: PpoConfig::new(game.obs_len(), mctf::NUM_ACTIONS),
            model: BerteamConfig::new(ppo_agents + fixed.len()),
            ppo_agents,
            dqn_agents: 0,
            defence_agents: 0,
            dqn: None,
            fixed,
            game,
            breeding: BreedingConfig::default(),
            team_training: TeamTrainingConfig::default(),
            k_captain: 32.0,
            k_member: 0.0,
            snapshot_every: 100,
            probe_every: probe_every(),
            probe_teams: probe_teams(),
            protect_probed_partners: 0,
            rater_ipw_cap: None,
            rater_games: 0,
            berteam_games: 0,
            rater_capacity: None,
            rater_batch_size: None,
        }
    }

    /// Whether the run trains a rater (by inverse formation weights or from games of its own).
    pub fn has_rater(&self) -> bool {
        self.rater_ipw_cap.is_some() || self.rater_games > 0
    }

    /// The rater's schedule and buffer: BERTeam's, with the rater's own capacity and batch
    /// size where given.
    pub fn rater_training(&self) -> TeamTrainingConfig {
        let t = &self.team_training;
        TeamTrainingConfig {
            capacity: self.rater_capacity.unwrap_or(t.capacity),
            batch_size: self.rater_batch_size.unwrap_or(t.batch_size),
            ..t.clone()
        }
    }

    /// Whether a run made with these settings (`self`, a checkpoint's) trains as one asked
    /// for with `asked`: equal but for the length and the measurements' cadence, which draw
    /// from streams of their own (but `probe_every` where the probes' partners are protected,
    /// which makes the probes part of the training).
    pub fn trains_as(&self, asked: &Self) -> bool {
        let probes_train = self.protect_probed_partners > 0;
        let aligned = Self {
            generations: asked.generations,
            snapshot_every: asked.snapshot_every,
            probe_every: if probes_train {
                self.probe_every
            } else {
                asked.probe_every
            },
            probe_teams: asked.probe_teams,
            ..self.clone()
        };
        aligned == *asked
    }

    /// Agents in the population.
    pub fn population(&self) -> usize {
        self.learners() + self.fixed.len()
    }

    /// The learning agents (PPO, then DQN): the first slots of the population.
    pub fn learners(&self) -> usize {
        self.ppo_agents + self.dqn_agents
    }

    /// Whether `slot` is one of the [`defence_agents`](Self::defence_agents) (the last PPO
    /// slots).
    pub fn is_defence_slot(&self, slot: usize) -> bool {
        (self.ppo_agents.saturating_sub(self.defence_agents)..self.ppo_agents).contains(&slot)
    }

    /// The settings of the PPO agent in `slot`: `ppo`, with [`Potential::Defence`] in the
    /// defence slots.
    pub fn ppo_config(&self, slot: usize) -> PpoConfig {
        let mut ppo = self.ppo.clone();
        if self.is_defence_slot(slot) {
            ppo.shaping_potential = Potential::Defence;
        }
        ppo
    }

    /// The DQN agents' settings: `dqn`, or the defaults for the game.
    pub fn dqn_config(&self) -> DqnConfig {
        self.dqn
            .clone()
            .unwrap_or_else(|| DqnConfig::new(self.game.obs_len(), mctf::NUM_ACTIONS))
    }

    /// Games per generation: every agent is captain once, so half the population (an odd
    /// one out sits the generation out as captain).
    pub fn games_per_generation(&self) -> usize {
        self.population() / 2
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), CoevolutionError> {
        let bad = |m: String| Err(CoevolutionError::Config(m));
        if self.probe_every > 0 && !(1..=MAX_PROBE_TEAMS).contains(&self.probe_teams) {
            return bad(format!(
                "probe_teams {} must lie in 1..={MAX_PROBE_TEAMS}",
                self.probe_teams
            ));
        }
        self.validate_raters()?;
        if self.protect_probed_partners > 0 && self.probe_every == 0 {
            return bad(format!(
                "protect_probed_partners {} needs probes (probe_every > 0)",
                self.protect_probed_partners
            ));
        }
        self.game
            .validate()
            .map_err(|e| CoevolutionError::Config(e.to_string()))?;
        self.ppo.validate().map_err(CoevolutionError::Config)?;
        self.model.validate().map_err(CoevolutionError::Config)?;
        if self.generations > 10_000_000 {
            return bad(format!(
                "{} generations are above the limit of 10,000,000",
                self.generations
            ));
        }
        self.validate_population()?;
        self.team_training
            .validate()
            .map_err(CoevolutionError::Config)?;
        self.breeding
            .validate(self.population())
            .map_err(CoevolutionError::Config)?;
        crate::population::check_elo_steps(&[self.k_captain, self.k_member])
            .map_err(CoevolutionError::Config)?;
        if self.generations == 0 {
            return bad("generations must be at least 1".into());
        }
        Ok(())
    }

    /// The rater's and the uniformly formed games' settings ([`Self::validate`]'s part).
    fn validate_raters(&self) -> Result<(), CoevolutionError> {
        let bad = |m: String| Err(CoevolutionError::Config(m));
        if let Some(cap) = self.rater_ipw_cap.filter(|c| !(c.is_finite() && *c > 0.0)) {
            return bad(format!(
                "the rater's IPW cap ({cap}) must be positive and finite"
            ));
        }
        for (name, games) in [
            ("rater_games", self.rater_games),
            ("berteam_games", self.berteam_games),
        ] {
            if games > MAX_UNIFORM_GAMES {
                return bad(format!(
                    "{name} {games} is above the limit of {MAX_UNIFORM_GAMES} a generation"
                ));
            }
        }
        for (name, value) in [
            ("rater_capacity", self.rater_capacity),
            ("rater_batch_size", self.rater_batch_size),
        ] {
            match value {
                Some(v) if !self.has_rater() => {
                    return bad(format!(
                        "{name} {v} needs a rater (rater_games or rater_ipw_cap)"
                    ))
                }
                Some(v) if !(1..=MAX_RATER_BUFFER).contains(&v) => {
                    return bad(format!("{name} {v} must lie in 1..={MAX_RATER_BUFFER}"))
                }
                _ => {}
            }
        }
        if self.berteam_games > 0 && self.rater_games > 0 {
            return bad(
                "BERTeam (berteam_games) and the rater (rater_games) cannot both learn from \
                 uniformly formed games: the rater would repeat BERTeam"
                    .into(),
            );
        }
        if self.berteam_games > 0 && self.team_training.ipw_cap.is_some() {
            return bad(
                "BERTeam's IPW cap weighs the teams it forms; with berteam_games it learns \
                 from uniformly formed teams, which weigh 1"
                    .into(),
            );
        }
        if self.rater_games > 0 && self.rater_ipw_cap.is_some() {
            return bad(
                "a rater learns either from the training games (rater_ipw_cap) or from games of \
                 its own (rater_games), not both"
                    .into(),
            );
        }
        Ok(())
    }

    /// The population's size and roles against BERTeam, then its learners' networks
    /// ([`Self::validate`]'s part).
    fn validate_population(&self) -> Result<(), CoevolutionError> {
        let bad = |m: String| Err(CoevolutionError::Config(m));
        if self.population() < 2 {
            return bad("the population needs at least 2 agents".into());
        }
        if self.defence_agents > self.ppo_agents {
            return bad(format!(
                "defence_agents ({}) cannot exceed the PPO agents ({})",
                self.defence_agents, self.ppo_agents
            ));
        }
        if self.defence_agents > 0 && self.ppo.potential_shaping == 0.0 {
            return bad(
                "defence_agents shape their rewards with the defence potential, which needs \
                 potential_shaping > 0"
                    .into(),
            );
        }
        if self.ppo_agents + self.dqn_agents == 0 {
            return bad(
                "the population needs at least one learner (PPO or DQN agents): fixed members \
                 alone never change"
                    .into(),
            );
        }
        if self.population() > MAX_POPULATION {
            return bad(format!(
                "a population of {} is more than this implementation supports ({MAX_POPULATION})",
                self.population()
            ));
        }
        // The snapshots and the analysis enumerate every ordered team.
        let teams = (self.population() as f64).powi(self.game.team_size as i32);
        if teams > MAX_ENUMERATED_TEAMS {
            return bad(format!(
                "{}^{} ordered teams are too many to enumerate for the analysis (limit {MAX_ENUMERATED_TEAMS:e})",
                self.population(),
                self.game.team_size
            ));
        }
        if self.model.num_agents != self.population() {
            return bad(format!(
                "BERTeam's network has {} agents, the population {}",
                self.model.num_agents,
                self.population()
            ));
        }
        self.validate_networks()
    }

    /// The learners' networks against the game ([`Self::validate`]'s part).
    fn validate_networks(&self) -> Result<(), CoevolutionError> {
        let bad = |m: String| Err(CoevolutionError::Config(m));
        if self.ppo.net.obs_len != self.game.obs_len()
            || self.ppo.net.n_actions != mctf::NUM_ACTIONS
        {
            return bad(format!(
                "the PPO network takes {} observations and {} actions, the game gives {} and {}",
                self.ppo.net.obs_len,
                self.ppo.net.n_actions,
                self.game.obs_len(),
                mctf::NUM_ACTIONS
            ));
        }
        if self.dqn_agents > 0 {
            let dqn = self.dqn_config();
            dqn.validate().map_err(CoevolutionError::Config)?;
            if dqn.obs_len != self.game.obs_len() || dqn.n_actions != mctf::NUM_ACTIONS {
                return bad(format!(
                    "the DQN network takes {} observations and {} actions, the game gives {} and {}",
                    dqn.obs_len,
                    dqn.n_actions,
                    self.game.obs_len(),
                    mctf::NUM_ACTIONS
                ));
            }
        }
        Ok(())
    }
}
