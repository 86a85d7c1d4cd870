//! Dropout with masks drawn from the training step's own generator.
//!
//! burn's `Dropout` draws its mask element by element from the backend's global generator:
//! about a quarter of a BERTeam update went there. Here a mask is one vector of
//! `0` / `1/(1 − p)` filled from a thread-local ChaCha8 generator (32 random bits per element,
//! kept when `bits ≥ p·2³²`) and applied with one multiplication. The generator is seeded from
//! the selector's generator at the start of each training step ([`seed_masks`]), so training
//! is reproducible and selectors on different threads do not share a stream.

use std::cell::RefCell;

use burn::prelude::*;
use burn::tensor::TensorData;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

thread_local! {
    static MASKS: RefCell<ChaCha8Rng> = RefCell::new(ChaCha8Rng::seed_from_u64(0));
}

/// Seeds this thread's mask generator.
pub fn seed_masks(seed: u64) {
    MASKS.with(|g| *g.borrow_mut() = ChaCha8Rng::seed_from_u64(seed));
}

/// A dropout mask of `shape`: each element `1/(1 − p)` with probability `1 − p`, else 0.
pub fn mask<const D: usize>(shape: [usize; D], p: f64, device: &Device) -> Tensor<D> {
    let n: usize = shape.iter().product();
    let threshold = (p * 4_294_967_296.0).round() as u64;
    let scale = (1.0 / (1.0 - p)) as f32;
    let values: Vec<f32> = MASKS.with(|g| {
        let mut g = g.borrow_mut();
        (0..n)
            .map(|_| {
                if u64::from(g.next_u32()) >= threshold {
                    scale
                } else {
                    0.0
                }
            })
            .collect()
    });
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// `x` with dropout `p` when `training` on an autodiff device, else `x` unchanged.
pub fn dropout<const D: usize>(x: Tensor<D>, p: f64, training: bool) -> Tensor<D> {
    if !training || p == 0.0 || !x.device().is_autodiff() {
        return x;
    }
    let device = x.device();
    let m = mask(x.dims(), p, &device);
    x * m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_keep_the_expected_fraction_and_scale() {
        seed_masks(1);
        let device = Device::flex();
        let m = mask([100, 1000], 0.1, &device)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let kept = m.iter().filter(|&&v| v > 0.0).count() as f64 / m.len() as f64;
        assert!((kept - 0.9).abs() < 0.005, "kept {kept}");
        assert!(m.iter().all(|&v| v == 0.0 || (v - 1.0 / 0.9).abs() < 1e-6));
        // Same seed, same mask.
        seed_masks(1);
        let again = mask([100, 1000], 0.1, &device)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(m, again);
        // Outside training, nothing changes.
        let x = Tensor::<2>::ones([3, 4], &device);
        let y = dropout(x.clone(), 0.5, false);
        assert_eq!(x.into_data(), y.into_data());
    }
}
