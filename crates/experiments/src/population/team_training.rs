//! BERTeam's training schedule and buffer in a population run, and the selector they build.

use berteam_selector::{BerteamConfig, BerteamSelector, BufferConfig, SelectorError, TrainConfig};
use burn::prelude::Device;
use serde::{Deserialize, Serialize};

/// BERTeam's training schedule and buffer in a population run (coevolution, the comparison).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamTrainingConfig {
    /// Generations between BERTeam updates. Default 5.
    pub train_freq: usize,
    /// Samples per update. Default 512.
    pub batch_size: usize,
    /// Minibatch size. Default 64.
    pub minibatch: usize,
    /// Adam learning rate. Default 1e-3.
    pub learning_rate: f64,
    /// Buffer capacity. Default 5000.
    pub capacity: usize,
    /// Inverse-probability weights with this cap: `min(1 / (p · k · N^(k−1)), cap)`, `p` the
    /// probability of the captained team's sampled path after its captain, so that a uniform
    /// team weighs 1 as in the original's `1 / (p · N^k)` (spec §4.2; coevolution only).
    /// Default none: the recorded run predates IPW.
    pub ipw_cap: Option<f64>,
    /// Age decay of buffer items (half-life in pushes). Default none: the recorded run
    /// predates it (spec §4.3).
    pub buffer_half_life: Option<f64>,
    /// Exploration noise `t_i = 2^(−age_i / half_life)`, ages in generations. Default 400.
    pub noise_half_life: f64,
    /// Outcomes the buffer keeps: those above this. Default 0.5, wins only, as the original;
    /// below 0.5 keeps ties too (BERTeam then learns the teams that do not lose).
    #[serde(default = "wins_only", skip_serializing_if = "is_wins_only")]
    pub min_outcome: f64,
}

/// The buffer's default least kept outcome: wins only.
pub(crate) fn wins_only() -> f64 {
    BufferConfig::default().min_outcome
}

// Serde's `skip_serializing_if` passes a reference.
#[allow(clippy::trivially_copy_pass_by_ref)]
fn is_wins_only(min_outcome: &f64) -> bool {
    *min_outcome == wins_only()
}

impl Default for TeamTrainingConfig {
    fn default() -> Self {
        Self {
            train_freq: 5,
            batch_size: 512,
            minibatch: 64,
            learning_rate: 1e-3,
            capacity: 5000,
            ipw_cap: None,
            buffer_half_life: None,
            noise_half_life: 400.0,
            min_outcome: wins_only(),
        }
    }
}

impl TeamTrainingConfig {
    /// Checks the settings, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        let counts = [
            self.train_freq,
            self.batch_size,
            self.minibatch,
            self.capacity,
        ];
        if counts.contains(&0) {
            return Err("train_freq, batch_size, minibatch and capacity must be at least 1".into());
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(self.learning_rate) || !positive(self.noise_half_life) {
            return Err(format!(
                "the learning rate ({}) and the noise half-life ({}) must be positive and finite",
                self.learning_rate, self.noise_half_life
            ));
        }
        if self.ipw_cap.is_some_and(|c| !positive(c))
            || self.buffer_half_life.is_some_and(|h| !positive(h))
        {
            return Err("the IPW cap and the buffer half-life must be positive and finite".into());
        }
        if !(0.0..1.0).contains(&self.min_outcome) {
            return Err(format!(
                "the buffer's least kept outcome ({}) must lie in [0, 1)",
                self.min_outcome
            ));
        }
        Ok(())
    }

    /// A fresh BERTeam of `model` with this buffer and learning rate (the rest of its
    /// training at the selector's defaults), its weights drawn from `seed`.
    pub fn new_berteam(
        &self,
        model: &BerteamConfig,
        seed: u64,
    ) -> Result<BerteamSelector, SelectorError> {
        let train = TrainConfig {
            learning_rate: self.learning_rate,
            ..TrainConfig::default()
        };
        let buffer = BufferConfig {
            capacity: self.capacity,
            half_life: self.buffer_half_life,
            min_outcome: self.min_outcome,
            ..BufferConfig::default()
        };
        BerteamSelector::new(model.clone(), train, buffer, &Device::flex(), seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_least_kept_outcome_reaches_the_buffer_and_is_checked() {
        let default = TeamTrainingConfig::default();
        let json = serde_json::to_string(&default).unwrap();
        assert!(
            !json.contains("min_outcome"),
            "the default writes what it always wrote"
        );
        let back: TeamTrainingConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, default);

        let ties = TeamTrainingConfig {
            min_outcome: 0.25,
            ..default.clone()
        };
        ties.validate().unwrap();
        let model = BerteamConfig {
            d_model: 16,
            n_heads: 2,
            encoder_layers: 1,
            decoder_layers: 1,
            d_ff: 16,
            ..BerteamConfig::new(4)
        };
        for (config, kept) in [(&default, 1), (&ties, 2)] {
            let mut selector = config.new_berteam(&model, 0).unwrap();
            selector.record(vec![0, 1], 1.0, 1.0).unwrap();
            selector.record(vec![2, 3], 0.5, 1.0).unwrap();
            selector.record(vec![1, 2], 0.0, 1.0).unwrap();
            assert_eq!(selector.buffer().len(), kept);
        }
        for bad in [1.0, -0.1, f64::NAN] {
            let config = TeamTrainingConfig {
                min_outcome: bad,
                ..default.clone()
            };
            assert!(config
                .validate()
                .unwrap_err()
                .contains("least kept outcome"));
        }
    }
}
