//! Round-robin tournaments between teams, played in parallel with per-game seeds.

use mctf::{CtfConfig, GameError, GameOptions, Policy, Score};
use rayon::prelude::*;
use serde::Serialize;

use crate::ratings::{bradley_terry, BradleyTerryOptions, Pairing, RatingError};
use crate::roster::{unordered_teams, Roster};
use crate::runner::play_seats;
use crate::seed::Seed;

/// One played game, as written to the JSON-lines output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GameRecord {
    /// Blue team (agent ids; member 0 is env player 0).
    pub blue: Vec<usize>,
    /// Red team.
    pub red: Vec<usize>,
    /// 1 blue win, 0.5 tie, 0 red win.
    pub blue_outcome: f64,
    /// Env steps.
    pub steps: usize,
    /// Final score counters.
    pub score: Score,
}

/// Every unordered team of the roster against every such team, both as blue and as red,
/// `samples` times each.
#[derive(Debug, Clone, PartialEq)]
pub struct Tournament {
    /// Teams as roster indices.
    pub teams: Vec<Vec<usize>>,
    /// Games per ordered pairing (blue team, red team).
    pub samples: usize,
    /// Seed of the run; game `g` uses `seed.rng(g)`.
    pub seed: Seed,
    /// The game settings.
    pub config: CtfConfig,
}

/// The most games a tournament may have (a few hours of two cores for full-length games):
/// larger requests are refused rather than left to run for days.
pub const MAX_GAMES: usize = 10_000_000;

/// Games of the round robin of unordered teams of `team_size` from `roster_len` agents,
/// `samples` per ordered pairing, computed without building the teams; an error names the
/// sizes when it exceeds [`MAX_GAMES`].
pub fn round_robin_games(
    roster_len: usize,
    team_size: usize,
    samples: usize,
) -> Result<usize, String> {
    // C(n + k − 1, k), one factor at a time (each partial product is itself a binomial).
    let mut teams: u128 = 1;
    for i in 0..team_size as u128 {
        teams = teams * (roster_len as u128 + i) / (i + 1);
        if teams > MAX_GAMES as u128 {
            break;
        }
    }
    let games = teams.saturating_mul(teams).saturating_mul(samples as u128);
    if games > MAX_GAMES as u128 {
        return Err(format!(
            "a round robin of teams of {team_size} from {roster_len} agents with {samples} \
             samples per pairing is more than {MAX_GAMES} games"
        ));
    }
    Ok(games as usize)
}

impl Tournament {
    /// The full round robin of a roster with `config.team_size` members per team.
    pub fn round_robin(roster_len: usize, samples: usize, seed: Seed, config: CtfConfig) -> Self {
        Self {
            teams: unordered_teams(roster_len, config.team_size),
            samples,
            seed,
            config,
        }
    }

    /// Number of games.
    pub fn num_games(&self) -> usize {
        self.teams.len() * self.teams.len() * self.samples
    }

    /// The (blue team, red team) indices of game `g`.
    pub fn pairing(&self, g: usize) -> (usize, usize) {
        let per_blue = self.teams.len() * self.samples;
        (g / per_blue, (g % per_blue) / self.samples)
    }

    /// Plays every game on rayon's pool; `on_game` is called after each. The records come
    /// back in game order, identical for any number of threads. A pairing of deterministic
    /// agents only ([`Roster::is_deterministic`]) is played once and its record repeated for
    /// its other samples: the same records as playing each.
    pub fn run(
        &self,
        roster: &dyn Roster,
        on_game: &(dyn Fn() + Sync),
    ) -> Result<Vec<GameRecord>, GameError> {
        let deterministic: Vec<bool> = self
            .teams
            .iter()
            .map(|t| t.iter().all(|&i| roster.is_deterministic(i)))
            .collect();
        let repeat = |g: usize| {
            let (bi, ri) = self.pairing(g);
            deterministic[bi] && deterministic[ri] && !g.is_multiple_of(self.samples)
        };
        let played: Vec<Option<GameRecord>> = (0..self.num_games())
            .into_par_iter()
            .map(|g| {
                let record = if repeat(g) {
                    None
                } else {
                    let (bi, ri) = self.pairing(g);
                    let (blue, red) = (&self.teams[bi], &self.teams[ri]);
                    Some(play_one(
                        roster,
                        &self.config,
                        blue,
                        red,
                        self.seed,
                        g as u64,
                    )?)
                };
                on_game();
                Ok(record)
            })
            .collect::<Result<_, GameError>>()?;
        Ok((0..played.len())
            .map(|g| {
                let first = if repeat(g) { g - g % self.samples } else { g };
                played[first]
                    .clone()
                    .expect("the first sample of a pairing is played")
            })
            .collect())
    }
}

/// Plays one game between two teams of roster agents with the generator of stream `key`.
pub fn play_one(
    roster: &dyn Roster,
    config: &CtfConfig,
    blue: &[usize],
    red: &[usize],
    seed: Seed,
    key: u64,
) -> Result<GameRecord, GameError> {
    let mut policies: Vec<Box<dyn Policy>> = blue
        .iter()
        .chain(red)
        .map(|&i| roster.policy(i, config))
        .collect();
    let result = play_seats(
        config,
        &mut policies,
        &mut seed.rng(key),
        GameOptions::default(),
    )?;
    Ok(GameRecord {
        blue: blue.iter().map(|&i| roster.id(i)).collect(),
        red: red.iter().map(|&i| roster.id(i)).collect(),
        blue_outcome: result.blue_outcome,
        steps: result.steps,
        score: result.score,
    })
}

/// A team's record over a tournament.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TeamSummary {
    /// The team (agent ids).
    pub team: Vec<usize>,
    /// Games won (as blue or red).
    pub wins: usize,
    /// Games tied.
    pub ties: usize,
    /// Games lost.
    pub losses: usize,
    /// Bradley–Terry rating on the Elo scale (mean 1000).
    pub elo: f64,
}

/// Win/tie/loss counts and fitted ratings per team, in the tournament's team order.
/// Games of a team against itself count for both sides but carry no rating information.
pub fn summarize(
    t: &Tournament,
    roster: &dyn Roster,
    records: &[GameRecord],
) -> Result<Vec<TeamSummary>, RatingError> {
    let n = t.teams.len();
    let mut wtl = vec![[0usize; 3]; n];
    let mut pairings = Vec::with_capacity(records.len());
    for (g, r) in records.iter().enumerate() {
        let (b, rd) = t.pairing(g);
        let slot = |score: f64| {
            if score == 1.0 {
                0
            } else if score == 0.5 {
                1
            } else {
                2
            }
        };
        wtl[b][slot(r.blue_outcome)] += 1;
        wtl[rd][slot(1.0 - r.blue_outcome)] += 1;
        if b != rd {
            pairings.push(Pairing {
                a: b,
                b: rd,
                score: r.blue_outcome,
            });
        }
    }
    let elo = bradley_terry(n, &pairings, BradleyTerryOptions::default())?;
    Ok((0..n)
        .map(|i| TeamSummary {
            team: t.teams[i].iter().map(|&a| roster.id(a)).collect(),
            wins: wtl[i][0],
            ties: wtl[i][1],
            losses: wtl[i][2],
            elo: elo[i],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::roster::FixedRoster;
    use mctf::FixedAgent;

    fn small() -> (FixedRoster, Tournament) {
        let roster = FixedRoster(vec![FixedAgent::AttackerHard, FixedAgent::Random]);
        let t = Tournament::round_robin(roster.0.len(), 1, Seed(3), CtfConfig::default());
        (roster, t)
    }

    #[test]
    fn pairings_enumerate_every_ordered_pair() {
        let (_, t) = small();
        assert_eq!(t.num_games(), 9);
        let pairs: Vec<_> = (0..9).map(|g| t.pairing(g)).collect();
        assert_eq!(pairs[0], (0, 0));
        assert_eq!(pairs[4], (1, 1));
        assert_eq!(pairs[8], (2, 2));
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let (roster, t) = small();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(|| t.run(&roster, &|| {})).unwrap();
        let b = two.install(|| t.run(&roster, &|| {})).unwrap();
        assert_eq!(a, b);
        let summary = summarize(&t, &roster, &a).unwrap();
        let games: usize = summary.iter().map(|s| s.wins + s.ties + s.losses).sum();
        assert_eq!(games, 2 * t.num_games());
        assert_eq!(summary[0].team, vec![2, 2]);
    }

    #[test]
    fn repeated_deterministic_pairings_equal_games_played_each() {
        let roster = FixedRoster(vec![
            FixedAgent::AttackerHard,
            FixedAgent::DefenderEasy,
            FixedAgent::Random,
        ]);
        let t = Tournament::round_robin(roster.0.len(), 2, Seed(5), CtfConfig::default());
        let counted = std::sync::atomic::AtomicUsize::new(0);
        let records = t
            .run(&roster, &|| {
                counted.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            })
            .unwrap();
        assert_eq!(counted.into_inner(), t.num_games());
        for (g, record) in records.iter().enumerate() {
            let (bi, ri) = t.pairing(g);
            let alone = play_one(
                &roster,
                &t.config,
                &t.teams[bi],
                &t.teams[ri],
                t.seed,
                g as u64,
            );
            assert_eq!(*record, alone.unwrap(), "game {g}");
        }
    }

    #[test]
    fn round_robin_sizes_are_counted_and_capped() {
        assert_eq!(round_robin_games(7, 2, 5), Ok(3920));
        assert_eq!(round_robin_games(3, 1, 1), Ok(9));
        let cfg = CtfConfig {
            team_size: 3,
            ..CtfConfig::default()
        };
        let t = Tournament::round_robin(4, 3, Seed(0), cfg);
        assert_eq!(round_robin_games(4, 3, 3), Ok(t.num_games()));
        assert!(round_robin_games(7, 2, usize::MAX).is_err());
        assert!(round_robin_games(7, 32, 1)
            .unwrap_err()
            .contains("teams of 32"));
        assert!(round_robin_games(7, 8, 5).is_err());
    }
}
