//! SB3's `MlpPolicy` for a discrete action space with separate policy and value networks
//! (`net_arch = dict(pi=[64, 64], vf=[64, 64])`, `tanh`): `obs → pi → logits`, `obs → vf → value`.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::init::sb3_init;
use berteam_kernels::mlp::Mlp;

/// Network sizes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetConfig {
    /// Observation length (45 for 2v2 Marine CTF).
    pub obs_len: usize,
    /// Number of discrete actions (17).
    pub n_actions: usize,
    /// Hidden widths of the policy network. SB3 and the research: `[64, 64]` (`[96, 96]` for
    /// the research's "2" islands).
    pub policy_hidden: Vec<usize>,
    /// Hidden widths of the value network. Same defaults.
    pub value_hidden: Vec<usize>,
}

impl NetConfig {
    /// The research's network for an observation of `obs_len` and `n_actions` actions.
    pub fn new(obs_len: usize, n_actions: usize) -> Self {
        Self {
            obs_len,
            n_actions,
            policy_hidden: vec![64, 64],
            value_hidden: vec![64, 64],
        }
    }

    /// Layer widths of the policy network, input first.
    pub fn policy_sizes(&self) -> Vec<usize> {
        self.sizes(&self.policy_hidden, self.n_actions)
    }

    /// Layer widths of the value network, input first.
    pub fn value_sizes(&self) -> Vec<usize> {
        self.sizes(&self.value_hidden, 1)
    }

    fn sizes(&self, hidden: &[usize], out: usize) -> Vec<usize> {
        std::iter::once(self.obs_len)
            .chain(hidden.iter().copied())
            .chain(std::iter::once(out))
            .collect()
    }

    /// Checks every size is positive and each network within
    /// [`berteam_kernels::mlp::MAX_PARAMETERS`].
    pub fn validate(&self) -> Result<(), String> {
        let all = [self.obs_len, self.n_actions]
            .into_iter()
            .chain(self.policy_hidden.iter().copied())
            .chain(self.value_hidden.iter().copied());
        if all.into_iter().any(|s| s == 0) {
            return Err("network sizes must be positive".into());
        }
        berteam_kernels::mlp::check_size("policy network", &self.policy_sizes())?;
        berteam_kernels::mlp::check_size("value network", &self.value_sizes())
    }
}

/// The policy and value networks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActorCritic {
    /// `obs → hidden… → logits` (tanh hidden layers).
    pub policy: Mlp,
    /// `obs → hidden… → value`.
    pub value: Mlp,
}

/// What the policy does for one observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActOutput {
    /// The chosen action.
    pub action: usize,
    /// Its log-probability under the policy.
    pub log_prob: f32,
}

impl ActorCritic {
    /// SB3's orthogonal initialisation: hidden gain √2, action head 0.01, value head 1.
    pub fn new(config: &NetConfig, rng: &mut impl Rng) -> Self {
        let mut policy = Mlp::zeros(&config.policy_sizes());
        let mut value = Mlp::zeros(&config.value_sizes());
        // SB3 initialises the extractor (both networks' hidden layers) first, then the action
        // head, then the value head; the order only decides which random numbers go where.
        sb3_init(&mut policy, 0.01, rng);
        sb3_init(&mut value, 1.0, rng);
        Self { policy, value }
    }

    /// The value of one observation.
    pub fn value_one(&self, obs: &[f32], scratch: &mut Scratch) -> f32 {
        self.value
            .forward_one(obs, &mut scratch.out, &mut scratch.tmp);
        scratch.out[0]
    }

    /// Chooses an action for one observation: sampled from the softmax of the logits, or the
    /// most likely one when `deterministic` (no random draw then).
    pub fn act_one(
        &self,
        obs: &[f32],
        deterministic: bool,
        rng: &mut impl Rng,
        scratch: &mut Scratch,
    ) -> ActOutput {
        self.policy
            .forward_one(obs, &mut scratch.out, &mut scratch.tmp);
        let logits = &scratch.out[..];
        let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let exps = &mut scratch.tmp;
        let sum = berteam_kernels::tanh::exp_shifted(logits, max, exps);
        let action = if deterministic {
            // First maximum, as `argmax`.
            logits
                .iter()
                .enumerate()
                .fold(0, |best, (i, &l)| if l > logits[best] { i } else { best })
        } else {
            // Inverse CDF of one uniform draw.
            let u = rng.random::<f32>() * sum;
            let mut acc = 0.0;
            exps.iter()
                .position(|e| {
                    acc += e;
                    u < acc
                })
                .unwrap_or(exps.len() - 1)
        };
        ActOutput {
            action,
            log_prob: logits[action] - (max + sum.ln()),
        }
    }
}

/// Reusable memory for single-sample passes.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    out: Vec<f32>,
    tmp: Vec<f32>,
}
