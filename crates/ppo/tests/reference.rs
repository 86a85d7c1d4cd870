//! The hand-written kernels against burn: same network, same minibatch, same loss and
//! gradients.

use berteam_kernels::grad::clip_grad_norm;
use berteam_ppo::ppo::{Minibatch, PolicyPass, ValuePass};
use berteam_ppo::reference::BurnActorCritic;
use berteam_ppo::{ActorCritic, PpoConfig, RolloutBuffer, Step};
use burn::prelude::Device;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_buffer(
    config: &PpoConfig,
    net: &ActorCritic,
    n: usize,
    rng: &mut ChaCha8Rng,
) -> RolloutBuffer {
    let d = config.net.obs_len;
    let mut b = RolloutBuffer::new(n, d);
    let mut scratch = berteam_ppo::Scratch::default();
    for t in 0..n {
        let obs: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
        let out = net.act_one(&obs, false, rng, &mut scratch);
        b.push(Step {
            obs: &obs,
            action: out.action as u32,
            // Perturb the old log-probabilities so some ratios fall outside the clip range.
            log_prob: out.log_prob + rng.random_range(-0.4..0.4),
            value: net.value_one(&obs, &mut scratch),
            reward: rng.random_range(-1.0..1.0),
            episode_start: t % 50 == 0,
        });
    }
    b
}

fn close(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len(), "{what} length");
    let scale = b.iter().fold(0.0f32, |m, x| m.max(x.abs())).max(1e-3);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 2e-4 * scale + 1e-7,
            "{what}[{i}]: {x} vs {y} (scale {scale})"
        );
    }
}

#[test]
fn loss_and_gradients_match_burn() {
    let device = Device::flex().autodiff();
    for (seed, ent_coef, hidden) in [
        (1u64, 0.0f32, vec![64, 64]),
        (2, 0.01, vec![96, 96]),
        (3, 0.0, vec![32]),
    ] {
        let mut config = PpoConfig::mctf();
        config.ent_coef = ent_coef;
        config.net.policy_hidden = hidden.clone();
        config.net.value_hidden = hidden;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut net = ActorCritic::new(&config.net, &mut rng);
        // Larger output weights than SB3's 0.01 gain, so the policy is far from uniform.
        let last = net.policy.layer(net.policy.layers() - 1);
        for p in &mut net.policy.params[last.w..last.b] {
            *p *= 100.0;
        }
        let buf = random_buffer(&config, &net, 64, &mut rng);
        let (adv, ret) = buf.advantages(
            berteam_ppo::BufferEnd {
                next_value: 0.3,
                done: false,
            },
            config.gamma,
            config.gae_lambda,
        );
        let idx: Vec<usize> = (0..64).collect();
        let mut mb = Minibatch::default();
        mb.gather(&buf, &idx, &adv, &ret, true);

        let (mut pi, mut vf) = (PolicyPass::default(), ValuePass::default());
        pi.run(&net.policy, &mb, &config);
        vf.run(&net.value, &mb, &config);
        assert!(pi.clip_fraction > 0.0, "some ratios are clipped");
        let ours = pi.loss - config.ent_coef * pi.entropy + config.vf_coef * vf.loss;

        let reference =
            BurnActorCritic::from_net(&net, &device).loss_and_grads(&mb, &config, &device);
        assert!(
            (ours - reference.total).abs() < 1e-5 * reference.total.abs().max(1.0),
            "loss {ours} vs {}",
            reference.total
        );
        close(&pi.grad, &reference.policy_grad, "policy gradient");
        close(&vf.grad, &reference.value_grad, "value gradient");
    }
}

#[test]
fn global_norm_clipping_scales_both_networks() {
    let (mut a, mut b) = (vec![3.0f32, 0.0], vec![4.0f32]);
    let norm = clip_grad_norm(&mut a, &mut b, 0.5);
    assert!((norm - 5.0).abs() < 1e-6);
    let scale = 0.5 / (5.0 + 1e-6);
    assert!((a[0] - 3.0 * scale).abs() < 1e-7 && (b[0] - 4.0 * scale).abs() < 1e-7);
    let (mut a, mut b) = (vec![0.1f32], vec![0.1f32]);
    clip_grad_norm(&mut a, &mut b, 0.5);
    assert_eq!((a[0], b[0]), (0.1, 0.1), "below the bound nothing changes");
}
