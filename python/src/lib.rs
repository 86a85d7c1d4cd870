//! `berteam._core`: the Rust half of the Python package — the game (single and vectorised),
//! the fixed agents and the team selectors. The Python modules of `berteam` wrap these in the
//! PettingZoo, Gymnasium-style and selector APIs. Every long call releases the GIL; every bad
//! input raises `ValueError` naming it.

use berteam_arena::Seed;
use berteam_experiments::population::TeamTrainingConfig;
use berteam_selector::{
    BerteamConfig, BerteamSelector, BufferConfig, McaaSelector, SelectorRng, TeamSelector,
    TrainConfig,
};
use burn::prelude::Device;
use mctf::render::render_svg;
use mctf::{
    Action, CtfConfig, CtfEnv, Decision, FixedAgent, FixedPolicy, GameRng, PlayerId, Policy,
    RewardFn, Snapshot, NUM_ACTIONS,
};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rand::SeedableRng;
use rayon::prelude::*;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn config_from(json: Option<&str>) -> PyResult<CtfConfig> {
    match json {
        None => Ok(CtfConfig::default()),
        Some(text) => CtfConfig::from_json(text).map_err(value_error),
    }
}

fn reward_from(name: &str) -> PyResult<RewardFn> {
    match name {
        "custom_rew2" => Ok(RewardFn::CustomRew2),
        "sparse" => Ok(RewardFn::Sparse),
        "none" => Ok(RewardFn::None),
        other => Err(value_error(format!(
            "reward {other:?}: expected \"custom_rew2\", \"sparse\" or \"none\""
        ))),
    }
}

/// Checks and converts one game's actions.
fn actions_from(values: &[i64], players: usize) -> PyResult<Vec<Action>> {
    if values.len() != players {
        return Err(value_error(format!(
            "{} actions for {players} players",
            values.len()
        )));
    }
    values
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            u8::try_from(a).ok().and_then(Action::new).ok_or_else(|| {
                value_error(format!(
                    "action {a} of player {i} is outside 0 to {}",
                    NUM_ACTIONS - 1
                ))
            })
        })
        .collect()
}

fn observations_into(env: &CtfEnv, out: &mut [f32]) {
    let d = env.config().obs_len();
    for (p, chunk) in out.chunks_exact_mut(d).enumerate() {
        chunk.copy_from_slice(env.observation(PlayerId(p)));
    }
}

/// One Marine CTF game.
#[pyclass(module = "berteam._core")]
struct Game {
    env: CtfEnv,
}

#[pymethods]
impl Game {
    /// A game of `config` (a JSON object of `CtfConfig` keys; unknown keys are refused) with
    /// every player rewarded by `reward` ("custom_rew2", "sparse" or "none").
    #[new]
    #[pyo3(signature = (config=None, reward="custom_rew2"))]
    fn new(config: Option<&str>, reward: &str) -> PyResult<Self> {
        let mut env = CtfEnv::new(config_from(config)?).map_err(value_error)?;
        env.set_rewards(reward_from(reward)?);
        Ok(Self { env })
    }

    /// Starts a new game.
    fn reset(&mut self) {
        self.env.reset();
    }

    /// Every player's normalised observation, `(players, obs_len)` float32.
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (n, d) = (self.env.players().len(), self.env.config().obs_len());
        let mut out = vec![0.0; n * d];
        observations_into(&self.env, &mut out);
        out.into_pyarray(py).reshape([n, d])
    }

    /// One step with one action (0..17) per player: (observations, rewards, terminated,
    /// truncated).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f64>>,
        bool,
        bool,
    )> {
        let actions = actions_from(actions.as_slice()?, self.env.players().len())?;
        self.env.step(&actions).map_err(value_error)?;
        let rewards = self.env.rewards().to_vec().into_pyarray(py);
        Ok((
            self.observations(py)?,
            rewards,
            self.env.terminated(),
            self.env.truncated(),
        ))
    }

    /// Players.
    #[getter]
    fn num_players(&self) -> usize {
        self.env.players().len()
    }

    /// Players per team.
    #[getter]
    fn team_size(&self) -> usize {
        self.env.config().team_size
    }

    /// Observation length.
    #[getter]
    fn obs_len(&self) -> usize {
        self.env.config().obs_len()
    }

    /// Steps since the reset.
    #[getter]
    fn steps(&self) -> usize {
        self.env.steps()
    }

    /// Field width and height in metres.
    #[getter]
    fn world_size(&self) -> (f64, f64) {
        let [w, h] = self.env.config().world_size;
        (w, h)
    }

    /// The settings as JSON.
    fn config_json(&self) -> String {
        serde_json::to_string(self.env.config()).expect("a config serialises")
    }

    /// Per player: (x, y, heading in degrees, team 0/1, tagged, has flag).
    fn players(&self) -> Vec<(f64, f64, f64, usize, bool, bool)> {
        self.env
            .players()
            .iter()
            .map(|p| {
                let team = usize::from(p.team != mctf::Team::Blue);
                (p.pos[0], p.pos[1], p.heading, team, p.is_tagged, p.has_flag)
            })
            .collect()
    }

    /// Per flag (blue, red): (x, y, taken).
    fn flags(&self) -> Vec<(f64, f64, bool)> {
        self.env
            .flags()
            .iter()
            .map(|f| (f.pos[0], f.pos[1], f.taken))
            .collect()
    }

    /// The score counters as JSON.
    fn score_json(&self) -> String {
        serde_json::to_string(self.env.score()).expect("a score serialises")
    }

    /// The current state as an SVG picture.
    fn svg(&self) -> String {
        let snapshot = Snapshot::capture(&self.env, None, false);
        let labels: Vec<String> = (0..self.env.players().len())
            .map(|p| p.to_string())
            .collect();
        let caption = format!("step {}", self.env.steps());
        render_svg(self.env.config(), &[snapshot], &labels, &caption)
    }
}

/// Games in which some seats learn (their actions come from Python) and every other seat is
/// a fixed agent stepped in Rust: the engine of `VectorEnv` (every seat learns) and of the
/// Gymnasium and stable-baselines3 training adapters. Observations, rewards and final observations are the learning seats' only.
#[pyclass(module = "berteam._core")]
struct LearnerGames {
    envs: Vec<CtfEnv>,
    /// Per game, the fixed seats' policies and the game's generator (the random agent's).
    fixed: Vec<(Vec<(PlayerId, FixedPolicy)>, GameRng)>,
    learners: Vec<PlayerId>,
    /// `next_step` autoreset: a game that ended is reset by the next `step`, which ignores
    /// its actions (Gymnasium 1.x's default); otherwise at once (`same_step`).
    next_step: bool,
    /// Games that ended at the last step and wait for their reset (`next_step` only).
    pending: Vec<bool>,
}

/// The most games one `LearnerGames` holds.
const MAX_ENVS: usize = 1 << 16;

/// One `LearnerGames` step's arrays: observations, rewards, terminated, truncated, final
/// observations.
type LearnerStep<'py> = (
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray3<f32>>,
);

#[pymethods]
impl LearnerGames {
    /// `num_envs` games of `config`; `learners` are the seats Python plays, `fixed` maps every
    /// other seat to a fixed agent (0-6); `seed` seeds the random agent, game by game;
    /// `autoreset` is "next_step" or "same_step".
    #[new]
    #[pyo3(signature = (num_envs, learners, fixed, config=None, reward="custom_rew2", seed=0, autoreset="next_step"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        learners: Vec<usize>,
        fixed: Vec<(usize, u8)>,
        config: Option<&str>,
        reward: &str,
        seed: u64,
        autoreset: &str,
    ) -> PyResult<Self> {
        if num_envs == 0 || num_envs > MAX_ENVS {
            return Err(value_error(format!(
                "num_envs {num_envs} must be in 1..={MAX_ENVS}"
            )));
        }
        let next_step = match autoreset {
            "next_step" => true,
            "same_step" => false,
            other => {
                return Err(value_error(format!(
                    "autoreset {other:?}: expected \"next_step\" or \"same_step\""
                )))
            }
        };
        let cfg = config_from(config)?;
        let players = cfg.num_players();
        let mut seen = vec![false; players];
        for &seat in learners.iter().chain(fixed.iter().map(|(s, _)| s)) {
            if seat >= players || std::mem::replace(&mut seen[seat], true) {
                return Err(value_error(format!(
                    "seat {seat} is outside 0..{players} or given twice"
                )));
            }
        }
        if let Some(missing) = seen.iter().position(|&s| !s) {
            return Err(value_error(format!(
                "seat {missing} is neither a learner nor a fixed agent"
            )));
        }
        if learners.is_empty() {
            return Err(value_error("at least one seat must learn"));
        }
        let agents = fixed
            .iter()
            .map(|&(seat, a)| {
                FixedAgent::from_index(a)
                    .map(|agent| (PlayerId(seat), agent))
                    .ok_or_else(|| value_error(format!("agent {a} is not a fixed agent (0-6)")))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let mut env = CtfEnv::new(cfg.clone()).map_err(value_error)?;
        env.set_rewards(reward_from(reward)?);
        let fixed = (0..num_envs)
            .map(|g| {
                let policies = agents.iter().map(|&(p, a)| (p, a.policy(&cfg))).collect();
                (
                    policies,
                    GameRng::seed_from_u64(Seed(seed).derive(g as u64).0),
                )
            })
            .collect();
        Ok(Self {
            envs: vec![env; num_envs],
            fixed,
            learners: learners.into_iter().map(PlayerId).collect(),
            next_step,
            pending: vec![false; num_envs],
        })
    }

    /// Games.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Resets every game; the learners' observations `(num_envs, learners, obs_len)`.
    fn reset<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let (e, l, d) = self.shape();
        let mut obs = vec![0.0; e * l * d];
        let learners = &self.learners;
        py.detach(|| {
            self.envs
                .par_iter_mut()
                .zip(obs.par_chunks_mut(l * d))
                .for_each(|(env, out)| {
                    env.reset();
                    seats_into(env, learners, out);
                })
        });
        self.pending.fill(false);
        obs.into_pyarray(py).reshape([e, l, d])
    }

    /// One step of every game with the learners' actions `(num_envs, learners)`. With
    /// `next_step` autoreset a game that ended at the previous step is reset instead (its
    /// actions ignored; reward 0, not terminated or truncated); with `same_step` a game that
    /// ends is reset at once. Final observations hold an ended game's last observations
    /// (zeros elsewhere; under `next_step` they equal the returned ones).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, i64>,
    ) -> PyResult<LearnerStep<'py>> {
        let (e, l, d) = self.shape();
        if actions.shape() != [e, l] {
            return Err(value_error(format!(
                "actions of shape {:?}, expected ({e}, {l})",
                actions.shape()
            )));
        }
        let acts = actions
            .as_slice()?
            .chunks(l)
            .map(|c| actions_from(c, l))
            .collect::<PyResult<Vec<_>>>()?;
        let mut obs = vec![0.0f32; e * l * d];
        let mut fin = vec![0.0f32; e * l * d];
        let mut rew = vec![0.0f64; e * l];
        let mut ends = vec![(false, false); e];
        let (learners, next_step) = (&self.learners, self.next_step);
        py.detach(|| {
            self.envs
                .par_iter_mut()
                .zip(self.fixed.par_iter_mut())
                .zip(self.pending.par_iter_mut())
                .zip(acts.par_iter())
                .zip(obs.par_chunks_mut(l * d))
                .zip(fin.par_chunks_mut(l * d))
                .zip(rew.par_chunks_mut(l))
                .zip(ends.par_iter_mut())
                .with_min_len(8)
                .for_each(|(((((((env, fixed), pending), a), o), f), r), end)| {
                    if std::mem::take(pending) {
                        env.reset();
                    } else {
                        step_with_fixed(env, fixed, learners, a);
                        for (ri, &p) in r.iter_mut().zip(learners) {
                            *ri = env.rewards()[p.0];
                        }
                        *end = (env.terminated(), env.truncated());
                        if end.0 || end.1 {
                            seats_into(env, learners, f);
                            if next_step {
                                *pending = true;
                            } else {
                                env.reset();
                            }
                        }
                    }
                    seats_into(env, learners, o);
                })
        });
        let (term, trunc): (Vec<bool>, Vec<bool>) = ends.into_iter().unzip();
        Ok((
            obs.into_pyarray(py).reshape([e, l, d])?,
            rew.into_pyarray(py).reshape([e, l])?,
            term.into_pyarray(py),
            trunc.into_pyarray(py),
            fin.into_pyarray(py).reshape([e, l, d])?,
        ))
    }
}

impl LearnerGames {
    fn shape(&self) -> (usize, usize, usize) {
        let env = &self.envs[0];
        (self.envs.len(), self.learners.len(), env.config().obs_len())
    }
}

/// One step of a game: the learners' actions, the fixed seats' decisions on their
/// observations.
fn step_with_fixed(
    env: &mut CtfEnv,
    (policies, rng): &mut (Vec<(PlayerId, FixedPolicy)>, GameRng),
    learners: &[PlayerId],
    learner_actions: &[Action],
) {
    let mut actions = vec![Action::STOP; env.players().len()];
    for (&p, &a) in learners.iter().zip(learner_actions) {
        actions[p.0] = a;
    }
    let team_size = env.config().team_size;
    for (p, policy) in policies.iter_mut() {
        let decision = Decision {
            obs: env.observation(*p),
            normalizer: env.normalizer(),
            player: *p,
            team: p.team(team_size),
        };
        actions[p.0] = policy.act(&decision, rng);
    }
    env.step(&actions).expect("a running game steps");
}

/// The observations of `seats`, one after the other.
fn seats_into(env: &CtfEnv, seats: &[PlayerId], out: &mut [f32]) {
    let d = env.config().obs_len();
    for (&p, chunk) in seats.iter().zip(out.chunks_exact_mut(d)) {
        chunk.copy_from_slice(env.observation(p));
    }
}

/// A fixed-policy agent playing one env slot.
#[pyclass(module = "berteam._core")]
struct FixedPlayer {
    policy: FixedPolicy,
    env: CtfEnv,
    player: PlayerId,
    rng: GameRng,
}

#[pymethods]
impl FixedPlayer {
    /// Agent `agent` (0-6: attackers easy/medium/hard, defenders easy/medium/hard, random)
    /// playing env slot `player` of games of `config`; `seed` seeds the random agent.
    #[new]
    #[pyo3(signature = (agent, player, config=None, seed=0))]
    fn new(agent: u8, player: usize, config: Option<&str>, seed: u64) -> PyResult<Self> {
        let cfg = config_from(config)?;
        let fixed = FixedAgent::from_index(agent)
            .ok_or_else(|| value_error(format!("agent {agent} is not a fixed agent (0-6)")))?;
        if player >= cfg.num_players() {
            return Err(value_error(format!(
                "player {player} does not exist in a game of {} players",
                cfg.num_players()
            )));
        }
        Ok(Self {
            policy: fixed.policy(&cfg),
            env: CtfEnv::new(cfg).map_err(value_error)?,
            player: PlayerId(player),
            rng: GameRng::seed_from_u64(seed),
        })
    }

    /// The action for one normalised observation.
    fn act(&mut self, obs: PyReadonlyArray1<'_, f32>) -> PyResult<i64> {
        self.act_one(obs.as_slice()?)
    }

    /// The actions for a batch of observations `(batch, obs_len)`, in order.
    fn act_batch<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let rows = obs.as_array();
        let actions = rows
            .outer_iter()
            .map(|row| self.act_one(&row.iter().copied().collect::<Vec<f32>>()))
            .collect::<PyResult<Vec<i64>>>()?;
        Ok(actions.into_pyarray(py))
    }
}

impl FixedPlayer {
    fn act_one(&mut self, obs: &[f32]) -> PyResult<i64> {
        let d = self.env.config().obs_len();
        if obs.len() != d {
            return Err(value_error(format!(
                "an observation of {} values, expected {d}",
                obs.len()
            )));
        }
        let decision = Decision {
            obs,
            normalizer: self.env.normalizer(),
            player: self.player,
            team: self.player.team(self.env.config().team_size),
        };
        Ok(self.policy.act(&decision, &mut self.rng).index() as i64)
    }
}

fn rng_from(seed: u64) -> SelectorRng {
    SelectorRng::seed_from_u64(Seed(seed).0)
}

fn teams_to_py(teams: Vec<berteam_selector::SampledTeam>) -> Vec<(Vec<usize>, usize, f64)> {
    teams
        .into_iter()
        .map(|t| (t.members, t.first, t.path_log_prob))
        .collect()
}

fn selector_error(e: berteam_selector::SelectorError) -> PyErr {
    value_error(e)
}

/// BERTeam.
#[pyclass(module = "berteam._core", name = "BERTeam")]
struct Berteam {
    inner: BerteamSelector,
    rng: SelectorRng,
}

#[pymethods]
impl Berteam {
    /// BERTeam over `num_agents` agents with the paper's network (or the given sizes), Adam at
    /// `learning_rate`, a buffer of `capacity` winning teams; `seed` seeds the weights and the
    /// selector's generator.
    #[new]
    #[pyo3(signature = (num_agents, d_model=None, n_heads=None, layers=None, dropout=None, learning_rate=None, capacity=None, seed=0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_agents: usize,
        d_model: Option<usize>,
        n_heads: Option<usize>,
        layers: Option<usize>,
        dropout: Option<f64>,
        learning_rate: Option<f64>,
        capacity: Option<usize>,
        seed: u64,
    ) -> PyResult<Self> {
        // Every setting left out is the library's default.
        let paper = BerteamConfig::new(num_agents);
        let d_model = d_model.unwrap_or(paper.d_model);
        let layers = layers.unwrap_or(paper.decoder_layers);
        let config = BerteamConfig {
            d_model,
            n_heads: n_heads.unwrap_or(paper.n_heads),
            encoder_layers: layers,
            decoder_layers: layers,
            d_ff: d_model * paper.d_ff / paper.d_model,
            dropout: dropout.unwrap_or(paper.dropout),
            ..paper
        };
        let train = TrainConfig {
            learning_rate: learning_rate.unwrap_or(TrainConfig::default().learning_rate),
            ..TrainConfig::default()
        };
        let buffer = BufferConfig {
            capacity: capacity.unwrap_or(BufferConfig::default().capacity),
            ..BufferConfig::default()
        };
        let inner = BerteamSelector::new(config, train, buffer, &Device::flex(), seed)
            .map_err(selector_error)?;
        Ok(Self {
            inner,
            rng: rng_from(seed.wrapping_add(1)),
        })
    }

    /// Agents.
    #[getter]
    fn num_agents(&self) -> usize {
        self.inner.num_agents()
    }

    /// `count` teams of `k`, optionally around `captain`: (members, first position, log
    /// probability of the path) each.
    #[pyo3(signature = (count, k, captain=None))]
    fn sample(
        &mut self,
        py: Python<'_>,
        count: usize,
        k: usize,
        captain: Option<usize>,
    ) -> PyResult<Vec<(Vec<usize>, usize, f64)>> {
        let (inner, rng) = (&mut self.inner, &mut self.rng);
        let teams = py
            .detach(|| TeamSelector::sample(inner, count, k, captain, None, rng))
            .map_err(selector_error)?;
        Ok(teams_to_py(teams))
    }

    /// Stores a result (outcome in [0, 1]); returns whether it was kept.
    #[pyo3(signature = (team, outcome, weight=1.0))]
    fn record(&mut self, team: Vec<usize>, outcome: f64, weight: f64) -> PyResult<bool> {
        self.inner
            .record(team, outcome, weight)
            .map_err(selector_error)
    }

    /// One training update (by default coevolution's: 512 samples in minibatches of 64); its
    /// mean loss, or None with nothing to learn from.
    #[pyo3(signature = (batch=TeamTrainingConfig::default().batch_size, minibatch=TeamTrainingConfig::default().minibatch))]
    fn update(&mut self, py: Python<'_>, batch: usize, minibatch: usize) -> PyResult<Option<f32>> {
        let (inner, rng) = (&mut self.inner, &mut self.rng);
        py.detach(|| inner.update(batch, minibatch, rng))
            .map_err(selector_error)
    }

    /// The exact distribution over ordered teams of `k`, flat (team `(a_0, …)` at
    /// `Σ a_j·N^(k−1−j)`).
    fn distribution<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let inner = &self.inner;
        let dist = py
            .detach(|| inner.exact_distribution(k, None, None))
            .map_err(selector_error)?;
        Ok(dist.probs.into_pyarray(py))
    }

    /// The whole selector (network, optimiser, buffer, generator) as bytes.
    fn save<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = self
            .inner
            .to_bytes(Some(&self.rng))
            .map_err(selector_error)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// A selector saved by `save`.
    #[staticmethod]
    fn load(bytes: &[u8]) -> PyResult<Self> {
        let (inner, rng) =
            BerteamSelector::from_bytes(bytes, &Device::flex(), None).map_err(selector_error)?;
        let rng = rng.ok_or_else(|| PyRuntimeError::new_err("the file holds no generator"))?;
        Ok(Self { inner, rng })
    }
}

/// MCAA's mainland.
#[pyclass(module = "berteam._core", name = "MCAA")]
struct Mcaa {
    inner: McaaSelector,
    rng: SelectorRng,
}

#[pymethods]
impl Mcaa {
    /// A mainland over agents whose islands are `island_of`, learning at `update_rate`.
    #[new]
    #[pyo3(signature = (island_of, update_rate=None, seed=0))]
    fn new(island_of: Vec<usize>, update_rate: Option<f64>, seed: u64) -> PyResult<Self> {
        let rate = update_rate.unwrap_or_else(berteam_selector::mcaa::default_update_rate);
        Ok(Self {
            inner: McaaSelector::new(island_of, rate).map_err(selector_error)?,
            rng: rng_from(seed),
        })
    }

    /// Agents.
    #[getter]
    fn num_agents(&self) -> usize {
        self.inner.num_agents()
    }

    /// The island probabilities.
    fn island_probs(&self) -> Vec<f64> {
        self.inner.island_probs()
    }

    /// `count` teams of `k` (see `Berteam.sample`).
    #[pyo3(signature = (count, k, captain=None))]
    fn sample(
        &mut self,
        count: usize,
        k: usize,
        captain: Option<usize>,
    ) -> PyResult<Vec<(Vec<usize>, usize, f64)>> {
        let teams = self
            .inner
            .sample(count, k, captain, None, &mut self.rng)
            .map_err(selector_error)?;
        Ok(teams_to_py(teams))
    }

    /// Counts a result (only wins count); returns whether it was kept.
    #[pyo3(signature = (team, outcome, weight=1.0))]
    fn record(&mut self, team: Vec<usize>, outcome: f64, weight: f64) -> PyResult<bool> {
        self.inner
            .record(team, outcome, weight)
            .map_err(selector_error)
    }

    /// One step on the island logits; its loss, or None without wins to learn from.
    fn update(&mut self) -> PyResult<Option<f32>> {
        // MCAA's step uses every recorded result; the batch sizes do not apply.
        self.inner
            .update(0, 0, &mut self.rng)
            .map_err(selector_error)
    }

    /// The exact distribution over ordered teams of `k`, flat.
    fn distribution<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dist = self.inner.distribution(k, None).map_err(selector_error)?;
        Ok(dist.probs.into_pyarray(py))
    }

    /// The mainland and its generator as bytes (JSON).
    fn save<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let json = serde_json::to_vec(&(&self.inner, &self.rng)).map_err(value_error)?;
        Ok(PyBytes::new(py, &json))
    }

    /// A mainland saved by `save`.
    #[staticmethod]
    fn load(bytes: &[u8]) -> PyResult<Self> {
        let (inner, rng): (McaaSelector, SelectorRng) = serde_json::from_slice(bytes)
            .map_err(|e| value_error(format!("not a saved mainland: {e}")))?;
        inner.check().map_err(selector_error)?;
        Ok(Self { inner, rng })
    }
}

/// The library defaults of an experiment's settings, as JSON: `"fixed"` (a `FixedConfig`),
/// `"coevolve"` (`{"config": CoevolutionConfig, "analysis": AnalysisConfig}`, from `preset`:
/// `"capture"`, the default, or `"recorded"`) or `"compare"` (`{"configs":
/// [ComparisonConfig; 4], "eval": EvalConfig, "seed": 0}`, Table 2's four).
#[pyfunction]
#[pyo3(signature = (kind, preset=None))]
fn default_config(kind: &str, preset: Option<&str>) -> PyResult<String> {
    use berteam_experiments::coevolution::{AnalysisConfig, Preset};
    use berteam_experiments::comparison::{Algorithm, ComparisonConfig, EvalConfig};
    let preset = match (kind, preset) {
        (_, None) => Preset::default(),
        ("coevolve", Some(name)) => *Preset::ALL
            .iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| value_error(format!("unknown preset {name:?}: capture or recorded")))?,
        (other, Some(_)) => {
            return Err(value_error(format!(
                "presets are coevolve's, not {other:?}'s"
            )))
        }
    };
    let value = match kind {
        "fixed" => serde_json::to_value(berteam_experiments::FixedConfig::default()),
        "coevolve" => serde_json::to_value(Coevolve {
            config: preset.config(),
            analysis: AnalysisConfig::default(),
        }),
        "compare" => serde_json::to_value(Compare {
            configs: Algorithm::TABLE2.map(ComparisonConfig::new).to_vec(),
            eval: EvalConfig::default(),
            seed: 0,
        }),
        other => {
            return Err(value_error(format!(
                "unknown experiment {other:?}: fixed, coevolve or compare"
            )))
        }
    };
    Ok(value.map_err(value_error)?.to_string())
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Coevolve {
    config: berteam_experiments::coevolution::CoevolutionConfig,
    analysis: berteam_experiments::coevolution::AnalysisConfig,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Compare {
    configs: Vec<berteam_experiments::comparison::ComparisonConfig>,
    eval: berteam_experiments::comparison::EvalConfig,
    seed: u64,
}

/// Runs an experiment in this process (the GIL released) from its settings as JSON (see
/// `default_config`); returns its results as JSON: Table 1's rows, Figure 2's analysis or
/// Table 2.
#[pyfunction]
fn run_experiment(py: Python<'_>, kind: &str, settings: &str) -> PyResult<String> {
    use berteam_experiments::coevolution::CoevolutionRun;
    let parse_err = |e: serde_json::Error| value_error(format!("{kind} settings: {e}"));
    match kind {
        "fixed" => {
            let config: berteam_experiments::FixedConfig =
                serde_json::from_str(settings).map_err(parse_err)?;
            let results = py
                .detach(|| berteam_experiments::fixed::run_in_memory(config))
                .map_err(value_error)?;
            serde_json::to_string(&results).map_err(value_error)
        }
        "coevolve" => {
            let c: Coevolve = serde_json::from_str(settings).map_err(parse_err)?;
            let analysis = py
                .detach(|| {
                    // A bad analysis setting is refused before the training, not after it.
                    c.analysis
                        .validate(c.config.population(), c.config.game.team_size)?;
                    let mut run = CoevolutionRun::new(c.config)?;
                    while !run.finished() {
                        run.step_generation(&|| {})?;
                    }
                    run.analyze(&c.analysis, &|| {})
                })
                .map_err(value_error)?;
            serde_json::to_string(&analysis).map_err(value_error)
        }
        "compare" => {
            let c: Compare = serde_json::from_str(settings).map_err(parse_err)?;
            let table = py
                .detach(|| {
                    berteam_experiments::comparison::run_in_memory(&c.configs, &c.eval, c.seed)
                })
                .map_err(value_error)?;
            serde_json::to_string(&table).map_err(value_error)
        }
        other => Err(value_error(format!(
            "unknown experiment {other:?}: fixed, coevolve or compare"
        ))),
    }
}

/// Trains one Table 2 algorithm from its `ComparisonConfig` as JSON (the GIL released); returns
/// the trained run as checkpoint bytes, for `evaluate_comparison` (a sweep's training task).
#[pyfunction]
fn train_comparison<'py>(py: Python<'py>, config: &str) -> PyResult<Bound<'py, PyBytes>> {
    use berteam_experiments::comparison::{train, ComparisonConfig};
    let config: ComparisonConfig =
        serde_json::from_str(config).map_err(|e| value_error(format!("compare settings: {e}")))?;
    let bytes = py
        .detach(|| train(&config)?.to_bytes())
        .map_err(value_error)?;
    Ok(PyBytes::new(py, &bytes))
}

/// Table 2 of one seed (JSON, as `run_experiment("compare", ...)` returns) from the trained
/// runs of `train_comparison` (checkpoint bytes, one per config of `configs`, a JSON list, in
/// order), the evaluation settings `eval` (JSON) and the evaluation's `seed`.
#[pyfunction]
fn evaluate_comparison(
    py: Python<'_>,
    configs: &str,
    runs: Vec<Bound<'_, PyBytes>>,
    eval: &str,
    seed: u64,
) -> PyResult<String> {
    use berteam_experiments::comparison::{table_of_runs, ComparisonConfig, ComparisonRun};
    let parse_err = |e: serde_json::Error| value_error(format!("compare settings: {e}"));
    let configs: Vec<ComparisonConfig> = serde_json::from_str(configs).map_err(parse_err)?;
    let eval = serde_json::from_str(eval).map_err(parse_err)?;
    if configs.len() != runs.len() {
        return Err(value_error(format!(
            "{} configs for {} trained runs",
            configs.len(),
            runs.len()
        )));
    }
    let bytes: Vec<&[u8]> = runs.iter().map(|b| b.as_bytes()).collect();
    let table = py
        .detach(|| {
            let runs = bytes
                .iter()
                .zip(&configs)
                .map(|(b, c)| ComparisonRun::from_bytes(b, c))
                .collect::<Result<Vec<_>, _>>()?;
            table_of_runs(&runs, &eval, seed)
        })
        .map_err(value_error)?;
    serde_json::to_string(&table).map_err(value_error)
}

/// Table 2 of several seeds from tables of `evaluate_comparison` (a JSON list, each of its own
/// seeds, the same algorithms at the same generation), as `berteam compare --merge` makes it.
#[pyfunction]
fn merge_comparison(tables: &str) -> PyResult<String> {
    use berteam_experiments::comparison::report::{merge, Table2};
    let tables: Vec<Table2> =
        serde_json::from_str(tables).map_err(|e| value_error(format!("Table 2 tables: {e}")))?;
    let table = merge(&tables).map_err(value_error)?;
    serde_json::to_string(&table).map_err(value_error)
}

/// Env steps per second of the simulator alone, one core, uniformly random actions, resets
/// included (what `berteam bench sim` reports), for the Python benchmark's comparison.
#[pyfunction]
fn rust_steps_per_s(py: Python<'_>, seconds: f64) -> PyResult<f64> {
    use rand::Rng;
    let mut env = CtfEnv::new(CtfConfig::default()).map_err(value_error)?;
    let budget = std::time::Duration::from_secs_f64(seconds.clamp(0.1, 600.0));
    Ok(py.detach(|| {
        let mut rng = GameRng::seed_from_u64(1);
        let mut actions = vec![Action::STOP; env.players().len()];
        let (mut steps, start) = (0u64, std::time::Instant::now());
        while start.elapsed() < budget {
            for _ in 0..1000 {
                for a in &mut actions {
                    *a = Action::new(rng.random_range(0..NUM_ACTIONS as u8)).expect("in range");
                }
                env.step(&actions).expect("a running game steps");
                steps += 1;
                if env.terminated() || env.truncated() {
                    env.reset();
                }
            }
        }
        steps as f64 / start.elapsed().as_secs_f64()
    }))
}

/// The selectors' defaults, from the library's own configs, as JSON: BERTeam's network
/// (`BerteamConfig::new`), training (`TrainConfig`), buffer (`BufferConfig`) and update sizes
/// (the population runs' `TeamTrainingConfig`).
#[pyfunction]
fn selector_defaults() -> String {
    let (net, train, buffer, team) = (
        BerteamConfig::new(1),
        TrainConfig::default(),
        BufferConfig::default(),
        TeamTrainingConfig::default(),
    );
    serde_json::json!({
        "berteam": {
            "d_model": net.d_model,
            "n_heads": net.n_heads,
            "layers": net.decoder_layers,
            "dropout": net.dropout,
            "learning_rate": train.learning_rate,
            "capacity": buffer.capacity,
            "batch": team.batch_size,
            "minibatch": team.minibatch,
        }
    })
    .to_string()
}

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Game>()?;
    m.add_class::<LearnerGames>()?;
    m.add_class::<FixedPlayer>()?;
    m.add_class::<Berteam>()?;
    m.add_class::<Mcaa>()?;
    m.add_function(wrap_pyfunction!(default_config, m)?)?;
    m.add_function(wrap_pyfunction!(selector_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(run_experiment, m)?)?;
    m.add_function(wrap_pyfunction!(train_comparison, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_comparison, m)?)?;
    m.add_function(wrap_pyfunction!(merge_comparison, m)?)?;
    m.add_function(wrap_pyfunction!(rust_steps_per_s, m)?)?;
    m.add("NUM_ACTIONS", NUM_ACTIONS)?;
    Ok(())
}
