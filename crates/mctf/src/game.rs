//! Playing one game between two teams of policies.

use serde::Serialize;
use thiserror::Error;

use crate::action::Action;
use crate::config::{ConfigError, CtfConfig};
use crate::env::CtfEnv;
use crate::policy::{Decision, Feedback, GameRng, Policy};
use crate::reward::RewardFn;
use crate::score::Score;
use crate::team::PlayerId;
use crate::trajectory::{Snapshot, Trajectory};

/// What to record while playing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GameOptions {
    /// Keep every player's observation sequence (one per step, the reset observation
    /// excluded, as the research's `obs_record`).
    pub record_observations: bool,
    /// Keep the full trajectory (states, actions, flags, scores at every step).
    pub record_trajectory: bool,
    /// The reward function given to every player (learners read it from their feedback).
    pub reward: RewardFn,
}

/// Why a game could not be played.
#[derive(Debug, Error, PartialEq)]
pub enum GameError {
    /// The config is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Not one policy per player.
    #[error("a {team_size}v{team_size} game needs {} policies, got {got}", 2 * team_size)]
    PolicyCount {
        /// Players per team.
        team_size: usize,
        /// Policies given.
        got: usize,
    },
}

/// Every player's observation sequence.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ObservationRecord {
    /// Length of one observation.
    pub obs_len: usize,
    /// By player: the observations of steps 1, 2, …, concatenated.
    pub per_player: Vec<Vec<f32>>,
}

impl ObservationRecord {
    /// Player `p`'s observation after step `t` (1-based, as in the trajectory).
    pub fn get(&self, p: PlayerId, t: usize) -> &[f32] {
        &self.per_player[p.0][(t - 1) * self.obs_len..t * self.obs_len]
    }

    /// Number of recorded steps.
    pub fn steps(&self) -> usize {
        self.per_player
            .first()
            .map_or(0, |v| v.len() / self.obs_len.max(1))
    }
}

/// The result of one game.
#[derive(Debug, Clone, PartialEq)]
pub struct GameResult {
    /// 1 blue won, 0.5 tie, 0 red won.
    pub blue_outcome: f64,
    /// Env steps played.
    pub steps: usize,
    /// Final score counters.
    pub score: Score,
    /// Observation sequences, if recorded.
    pub observations: Option<ObservationRecord>,
    /// The trajectory, if recorded.
    pub trajectory: Option<Trajectory>,
}

/// Plays one game in a fresh env: `policies[0..n]` are blue, `policies[n..2n]` red. Every
/// player acts on its latest observation each step until the game is terminated or
/// truncated; every random draw comes from `rng`, in player order.
pub fn play_game(
    cfg: &CtfConfig,
    policies: &mut [&mut dyn Policy],
    rng: &mut GameRng,
    options: GameOptions,
) -> Result<GameResult, GameError> {
    let mut env = CtfEnv::new(cfg.clone())?;
    if policies.len() != cfg.num_players() {
        return Err(GameError::PolicyCount {
            team_size: cfg.team_size,
            got: policies.len(),
        });
    }
    env.set_rewards(options.reward);
    let n = policies.len();
    let mut actions = vec![Action::STOP; n];
    let mut observations = options.record_observations.then(|| ObservationRecord {
        obs_len: cfg.obs_len(),
        per_player: vec![Vec::new(); n],
    });
    let mut trajectory = options
        .record_trajectory
        .then(|| vec![Snapshot::capture(&env, None, false)]);
    loop {
        for (i, policy) in policies.iter_mut().enumerate() {
            let player = PlayerId(i);
            let decision = Decision {
                obs: env.observation(player),
                normalizer: env.normalizer(),
                player,
                team: player.team(cfg.team_size),
            };
            actions[i] = policy.act(&decision, rng);
        }
        env.step(&actions)
            .expect("a running game with one action per player");
        let (terminated, truncated) = (env.terminated(), env.truncated());
        for (i, policy) in policies.iter_mut().enumerate() {
            let next_obs = env.observation(PlayerId(i));
            policy.observe(&Feedback {
                next_obs,
                reward: env.rewards()[i],
                terminated,
                truncated,
            });
            if let Some(rec) = observations.as_mut() {
                rec.per_player[i].extend_from_slice(next_obs);
            }
        }
        if let Some(t) = trajectory.as_mut() {
            t.push(Snapshot::capture(&env, Some(&actions), false));
        }
        if terminated || truncated {
            break;
        }
    }
    Ok(GameResult {
        blue_outcome: env.score().blue_outcome(),
        steps: env.steps(),
        score: *env.score(),
        observations,
        trajectory,
    })
}
