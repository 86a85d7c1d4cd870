//! The replay buffer of winning teams (spec §4), in memory.

use std::sync::Arc;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::context::TeamContext;

/// Settings of a [`ReplayBuffer`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BufferConfig {
    /// Items kept; the oldest is overwritten. Default 5000 (the experiments' value).
    pub capacity: usize,
    /// Outcomes kept: those in `(min_outcome, max_outcome]`. Default `(0.5, 1]`, wins only,
    /// as the original's `BinnedReplayBufferDiskStorage(bounds=[1/2, 1])`.
    pub min_outcome: f64,
    /// Upper end of the kept outcomes. Default 1.
    pub max_outcome: f64,
    /// Age decay: an item's weight is multiplied by `0.5^(age / half_life)`, age counted in
    /// later pushes. `None` disables it. Default none (the fixed-policy run uses capacity/8).
    pub half_life: Option<f64>,
}

impl Default for BufferConfig {
    fn default() -> Self {
        Self {
            capacity: 5000,
            min_outcome: 0.5,
            max_outcome: 1.0,
            half_life: None,
        }
    }
}

/// One stored team.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BufferItem {
    /// The team, as agent ids by position.
    pub team: Vec<usize>,
    /// Its weight when pushed (e.g. the inverse-probability weight).
    pub weight: f64,
    /// The push counter when it was pushed.
    pub pushed_at: u64,
    /// What the team saw in its game, for the observation-conditioned model.
    #[serde(default)]
    pub context: Option<Arc<TeamContext>>,
}

/// One training item drawn from the buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainItem {
    /// The team.
    pub team: Vec<usize>,
    /// Its current weight (pushed weight × age decay).
    pub weight: f64,
    /// Its observation context, if it has one.
    pub context: Option<Arc<TeamContext>>,
}

/// A fixed-capacity ring of teams with weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayBuffer {
    config: BufferConfig,
    items: Vec<BufferItem>,
    next: usize,
    pushes: u64,
}

impl ReplayBuffer {
    /// An empty buffer.
    pub fn new(config: BufferConfig) -> Self {
        Self {
            items: Vec::with_capacity(config.capacity.min(1 << 16)),
            config,
            next: 0,
            pushes: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &BufferConfig {
        &self.config
    }

    /// Offers a team with its game outcome; kept only if the outcome passes the filter.
    /// Returns whether it was stored.
    pub fn push(&mut self, team: Vec<usize>, outcome: f64, weight: f64) -> bool {
        self.push_with_context(team, outcome, weight, None)
    }

    /// [`push`](Self::push) with the team's observation context.
    pub fn push_with_context(
        &mut self,
        team: Vec<usize>,
        outcome: f64,
        weight: f64,
        context: Option<Arc<TeamContext>>,
    ) -> bool {
        if !(outcome > self.config.min_outcome && outcome <= self.config.max_outcome)
            || self.config.capacity == 0
        {
            return false;
        }
        let item = BufferItem {
            team,
            weight,
            pushed_at: self.pushes,
            context,
        };
        self.pushes += 1;
        if self.items.len() < self.config.capacity {
            self.items.push(item);
        } else {
            self.items[self.next] = item;
        }
        self.next = (self.next + 1) % self.config.capacity;
        true
    }

    /// Number of stored items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The stored items (in slot order).
    pub fn items(&self) -> &[BufferItem] {
        &self.items
    }

    /// An item's current weight: its pushed weight times the age decay.
    pub fn weight_of(&self, item: &BufferItem) -> f64 {
        match self.config.half_life {
            Some(h) => item.weight * 0.5f64.powf((self.pushes - 1 - item.pushed_at) as f64 / h),
            None => item.weight,
        }
    }

    /// `n` items drawn uniformly with replacement, each with its current weight.
    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> Vec<TrainItem> {
        if self.items.is_empty() {
            return Vec::new();
        }
        (0..n)
            .map(|_| {
                let item = &self.items[rng.random_range(0..self.items.len())];
                TrainItem {
                    team: item.team.clone(),
                    weight: self.weight_of(item),
                    context: item.context.clone(),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn keeps_wins_only_and_overwrites_the_oldest() {
        let mut b = ReplayBuffer::new(BufferConfig {
            capacity: 2,
            ..BufferConfig::default()
        });
        assert!(!b.push(vec![0, 1], 0.5, 1.0), "ties are dropped");
        assert!(!b.push(vec![0, 1], 0.0, 1.0), "losses are dropped");
        assert!(b.push(vec![0, 1], 1.0, 1.0));
        assert!(b.push(vec![1, 1], 1.0, 1.0));
        assert!(b.push(vec![2, 2], 1.0, 1.0));
        let teams: Vec<_> = b.items().iter().map(|i| i.team.clone()).collect();
        assert_eq!(teams, vec![vec![2, 2], vec![1, 1]]);
    }

    #[test]
    fn age_decay_halves_per_half_life() {
        let mut b = ReplayBuffer::new(BufferConfig {
            half_life: Some(2.0),
            ..BufferConfig::default()
        });
        for _ in 0..5 {
            b.push(vec![0, 0], 1.0, 4.0);
        }
        let w: Vec<f64> = b.items().iter().map(|i| b.weight_of(i)).collect();
        assert_eq!(
            w,
            vec![1.0, 4.0 * 0.5f64.powf(1.5), 2.0, 4.0 * 0.5f64.sqrt(), 4.0]
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        assert_eq!(b.sample(7, &mut rng).len(), 7);
    }
}
