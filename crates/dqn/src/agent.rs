//! A DQN agent: the learner (Q-network, target network, Adam, replay buffer, generator, step
//! counters) and the ε-greedy actors it hands to games.
//!
//! As with the PPO agents, games run in parallel on snapshots of the weights
//! ([`DqnAgent::actor`]); each actor records its own transitions; afterwards the caller gives
//! the records back in a fixed order ([`DqnAgent::absorb`]). Results do not depend on how many
//! games ran at once.

use std::sync::Arc;

use berteam_kernels::mlp::{Activation, Mlp};
use berteam_kernels::AdamState;
use mctf::{Action, Decision, Feedback, GameRng, Policy};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::config::{DqnConfig, DqnTraining, RESEARCH_LOCAL_TIMESTEPS};
use crate::replay::{ReplayBuffer, Transition};
use crate::update::{argmax, gradient_step, polyak_update, StepScratch};

/// Why an agent could not be built, fed or loaded.
#[derive(Debug, Error)]
pub enum DqnError {
    /// Invalid settings or a record that does not fit the network.
    #[error("DQN config: {0}")]
    Config(String),
    /// A saved agent could not be read.
    #[error("DQN agent file: {0}")]
    Load(String),
}

/// One game's transitions of one player.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DqnRecord {
    /// Observations `[steps][obs_len]`.
    pub obs: Vec<f32>,
    /// Actions.
    pub actions: Vec<u32>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// The observation after the last step.
    pub final_obs: Vec<f32>,
    /// The game ended with a win (the last step does not bootstrap). A game cut by the time
    /// limit is not terminated: it bootstraps from `final_obs`.
    pub terminated: bool,
}

impl DqnRecord {
    /// Steps recorded.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// The undiscounted return.
    pub fn reward_sum(&self) -> f64 {
        self.rewards.iter().map(|&r| r as f64).sum()
    }

    /// Transition `t`.
    pub fn transition(&self, t: usize) -> Transition<'_> {
        let d = self.final_obs.len();
        let last = t + 1 == self.len();
        Transition {
            obs: &self.obs[t * d..(t + 1) * d],
            action: self.actions[t],
            reward: self.rewards[t],
            next_obs: if last {
                &self.final_obs
            } else {
                &self.obs[(t + 1) * d..(t + 2) * d]
            },
            done: last && self.terminated,
        }
    }
}

/// How an actor explores.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Exploration {
    /// A fixed ε.
    Fixed(f64),
    /// The research's local copy: ε from the config's schedule over the game's own steps.
    PerGame,
}

/// A player in a game, acting ε-greedily on a snapshot of an agent's Q-network.
#[derive(Debug, Clone)]
pub struct DqnActor {
    q: Arc<Mlp>,
    config: Arc<DqnConfig>,
    exploration: Exploration,
    steps: u64,
    record: Option<DqnRecord>,
    out: Vec<f32>,
    scratch: Vec<f32>,
}

impl DqnActor {
    /// The transitions recorded so far (none for an evaluation actor).
    pub fn record(&self) -> Option<&DqnRecord> {
        self.record.as_ref()
    }

    /// Takes the recorded transitions.
    pub fn into_record(self) -> Option<DqnRecord> {
        self.record
    }

    /// The ε of the next decision.
    pub fn epsilon(&self) -> f64 {
        match self.exploration {
            Exploration::Fixed(e) => e,
            Exploration::PerGame => self.config.epsilon_at(self.steps, RESEARCH_LOCAL_TIMESTEPS),
        }
    }

    /// The ε-greedy action of one observation (a uniform action with probability ε).
    pub fn choose(&mut self, obs: &[f32], rng: &mut impl Rng) -> usize {
        let eps = self.epsilon();
        self.steps += 1;
        if eps > 0.0 && rng.random::<f64>() < eps {
            return rng.random_range(0..self.config.n_actions);
        }
        self.q.forward_one(obs, &mut self.out, &mut self.scratch);
        argmax(&self.out)
    }
}

impl Policy for DqnActor {
    fn act(&mut self, decision: &Decision<'_>, rng: &mut GameRng) -> Action {
        let a = self.choose(decision.obs, rng);
        if let Some(rec) = self.record.as_mut() {
            rec.obs.extend_from_slice(decision.obs);
            rec.actions.push(a as u32);
        }
        // `DqnAgent::actor` checks the network has one output per action.
        Action::new(a as u8).unwrap_or(Action::STOP)
    }

    fn observe(&mut self, feedback: &Feedback<'_>) {
        let Some(rec) = self.record.as_mut() else {
            return;
        };
        rec.rewards.push(feedback.reward as f32);
        if feedback.terminated || feedback.truncated {
            rec.final_obs = feedback.next_obs.to_vec();
            rec.terminated = feedback.terminated;
        }
    }
}

/// Magic string and format version of a saved agent.
const FORMAT: &str = "berteam-dqn-agent/1";

/// A learning DQN agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DqnAgent {
    format: String,
    config: Arc<DqnConfig>,
    q: Arc<Mlp>,
    target: Mlp,
    adam: AdamState,
    buffer: ReplayBuffer,
    rng: ChaCha8Rng,
    /// Transitions absorbed (SB3's `num_timesteps`).
    timesteps: u64,
    /// Gradient steps taken.
    gradient_steps: u64,
    /// Target-network updates.
    target_updates: u64,
}

/// PyTorch's `nn.Linear` initialisation: weights and biases `U(−1/√n_in, 1/√n_in)` (SB3's
/// Q-network keeps it).
fn torch_linear_init(mlp: &mut Mlp, rng: &mut impl Rng) {
    for l in 0..mlp.layers() {
        let s = mlp.layer(l);
        let bound = 1.0 / (s.n_in as f32).sqrt();
        for p in &mut mlp.params[s.w..s.b + s.n_out] {
            *p = rng.random_range(-bound..bound);
        }
    }
}

impl DqnAgent {
    /// A fresh agent, initialised from `seed`; the target network starts as a copy.
    pub fn new(config: DqnConfig, seed: u64) -> Result<Self, DqnError> {
        config.validate().map_err(DqnError::Config)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut q = Mlp::zeros_with(&config.sizes(), Activation::Relu);
        torch_linear_init(&mut q, &mut rng);
        Ok(Self {
            format: FORMAT.into(),
            adam: AdamState::new(q.params.len()),
            buffer: ReplayBuffer::new(config.buffer_size, config.obs_len),
            target: q.clone(),
            q: Arc::new(q),
            config: Arc::new(config),
            rng,
            timesteps: 0,
            gradient_steps: 0,
            target_updates: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &DqnConfig {
        &self.config
    }

    /// The Q-network.
    pub fn q(&self) -> &Mlp {
        &self.q
    }

    /// The target network.
    pub fn target(&self) -> &Mlp {
        &self.target
    }

    /// The replay buffer.
    pub fn buffer(&self) -> &ReplayBuffer {
        &self.buffer
    }

    /// Transitions absorbed.
    pub fn timesteps(&self) -> u64 {
        self.timesteps
    }

    /// Gradient steps taken.
    pub fn gradient_steps(&self) -> u64 {
        self.gradient_steps
    }

    /// Target-network updates made.
    pub fn target_updates(&self) -> u64 {
        self.target_updates
    }

    /// The ε a training game is played with now (SB3 mode; the research mode restarts its
    /// schedule in every game).
    pub fn epsilon(&self) -> f64 {
        self.config
            .epsilon_at(self.timesteps, self.config.total_timesteps)
    }

    /// An actor for a Marine CTF game on the current weights: recording and exploring for a
    /// training game, or not recording for an evaluation game (SB3's `predict` with
    /// `deterministic = False`: the current ε in SB3 mode, greedy in the research mode, whose
    /// central agent's ε is never advanced from 0).
    pub fn actor(&self, training: bool) -> Result<DqnActor, DqnError> {
        if self.config.n_actions != mctf::NUM_ACTIONS {
            return Err(DqnError::Config(format!(
                "a Marine CTF player needs {} actions, the network has {}",
                mctf::NUM_ACTIONS,
                self.config.n_actions
            )));
        }
        Ok(self.actor_any(training))
    }

    /// An actor for any task with the network's action count.
    pub fn actor_any(&self, training: bool) -> DqnActor {
        let exploration = match (self.config.training, training) {
            (DqnTraining::Research, true) => Exploration::PerGame,
            (DqnTraining::Research, false) => Exploration::Fixed(0.0),
            (DqnTraining::Sb3, _) => Exploration::Fixed(self.epsilon()),
        };
        DqnActor {
            q: Arc::clone(&self.q),
            config: Arc::clone(&self.config),
            exploration,
            steps: 0,
            record: training.then(DqnRecord::default),
            out: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Replaces the agent's own generator (minibatch draws) by one seeded with `seed`.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// Whether every weight and optimiser moment is finite.
    pub fn is_finite(&self) -> bool {
        [
            &self.q.params,
            &self.target.params,
            &self.adam.m,
            &self.adam.v,
        ]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
    }

    /// Takes in one game's transitions and learns as the config's training mode says.
    /// Returns the number of gradient steps taken.
    pub fn absorb(&mut self, rec: &DqnRecord) -> Result<usize, DqnError> {
        let (d, n) = (self.config.obs_len, rec.len());
        let consistent = rec.obs.len() == n * d
            && rec.rewards.len() == n
            && (n == 0 || rec.final_obs.len() == d)
            && rec
                .actions
                .iter()
                .all(|&a| (a as usize) < self.config.n_actions);
        if !consistent {
            return Err(DqnError::Config(format!(
                "a record of {n} steps does not fit a network of {d} inputs and {} actions",
                self.config.n_actions
            )));
        }
        let before = self.gradient_steps;
        let mut q = (*self.q).clone();
        let mut scratch = StepScratch::default();
        for t in 0..n {
            self.buffer.push(rec.transition(t));
            self.timesteps += 1;
            if self.config.training == DqnTraining::Research {
                continue;
            }
            let c = &self.config;
            if self.timesteps.is_multiple_of(c.target_update_interval) {
                polyak_update(&q, &mut self.target, c.tau);
                self.target_updates += 1;
            }
            if self.timesteps.is_multiple_of(c.train_freq) && self.timesteps > c.learning_starts {
                for _ in 0..c.gradient_steps {
                    self.step(&mut q, &mut scratch);
                }
            }
        }
        if self.config.training == DqnTraining::Research && n > 0 {
            self.step(&mut q, &mut scratch);
        }
        self.q = Arc::new(q);
        Ok((self.gradient_steps - before) as usize)
    }

    fn step(&mut self, q: &mut Mlp, scratch: &mut StepScratch) {
        let c = &self.config;
        let (target, adam, buffer) = (&self.target, &mut self.adam, &self.buffer);
        if gradient_step(c, q, target, adam, buffer, &mut self.rng, scratch).is_some() {
            self.gradient_steps += 1;
        }
    }

    /// The whole agent as bytes: a JSON part (settings, networks, moments, counters, the
    /// buffer's small arrays), then the buffer's observations as little-endian `f32`.
    pub fn to_bytes(&self) -> Vec<u8> {
        let json = serde_json::to_vec(self).expect("an agent serialises");
        let mut out = Vec::with_capacity(8 + json.len());
        out.extend_from_slice(&(json.len() as u64).to_le_bytes());
        out.extend_from_slice(&json);
        self.buffer.arrays_to_bytes(&mut out);
        out
    }

    /// Restores an agent saved by [`DqnAgent::to_bytes`], checking every shape.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, DqnError> {
        let bad = |m: &str| DqnError::Load(m.into());
        let len = bytes
            .get(..8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
            .ok_or_else(|| bad("truncated"))?;
        let json = bytes
            .get(8..8usize.saturating_add(len))
            .ok_or_else(|| bad("truncated"))?;
        let mut agent: Self =
            serde_json::from_slice(json).map_err(|e| DqnError::Load(e.to_string()))?;
        if agent.format != FORMAT {
            return Err(DqnError::Load(format!(
                "format {:?}, expected {FORMAT:?}",
                agent.format
            )));
        }
        agent.config.validate().map_err(DqnError::Load)?;
        let sizes = agent.config.sizes();
        let n = Mlp::zeros(&sizes).params.len();
        let shapes_match = agent.q.sizes == sizes
            && agent.target.sizes == sizes
            && [
                agent.q.params.len(),
                agent.target.params.len(),
                agent.adam.m.len(),
                agent.adam.v.len(),
            ] == [n; 4]
            && agent.buffer.obs_len() == agent.config.obs_len
            && agent.buffer.capacity() == agent.config.buffer_size
            && agent
                .buffer
                .actions()
                .iter()
                .all(|&a| (a as usize) < agent.config.n_actions);
        if !shapes_match {
            return Err(bad(
                "the networks, moments or replay buffer do not match the saved config",
            ));
        }
        agent
            .buffer
            .arrays_from_bytes(&bytes[8 + len..])
            .map_err(DqnError::Load)?;
        Ok(agent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A corridor of `LEN` cells, one-hot observations; action 1 moves right, 0 left; reaching
    /// the last cell pays 1 and ends the episode; 20 steps at most.
    const LEN: usize = 5;

    fn one_hot(cell: usize) -> Vec<f32> {
        (0..LEN).map(|i| (i == cell) as u8 as f32).collect()
    }

    fn episode(actor: &mut DqnActor, rng: &mut ChaCha8Rng) -> DqnRecord {
        let mut rec = DqnRecord::default();
        let mut cell = 0;
        for step in 0..20 {
            let obs = one_hot(cell);
            let a = actor.choose(&obs, rng);
            rec.obs.extend_from_slice(&obs);
            rec.actions.push(a as u32);
            cell = if a == 1 {
                cell + 1
            } else {
                cell.saturating_sub(1)
            };
            let done = cell == LEN - 1;
            rec.rewards.push(done as u8 as f32);
            if done || step == 19 {
                rec.final_obs = one_hot(cell);
                rec.terminated = done;
                break;
            }
        }
        rec
    }

    fn corridor_config() -> DqnConfig {
        DqnConfig {
            hidden: vec![16],
            adam: berteam_kernels::AdamConfig {
                learning_rate: 1e-3,
                ..DqnConfig::new(LEN, 2).adam
            },
            target_update_interval: 200,
            total_timesteps: 10_000,
            ..DqnConfig::new(LEN, 2)
        }
    }

    fn train(agent: &mut DqnAgent, episodes: usize, rng: &mut ChaCha8Rng) {
        for _ in 0..episodes {
            let mut actor = agent.actor_any(true);
            let rec = episode(&mut actor, rng);
            agent.absorb(&rec).unwrap();
        }
    }

    #[test]
    fn it_learns_to_walk_the_corridor() {
        let mut agent = DqnAgent::new(corridor_config(), 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        train(&mut agent, 600, &mut rng);
        assert!(agent.target_updates() > 0 && agent.gradient_steps() > 0);
        assert!((agent.epsilon() - 0.05).abs() < 1e-12, "ε decayed");
        let (mut out, mut scratch) = (Vec::new(), Vec::new());
        for cell in 0..LEN - 1 {
            agent
                .q()
                .forward_one(&one_hot(cell), &mut out, &mut scratch);
            assert_eq!(argmax(&out), 1, "cell {cell}: Q = {out:?}");
            // Q(cell, right) ≈ γ^(steps to the goal − 1).
            let want = 0.99f32.powi((LEN - 2 - cell) as i32);
            assert!(
                (out[1] - want).abs() < 0.15,
                "cell {cell}: {} vs {want}",
                out[1]
            );
        }
    }

    #[test]
    fn the_research_mode_never_syncs_its_target_and_steps_once_per_game() {
        let config = DqnConfig {
            training: DqnTraining::Research,
            ..corridor_config()
        };
        let mut agent = DqnAgent::new(config, 1).unwrap();
        let initial = agent.target().clone();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        train(&mut agent, 50, &mut rng);
        assert_eq!(agent.gradient_steps(), 50);
        assert_eq!(agent.target_updates(), 0);
        assert_eq!(*agent.target(), initial);
        assert_ne!(*agent.q(), initial);
        // Its training actors restart ε each game; its evaluation actors are greedy.
        assert_eq!(agent.actor_any(true).epsilon(), 1.0);
        assert_eq!(agent.actor_any(false).epsilon(), 0.0);
    }

    #[test]
    fn save_and_load_are_exact_and_continue_identically() {
        let mut agent = DqnAgent::new(corridor_config(), 3).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        train(&mut agent, 30, &mut rng);
        let mut copy = DqnAgent::from_bytes(&agent.to_bytes()).unwrap();
        assert_eq!(copy, agent);
        let mut rng2 = rng.clone();
        train(&mut agent, 10, &mut rng);
        train(&mut copy, 10, &mut rng2);
        assert_eq!(copy, agent);
    }

    #[test]
    fn damaged_files_and_bad_records_are_refused() {
        let agent = DqnAgent::new(corridor_config(), 3).unwrap();
        let bytes = agent.to_bytes();
        for cut in [0, 7, 8, 50, bytes.len() - 1] {
            assert!(DqnAgent::from_bytes(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        let mut agent = agent;
        let bad = DqnRecord {
            obs: vec![0.0; LEN],
            actions: vec![7],
            rewards: vec![0.0],
            final_obs: vec![0.0; LEN],
            terminated: true,
        };
        assert!(agent
            .absorb(&bad)
            .unwrap_err()
            .to_string()
            .contains("actions"));
    }
}
