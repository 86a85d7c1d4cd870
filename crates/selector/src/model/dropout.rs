//! Dropout with masks drawn from the training pass's own generator.
//!
//! burn's `Dropout` draws its mask element by element from the backend's global generator:
//! about a quarter of a BERTeam update went there. Here a mask is one vector of
//! `0` / `1/(1 − p)` filled from a ChaCha8 generator (32 random bits per element, kept when
//! `bits ≥ p·2³²`) and applied with one multiplication. The generator ([`Masks`]) is seeded from
//! the selector's generator for each part of a training step and passed down the forward pass,
//! so training is reproducible whatever the threads do.

use std::cell::RefCell;

use burn::prelude::*;
use burn::tensor::TensorData;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The dropout masks of one training pass: a generator the pass draws every mask from, in
/// order. It is passed down the forward pass explicitly (not a thread-local), so the draws do
/// not depend on which thread runs which part of the work.
#[derive(Debug)]
pub struct Masks(RefCell<ChaCha8Rng>);

impl Masks {
    /// A mask source seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self(RefCell::new(ChaCha8Rng::seed_from_u64(seed)))
    }
}

impl Masks {
    /// Fills `out` with the next mask values, in order: each `1/(1 − p)` with probability
    /// `1 − p`, else 0 (32 random bits per element, kept when `bits ≥ p·2³²`). Every mask of
    /// the crate, burn's and the native kernels', is drawn here.
    pub fn fill(&self, p: f64, out: &mut [f32]) {
        let threshold = (p * 4_294_967_296.0).round() as u64;
        let scale = (1.0 / (1.0 - p)) as f32;
        let mut g = self.0.borrow_mut();
        // Words in blocks rather than one `next_u32` call each: `fill` takes the same words in
        // the same order (the block generator hands out whole words), and the selection below
        // vectorises.
        let mut words = [0u32; 256];
        for chunk in out.chunks_mut(words.len()) {
            let words = &mut words[..chunk.len()];
            g.fill(words);
            for (v, &w) in chunk.iter_mut().zip(words.iter()) {
                *v = if u64::from(w) >= threshold {
                    scale
                } else {
                    0.0
                };
            }
        }
    }
}

/// A dropout mask of `shape`: each element `1/(1 − p)` with probability `1 − p`, else 0.
pub fn mask<const D: usize>(
    shape: [usize; D],
    p: f64,
    masks: &Masks,
    device: &Device,
) -> Tensor<D> {
    let mut values = vec![0.0f32; shape.iter().product()];
    masks.fill(p, &mut values);
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// `x` with dropout `p` when training (`masks` given), else `x` unchanged.
pub fn dropout<const D: usize>(x: Tensor<D>, p: f64, masks: Option<&Masks>) -> Tensor<D> {
    match masks {
        Some(masks) if p > 0.0 => {
            let device = x.device();
            let m = mask(x.dims(), p, masks, &device);
            x * m
        }
        _ => x,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_keep_the_expected_fraction_and_scale() {
        let device = Device::flex();
        let m = mask([100, 1000], 0.1, &Masks::new(1), &device)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let kept = m.iter().filter(|&&v| v > 0.0).count() as f64 / m.len() as f64;
        assert!((kept - 0.9).abs() < 0.005, "kept {kept}");
        assert!(m.iter().all(|&v| v == 0.0 || (v - 1.0 / 0.9).abs() < 1e-6));
        // Same seed, same mask.
        let again = mask([100, 1000], 0.1, &Masks::new(1), &device)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(m, again);
        // Outside training, nothing changes.
        let x = Tensor::<2>::ones([3, 4], &device);
        let y = dropout(x.clone(), 0.5, None);
        assert_eq!(x.into_data(), y.into_data());
    }

    #[test]
    fn masks_take_the_generator_words_one_per_element_in_order() {
        use rand::RngCore;
        let masks = Masks::new(7);
        let mut words = ChaCha8Rng::seed_from_u64(7);
        let p: f64 = 0.3;
        let threshold = (p * 4_294_967_296.0).round() as u64;
        // Lengths around the block size, one after another from the same generator.
        for len in [1, 255, 256, 257, 1000, 3] {
            let mut out = vec![f32::NAN; len];
            masks.fill(p, &mut out);
            for v in out {
                let kept = u64::from(words.next_u32()) >= threshold;
                assert_eq!(v, if kept { (1.0 / (1.0 - p)) as f32 } else { 0.0 });
            }
        }
    }
}
