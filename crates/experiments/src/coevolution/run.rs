//! The generation loop: matchmaking, games, Elo, buffers, PPO updates, breeding, BERTeam.

use berteam_arena::{CaptainElo, Seed};
use berteam_dqn::DqnAgent;
use berteam_ppo::PpoAgent;
use berteam_selector::{BerteamSelector, NoiseModel, SampledTeam, SelectorRng};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::config::CoevolutionConfig;
use super::CoevolutionError;
use crate::member::{Member, MemberError};
use crate::population::behaviour::{aggression, team_type_mass};
use crate::population::breeding;
use crate::population::engine::{self, run_accessors, Bred, Rules, Streams};
use crate::population::fixed_teams::{fixed_teams, games_against_fixed, own_outcome, record_index};
use crate::population::TeamTrainingConfig;
use crate::stats::std_dev;

/// Generator streams derived from the run's seed.
const STREAMS: Streams = Streams {
    generation: 10,
    game: 11,
};
pub(crate) const AGENT_STREAM: u64 = 12;
const CLONE_STREAM: u64 = 13;
const SNAPSHOT_STREAM: u64 = 14;
const SELECTOR_WEIGHTS_STREAM: u64 = 15;
const PROBE_STREAM: u64 = 16;
const RATER_WEIGHTS_STREAM: u64 = 17;
const RATER_STREAM: u64 = 18;
const UNIFORM_GAMES_STREAM: u64 = 19;

/// A slot of the population: its member and the bookkeeping of breeding.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlotInfo {
    /// Generations since the member was created or cloned (its exploration noise).
    pub age: u64,
    /// Generations since the member was created or mutated.
    pub mutation_age: u64,
    /// Generation at which the current member was created or cloned.
    pub born: usize,
    /// The slot it was last cloned from, if any.
    pub cloned_from: Option<usize>,
}

/// What one generation did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GenerationStats {
    /// The generation (0-based).
    pub generation: usize,
    /// Games played.
    pub games: usize,
    /// Tied games.
    pub ties: usize,
    /// Mean undiscounted return of the PPO seats' episodes.
    pub mean_return: f64,
    /// Mean game length in steps.
    pub mean_steps: f64,
    /// Learning updates run: PPO updates, plus DQN gradient steps when DQN agents play.
    pub ppo_updates: usize,
    /// Clones made.
    pub clones: usize,
    /// Mutants made.
    pub mutants: usize,
    /// Standard deviation of the captain Elo (classic points).
    pub elo_spread: f64,
    /// Mean loss of the BERTeam update, if one ran.
    pub berteam_loss: Option<f32>,
    /// Seconds spent on the games (the uniformly formed ones of `rater_games` or
    /// `berteam_games` included), the agents' updates and breeding, and BERTeam's update (the
    /// rater's included).
    pub seconds: [f64; 3],
}

/// The sum of per-generation `counts`, at most `usize::MAX` (an edited history's counts may
/// be anything).
pub(crate) fn saturating_sum(counts: impl Iterator<Item = usize>) -> usize {
    counts.fold(0, usize::saturating_add)
}

impl GenerationStats {
    /// Games not tied (0 where an edited file records more ties than games).
    pub fn decisive(&self) -> usize {
        self.games.saturating_sub(self.ties)
    }
}

/// Aggression and BERTeam's team-type mass at one generation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Generations completed.
    pub generation: usize,
    /// Aggression per agent (spec §7.4).
    pub aggression: Vec<f64>,
    /// BERTeam's unordered mass by number of aggressive members (0 = defensive).
    pub type_mass: Vec<f64>,
    /// The same, order-compensated.
    pub type_mass_compensated: Vec<f64>,
}

/// The population's teams against the fixed teams at one generation: a cheap probe of
/// whether the population plays better than the scripted agents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    /// Generations completed.
    pub generation: usize,
    /// The teams sampled from BERTeam (without noise).
    pub teams: Vec<Vec<usize>>,
    /// Games won, tied and lost by the sampled teams, over all of them.
    pub record: [usize; 3],
}

impl Probe {
    /// The share of games won.
    pub fn win_rate(&self) -> f64 {
        self.record[0] as f64 / self.record.iter().sum::<usize>().max(1) as f64
    }
}

/// One clone: which slot was overwritten by a copy of which, and what breeding saw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CloneEvent {
    /// The generation (0-based) whose breeding made it.
    pub generation: usize,
    /// The slot overwritten.
    pub target: usize,
    /// The slot copied.
    pub source: usize,
    /// Captain Elo (classic points) of the target and the source before the copy.
    pub elo: [f64; 2],
    /// Generations the replaced agent had lived.
    pub target_age: u64,
}

/// The run's record over generations.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// One entry per generation.
    pub generations: Vec<GenerationStats>,
    /// Every `snapshot_every` generations.
    pub snapshots: Vec<Snapshot>,
    /// Every `probe_every` generations.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub probes: Vec<Probe>,
    /// Every clone, in order (a log: the state digest leaves it out).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clones: Vec<CloneEvent>,
    /// (generation, mean policy entropy in nats) of every generation with PPO updates: how
    /// exploration evolves (a log: the state digest leaves it out; runs checkpointed before it
    /// existed have it from their resume on).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub policy_entropy: Vec<(usize, f64)>,
    /// At every probe, the agent BERTeam's noise-free distribution puts in teams most often and
    /// that probability: a partner in nearly every team is what a clone over its slot breaks
    /// (a log the state digest leaves out, unless `protect_probed_partners` makes it part of
    /// the training).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub partners: Vec<Partner>,
}

/// BERTeam's favourite partner at one generation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Partner {
    /// The generation (as the probe's).
    pub generation: usize,
    /// The agent.
    pub agent: usize,
    /// Its probability of being in a team.
    pub share: f64,
}

/// A run in progress: everything needed to continue it exactly.
pub struct CoevolutionRun {
    pub(crate) config: CoevolutionConfig,
    pub(crate) members: Vec<Member>,
    pub(crate) slots: Vec<SlotInfo>,
    pub(crate) elo: CaptainElo,
    pub(crate) selector: BerteamSelector,
    /// The rater ([`CoevolutionConfig::has_rater`]), when asked for.
    pub(crate) rater: Option<BerteamSelector>,
    pub(crate) generation: usize,
    pub(crate) history: History,
}

/// A fresh BERTeam of the run's network and the buffer of `training`, its weights drawn from
/// `stream`.
fn berteam_from(
    config: &CoevolutionConfig,
    training: &TeamTrainingConfig,
    stream: u64,
) -> Result<BerteamSelector, CoevolutionError> {
    let seed = Seed(config.seed).derive(stream).0;
    Ok(training.new_berteam(&config.model, seed)?)
}

/// A fresh learner for `slot` (PPO or DQN by the slot's place in the population), seeded
/// by `key`.
fn fresh_agent(
    config: &CoevolutionConfig,
    slot: usize,
    key: u64,
) -> Result<Member, CoevolutionError> {
    let seed = Seed(config.seed).derive(AGENT_STREAM).derive(key).0;
    Ok(if slot < config.ppo_agents {
        Member::Ppo(Box::new(PpoAgent::new(config.ppo_config(slot), seed)?))
    } else {
        let agent = DqnAgent::new(config.dqn_config(), seed).map_err(MemberError::from)?;
        Member::Dqn(Box::new(agent))
    })
}

impl CoevolutionRun {
    /// A fresh run: `ppo_agents` new PPO agents, `dqn_agents` new DQN agents, then the fixed
    /// members, all at Elo 0.
    pub fn new(config: CoevolutionConfig) -> Result<Self, CoevolutionError> {
        config.validate()?;
        let mut members = Vec::with_capacity(config.population());
        for i in 0..config.learners() {
            members.push(fresh_agent(&config, i, i as u64)?);
        }
        members.extend(config.fixed.iter().map(|&f| Member::Fixed(f)));
        let n = members.len();
        Ok(Self {
            selector: berteam_from(&config, &config.team_training, SELECTOR_WEIGHTS_STREAM)?,
            rater: config
                .has_rater()
                .then(|| berteam_from(&config, &config.rater_training(), RATER_WEIGHTS_STREAM))
                .transpose()?,
            elo: CaptainElo::new(n, config.k_captain, config.k_member),
            slots: vec![
                SlotInfo {
                    age: 0,
                    mutation_age: 0,
                    born: 0,
                    cloned_from: None,
                };
                n
            ],
            members,
            generation: 0,
            history: History::default(),
            config,
        })
    }

    /// The settings.
    pub fn config(&self) -> &CoevolutionConfig {
        &self.config
    }

    /// Generations completed.
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// Whether every generation has run.
    pub fn finished(&self) -> bool {
        self.generation >= self.config.generations
    }

    /// The population.
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// Breeding bookkeeping per slot.
    pub fn slots(&self) -> &[SlotInfo] {
        &self.slots
    }

    /// Captain Elo per agent (classic, mean 1000).
    pub fn agent_elo(&self) -> Vec<f64> {
        self.elo.classic()
    }

    /// BERTeam.
    pub fn selector(&self) -> &BerteamSelector {
        &self.selector
    }

    /// The rater, if the run has one ([`CoevolutionConfig::has_rater`]).
    pub fn rater(&self) -> Option<&BerteamSelector> {
        self.rater.as_ref()
    }

    /// The record so far.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// The slots no clone may target this generation: BERTeam's favourite partners now
    /// (`breeding.protect_partners`) and at the last `protect_probed_partners` probes.
    fn protected_slots(&self, ages: &[u64]) -> Result<Vec<usize>, CoevolutionError> {
        let k = self.config.game.team_size;
        let breeding = &self.config.breeding;
        let mut slots = breeding.protected_partners(ages, k, || self.team_probs())?;
        let probed = self.history.partners.iter().rev();
        for p in probed.take(self.config.protect_probed_partners) {
            if !slots.contains(&p.agent) {
                slots.push(p.agent);
            }
        }
        Ok(slots)
    }

    /// BERTeam's noise-free distribution over ordered teams.
    fn team_probs(&self) -> Result<Vec<f64>, CoevolutionError> {
        let k = self.config.game.team_size;
        Ok(self.selector.exact_distribution(k, None, None)?.probs)
    }

    /// The slots of the breedable (learning) agents.
    fn breedable(&self) -> Vec<usize> {
        (0..self.members.len())
            .filter(|&i| self.members[i].learns())
            .collect()
    }

    /// Runs one generation (the population engine's step with this experiment's rules), then the
    /// snapshot and probe when due. Returns what it did.
    pub fn step_generation(
        &mut self,
        on_game: &(dyn Fn() + Sync),
    ) -> Result<GenerationStats, CoevolutionError> {
        let t0 = std::time::Instant::now();
        self.uniform_games()?;
        let uniform_seconds = t0.elapsed().as_secs_f64();
        let mut g = engine::step(self, on_game)?;
        g.seconds[0] += uniform_seconds;
        let stats = GenerationStats {
            generation: g.generation,
            games: g.games,
            ties: g.ties,
            mean_return: g.mean_return,
            mean_steps: g.mean_steps,
            ppo_updates: g.updates,
            clones: g.bred.clones,
            mutants: g.bred.mutants,
            elo_spread: std_dev(&self.elo.classic()),
            berteam_loss: g.selector_loss,
            seconds: g.seconds,
        };
        let every = self.config.snapshot_every;
        if every > 0 && self.generation.is_multiple_of(every) {
            self.snapshot()?;
        }
        let every = self.config.probe_every;
        if every > 0 && self.generation.is_multiple_of(every) {
            self.probe()?;
        }
        if let Some(h) = g.ppo_entropy {
            self.history.policy_entropy.push((g.generation, h));
        }
        self.history.generations.push(stats.clone());
        Ok(stats)
    }

    /// The buffer weight of a sampled team: 1, or its capped inverse path probability.
    fn ipw_weight(&self, team: &SampledTeam) -> f64 {
        match self.config.team_training.ipw_cap {
            None => 1.0,
            Some(cap) => captained_ipw(team, self.members.len(), cap),
        }
    }

    /// The games between uniformly formed teams ([`CoevolutionConfig::rater_games`] for the
    /// rater, [`CoevolutionConfig::berteam_games`] for BERTeam) on the generation's starting
    /// weights: both teams' members drawn uniformly and independently, every outcome recorded
    /// with weight 1. Streams of their own, so the run's other draws are untouched.
    fn uniform_games(&mut self) -> Result<(), CoevolutionError> {
        let (games, learner) = match (self.config.berteam_games, self.config.rater_games) {
            (0, 0) => return Ok(()),
            (0, k) => (k, self.rater.as_mut()),
            (k, _) => (k, Some(&mut self.selector)),
        };
        let Some(learner) = learner else {
            return Ok(());
        };
        let seed = Seed(self.config.seed)
            .derive(UNIFORM_GAMES_STREAM)
            .derive(self.generation as u64);
        let game = &self.config.game;
        let (n, k) = (self.members.len(), game.team_size);
        let mut rng = seed.derive(0).rng(0);
        let teams: Vec<[Vec<usize>; 2]> = (0..games)
            .map(|_| [(); 2].map(|_| (0..k).map(|_| rng.random_range(0..n)).collect()))
            .collect();
        let seats = teams
            .iter()
            .map(|[blue, red]| Member::players(&self.members, blue.iter().chain(red), game, false))
            .collect::<Result<Vec<_>, _>>()?;
        let played = berteam_arena::play_round(
            game,
            mctf::GameOptions::default(),
            seats,
            seed.derive(1),
            0,
            &|| {},
        )?;
        for ([blue, red], (result, _)) in teams.into_iter().zip(played) {
            let s = result.blue_outcome;
            learner.record(blue, s, 1.0)?;
            learner.record(red, 1.0 - s, 1.0)?;
        }
        Ok(())
    }

    /// Measures every agent's aggression and BERTeam's mass per team type now.
    /// Samples `probe_teams` teams from BERTeam and plays each against every fixed team once,
    /// on a random side, on streams of its own (the run's own draws are untouched).
    fn probe(&mut self) -> Result<(), CoevolutionError> {
        let seed = Seed(self.config.seed)
            .derive(PROBE_STREAM)
            .derive(self.generation as u64);
        let game = &self.config.game;
        let mut rng = SelectorRng::seed_from_u64(seed.derive(0).0);
        let teams: Vec<Vec<usize>> = self
            .selector
            .sample(
                self.config.probe_teams,
                game.team_size,
                None,
                None,
                &mut rng,
            )?
            .into_iter()
            .map(|t| t.members)
            .collect();
        let mut side_rng = seed.derive(1).rng(0);
        let (games, blue_side) =
            games_against_fixed(&self.members, game, &teams, 1, Some(&mut side_rng))?;
        let played = berteam_arena::play_round(
            game,
            mctf::GameOptions::default(),
            games,
            seed.derive(2),
            0,
            &|| {},
        )?;
        let mut record = [0usize; 3];
        for ((result, _), blue) in played.iter().zip(blue_side) {
            record[record_index(own_outcome(result.blue_outcome, blue))] += 1;
        }
        self.history.probes.push(Probe {
            generation: self.generation,
            teams,
            record,
        });
        let k = self.config.game.team_size;
        let share = breeding::team_shares(&self.team_probs()?, self.members.len(), k);
        let agent = breeding::favourite_partners(&share, 1)[0];
        self.history.partners.push(Partner {
            generation: self.generation,
            agent,
            share: share[agent],
        });
        Ok(())
    }

    fn snapshot(&mut self) -> Result<(), CoevolutionError> {
        let seed = Seed(self.config.seed)
            .derive(SNAPSHOT_STREAM)
            .derive(self.generation as u64);
        let game = &self.config.game;
        let opponents = fixed_teams(game.team_size);
        let agg = aggression(&self.members, game, &opponents, 1, seed, &|| {})?;
        let dist = self
            .selector
            .exact_distribution(self.config.game.team_size, None, None)?;
        let (plain, compensated) = team_type_mass(&dist, &agg);
        self.history.snapshots.push(Snapshot {
            generation: self.generation,
            aggression: agg,
            type_mass: plain,
            type_mass_compensated: compensated,
        });
        Ok(())
    }
}

impl Rules for CoevolutionRun {
    type Error = CoevolutionError;

    run_accessors!();

    /// The generation's teams: a random perfect matching of captains, each team built around
    /// its captain by the noisy BERTeam. Returns (blue, red) per game.
    fn matchmaking(
        &mut self,
        rng: &mut SelectorRng,
    ) -> Result<Vec<[SampledTeam; 2]>, CoevolutionError> {
        let n = self.members.len();
        let k = self.config.game.team_size;
        let ages: Vec<f64> = self.slots.iter().map(|s| s.age as f64).collect();
        let noise = NoiseModel::from_ages(&ages, self.config.team_training.noise_half_life);
        let mut captains: Vec<usize> = (0..n).collect();
        captains.shuffle(rng);
        let captains = &captains[..2 * self.config.games_per_generation()];
        let teams = self
            .selector
            .sample_captained(captains, k, Some(&noise), rng)?;
        let mut teams = teams.into_iter();
        Ok(std::iter::from_fn(|| Some([teams.next()?, teams.next()?])).collect())
    }

    /// Captain Elo, then one buffer push per team (kept by BERTeam if it won; none where
    /// BERTeam learns from uniformly formed games instead).
    fn score(
        &mut self,
        blue: &SampledTeam,
        red: &SampledTeam,
        s: f64,
    ) -> Result<(), CoevolutionError> {
        self.elo
            .update(&blue.members, blue.first, &red.members, red.first, s);
        let n = self.members.len();
        for (team, outcome) in [(blue, s), (red, 1.0 - s)] {
            if self.config.berteam_games == 0 {
                let weight = self.ipw_weight(team);
                self.selector
                    .record(team.members.clone(), outcome, weight)?;
            }
            if let (Some(rater), Some(cap)) = (&mut self.rater, self.config.rater_ipw_cap) {
                rater.record(team.members.clone(), outcome, captained_ipw(team, n, cap))?;
            }
        }
        Ok(())
    }

    /// Clones, re-centring, ageing, then mutation (spec §5.5).
    fn breed(&mut self, rng: &mut SelectorRng) -> Result<Bred, CoevolutionError> {
        let mut bred = Bred::default();
        let pool = self.breedable();
        let cfg = self.config.breeding.clone();
        let ages: Vec<u64> = self.slots.iter().map(|s| s.age).collect();
        let g = self.generation;
        let classic = self.elo.classic();
        // A clone's source is of its target's kind and, for PPO, role.
        let kinds: Vec<_> = self
            .members
            .iter()
            .enumerate()
            .map(|(s, m)| (std::mem::discriminant(m), self.config.is_defence_slot(s)))
            .collect();
        let partners = self.protected_slots(&ages)?;
        let drawn = breeding::clones(
            &self.elo.ratings,
            &ages,
            &pool,
            &kinds,
            &partners,
            &cfg,
            rng,
        );
        // Drawn every generation, made only when due: the same draws as the research's.
        let made = drawn.into_iter().filter(|_| cfg.clones_due(g));
        for r in made {
            let seed = Seed(self.config.seed)
                .derive(CLONE_STREAM)
                .derive(g as u64)
                .derive(r.target as u64);
            let mut clone = self.members[r.source].reseeded(seed.0);
            if cfg.push_old_rollout {
                if let (Member::Ppo(new), Member::Ppo(old)) = (&mut clone, &self.members[r.target])
                {
                    new.absorb_buffer(old.buffer())?;
                }
            }
            self.history.clones.push(CloneEvent {
                generation: g,
                target: r.target,
                source: r.source,
                elo: [classic[r.target], classic[r.source]],
                target_age: self.slots[r.target].age,
            });
            self.members[r.target] = clone;
            self.elo.ratings[r.target] = self.elo.ratings[r.source];
            self.slots[r.target].age = 0;
            self.slots[r.target].born = g + 1;
            self.slots[r.target].cloned_from = Some(r.source);
            bred.clones += 1;
        }
        self.elo.rebase();
        for s in &mut self.slots {
            s.age += 1;
            s.mutation_age += 1;
        }
        let mutation_ages: Vec<u64> = self.slots.iter().map(|s| s.mutation_age).collect();
        for m in breeding::mutants(&self.elo.ratings, &mutation_ages, &pool, &cfg, rng) {
            let key = (1 << 32) + (g as u64) * self.members.len() as u64 + m as u64;
            self.members[m] = fresh_agent(&self.config, m, key)?;
            self.elo.ratings[m] = self.elo.mean();
            self.slots[m] = SlotInfo {
                age: 0,
                mutation_age: 0,
                born: g + 1,
                cloned_from: None,
            };
            bred.mutants += 1;
        }
        Ok(bred)
    }

    fn update_selector(&mut self, rng: &mut SelectorRng) -> Result<Option<f32>, CoevolutionError> {
        let t = &self.config.team_training;
        let loss = self.selector.update(t.batch_size, t.minibatch, rng)?;
        if let Some(rater) = &mut self.rater {
            // Its own stream, so that the run's draws are the same with or without it.
            let seed = Seed(self.config.seed)
                .derive(RATER_STREAM)
                .derive(self.generation as u64);
            let mut rater_rng = SelectorRng::seed_from_u64(seed.0);
            let r = self.config.rater_training();
            rater.update(r.batch_size, r.minibatch, &mut rater_rng)?;
        }
        Ok(loss)
    }
}

/// The inverse-probability weight of a captained team of `n` agents,
/// `min(1 / (p · k · n^(k−1)), cap)`: `p` is the probability of its sampled path after the
/// captain (the captain's position, then the other members, with the noise), and
/// `k · n^(k−1)` the number of such paths, so that a uniformly drawn team weighs 1 as in the
/// original (`1 / (p · n^k)` for a team sampled whole, spec §4.2). The captains are drawn
/// alike for every agent (a shuffle), so their draw is left out; dividing by `n^k` instead
/// would weigh a uniform team `k / n` and scale every BERTeam step down by that much (the loss
/// is averaged over items, not weights).
fn captained_ipw(team: &SampledTeam, n: usize, cap: f64) -> f64 {
    let k = team.members.len() as i32;
    let paths = f64::from(k) * (n as f64).powi(k - 1);
    (1.0 / (team.path_log_prob.exp() * paths)).min(cap)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn team(members: Vec<usize>, p: f64) -> SampledTeam {
        SampledTeam {
            members,
            first: 0,
            path_log_prob: p.ln(),
            path_log_prob_clean: p.ln(),
        }
    }

    #[test]
    fn a_uniformly_drawn_captained_team_weighs_one() {
        // Teams of two of 50: the captain's seat 1/2, its partner 1/50.
        let w = captained_ipw(&team(vec![3, 7], 0.5 / 50.0), 50, 13.0);
        assert!((w - 1.0).abs() < 1e-12, "{w}");
        // Teams of three of 10: a seat of three, then two partners of ten each.
        let w = captained_ipw(&team(vec![1, 2, 3], 1.0 / 300.0), 10, 13.0);
        assert!((w - 1.0).abs() < 1e-12, "{w}");
        // A partner drawn 9 times as often as uniform weighs 1/9; a rare one is capped.
        let w = captained_ipw(&team(vec![3, 7], 0.5 * 0.18), 50, 13.0);
        assert!((w - 1.0 / 9.0).abs() < 1e-12, "{w}");
        assert_eq!(captained_ipw(&team(vec![3, 7], 1e-6), 50, 13.0), 13.0);
    }
}
