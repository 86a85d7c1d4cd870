//! One algorithm's run: islands of learners, a team selector, a fitness, a breeder.

use berteam_arena::{CaptainElo, Seed};
use berteam_dqn::DqnAgent;
use berteam_ppo::PpoAgent;
use berteam_selector::{
    BerteamSelector, McaaSelector, NoiseModel, SampledTeam, SelectorRng, TeamDistribution,
    TeamSelector,
};
use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::config::{AgentKind, BreederKind, ComparisonConfig, SelectorKind};
use super::niche::{grid_elites, niche_protected, NicheSelection};
use super::ComparisonError;
use crate::member::{Member, MemberError};
use crate::population::behaviour::{aggression, behaviour_opponents};
use crate::population::breeding::{
    clones_among, without_elite_by, BreedingConfig, EloSelection, RateSelection, Replacement,
    Selection,
};
use crate::population::engine::{self, run_accessors, Bred, Rules, Streams};

const STREAMS: Streams = Streams {
    generation: 20,
    game: 21,
};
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
            let seed = Seed(config.seed).derive(SELECTOR_WEIGHTS_STREAM).0;
            let berteam = config.team_training.new_berteam(&config.model, seed)?;
            Selector::Berteam(Box::new(berteam))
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

    /// Runs one generation (the population engine's step with this experiment's rules).
    pub fn step_generation(
        &mut self,
        on_game: &(dyn Fn() + Sync),
    ) -> Result<ComparisonStats, ComparisonError> {
        let g = engine::step(self, on_game)?;
        let stats = ComparisonStats {
            generation: g.generation,
            games: g.games,
            ties: g.ties,
            mean_return: g.mean_return,
            updates: g.updates,
            clones: g.bred.clones,
            behaviour_games: g.bred.behaviour_games,
            selector_loss: g.selector_loss,
            seconds: g.seconds,
        };
        self.history.push(stats.clone());
        Ok(stats)
    }

    /// The slots of island `i`.
    fn island(&self, i: usize) -> Vec<usize> {
        (0..self.members.len())
            .filter(|&s| self.island_of[s] == i)
            .collect()
    }

    /// One island's clones by the configured breeder.
    fn island_clones(
        &self,
        pool: &[usize],
        (ages, partners): (&[u64], &[usize]),
        cfg: &BreedingConfig,
        rng: &mut SelectorRng,
    ) -> Vec<Replacement> {
        let values = self.fitness.values();
        let raw: Box<dyn Selection + '_> = match &self.fitness {
            Fitness::Elo(_) => Box::new(EloSelection(values)),
            Fitness::Rate(_) => Box::new(RateSelection(values)),
        };
        let mut not_elite = without_elite_by(raw.as_ref(), pool, cfg.elite_protection);
        not_elite.retain(|t| !partners.contains(t));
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
    /// of {attacker easy, attacker hard, defender easy, defender hard}. Returns the games
    /// played.
    fn measure_behaviour(&mut self) -> Result<usize, ComparisonError> {
        let protect = self.config.breeding.protect_new;
        let mut replaceable = vec![false; self.config.islands.len()];
        for (s, slot) in self.slots.iter().enumerate() {
            replaceable[self.island_of[s]] |= slot.age > protect;
        }
        let due: Vec<usize> = (0..self.members.len())
            .filter(|&s| self.slots[s].changed && replaceable[self.island_of[s]])
            .collect();
        if due.is_empty() {
            return Ok(0);
        }
        let game = &self.config.game;
        let opponents = behaviour_opponents(game.team_size);
        let trials = self.config.niches.trials;
        let seed = Seed(self.config.seed)
            .derive(BEHAVIOUR_STREAM)
            .derive(self.generation as u64);
        let due_members = due.iter().map(|&s| &self.members[s]);
        let measured = aggression(due_members, game, &opponents, trials, seed, &|| {})?;
        for (&s, value) in due.iter().zip(measured) {
            self.slots[s].behaviour = Some(value);
            self.slots[s].changed = false;
        }
        Ok(due.len() * opponents.len() * trials)
    }
}

impl Rules for ComparisonRun {
    type Error = ComparisonError;

    run_accessors!();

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

    /// Fitness (captain Elo, or every member's outcome EMA), then both teams into the
    /// selector's buffer.
    fn score(
        &mut self,
        blue: &SampledTeam,
        red: &SampledTeam,
        s: f64,
    ) -> Result<(), ComparisonError> {
        let rate = self.config.fitness_rate;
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
        Ok(())
    }

    fn played(&mut self, member: usize) {
        self.slots[member].changed = true;
    }

    /// Clones within islands visited in random order until `clone_replacements` are made,
    /// by the configured breeder; then re-centring (Elo) and ageing.
    fn breed(&mut self, rng: &mut SelectorRng) -> Result<Bred, ComparisonError> {
        let mut bred = Bred::default();
        let cfg = self.config.breeding.clone();
        if self.config.algorithm.breeder != BreederKind::Fitness {
            bred.behaviour_games = self.measure_behaviour()?;
        }
        let mut order: Vec<usize> = (0..self.config.islands.len()).collect();
        order.shuffle(rng);
        let mut left = cfg.clone_replacements;
        let ages: Vec<u64> = self.slots.iter().map(|s| s.age).collect();
        let k = self.config.game.team_size;
        let partners =
            cfg.protected_partners(&ages, k, || self.selector.distribution(k).map(|d| d.probs))?;
        // Drawn every generation, made only when due: the same draws as the research's.
        let due = cfg.clones_due(self.generation);
        for island in order {
            if left == 0 {
                break;
            }
            let pool = self.island(island);
            let mut c = cfg.clone();
            c.clone_replacements = left;
            let made = self.island_clones(&pool, (&ages, &partners), &c, rng);
            left = left.saturating_sub(made.len());
            for r in made.into_iter().filter(|_| due) {
                self.apply_clone(r);
                bred.clones += 1;
            }
        }
        if let Fitness::Elo(e) = &mut self.fitness {
            e.rebase();
        }
        self.slots.iter_mut().for_each(|s| s.age += 1);
        Ok(bred)
    }

    fn update_selector(&mut self, rng: &mut SelectorRng) -> Result<Option<f32>, ComparisonError> {
        let t = &self.config.team_training;
        Ok(match &mut self.selector {
            Selector::Berteam(b) => b.update(t.batch_size, t.minibatch, rng)?,
            Selector::Mcaa(m) => m.update(0, 0, rng)?,
        })
    }
}
