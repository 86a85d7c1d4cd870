//! The algorithm Elo `A[Elo]` of Table 2 (spec §7.3): teams sampled from each algorithm's final
//! distribution play each other and the 28 fixed teams; one Elo per algorithm is fitted with
//! the fixed teams held at their own tournament Elo (classic scale, 1000 = the average fixed
//! team), with bootstrap confidence intervals.
//!
//! Choices: the fit is maximum likelihood (Bradley–Terry, ties as half wins) rather than the
//! research's MSE on win rates, whose loop stops only when the parameters stop changing
//! exactly (§9.24); one virtual tie against a 1000-rated team keeps all-win or all-loss records
//! finite. Intervals are the 2.5 and 97.5 percentiles of fits to resampled games (each
//! match-up's games drawn with replacement).

use berteam_arena::ratings::{self, Record, Rival};
use berteam_arena::{play_round, Seed};
use mctf::{CtfConfig, FixedAgent, GameOptions};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::run::ComparisonRun;
use super::ComparisonError;
use crate::member::Player;
use crate::population::fixed_teams::{fixed_team_elo, fixed_teams, own_outcome};

/// The evaluation's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalConfig {
    /// Games between each pair of algorithms. The research: 50.
    pub games_per_pair: usize,
    /// Games of each algorithm against each fixed team. The research: 50.
    pub games_per_fixed: usize,
    /// Games per pairing and side of the fixed teams' own tournament. Default 5.
    pub fixed_samples: usize,
    /// Bootstrap resamples for the intervals. Default 200.
    pub bootstrap: usize,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            games_per_pair: 50,
            games_per_fixed: 50,
            fixed_samples: 5,
            bootstrap: 200,
        }
    }
}

/// Who a match-up is against.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Opponent {
    /// Another algorithm (its index).
    Algorithm(usize),
    /// A fixed team (its index among the fixed teams) of known classic Elo.
    Fixed {
        /// The team's index.
        team: usize,
        /// Its classic Elo.
        elo: f64,
    },
}

/// One match-up's games: the algorithm's scores (1, ½, 0) against one opponent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MatchUp {
    /// The algorithm.
    pub algorithm: usize,
    /// Its opponent.
    pub opponent: Opponent,
    /// The algorithm's score in each game.
    pub scores: Vec<f64>,
}

/// The evaluation's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlgorithmElo {
    /// Classic Elo per algorithm.
    pub elo: Vec<f64>,
    /// 95 % bootstrap interval per algorithm.
    pub interval: Vec<[f64; 2]>,
    /// Every match-up.
    pub matchups: Vec<MatchUp>,
    /// The fixed teams' Elo from their tournament.
    pub fixed_elo: Vec<f64>,
    /// Games played (the fixed tournament excluded).
    pub games: usize,
    /// Per algorithm, its islands' agents in the teams it played and in those that won
    /// (empty in results written before it was recorded).
    #[serde(default)]
    pub islands: Vec<IslandUse>,
}

/// Which islands an algorithm's evaluation teams came from: member counts per island over
/// every team it played, and over the teams that won.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IslandUse {
    /// The islands' labels, e.g. `PPO[64,64]`.
    pub labels: Vec<String>,
    /// Members per island, every game.
    pub played: Vec<usize>,
    /// Members per island, won games.
    pub won: Vec<usize>,
}

impl IslandUse {
    fn new(run: &ComparisonRun) -> Self {
        let labels: Vec<String> = run.config().islands.iter().map(|i| i.label()).collect();
        let n = labels.len();
        Self {
            labels,
            played: vec![0; n],
            won: vec![0; n],
        }
    }

    fn count(&mut self, island_of: &[usize], team: &[usize], score: f64) {
        for &m in team {
            self.played[island_of[m]] += 1;
            if score == 1.0 {
                self.won[island_of[m]] += 1;
            }
        }
    }
}

/// Games [`evaluate`] plays for `algorithms` (the fixed tournament excluded).
pub fn evaluation_games(algorithms: usize, team_size: usize, config: &EvalConfig) -> usize {
    let pairs = algorithms * algorithms.saturating_sub(1) / 2;
    pairs * config.games_per_pair
        + algorithms * fixed_teams(team_size).len() * config.games_per_fixed
}

/// Draws a team from an algorithm's final distribution (inverse CDF over ordered teams).
fn draw_team(cdf: &[f64], n: usize, k: usize, rng: &mut impl Rng) -> Vec<usize> {
    let u: f64 = rng.random::<f64>() * cdf.last().copied().unwrap_or(1.0);
    let mut index = cdf.partition_point(|&c| c <= u).min(cdf.len() - 1);
    let mut team = vec![0; k];
    for j in (0..k).rev() {
        team[j] = index % n;
        index /= n;
    }
    team
}

/// Plays the evaluation of `runs` (all with the same game) and fits the algorithm Elos.
pub fn evaluate(
    runs: &[&ComparisonRun],
    config: &EvalConfig,
    seed: Seed,
    on_game: &(dyn Fn() + Sync),
) -> Result<AlgorithmElo, ComparisonError> {
    let game: &CtfConfig = &runs[0].config().game;
    if runs.iter().any(|r| r.config().game != *game) {
        return Err(ComparisonError::Config(
            "the algorithms were run in different games".into(),
        ));
    }
    let fixed_elo = fixed_team_elo(
        game,
        config.fixed_samples,
        crate::population::Scoring::Mle,
        seed.derive(0),
        on_game,
    )?;
    let cdfs = runs
        .iter()
        .map(|r| cumulative(r, game.team_size))
        .collect::<Result<Vec<_>, _>>()?;
    let (mut matchups, plan) = schedule(runs.len(), &fixed_elo, config);
    let fixed = fixed_teams(game.team_size);
    let mut rng = seed.derive(1).rng(0);
    let mut games = Vec::with_capacity(plan.len());
    let mut drawn = Vec::with_capacity(plan.len());
    for &m in &plan {
        let (players, d) = draw_game(runs, &cdfs, &fixed, &matchups[m], game, &mut rng)?;
        games.push(players);
        drawn.push(d);
    }
    let played = play_round(
        game,
        GameOptions::default(),
        games,
        seed.derive(2),
        0,
        on_game,
    )?;
    let island_of: Vec<Vec<usize>> = runs.iter().map(|r| r.config().island_of()).collect();
    let mut islands: Vec<IslandUse> = runs.iter().map(|r| IslandUse::new(r)).collect();
    for ((&m, (result, _)), d) in plan.iter().zip(&played).zip(&drawn) {
        let s = own_outcome(result.blue_outcome, d.blue_is_a);
        matchups[m].scores.push(s);
        let a = matchups[m].algorithm;
        islands[a].count(&island_of[a], &d.teams[0], s);
        if let Opponent::Algorithm(b) = matchups[m].opponent {
            islands[b].count(&island_of[b], &d.teams[1], 1.0 - s);
        }
    }
    let elo = fit(runs.len(), &matchups);
    let interval = bootstrap(runs.len(), &matchups, config.bootstrap, seed.derive(3));
    Ok(AlgorithmElo {
        elo,
        interval,
        games: played.len(),
        matchups,
        fixed_elo,
        islands,
    })
}

/// The cumulative distribution of a run's final team distribution (ordered teams of `k`).
fn cumulative(run: &ComparisonRun, k: usize) -> Result<Vec<f64>, ComparisonError> {
    let mut acc = 0.0;
    Ok(run
        .selector()
        .distribution(k)?
        .probs
        .iter()
        .map(|p| {
            acc += p;
            acc
        })
        .collect())
}

/// Every match-up (each algorithm against the later ones, then against every fixed team) with
/// no scores yet, and the match-up of each game in playing order.
fn schedule(
    algorithms: usize,
    fixed_elo: &[f64],
    config: &EvalConfig,
) -> (Vec<MatchUp>, Vec<usize>) {
    let mut matchups: Vec<MatchUp> = Vec::new();
    let mut plan: Vec<usize> = Vec::new();
    for a in 0..algorithms {
        let opponents = (a + 1..algorithms)
            .map(|b| (Opponent::Algorithm(b), config.games_per_pair))
            .chain(
                fixed_elo
                    .iter()
                    .enumerate()
                    .map(|(team, &elo)| (Opponent::Fixed { team, elo }, config.games_per_fixed)),
            );
        for (opponent, games) in opponents {
            plan.extend(std::iter::repeat_n(matchups.len(), games));
            matchups.push(MatchUp {
                algorithm: a,
                opponent,
                scores: Vec::with_capacity(games),
            });
        }
    }
    (matchups, plan)
}

/// What was drawn for one evaluation game besides its players.
struct DrawnGame {
    /// The sampled teams as agent indices: the algorithm's, and its opponent's when that is
    /// an algorithm (empty for a fixed team).
    teams: [Vec<usize>; 2],
    /// Whether the algorithm plays blue.
    blue_is_a: bool,
}

/// One game of `matchup` (`fixed`: the fixed teams): the algorithm's team, its opponent's, the
/// side (drawn in that order); the players blue first.
fn draw_game(
    runs: &[&ComparisonRun],
    cdfs: &[Vec<f64>],
    fixed: &[Vec<FixedAgent>],
    matchup: &MatchUp,
    game: &CtfConfig,
    rng: &mut mctf::GameRng,
) -> Result<(Vec<Player>, DrawnGame), ComparisonError> {
    let k = game.team_size;
    let team_of = |i: usize, rng: &mut mctf::GameRng| {
        let team = draw_team(&cdfs[i], runs[i].members().len(), k, rng);
        let players = team
            .iter()
            .map(|&m| Ok(runs[i].members()[m].player(game, false)?))
            .collect::<Result<Vec<Player>, ComparisonError>>()?;
        Ok::<_, ComparisonError>((team, players))
    };
    let (our_team, ours) = team_of(matchup.algorithm, rng)?;
    let (their_team, theirs) = match matchup.opponent {
        Opponent::Algorithm(b) => team_of(b, rng)?,
        Opponent::Fixed { team, .. } => (
            Vec::new(),
            fixed[team]
                .iter()
                .map(|&x| Player::fixed(x, game))
                .collect(),
        ),
    };
    let blue_is_a = rng.random::<bool>();
    let players = if blue_is_a {
        ours.into_iter().chain(theirs).collect()
    } else {
        theirs.into_iter().chain(ours).collect()
    };
    let teams = [our_team, their_team];
    Ok((players, DrawnGame { teams, blue_is_a }))
}

/// Maximum-likelihood classic Elos of `n` algorithms from their match-ups, the fixed teams
/// held at their Elo ([`ratings::fit_with_known`]).
pub fn fit(n: usize, matchups: &[MatchUp]) -> Vec<f64> {
    let records: Vec<Record<'_>> = matchups
        .iter()
        .map(|m| Record {
            entity: m.algorithm,
            rival: match m.opponent {
                Opponent::Fixed { elo, .. } => Rival::Known(elo),
                Opponent::Algorithm(b) => Rival::Entity(b),
            },
            scores: &m.scores,
        })
        .collect();
    ratings::fit_with_known(n, &records)
}

/// 95 % percentile intervals from `resamples` fits to match-ups resampled with replacement.
pub fn bootstrap(n: usize, matchups: &[MatchUp], resamples: usize, seed: Seed) -> Vec<[f64; 2]> {
    let mut rng = seed.rng(0);
    let mut fits: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); n];
    for _ in 0..resamples {
        let resampled: Vec<MatchUp> = matchups
            .iter()
            .map(|m| MatchUp {
                scores: (0..m.scores.len())
                    .map(|_| m.scores[rng.random_range(0..m.scores.len())])
                    .collect(),
                ..m.clone()
            })
            .collect();
        for (i, e) in fit(n, &resampled).into_iter().enumerate() {
            fits[i].push(e);
        }
    }
    fits.into_iter()
        .map(|mut v| {
            if v.is_empty() {
                return [f64::NAN; 2];
            }
            v.sort_by(f64::total_cmp);
            let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
            [at(0.025), at(0.975)]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scores(wins: usize, games: usize) -> Vec<f64> {
        (0..games).map(|g| (g < wins) as u8 as f64).collect()
    }

    #[test]
    fn the_intervals_hold_the_fit_and_widen_with_distance_from_the_anchor() {
        // Algorithm 0 wins 3 in 4 against a 1000 team; algorithm 1 wins 1 in 4 against 0
        // (the fit itself is tested in `berteam_arena::ratings`).
        let m = vec![
            MatchUp {
                algorithm: 0,
                opponent: Opponent::Fixed {
                    team: 0,
                    elo: 1000.0,
                },
                scores: scores(300, 400),
            },
            MatchUp {
                algorithm: 1,
                opponent: Opponent::Algorithm(0),
                scores: scores(100, 400),
            },
        ];
        let r = fit(2, &m);
        assert!(r[0] > r[1] && r[0] > 1000.0, "{r:?}");
        let ci = bootstrap(2, &m, 100, Seed(1));
        assert!(ci[0][0] < r[0] && r[0] < ci[0][1], "{ci:?}");
        assert!(
            ci[1][1] - ci[1][0] > ci[0][1] - ci[0][0],
            "1 is anchored only through 0"
        );
    }

    /// Seed 0's committed Table 2 (4,000 generations) is what the fit and the bootstrap
    /// make of its committed match-ups.
    #[test]
    fn the_committed_table_is_refitted_from_its_matchups() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../docs/compare/seed-0/results.json"
        );
        let results: serde_json::Value =
            serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        assert_eq!(results["seeds"], serde_json::json!([0]));
        let committed: AlgorithmElo =
            serde_json::from_value(results["evaluations"][0].clone()).unwrap();
        let n = committed.elo.len();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs();
        let elo = fit(n, &committed.matchups);
        assert!(
            elo.iter().zip(&committed.elo).all(|(a, b)| close(*a, *b)),
            "{elo:?}"
        );
        let seed = Seed(0).derive(30).derive(3);
        let interval = bootstrap(
            n,
            &committed.matchups,
            EvalConfig::default().bootstrap,
            seed,
        );
        let mut pairs = interval
            .iter()
            .flatten()
            .zip(committed.interval.iter().flatten());
        assert!(pairs.all(|(a, b)| close(*a, *b)), "{interval:?}");
    }

    #[test]
    fn teams_are_drawn_by_their_probability() {
        // Two agents, teams of 2: only (1, 0) and (1, 1) have mass.
        let cdf = [0.0, 0.0, 0.25, 1.0];
        let mut rng = Seed(0).rng(0);
        let draws: Vec<Vec<usize>> = (0..4000).map(|_| draw_team(&cdf, 2, 2, &mut rng)).collect();
        assert!(draws.iter().all(|t| t[0] == 1));
        let ones = draws.iter().filter(|t| t[1] == 1).count() as f64 / 4000.0;
        assert!((ones - 0.75).abs() < 0.03, "{ones}");
    }
}
