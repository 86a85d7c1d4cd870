//! Adam with burn's update rule (β₁ 0.9, β₂ 0.999, ε 1e-8, no weight decay; PyTorch's
//! defaults), on flat slices:
//!
//! `m ← β₁m + (1 − β₁)g`, `v ← β₂v + (1 − β₂)g²`, then
//! `θ ← θ − lr · m · c / (√v + ε·√(1 − β₂ᵗ))` with `c = √(1 − β₂ᵗ) / (1 − β₁ᵗ)`.

use serde::{Deserialize, Serialize};

const BETA_1: f32 = 0.9;
const BETA_2: f32 = 0.999;
const EPSILON: f32 = 1e-8;

/// The moments and the step count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// Steps taken.
    pub time: u64,
    /// First moments.
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
}

impl Adam {
    /// A fresh state for `len` parameters.
    pub fn new(len: usize) -> Self {
        Self {
            time: 0,
            m: vec![0.0; len],
            v: vec![0.0; len],
        }
    }

    /// Parameters it is for.
    pub fn len(&self) -> usize {
        self.m.len()
    }

    /// Whether it is for no parameter.
    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }

    /// The state as bytes: the step count, the length (both `u64`, little-endian), then the
    /// first and the second moments (`f32`, little-endian).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(16 + 8 * self.m.len());
        out.extend_from_slice(&self.time.to_le_bytes());
        out.extend_from_slice(&(self.m.len() as u64).to_le_bytes());
        for x in self.m.iter().chain(&self.v) {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out
    }

    /// Reads [`to_bytes`](Self::to_bytes)' format; errors on a wrong length.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        let word = |i: usize| -> Result<u64, String> {
            let b = bytes
                .get(8 * i..8 * i + 8)
                .ok_or("truncated optimiser state")?;
            Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
        };
        let (time, len) = (word(0)?, word(1)?);
        let body = &bytes[16..];
        if len.checked_mul(8) != Some(body.len() as u64) {
            return Err(format!(
                "optimiser state for {len} parameters has {} bytes of moments",
                body.len()
            ));
        }
        let floats: Vec<f32> = body
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        let (m, v) = floats.split_at(len as usize);
        Ok(Self {
            time,
            m: m.to_vec(),
            v: v.to_vec(),
        })
    }

    /// One step on the gradient `g_a + g_b` (two halves of a minibatch). Panics if the lengths
    /// differ.
    pub fn step(&mut self, lr: f64, params: &mut [f32], g_a: &[f32], g_b: &[f32]) {
        let n = params.len();
        assert!(
            self.m.len() == n && self.v.len() == n && g_a.len() == n && g_b.len() == n,
            "Adam state, parameters and gradients of different lengths"
        );
        self.time += 1;
        let t = self.time.min(i32::MAX as u64) as i32;
        let bc2_sqrt = (1.0 - BETA_2.powi(t)).sqrt();
        let factor = bc2_sqrt / (1.0 - BETA_1.powi(t));
        let eps = EPSILON * bc2_sqrt;
        let lr = lr as f32;
        let update = |p: &mut [f32], m: &mut [f32], v: &mut [f32], g_a: &[f32], g_b: &[f32]| {
            berteam_kernels::dispatch!(adam_loop(p, m, v, (g_a, g_b), (lr, factor, eps)))
        };
        // Element-wise, so the two halves may run on two threads with the same result.
        let half = n / 2;
        let (p0, p1) = params.split_at_mut(half);
        let (m0, m1) = self.m.split_at_mut(half);
        let (v0, v1) = self.v.split_at_mut(half);
        let ((a0, a1), (b0, b1)) = (g_a.split_at(half), g_b.split_at(half));
        rayon::join(|| update(p0, m0, v0, a0, b0), || update(p1, m1, v1, a1, b1));
    }
}

/// The update of [`Adam::step`] on aligned slices.
#[inline(always)]
fn adam_loop(
    p: &mut [f32],
    m: &mut [f32],
    v: &mut [f32],
    (g_a, g_b): (&[f32], &[f32]),
    (lr, factor, eps): (f32, f32, f32),
) {
    let parts = p
        .iter_mut()
        .zip(m.iter_mut())
        .zip(v.iter_mut())
        .zip(g_a.iter().zip(g_b));
    for (((p, m), v), (a, b)) in parts {
        let g = a + b;
        *m = *m * BETA_1 + g * (1.0 - BETA_1);
        *v = *v * BETA_2 + g * g * (1.0 - BETA_2);
        *p -= lr * (*m * factor / (v.sqrt() + eps));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_step_moves_each_parameter_by_about_the_learning_rate() {
        // With m = (1 − β₁)g and v = (1 − β₂)g², the bias-corrected step is lr · sign(g).
        let mut adam = Adam::new(3);
        let mut p = vec![1.0, 1.0, 1.0];
        adam.step(0.01, &mut p, &[0.5, -2.0, 0.0], &[0.5, 0.0, 0.0]);
        assert!((p[0] - 0.99).abs() < 1e-6, "{}", p[0]);
        assert!((p[1] - 1.01).abs() < 1e-6, "{}", p[1]);
        assert_eq!(p[2], 1.0, "no gradient, no move");
        assert_eq!(adam.time, 1);
        let back = Adam::from_bytes(&adam.to_bytes()).unwrap();
        assert_eq!(back, adam);
        let bytes = adam.to_bytes();
        assert!(Adam::from_bytes(&bytes[..bytes.len() - 1]).is_err());
        assert!(Adam::from_bytes(&bytes[..10]).is_err());
    }
}
