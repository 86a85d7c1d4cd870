//! The 28 fixed-policy teams (for 2v2) as a yardstick: their ratings from their own round
//! robin, and games of a population's teams against them.

use berteam_arena::ratings::{research_fit, Pairing};
use berteam_arena::{unordered_teams, FixedRoster, Seed, Tournament};
use mctf::{CtfConfig, FixedAgent};
use rand::Rng;

use super::scoring::Scoring;
use super::PopulationError;
use crate::member::{Member, Player};

/// The fixed-policy teams of the game's size (28 for 2v2), as fixed agents.
pub fn fixed_teams(team_size: usize) -> Vec<Vec<FixedAgent>> {
    unordered_teams(FixedAgent::ALL.len(), team_size)
        .into_iter()
        .map(|t| t.into_iter().map(|i| FixedAgent::ALL[i]).collect())
        .collect()
}

/// Every team of `teams` against every fixed team, `trials` games each, the team's side
/// drawn from `side_rng` per game (team, fixed team, trial order), or always blue without
/// one: the games' seats and whether the team played blue.
pub(crate) fn games_against_fixed<R: Rng>(
    members: &[Member],
    game: &CtfConfig,
    teams: &[Vec<usize>],
    trials: usize,
    mut side_rng: Option<&mut R>,
) -> Result<(Vec<Vec<Player>>, Vec<bool>), PopulationError> {
    let fixed = fixed_teams(game.team_size);
    let mut games = Vec::with_capacity(teams.len() * fixed.len() * trials);
    let mut blue_side = Vec::with_capacity(games.capacity());
    for team in teams {
        for opp in &fixed {
            for _ in 0..trials {
                let ours = Member::players(members, team, game, false)?;
                let theirs = opp.iter().map(|&f| Player::fixed(f, game));
                let blue = side_rng.as_mut().is_none_or(|r| r.random::<bool>());
                games.push(if blue {
                    ours.into_iter().chain(theirs).collect()
                } else {
                    theirs.chain(ours).collect()
                });
                blue_side.push(blue);
            }
        }
    }
    Ok((games, blue_side))
}

/// A game's outcome for the team, given the blue side's and whether the team was blue.
pub(crate) fn own_outcome(blue_outcome: f64, blue: bool) -> f64 {
    if blue {
        blue_outcome
    } else {
        1.0 - blue_outcome
    }
}

/// Where an outcome counts in a (won, tied, lost) record.
pub(crate) fn record_index(outcome: f64) -> usize {
    if outcome == 1.0 {
        0
    } else if outcome == 0.5 {
        1
    } else {
        2
    }
}

/// The ratings of the fixed teams from their own round robin: in `game` fitted by
/// Bradley–Terry MLE, or (research scoring) in the keepout-5 game fitted as the research.
pub(crate) fn fixed_team_elo(
    game: &CtfConfig,
    samples: usize,
    scoring: Scoring,
    seed: Seed,
    on_game: &(dyn Fn() + Sync),
) -> Result<Vec<f64>, PopulationError> {
    let roster = FixedRoster(FixedAgent::ALL.to_vec());
    let game = match scoring {
        Scoring::Mle => game.clone(),
        Scoring::Research => CtfConfig {
            flag_keepout: 5.0,
            untag_radius_patch: false,
            ..game.clone()
        },
    };
    let t = Tournament::round_robin(roster.0.len(), samples, seed, game);
    let records = t.run(&roster, on_game)?;
    if scoring == Scoring::Research {
        let n = t.teams.len();
        let (mut sum, mut count) = (vec![vec![0.0; n]; n], vec![vec![0usize; n]; n]);
        for (g, r) in records.iter().enumerate() {
            let (b, rd) = t.pairing(g);
            let (lo, hi, s) = if b < rd {
                (b, rd, r.blue_outcome)
            } else {
                (rd, b, 1.0 - r.blue_outcome)
            };
            sum[lo][hi] += s;
            count[lo][hi] += 1;
        }
        let matchups: Vec<Pairing> = (0..n)
            .flat_map(|a| ((a + 1)..n).map(move |b| (a, b)))
            .filter(|&(a, b)| count[a][b] > 0)
            .map(|(a, b)| Pairing {
                a,
                b,
                score: sum[a][b] / count[a][b] as f64,
            })
            .collect();
        return Ok(research_fit(n, &matchups));
    }
    let summary = berteam_arena::summarize(&t, &roster, &records)
        .map_err(|e| PopulationError::Tournament(e.to_string()))?;
    Ok(summary.iter().map(|s| s.elo).collect())
}
