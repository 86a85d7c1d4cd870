//! BERTeam as a team selector: batched masked-token training on the buffer of winning teams
//! (spec §2.1), team generation by filling masks in random order (§3.1–3.3), and the exact
//! distribution over teams (§3.5).

use std::collections::BTreeMap;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsAccumulator, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::activation::log_softmax;
use burn::tensor::TensorData;
use rand::Rng;
use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::buffer::{BufferConfig, ReplayBuffer, TrainItem};
use crate::context::TeamContext;
use crate::distribution::{normalise, NoiseModel, TeamDistribution};
use crate::model::{Berteam, BerteamConfig};
use crate::native::adam::Adam;
use crate::native::pass::Batch;
use crate::native::NativeNet;
use crate::selector::{
    check_count, validate_record, SampledTeam, SelectorError, SelectorRng, TeamSelector,
};

/// The most samples one update draws.
const MAX_BATCH: usize = 1 << 20;

/// Reads every parameter once, which makes burn initialise it.
struct InitialiseNow;

impl ModuleVisitor for InitialiseNow {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let _ = param.val();
    }
}

/// How the weighted per-item losses of a minibatch are combined.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossNormalization {
    /// `Σ wᵢ·CEᵢ / count`, as the original. Weights then also scale the step size: IPW
    /// weights up to 13 and age decay change the effective learning rate (spec §9.8). Default,
    /// to match the paper's training dynamics.
    #[default]
    SampleCount,
    /// `Σ wᵢ·CEᵢ / Σ wᵢ`: a weighted average whose step size does not depend on the weights'
    /// scale.
    WeightSum,
}

/// Training settings (spec §2.1); defaults are the original's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Adam learning rate. Default 1e-3 (torch's default; the experiments keep it).
    pub learning_rate: f64,
    /// Probabilities that a masked position shows `[MASK]`, a uniformly random agent, or the
    /// true agent. Default (0.8, 0.1, 0.1).
    pub replacement: [f64; 3],
    /// How the weighted loss is normalised. Default: by the sample count.
    pub normalization: LossNormalization,
    /// Compute the cross-attention over the single `[CLS2]` memory token once per batch
    /// (exactly the same function, see `model::DecoderLayer`). Default true; false runs the
    /// full per-sample attention, for measuring the saving.
    pub single_token_shortcut: bool,
    /// Which computation trains the network and evaluates it. Default: the crate's own
    /// kernels where they apply.
    #[serde(default)]
    pub backend: TrainBackend,
}

/// Which code computes BERTeam's passes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrainBackend {
    /// The crate's own `f32` forward and backward passes and Adam ([`crate::native`]) for a
    /// model without the observation input with the single-token shortcut on, burn's autodiff
    /// otherwise. Default.
    #[default]
    Native,
    /// burn's autodiff and Adam throughout: the reference the native kernels are tested
    /// against, and the computation of every result recorded before them.
    Burn,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            learning_rate: 1e-3,
            replacement: [0.8, 0.1, 0.1],
            normalization: LossNormalization::SampleCount,
            single_token_shortcut: true,
            backend: TrainBackend::Native,
        }
    }
}

/// The BERTeam team selector: network, optimiser and replay buffer.
pub struct BerteamSelector {
    config: BerteamConfig,
    train: TrainConfig,
    device: Device,
    model: Berteam,
    optim: ModuleOptimizer,
    /// The natively trained network; when present it, not `model`, holds the weights.
    native: Option<NativeNet>,
    /// The two halves' gradient buffers of the native step, kept between steps.
    grads: [Vec<f32>; 2],
    buffer: ReplayBuffer,
}

impl TrainConfig {
    /// Whether a model of `config` trains on the native kernels.
    pub fn uses_native(&self, config: &BerteamConfig) -> bool {
        self.backend == TrainBackend::Native
            && self.single_token_shortcut
            && config.observations.is_none()
    }
}

/// A minibatch of masked training examples, `batch` items of `k` positions flattened item by
/// item: inputs, targets, which positions count, each item's weight and context.
struct MaskedBatch {
    inputs: Vec<i64>,
    targets: Vec<i64>,
    masked: Vec<f32>,
    weights: Vec<f32>,
    contexts: Vec<Option<Arc<TeamContext>>>,
    batch: usize,
    k: usize,
}

impl BerteamSelector {
    /// A fresh selector on `device` (e.g. `Device::flex()`; training uses its autodiff
    /// decorator). `seed` initialises the network's weights.
    pub fn new(
        config: BerteamConfig,
        train: TrainConfig,
        buffer: BufferConfig,
        device: &Device,
        seed: u64,
    ) -> Result<Self, SelectorError> {
        config.validate().map_err(SelectorError::Config)?;
        let device = device.clone().autodiff();
        let model = crate::model::with_seeded_backend(&device, seed, || {
            let model = config.init(&device).train();
            // burn initialises parameters lazily, at first use, from the global generator:
            // initialise them now, while it holds this selector's seed.
            model.visit(&mut InitialiseNow);
            model
        });
        let optim = AdamConfig::new().with_epsilon(1e-8).init();
        let native = train
            .uses_native(&config)
            .then(|| NativeNet::from_burn(&config, &model))
            .transpose()
            .map_err(SelectorError::Config)?;
        Ok(Self {
            config,
            train,
            device,
            model,
            optim,
            native,
            grads: Default::default(),
            buffer: ReplayBuffer::new(buffer),
        })
    }

    /// The architecture.
    pub fn config(&self) -> &BerteamConfig {
        &self.config
    }

    /// The replay buffer.
    pub fn buffer(&self) -> &ReplayBuffer {
        &self.buffer
    }

    /// The training settings.
    pub fn train_config(&self) -> &TrainConfig {
        &self.train
    }

    /// The network as a burn module (training copy, on the autodiff device), with the current
    /// weights.
    pub fn network(&self) -> Berteam {
        match &self.native {
            Some(native) => native.to_burn(self.model.clone()),
            None => self.model.clone(),
        }
    }

    /// The optimiser's state: burn's, or the native kernels' Adam.
    pub(crate) fn optimizer(&self) -> Result<&ModuleOptimizer, &Adam> {
        match &self.native {
            Some(native) => Err(native.adam()),
            None => Ok(&self.optim),
        }
    }

    /// Replaces the trained state (used when loading a checkpoint): the network, the
    /// optimiser's state (burn's, or the native Adam) and the buffer.
    pub(crate) fn restore(
        &mut self,
        model: Berteam,
        optim: Result<ModuleOptimizer, Adam>,
        buffer: ReplayBuffer,
    ) -> Result<(), SelectorError> {
        self.model = model.train();
        match (&mut self.native, optim) {
            (Some(_), Err(adam)) => {
                let mut native = NativeNet::from_burn(&self.config, &self.model)
                    .map_err(SelectorError::Checkpoint)?;
                native.set_adam(adam).map_err(SelectorError::Checkpoint)?;
                self.native = Some(native);
            }
            (None, Ok(optim)) => self.optim = optim,
            _ => {
                return Err(SelectorError::Checkpoint(
                    "the optimiser state is of the other backend".into(),
                ))
            }
        }
        self.buffer = buffer;
        Ok(())
    }

    /// The network in evaluation mode (no dropout, no autodiff).
    pub fn inference_model(&self) -> Berteam {
        self.network().valid()
    }

    fn mask_id(&self) -> i64 {
        self.config.mask() as i64
    }

    /// Masks teams for the BERT loss: a mask rate drawn from `{0, 1/k, …, 1}` per team, one
    /// uniformly random position always masked, masked positions shown as `[MASK]`, a random
    /// agent or the truth (80/10/10 by default).
    fn mask_batch(&self, items: &[TrainItem], rng: &mut SelectorRng) -> MaskedBatch {
        let k = items[0].team.len();
        let n = self.config.num_agents;
        let [p_mask, p_random, _] = self.train.replacement;
        let mut b = MaskedBatch {
            inputs: vec![],
            targets: vec![],
            masked: vec![],
            weights: vec![],
            contexts: items.iter().map(|i| i.context.clone()).collect(),
            batch: items.len(),
            k,
        };
        for TrainItem { team, weight, .. } in items {
            let rate = rng.random_range(0..=k) as f64 / k as f64;
            let mut masked: Vec<bool> = (0..k).map(|_| rng.random::<f64>() < rate).collect();
            masked[rng.random_range(0..k)] = true;
            for (j, &a) in team.iter().enumerate() {
                let shown = if masked[j] {
                    let r = rng.random::<f64>();
                    if r < p_mask {
                        self.mask_id()
                    } else if r < p_mask + p_random {
                        rng.random_range(0..n) as i64
                    } else {
                        a as i64
                    }
                } else {
                    a as i64
                };
                b.inputs.push(shown);
                b.targets.push(a as i64);
                b.masked.push(if masked[j] { 1.0 } else { 0.0 });
            }
            b.weights.push(*weight as f32);
        }
        b
    }

    /// One Adam step on a minibatch of items; returns the loss.
    pub fn train_step(
        &mut self,
        items: &[TrainItem],
        rng: &mut SelectorRng,
    ) -> Result<f32, SelectorError> {
        if items.is_empty() {
            return Err(SelectorError::EmptyBatch);
        }
        let k = items[0].team.len();
        if items
            .iter()
            .any(|i| i.team.len() != k || i.team.iter().any(|&a| a >= self.config.num_agents))
        {
            return Err(SelectorError::BadTeam);
        }
        let mb = self.mask_batch(items, rng);
        let denominator = match self.train.normalization {
            LossNormalization::SampleCount => mb.batch as f32,
            LossNormalization::WeightSum => mb.weights.iter().sum::<f32>().max(f32::MIN_POSITIVE),
        };
        let seeds: [u64; 2] = [rng.random(), rng.random()];
        let split = mb.batch.div_ceil(2);
        Ok(match self.native.as_mut() {
            Some(native) => {
                let batch = Batch {
                    inputs: &mb.inputs,
                    targets: &mb.targets,
                    masked: &mb.masked,
                    weights: &mb.weights,
                    n: mb.batch,
                    k: mb.k,
                };
                let loss = native.gradient(batch, split, denominator, seeds, &mut self.grads);
                native.step(self.train.learning_rate, &self.grads);
                loss
            }
            None => self.step_in_halves(&mb, denominator, seeds, split),
        })
    }

    /// One Adam step on a masked minibatch, computed in two halves (rows `..split` and
    /// `split..`), one after the other. Each half's loss is its share of the minibatch loss, so
    /// the summed gradients are the minibatch's; each half draws its dropout masks from its
    /// own seed. `split = batch` computes it in one piece (the tests compare the two).
    /// Returns the loss.
    ///
    /// The halves once ran on two threads, the second on a `fork` of the model (its own
    /// autodiff graph). That leaked: every fork left state behind in burn's autodiff, and a
    /// step's time grew with the number of steps taken in the process (4.5 → 25 ms per step
    /// over 3,000 steps of a small model; a 50-agent coevolution's BERTeam update went from
    /// 0.24 s to 3 s in 2,000 generations). Sequentially the result is the same, bit for bit.
    fn step_in_halves(
        &mut self,
        mb: &MaskedBatch,
        denominator: f32,
        seeds: [u64; 2],
        split: usize,
    ) -> f32 {
        let first = self.half_step(&self.model, mb, 0..split, denominator, seeds[0]);
        let second = (split < mb.batch)
            .then(|| self.half_step(&self.model, mb, split..mb.batch, denominator, seeds[1]));
        let mut grads = GradientsAccumulator::<Berteam>::new();
        let (mut value, g) = first;
        grads.accumulate(&self.model, g);
        if let Some((v, g)) = second {
            value += v;
            grads.accumulate(&self.model, g);
        }
        self.model = self
            .optim
            .step(self.train.learning_rate, self.model.clone(), grads.grads());
        value
    }

    /// Loss and gradients (by parameter id) of `model` on the rows `rows` of a masked
    /// minibatch, the loss divided by
    /// `denominator` (the whole minibatch's), dropout masks from `seed`.
    fn half_step(
        &self,
        model: &Berteam,
        mb: &MaskedBatch,
        rows: std::ops::Range<usize>,
        denominator: f32,
        seed: u64,
    ) -> (f32, GradientsParams) {
        let masks = crate::model::Masks::new(seed);
        let d = &self.device;
        let (n, k) = (rows.len(), mb.k);
        let part = |v: &[i64]| v[rows.start * k..rows.end * k].to_vec();
        let inputs = Tensor::<2, Int>::from_data(TensorData::new(part(&mb.inputs), [n, k]), d);
        let targets = Tensor::<3, Int>::from_data(TensorData::new(part(&mb.targets), [n, k, 1]), d);
        let masked = Tensor::<2>::from_data(
            TensorData::new(mb.masked[rows.start * k..rows.end * k].to_vec(), [n, k]),
            d,
        );
        let weights =
            Tensor::<1>::from_data(TensorData::new(mb.weights[rows.clone()].to_vec(), [n]), d);
        let contexts: Vec<Option<&TeamContext>> = mb.contexts[rows.clone()]
            .iter()
            .map(|c| c.as_deref())
            .collect();
        let mut memory = model
            .contexts(&contexts, d, Some(&masks))
            .expect("contexts are checked when recorded");
        if !self.train.single_token_shortcut {
            memory = memory.per_sample(n);
        }
        let logp = log_softmax(model.logits(inputs, &memory, Some(&masks)), 2);
        let nll = -logp.gather(2, targets).reshape([n, k]);
        let per_item =
            (nll * masked.clone()).sum_dim(1).reshape([n]) / masked.sum_dim(1).reshape([n]);
        let loss = (per_item * weights).sum() / denominator;
        let value = loss.clone().into_scalar::<f32>();
        (value, GradientsParams::from_grads(loss.backward(), model))
    }

    /// Per-position probabilities for a batch of partial teams (rows of agent ids or `None`
    /// for a masked position), in evaluation mode: `[row][position][agent]`, flattened.
    fn position_probs(
        &self,
        context: Option<&TeamContext>,
        rows: &[Vec<Option<usize>>],
    ) -> Vec<f32> {
        let d = self.device.clone().inner();
        let k = rows[0].len();
        let ids: Vec<i64> = rows
            .iter()
            .flat_map(|r| r.iter().map(|m| m.map_or(self.mask_id(), |a| a as i64)))
            .collect();
        if let Some(native) = &self.native {
            return native.probabilities(&ids, k);
        }
        let model = self.model.valid();
        let teams = Tensor::<2, Int>::from_data(TensorData::new(ids, [rows.len(), k]), &d);
        let memory = model
            .contexts(&[context], &d, None)
            .expect("contexts are checked by the public methods")
            .repeat(rows.len());
        model
            .probabilities(teams, &memory)
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32 probabilities")
    }

    /// The exact distribution over ordered teams of size `k` under the sampler (random fill
    /// order, optional noise and valid-member masks `[position][agent]`), in evaluation mode.
    /// Computed level by level: all partial teams with the same number of filled positions are
    /// evaluated in one forward pass (`k` passes in all).
    pub fn exact_distribution(
        &self,
        k: usize,
        noise: Option<&NoiseModel>,
        valid: Option<&[Vec<bool>]>,
    ) -> Result<TeamDistribution, SelectorError> {
        self.exact_distribution_given(None, k, noise, valid)
    }

    /// [`exact_distribution`](Self::exact_distribution) conditioned on an observation context
    /// (the model must have the observation input).
    pub fn exact_distribution_given(
        &self,
        context: Option<&TeamContext>,
        k: usize,
        noise: Option<&NoiseModel>,
        valid: Option<&[Vec<bool>]>,
    ) -> Result<TeamDistribution, SelectorError> {
        let n = self.config.num_agents;
        check_size(n, k)?;
        self.check_context(context)?;
        let mut level: BTreeMap<Vec<Option<usize>>, f64> = BTreeMap::new();
        level.insert(vec![None; k], 1.0);
        for _ in 0..k {
            let rows: Vec<Vec<Option<usize>>> = level.keys().cloned().collect();
            let probs = self.position_probs(context, &rows);
            let mut next = BTreeMap::new();
            for (r, row) in rows.iter().enumerate() {
                let mass = level[row];
                let open: Vec<usize> = (0..k).filter(|&j| row[j].is_none()).collect();
                for &j in &open {
                    let p = member_distribution(
                        &probs[(r * k + j) * n..(r * k + j + 1) * n],
                        j,
                        noise,
                        valid,
                    );
                    for (a, pa) in p.into_iter().enumerate() {
                        if pa > 0.0 {
                            let mut child = row.clone();
                            child[j] = Some(a);
                            *next.entry(child).or_insert(0.0) += mass * pa / open.len() as f64;
                        }
                    }
                }
            }
            if next.is_empty() {
                // Every probability was NaN or 0: a diverged or damaged network.
                return Err(SelectorError::NotFinite);
            }
            level = next;
        }
        let mut dist = TeamDistribution {
            num_agents: n,
            team_size: k,
            probs: vec![0.0; n.pow(k as u32)],
        };
        for (team, p) in level {
            let t: Vec<usize> = team.into_iter().map(|m| m.expect("full team")).collect();
            let i = dist.index(&t);
            dist.probs[i] += p;
        }
        Ok(dist)
    }

    /// Fills the masked positions of `rows` one at a time, each time at a uniformly random
    /// masked position, sampling from the (noisy, valid-masked) distribution there. Returns per
    /// row the (noisy, clean) log-probability of the path and the first position filled.
    fn fill(
        &self,
        context: Option<&TeamContext>,
        rows: &mut [Vec<Option<usize>>],
        noise: Option<&NoiseModel>,
        valid: Option<&[Vec<bool>]>,
        rng: &mut SelectorRng,
    ) -> Vec<(f64, f64, Option<usize>)> {
        let n = self.config.num_agents;
        let k = rows[0].len();
        let mut logp = vec![(0.0, 0.0, None); rows.len()];
        while rows.iter().any(|r| r.contains(&None)) {
            let probs = self.position_probs(context, rows);
            for (r, row) in rows.iter_mut().enumerate() {
                let open: Vec<usize> = (0..k).filter(|&j| row[j].is_none()).collect();
                if open.is_empty() {
                    continue;
                }
                let j = open[rng.random_range(0..open.len())];
                let raw = &probs[(r * k + j) * n..(r * k + j + 1) * n];
                let clean = member_distribution(raw, j, None, valid);
                let noisy = member_distribution(raw, j, noise, valid);
                let a = sample_index(&noisy, rng);
                logp[r].0 += noisy[a].ln();
                logp[r].1 += clean[a].ln();
                logp[r].2.get_or_insert(j);
                row[j] = Some(a);
            }
        }
        logp
    }

    /// Samples `count` teams of size `k`, optionally each around a required `captain`
    /// (placed first at a position drawn ∝ P(captain there | empty team), without noise,
    /// spec §3.2).
    pub fn sample(
        &self,
        count: usize,
        k: usize,
        captain: Option<usize>,
        noise: Option<&NoiseModel>,
        rng: &mut SelectorRng,
    ) -> Result<Vec<SampledTeam>, SelectorError> {
        self.sample_given(None, count, k, captain, noise, rng)
    }

    /// [`sample`](Self::sample) conditioned on an observation context (the model must have
    /// the observation input).
    pub fn sample_given(
        &self,
        context: Option<&TeamContext>,
        count: usize,
        k: usize,
        captain: Option<usize>,
        noise: Option<&NoiseModel>,
        rng: &mut SelectorRng,
    ) -> Result<Vec<SampledTeam>, SelectorError> {
        let n = self.config.num_agents;
        check_size(n, k)?;
        self.check_context(context)?;
        if count == 0 {
            return Ok(Vec::new());
        }
        let captains = match captain {
            Some(c) => vec![Some(c); count],
            None => vec![None; count],
        };
        self.sample_around(context, &captains, k, noise, rng)
    }

    /// One team of size `k` around each captain of `captains` (in order), under an optional
    /// noise: each captain's position drawn ∝ `P(captain at j | empty team)` (spec §3.2),
    /// the rest filled as [`sample`](Self::sample) does. One forward pass per fill step for
    /// all teams together.
    pub fn sample_captained(
        &self,
        captains: &[usize],
        k: usize,
        noise: Option<&NoiseModel>,
        rng: &mut SelectorRng,
    ) -> Result<Vec<SampledTeam>, SelectorError> {
        check_size(self.config.num_agents, k)?;
        let captains: Vec<Option<usize>> = captains.iter().map(|&c| Some(c)).collect();
        self.sample_around(None, &captains, k, noise, rng)
    }

    fn sample_around(
        &self,
        context: Option<&TeamContext>,
        captains: &[Option<usize>],
        k: usize,
        noise: Option<&NoiseModel>,
        rng: &mut SelectorRng,
    ) -> Result<Vec<SampledTeam>, SelectorError> {
        let n = self.config.num_agents;
        let count = captains.len();
        check_count(count)?;
        if count == 0 {
            return Ok(Vec::new());
        }
        if captains.iter().flatten().any(|&c| c >= n) {
            return Err(SelectorError::BadTeam);
        }
        let mut rows = vec![vec![None; k]; count];
        let mut captain_logp = vec![0.0; count];
        let mut captain_at = vec![None; count];
        if captains.iter().any(Option::is_some) {
            let probs = self.position_probs(context, &[vec![None; k]]);
            for (i, c) in captains.iter().enumerate() {
                let Some(c) = *c else { continue };
                let mut at: Vec<f64> = (0..k).map(|j| probs[j * n + c] as f64).collect();
                normalise(&mut at);
                let j = sample_index(&at, rng);
                rows[i][j] = Some(c);
                captain_logp[i] = at[j].ln();
                captain_at[i] = Some(j);
            }
        }
        let logp = self.fill(context, &mut rows, noise, None, rng);
        // A diverged or damaged network gives NaN probabilities, which no team should come from.
        let nan_path = logp.iter().any(|&(noisy, _, _)| noisy.is_nan());
        if nan_path || captain_logp.iter().any(|p| p.is_nan()) {
            return Err(SelectorError::NotFinite);
        }
        Ok(rows
            .into_iter()
            .zip(logp)
            .zip(captain_logp.into_iter().zip(captain_at))
            .map(
                |((row, (noisy, clean, first)), (cap, cap_at))| SampledTeam {
                    members: row.into_iter().map(|m| m.expect("filled")).collect(),
                    first: cap_at.or(first).expect("a team has at least one position"),
                    path_log_prob: noisy + cap,
                    path_log_prob_clean: clean + cap,
                },
            )
            .collect())
    }

    /// The distribution of a member placed into an empty team of size `k`, averaged over the
    /// positions (the paper's "initial" plot): `[agent]`, no noise.
    pub fn empty_team_marginal(&self, k: usize) -> Result<Vec<f64>, SelectorError> {
        check_size(self.config.num_agents, k)?;
        let n = self.config.num_agents;
        let probs = self.position_probs(None, &[vec![None; k]]);
        Ok((0..n)
            .map(|a| (0..k).map(|j| probs[j * n + a] as f64).sum::<f64>() / k as f64)
            .collect())
    }

    /// Stores a game result in the buffer (kept if the outcome passes its filter); a bad
    /// team, outcome or weight is refused (see [`TeamSelector::record`]).
    pub fn record(
        &mut self,
        team: Vec<usize>,
        outcome: f64,
        weight: f64,
    ) -> Result<bool, SelectorError> {
        validate_record(&team, self.config.num_agents, outcome, weight)?;
        self.check_team_size(&team)?;
        Ok(self.buffer.push(team, outcome, weight))
    }

    /// Refuses a team whose size differs from the buffer's teams (an update trains on
    /// minibatches of one size).
    fn check_team_size(&self, team: &[usize]) -> Result<(), SelectorError> {
        match self.buffer.items().first() {
            Some(item) if item.team.len() != team.len() => Err(SelectorError::Config(format!(
                "a team of {} members ({team:?}); the buffer holds teams of {}",
                team.len(),
                item.team.len()
            ))),
            _ => Ok(()),
        }
    }

    /// [`record`](Self::record) with what the team saw in its game (the model must have the
    /// observation input, with the same observation length).
    pub fn record_with_context(
        &mut self,
        team: Vec<usize>,
        outcome: f64,
        weight: f64,
        context: TeamContext,
    ) -> Result<bool, SelectorError> {
        validate_record(&team, self.config.num_agents, outcome, weight)?;
        self.check_team_size(&team)?;
        self.check_context(Some(&context))?;
        Ok(self
            .buffer
            .push_with_context(team, outcome, weight, Some(Arc::new(context))))
    }

    /// Checks a context fits the model.
    fn check_context(&self, context: Option<&TeamContext>) -> Result<(), SelectorError> {
        let Some(c) = context else { return Ok(()) };
        match &self.config.observations {
            None => Err(SelectorError::Config(
                "this model has no observation input (BerteamConfig::observations)".into(),
            )),
            Some(o) if o.obs_dim != c.obs_dim => Err(SelectorError::Config(format!(
                "the context's observations have {} values, the model expects {}",
                c.obs_dim, o.obs_dim
            ))),
            Some(_) => c.validate().map_err(SelectorError::Config),
        }
    }

    /// One update: `ceil(batch / minibatch)` Adam steps, each on `minibatch` items drawn
    /// i.i.d. from the buffer (the last one smaller); returns the mean loss, or `None` if the
    /// buffer is empty.
    pub fn update(
        &mut self,
        batch: usize,
        minibatch: usize,
        rng: &mut SelectorRng,
    ) -> Result<Option<f32>, SelectorError> {
        if batch > MAX_BATCH || minibatch == 0 {
            return Err(SelectorError::Config(format!(
                "a batch of {batch} in minibatches of {minibatch}: the batch is limited to \
                 {MAX_BATCH} and a minibatch holds at least one item"
            )));
        }
        if self.buffer.is_empty() || batch == 0 {
            return Ok(None);
        }
        let minibatch = minibatch.min(batch);
        let (mut done, mut total) = (0, 0.0);
        while done < batch {
            let m = minibatch.min(batch - done);
            let items = self.buffer.sample(m, rng);
            total += self.train_step(&items, rng)? as f64 * m as f64;
            done += m;
        }
        Ok(Some((total / batch as f64) as f32))
    }
}

fn check_size(n: usize, k: usize) -> Result<(), SelectorError> {
    if k == 0 || (n as f64).powi(k as i32) > crate::selector::MAX_ENUMERATED_TEAMS {
        return Err(SelectorError::TooManyTeams {
            num_agents: n,
            team_size: k,
        });
    }
    Ok(())
}

/// The distribution at one position: the network's, then the noise model, then the valid
/// members of that position, renormalised.
fn member_distribution(
    raw: &[f32],
    position: usize,
    noise: Option<&NoiseModel>,
    valid: Option<&[Vec<bool>]>,
) -> Vec<f64> {
    let mut p: Vec<f64> = raw.iter().map(|&v| v as f64).collect();
    if let Some(noise) = noise {
        noise.apply(&mut p);
    }
    if let Some(valid) = valid {
        for (pi, ok) in p.iter_mut().zip(&valid[position]) {
            if !ok {
                *pi = 0.0;
            }
        }
    }
    normalise(&mut p);
    p
}

/// Inverse-CDF sampling of an index.
fn sample_index(p: &[f64], rng: &mut SelectorRng) -> usize {
    let u = rng.random::<f64>();
    let mut acc = 0.0;
    for (i, &pi) in p.iter().enumerate() {
        acc += pi;
        if u < acc {
            return i;
        }
    }
    p.iter().rposition(|&v| v > 0.0).unwrap_or(p.len() - 1)
}

impl TeamSelector for BerteamSelector {
    fn num_agents(&self) -> usize {
        self.config.num_agents
    }

    fn sample(
        &mut self,
        count: usize,
        k: usize,
        captain: Option<usize>,
        noise: Option<&NoiseModel>,
        rng: &mut SelectorRng,
    ) -> Result<Vec<SampledTeam>, SelectorError> {
        BerteamSelector::sample(self, count, k, captain, noise, rng)
    }

    fn distribution(
        &self,
        k: usize,
        noise: Option<&NoiseModel>,
    ) -> Result<TeamDistribution, SelectorError> {
        self.exact_distribution(k, noise, None)
    }

    fn record(
        &mut self,
        team: Vec<usize>,
        outcome: f64,
        weight: f64,
    ) -> Result<bool, SelectorError> {
        BerteamSelector::record(self, team, outcome, weight)
    }

    fn update(
        &mut self,
        batch: usize,
        minibatch: usize,
        rng: &mut SelectorRng,
    ) -> Result<Option<f32>, SelectorError> {
        BerteamSelector::update(self, batch, minibatch, rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::{ModuleVisitor, Param};
    use rand::SeedableRng;

    fn selector() -> BerteamSelector {
        let config = BerteamConfig {
            d_model: 32,
            d_ff: 64,
            encoder_layers: 2,
            decoder_layers: 2,
            dropout: 0.0,
            ..BerteamConfig::new(5)
        };
        let buffer = BufferConfig::default();
        let train = TrainConfig {
            backend: TrainBackend::Burn,
            ..TrainConfig::default()
        };
        BerteamSelector::new(config, train, buffer, &Device::flex(), 3).unwrap()
    }

    /// The largest difference between two distributions.
    fn max_diff(x: &[f64], y: &[f64]) -> f64 {
        x.iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max)
    }

    /// A burn-trained selector of a small random model with dropout.
    fn burn_selector(n: usize, d_ff: usize, seed: u64) -> BerteamSelector {
        let config = BerteamConfig {
            d_model: 32,
            d_ff,
            encoder_layers: 2,
            decoder_layers: 3,
            dropout: 0.1,
            ..BerteamConfig::new(n)
        };
        let train = TrainConfig {
            backend: TrainBackend::Burn,
            ..TrainConfig::default()
        };
        BerteamSelector::new(
            config,
            train,
            BufferConfig::default(),
            &Device::flex(),
            seed,
        )
        .unwrap()
    }

    /// Collects each parameter's gradient in visiting order (zeros where burn has none).
    struct GradReader<'a> {
        grads: &'a GradientsParams,
        out: Vec<f32>,
    }

    impl ModuleVisitor for GradReader<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let n = param.val().shape().num_elements();
            match self.grads.get::<D>(param.id) {
                Some(g) => self
                    .out
                    .extend(g.into_data().convert::<f32>().iter::<f32>()),
                None => self.out.extend(std::iter::repeat_n(0.0, n)),
            }
        }
    }

    /// `‖a − b‖ / ‖b‖` per tensor of the layout, the largest (tensors whose reference norm
    /// is below 1e-7 are compared in absolute terms).
    fn worst_relative_error(layout: &crate::native::layout::Layout, a: &[f32], b: &[f32]) -> f64 {
        let mut at = 0;
        let mut worst = 0.0f64;
        for shape in &layout.shapes {
            let len: usize = shape.iter().product();
            let (x, y) = (&a[at..at + len], &b[at..at + len]);
            let diff = x
                .iter()
                .zip(y)
                .map(|(p, q)| ((p - q) as f64).powi(2))
                .sum::<f64>();
            let norm = y.iter().map(|q| (*q as f64).powi(2)).sum::<f64>();
            let e = if norm > 1e-14 {
                (diff / norm).sqrt()
            } else {
                diff.sqrt()
            };
            worst = worst.max(e);
            at += len;
        }
        worst
    }

    fn random_items(n: usize, k: usize, count: usize, seed: u64) -> Vec<TrainItem> {
        let mut rng = SelectorRng::seed_from_u64(seed);
        (0..count)
            .map(|_| TrainItem {
                team: (0..k).map(|_| rng.random_range(0..n)).collect(),
                weight: rng.random_range(0.2..3.0),
                context: None,
            })
            .collect()
    }

    #[test]
    fn native_loss_and_gradients_equal_burns() {
        for (n, k, d_ff, count, seed) in [(5, 2, 64, 40, 1), (7, 3, 48, 33, 2), (50, 2, 128, 64, 3)]
        {
            let sel = burn_selector(n, d_ff, seed);
            let items = random_items(n, k, count, seed + 10);
            let mb = sel.mask_batch(&items, &mut SelectorRng::seed_from_u64(seed + 20));
            let denominator = count as f32;
            let (burn_loss, burn_grads) = sel.half_step(&sel.model, &mb, 0..count, denominator, 77);
            let mut reader = GradReader {
                grads: &burn_grads,
                out: Vec::new(),
            };
            sel.model.visit(&mut reader);
            let native = NativeNet::from_burn(&sel.config, &sel.model).unwrap();
            let batch = Batch {
                inputs: &mb.inputs,
                targets: &mb.targets,
                masked: &mb.masked,
                weights: &mb.weights,
                n: count,
                k,
            };
            let mut grads: [Vec<f32>; 2] = Default::default();
            // Everything in the first half, with the seed the burn pass used.
            let loss = native.gradient(batch, count, denominator, [77, 78], &mut grads);
            assert!(
                ((loss - burn_loss) / burn_loss).abs() < 1e-5,
                "N = {n}: loss {loss} vs burn's {burn_loss}"
            );
            let layout = crate::native::layout::Layout::new(&sel.config);
            let e = worst_relative_error(&layout, &grads[0], &reader.out);
            assert!(e < 1e-4, "N = {n}, k = {k}: gradient relative error {e}");
        }
    }

    #[test]
    fn native_probabilities_of_repeated_rows_equal_every_rows_bit_for_bit() {
        let sel = burn_selector(7, 64, 9);
        let native = NativeNet::from_burn(&sel.config, &sel.model).unwrap();
        let layout = crate::native::layout::Layout::new(&sel.config);
        let mask = sel.mask_id();
        let mut rng = SelectorRng::seed_from_u64(4);
        // Around the small-product bound (rows · k near 4) and well above it.
        for (rows, k, kinds) in [
            (3, 2, 1),
            (2, 2, 2),
            (5, 1, 1),
            (3, 3, 2),
            (50, 2, 3),
            (40, 3, 6),
        ] {
            let shapes: Vec<Vec<i64>> = (0..kinds)
                .map(|_| {
                    (0..k)
                        .map(|_| match rng.random_range(0..3) {
                            0 => mask,
                            _ => rng.random_range(0..7),
                        })
                        .collect()
                })
                .collect();
            let tokens: Vec<i64> = (0..rows)
                .flat_map(|_| shapes[rng.random_range(0..kinds)].clone())
                .collect();
            let every = crate::native::pass::probabilities(&layout, native.params(), &tokens, k);
            let distinct = native.probabilities(&tokens, k);
            assert_eq!(
                every.iter().map(|p| p.to_bits()).collect::<Vec<_>>(),
                distinct.iter().map(|p| p.to_bits()).collect::<Vec<_>>(),
                "{rows} rows of {k}, {kinds} distinct"
            );
        }
    }

    #[test]
    fn native_steps_track_burns_and_evaluate_alike() {
        let (n, k, count) = (6, 2, 48);
        let mut burn = burn_selector(n, 64, 5);
        let mut native = burn_selector(n, 64, 5);
        native.train.backend = TrainBackend::Native;
        native.native = Some(NativeNet::from_burn(&native.config, &native.model).unwrap());
        let dist = |s: &BerteamSelector| s.exact_distribution(k, None, None).unwrap().probs;
        assert!(
            max_diff(&dist(&burn), &dist(&native)) < 1e-6,
            "same weights, same distribution"
        );
        let before = dist(&burn);
        for step in 0..5 {
            let items = random_items(n, k, count, 100 + step);
            let (mut r1, mut r2) = (
                SelectorRng::seed_from_u64(step),
                SelectorRng::seed_from_u64(step),
            );
            let a = burn.train_step(&items, &mut r1).unwrap();
            let b = native.train_step(&items, &mut r2).unwrap();
            assert!(((a - b) / a).abs() < 1e-4, "step {step}: loss {a} vs {b}");
        }
        let (a, b) = (dist(&burn), dist(&native));
        assert!(
            max_diff(&a, &before) > 1e-3,
            "training moved the distribution"
        );
        assert!(
            max_diff(&a, &b) < 1e-4,
            "after 5 steps: {}",
            max_diff(&a, &b)
        );
        let layout = crate::native::layout::Layout::new(&burn.config);
        let mut burn_params = layout.read(&burn.model).unwrap();
        let mut native_params = native.native.as_ref().unwrap().params().to_vec();
        // A key bias adds the same q·b to every score of a query, which the softmax cancels:
        // its true gradient is 0 and both computations get rounding noise, which Adam turns
        // into steps of ±lr. Those are left out of the comparison.
        for l in &layout.decoder {
            let b = l.self_attn.k.b;
            burn_params[b..b + layout.d].fill(0.0);
            native_params[b..b + layout.d].fill(0.0);
        }
        let e = worst_relative_error(&layout, &native_params, &burn_params);
        assert!(e < 1e-4, "weights after 5 steps: relative error {e}");
    }

    #[test]
    fn a_diverged_network_is_refused_by_sampling_as_by_the_distribution() {
        let mut sel = selector();
        for t in 0..64 {
            sel.record(vec![t % 5, (t / 5) % 5], 1.0, 1e308).unwrap();
        }
        let mut rng = SelectorRng::seed_from_u64(1);
        let _ = sel.update(64, 32, &mut rng);
        let diverged = sel.exact_distribution(2, None, None).err();
        assert_eq!(
            diverged,
            Some(SelectorError::NotFinite),
            "weights of 1e308 diverge"
        );
        let sampled = sel.sample(4, 2, None, None, &mut rng);
        assert_eq!(sampled.err(), Some(SelectorError::NotFinite));
    }

    #[test]
    fn bad_results_are_refused_where_they_enter() {
        let mut sel = selector();
        let n = sel.num_agents();
        assert_eq!(
            sel.record(vec![0, n], 1.0, 1.0),
            Err(SelectorError::BadTeam)
        );
        assert_eq!(sel.record(vec![], 1.0, 1.0), Err(SelectorError::BadTeam));
        assert!(sel.record(vec![0, 1], 1.5, 1.0).is_err());
        assert!(sel.record(vec![0, 1], 1.0, f64::INFINITY).is_err());
        assert!(sel.buffer().is_empty(), "nothing bad was stored");
        assert_eq!(sel.record(vec![0, 1], 1.0, 1.0), Ok(true));
        let err = sel.record(vec![2], 1.0, 1.0).unwrap_err().to_string();
        assert!(
            err.contains("a team of 1 members ([2]); the buffer holds teams of 2"),
            "{err}"
        );
        assert_eq!(sel.buffer().len(), 1);
    }

    #[test]
    fn a_step_in_two_halves_equals_one_in_one_piece() {
        let (mut halves, mut whole, before) = (selector(), selector(), selector());
        let d0 = |s: &BerteamSelector| s.exact_distribution(2, None, None).unwrap().probs;
        assert_eq!(d0(&halves), d0(&whole), "same seed, same weights");
        let items: Vec<TrainItem> = (0..64)
            .map(|i| TrainItem {
                team: vec![i % 5, (i * 3 + 1) % 5],
                weight: 1.0 + (i % 3) as f64,
                context: None,
            })
            .collect();
        let mb = halves.mask_batch(&items, &mut SelectorRng::seed_from_u64(1));
        let la = halves.step_in_halves(&mb, 64.0, [1, 2], 32);
        let lb = whole.step_in_halves(&mb, 64.0, [1, 2], 64);
        assert!((la - lb).abs() < 1e-5, "loss {la} vs {lb}");
        let dist = |s: &BerteamSelector| s.exact_distribution(2, None, None).unwrap().probs;
        let (a, b, c) = (dist(&halves), dist(&whole), dist(&before));
        assert!(
            max_diff(&a, &b) < 1e-5,
            "halves vs whole: {}",
            max_diff(&a, &b)
        );
        assert!(max_diff(&a, &c) > 1e-3, "the step changed the model");
    }
}
