//! Training one PPO agent against a fixed team (`berteam train-ppo`): does PPO learn Marine CTF?
//!
//! The agent plays member 0 of its team; its teammates (`team_size − 1` of them, one in the
//! research's 2v2 game) are itself (more actors on the same weights, all recording) or copies of
//! one fixed agent. It plays blue in even games and red in odd ones. The game is
//! [`TrainPpoConfig::game`] (the research's by default).
//! Games run in rounds of `games_per_round` in parallel on the weights from the start of the
//! round, each on its own generator; the records then go to the agent in game order, so the run
//! does not depend on the thread count. Before and after training, `eval_games` games on frozen
//! weights (stochastic actions, as in training) measure the untrained and trained agent.

use berteam_arena::{play_round, Seed};
use berteam_ppo::{PpoAgent, PpoConfig, PpoError};
use mctf::{CtfConfig, FixedAgent, GameError, GameOptions, RewardFn};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::member::{Player, Record};

/// Why training stopped.
#[derive(Debug, Error)]
pub enum TrainPpoError {
    /// Invalid settings.
    #[error("train-ppo: {0}")]
    Config(String),
    /// The agent failed.
    #[error(transparent)]
    Ppo(#[from] PpoError),
    /// A game could not be played.
    #[error(transparent)]
    Game(#[from] GameError),
}

/// Who plays beside the learning agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Teammate {
    /// The agent itself (both members learn into the same agent).
    Itself,
    /// A fixed agent.
    Fixed(FixedAgent),
}

/// The run's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainPpoConfig {
    /// The opposing team.
    pub opponents: Vec<FixedAgent>,
    /// The teammate.
    pub teammate: Teammate,
    /// Env steps of training (each step gives one transition per learning seat).
    pub env_steps: u64,
    /// Seed of the run.
    pub seed: u64,
    /// Games played in parallel on the same weights. Default 16.
    pub games_per_round: usize,
    /// Games per point of the learning curve. Default 100.
    pub window: usize,
    /// Games of the before and after evaluations. Default 300.
    pub eval_games: usize,
    /// PPO settings (SB3 defaults); the networks' input is the game's observation.
    pub ppo: PpoConfig,
    /// The game. Default: the research's (`CtfConfig::default()`, 2v2).
    #[serde(default)]
    pub game: CtfConfig,
}

impl TrainPpoConfig {
    /// Defaults: 2v2 against `opponents`, 500,000 env steps.
    pub fn new(opponents: Vec<FixedAgent>, teammate: Teammate) -> Self {
        Self {
            opponents,
            teammate,
            env_steps: 500_000,
            seed: 0,
            games_per_round: 16,
            window: 100,
            eval_games: 300,
            ppo: PpoConfig::mctf(),
            game: CtfConfig::default(),
        }
    }

    fn validate(&self) -> Result<(), TrainPpoError> {
        let bad = |m: &str| Err(TrainPpoError::Config(m.into()));
        self.game
            .validate()
            .map_err(|e| TrainPpoError::Config(format!("game: {e}")))?;
        if self.opponents.len() != self.game.team_size {
            return Err(TrainPpoError::Config(format!(
                "the opposing team has {} members (the game's team size), got {}",
                self.game.team_size,
                self.opponents.len()
            )));
        }
        if self.ppo.net.obs_len != self.game.obs_len() {
            return Err(TrainPpoError::Config(format!(
                "the PPO networks read {} observation values, the game gives {}",
                self.ppo.net.obs_len,
                self.game.obs_len()
            )));
        }
        if self.game.team_size == 1 && matches!(self.teammate, Teammate::Fixed(_)) {
            return bad("a fixed teammate needs teams of two or more (the game's team_size is 1)");
        }
        if self.env_steps > 10_000_000_000 || self.games_per_round > 100_000 {
            return bad("env steps are limited to 1e10 and games per round to 100,000");
        }
        if self.eval_games > 1_000_000 || self.window > 1_000_000 {
            return bad("evaluation games and the window are limited to 1,000,000");
        }
        if self.games_per_round == 0 || self.window == 0 || self.eval_games == 0 {
            return bad("games per round, window and evaluation games must be at least 1");
        }
        self.ppo.validate().map_err(TrainPpoError::Config)
    }
}

/// Outcomes of a set of games from the agent's side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Outcomes {
    /// Games.
    pub games: usize,
    /// Env steps played.
    pub env_steps: u64,
    /// Fraction won.
    pub win: f64,
    /// Fraction tied.
    pub tie: f64,
    /// Fraction lost.
    pub loss: f64,
    /// Mean undiscounted `custom_rew2` return per learning seat.
    pub mean_return: f64,
}

impl Outcomes {
    fn add(&mut self, g: &GameOutcome) {
        self.games += 1;
        self.env_steps += g.steps;
        self.win += f64::from(u8::from(g.score == 1.0));
        self.tie += f64::from(u8::from(g.score == 0.5));
        self.loss += f64::from(u8::from(g.score == 0.0));
        self.mean_return += g.ret;
    }

    fn finish(mut self) -> Self {
        let n = self.games.max(1) as f64;
        self.win /= n;
        self.tie /= n;
        self.loss /= n;
        self.mean_return /= n;
        self
    }
}

/// One point of the learning curve: the outcomes of a window of training games.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Env steps of training at the end of the window.
    pub env_steps: u64,
    /// Training games at the end of the window.
    pub games: usize,
    /// The window's outcomes.
    pub outcomes: Outcomes,
}

/// Everything a run reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainPpoReport {
    /// The settings.
    pub config: TrainPpoConfig,
    /// The untrained agent.
    pub untrained: Outcomes,
    /// The trained agent.
    pub trained: Outcomes,
    /// The learning curve.
    pub curve: Vec<CurvePoint>,
    /// PPO updates run.
    pub updates: u64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
}

struct GameOutcome {
    score: f64,
    steps: u64,
    ret: f64,
    records: Vec<berteam_ppo::EpisodeRecord>,
}

/// Stream keys of the run's generators.
const AGENT_STREAM: u64 = 0;
const TRAIN_STREAM: u64 = 1;
const EVAL_STREAM: u64 = 2;

/// Plays games `first..first + count` in parallel on the agent's current weights (game `g` on
/// `seed.rng(g)`, blue when `g` is even), every player rewarded by `custom_rew2`.
fn play_games(
    config: &TrainPpoConfig,
    agent: &PpoAgent,
    seed: Seed,
    first: u64,
    count: u64,
) -> Result<Vec<GameOutcome>, TrainPpoError> {
    let game_cfg = &config.game;
    let mut games = Vec::with_capacity(count as usize);
    for g in first..first + count {
        let mut own = vec![Player::Ppo(agent.actor(false)?)];
        for _ in 1..game_cfg.team_size {
            own.push(match config.teammate {
                Teammate::Itself => Player::Ppo(agent.actor(false)?),
                Teammate::Fixed(a) => Player::fixed(a, game_cfg),
            });
        }
        let theirs = config.opponents.iter().map(|&a| Player::fixed(a, game_cfg));
        games.push(if g % 2 == 0 {
            own.into_iter().chain(theirs).collect()
        } else {
            theirs.chain(own).collect::<Vec<_>>()
        });
    }
    let options = GameOptions {
        reward: RewardFn::CustomRew2,
        ..GameOptions::default()
    };
    let played = play_round(game_cfg, options, games, seed, first, &|| {})?;
    Ok(played
        .into_iter()
        .enumerate()
        .map(|(i, (result, seats))| {
            let records: Vec<_> = seats
                .into_iter()
                .filter_map(|p| match p.into_record() {
                    Some(Record::Ppo(r)) => Some(r),
                    _ => None,
                })
                .collect();
            let ret =
                records.iter().map(|r| r.reward_sum()).sum::<f64>() / records.len().max(1) as f64;
            let blue = (first + i as u64).is_multiple_of(2);
            GameOutcome {
                score: if blue {
                    result.blue_outcome
                } else {
                    1.0 - result.blue_outcome
                },
                steps: result.steps as u64,
                ret,
                records,
            }
        })
        .collect())
}

fn evaluate(config: &TrainPpoConfig, agent: &PpoAgent) -> Result<Outcomes, TrainPpoError> {
    let seed = Seed(config.seed).derive(EVAL_STREAM);
    let games = play_games(config, agent, seed, 0, config.eval_games as u64)?;
    let mut o = Outcomes::default();
    games.iter().for_each(|g| o.add(g));
    Ok(o.finish())
}

/// A training run in progress: everything needed to continue it exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainPpoRun {
    config: TrainPpoConfig,
    agent: PpoAgent,
    untrained: Outcomes,
    steps: u64,
    games: u64,
    curve: Vec<CurvePoint>,
    window: Outcomes,
    /// Wall-clock seconds of earlier processes (a resumed run adds its own).
    seconds_before: f64,
}

/// The part of a run saved as JSON (the agent goes in a section of its own).
#[derive(Serialize, Deserialize)]
struct RunHeader {
    config: TrainPpoConfig,
    untrained: Outcomes,
    steps: u64,
    games: u64,
    curve: Vec<CurvePoint>,
    window: Outcomes,
    seconds: f64,
}

const MAGIC: &[u8; 8] = b"BTPPOTR\x01";

impl TrainPpoRun {
    /// A fresh run: a new agent, measured before training.
    pub fn new(config: TrainPpoConfig) -> Result<Self, TrainPpoError> {
        config.validate()?;
        let agent = PpoAgent::new(config.ppo.clone(), Seed(config.seed).derive(AGENT_STREAM).0)?;
        let untrained = evaluate(&config, &agent)?;
        Ok(Self {
            config,
            agent,
            untrained,
            steps: 0,
            games: 0,
            curve: Vec::new(),
            window: Outcomes::default(),
            seconds_before: 0.0,
        })
    }

    /// Env steps trained so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Whether training is done.
    pub fn finished(&self) -> bool {
        self.steps >= self.config.env_steps
    }

    /// One round of games in parallel, then the agent learns from them in game order.
    pub fn step_round(&mut self) -> Result<(), TrainPpoError> {
        let seed = Seed(self.config.seed).derive(TRAIN_STREAM);
        let n = self.config.games_per_round as u64;
        let round = play_games(&self.config, &self.agent, seed, self.games, n)?;
        for g in &round {
            for rec in &g.records {
                self.agent.absorb(rec)?;
            }
            self.steps += g.steps;
            self.games += 1;
            self.window.add(g);
            if self.window.games == self.config.window {
                self.curve.push(CurvePoint {
                    env_steps: self.steps,
                    games: self.games as usize,
                    outcomes: std::mem::take(&mut self.window).finish(),
                });
            }
        }
        Ok(())
    }

    /// Measures the trained agent; returns it and the report (`seconds`: this process's
    /// wall-clock time, added to the earlier processes').
    pub fn finish(self, seconds: f64) -> Result<(PpoAgent, TrainPpoReport), TrainPpoError> {
        let trained = evaluate(&self.config, &self.agent)?;
        let report = TrainPpoReport {
            config: self.config,
            untrained: self.untrained,
            trained,
            curve: self.curve,
            updates: self.agent.updates(),
            wall_seconds: self.seconds_before + seconds,
        };
        Ok((self.agent, report))
    }

    /// The run as bytes, `seconds` being this process's time so far.
    pub fn to_bytes(&self, seconds: f64) -> Vec<u8> {
        let header = RunHeader {
            config: self.config.clone(),
            untrained: self.untrained,
            steps: self.steps,
            games: self.games,
            curve: self.curve.clone(),
            window: self.window,
            seconds: self.seconds_before + seconds,
        };
        let header = serde_json::to_vec(&header).expect("a header serialises");
        berteam_io::frame(MAGIC, &[&header, &self.agent.to_bytes()])
    }

    /// Restores a run; `config` must equal the saved one except for `env_steps`, which may
    /// grow.
    pub fn from_bytes(bytes: &[u8], config: &TrainPpoConfig) -> Result<Self, TrainPpoError> {
        let bad = |m: String| TrainPpoError::Config(format!("checkpoint: {m}"));
        let sections = berteam_io::unframe(MAGIC, bytes).map_err(bad)?;
        let [header, agent] = sections[..] else {
            return Err(bad("expected two sections".into()));
        };
        let h: RunHeader =
            serde_json::from_slice(header).map_err(|e| bad(format!("bad header: {e}")))?;
        let saved = TrainPpoConfig {
            env_steps: config.env_steps,
            ..h.config.clone()
        };
        if saved != *config {
            return Err(bad(
                "it was made with other settings (only --steps may change on --resume)".into(),
            ));
        }
        if config.env_steps < h.config.env_steps {
            return Err(bad(format!(
                "it was trained to {} env steps; --steps {} would shorten it (--steps may only \
                 grow on --resume)",
                h.config.env_steps, config.env_steps
            )));
        }
        // Every game has at least one step.
        if h.games > h.steps {
            return Err(bad(format!(
                "it counts {} games in {} env steps",
                h.games, h.steps
            )));
        }
        let agent = PpoAgent::from_bytes(agent)?;
        if *agent.config() != config.ppo {
            return Err(bad("its agent has other PPO settings".into()));
        }
        Ok(Self {
            config: config.clone(),
            agent,
            untrained: h.untrained,
            steps: h.steps,
            games: h.games,
            curve: h.curve,
            window: h.window,
            seconds_before: h.seconds,
        })
    }
}

/// Trains to the end in memory; `on_round(env_steps)` is called after every round. Returns the
/// trained agent and the report.
pub fn train_ppo(
    config: &TrainPpoConfig,
    on_round: &dyn Fn(u64),
) -> Result<(PpoAgent, TrainPpoReport), TrainPpoError> {
    let started = std::time::Instant::now();
    let mut run = TrainPpoRun::new(config.clone())?;
    while !run.finished() {
        run.step_round()?;
        on_round(run.steps());
    }
    run.finish(started.elapsed().as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpoint_counting_more_games_than_steps_or_cut_short_is_refused() {
        let opponents = vec![FixedAgent::AttackerEasy, FixedAgent::DefenderEasy];
        let config = TrainPpoConfig {
            eval_games: 2,
            ..TrainPpoConfig::new(opponents, Teammate::Fixed(FixedAgent::DefenderHard))
        };
        let run = TrainPpoRun::new(config.clone()).unwrap();
        let bytes = run.to_bytes(0.0);
        assert!(TrainPpoRun::from_bytes(&bytes, &config).is_ok());
        let sections = berteam_io::unframe(MAGIC, &bytes).unwrap();
        let mut header: serde_json::Value = serde_json::from_slice(sections[0]).unwrap();
        header["games"] = u64::MAX.into();
        let header = serde_json::to_vec(&header).unwrap();
        let damaged = berteam_io::frame(MAGIC, &[&header, sections[1]]);
        let err = TrainPpoRun::from_bytes(&damaged, &config).err().unwrap();
        assert!(err.to_string().contains("games in 0 env steps"), "{err}");
        // --steps may grow on a resume, not shrink.
        let longer = TrainPpoConfig {
            env_steps: config.env_steps + 1,
            ..config.clone()
        };
        assert!(TrainPpoRun::from_bytes(&bytes, &longer).is_ok());
        let shorter = TrainPpoConfig {
            env_steps: config.env_steps - 1,
            ..config.clone()
        };
        let err = TrainPpoRun::from_bytes(&bytes, &shorter).err().unwrap();
        assert!(err.to_string().contains("may only grow"), "{err}");
    }
}
