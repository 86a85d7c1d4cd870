//! Behaviour: how aggressively an agent plays (spec §7.4), measured by games of copies of it
//! against fixed teams, and the team types it defines. The Figure 2 analysis clusters agents
//! by it; MAP-Elites breeds by it.

use berteam_arena::{play_round, unordered_teams, Seed};
use berteam_selector::TeamDistribution;
use mctf::{CtfConfig, FixedAgent, GameOptions, Score};

use super::PopulationError;
use crate::member::{Member, Player};
use crate::report::compensate;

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

/// Whether an agent of this aggression is in the aggressive cluster.
pub fn is_aggressive(aggression: f64) -> bool {
    aggression > AGGRESSION_THRESHOLD
}

/// The type of a team: its number of aggressive members.
pub fn team_type(team: &[usize], aggression: &[f64]) -> usize {
    team.iter()
        .filter(|&&a| is_aggressive(aggression[a]))
        .count()
}

/// Names of the team types by number of aggressive members (the paper's for 2v2).
pub fn type_names(team_size: usize) -> Vec<String> {
    if team_size == 2 {
        return ["Defensive", "Balanced", "Aggressive"]
            .map(String::from)
            .to_vec();
    }
    (0..=team_size)
        .map(|a| format!("{} defensive + {a} aggressive", team_size - a))
        .collect()
}

/// BERTeam's unordered mass per team type, plain and order-compensated.
pub fn team_type_mass(dist: &TeamDistribution, aggression: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let unordered = dist.unordered();
    let teams: Vec<Vec<usize>> = unordered.iter().map(|(t, _)| t.clone()).collect();
    let occurrence: Vec<f64> = unordered.iter().map(|(_, p)| *p).collect();
    let compensated = compensate(&teams, &occurrence);
    let mut plain = vec![0.0; dist.team_size + 1];
    let mut comp = vec![0.0; dist.team_size + 1];
    for (i, t) in teams.iter().enumerate() {
        let ty = team_type(t, aggression);
        plain[ty] += occurrence[i];
        comp[ty] += compensated[i];
    }
    (plain, comp)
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

    #[test]
    fn team_types_count_aggressive_members() {
        let agg = [0.5, 1.5, 2.0];
        assert_eq!(team_type(&[0, 0], &agg), 0);
        assert_eq!(team_type(&[0, 2], &agg), 1);
        assert_eq!(team_type(&[1, 2], &agg), 2);
        let dist = TeamDistribution::uniform(3, 2);
        let (plain, comp) = team_type_mass(&dist, &agg);
        // Ordered uniform: {0,0} 1/9 defensive; {0,1},{0,2} 4/9 balanced; the rest 4/9.
        assert!((plain[0] - 1.0 / 9.0).abs() < 1e-12, "{plain:?}");
        assert!((plain[1] - 4.0 / 9.0).abs() < 1e-12);
        // Compensated: every unordered team equally likely, 1/6 each.
        assert!((comp[0] - 1.0 / 6.0).abs() < 1e-12, "{comp:?}");
        assert!((comp[2] - 3.0 / 6.0).abs() < 1e-12);
    }
}
