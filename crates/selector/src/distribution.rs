//! Distributions over teams, and the noise model of the experiments (spec §3.3, §3.5).

use serde::Serialize;

/// A distribution over **ordered** teams of `team_size` members from `num_agents` agents,
/// stored densely (team `(a_0, …, a_{k−1})` at index `Σ a_j·N^(k−1−j)`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TeamDistribution {
    /// Agents `N`.
    pub num_agents: usize,
    /// Team size `k`.
    pub team_size: usize,
    /// Probability of each ordered team.
    pub probs: Vec<f64>,
}

impl TeamDistribution {
    /// The uniform distribution.
    pub fn uniform(num_agents: usize, team_size: usize) -> Self {
        let n = num_agents.pow(team_size as u32);
        Self {
            num_agents,
            team_size,
            probs: vec![1.0 / n as f64; n],
        }
    }

    /// Index of an ordered team.
    pub fn index(&self, team: &[usize]) -> usize {
        team.iter().fold(0, |acc, &a| acc * self.num_agents + a)
    }

    /// The ordered team at an index.
    pub fn team(&self, mut index: usize) -> Vec<usize> {
        let mut t = vec![0; self.team_size];
        for j in (0..self.team_size).rev() {
            t[j] = index % self.num_agents;
            index /= self.num_agents;
        }
        t
    }

    /// Probability of an ordered team.
    pub fn prob(&self, team: &[usize]) -> f64 {
        self.probs[self.index(team)]
    }

    /// Probability of an unordered team: the sum over its distinct orderings.
    pub fn unordered_prob(&self, team: &[usize]) -> f64 {
        let mut key = team.to_vec();
        key.sort_unstable();
        (0..self.probs.len())
            .filter(|&i| {
                let mut t = self.team(i);
                t.sort_unstable();
                t == key
            })
            .map(|i| self.probs[i])
            .sum()
    }

    /// The distribution over **unordered** teams (multisets, members sorted), summing the
    /// orderings, sorted by team.
    pub fn unordered(&self) -> Vec<(Vec<usize>, f64)> {
        let mut map = std::collections::BTreeMap::new();
        for (i, &p) in self.probs.iter().enumerate() {
            let mut t = self.team(i);
            t.sort_unstable();
            *map.entry(t).or_insert(0.0) += p;
        }
        map.into_iter().collect()
    }

    /// Marginal probability of each agent at each position: `[position][agent]`.
    pub fn position_marginals(&self) -> Vec<Vec<f64>> {
        let mut m = vec![vec![0.0; self.num_agents]; self.team_size];
        for (i, &p) in self.probs.iter().enumerate() {
            for (j, a) in self.team(i).into_iter().enumerate() {
                m[j][a] += p;
            }
        }
        m
    }

    /// Total probability (1 up to rounding).
    pub fn total(&self) -> f64 {
        self.probs.iter().sum()
    }
}

/// The experiments' exploration noise (`create_nose_model_towards_uniform`): per agent,
/// `p'_i ∝ (1 − t_i)·p_i + t_i/N`, renormalised; a per-coordinate mix, not a mixture with
/// the uniform distribution. The experiments set `t_i = 2^(−age_i/400)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseModel {
    /// `t_i` per agent, each in [0, 1].
    pub towards_uniform: Vec<f64>,
}

impl NoiseModel {
    /// `t_i = 2^(−age_i / half_life)`.
    pub fn from_ages(ages: &[f64], half_life: f64) -> Self {
        Self {
            towards_uniform: ages.iter().map(|a| 0.5f64.powf(a / half_life)).collect(),
        }
    }

    /// Applies the noise to one distribution over agents, in place.
    pub fn apply(&self, p: &mut [f64]) {
        let n = p.len() as f64;
        for (pi, t) in p.iter_mut().zip(&self.towards_uniform) {
            *pi = (1.0 - t) * *pi + t / n;
        }
        normalise(p);
    }
}

/// Scales `p` to sum to 1 (left unchanged if it sums to 0).
pub fn normalise(p: &mut [f64]) {
    let s: f64 = p.iter().sum();
    if s > 0.0 {
        p.iter_mut().for_each(|v| *v /= s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexing_round_trips_and_unordered_sums_orderings() {
        let d = TeamDistribution::uniform(3, 2);
        assert_eq!(d.team(d.index(&[2, 1])), vec![2, 1]);
        let u = d.unordered();
        assert_eq!(u.len(), 6);
        assert!((u.iter().find(|(t, _)| t == &vec![1, 2]).unwrap().1 - 2.0 / 9.0).abs() < 1e-12);
        assert!((d.total() - 1.0).abs() < 1e-12);
        assert!((d.unordered_prob(&[2, 1]) - 2.0 / 9.0).abs() < 1e-12);
        assert!((d.unordered_prob(&[1, 1]) - 1.0 / 9.0).abs() < 1e-12);
        let k3 = TeamDistribution::uniform(3, 3);
        // {0, 0, 1} has 3 orderings, {0, 1, 2} has 6.
        assert!((k3.unordered_prob(&[1, 0, 0]) - 3.0 / 27.0).abs() < 1e-12);
        assert!((k3.unordered_prob(&[2, 0, 1]) - 6.0 / 27.0).abs() < 1e-12);
    }

    #[test]
    fn noise_mixes_per_agent_then_renormalises() {
        let noise = NoiseModel {
            towards_uniform: vec![1.0, 0.0],
        };
        let mut p = vec![0.0, 1.0];
        noise.apply(&mut p);
        // (1−1)·0 + 1/2 = 0.5 and (1−0)·1 + 0 = 1, renormalised: 1/3, 2/3.
        assert!((p[0] - 1.0 / 3.0).abs() < 1e-12 && (p[1] - 2.0 / 3.0).abs() < 1e-12);
        let n = NoiseModel::from_ages(&[0.0, 400.0], 400.0);
        assert_eq!(n.towards_uniform, vec![1.0, 0.5]);
    }
}
