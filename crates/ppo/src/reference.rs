//! The same networks, loss and update in `burn` (flex CPU backend, autodiff): the reference
//! the hand-written kernels are tested against, and the baseline they are measured by.
//!
//! One difference in the update: burn's optimiser clips each parameter's gradient norm to
//! `max_grad_norm` separately, where SB3 clips the global norm. The loss and gradients before
//! clipping are the same function; [`BurnActorCritic::loss_and_grads`] is what the tests compare.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamConfig as BurnAdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::activation::log_softmax;
use burn::tensor::TensorData;
use rand::seq::SliceRandom;
use rand::Rng;

use crate::actor_critic::ActorCritic;
use crate::ppo::{Minibatch, PpoConfig};
use crate::rollout::{BufferEnd, RolloutBuffer};
use berteam_kernels::mlp::Mlp;

/// An MLP of burn `Linear` layers, `tanh` between them.
#[derive(Module, Debug)]
pub struct BurnMlp {
    layers: Vec<Linear>,
}

impl BurnMlp {
    /// The same weights as `mlp`, on `device`.
    pub fn from_mlp(mlp: &Mlp, device: &Device) -> Self {
        let layers = (0..mlp.layers())
            .map(|l| {
                let s = mlp.layer(l);
                let w = TensorData::new(mlp.params[s.w..s.b].to_vec(), [s.n_in, s.n_out]);
                let b = TensorData::new(mlp.params[s.b..s.b + s.n_out].to_vec(), [s.n_out]);
                Linear {
                    weight: Param::from_tensor(Tensor::from_data(w, device)),
                    bias: Some(Param::from_tensor(Tensor::from_data(b, device))),
                }
            })
            .collect();
        Self { layers }
    }

    /// `x [batch, in] → [batch, out]`.
    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if l < last {
                x = x.tanh();
            }
        }
        x
    }

    /// The gradients in the flat layout of [`Mlp`].
    fn flat_grads(&self, grads: &burn::tensor::Gradients) -> Vec<f32> {
        let mut out = Vec::new();
        for layer in &self.layers {
            let w = layer.weight.val().grad(grads).expect("weight gradient");
            out.extend(w.into_data().try_to_vec::<f32>().expect("f32"));
            let b = layer.bias.as_ref().expect("bias").val();
            out.extend(
                b.grad(grads)
                    .expect("bias gradient")
                    .into_data()
                    .try_to_vec::<f32>()
                    .expect("f32"),
            );
        }
        out
    }
}

/// The policy and value networks in burn.
#[derive(Module, Debug)]
pub struct BurnActorCritic {
    /// Policy network.
    pub policy: BurnMlp,
    /// Value network.
    pub value: BurnMlp,
}

/// Loss terms of one minibatch.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceLoss {
    /// Total loss.
    pub total: f32,
    /// Gradient of the policy network (flat layout).
    pub policy_grad: Vec<f32>,
    /// Gradient of the value network (flat layout).
    pub value_grad: Vec<f32>,
}

impl BurnActorCritic {
    /// The same weights as `net`, on `device` (an autodiff device for training).
    pub fn from_net(net: &ActorCritic, device: &Device) -> Self {
        Self {
            policy: BurnMlp::from_mlp(&net.policy, device),
            value: BurnMlp::from_mlp(&net.value, device),
        }
    }

    /// SB3's PPO loss of a minibatch (advantages already normalised as the config says).
    pub fn loss(&self, mb: &Minibatch, config: &PpoConfig, device: &Device) -> Tensor<1> {
        let n = mb.actions.len();
        let obs = Tensor::<2>::from_data(
            TensorData::new(mb.obs.clone(), [n, config.net.obs_len]),
            device,
        );
        let actions: Vec<i64> = mb.actions.iter().map(|&a| a as i64).collect();
        let actions = Tensor::<2, Int>::from_data(TensorData::new(actions, [n, 1]), device);
        let vec1 = |v: &[f32]| Tensor::<1>::from_data(TensorData::new(v.to_vec(), [n]), device);
        let (old, adv, ret) = (
            vec1(&mb.old_log_probs),
            vec1(&mb.advantages),
            vec1(&mb.returns),
        );

        let log_p_all = log_softmax(self.policy.forward(obs.clone()), 1);
        let log_p = log_p_all.clone().gather(1, actions).reshape([n]);
        let ratio = (log_p - old).exp();
        let clip = config.clip_range;
        let s1 = adv.clone() * ratio.clone();
        let s2 = adv * ratio.clamp(1.0 - clip, 1.0 + clip);
        let policy_loss = -s1.min_pair(s2).mean();
        let entropy = -(log_p_all.clone().exp() * log_p_all).sum_dim(1).mean();
        let values = self.value.forward(obs).reshape([n]);
        let value_loss = (ret - values).powi_scalar(2).mean();
        policy_loss - entropy * config.ent_coef + value_loss * config.vf_coef
    }

    /// The loss and its gradients (before clipping). `self` must live on an autodiff device.
    pub fn loss_and_grads(
        &self,
        mb: &Minibatch,
        config: &PpoConfig,
        device: &Device,
    ) -> ReferenceLoss {
        let loss = self.loss(mb, config, device);
        let total = loss.clone().into_scalar::<f32>();
        let grads = loss.backward();
        ReferenceLoss {
            total,
            policy_grad: self.policy.flat_grads(&grads),
            value_grad: self.value.flat_grads(&grads),
        }
    }
}

/// burn's Adam with SB3's settings (ε 1e-5) and per-parameter norm clipping, for [`update`].
pub fn optimizer(config: &PpoConfig) -> ModuleOptimizer {
    BurnAdamConfig::new()
        .with_beta_1(config.adam.beta1)
        .with_beta_2(config.adam.beta2)
        .with_epsilon(config.adam.eps)
        .with_grad_clipping(Some(GradientClippingConfig::Norm(config.max_grad_norm)))
        .init()
}

/// One PPO update through burn: the same minibatches as [`crate::ppo::update`] would draw from
/// the same generator. Returns the updated model.
pub fn update(
    config: &PpoConfig,
    mut model: BurnActorCritic,
    optim: &mut ModuleOptimizer,
    buf: &RolloutBuffer,
    end: BufferEnd,
    rng: &mut impl Rng,
    device: &Device,
) -> BurnActorCritic {
    let (adv, ret) = buf.advantages(end, config.gamma, config.gae_lambda);
    let mut order: Vec<usize> = (0..buf.len()).collect();
    let mut mb = Minibatch::default();
    for _ in 0..config.n_epochs {
        order.shuffle(rng);
        for idx in order.chunks(config.minibatch) {
            mb.gather(buf, idx, &adv, &ret, config.normalize_advantage);
            let loss = model.loss(&mb, config, device);
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(config.adam.learning_rate as f64, model, grads);
        }
    }
    model
}
