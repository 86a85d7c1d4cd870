//! Adam with PyTorch's semantics (`torch.optim.Adam`, no weight decay, no AMSGrad), on flat
//! parameter slices.

use serde::{Deserialize, Serialize};

/// Adam's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    /// Step size. SB3 PPO: 3e-4.
    pub learning_rate: f32,
    /// First-moment decay. PyTorch: 0.9.
    pub beta1: f32,
    /// Second-moment decay. PyTorch: 0.999.
    pub beta2: f32,
    /// Added to the root of the second moment. SB3 sets 1e-5 (PyTorch's default is 1e-8).
    pub eps: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            learning_rate: 3e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-5,
        }
    }
}

/// The moments of one parameter vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdamState {
    /// Steps taken.
    pub step: u64,
    /// First moments.
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
}

impl AdamState {
    /// Fresh moments for `n` parameters.
    pub fn new(n: usize) -> Self {
        Self {
            step: 0,
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }

    /// One step: `p ← p − lr/(1 − β1^t) · m / (√v / √(1 − β2^t) + ε)`.
    pub fn step(&mut self, config: &AdamConfig, params: &mut [f32], grad: &[f32]) {
        assert!(params.len() == self.m.len() && grad.len() == self.m.len());
        self.step += 1;
        let t = self.step as i32;
        let bias1 = 1.0 - (config.beta1 as f64).powi(t);
        let bias2_sqrt = (1.0 - (config.beta2 as f64).powi(t)).sqrt() as f32;
        let step_size = (config.learning_rate as f64 / bias1) as f32;
        let (b1, b2, eps) = (config.beta1, config.beta2, config.eps);
        let (m, v) = (&mut self.m, &mut self.v);
        crate::dispatch!(adam_loop(
            params,
            grad,
            (m, v),
            (b1, b2, eps),
            (step_size, bias2_sqrt)
        ));
    }
}

/// The element-wise update of [`AdamState::step`].
#[inline(always)]
fn adam_loop(
    params: &mut [f32],
    grad: &[f32],
    (m, v): (&mut [f32], &mut [f32]),
    (b1, b2, eps): (f32, f32, f32),
    (step_size, bias2_sqrt): (f32, f32),
) {
    // PyTorch's `lr/(1 − β₁ᵗ) · m / (√v/√(1 − β₂ᵗ) + ε)` with the bias correction of v moved
    // into the numerator and ε: one division per parameter instead of two.
    let (step, eps) = (step_size * bias2_sqrt, eps * bias2_sqrt);
    for (((p, g), m), v) in params.iter_mut().zip(grad).zip(m).zip(v) {
        *m = b1 * *m + (1.0 - b1) * g;
        *v = b2 * *v + (1.0 - b2) * g * g;
        *p -= step * *m / (v.sqrt() + eps);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_by_the_learning_rate() {
        // With bias correction, the first step is lr · g/|g| (up to ε).
        let config = AdamConfig {
            eps: 0.0,
            ..AdamConfig::default()
        };
        let mut s = AdamState::new(2);
        let mut p = vec![1.0, -1.0];
        s.step(&config, &mut p, &[0.5, -2.0]);
        assert!((p[0] - (1.0 - 3e-4)).abs() < 1e-7 && (p[1] - (-1.0 + 3e-4)).abs() < 1e-7);
    }
}
