//! The generation loop: matchmaking, games, Elo, buffers, PPO updates, breeding, BERTeam.

use std::time::Instant;

use berteam_arena::{CaptainElo, Seed};
use berteam_dqn::DqnAgent;
use berteam_ppo::PpoAgent;
use berteam_selector::{
    BerteamSelector, BufferConfig, NoiseModel, SampledTeam, SelectorRng, TrainConfig,
};
use burn::prelude::Device;
use mctf::GameResult;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use super::analysis::{aggression, games_against_fixed, own_outcome, record_index, team_type_mass};
use super::breeding;
use super::config::CoevolutionConfig;
use super::CoevolutionError;
use crate::member::{absorb_all, play_training_games, Member, MemberError, Player, Record};
use crate::stats::std_dev;

/// Generator streams derived from the run's seed.
pub(crate) const GENERATION_STREAM: u64 = 10;
pub(crate) const GAME_STREAM: u64 = 11;
pub(crate) const AGENT_STREAM: u64 = 12;
pub(crate) const CLONE_STREAM: u64 = 13;
pub(crate) const SNAPSHOT_STREAM: u64 = 14;
const SELECTOR_WEIGHTS_STREAM: u64 = 15;
const PROBE_STREAM: u64 = 16;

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
    /// Seconds spent on the games, the agents' updates and breeding, and BERTeam's update.
    pub seconds: [f64; 3],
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
}

/// A run in progress: everything needed to continue it exactly.
pub struct CoevolutionRun {
    pub(crate) config: CoevolutionConfig,
    pub(crate) members: Vec<Member>,
    pub(crate) slots: Vec<SlotInfo>,
    pub(crate) elo: CaptainElo,
    pub(crate) selector: BerteamSelector,
    pub(crate) generation: usize,
    pub(crate) history: History,
}

pub(crate) fn new_selector(
    config: &CoevolutionConfig,
) -> Result<BerteamSelector, CoevolutionError> {
    let t = &config.team_training;
    let train = TrainConfig {
        learning_rate: t.learning_rate,
        ..TrainConfig::default()
    };
    let buffer = BufferConfig {
        capacity: t.capacity,
        half_life: t.buffer_half_life,
        ..BufferConfig::default()
    };
    let seed = Seed(config.seed).derive(SELECTOR_WEIGHTS_STREAM).0;
    Ok(BerteamSelector::new(
        config.model.clone(),
        train,
        buffer,
        &Device::flex(),
        seed,
    )?)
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
        Member::Ppo(Box::new(PpoAgent::new(config.ppo.clone(), seed)?))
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
            selector: new_selector(&config)?,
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

    /// The record so far.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// The slots of the breedable (learning) agents.
    fn breedable(&self) -> Vec<usize> {
        (0..self.members.len())
            .filter(|&i| self.members[i].learns())
            .collect()
    }

    /// The generation's teams: a random perfect matching of captains, each team built around
    /// its captain by the noisy BERTeam. Returns (blue, red) per game.
    fn matchmaking(
        &self,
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

    /// Runs one generation. Returns what it did.
    pub fn step_generation(
        &mut self,
        on_game: &(dyn Fn() + Sync),
    ) -> Result<GenerationStats, CoevolutionError> {
        let g = self.generation;
        let seed = Seed(self.config.seed);
        let mut rng = SelectorRng::seed_from_u64(seed.derive(GENERATION_STREAM).derive(g as u64).0);
        let t0 = Instant::now();
        let teams = self.matchmaking(&mut rng)?;
        let played = play_training_games(
            &self.members,
            &self.config.game,
            &teams,
            seed.derive(GAME_STREAM).derive(g as u64),
            on_game,
        )?;
        let t1 = Instant::now();

        let mut stats = GenerationStats {
            generation: g,
            games: played.len(),
            ..GenerationStats::default()
        };
        let records = self.fold_results(&teams, played, &mut stats)?;
        stats.ppo_updates = self.absorb(records)?;
        self.breed(&mut stats, &mut rng)?;
        self.generation += 1;
        let t2 = Instant::now();

        if self
            .generation
            .is_multiple_of(self.config.team_training.train_freq)
        {
            let t = &self.config.team_training;
            let loss = self.selector.update(t.batch_size, t.minibatch, &mut rng)?;
            if loss.is_some_and(|l| !l.is_finite()) {
                return Err(CoevolutionError::NotFinite {
                    generation: g,
                    what: "BERTeam's training loss".into(),
                });
            }
            stats.berteam_loss = loss;
        }
        let t3 = Instant::now();
        stats.elo_spread = std_dev(&self.elo.classic());
        stats.seconds = [
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t2).as_secs_f64(),
        ];
        let every = self.config.snapshot_every;
        if every > 0 && self.generation.is_multiple_of(every) {
            self.snapshot()?;
        }
        let every = self.config.probe_every;
        if every > 0 && self.generation.is_multiple_of(every) {
            self.probe()?;
        }
        self.history.generations.push(stats.clone());
        Ok(stats)
    }

    /// Folds the games' results in, in game order: captain Elo, BERTeam's buffer, the
    /// generation's statistics. Returns each agent's episode records, in game and seat order.
    fn fold_results(
        &mut self,
        teams: &[[SampledTeam; 2]],
        played: Vec<(GameResult, Vec<Player>)>,
        stats: &mut GenerationStats,
    ) -> Result<Vec<Vec<Record>>, CoevolutionError> {
        let mut records: Vec<Vec<Record>> = vec![Vec::new(); self.members.len()];
        let (mut return_sum, mut episodes) = (0.0, 0usize);
        for ([blue, red], (result, seats)) in teams.iter().zip(played) {
            let s = result.blue_outcome;
            stats.ties += (s == 0.5) as usize;
            stats.mean_steps += result.steps as f64;
            self.elo
                .update(&blue.members, blue.first, &red.members, red.first, s);
            for (team, outcome) in [(blue, s), (red, 1.0 - s)] {
                let weight = self.ipw_weight(team);
                self.selector
                    .record(team.members.clone(), outcome, weight)?;
            }
            let members = blue.members.iter().chain(&red.members);
            for (&m, seat) in members.zip(seats) {
                if let Some(rec) = seat.into_record() {
                    return_sum += rec.reward_sum();
                    episodes += 1;
                    records[m].push(rec);
                }
            }
        }
        stats.mean_steps /= stats.games.max(1) as f64;
        stats.mean_return = return_sum / episodes.max(1) as f64;
        Ok(records)
    }

    /// The buffer weight of a sampled team: 1, or its inverse path probability (capped).
    fn ipw_weight(&self, team: &SampledTeam) -> f64 {
        match self.config.team_training.ipw_cap {
            None => 1.0,
            Some(cap) => {
                let n = self.members.len() as f64;
                let k = team.members.len() as i32;
                (1.0 / (team.path_log_prob.exp() * n.powi(k))).min(cap)
            }
        }
    }

    /// Every agent takes in its records in game order. Returns the number of updates run.
    fn absorb(&mut self, records: Vec<Vec<Record>>) -> Result<usize, CoevolutionError> {
        absorb_all(&mut self.members, records).map_err(|e| match e {
            MemberError::NotFinite { agent } => CoevolutionError::NotFinite {
                generation: self.generation,
                what: format!("agent {agent}'s networks"),
            },
            e => e.into(),
        })
    }

    /// Clones, re-centring, ageing, then mutation (spec §5.5).
    fn breed(
        &mut self,
        stats: &mut GenerationStats,
        rng: &mut SelectorRng,
    ) -> Result<(), CoevolutionError> {
        let pool = self.breedable();
        let cfg = self.config.breeding.clone();
        let ages: Vec<u64> = self.slots.iter().map(|s| s.age).collect();
        let g = self.generation;
        let classic = self.elo.classic();
        let kinds: Vec<_> = self.members.iter().map(std::mem::discriminant).collect();
        for r in breeding::clones(&self.elo.ratings, &ages, &pool, &kinds, &cfg, rng) {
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
            stats.clones += 1;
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
            stats.mutants += 1;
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
        Ok(())
    }

    fn snapshot(&mut self) -> Result<(), CoevolutionError> {
        let seed = Seed(self.config.seed)
            .derive(SNAPSHOT_STREAM)
            .derive(self.generation as u64);
        let agg = aggression(&self.members, &self.config.game, 1, seed, &|| {})?;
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
