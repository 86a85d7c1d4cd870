//! A PPO agent: the learner (networks, optimiser, rollout buffer, generator) and the actors it
//! hands to games.
//!
//! Games run in parallel on snapshots of the weights ([`PpoAgent::actor`]); each actor records
//! its own transitions with its own reward. After the games, the caller gives the records back
//! in a fixed order ([`PpoAgent::absorb`]); the agent appends them to its rollout buffer and runs
//! an update each time the buffer fills, as the research does (spec §5.6). Results therefore do
//! not depend on how many games ran at once.
//!
//! Episode ends: a terminated game is not bootstrapped; a game truncated at the time limit adds
//! (unless `PpoConfig::timeout_bootstrap` is off, the research's behaviour)
//! `γ·V(final observation)` to the last reward (SB3's time-limit handling). When the buffer fills
//! in the middle of a game, the update bootstraps from the value of the game's next observation,
//! recorded when it was seen (the original bootstraps from a stale observation, spec §9.16).
//! The transitions after an update were collected with the weights from before it, as in the
//! research (every game of an epoch uses the weights from its start).

use std::sync::Arc;

use mctf::{Action, Decision, Feedback, GameRng, Policy};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::actor_critic::{ActorCritic, Scratch};
use crate::ppo::{update, Optimizer, Potential, PpoConfig, UpdateStats};
use crate::rollout::{BufferEnd, RolloutBuffer, Step};
use berteam_kernels::mlp::{ForwardCache, Mlp};

/// Why an agent could not be built or loaded.
#[derive(Debug, Error)]
pub enum PpoError {
    /// Invalid settings.
    #[error("PPO config: {0}")]
    Config(String),
    /// A saved agent could not be read.
    #[error("PPO agent file: {0}")]
    Load(String),
}

/// One game's transitions of one player, in order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Observations `[steps][obs_len]`.
    pub obs: Vec<f32>,
    /// Actions.
    pub actions: Vec<u32>,
    /// Log-probabilities of the actions.
    pub log_probs: Vec<f32>,
    /// Value estimates of the observations.
    pub values: Vec<f32>,
    /// Rewards (the last one includes `γ·V(final)` after a truncation).
    pub rewards: Vec<f32>,
    /// The episode is over (terminated or truncated).
    pub ended: bool,
    /// The episode was truncated at the time limit.
    pub truncated: bool,
    /// The `γ·V(final)` term added to the last reward after a truncation.
    pub bootstrap: f32,
    /// The potential-based shaping added to the rewards, summed.
    #[serde(default)]
    pub shaping: f32,
}

/// Steps a record reserves memory for up front (a full-length research game is 420).
const RESERVED_STEPS: usize = 421;

impl EpisodeRecord {
    /// An empty record with room for `steps` steps of `obs_len` observations.
    pub fn with_capacity(steps: usize, obs_len: usize) -> Self {
        Self {
            obs: Vec::with_capacity(steps * obs_len),
            actions: Vec::with_capacity(steps),
            log_probs: Vec::with_capacity(steps),
            values: Vec::with_capacity(steps),
            rewards: Vec::with_capacity(steps),
            ..Self::default()
        }
    }

    /// Steps recorded.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Transition `t` (the first of the episode at `t = 0`).
    pub fn step(&self, t: usize) -> Step<'_> {
        let d = self.obs.len() / self.len().max(1);
        Step {
            obs: &self.obs[t * d..(t + 1) * d],
            action: self.actions[t],
            reward: self.rewards[t],
            value: self.values[t],
            log_prob: self.log_probs[t],
            episode_start: t == 0,
        }
    }

    /// The undiscounted return of the game's own rewards (the bootstrap term of a truncation
    /// and the shaping excluded).
    pub fn reward_sum(&self) -> f64 {
        self.rewards.iter().map(|&r| r as f64).sum::<f64>()
            - self.bootstrap as f64
            - self.shaping as f64
    }
}

/// A player in a game, acting from a snapshot of an agent's weights.
#[derive(Debug, Clone)]
pub struct PpoActor {
    net: Arc<ActorCritic>,
    /// The discount of the time-limit bootstrap; `None`: a timeout ends the episode like a
    /// termination (`PpoConfig::timeout_bootstrap` off).
    bootstrap_gamma: Option<f32>,
    /// `(w, γ, Φ)` of the potential-based shaping, when on.
    shaping: Option<(f32, f32, Potential)>,
    deterministic: bool,
    record: Option<EpisodeRecord>,
    scratch: Scratch,
}

impl PpoActor {
    /// An actor on given weights: stochastic and recording, or deterministic (argmax) and not;
    /// `config` says how its records treat a timeout (`timeout_bootstrap`) and whether they
    /// are shaped (`potential_shaping`).
    pub fn new(net: Arc<ActorCritic>, config: &PpoConfig, deterministic: bool) -> Self {
        let obs_len = net.policy.sizes[0];
        Self {
            net,
            bootstrap_gamma: config.timeout_bootstrap.then_some(config.gamma),
            shaping: (config.potential_shaping > 0.0).then_some((
                config.potential_shaping,
                config.gamma,
                config.shaping_potential,
            )),
            deterministic,
            record: (!deterministic).then(|| EpisodeRecord::with_capacity(RESERVED_STEPS, obs_len)),
            scratch: Scratch::default(),
        }
    }

    /// The same actor, still sampling its actions but recording nothing (for evaluation
    /// games whose experience is not learned from).
    pub fn without_record(mut self) -> Self {
        self.record = None;
        self
    }

    /// The transitions recorded so far (none in deterministic mode). The values are filled
    /// in when the episode ends.
    pub fn record(&self) -> Option<&EpisodeRecord> {
        self.record.as_ref()
    }

    /// Takes the recorded transitions, with every value filled in.
    pub fn into_record(mut self) -> Option<EpisodeRecord> {
        self.fill_values(None);
        self.record
    }

    /// Computes the values of the recorded observations not yet valued, in one batched pass
    /// (a decision then costs only the policy network), and after a truncation adds
    /// `γ·V(final_obs)` to the last reward (SB3's time-limit bootstrap).
    fn fill_values(&mut self, final_obs: Option<&[f32]>) {
        let Some(rec) = self.record.as_mut() else {
            return;
        };
        let d = self.net.value.sizes[0];
        let (from, to) = (rec.values.len(), rec.actions.len());
        let mut input = rec.obs[from * d..to * d].to_vec();
        if let Some(obs) = final_obs {
            input.extend_from_slice(obs);
        }
        let n = input.len() / d;
        if n == 0 {
            return;
        }
        let mut cache = ForwardCache::default();
        self.net.value.forward(&input, n, &mut cache);
        let values = cache.output();
        rec.values.extend_from_slice(&values[..to - from]);
        if let (Some(_), Some(gamma)) = (final_obs, self.bootstrap_gamma) {
            let bootstrap = gamma * values[n - 1];
            rec.bootstrap = bootstrap;
            if let Some(last) = rec.rewards.last_mut() {
                *last += bootstrap;
            }
        }
    }
}

impl Policy for PpoActor {
    fn act(&mut self, decision: &Decision<'_>, rng: &mut GameRng) -> Action {
        let out = self
            .net
            .act_one(decision.obs, self.deterministic, rng, &mut self.scratch);
        if let Some(rec) = self.record.as_mut() {
            // The value is computed for the whole episode at once when it ends.
            rec.obs.extend_from_slice(decision.obs);
            rec.actions.push(out.action as u32);
            rec.log_probs.push(out.log_prob);
        }
        // `PpoAgent::actor` checks the network has one output per action.
        Action::new(out.action as u8).unwrap_or(Action::STOP)
    }

    fn observe(&mut self, feedback: &Feedback<'_>) {
        let Some(rec) = self.record.as_mut() else {
            return;
        };
        let mut reward = feedback.reward as f32;
        if let Some((w, gamma, kind)) = self.shaping {
            let d = rec.obs.len() - feedback.next_obs.len();
            let now = potential(&rec.obs[d..], kind);
            let next = if feedback.terminated {
                0.0
            } else {
                potential(feedback.next_obs, kind)
            };
            let f = w * (gamma * next - now);
            rec.shaping += f;
            reward += f;
        }
        rec.rewards.push(reward);
        if feedback.terminated || feedback.truncated {
            rec.ended = true;
            rec.truncated = feedback.truncated && !feedback.terminated;
            let bootstrapped = rec.truncated && self.bootstrap_gamma.is_some();
            self.fill_values(bootstrapped.then_some(feedback.next_obs));
        }
    }
}

/// The shaping potential of a (normalised) Marine CTF observation (`PpoConfig::
/// potential_shaping`, `shaping_potential`).
fn potential(obs: &[f32], kind: Potential) -> f32 {
    use mctf::observation::idx;
    match kind {
        Potential::Own if obs[idx::HAS_FLAG] > 0.0 => 1.0 - obs[idx::OWN_HOME_DISTANCE],
        Potential::Own => -obs[idx::OPPONENT_HOME_DISTANCE],
        Potential::Team => team_potential(obs),
        Potential::ZeroSum => team_potential(obs) - opponents_potential(obs),
        Potential::Defence => -opponents_potential(obs),
    }
}

/// The normalised distance from the other player `j` (its block in the observation) to the
/// point at normalised distance `obs[dist]` and bearing `obs[bearing]` from me.
fn from_other(obs: &[f32], j: usize, dist: usize, bearing: usize) -> f32 {
    use mctf::observation::idx::{self, other};
    let block = idx::OTHERS + j * idx::OTHER_LEN;
    // A normalised distance `n` is `d / H − 1` and a bearing `b / 180°`, the same `H` for
    // every distance, so distances in units of `H` are `n + 1` (law of cosines).
    let (a, c) = (obs[dist] + 1.0, obs[block + other::DISTANCE] + 1.0);
    let angle = (obs[bearing] - obs[block + other::BEARING]) * std::f32::consts::PI;
    (a * a + c * c - 2.0 * a * c * angle.cos()).max(0.0).sqrt() - 1.0
}

/// [`Potential::Team`]: my team's, from my own distances and my teammates' blocks (which come
/// first among the other players).
fn team_potential(obs: &[f32]) -> f32 {
    use mctf::observation::idx;
    if obs[idx::HAS_FLAG] > 0.0 {
        return 1.0 - obs[idx::OWN_HOME_DISTANCE];
    }
    let towards = (idx::OPPONENT_HOME_DISTANCE, idx::OPPONENT_HOME_BEARING);
    let home = (idx::OWN_HOME_DISTANCE, idx::OWN_HOME_BEARING);
    side_potential(
        obs,
        0..teammates(obs),
        home,
        towards,
        obs[idx::OPPONENT_HOME_DISTANCE],
    )
}

/// The opponents' [`Potential::Team`], seen from my observation (their blocks follow the
/// teammates'): their flag home is the one I attack, and they attack mine.
fn opponents_potential(obs: &[f32]) -> f32 {
    use mctf::observation::idx;
    let opponents = teammates(obs)..(obs.len() - idx::OTHERS) / idx::OTHER_LEN;
    let towards = (idx::OWN_HOME_DISTANCE, idx::OWN_HOME_BEARING);
    let home = (idx::OPPONENT_HOME_DISTANCE, idx::OPPONENT_HOME_BEARING);
    side_potential(obs, opponents, home, towards, f32::INFINITY)
}

/// A side's team potential from the other players' blocks `members` (the flag points given
/// as the observation's distance and bearing indices): a carrier's `1 − d(carrier, home)`,
/// else `−min(nearest, min over members of d(member, towards))`, `nearest` being what the
/// side's members outside `members` (me, in my team) already reach.
fn side_potential(
    obs: &[f32],
    members: std::ops::Range<usize>,
    home: (usize, usize),
    towards: (usize, usize),
    nearest: f32,
) -> f32 {
    use mctf::observation::idx::{self, other};
    let carries = |j: &usize| obs[idx::OTHERS + j * idx::OTHER_LEN + other::HAS_FLAG] > 0.0;
    if let Some(j) = members.clone().find(carries) {
        return 1.0 - from_other(obs, j, home.0, home.1);
    }
    let nearest = members
        .map(|j| from_other(obs, j, towards.0, towards.1))
        .fold(nearest, f32::min);
    -nearest
}

/// The teammates in an observation: of its `2k − 1` other players, the first `k − 1`.
fn teammates(obs: &[f32]) -> usize {
    use mctf::observation::idx;
    let others = (obs.len() - idx::OTHERS) / idx::OTHER_LEN;
    others.div_ceil(2) - 1
}

/// Magic string and format version of a saved agent.
const FORMAT: &str = "berteam-ppo-agent/1";

/// A learning agent: weights, optimiser moments, rollout buffer and its own generator
/// (minibatch order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PpoAgent {
    format: String,
    config: PpoConfig,
    net: Arc<ActorCritic>,
    optim: Optimizer,
    buffer: RolloutBuffer,
    rng: ChaCha8Rng,
    updates: u64,
    transitions: u64,
}

impl PpoAgent {
    /// A fresh agent, initialised from `seed`.
    pub fn new(config: PpoConfig, seed: u64) -> Result<Self, PpoError> {
        config.validate().map_err(PpoError::Config)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let net = ActorCritic::new(&config.net, &mut rng);
        Ok(Self {
            format: FORMAT.into(),
            optim: Optimizer::new(&net),
            buffer: RolloutBuffer::new(config.n_steps, config.net.obs_len),
            net: Arc::new(net),
            config,
            rng,
            updates: 0,
            transitions: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// The current networks.
    pub fn net(&self) -> &ActorCritic {
        &self.net
    }

    /// The rollout buffer (transitions not yet learned from).
    pub fn buffer(&self) -> &RolloutBuffer {
        &self.buffer
    }

    /// Updates run so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Transitions absorbed so far.
    pub fn transitions(&self) -> u64 {
        self.transitions
    }

    /// An actor for a Marine CTF game on the current weights: stochastic and recording, or
    /// deterministic for evaluation.
    pub fn actor(&self, deterministic: bool) -> Result<PpoActor, PpoError> {
        if self.config.net.n_actions != mctf::NUM_ACTIONS {
            return Err(PpoError::Config(format!(
                "a Marine CTF player needs {} actions, the network has {}",
                mctf::NUM_ACTIONS,
                self.config.net.n_actions
            )));
        }
        Ok(PpoActor::new(
            Arc::clone(&self.net),
            &self.config,
            deterministic,
        ))
    }

    /// Replaces the agent's own generator (minibatch order) by one seeded with `seed`: a clone
    /// gets a stream of its own instead of repeating its source's.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// Whether every weight and optimiser moment is finite.
    pub fn is_finite(&self) -> bool {
        let (net, optim) = (&self.net, &self.optim);
        [
            &net.policy.params,
            &net.value.params,
            &optim.policy.m,
            &optim.policy.v,
            &optim.value.m,
            &optim.value.v,
        ]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
    }

    /// Appends the transitions of another rollout buffer (the research's
    /// `update_with_old_buffer`: a replaced agent's data pushed into its clone, spec §9.17),
    /// running an update each time the buffer fills. At a fill inside that data the update
    /// bootstraps from the next transition's value (none across an episode start).
    pub fn absorb_buffer(&mut self, other: &RolloutBuffer) -> Result<Vec<UpdateStats>, PpoError> {
        if other.obs_len != self.config.net.obs_len {
            return Err(PpoError::Config(format!(
                "a rollout buffer of observations of {} values for a network of {}",
                other.obs_len, self.config.net.obs_len
            )));
        }
        let (d, n) = (other.obs_len, other.len());
        let mut stats = Vec::new();
        for t in 0..n {
            self.buffer.push(Step {
                obs: &other.obs[t * d..(t + 1) * d],
                action: other.actions[t],
                reward: other.rewards[t],
                value: other.values[t],
                log_prob: other.log_probs[t],
                episode_start: other.episode_starts[t],
            });
            self.transitions += 1;
            if self.buffer.is_full() {
                let next_starts = t + 1 < n && other.episode_starts[t + 1];
                let next_value = if t + 1 < n { other.values[t + 1] } else { 0.0 };
                stats.push(self.learn(BufferEnd {
                    next_value,
                    done: next_starts,
                }));
            }
        }
        Ok(stats)
    }

    /// Appends one episode's transitions, running an update each time the buffer fills.
    /// Returns the statistics of the updates it ran.
    pub fn absorb(&mut self, ep: &EpisodeRecord) -> Result<Vec<UpdateStats>, PpoError> {
        let d = self.config.net.obs_len;
        let n = ep.len();
        let consistent = ep.obs.len() == n * d
            && [ep.log_probs.len(), ep.values.len(), ep.rewards.len()] == [n; 3];
        if !consistent {
            return Err(PpoError::Config(format!(
                "an episode record of {n} actions with {} observation values for length {d}",
                ep.obs.len()
            )));
        }
        let mut stats = Vec::new();
        for t in 0..n {
            self.buffer.push(ep.step(t));
            self.transitions += 1;
            if self.buffer.is_full() {
                // What follows the buffer: the next step of this game, or the episode's end.
                let last = t + 1 == n;
                let next_value = if last { 0.0 } else { ep.values[t + 1] };
                stats.push(self.learn(BufferEnd {
                    next_value,
                    done: last && ep.ended,
                }));
            }
        }
        Ok(stats)
    }

    fn learn(&mut self, end: BufferEnd) -> UpdateStats {
        let mut net = (*self.net).clone();
        let stats = update(
            &self.config,
            &mut net,
            &mut self.optim,
            &self.buffer,
            end,
            &mut self.rng,
        );
        self.net = Arc::new(net);
        self.buffer.clear();
        self.updates += 1;
        stats
    }

    /// The whole agent as bytes (JSON: weights, moments, buffer, generator).
    pub fn to_bytes(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("an agent serialises")
    }

    /// Restores an agent saved by [`PpoAgent::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, PpoError> {
        let agent: Self =
            serde_json::from_slice(bytes).map_err(|e| PpoError::Load(e.to_string()))?;
        if agent.format != FORMAT {
            return Err(PpoError::Load(format!(
                "format {:?}, expected {FORMAT:?}",
                agent.format
            )));
        }
        agent.config.validate().map_err(PpoError::Load)?;
        let (policy, value) = (
            Mlp::zeros(&agent.config.net.policy_sizes()),
            Mlp::zeros(&agent.config.net.value_sizes()),
        );
        let (np, nv) = (policy.params.len(), value.params.len());
        let net = &agent.net;
        let (op, ov) = (&agent.optim.policy, &agent.optim.value);
        let shapes_match = net.policy.sizes == policy.sizes
            && net.value.sizes == value.sizes
            && [net.policy.params.len(), op.m.len(), op.v.len()] == [np; 3]
            && [net.value.params.len(), ov.m.len(), ov.v.len()] == [nv; 3];
        if !shapes_match {
            return Err(PpoError::Load(
                "the networks or moments do not match the saved config".into(),
            ));
        }
        let net = &agent.config.net;
        agent
            .buffer
            .check(agent.config.n_steps, net.obs_len, net.n_actions)
            .map_err(PpoError::Load)?;
        Ok(agent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mctf::observation::idx::{self, other};

    /// A 2v2 observation: the opponents' flag home at normalised distance 0 and bearing
    /// 0.25 (45°) from me, the teammate at `teammate` (distance, bearing).
    fn observation(teammate: (f32, f32)) -> Vec<f32> {
        let mut obs = vec![-1.0; mctf::CtfConfig::default().obs_len()];
        obs[idx::OPPONENT_HOME_DISTANCE] = 0.0;
        obs[idx::OPPONENT_HOME_BEARING] = 0.25;
        obs[idx::OTHERS + other::DISTANCE] = teammate.0;
        obs[idx::OTHERS + other::BEARING] = teammate.1;
        obs
    }

    #[test]
    fn the_team_potential_counts_the_member_nearest_the_flag() {
        // The teammate stands on the flag home: the team's potential is the best possible.
        let on_flag = observation((0.0, 0.25));
        assert_eq!(potential(&on_flag, Potential::Own), 0.0);
        assert!((potential(&on_flag, Potential::Team) - 1.0).abs() < 1e-5);
        // The teammate right beside me: the team is as far as I am.
        let beside = observation((-1.0, 0.0));
        assert!((potential(&beside, Potential::Team) - 0.0).abs() < 1e-5);
        // The teammate behind me (opposite bearing, distance H): farther, so mine counts.
        let behind = observation((0.0, -0.75));
        assert_eq!(potential(&behind, Potential::Team), 0.0);
        // A carrying teammate: 1 − its distance to the own flag home.
        let mut carrying = observation((0.0, 0.25));
        carrying[idx::OTHERS + other::HAS_FLAG] = 1.0;
        carrying[idx::OWN_HOME_DISTANCE] = 0.0;
        carrying[idx::OWN_HOME_BEARING] = 0.25;
        assert!((potential(&carrying, Potential::Team) - 2.0).abs() < 1e-5);
    }

    #[test]
    fn the_zero_sum_potential_subtracts_the_opponents() {
        // Teammate far behind; my own flag home at normalised distance 0 (H) due south.
        let mut obs = observation((1.0, -0.75));
        obs[idx::OWN_HOME_DISTANCE] = 0.0;
        obs[idx::OWN_HOME_BEARING] = 1.0;
        let opponent = |j: usize| idx::OTHERS + j * idx::OTHER_LEN;
        // Opponent 1 on my flag home (normalised distance −1 from it), opponent 2 beside
        // me (0): their potential is −(−1) = 1.
        obs[opponent(1) + other::DISTANCE] = 0.0;
        obs[opponent(1) + other::BEARING] = 1.0;
        obs[opponent(2) + other::DISTANCE] = -1.0;
        let team = potential(&obs, Potential::Team);
        assert_eq!(team, 0.0);
        assert!((potential(&obs, Potential::ZeroSum) - (team - 1.0)).abs() < 1e-5);
        // Both opponents beside me: at H from my flag home, their potential is 0.
        obs[opponent(1) + other::DISTANCE] = -1.0;
        assert!(potential(&obs, Potential::ZeroSum).abs() < 1e-5);
        // Opponent 2 carries my flag at 45° and H: their potential is 1 − its distance to
        // their flag home (mine to it is H at 45°, so zero apart): 2.
        obs[opponent(2) + other::HAS_FLAG] = 1.0;
        obs[opponent(2) + other::DISTANCE] = 0.0;
        obs[opponent(2) + other::BEARING] = 0.25;
        assert!((potential(&obs, Potential::ZeroSum) - (team - 2.0)).abs() < 1e-5);
    }

    #[test]
    fn the_defence_potential_is_the_opponents_negated() {
        // My flag home H due south; both opponents beside me, at H from it: 0.
        let mut obs = observation((1.0, -0.75));
        obs[idx::OWN_HOME_DISTANCE] = 0.0;
        obs[idx::OWN_HOME_BEARING] = 1.0;
        let opponent = |j: usize| idx::OTHERS + j * idx::OTHER_LEN;
        obs[opponent(1) + other::DISTANCE] = -1.0;
        obs[opponent(2) + other::DISTANCE] = -1.0;
        assert!(potential(&obs, Potential::Defence).abs() < 1e-5);
        // Opponent 1 on my flag home: −1, whatever my own distance to theirs.
        obs[opponent(1) + other::DISTANCE] = 0.0;
        obs[opponent(1) + other::BEARING] = 1.0;
        assert!((potential(&obs, Potential::Defence) + 1.0).abs() < 1e-5);
        obs[idx::OPPONENT_HOME_DISTANCE] = -1.0;
        assert!((potential(&obs, Potential::Defence) + 1.0).abs() < 1e-5);
        let zero_sum = potential(&obs, Potential::ZeroSum) - potential(&obs, Potential::Team);
        assert!((potential(&obs, Potential::Defence) - zero_sum).abs() < 1e-6);
    }
}
