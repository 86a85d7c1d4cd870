//! The rollout buffer (SB3 `RolloutBuffer`) and generalised advantage estimation.

use serde::{Deserialize, Serialize};

/// What follows a buffer's last transition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BufferEnd {
    /// The value of the next observation (unused when `done`).
    pub next_value: f32,
    /// The episode ended with the last transition.
    pub done: bool,
}

/// One transition, as a [`RolloutBuffer`] stores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<'a> {
    /// The observation acted on.
    pub obs: &'a [f32],
    /// The action taken.
    pub action: u32,
    /// The reward.
    pub reward: f32,
    /// The value estimate of `obs`.
    pub value: f32,
    /// The log-probability of `action`.
    pub log_prob: f32,
    /// The first transition of an episode.
    pub episode_start: bool,
}

/// Transitions of one agent, pooled across games until `capacity` (SB3 `n_steps`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutBuffer {
    /// Transitions it holds when full.
    pub capacity: usize,
    /// Observation length.
    pub obs_len: usize,
    /// Observations `[len][obs_len]`.
    pub obs: Vec<f32>,
    /// Actions taken.
    pub actions: Vec<u32>,
    /// Rewards (with `γ·V(final observation)` added at a truncation, as SB3).
    pub rewards: Vec<f32>,
    /// Value estimates at collection time.
    pub values: Vec<f32>,
    /// Log-probabilities of the actions at collection time.
    pub log_probs: Vec<f32>,
    /// Whether each transition is the first of an episode.
    pub episode_starts: Vec<bool>,
}

impl RolloutBuffer {
    /// An empty buffer.
    pub fn new(capacity: usize, obs_len: usize) -> Self {
        Self {
            capacity,
            obs_len,
            obs: Vec::with_capacity(capacity * obs_len),
            actions: Vec::with_capacity(capacity),
            rewards: Vec::with_capacity(capacity),
            values: Vec::with_capacity(capacity),
            log_probs: Vec::with_capacity(capacity),
            episode_starts: Vec::with_capacity(capacity),
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Whether it is full.
    pub fn is_full(&self) -> bool {
        self.len() >= self.capacity
    }

    /// Checks a loaded buffer against the agent's `capacity`, `obs_len` and `n_actions`:
    /// every column as long as the actions, at most `capacity` of them, every action below
    /// `n_actions` and every number finite. Names the first disagreement.
    pub fn check(&self, capacity: usize, obs_len: usize, n_actions: usize) -> Result<(), String> {
        let n = self.len();
        if (self.capacity, self.obs_len) != (capacity, obs_len) {
            return Err(format!(
                "the rollout buffer has room for {} transitions of observation length {}, the config {capacity} of {obs_len}",
                self.capacity, self.obs_len
            ));
        }
        if n > capacity {
            return Err(format!(
                "the rollout buffer holds {n} transitions, more than its {capacity}"
            ));
        }
        let columns = [
            ("observations", self.obs.len(), n * obs_len),
            ("rewards", self.rewards.len(), n),
            ("values", self.values.len(), n),
            ("log-probabilities", self.log_probs.len(), n),
            ("episode starts", self.episode_starts.len(), n),
        ];
        if let Some((name, got, want)) = columns.iter().find(|(_, got, want)| got != want) {
            return Err(format!(
                "the rollout buffer has {got} {name} for {n} actions (expected {want})"
            ));
        }
        if let Some(a) = self.actions.iter().find(|&&a| a as usize >= n_actions) {
            return Err(format!(
                "the rollout buffer holds action {a}, outside 0..{n_actions}"
            ));
        }
        let numbers = [&self.obs, &self.rewards, &self.values, &self.log_probs];
        if numbers.iter().any(|c| c.iter().any(|x| !x.is_finite())) {
            return Err("the rollout buffer holds a number that is not finite".into());
        }
        Ok(())
    }

    /// Appends a transition.
    pub fn push(&mut self, step: Step<'_>) {
        debug_assert_eq!(step.obs.len(), self.obs_len, "observation length");
        self.obs.extend_from_slice(step.obs);
        self.actions.push(step.action);
        self.rewards.push(step.reward);
        self.values.push(step.value);
        self.log_probs.push(step.log_prob);
        self.episode_starts.push(step.episode_start);
    }

    /// Empties it.
    pub fn clear(&mut self) {
        self.obs.clear();
        self.actions.clear();
        self.rewards.clear();
        self.values.clear();
        self.log_probs.clear();
        self.episode_starts.clear();
    }

    /// GAE(λ) advantages and returns (SB3 `compute_returns_and_advantage`), given what
    /// follows the last transition.
    pub fn advantages(&self, end: BufferEnd, gamma: f32, lambda: f32) -> (Vec<f32>, Vec<f32>) {
        let (last_value, last_done) = (end.next_value, end.done);
        let n = self.len();
        let mut adv = vec![0.0f32; n];
        let mut gae = 0.0f32;
        for t in (0..n).rev() {
            let (next_non_terminal, next_value) = if t + 1 == n {
                (if last_done { 0.0 } else { 1.0 }, last_value)
            } else {
                (
                    if self.episode_starts[t + 1] { 0.0 } else { 1.0 },
                    self.values[t + 1],
                )
            };
            let delta = self.rewards[t] + gamma * next_value * next_non_terminal - self.values[t];
            gae = delta + gamma * lambda * next_non_terminal * gae;
            adv[t] = gae;
        }
        let returns = adv.iter().zip(&self.values).map(|(a, v)| a + v).collect();
        (adv, returns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn buffer(rewards: &[f32], values: &[f32], starts: &[bool]) -> RolloutBuffer {
        let mut b = RolloutBuffer::new(rewards.len(), 1);
        for i in 0..rewards.len() {
            b.push(Step {
                obs: &[0.0],
                action: 0,
                reward: rewards[i],
                value: values[i],
                log_prob: 0.0,
                episode_start: starts[i],
            });
        }
        b
    }

    #[test]
    fn gae_by_hand_with_an_episode_end_inside() {
        // Episode A: steps 0–1 (ends, terminated); episode B: step 2, cut by the buffer end
        // with V(next) = 0.5. γ = 0.9, λ = 0.8.
        let b = buffer(&[1.0, 2.0, 3.0], &[0.1, 0.2, 0.3], &[true, false, true]);
        let (adv, ret) = b.advantages(
            BufferEnd {
                next_value: 0.5,
                done: false,
            },
            0.9,
            0.8,
        );
        // t=2: δ = 3 + 0.9·0.5 − 0.3 = 3.15.
        // t=1: next step starts a new episode: δ = 2 − 0.2 = 1.8, gae = 1.8.
        // t=0: δ = 1 + 0.9·0.2 − 0.1 = 1.08, gae = 1.08 + 0.72·1.8 = 2.376.
        let want = [2.376f32, 1.8, 3.15];
        for i in 0..3 {
            assert!((adv[i] - want[i]).abs() < 1e-6, "{i}: {}", adv[i]);
            assert!((ret[i] - (want[i] + b.values[i])).abs() < 1e-6);
        }
        // Ending on a done ignores the last value.
        let (adv, _) = b.advantages(
            BufferEnd {
                next_value: 100.0,
                done: true,
            },
            0.9,
            0.8,
        );
        assert!((adv[2] - 2.7).abs() < 1e-6);
    }
}
