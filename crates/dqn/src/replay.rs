//! The replay buffer: a ring of transitions, sampled uniformly with replacement (SB3's
//! `ReplayBuffer` with `handle_timeout_termination`: a transition cut by the time limit is not
//! `done`, so it bootstraps from its real next observation).

use rand::Rng;
use serde::{Deserialize, Serialize};

/// One transition.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// Observation.
    pub obs: &'a [f32],
    /// Action taken.
    pub action: u32,
    /// Reward received.
    pub reward: f32,
    /// The next observation.
    pub next_obs: &'a [f32],
    /// The episode terminated here (no bootstrap).
    pub done: bool,
}

/// A ring buffer of transitions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_len: usize,
    /// Next slot to write.
    pos: usize,
    /// Transitions held (≤ capacity).
    len: usize,
    #[serde(skip)]
    obs: Vec<f32>,
    #[serde(skip)]
    next_obs: Vec<f32>,
    actions: Vec<u32>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
}

impl ReplayBuffer {
    /// An empty buffer for `capacity` transitions of `obs_len` observations.
    pub fn new(capacity: usize, obs_len: usize) -> Self {
        Self {
            capacity,
            obs_len,
            pos: 0,
            len: 0,
            obs: Vec::new(),
            next_obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            dones: Vec::new(),
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Observation length.
    pub fn obs_len(&self) -> usize {
        self.obs_len
    }

    /// Transitions it holds at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The actions held, in storage order.
    pub fn actions(&self) -> &[u32] {
        &self.actions
    }

    /// Adds a transition, overwriting the oldest once full. Panics on an observation of
    /// another length (callers check records before pushing).
    pub fn push(&mut self, t: Transition<'_>) {
        let d = self.obs_len;
        assert!(
            t.obs.len() == d && t.next_obs.len() == d,
            "observation length"
        );
        if self.len < self.capacity {
            self.obs.extend_from_slice(t.obs);
            self.next_obs.extend_from_slice(t.next_obs);
            self.actions.push(t.action);
            self.rewards.push(t.reward);
            self.dones.push(t.done);
            self.len += 1;
        } else {
            let i = self.pos;
            self.obs[i * d..(i + 1) * d].copy_from_slice(t.obs);
            self.next_obs[i * d..(i + 1) * d].copy_from_slice(t.next_obs);
            self.actions[i] = t.action;
            self.rewards[i] = t.reward;
            self.dones[i] = t.done;
        }
        self.pos = (self.pos + 1) % self.capacity;
    }

    /// Transition `i` (in storage order).
    pub fn get(&self, i: usize) -> Transition<'_> {
        let d = self.obs_len;
        Transition {
            obs: &self.obs[i * d..(i + 1) * d],
            action: self.actions[i],
            reward: self.rewards[i],
            next_obs: &self.next_obs[i * d..(i + 1) * d],
            done: self.dones[i],
        }
    }

    /// `count` indices drawn uniformly with replacement (empty if the buffer is).
    pub fn sample_indices(&self, count: usize, rng: &mut impl Rng) -> Vec<usize> {
        if self.len == 0 {
            return Vec::new();
        }
        (0..count).map(|_| rng.random_range(0..self.len)).collect()
    }

    /// The observation arrays as little-endian bytes (they are kept out of the JSON part of a
    /// saved agent: 10,000 transitions are 900,000 values).
    pub(crate) fn arrays_to_bytes(&self, out: &mut Vec<u8>) {
        for v in self.obs.iter().chain(&self.next_obs) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// Restores the observation arrays written by `arrays_to_bytes`, checking every length.
    pub(crate) fn arrays_from_bytes(&mut self, bytes: &[u8]) -> Result<(), String> {
        let n = self.len * self.obs_len;
        let consistent = self.len <= self.capacity
            && (self.pos < self.capacity)
            && [self.actions.len(), self.rewards.len(), self.dones.len()] == [self.len; 3]
            && (self.len == self.capacity || self.pos == self.len)
            && bytes.len() == 2 * n * 4;
        if !consistent {
            return Err("the replay buffer's arrays do not match its length".into());
        }
        let floats: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        self.obs = floats[..n].to_vec();
        self.next_obs = floats[n..].to_vec();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(obs: &[f32], action: u32) -> Transition<'_> {
        Transition {
            obs,
            action,
            reward: action as f32,
            next_obs: obs,
            done: false,
        }
    }

    #[test]
    fn the_ring_overwrites_the_oldest() {
        let mut b = ReplayBuffer::new(2, 1);
        b.push(t(&[0.0], 0));
        b.push(t(&[1.0], 1));
        b.push(t(&[2.0], 2));
        assert_eq!(b.len(), 2);
        assert_eq!(b.get(0).action, 2);
        assert_eq!(b.get(1).action, 1);
        assert_eq!(b.get(0).obs, &[2.0]);
    }

    #[test]
    fn arrays_round_trip_and_bad_lengths_are_refused() {
        let mut b = ReplayBuffer::new(3, 2);
        b.push(t(&[0.5, -1.0], 1));
        let mut bytes = Vec::new();
        b.arrays_to_bytes(&mut bytes);
        let mut c = b.clone();
        c.obs.clear();
        c.next_obs.clear();
        c.arrays_from_bytes(&bytes).unwrap();
        assert_eq!(b, c);
        assert!(c.arrays_from_bytes(&bytes[..4]).is_err());
    }
}
