//! DQN's settings: stable-baselines3's `DQN` defaults, every one named once here.

use berteam_kernels::AdamConfig;
use serde::{Deserialize, Serialize};

/// How the agent learns from the games it is given.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DqnTraining {
    /// SB3's `learn` loop, as if the agent had played its games itself: every transition
    /// counts one timestep; every `train_freq` timesteps (after `learning_starts`) it takes
    /// `gradient_steps` gradient steps; every `target_update_interval` timesteps the target
    /// network is synchronised; ε follows the linear schedule over timesteps.
    #[default]
    Sb3,
    /// What the research code does under local collection (spec §5.6, §9.15): one gradient
    /// step per game absorbed, the target network never synchronised (it keeps its initial
    /// weights), and ε restarting at `exploration_initial_eps` in every game, decaying over the
    /// local copy's `learn(total_timesteps = 10000)`; evaluation games act greedily (the
    /// central agent's ε stays 0).
    Research,
}

impl DqnTraining {
    /// The name on the command line and in reports (`--dqn-training sb3|research`).
    pub fn slug(self) -> &'static str {
        match self {
            DqnTraining::Sb3 => "sb3",
            DqnTraining::Research => "research",
        }
    }

    /// Parses a [`slug`](Self::slug).
    pub fn from_slug(s: &str) -> Option<DqnTraining> {
        [DqnTraining::Sb3, DqnTraining::Research]
            .into_iter()
            .find(|t| t.slug() == s)
    }
}

/// The research's `learn(total_timesteps)` of a local copy, over which its per-game ε decays.
pub const RESEARCH_LOCAL_TIMESTEPS: u64 = 10_000;

/// DQN's settings (SB3 `DQN` and `DQNPolicy` defaults unless stated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DqnConfig {
    /// Observation length (45 for 2v2 Marine CTF).
    pub obs_len: usize,
    /// Number of discrete actions (17).
    pub n_actions: usize,
    /// Hidden widths of the Q-network (ReLU). SB3: `[64, 64]`; the research's "2" islands
    /// `[96, 96]`.
    pub hidden: Vec<usize>,
    /// Adam: lr 1e-4, β (0.9, 0.999), ε 1e-8 (SB3's DQN passes no optimiser arguments).
    pub adam: AdamConfig,
    /// Replay buffer capacity. SB3: 1,000,000; the research passes
    /// `--replay-buffer-capacity 10000`.
    pub buffer_size: usize,
    /// Timesteps before learning starts. SB3 ≥ 2.0: 100.
    pub learning_starts: u64,
    /// Minibatch size. SB3: 32.
    pub batch_size: usize,
    /// Soft-update coefficient of the target network (1 = copy). SB3: 1.0.
    pub tau: f32,
    /// Discount. SB3: 0.99.
    pub gamma: f32,
    /// Timesteps between training rounds. SB3: 4.
    pub train_freq: u64,
    /// Gradient steps per training round. SB3: 1.
    pub gradient_steps: usize,
    /// Timesteps between target-network updates. SB3: 10,000.
    pub target_update_interval: u64,
    /// Fraction of `total_timesteps` over which ε decays. SB3: 0.1.
    pub exploration_fraction: f64,
    /// ε at the start. SB3: 1.0.
    pub exploration_initial_eps: f64,
    /// ε after the decay. SB3: 0.05.
    pub exploration_final_eps: f64,
    /// The timesteps the ε schedule is laid over (SB3 takes it from `learn`; this project's
    /// choice: 1,000,000, about half of what an agent of the Table 2 setup sees in 4000
    /// generations, so ε reaches its floor after about 100,000 transitions).
    pub total_timesteps: u64,
    /// Gradient-norm clip. SB3: 10.
    pub max_grad_norm: f32,
    /// SB3's learning loop or the research's.
    pub training: DqnTraining,
}

impl DqnConfig {
    /// SB3's defaults for an observation of `obs_len` and `n_actions` actions, with the
    /// research's replay capacity.
    pub fn new(obs_len: usize, n_actions: usize) -> Self {
        Self {
            obs_len,
            n_actions,
            hidden: vec![64, 64],
            adam: AdamConfig {
                learning_rate: 1e-4,
                beta1: 0.9,
                beta2: 0.999,
                eps: 1e-8,
            },
            buffer_size: 10_000,
            learning_starts: 100,
            batch_size: 32,
            tau: 1.0,
            gamma: 0.99,
            train_freq: 4,
            gradient_steps: 1,
            target_update_interval: 10_000,
            exploration_fraction: 0.1,
            exploration_initial_eps: 1.0,
            exploration_final_eps: 0.05,
            total_timesteps: 1_000_000,
            max_grad_norm: 10.0,
            training: DqnTraining::Sb3,
        }
    }

    /// The defaults for a Marine CTF player of the default game (sizes from the game).
    pub fn mctf() -> Self {
        let game = mctf::CtfConfig::default();
        Self::new(game.obs_len(), mctf::NUM_ACTIONS)
    }

    /// Layer widths of the Q-network, input first.
    pub fn sizes(&self) -> Vec<usize> {
        std::iter::once(self.obs_len)
            .chain(self.hidden.iter().copied())
            .chain(std::iter::once(self.n_actions))
            .collect()
    }

    /// ε after `t` timesteps of a schedule over `total` (SB3's `get_linear_fn`).
    pub fn epsilon_at(&self, t: u64, total: u64) -> f64 {
        let end = self.exploration_fraction * total as f64;
        let progress = if end > 0.0 {
            (t as f64 / end).min(1.0)
        } else {
            1.0
        };
        self.exploration_initial_eps
            + (self.exploration_final_eps - self.exploration_initial_eps) * progress
    }

    /// Checks the settings, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        let sizes = self.sizes();
        if sizes.contains(&0) {
            return Err("network sizes must be positive".into());
        }
        if sizes.iter().any(|&s| s > 1 << 16) || self.hidden.len() > 16 {
            return Err("the Q-network is limited to 16 hidden layers of at most 65536".into());
        }
        berteam_kernels::mlp::check_size("Q-network", &sizes)?;
        if self.buffer_size == 0 || self.buffer_size > 1 << 24 {
            return Err(format!(
                "buffer_size {} must be in 1..={}",
                self.buffer_size,
                1 << 24
            ));
        }
        if self.batch_size == 0 || self.batch_size > 1 << 16 {
            return Err("batch_size must be in 1..=65536".into());
        }
        if self.train_freq == 0 || self.target_update_interval == 0 {
            return Err("train_freq and target_update_interval must be positive".into());
        }
        if self.gradient_steps > 1 << 12 {
            return Err("gradient_steps is limited to 4096".into());
        }
        let unit = |v: f64| (0.0..=1.0).contains(&v);
        let eps = [
            self.exploration_fraction,
            self.exploration_initial_eps,
            self.exploration_final_eps,
        ];
        if !eps.into_iter().all(unit) || !(0.0..=1.0).contains(&self.tau) {
            return Err("exploration fraction, ε and tau must lie in [0, 1]".into());
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err("gamma must lie in [0, 1]".into());
        }
        let lr = self.adam.learning_rate;
        if !(lr > 0.0 && lr.is_finite() && self.max_grad_norm > 0.0) {
            return Err("learning rate and max_grad_norm must be positive and finite".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsilon_decays_linearly_to_its_floor() {
        let c = DqnConfig::mctf();
        assert_eq!(c.epsilon_at(0, 1000), 1.0);
        assert!((c.epsilon_at(50, 1000) - 0.525).abs() < 1e-12);
        assert!((c.epsilon_at(100, 1000) - 0.05).abs() < 1e-12);
        assert!((c.epsilon_at(10_000, 1000) - 0.05).abs() < 1e-12);
        assert_eq!(c.sizes(), vec![45, 64, 64, 17]);
    }

    #[test]
    fn bad_settings_are_named() {
        let mut c = DqnConfig::mctf();
        c.buffer_size = 0;
        assert!(c.validate().unwrap_err().contains("buffer_size"));
        let mut c = DqnConfig::mctf();
        c.exploration_final_eps = 2.0;
        assert!(c.validate().unwrap_err().contains("ε"));
        assert!(DqnConfig::mctf().validate().is_ok());
    }
}
