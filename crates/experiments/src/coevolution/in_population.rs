//! BERTeam's own yardstick beside the paper's: every team of the population rated from games
//! against the population's other teams, drawn uniformly, instead of against the fixed teams.
//!
//! BERTeam learns from the teams that won in games it formed itself, against opponents it
//! formed too. Its most probable team can miss the best teams by the fixed teams' yardstick
//! for two reasons that this rating separates: its data over-counts the teams it forms most
//! (a formation bias, which a better training rule could remove), or strength against the
//! population is not strength against the fixed teams (which no selector trained on the
//! population's games can remove). With uniform opponents and random sides the rating is free
//! of the first; its agreement with the true Elo measures the second, up to the noise of both
//! ratings (their reliabilities bound it). It is BERTeam's yardstick in the sense of its
//! opponents, the population's teams, not of their formation, which BERTeam's own games bias.
//!
//! Choices: each team starts `games` games, each against a team drawn uniformly from the
//! others (it may share members with it, as BERTeam's matches may), on a random side, and
//! every game counts for both teams; the ratings are one joint
//! Bradley–Terry maximum-likelihood fit over all teams (one virtual tie each against an
//! average team, mean 1000). Agents play as in the rest of the analysis (PPO agents sample).

use berteam_arena::ratings::{bradley_terry, BradleyTerryOptions, Pairing};
use berteam_arena::{play_round, Seed};
use mctf::{CtfConfig, GameOptions};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::analysis::TeamRow;
use super::CoevolutionError;
use crate::member::Member;
use crate::stats::{first_max, pearson, rank_among, spearman, spearman_brown};

/// The teams' in-population ratings and how they compare with the true Elo and with BERTeam.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InPopulation {
    /// Games each team started (it also plays in the games other teams start).
    pub games_per_team: usize,
    /// Split-half reliability of the ratings (even against odd started games, lengthened by
    /// Spearman–Brown, as the true Elo's [`super::analysis::Reliability`]; below 0 where the
    /// halves disagree); absent with one game per team or ratings that do not vary.
    pub reliability: Option<f64>,
    /// Spearman correlation of the in-population ratings with the true Elo (absent where
    /// either is constant, as when every game tied).
    pub true_spearman: Option<f64>,
    /// Spearman correlation of BERTeam's (plain) occurrence with the in-population ratings
    /// (absent where either is constant).
    pub occurrence_spearman: Option<f64>,
    /// Spearman correlation of the replay buffer's team shares with them (absent without a
    /// buffer, or where either is constant).
    pub buffer_spearman: Option<f64>,
    /// The rank (1 = best) by in-population rating of BERTeam's most probable team.
    pub most_probable_rank: usize,
    /// The same two figures for the rater, when the run has one: the Spearman correlation of
    /// its occurrence with the in-population ratings (absent where either is constant) and
    /// its most probable team's rank by them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rater: Option<(Option<f64>, usize)>,
    /// The team rated best in the population.
    pub best_team: Vec<usize>,
    /// Its rank by true Elo: where a selector that picked the population's strongest team
    /// would stand on the fixed teams' yardstick.
    pub best_true_rank: usize,
}

/// Rates every team of `teams` from `games` started games each against uniformly drawn other
/// teams (see the module): the ratings, in `teams` order, and the split-half reliability.
pub(crate) fn rate_in_population(
    members: &[Member],
    game: &CtfConfig,
    teams: &[Vec<usize>],
    games: usize,
    seed: Seed,
    on_game: &(dyn Fn() + Sync),
) -> Result<(Vec<f64>, Option<f64>), CoevolutionError> {
    if teams.len() < 2 || games == 0 {
        return Err(CoevolutionError::Config(
            "in-population ratings need at least two teams and one game per team".into(),
        ));
    }
    let results = play_pairings(members, game, teams, games, seed, on_game)?;
    // The fit of the games whose trial number (within the team that started them) `keep`s.
    let fit = |keep: &dyn Fn(usize) -> bool| {
        let kept: Vec<Pairing> = (0..results.len())
            .filter(|&g| keep(g % games))
            .map(|g| results[g])
            .collect();
        bradley_terry(teams.len(), &kept, BradleyTerryOptions::default())
            .map_err(|e| CoevolutionError::Config(format!("in-population ratings: {e}")))
    };
    let elo = fit(&|_| true)?;
    // Even against odd started games (an odd count leaves the last out), lengthened from
    // a half to all of them.
    let half = games / 2;
    let reliability = if half > 0 {
        let even = fit(&|t| t % 2 == 0 && t < 2 * half)?;
        let odd = fit(&|t| t % 2 == 1)?;
        let r = pearson(&even, &odd);
        let k = games as f64 / half as f64;
        r.is_finite().then(|| spearman_brown(r, k))
    } else {
        None
    };
    Ok((elo, reliability))
}

/// `games` games started by each team of `teams` against uniformly drawn other teams, on a
/// random side: their results, by starting team and then game.
fn play_pairings(
    members: &[Member],
    game: &CtfConfig,
    teams: &[Vec<usize>],
    games: usize,
    seed: Seed,
    on_game: &(dyn Fn() + Sync),
) -> Result<Vec<Pairing>, CoevolutionError> {
    let mut rng = seed.rng(0);
    let mut pairings = Vec::with_capacity(teams.len() * games);
    let mut seats = Vec::with_capacity(pairings.capacity());
    for i in 0..teams.len() {
        for _ in 0..games {
            // Uniform over the other teams: skip i by shifting the draw past it.
            let j = rng.random_range(0..teams.len() - 1);
            let j = if j >= i { j + 1 } else { j };
            let (blue, red) = if rng.random::<bool>() { (i, j) } else { (j, i) };
            seats.push(Member::players(
                members,
                teams[blue].iter().chain(&teams[red]),
                game,
                false,
            )?);
            pairings.push((blue, red));
        }
    }
    let played = play_round(
        game,
        GameOptions::default(),
        seats,
        seed.derive(1),
        0,
        on_game,
    )?;
    Ok(pairings
        .iter()
        .zip(&played)
        .map(|(&(a, b), (result, _))| Pairing {
            a,
            b,
            score: result.blue_outcome,
        })
        .collect())
}

/// Rates the teams of `rows` in the population ([`rate_in_population`]), fills their
/// `population_elo` and compares the ratings with the rows' ([`compare`]).
pub(crate) fn rate_rows(
    members: &[Member],
    game: &CtfConfig,
    rows: &mut [TeamRow],
    games: usize,
    seed: Seed,
    on_game: &(dyn Fn() + Sync),
) -> Result<InPopulation, CoevolutionError> {
    let teams: Vec<Vec<usize>> = rows.iter().map(|t| t.team.clone()).collect();
    let (rating, reliability) = rate_in_population(members, game, &teams, games, seed, on_game)?;
    for (row, &r) in rows.iter_mut().zip(&rating) {
        row.population_elo = Some(r);
    }
    Ok(compare(rows, &rating, reliability, games))
}

/// The comparisons of [`InPopulation`] from each team's in-population `rating` (in the
/// rows' order) and the rows' true Elo, occurrence and buffer shares (BERTeam's most probable
/// team is the row of largest occurrence, the first on ties, as in the occurrence stats).
pub(crate) fn compare(
    rows: &[TeamRow],
    rating: &[f64],
    reliability: Option<f64>,
    games: usize,
) -> InPopulation {
    let true_elo: Vec<f64> = rows.iter().map(|t| t.elo).collect();
    let occurrence: Vec<f64> = rows.iter().map(|t| t.occurrence).collect();
    let shares: Option<Vec<f64>> = rows.iter().map(|t| t.buffer_share).collect();
    let rater: Option<Vec<f64>> = rows.iter().map(|t| t.rater_occurrence).collect();
    let rank = |values: &[f64], i: usize| rank_among(values.iter().copied(), values[i]);
    let best = first_max(rating).expect("at least two teams");
    let favourite = first_max(&occurrence).expect("at least two teams");
    let finite = |r: f64| r.is_finite().then_some(r);
    let rater = rater.map(|o| {
        let favourite = first_max(&o).expect("at least two teams");
        (finite(spearman(&o, rating)), rank(rating, favourite))
    });
    InPopulation {
        games_per_team: games,
        reliability,
        true_spearman: finite(spearman(rating, &true_elo)),
        occurrence_spearman: finite(spearman(&occurrence, rating)),
        buffer_spearman: shares.and_then(|s| finite(spearman(&s, rating))),
        most_probable_rank: rank(rating, favourite),
        rater,
        best_team: rows[best].team.clone(),
        best_true_rank: rank(&true_elo, best),
    }
}

#[cfg(test)]
mod tests {
    use berteam_arena::unordered_teams;
    use mctf::FixedAgent;

    use super::*;
    use crate::population::fixed_teams::fixed_team_elo;
    use crate::population::Scoring;

    #[test]
    fn the_fixed_agents_rated_among_themselves_keep_their_round_robins_order() {
        // A population of the seven fixed agents: its 28 teams are the fixed teams, so the
        // in-population ratings must agree with the fixed teams' own round robin.
        let members: Vec<Member> = FixedAgent::ALL.iter().map(|&f| Member::Fixed(f)).collect();
        let game = CtfConfig::default();
        let teams = unordered_teams(members.len(), 2);
        let (rating, reliability) =
            rate_in_population(&members, &game, &teams, 6, Seed(5), &|| {}).unwrap();
        let truth = fixed_team_elo(&game, 2, Scoring::Mle, Seed(6), &|| {}).unwrap();
        assert_eq!(rating.len(), 28);
        let rho = spearman(&rating, &truth);
        assert!(rho > 0.7, "Spearman {rho}");
        let r = reliability.expect("six games split in two halves");
        assert!(r > 0.5 && r <= 1.0, "reliability {r}");
        // The same seed, the same ratings.
        let again = rate_in_population(&members, &game, &teams, 6, Seed(5), &|| {}).unwrap();
        assert_eq!(again.0, rating);
    }

    #[test]
    fn the_comparison_ranks_berteams_team_and_the_populations_best() {
        let rows = crate::coevolution::analysis::tests::three_agent_analysis(
            [900.0, 1000.0, 1100.0, 800.0, 950.0, 1200.0],
            [0.1, 0.4, 0.2, 0.0, 0.2, 0.1],
        )
        .teams;
        // In the population, {0,1} (BERTeam's favourite) is third and {0,2} first.
        let rating = [900.0, 1050.0, 1300.0, 700.0, 1100.0, 800.0];
        let c = compare(&rows, &rating, Some(0.8), 10);
        assert_eq!(c.most_probable_rank, 3);
        assert_eq!(c.best_team, vec![0, 2]);
        assert_eq!(
            c.best_true_rank, 2,
            "{{0,2}} is second by true Elo, after {{2,2}}"
        );
        assert_eq!(c.buffer_spearman, None, "the rows have no buffer shares");
        assert_eq!(c.rater, None, "the run has no rater");
        // A rater whose favourite, {2,2}, is fifth in the population.
        let mut with_rater = rows.clone();
        for (row, o) in with_rater.iter_mut().zip([0.1, 0.1, 0.1, 0.1, 0.1, 0.5]) {
            row.rater_occurrence = Some(o);
        }
        let r = compare(&with_rater, &rating, Some(0.8), 10).rater.unwrap();
        assert_eq!(r.1, 5);
        assert_eq!(
            r.0,
            Some(spearman(&[0.1, 0.1, 0.1, 0.1, 0.1, 0.5], &rating))
        );
        let elo = [900.0, 1000.0, 1100.0, 800.0, 950.0, 1200.0];
        assert_eq!(c.true_spearman, Some(spearman(&rating, &elo)));
        // Ratings that do not vary (every game tied) have no correlation: absent, not NaN,
        // which JSON could not read back.
        let c = compare(&rows, &[1000.0; 6], None, 10);
        assert_eq!((c.true_spearman, c.occurrence_spearman), (None, None));
        let text = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<InPopulation>(&text).unwrap(), c);
    }

    #[test]
    fn one_team_or_no_games_is_refused() {
        let members = vec![Member::Fixed(FixedAgent::ALL[0])];
        let err = rate_in_population(
            &members,
            &CtfConfig::default(),
            &[vec![0, 0]],
            2,
            Seed(1),
            &|| {},
        )
        .unwrap_err();
        assert!(err.to_string().contains("at least two teams"), "{err}");
        let two = [vec![0, 0], vec![0, 0]];
        let err = rate_in_population(&members, &CtfConfig::default(), &two, 0, Seed(1), &|| {})
            .unwrap_err();
        assert!(err.to_string().contains("one game per team"), "{err}");
    }
}
