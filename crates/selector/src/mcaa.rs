//! MCAA's mainland (spec §6.1): a team selector that knows only which island each agent comes
//! from. Each position draws an island from `softmax(logits)`, then an agent uniformly within
//! it; the logits learn the islands' share among the members of winning teams.
//!
//! Learning (`MCAAMainland.train`): with `c` the island counts of the winners' members since
//! the last update, `target = c / Σc`, `s = softmax(logits)`, one gradient step on
//! `−½‖target − s‖²`: `logits += η·J_s·(target − s)`, `J_s = diag(s) − s·sᵀ`, η the update
//! rate (the research's `softmax_update` = 32·ln10/400 ≈ 0.184); then the counts reset. No
//! counts, no step.
//!
//! As the original, the mainland ignores the exploration noise and has no captains; a team
//! asked for around a captain gets the captain at a uniformly random position and the other
//! positions drawn as usual. Only outcomes of exactly 1 count (spec §9.14).

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::distribution::{NoiseModel, TeamDistribution};
use crate::selector::{validate_record, SampledTeam, SelectorError, SelectorRng, TeamSelector};

/// The research's update rate of the island logits: classic Elo's K = 32 on the scaled
/// (natural-log) scale, 32·ln10/400.
pub fn default_update_rate() -> f64 {
    32.0 * std::f64::consts::LN_10 / 400.0
}

/// MCAA's mainland team selector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McaaSelector {
    /// The island of each agent.
    island_of: Vec<usize>,
    /// The agents of each island.
    members: Vec<Vec<usize>>,
    /// One logit per island (0 at the start: uniform over islands).
    logits: Vec<f64>,
    /// Winners' members per island since the last update.
    counts: Vec<f64>,
    /// η.
    update_rate: f64,
}

impl McaaSelector {
    /// A mainland over agents whose islands are `island_of[agent]` (islands numbered from 0,
    /// none empty), learning at `update_rate`.
    pub fn new(island_of: Vec<usize>, update_rate: f64) -> Result<Self, SelectorError> {
        let islands = island_of.iter().max().map_or(0, |&m| m + 1);
        let mut members = vec![Vec::new(); islands];
        for (agent, &i) in island_of.iter().enumerate() {
            members[i].push(agent);
        }
        if islands == 0 || members.iter().any(Vec::is_empty) {
            return Err(SelectorError::Config(
                "every island from 0 to the largest must have an agent".into(),
            ));
        }
        if !(update_rate.is_finite() && update_rate >= 0.0) {
            return Err(SelectorError::Config(format!(
                "the update rate {update_rate} must be finite and non-negative"
            )));
        }
        Ok(Self {
            island_of,
            members,
            logits: vec![0.0; islands],
            counts: vec![0.0; islands],
            update_rate,
        })
    }

    /// The island of each agent.
    pub fn island_of(&self) -> &[usize] {
        &self.island_of
    }

    /// Checks a mainland read from a file: its islands, logits and counts agree and are
    /// finite.
    pub fn check(&self) -> Result<(), SelectorError> {
        let rebuilt = Self::new(self.island_of.clone(), self.update_rate)?;
        let consistent = rebuilt.members == self.members
            && self.logits.len() == rebuilt.logits.len()
            && self.counts.len() == rebuilt.counts.len()
            && self
                .logits
                .iter()
                .chain(&self.counts)
                .all(|v| v.is_finite());
        if !consistent {
            return Err(SelectorError::Checkpoint(
                "the mainland's islands, logits and counts disagree".into(),
            ));
        }
        Ok(())
    }

    /// Islands.
    pub fn islands(&self) -> usize {
        self.logits.len()
    }

    /// The island logits.
    pub fn logits(&self) -> &[f64] {
        &self.logits
    }

    /// `softmax(logits)`: the probability of each island at a position.
    pub fn island_probs(&self) -> Vec<f64> {
        let max = self
            .logits
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = self.logits.iter().map(|l| (l - max).exp()).collect();
        let total: f64 = e.iter().sum();
        e.iter().map(|v| v / total).collect()
    }

    /// The probability of each agent at a position.
    pub fn agent_probs(&self) -> Vec<f64> {
        let s = self.island_probs();
        self.island_of
            .iter()
            .map(|&i| s[i] / self.members[i].len() as f64)
            .collect()
    }

    fn draw_agent(&self, s: &[f64], rng: &mut SelectorRng) -> usize {
        let u: f64 = rng.random();
        let (mut acc, mut island) = (0.0, s.len() - 1);
        for (i, p) in s.iter().enumerate() {
            acc += p;
            if u < acc {
                island = i;
                break;
            }
        }
        let m = &self.members[island];
        m[rng.random_range(0..m.len())]
    }
}

impl TeamSelector for McaaSelector {
    fn num_agents(&self) -> usize {
        self.island_of.len()
    }

    fn sample(
        &mut self,
        count: usize,
        k: usize,
        captain: Option<usize>,
        _noise: Option<&NoiseModel>,
        rng: &mut SelectorRng,
    ) -> Result<Vec<SampledTeam>, SelectorError> {
        if k == 0 || captain.is_some_and(|c| c >= self.num_agents()) {
            return Err(SelectorError::BadTeam);
        }
        crate::selector::check_count(count)?;
        if k > 1 << 16 {
            return Err(SelectorError::Config(format!("teams of {k} are too large")));
        }
        let (s, p) = (self.island_probs(), self.agent_probs());
        Ok((0..count)
            .map(|_| {
                let first = rng.random_range(0..k);
                let members: Vec<usize> = (0..k)
                    .map(|j| match captain {
                        Some(c) if j == first => c,
                        _ => self.draw_agent(&s, rng),
                    })
                    .collect();
                let lp = members
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| captain.is_none() || j != first)
                    .map(|(_, &a)| p[a].ln())
                    .sum();
                SampledTeam {
                    members,
                    first,
                    path_log_prob: lp,
                    path_log_prob_clean: lp,
                }
            })
            .collect())
    }

    fn distribution(
        &self,
        k: usize,
        _noise: Option<&NoiseModel>,
    ) -> Result<TeamDistribution, SelectorError> {
        let n = self.num_agents();
        let total = (n as f64).powi(k as i32);
        if k == 0 || total > crate::selector::MAX_ENUMERATED_TEAMS {
            return Err(SelectorError::TooManyTeams {
                num_agents: n,
                team_size: k,
            });
        }
        let p = self.agent_probs();
        let mut dist = TeamDistribution::uniform(n, k);
        for (idx, prob) in dist.probs.iter_mut().enumerate() {
            let (mut rest, mut q) = (idx, 1.0);
            for _ in 0..k {
                q *= p[rest % n];
                rest /= n;
            }
            *prob = q;
        }
        Ok(dist)
    }

    fn record(
        &mut self,
        team: Vec<usize>,
        outcome: f64,
        weight: f64,
    ) -> Result<bool, SelectorError> {
        validate_record(&team, self.num_agents(), outcome, weight)?;
        if outcome != 1.0 {
            return Ok(false);
        }
        for &a in &team {
            self.counts[self.island_of[a]] += 1.0;
        }
        Ok(true)
    }

    /// One step on the island logits from the counts since the last update (`batch` and
    /// `minibatch` do not apply). The loss is `½‖target − s‖²` before the step.
    fn update(
        &mut self,
        _batch: usize,
        _minibatch: usize,
        _rng: &mut SelectorRng,
    ) -> Result<Option<f32>, SelectorError> {
        let total: f64 = self.counts.iter().sum();
        if total <= 0.0 {
            return Ok(None);
        }
        let s = self.island_probs();
        let diff: Vec<f64> = self
            .counts
            .iter()
            .zip(&s)
            .map(|(c, si)| c / total - si)
            .collect();
        let s_dot_diff: f64 = s.iter().zip(&diff).map(|(a, b)| a * b).sum();
        for ((l, si), di) in self.logits.iter_mut().zip(&s).zip(&diff) {
            // (J_s · diff)_i = s_i·diff_i − s_i·(s · diff)
            *l += self.update_rate * si * (di - s_dot_diff);
        }
        self.counts.iter_mut().for_each(|c| *c = 0.0);
        let loss = 0.5 * diff.iter().map(|d| d * d).sum::<f64>();
        Ok(Some(loss as f32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn mainland() -> McaaSelector {
        // Islands of 2, 1 and 3 agents.
        McaaSelector::new(vec![0, 0, 1, 2, 2, 2], default_update_rate()).unwrap()
    }

    #[test]
    fn a_fresh_mainland_is_uniform_over_islands_then_agents() {
        let m = mainland();
        let p = m.agent_probs();
        let third = 1.0 / 3.0;
        let want = [
            third / 2.0,
            third / 2.0,
            third,
            third / 3.0,
            third / 3.0,
            third / 3.0,
        ];
        for (a, b) in p.iter().zip(want) {
            assert!((a - b).abs() < 1e-12);
        }
        let dist = m.distribution(2, None).unwrap();
        assert!((dist.total() - 1.0).abs() < 1e-12);
        assert!((dist.prob(&[2, 0]) - third * third / 2.0).abs() < 1e-12);
    }

    #[test]
    fn one_update_is_a_gradient_step_on_the_squared_error() {
        let mut m = mainland();
        let mut rng = SelectorRng::seed_from_u64(0);
        // Winners: islands 1 and 1, then 0 and 2; a loss and a tie do not count.
        assert!(m.record(vec![2, 2], 1.0, 1.0).unwrap());
        assert!(m.record(vec![0, 5], 1.0, 1.0).unwrap());
        assert!(!m.record(vec![3, 4], 0.5, 1.0).unwrap());
        assert!(!m.record(vec![3, 4], 0.0, 1.0).unwrap());
        // target = (1/4, 1/2, 1/4), s = 1/3 each: diff = (−1/12, 1/6, −1/12), s·diff = 0,
        // so logits += η·(1/3)·diff.
        let loss = m.update(0, 0, &mut rng).unwrap().unwrap();
        let eta = default_update_rate();
        let want = [-eta / 36.0, eta / 18.0, -eta / 36.0];
        for (l, w) in m.logits().iter().zip(want) {
            assert!((l - w).abs() < 1e-12, "{:?}", m.logits());
        }
        let want_loss = 0.5 * (2.0 / 144.0 + 1.0 / 36.0);
        assert!((loss as f64 - want_loss).abs() < 1e-7);
        // The counts were reset: nothing to learn from now.
        assert_eq!(m.update(0, 0, &mut rng).unwrap(), None);
    }

    #[test]
    fn it_learns_which_island_wins() {
        // Island 1 (agent 2) always wins: its share rises towards 1.
        let mut m = mainland();
        let mut rng = SelectorRng::seed_from_u64(1);
        for _ in 0..3000 {
            let teams = m.sample(8, 2, None, None, &mut rng).unwrap();
            for t in teams {
                let won = t.members.contains(&2);
                m.record(t.members, won as u8 as f64, 1.0).unwrap();
            }
            m.update(0, 0, &mut rng).unwrap();
        }
        assert!(m.island_probs()[1] > 0.8, "{:?}", m.island_probs());
    }

    #[test]
    fn samples_follow_the_distribution_and_bad_input_is_refused() {
        let mut m = mainland();
        m.logits = vec![1.0, -1.0, 0.5];
        let mut rng = SelectorRng::seed_from_u64(2);
        let teams = m.sample(60_000, 1, None, None, &mut rng).unwrap();
        let p = m.agent_probs();
        for (a, &pa) in p.iter().enumerate() {
            let f = teams.iter().filter(|t| t.members[0] == a).count() as f64 / 60_000.0;
            assert!((f - pa).abs() < 0.01, "agent {a}: {f} vs {pa}");
        }
        let captained = m.sample(5, 2, Some(4), None, &mut rng).unwrap();
        assert!(captained.iter().all(|t| t.members[t.first] == 4));
        assert!(m.record(vec![9, 0], 1.0, 1.0).is_err());
        assert!(m.record(vec![0, 1], f64::NAN, 1.0).is_err());
        assert!(McaaSelector::new(vec![0, 2], 0.1).is_err());
    }
}
