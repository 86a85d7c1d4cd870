//! The generation loop every population run shares: teams, games, fitness and the selector's
//! buffer, learning, breeding, the selector's update.
//!
//! An experiment supplies what differs ([`Rules`]): how teams are drawn, what a game's outcome
//! does to its fitness and selector, how it breeds. [`step`] runs one generation of it in the
//! order both experiments define (spec §5, §6):
//!
//! 1. the generation's generator, from the run's seed, the experiment's stream and `g`;
//! 2. [`Rules::matchmaking`] draws the games' (blue, red) teams from it;
//! 3. the games, in parallel, on the generation's starting weights, game `i` on its own
//!    generator (`seed / game stream / g`, then `i`); every learning seat records its
//!    `custom_rew2` transitions;
//! 4. in game order: [`Rules::score`] (fitness, the selector's buffer), [`Rules::played`] for
//!    every seat, the learners' records collected; then every learner takes in its records
//!    (in parallel: each one's result depends only on its own records);
//! 5. [`Rules::breed`] with the generation's generator; the generation counter advances;
//! 6. every `train_freq` generations, [`Rules::update_selector`] with the same generator.
//!
//! Same seed, same result, whatever the thread count: every draw is from a generator derived
//! from the seed and the generation, or from a learner's own saved generator.

use std::time::Instant;

use berteam_arena::{play_round, Seed};
use berteam_selector::{SampledTeam, SelectorRng};
use mctf::{CtfConfig, GameOptions, GameResult, RewardFn};
use rand::SeedableRng;

use super::PopulationError;
use crate::member::{absorb_all, Member, MemberError, Player, Record};

/// The generator streams of an experiment's generations and games (derived from its seed).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Streams {
    /// Matchmaking, breeding and the selector's update of generation `g`: `seed / this / g`.
    pub generation: u64,
    /// The games of generation `g`: `seed / this / g`, then the game's index.
    pub game: u64,
}

/// What the engine reads of a run's settings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Setup<'a> {
    /// The run's seed.
    pub seed: Seed,
    /// Its streams.
    pub streams: Streams,
    /// The game every training game is played in.
    pub game: &'a CtfConfig,
    /// Generations between the team selector's updates.
    pub train_freq: usize,
}

/// What breeding did in one generation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Bred {
    /// Clones made.
    pub clones: usize,
    /// Fresh agents made in place of old ones.
    pub mutants: usize,
    /// Games played to measure behaviour (MAP-Elites).
    pub behaviour_games: usize,
}

/// What the engine measured of one generation; each experiment's statistics are built on it.
#[derive(Debug, Clone, Default)]
pub(crate) struct Generation {
    /// The generation (0-based).
    pub generation: usize,
    /// Games played.
    pub games: usize,
    /// Tied games.
    pub ties: usize,
    /// Mean undiscounted return of the learners' episodes.
    pub mean_return: f64,
    /// Mean game length in steps.
    pub mean_steps: f64,
    /// Learning updates: PPO updates and DQN gradient steps.
    pub updates: usize,
    /// The mean policy entropy of the generation's PPO updates, if any ran.
    pub ppo_entropy: Option<f64>,
    /// What breeding did.
    pub bred: Bred,
    /// The team selector's loss, if it updated.
    pub selector_loss: Option<f32>,
    /// Seconds: the games; learning and breeding; the team selector's update.
    pub seconds: [f64; 3],
}

/// What an experiment decides in a generation; the rest is [`step`]'s.
pub(crate) trait Rules {
    /// The experiment's error.
    type Error: From<PopulationError>;

    /// The run's fixed settings.
    fn setup(&self) -> Setup<'_>;
    /// The population.
    fn members(&self) -> &[Member];
    /// The population, to learn.
    fn members_mut(&mut self) -> &mut [Member];
    /// Generations completed.
    fn generation_mut(&mut self) -> &mut usize;

    /// The generation's games as (blue, red) teams.
    fn matchmaking(&mut self, rng: &mut SelectorRng) -> Result<Vec<[SampledTeam; 2]>, Self::Error>;
    /// Takes in one game's outcome (blue's score: 1 win, 0.5 tie, 0 loss): fitness, the
    /// selector's buffer.
    fn score(
        &mut self,
        blue: &SampledTeam,
        red: &SampledTeam,
        blue_outcome: f64,
    ) -> Result<(), Self::Error>;
    /// `member` played a seat of the game just scored.
    fn played(&mut self, _member: usize) {}
    /// Breeds after the learners took in the generation.
    fn breed(&mut self, rng: &mut SelectorRng) -> Result<Bred, Self::Error>;
    /// Updates the team selector; its loss, if it has one.
    fn update_selector(&mut self, rng: &mut SelectorRng) -> Result<Option<f32>, Self::Error>;
}

/// The four accessors of [`Rules`] for a run struct with the fields `config` (with `seed`,
/// `game` and `team_training.train_freq`), `members` and `generation`, and a `STREAMS`
/// constant in scope: one definition for both experiments.
macro_rules! run_accessors {
    () => {
        fn setup(&self) -> $crate::population::engine::Setup<'_> {
            $crate::population::engine::Setup {
                seed: berteam_arena::Seed(self.config.seed),
                streams: STREAMS,
                game: &self.config.game,
                train_freq: self.config.team_training.train_freq,
            }
        }

        fn members(&self) -> &[$crate::member::Member] {
            &self.members
        }

        fn members_mut(&mut self) -> &mut [$crate::member::Member] {
            &mut self.members
        }

        fn generation_mut(&mut self) -> &mut usize {
            &mut self.generation
        }
    };
}
pub(crate) use run_accessors;

/// Runs one generation of `run`; `on_game` is called as each training game ends.
pub(crate) fn step<R: Rules>(
    run: &mut R,
    on_game: &(dyn Fn() + Sync),
) -> Result<Generation, R::Error> {
    let g = *run.generation_mut();
    let Setup {
        seed,
        streams,
        train_freq,
        ..
    } = run.setup();
    let mut rng = SelectorRng::seed_from_u64(seed.derive(streams.generation).derive(g as u64).0);
    let t0 = Instant::now();
    let teams = run.matchmaking(&mut rng)?;
    let game_seed = seed.derive(streams.game).derive(g as u64);
    let played = play_training_games(run.members(), run.setup().game, &teams, game_seed, on_game)?;
    let t1 = Instant::now();

    let mut out = Generation {
        generation: g,
        games: played.len(),
        ..Generation::default()
    };
    let records = fold_results(run, &teams, played, &mut out)?;
    let learned = absorb_all(run.members_mut(), records).map_err(|e| match e {
        MemberError::NotFinite { agent } => PopulationError::NotFinite {
            generation: g,
            what: format!("agent {agent}'s networks"),
        },
        e => e.into(),
    })?;
    out.updates = learned.updates();
    out.ppo_entropy = learned.ppo_entropy();
    out.bred = run.breed(&mut rng)?;
    *run.generation_mut() += 1;
    let t2 = Instant::now();

    if (g + 1).is_multiple_of(train_freq) {
        let loss = run.update_selector(&mut rng)?;
        if loss.is_some_and(|l| !l.is_finite()) {
            return Err(PopulationError::NotFinite {
                generation: g,
                what: "the team selector's training loss".into(),
            }
            .into());
        }
        out.selector_loss = loss;
    }
    let t3 = Instant::now();
    out.seconds = [t1 - t0, t2 - t1, t3 - t2].map(|d| d.as_secs_f64());
    Ok(out)
}

/// One training game per (blue, red) pair of `teams`, in parallel: every member records its
/// transitions, every player is rewarded by `custom_rew2`, game `i` draws from `seed.rng(i)`.
/// Each game's result with its players, in game order.
fn play_training_games(
    members: &[Member],
    game: &CtfConfig,
    teams: &[[SampledTeam; 2]],
    seed: Seed,
    on_game: &(dyn Fn() + Sync),
) -> Result<Vec<(GameResult, Vec<Player>)>, PopulationError> {
    let games = teams
        .iter()
        .map(|[blue, red]| {
            Member::players(members, blue.members.iter().chain(&red.members), game, true)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let options = GameOptions {
        reward: RewardFn::CustomRew2,
        ..GameOptions::default()
    };
    Ok(play_round(game, options, games, seed, 0, on_game)?)
}

/// Scores the games in game order and collects every learner's episode records (in game and
/// seat order); counts ties, steps and returns into `out`.
fn fold_results<R: Rules>(
    run: &mut R,
    teams: &[[SampledTeam; 2]],
    played: Vec<(GameResult, Vec<Player>)>,
    out: &mut Generation,
) -> Result<Vec<Vec<Record>>, R::Error> {
    let mut records: Vec<Vec<Record>> = vec![Vec::new(); run.members().len()];
    let (mut return_sum, mut episodes) = (0.0, 0usize);
    for ([blue, red], (result, seats)) in teams.iter().zip(played) {
        let s = result.blue_outcome;
        out.ties += (s == 0.5) as usize;
        out.mean_steps += result.steps as f64;
        run.score(blue, red, s)?;
        for (&m, seat) in blue.members.iter().chain(&red.members).zip(seats) {
            run.played(m);
            if let Some(rec) = seat.into_record() {
                return_sum += rec.reward_sum();
                episodes += 1;
                records[m].push(rec);
            }
        }
    }
    out.mean_steps /= out.games.max(1) as f64;
    out.mean_return = return_sum / episodes.max(1) as f64;
    Ok(records)
}
