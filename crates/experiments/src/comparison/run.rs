//! One algorithm's run: islands of learners, a team selector, a fitness, a breeder.

use std::time::Instant;

use berteam_arena::{play_round, CaptainElo, Seed};
use berteam_dqn::DqnAgent;
use berteam_ppo::PpoAgent;
use berteam_selector::{
    BerteamSelector, BufferConfig, McaaSelector, NoiseModel, SampledTeam, SelectorRng,
    TeamDistribution, TeamSelector, TrainConfig,
};
use burn::prelude::Device;
use mctf::GameOptions;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::config::{AgentKind, BreederKind, ComparisonConfig, SelectorKind};
use super::niche::{grid_elites, niche_protected, NicheSelection};
use super::ComparisonError;
use crate::coevolution::analysis::{aggression_game, aggression_metric};
use crate::coevolution::breeding::{
    clones_among, without_elite_by, EloSelection, RateSelection, Replacement, Selection,
};
use crate::member::{absorb_all, play_training_games, Member, MemberError, Player, Record};

const GENERATION_STREAM: u64 = 20;
const GAME_STREAM: u64 = 21;
const AGENT_STREAM: u64 = 22;
const CLONE_STREAM: u64 = 23;
const BEHAVIOUR_STREAM: u64 = 24;
const SELECTOR_WEIGHTS_STREAM: u64 = 25;

/// The team selector of a run.
pub enum Selector {
    /// BERTeam.
    Berteam(Box<BerteamSelector>),
    /// MCAA's mainland.
    Mcaa(McaaSelector),
}

impl Selector {
    /// The exact distribution over ordered teams of `k`, without noise.
    pub fn distribution(&self, k: usize) -> Result<TeamDistribution, ComparisonError> {
        Ok(match self {
            Selector::Berteam(b) => b.exact_distribution(k, None, None)?,
            Selector::Mcaa(m) => m.distribution(k, None)?,
        })
    }
}

/// The fitness breeding selects by.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Fitness {
    /// Captain Elo (BERTeam runs, spec §5.4).
    Elo(CaptainElo),
    /// An EMA of every member's outcomes (MCAA runs, spec §6.1).
    Rate(Vec<f64>),
}

impl Fitness {
    /// One value per slot (scaled Elo, or the win-rate estimate).
    pub fn values(&self) -> &[f64] {
        match self {
            Fitness::Elo(e) => &e.ratings,
            Fitness::Rate(r) => r,
        }
    }

    fn values_mut(&mut self) -> &mut [f64] {
        match self {
            Fitness::Elo(e) => &mut e.ratings,
            Fitness::Rate(r) => r,
        }
    }
}

/// Breeding bookkeeping of one slot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlotInfo {
    /// Generations since creation or cloning.
    pub age: u64,
    /// Behaviour (aggression) at its last measurement, if any.
    pub behaviour: Option<f64>,
    /// It played (or was cloned) since its last measurement.
    pub changed: bool,
}

/// What one generation did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ComparisonStats {
    /// The generation (0-based).
    pub generation: usize,
    /// Games played.
    pub games: usize,
    /// Tied games.
    pub ties: usize,
    /// Mean undiscounted return of the learners' episodes.
    pub mean_return: f64,
    /// Learning updates (PPO updates and DQN gradient steps).
    pub updates: usize,
    /// Clones made.
    pub clones: usize,
    /// Behaviour games played for the MAP-Elites breeders.
    pub behaviour_games: usize,
    /// The team selector's loss, if it updated.
    pub selector_loss: Option<f32>,
    /// Seconds: games; agents' learning, fitness, behaviour games and breeding; the team
    /// selector's update.
    pub seconds: [f64; 3],
}

/// A run in progress.
pub struct ComparisonRun {
    pub(crate) config: ComparisonConfig,
    pub(crate) members: Vec<Member>,
    pub(crate) slots: Vec<SlotInfo>,
    pub(crate) island_of: Vec<usize>,
    pub(crate) fitness: Fitness,
    pub(crate) selector: Selector,
    pub(crate) generation: usize,
    pub(crate) history: Vec<ComparisonStats>,
}

pub(crate) fn fresh_member(
    config: &ComparisonConfig,
    island: usize,
    key: u64,
) -> Result<Member, ComparisonError> {
    let seed = Seed(config.seed).derive(AGENT_STREAM).derive(key).0;
    let isl = &config.islands[island];
    Ok(match isl.kind {
        AgentKind::Ppo => Member::Ppo(Box::new(
            PpoAgent::new(config.ppo_for(isl), seed).map_err(MemberError::from)?,
        )),
        AgentKind::Dqn => Member::Dqn(Box::new(
            DqnAgent::new(config.dqn_for(isl), seed).map_err(MemberError::from)?,
        )),
    })
}

pub(crate) fn new_selector(config: &ComparisonConfig) -> Result<Selector, ComparisonError> {
    Ok(match config.algorithm.selector {
        SelectorKind::Mcaa => Selector::Mcaa(McaaSelector::new(
            config.island_of(),
            config.mcaa_update_rate,
        )?),
        SelectorKind::Berteam => {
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
            Selector::Berteam(Box::new(BerteamSelector::new(
                config.model.clone(),
                train,
                buffer,
                &Device::flex(),
                seed,
            )?))
        }
    })
}

impl ComparisonRun {
    /// A fresh run: every island's agents, fitness at its start.
    pub fn new(config: ComparisonConfig) -> Result<Self, ComparisonError> {
        config.validate()?;
        let island_of = config.island_of();
        let members = island_of
            .iter()
            .enumerate()
            .map(|(slot, &i)| fresh_member(&config, i, slot as u64))
            .collect::<Result<Vec<_>, _>>()?;
        let n = members.len();
        let fitness = match config.algorithm.selector {
            SelectorKind::Berteam => Fitness::Elo(CaptainElo::new(n, config.k_captain, 0.0)),
            SelectorKind::Mcaa => Fitness::Rate(vec![config.fitness_start; n]),
        };
        let slot = SlotInfo {
            age: 0,
            behaviour: None,
            changed: true,
        };
        Ok(Self {
            selector: new_selector(&config)?,
            slots: vec![slot; n],
            island_of,
            members,
            fitness,
            generation: 0,
            history: Vec::new(),
            config,
        })
    }

    /// The settings.
    pub fn config(&self) -> &ComparisonConfig {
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

    /// Per-slot bookkeeping.
    pub fn slots(&self) -> &[SlotInfo] {
        &self.slots
    }

    /// The fitness.
    pub fn fitness(&self) -> &Fitness {
        &self.fitness
    }

    /// The team selector.
    pub fn selector(&self) -> &Selector {
        &self.selector
    }

    /// The record so far.
    pub fn history(&self) -> &[ComparisonStats] {
        &self.history
    }

    /// The generation's teams, (blue, red) per game.
    fn matchmaking(
        &mut self,
        rng: &mut SelectorRng,
    ) -> Result<Vec<[SampledTeam; 2]>, ComparisonError> {
        let (n, k, games) = (
            self.members.len(),
            self.config.game.team_size,
            self.config.games_per_generation,
        );
        let teams = match &mut self.selector {
            // Two distinct captains uniformly per game, each team built around its captain.
            Selector::Berteam(b) => {
                let mut captains = Vec::with_capacity(2 * games);
                for _ in 0..games {
                    let a = rng.random_range(0..n);
                    let c = rng.random_range(0..n - 1);
                    captains.extend([a, if c >= a { c + 1 } else { c }]);
                }
                let ages: Vec<f64> = self.slots.iter().map(|s| s.age as f64).collect();
                let noise = NoiseModel::from_ages(&ages, self.config.team_training.noise_half_life);
                b.sample_captained(&captains, k, Some(&noise), rng)?
            }
            Selector::Mcaa(m) => m.sample(2 * games, k, None, None, rng)?,
        };
        let mut teams = teams.into_iter();
        Ok(std::iter::from_fn(|| Some([teams.next()?, teams.next()?])).collect())
    }

    /// Runs one generation.
    pub fn step_generation(
        &mut self,
        on_game: &(dyn Fn() + Sync),
    ) -> Result<ComparisonStats, ComparisonError> {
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
        let mut stats = ComparisonStats {
            generation: g,
            games: played.len(),
            ..ComparisonStats::default()
        };
        let records = self.fold_results(&teams, played, &mut stats)?;
        stats.updates = absorb_all(&mut self.members, records).map_err(|e| match e {
            MemberError::NotFinite { agent } => ComparisonError::NotFinite {
                generation: g,
                what: format!("agent {agent}'s networks"),
            },
            e => e.into(),
        })?;
        self.breed(&mut stats, &mut rng)?;
        self.generation += 1;
        let t2 = Instant::now();
        if self
            .generation
            .is_multiple_of(self.config.team_training.train_freq)
        {
            let t = &self.config.team_training;
            let loss = match &mut self.selector {
                Selector::Berteam(b) => b.update(t.batch_size, t.minibatch, &mut rng)?,
                Selector::Mcaa(m) => m.update(0, 0, &mut rng)?,
            };
            if loss.is_some_and(|l| !l.is_finite()) {
                return Err(ComparisonError::NotFinite {
                    generation: g,
                    what: "the team selector's loss".into(),
                });
            }
            stats.selector_loss = loss;
        }
        let t3 = Instant::now();
        stats.seconds = [
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t2).as_secs_f64(),
        ];
        self.history.push(stats.clone());
        Ok(stats)
    }

    /// Fitness, the selector's buffer and statistics, in game order; each agent's records.
    fn fold_results(
        &mut self,
        teams: &[[SampledTeam; 2]],
        played: Vec<(mctf::GameResult, Vec<Player>)>,
        stats: &mut ComparisonStats,
    ) -> Result<Vec<Vec<Record>>, ComparisonError> {
        let mut records: Vec<Vec<Record>> = vec![Vec::new(); self.members.len()];
        let (mut return_sum, mut episodes) = (0.0, 0usize);
        let rate = self.config.fitness_rate;
        for ([blue, red], (result, players)) in teams.iter().zip(played) {
            let s = result.blue_outcome;
            stats.ties += (s == 0.5) as usize;
            match &mut self.fitness {
                Fitness::Elo(e) => e.update(&blue.members, blue.first, &red.members, red.first, s),
                Fitness::Rate(f) => {
                    for (team, outcome) in [(blue, s), (red, 1.0 - s)] {
                        for &m in &team.members {
                            f[m] = rate * outcome + (1.0 - rate) * f[m];
                        }
                    }
                }
            }
            for (team, outcome) in [(blue, s), (red, 1.0 - s)] {
                match &mut self.selector {
                    Selector::Berteam(b) => b.record(team.members.clone(), outcome, 1.0)?,
                    Selector::Mcaa(m) => m.record(team.members.clone(), outcome, 1.0)?,
                };
            }
            let members = blue.members.iter().chain(&red.members);
            for (&m, player) in members.zip(players) {
                self.slots[m].changed = true;
                if let Some(rec) = player.into_record() {
                    return_sum += rec.reward_sum();
                    episodes += 1;
                    records[m].push(rec);
                }
            }
        }
        stats.mean_return = return_sum / episodes.max(1) as f64;
        Ok(records)
    }

    /// The slots of island `i`.
    fn island(&self, i: usize) -> Vec<usize> {
        (0..self.members.len())
            .filter(|&s| self.island_of[s] == i)
            .collect()
    }

    /// Clones within islands visited in random order until `clone_replacements` are made,
    /// by the configured breeder; then re-centring (Elo) and ageing.
    fn breed(
        &mut self,
        stats: &mut ComparisonStats,
        rng: &mut SelectorRng,
    ) -> Result<(), ComparisonError> {
        let cfg = self.config.breeding.clone();
        let breeder = self.config.algorithm.breeder;
        if breeder != BreederKind::Fitness {
            self.measure_behaviour(stats)?;
        }
        let mut order: Vec<usize> = (0..self.config.islands.len()).collect();
        order.shuffle(rng);
        let mut left = cfg.clone_replacements;
        let ages: Vec<u64> = self.slots.iter().map(|s| s.age).collect();
        for island in order {
            if left == 0 {
                break;
            }
            let pool = self.island(island);
            let mut c = cfg.clone();
            c.clone_replacements = left;
            let made = self.island_clones(&pool, &ages, &c, rng);
            left = left.saturating_sub(made.len());
            for r in made {
                self.apply_clone(r);
                stats.clones += 1;
            }
        }
        if let Fitness::Elo(e) = &mut self.fitness {
            e.rebase();
        }
        self.slots.iter_mut().for_each(|s| s.age += 1);
        Ok(())
    }

    /// One island's clones by the configured breeder.
    fn island_clones(
        &self,
        pool: &[usize],
        ages: &[u64],
        cfg: &crate::coevolution::BreedingConfig,
        rng: &mut SelectorRng,
    ) -> Vec<Replacement> {
        let values = self.fitness.values();
        let raw: Box<dyn Selection + '_> = match &self.fitness {
            Fitness::Elo(_) => Box::new(EloSelection(values)),
            Fitness::Rate(_) => Box::new(RateSelection(values)),
        };
        let not_elite = without_elite_by(raw.as_ref(), pool, cfg.elite_protection);
        let behaviour: Vec<f64> = self
            .slots
            .iter()
            .map(|s| s.behaviour.unwrap_or(1.0))
            .collect();
        match self.config.algorithm.breeder {
            BreederKind::Fitness => clones_among(raw.as_ref(), not_elite, ages, pool, cfg, rng),
            BreederKind::NicheProtected => {
                let (comp, crowded) =
                    niche_protected(&behaviour, values, pool, self.config.niches.radius);
                let comparative: Box<dyn Selection + '_> = match &self.fitness {
                    Fitness::Elo(_) => Box::new(EloSelection(&comp)),
                    Fitness::Rate(_) => Box::new(RateSelection(&comp)),
                };
                let sel = NicheSelection {
                    raw: raw.as_ref(),
                    comparative: comparative.as_ref(),
                };
                let targets = not_elite
                    .into_iter()
                    .filter(|t| crowded.contains(t))
                    .collect();
                clones_among(&sel, targets, ages, pool, cfg, rng)
            }
            BreederKind::GridArchive => {
                let elites = grid_elites(&behaviour, values, pool, self.config.niches.cell_width);
                let targets = not_elite
                    .into_iter()
                    .filter(|t| !elites.contains(t))
                    .collect();
                clones_among(raw.as_ref(), targets, ages, &elites, cfg, rng)
            }
        }
    }

    fn apply_clone(&mut self, r: Replacement) {
        let seed = Seed(self.config.seed)
            .derive(CLONE_STREAM)
            .derive(self.generation as u64)
            .derive(r.target as u64);
        self.members[r.target] = self.members[r.source].reseeded(seed.0);
        let f = self.fitness.values_mut();
        f[r.target] = f[r.source];
        let behaviour = self.slots[r.source].behaviour;
        self.slots[r.target] = SlotInfo {
            age: 0,
            behaviour,
            changed: false,
        };
    }

    /// Measures the aggression of every agent that changed since its last measurement, on the
    /// islands that have a replaceable agent (spec §6.2): two copies of it against each team
    /// of {attacker easy, attacker hard, defender easy, defender hard}.
    fn measure_behaviour(&mut self, stats: &mut ComparisonStats) -> Result<(), ComparisonError> {
        let protect = self.config.breeding.protect_new;
        let mut replaceable = vec![false; self.config.islands.len()];
        for (s, slot) in self.slots.iter().enumerate() {
            replaceable[self.island_of[s]] |= slot.age > protect;
        }
        let due: Vec<usize> = (0..self.members.len())
            .filter(|&s| self.slots[s].changed && replaceable[self.island_of[s]])
            .collect();
        if due.is_empty() {
            return Ok(());
        }
        let game = &aggression_game(&self.config.game);
        let opponents = behaviour_opponents(game.team_size);
        let trials = self.config.niches.trials;
        let per_agent = opponents.len() * trials;
        let mut games = Vec::with_capacity(due.len() * per_agent);
        for &s in &due {
            for opp in &opponents {
                for _ in 0..trials {
                    let mut seats = Vec::with_capacity(game.num_players());
                    for _ in 0..game.team_size {
                        seats.push(self.members[s].player(game, false)?);
                    }
                    seats.extend(opp.iter().map(|&f| Player::fixed(f, game)));
                    games.push(seats);
                }
            }
        }
        let seed = Seed(self.config.seed)
            .derive(BEHAVIOUR_STREAM)
            .derive(self.generation as u64);
        let played = play_round(game, GameOptions::default(), games, seed, 0, &|| {})?;
        stats.behaviour_games += played.len();
        for (&s, chunk) in due.iter().zip(played.chunks(per_agent)) {
            let mean = chunk
                .iter()
                .map(|(r, _)| aggression_metric(&r.score))
                .sum::<f64>()
                / per_agent as f64;
            self.slots[s].behaviour = Some(mean);
            self.slots[s].changed = false;
        }
        Ok(())
    }
}

/// The MAP-Elites descriptor's opponents: every unordered team of the configured size from
/// {attacker easy, attacker hard, defender easy, defender hard} (10 for 2v2).
pub fn behaviour_opponents(team_size: usize) -> Vec<Vec<mctf::FixedAgent>> {
    use mctf::FixedAgent::*;
    let pool = [AttackerEasy, AttackerHard, DefenderEasy, DefenderHard];
    berteam_arena::unordered_teams(pool.len(), team_size)
        .into_iter()
        .map(|t| t.into_iter().map(|i| pool[i]).collect())
        .collect()
}
