//! Behaviour: how aggressively an agent plays (spec §7.4), measured by games of copies of it
//! against fixed teams. The Figure 2 analysis clusters agents by it; MAP-Elites breeds by it.

use berteam_arena::{play_round, unordered_teams, Seed};
use mctf::{CtfConfig, FixedAgent, GameOptions, Score};

use super::PopulationError;
use crate::member::{Member, Player};

/// Aggressive if the metric exceeds this (the research's `divisions = [1.0]`).
pub const AGGRESSION_THRESHOLD: f64 = 1.0;

/// `(1 + 1.5·grabs + 2·captures + times tagged) / (1 + tags made)` of blue (spec §7.4).
pub fn aggression_metric(score: &Score) -> f64 {
    let up = 1.0
        + 1.5 * score.blue_grabs as f64
        + 2.0 * score.blue_captures as f64
        + score.red_tags as f64;
    up / (1.0 + score.blue_tags as f64)
}

/// The game the aggression games are played in: the run's, with wall hits not counted as the
/// opponent's tags (the research's aggression script requires that local patch).
pub fn aggression_game(game: &CtfConfig) -> CtfConfig {
    CtfConfig {
        oob_counts_as_tag: false,
        ..game.clone()
    }
}

/// MAP-Elites' opponents: every unordered team of `team_size` from {attacker easy, attacker
/// hard, defender easy, defender hard} (10 for 2v2).
pub fn behaviour_opponents(team_size: usize) -> Vec<Vec<FixedAgent>> {
    use mctf::FixedAgent::*;
    let pool = [AttackerEasy, AttackerHard, DefenderEasy, DefenderHard];
    unordered_teams(pool.len(), team_size)
        .into_iter()
        .map(|t| t.into_iter().map(|i| pool[i]).collect())
        .collect()
}

/// The aggression of each of `members`: `team_size` copies of it (blue) against each of
/// `opponents` (red), `trials` games each, in [`aggression_game`], the metric averaged. PPO
/// agents sample their actions. The games draw from `seed` (member, opponent, trial order).
pub fn aggression<'a>(
    members: impl IntoIterator<Item = &'a Member>,
    game: &CtfConfig,
    opponents: &[Vec<FixedAgent>],
    trials: usize,
    seed: Seed,
    on_game: &(dyn Fn() + Sync),
) -> Result<Vec<f64>, PopulationError> {
    let game = aggression_game(game);
    let per_agent = opponents.len() * trials;
    let mut games = Vec::new();
    for m in members {
        for opp in opponents {
            for _ in 0..trials {
                let mut seats = Vec::with_capacity(game.num_players());
                for _ in 0..game.team_size {
                    seats.push(m.player(&game, false)?);
                }
                seats.extend(opp.iter().map(|&f| Player::fixed(f, &game)));
                games.push(seats);
            }
        }
    }
    let played = play_round(&game, GameOptions::default(), games, seed, 0, on_game)?;
    Ok(played
        .chunks(per_agent)
        .map(|c| {
            c.iter()
                .map(|(r, _)| aggression_metric(&r.score))
                .sum::<f64>()
                / per_agent as f64
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_metric_follows_its_formula() {
        let s = Score {
            blue_captures: 1,
            blue_tags: 1,
            blue_grabs: 2,
            red_captures: 0,
            red_tags: 3,
            red_grabs: 0,
        };
        assert_eq!(aggression_metric(&s), (1.0 + 3.0 + 2.0 + 3.0) / 2.0);
        assert_eq!(aggression_metric(&Score::default()), 1.0);
    }
}
