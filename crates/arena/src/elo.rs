//! The research's captain Elo (spec §5.4): scaled ratings, `P(a beats b) = σ(R_a − R_b)`,
//! updated from the two captains' ratings after each game; the fitness of coevolution.

use serde::{Deserialize, Serialize};

/// `ln 10 / 400`: classic Elo points per scaled unit.
pub const CLASSIC_TO_SCALED: f64 = std::f64::consts::LN_10 / 400.0;

/// Per-agent ratings updated after each game from the two captains' ratings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptainElo {
    /// Scaled ratings (initially 0).
    pub ratings: Vec<f64>,
    /// Step for the captain, scaled (classic 32 → 32·ln10/400).
    pub k_captain: f64,
    /// Step for every member, the captain included (classic 1 in the fixed-policy scripts).
    pub k_member: f64,
}

impl CaptainElo {
    /// `n` agents at rating 0 with the classic steps `k_captain`, `k_member`.
    pub fn new(n: usize, k_captain_classic: f64, k_member_classic: f64) -> Self {
        Self {
            ratings: vec![0.0; n],
            k_captain: k_captain_classic * CLASSIC_TO_SCALED,
            k_member: k_member_classic * CLASSIC_TO_SCALED,
        }
    }

    /// Updates after one game: blue scored `s` against red; each team's captain is its
    /// member at position `blue_first` / `red_first`.
    pub fn update(
        &mut self,
        blue: &[usize],
        blue_first: usize,
        red: &[usize],
        red_first: usize,
        s: f64,
    ) {
        let (blue_captain, red_captain) = (blue[blue_first], red[red_first]);
        let expected = 1.0 / (1.0 + (self.ratings[red_captain] - self.ratings[blue_captain]).exp());
        let (db, dr) = (s - expected, expected - s);
        self.ratings[blue_captain] += self.k_captain * db;
        self.ratings[red_captain] += self.k_captain * dr;
        for &m in blue {
            self.ratings[m] += self.k_member * db;
        }
        for &m in red {
            self.ratings[m] += self.k_member * dr;
        }
    }

    /// Shifts every rating so that their mean is 0 (the research's `rebase_elos`, after each
    /// breeding step).
    pub fn rebase(&mut self) {
        let mean = self.mean();
        self.ratings.iter_mut().for_each(|r| *r -= mean);
    }

    /// The mean scaled rating (0 for an empty population).
    pub fn mean(&self) -> f64 {
        self.ratings.iter().sum::<f64>() / self.ratings.len().max(1) as f64
    }

    /// Classic Elo, mean 1000.
    pub fn classic(&self) -> Vec<f64> {
        let mean = self.mean();
        self.ratings
            .iter()
            .map(|r| (r - mean) / CLASSIC_TO_SCALED + 1000.0)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn even_captains_move_by_half_k() {
        let mut e = CaptainElo::new(3, 32.0, 1.0);
        e.update(&[0, 1], 0, &[2, 2], 0, 1.0);
        let c = e.classic();
        // Captain 0: +16 (K/2) + 0.5 (member); member 1: +0.5; agent 2: −16 − 2·0.5.
        let raw: Vec<f64> = e.ratings.iter().map(|r| r / CLASSIC_TO_SCALED).collect();
        assert!(
            (raw[0] - 16.5).abs() < 1e-9
                && (raw[1] - 0.5).abs() < 1e-9
                && (raw[2] + 17.0).abs() < 1e-9,
            "{raw:?}"
        );
        assert!((c.iter().sum::<f64>() / 3.0 - 1000.0).abs() < 1e-9);
        e.rebase();
        assert!(e.mean().abs() < 1e-12);
        assert!((e.ratings[0] - e.ratings[2] - 33.5 * CLASSIC_TO_SCALED).abs() < 1e-12);
    }
}
