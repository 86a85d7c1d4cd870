//! One DQN gradient step (SB3 `DQN.train`): a minibatch from the replay buffer, the target
//! `y = r + (1 − done)·γ·max_a Q_target(s', a)`, the Huber (smooth-L1, β = 1) loss of
//! `Q(s, a)` against `y` averaged over the minibatch, the gradient clipped to a global norm of
//! `max_grad_norm`, one Adam step.

use berteam_kernels::grad::clip_grad_norm;
use berteam_kernels::mlp::{ForwardCache, Mlp};
use berteam_kernels::AdamState;
use rand::Rng;

use crate::config::DqnConfig;
use crate::replay::ReplayBuffer;

/// Memory a gradient step reuses.
#[derive(Debug, Clone, Default)]
pub struct StepScratch {
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    q_cache: ForwardCache,
    target_cache: ForwardCache,
    d_out: Vec<f32>,
    grad: Vec<f32>,
}

/// Huber loss of an error `δ` (β = 1) and its derivative.
pub fn huber(delta: f32) -> (f32, f32) {
    if delta.abs() < 1.0 {
        (0.5 * delta * delta, delta)
    } else {
        (delta.abs() - 0.5, delta.signum())
    }
}

/// The index of the largest value (the first of equal ones, as `torch.argmax`).
pub fn argmax(v: &[f32]) -> usize {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate() {
        if x > v[best] {
            best = i;
        }
    }
    best
}

/// One gradient step of `q` on a minibatch of `buffer`. Returns the loss, or `None` when the
/// buffer is empty.
pub fn gradient_step(
    config: &DqnConfig,
    q: &mut Mlp,
    target: &Mlp,
    adam: &mut AdamState,
    buffer: &ReplayBuffer,
    rng: &mut impl Rng,
    scratch: &mut StepScratch,
) -> Option<f32> {
    let idx = buffer.sample_indices(config.batch_size, rng);
    if idx.is_empty() {
        return None;
    }
    let (b, d, n_act) = (idx.len(), buffer.obs_len(), q.n_out());
    scratch.obs.clear();
    scratch.next_obs.clear();
    for &i in &idx {
        let t = buffer.get(i);
        scratch.obs.extend_from_slice(t.obs);
        scratch.next_obs.extend_from_slice(t.next_obs);
    }
    debug_assert_eq!(scratch.obs.len(), b * d);
    target.forward(&scratch.next_obs, b, &mut scratch.target_cache);
    q.forward(&scratch.obs, b, &mut scratch.q_cache);
    let (next_q, q_out) = (scratch.target_cache.output(), scratch.q_cache.output());
    scratch.d_out.clear();
    scratch.d_out.resize(b * n_act, 0.0);
    let mut loss = 0.0f32;
    for (j, &i) in idx.iter().enumerate() {
        let t = buffer.get(i);
        let row = &next_q[j * n_act..(j + 1) * n_act];
        let best = row[argmax(row)];
        let y = t.reward + if t.done { 0.0 } else { config.gamma * best };
        let a = t.action as usize;
        let (l, g) = huber(q_out[j * n_act + a] - y);
        loss += l;
        scratch.d_out[j * n_act + a] = g / b as f32;
    }
    scratch.grad.resize(q.params.len(), 0.0);
    q.backward(&scratch.q_cache, &mut scratch.d_out, &mut scratch.grad);
    clip_grad_norm(&mut scratch.grad, &mut [], config.max_grad_norm);
    adam.step(&config.adam, &mut q.params, &scratch.grad);
    Some(loss / b as f32)
}

/// `target ← τ·q + (1 − τ)·target` (SB3 `polyak_update`; τ = 1 copies).
pub fn polyak_update(q: &Mlp, target: &mut Mlp, tau: f32) {
    for (t, p) in target.params.iter_mut().zip(&q.params) {
        *t = if tau == 1.0 {
            *p
        } else {
            tau * p + (1.0 - tau) * *t
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::Transition;
    use berteam_kernels::mlp::Activation;
    use rand::SeedableRng;

    #[test]
    fn huber_is_quadratic_inside_and_linear_outside() {
        assert_eq!(huber(0.5), (0.125, 0.5));
        assert_eq!(huber(-3.0), (2.5, -1.0));
    }

    #[test]
    fn a_step_by_hand() {
        // A linear Q-network, 2 inputs, 2 actions: Q(x) = x·W + b. One transition, so the
        // minibatch repeats it.
        let mut config = DqnConfig::new(2, 2);
        config.hidden.clear();
        config.batch_size = 4;
        config.gamma = 0.5;
        let mut q = Mlp::zeros_with(&[2, 2], Activation::Relu);
        q.params = vec![1.0, 0.0, 0.0, 2.0, 0.1, -0.1]; // W = [[1, 0], [0, 2]], b = (0.1, -0.1)
        let mut target = q.clone();
        target.params = vec![0.0, 0.0, 0.0, 0.0, 3.0, 1.0]; // Q_target ≡ (3, 1)
        let mut buffer = ReplayBuffer::new(8, 2);
        buffer.push(Transition {
            obs: &[1.0, 1.0],
            action: 1,
            reward: 1.0,
            next_obs: &[5.0, 5.0],
            done: false,
        });
        // Q(s, 1) = 0 + 2 − 0.1 = 1.9; y = 1 + 0.5·3 = 2.5; δ = −0.6: loss 0.18, ∂/∂Q = −0.6.
        let mut adam = AdamState::new(q.params.len());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut scratch = StepScratch::default();
        let mut step = |q: &mut Mlp, buffer: &ReplayBuffer| {
            gradient_step(
                &config,
                q,
                &target,
                &mut adam,
                buffer,
                &mut rng,
                &mut scratch,
            )
            .unwrap()
        };
        let loss = step(&mut q, &buffer);
        assert!((loss - 0.18).abs() < 1e-6, "{loss}");
        // Gradient of W[.][1] and b[1] is −0.6 · (1, 1, 1); Adam's first step moves each by
        // +lr; the action-0 column has no gradient and stays.
        let lr = config.adam.learning_rate;
        let want = [1.0, lr, 0.0, 2.0 + lr, 0.1, -0.1 + lr];
        for (p, w) in q.params.iter().zip(want) {
            assert!((p - w).abs() < 4e-7, "{:?}", q.params);
        }
        // A terminal transition does not bootstrap.
        buffer = ReplayBuffer::new(8, 2);
        buffer.push(Transition {
            obs: &[0.0, 0.0],
            action: 0,
            reward: 0.1,
            next_obs: &[5.0, 5.0],
            done: true,
        });
        let loss = step(&mut q, &buffer);
        // Q(0, 0) = b[0] = 0.1 = y.
        assert!(loss.abs() < 1e-9);
    }

    #[test]
    fn polyak_mixes_and_copies() {
        let q = Mlp {
            sizes: vec![1, 1],
            params: vec![2.0, 4.0],
            activation: Activation::Relu,
        };
        let mut t = q.clone();
        t.params = vec![0.0, 0.0];
        polyak_update(&q, &mut t, 0.5);
        assert_eq!(t.params, vec![1.0, 2.0]);
        polyak_update(&q, &mut t, 1.0);
        assert_eq!(t.params, q.params);
    }
}
