//! The PPO update (SB3 `PPO.train`), readable top to bottom.
//!
//! For each of `n_epochs` passes over the buffer in a fresh random order, for each minibatch:
//! normalise the advantages (mean 0, unbiased std 1, `+1e-8`); clipped surrogate
//! `−mean(min(A·r, A·clip(r, 1 ± ε)))` with `r = exp(log π − log π_old)`; value loss
//! `mean((R − V)²)` (no value clipping); entropy bonus `−ent_coef·mean(H)`; total
//! `L_π + ent_coef·L_H + vf_coef·L_V`; the gradient clipped to a global norm of
//! `max_grad_norm`; one Adam step.

use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::actor_critic::{ActorCritic, NetConfig};
use crate::rollout::{BufferEnd, RolloutBuffer};
use berteam_kernels::adam::{AdamConfig, AdamState};
use berteam_kernels::grad::clip_grad_norm;
use berteam_kernels::mlp::{ForwardCache, Mlp};

/// Every PPO setting, with stable-baselines3's defaults (which the research uses unchanged).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PpoConfig {
    /// The networks. Default `[64, 64]` policy and value MLPs, `tanh`.
    pub net: NetConfig,
    /// Adam. Default lr 3e-4, β (0.9, 0.999), ε 1e-5.
    pub adam: AdamConfig,
    /// Transitions per update (`n_steps`). Default 2048.
    pub n_steps: usize,
    /// Minibatch size (`batch_size`). Default 64.
    pub minibatch: usize,
    /// Passes over the buffer per update. Default 10.
    pub n_epochs: usize,
    /// Discount γ. Default 0.99.
    pub gamma: f32,
    /// GAE λ. Default 0.95.
    pub gae_lambda: f32,
    /// Clip range ε. Default 0.2.
    pub clip_range: f32,
    /// Normalise advantages per minibatch. Default true.
    pub normalize_advantage: bool,
    /// Entropy coefficient. Default 0.
    pub ent_coef: f32,
    /// Value-loss coefficient. Default 0.5.
    pub vf_coef: f32,
    /// Global gradient-norm bound. Default 0.5.
    pub max_grad_norm: f32,
    /// At a time-limit truncation, add `γ·V(final observation)` to the last reward (SB3's
    /// bootstrap, which it applies when the environment reports `TimeLimit.truncated`).
    /// Default true. The research's runs treat the 420-step timeout as terminal instead
    /// (Pyquaticus 847b returns empty infos, so SB3 never sees a truncation): `false`.
    #[serde(default = "bootstrap_timeouts")]
    pub timeout_bootstrap: bool,
    /// Weight `w` of a potential-based shaping reward (Ng, Harada & Russell 1999), added to
    /// every step's reward: `w·(γ·Φ(s′) − Φ(s))`, with `Φ(s) = −(normalised distance to the
    /// opponents' flag home)` while not carrying the flag and `1 − (normalised distance to the
    /// own flag home)` while carrying, and `Φ = 0` after a terminal step, so the optimal
    /// policy is unchanged. Default 0 (off; the research has none).
    #[serde(default)]
    pub potential_shaping: f32,
    /// Whose distances the shaping potential measures. Default [`Potential::Own`].
    #[serde(default, skip_serializing_if = "Potential::is_own")]
    pub shaping_potential: Potential,
}

/// The potential `Φ` of `PpoConfig::potential_shaping`, from the player's (normalised)
/// observation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Potential {
    /// The player's own: `−d(me, opponents' flag home)`, `1 − d(me, own flag home)` while
    /// carrying.
    #[default]
    Own,
    /// The team's: `−min over the team of d(member, opponents' flag home)`, and while a
    /// member carries `1 − d(carrier, own flag home)`. One attacker earns the whole team's
    /// potential, so a teammate may defend. The teammates' distances are computed from the
    /// observation's bearings and distances (law of cosines).
    Team,
    /// The team's potential minus the opponents' (theirs measured the same way, towards my
    /// flag home and, for my flag's carrier, towards theirs): the shaping is zero-sum
    /// between the teams, as the game's reward is, and pays for keeping the opponents away
    /// from the own flag (tagging one sends it home), so defending earns it too.
    ZeroSum,
    /// The opponents' [`Potential::Team`] negated (as measured for [`Potential::ZeroSum`]):
    /// pays for keeping the opponents from the own flag home, and from carrying the flag
    /// home, and nothing for approaching theirs. For a share of defenders
    /// (`CoevolutionConfig::defence_agents`).
    Defence,
}

impl Potential {
    fn is_own(&self) -> bool {
        *self == Potential::Own
    }
}

fn bootstrap_timeouts() -> bool {
    true
}

impl PpoConfig {
    /// SB3's defaults for an observation of `obs_len` and `n_actions` actions.
    pub fn new(obs_len: usize, n_actions: usize) -> Self {
        Self {
            net: NetConfig::new(obs_len, n_actions),
            adam: AdamConfig::default(),
            n_steps: 2048,
            minibatch: 64,
            n_epochs: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            normalize_advantage: true,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            timeout_bootstrap: true,
            potential_shaping: 0.0,
            shaping_potential: Potential::Own,
        }
    }

    /// The defaults for the research's 2v2 Marine CTF (its observation of 45 values and its
    /// 17 actions, from the game).
    pub fn mctf() -> Self {
        Self::new(mctf::CtfConfig::default().obs_len(), mctf::NUM_ACTIONS)
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), String> {
        self.net.validate()?;
        if self.n_steps == 0 || self.minibatch == 0 || self.n_epochs == 0 {
            return Err("n_steps, minibatch and n_epochs must be at least 1".into());
        }
        if self.n_epochs > 1000 {
            return Err(format!(
                "n_epochs is limited to 1000, got {}",
                self.n_epochs
            ));
        }
        let unit = |x: f32| (0.0..=1.0).contains(&x);
        if !unit(self.gamma) || !unit(self.gae_lambda) {
            return Err("gamma and gae_lambda must lie in [0, 1]".into());
        }
        let positive = |x: f32| x > 0.0 && x.is_finite();
        if !(positive(self.adam.learning_rate)
            && positive(self.clip_range)
            && positive(self.max_grad_norm))
        {
            return Err(
                "learning rate, clip range and max_grad_norm must be positive and finite".into(),
            );
        }
        let non_negative = |x: f32| x >= 0.0 && x.is_finite();
        if !(non_negative(self.ent_coef)
            && non_negative(self.vf_coef)
            && non_negative(self.adam.eps))
        {
            return Err("ent_coef, vf_coef and eps must be finite and not negative".into());
        }
        if !(self.potential_shaping >= 0.0 && self.potential_shaping <= 1e6) {
            return Err("potential_shaping must lie in [0, 1e6]".into());
        }
        if !(unit(self.adam.beta1) && unit(self.adam.beta2)) {
            return Err("Adam betas must lie in [0, 1]".into());
        }
        Ok(())
    }
}

/// What one update did (means over its minibatches).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    /// Clipped-surrogate loss.
    pub policy_loss: f32,
    /// Value loss (before `vf_coef`).
    pub value_loss: f32,
    /// Mean policy entropy.
    pub entropy: f32,
    /// Fraction of samples whose ratio was clipped.
    pub clip_fraction: f32,
    /// SB3's estimate `mean((r − 1) − ln r)`.
    pub approx_kl: f32,
}

/// The optimiser state of both networks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Optimizer {
    /// Moments of the policy network.
    pub policy: AdamState,
    /// Moments of the value network.
    pub value: AdamState,
}

impl Optimizer {
    /// Fresh moments for `net`.
    pub fn new(net: &ActorCritic) -> Self {
        Self {
            policy: AdamState::new(net.policy.params.len()),
            value: AdamState::new(net.value.params.len()),
        }
    }
}

/// One minibatch, gathered from the buffer.
#[derive(Debug, Default)]
pub struct Minibatch {
    /// Observations `[n][obs_len]`.
    pub obs: Vec<f32>,
    /// Actions.
    pub actions: Vec<u32>,
    /// Log-probabilities at collection time.
    pub old_log_probs: Vec<f32>,
    /// Advantages (normalised when the config says so).
    pub advantages: Vec<f32>,
    /// Returns.
    pub returns: Vec<f32>,
}

impl Minibatch {
    /// Gathers the samples `idx` of the buffer, normalising their advantages if asked.
    pub fn gather(
        &mut self,
        buf: &RolloutBuffer,
        idx: &[usize],
        adv: &[f32],
        ret: &[f32],
        normalize: bool,
    ) {
        let d = buf.obs_len;
        self.obs.clear();
        for &i in idx {
            self.obs.extend_from_slice(&buf.obs[i * d..(i + 1) * d]);
        }
        self.actions = idx.iter().map(|&i| buf.actions[i]).collect();
        self.old_log_probs = idx.iter().map(|&i| buf.log_probs[i]).collect();
        self.advantages = idx.iter().map(|&i| adv[i]).collect();
        self.returns = idx.iter().map(|&i| ret[i]).collect();
        // SB3 normalises only minibatches of more than one sample.
        if normalize && idx.len() > 1 {
            let n = self.advantages.len() as f32;
            let mean = self.advantages.iter().sum::<f32>() / n;
            let var = self
                .advantages
                .iter()
                .map(|a| (a - mean) * (a - mean))
                .sum::<f32>()
                / (n - 1.0);
            let std = var.sqrt();
            for a in &mut self.advantages {
                *a = (*a - mean) / (std + 1e-8);
            }
        }
    }
}

/// Loss terms and gradients of one minibatch for the policy network.
#[derive(Debug, Default)]
pub struct PolicyPass {
    cache: ForwardCache,
    d_logits: Vec<f32>,
    /// `∂loss/∂params` of the policy network.
    pub grad: Vec<f32>,
    /// Clipped-surrogate loss.
    pub loss: f32,
    /// Mean entropy.
    pub entropy: f32,
    /// Fraction clipped.
    pub clip_fraction: f32,
    /// `mean((r − 1) − ln r)`.
    pub approx_kl: f32,
}

impl PolicyPass {
    /// Forward and backward pass of the policy terms `L_π + ent_coef·L_H`.
    pub fn run(&mut self, net: &Mlp, mb: &Minibatch, config: &PpoConfig) {
        let n = mb.actions.len();
        let k = net.n_out();
        net.forward(&mb.obs, n, &mut self.cache);
        let logits = self.cache.output();
        self.d_logits.clear();
        self.d_logits.resize(n * k, 0.0);
        let (lo, hi) = (1.0 - config.clip_range, 1.0 + config.clip_range);
        let (mut loss, mut entropy, mut clipped, mut kl) = (0.0f32, 0.0f32, 0usize, 0.0f32);
        let inv_n = 1.0 / n as f32;
        let mut probs = vec![0.0f32; k];
        for i in 0..n {
            let row = &logits[i * k..(i + 1) * k];
            let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let mut z = 0.0f32;
            for (p, l) in probs.iter_mut().zip(row) {
                *p = (l - max).exp();
                z += *p;
            }
            let log_z = max + z.ln();
            let a = mb.actions[i] as usize;
            let log_p = row[a] - log_z;
            let log_ratio = log_p - mb.old_log_probs[i];
            let ratio = log_ratio.exp();
            let adv = mb.advantages[i];
            let (s1, s2) = (adv * ratio, adv * ratio.clamp(lo, hi));
            loss -= s1.min(s2);
            clipped += usize::from((ratio - 1.0).abs() > config.clip_range);
            kl += (ratio - 1.0) - log_ratio;
            // ∂(−min(s1, s2))/∂ratio is −A where s1 is the minimum (or a tie, inside the clip
            // range), 0 where the clipped term is (PyTorch splits ties half and half; both
            // halves are −A there).
            let d_ratio = if s1 <= s2 { -adv } else { 0.0 };
            let d_log_p = d_ratio * ratio * inv_n;
            let mut h = 0.0f32;
            let d = &mut self.d_logits[i * k..(i + 1) * k];
            for j in 0..k {
                let p = probs[j] / z;
                let log_pj = row[j] - log_z;
                h -= p * log_pj;
                d[j] = -d_log_p * p;
                probs[j] = p;
            }
            d[a] += d_log_p;
            entropy += h;
            if config.ent_coef != 0.0 {
                // ∂(−ent_coef·H/n)/∂logit_j = ent_coef/n · p_j (ln p_j + H).
                for j in 0..k {
                    d[j] += config.ent_coef * inv_n * probs[j] * ((row[j] - log_z) + h);
                }
            }
        }
        self.loss = loss * inv_n;
        self.entropy = entropy * inv_n;
        self.clip_fraction = clipped as f32 * inv_n;
        self.approx_kl = kl * inv_n;
        self.grad.resize(net.params.len(), 0.0);
        net.backward(&self.cache, &mut self.d_logits, &mut self.grad);
    }
}

/// Loss and gradients of one minibatch for the value network.
#[derive(Debug, Default)]
pub struct ValuePass {
    cache: ForwardCache,
    d_values: Vec<f32>,
    /// `∂(vf_coef·L_V)/∂params` of the value network.
    pub grad: Vec<f32>,
    /// `mean((R − V)²)`.
    pub loss: f32,
}

impl ValuePass {
    /// Forward and backward pass of `vf_coef·mean((R − V)²)`.
    pub fn run(&mut self, net: &Mlp, mb: &Minibatch, config: &PpoConfig) {
        let n = mb.returns.len();
        net.forward(&mb.obs, n, &mut self.cache);
        let values = self.cache.output();
        let scale = config.vf_coef * 2.0 / n as f32;
        self.d_values.clear();
        let mut loss = 0.0f32;
        for (v, r) in values.iter().zip(&mb.returns) {
            loss += (r - v) * (r - v);
            self.d_values.push(scale * (v - r));
        }
        self.loss = loss / n as f32;
        self.grad.resize(net.params.len(), 0.0);
        net.backward(&self.cache, &mut self.d_values, &mut self.grad);
    }
}

/// One PPO update of `net` from a full buffer; `end` describes what follows its last
/// transition.
pub fn update(
    config: &PpoConfig,
    net: &mut ActorCritic,
    optim: &mut Optimizer,
    buf: &RolloutBuffer,
    end: BufferEnd,
    rng: &mut impl Rng,
) -> UpdateStats {
    let (adv, ret) = buf.advantages(end, config.gamma, config.gae_lambda);
    let mut order: Vec<usize> = (0..buf.len()).collect();
    let (mut mb, mut pi, mut vf) = (
        Minibatch::default(),
        PolicyPass::default(),
        ValuePass::default(),
    );
    let mut stats = UpdateStats::default();
    let mut batches = 0usize;
    for _ in 0..config.n_epochs {
        order.shuffle(rng);
        for idx in order.chunks(config.minibatch) {
            mb.gather(buf, idx, &adv, &ret, config.normalize_advantage);
            let (policy, value) = (&net.policy, &net.value);
            // One after the other: a minibatch is too small for two threads to pay (a join
            // per minibatch made the update slower on two threads than on one), and the
            // experiments run many learners' updates side by side instead.
            pi.run(policy, &mb, config);
            vf.run(value, &mb, config);
            clip_grad_norm(&mut pi.grad, &mut vf.grad, config.max_grad_norm);
            optim
                .policy
                .step(&config.adam, &mut net.policy.params, &pi.grad);
            optim
                .value
                .step(&config.adam, &mut net.value.params, &vf.grad);
            stats.policy_loss += pi.loss;
            stats.value_loss += vf.loss;
            stats.entropy += pi.entropy;
            stats.clip_fraction += pi.clip_fraction;
            stats.approx_kl += pi.approx_kl;
            batches += 1;
        }
    }
    let n = batches.max(1) as f32;
    UpdateStats {
        policy_loss: stats.policy_loss / n,
        value_loss: stats.value_loss / n,
        entropy: stats.entropy / n,
        clip_fraction: stats.clip_fraction / n,
        approx_kl: stats.approx_kl / n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advantages_are_normalised_per_minibatch() {
        let mut buf = RolloutBuffer::new(4, 1);
        for i in 0..4 {
            buf.push(crate::rollout::Step {
                obs: &[i as f32],
                action: 0,
                reward: 0.0,
                value: 0.0,
                log_prob: 0.0,
                episode_start: false,
            });
        }
        let adv = [1.0f32, 2.0, 3.0, 4.0];
        let mut mb = Minibatch::default();
        mb.gather(&buf, &[0, 1, 2, 3], &adv, &adv, true);
        // mean 2.5, unbiased std √(5/3).
        let std = (5.0f32 / 3.0).sqrt();
        for (a, raw) in mb.advantages.iter().zip(adv) {
            assert!((a - (raw - 2.5) / (std + 1e-8)).abs() < 1e-6);
        }
        mb.gather(&buf, &[2], &adv, &adv, true);
        assert_eq!(mb.advantages, vec![3.0], "a single sample is left alone");
    }

    #[test]
    fn clipped_surrogate_by_hand() {
        // One linear layer with zero weights: logits = bias = (ln 3, 0), so π = (3/4, 1/4).
        let mut net = Mlp::zeros(&[1, 2]);
        net.params[2] = 3.0f32.ln();
        let config = PpoConfig::new(1, 2);
        let mb = Minibatch {
            obs: vec![0.0, 0.0],
            actions: vec![0, 1],
            // Old probabilities 1/2 and 1/2: ratios 1.5 (clipped to 1.2) and 0.5 (to 0.8).
            old_log_probs: vec![0.5f32.ln(), 0.5f32.ln()],
            advantages: vec![-2.0, -2.0],
            returns: vec![0.0, 0.0],
        };
        let mut pi = PolicyPass::default();
        pi.run(&net, &mb, &config);
        // min(−2·1.5, −2·1.2) = −3 (unclipped term); min(−2·0.5, −2·0.8) = −1.6 (clipped);
        // loss = −(−3 − 1.6)/2 = 2.3.
        assert!((pi.loss - 2.3).abs() < 1e-6, "{}", pi.loss);
        assert_eq!(pi.clip_fraction, 1.0);
        // Only sample 0 has a gradient: ∂loss/∂log π(0) = −(−2)·1.5/2 = 1.5, and
        // ∂log π(0)/∂bias = (1 − 3/4, −1/4).
        let grad_bias = &pi.grad[2..4];
        assert!((grad_bias[0] - 0.375).abs() < 1e-6 && (grad_bias[1] + 0.375).abs() < 1e-6);
        assert_eq!(
            pi.grad[0..2],
            [0.0, 0.0],
            "zero input, zero weight gradient"
        );
        let h = -(0.75f32 * 0.75f32.ln() + 0.25 * 0.25f32.ln());
        assert!((pi.entropy - h).abs() < 1e-6);
    }
}
