//! BERTeam's training and inference in plain `f32`, without burn's autodiff: the network's
//! parameters in one flat vector ([`layout`]), hand-written forward and backward passes
//! ([`blocks`], [`pass`]) on `berteam-kernels`' matrix products, and Adam with burn's update
//! rule ([`adam`]).
//!
//! It computes the same function as the burn model of [`crate::model`] (same parameters, the
//! same dropout masks from the same seed, the same loss) in another floating-point order: the
//! tests hold the loss, the gradients and a step's new weights to burn's within a stated
//! relative error on random models and batches. It covers the model the experiments use — no
//! observation input, the single-token cross-attention shortcut — and
//! [`crate::TrainConfig::backend`] says which computation a selector uses.
//!
//! A minibatch runs as two halves (the same halves, each with its own dropout seed, as the
//! burn path) on two threads when there are two; each half adds its gradient into its own
//! buffer and the two are summed in a fixed order, so the result does not depend on the
//! thread count.

pub mod adam;
pub mod blocks;
pub mod layout;
pub mod pass;

use crate::model::{Berteam, BerteamConfig, Masks};
use adam::Adam;
use layout::Layout;
use pass::Batch;

/// The network's parameters and Adam state, trained natively.
#[derive(Debug, Clone)]
pub struct NativeNet {
    layout: Layout,
    params: Vec<f32>,
    adam: Adam,
    dropout: f64,
}

impl NativeNet {
    /// The parameters of `model` (built from `config`, which must have no observation input),
    /// with a fresh optimiser.
    pub fn from_burn(config: &BerteamConfig, model: &Berteam) -> Result<Self, String> {
        if config.observations.is_some() {
            return Err("the native kernels do not cover the observation input".into());
        }
        let layout = Layout::new(config);
        let params = layout.read(model)?;
        Ok(Self {
            adam: Adam::new(layout.len),
            layout,
            params,
            dropout: config.dropout,
        })
    }

    /// `model` with this network's parameters (for checkpoints and the burn reference).
    pub fn to_burn(&self, model: Berteam) -> Berteam {
        self.layout.write(model, &self.params)
    }

    /// The parameters, in [`Layout`] order.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// The optimiser's state.
    pub fn adam(&self) -> &Adam {
        &self.adam
    }

    /// Replaces the optimiser's state (from a checkpoint); errors if it is of another size.
    pub fn set_adam(&mut self, adam: Adam) -> Result<(), String> {
        if adam.len() != self.params.len() {
            return Err(format!(
                "optimiser state for {} parameters, the network has {}",
                adam.len(),
                self.params.len()
            ));
        }
        self.adam = adam;
        Ok(())
    }

    /// The loss of `batch` and its gradient (layout order, overwriting `grad`), computed as
    /// two halves — rows `..split` with dropout seed `seeds[0]` and `split..` with `seeds[1]` —
    /// side by side when rayon has two threads. `denominator` divides the whole loss.
    pub fn gradient(
        &self,
        batch: Batch<'_>,
        split: usize,
        denominator: f32,
        seeds: [u64; 2],
        grads: &mut [Vec<f32>; 2],
    ) -> f32 {
        let k = batch.k;
        let half = |rows: std::ops::Range<usize>| Batch {
            inputs: &batch.inputs[rows.start * k..rows.end * k],
            targets: &batch.targets[rows.start * k..rows.end * k],
            masked: &batch.masked[rows.start * k..rows.end * k],
            weights: &batch.weights[rows.clone()],
            n: rows.len(),
            k,
        };
        let run = |b: Batch<'_>, seed: u64, grad: &mut Vec<f32>| {
            grad.clear();
            grad.resize(self.params.len(), 0.0);
            if b.n == 0 {
                return 0.0;
            }
            let masks = Masks::new(seed);
            pass::loss_and_gradient(
                &self.layout,
                &self.params,
                b,
                denominator,
                (&masks, self.dropout),
                grad,
            )
        };
        let (first, second) = grads.split_at_mut(1);
        let (a, b) = rayon::join(
            || run(half(0..split), seeds[0], &mut first[0]),
            || run(half(split..batch.n), seeds[1], &mut second[0]),
        );
        a + b
    }

    /// One Adam step with learning rate `lr` on the sum of the two gradients.
    pub fn step(&mut self, lr: f64, grads: &[Vec<f32>; 2]) {
        self.adam.step(lr, &mut self.params, &grads[0], &grads[1]);
    }

    /// Per-position probabilities over agents for `tokens` (`[rows][k]`), evaluation mode:
    /// `[rows][k][N]`.
    ///
    /// Each distinct row is evaluated once: a sample's teams all start empty and share their
    /// partial teams after a few members, so most rows repeat. A row's result does not depend
    /// on the other rows of the pass, except through which kernel a product of the rows takes
    /// ([`berteam_kernels::matmul::FEW_ROWS`]), so the distinct rows are padded (with copies of
    /// the first) to keep every product on the side of that bound that all rows would take:
    /// the result is the same, bit for bit, as evaluating every row.
    pub fn probabilities(&self, tokens: &[i64], k: usize) -> Vec<f32> {
        let (mut distinct, of_row) = distinct_rows(tokens, k);
        if distinct.len() == tokens.len() {
            return pass::probabilities(&self.layout, &self.params, tokens, k);
        }
        let few = berteam_kernels::matmul::FEW_ROWS;
        while tokens.len() > few && distinct.len() <= few {
            distinct.extend_from_within(..k);
        }
        let probs = pass::probabilities(&self.layout, &self.params, &distinct, k);
        let width = k * self.layout.agents;
        of_row
            .iter()
            .flat_map(|&d| &probs[d * width..(d + 1) * width])
            .copied()
            .collect()
    }
}

/// The distinct rows of `tokens` (`[rows][k]`), in order of first appearance, and for each
/// row the index of its distinct row.
fn distinct_rows(tokens: &[i64], k: usize) -> (Vec<i64>, Vec<usize>) {
    let mut index: std::collections::HashMap<&[i64], usize> = std::collections::HashMap::new();
    let mut distinct = Vec::new();
    let of_row = tokens
        .chunks_exact(k.max(1))
        .map(|row| {
            let next = index.len();
            *index.entry(row).or_insert_with(|| {
                distinct.extend_from_slice(row);
                next
            })
        })
        .collect();
    (distinct, of_row)
}
