//! The Figure 2 report as Markdown, beside the paper's numbers.

use std::fmt::Write;

use mctf::FixedAgent;

use super::analysis::{Analysis, OccurrenceStats};
use crate::population::Scoring;

fn team(t: &[usize]) -> String {
    let names: Vec<String> = t.iter().map(|a| a.to_string()).collect();
    format!("{{{}}}", names.join(", "))
}

fn fixed_team(t: &[usize]) -> String {
    let names: Vec<String> = t
        .iter()
        // An index outside the seven (only in an edited file) is named as unknown.
        .map(|&a| match FixedAgent::ALL.get(a) {
            Some(agent) => format!("{a} {}", agent.label()),
            None => format!("{a} unknown"),
        })
        .collect();
    format!("{{{}}}", names.join(", "))
}

fn stats_row(out: &mut String, name: &str, s: &OccurrenceStats) {
    let _ = writeln!(
        out,
        "| {name} | {:.0} | {} ({:.3}) | {:.0} | {:.3} | {} | {} |",
        s.expected_elo,
        team(&s.most_probable),
        s.most_probable_p,
        s.most_probable_elo,
        s.mass_above_950 + 0.0,
        Num(s.spearman),
        Num(s.r2)
    );
}

/// A statistic, or "—" where it is undefined (a rank correlation when every team has the
/// same true Elo, as in a game too short for any capture).
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0.is_finite() {
            write!(f, "{:.3}", self.0)
        } else {
            f.write_str("—")
        }
    }
}

/// Most fixed teams a sentence lists by name; longer lists (large teams give hundreds of
/// fixed teams) end in a count.
const LISTED: usize = 16;

/// `teams` named, the first [`LISTED`] of them then how many more.
fn fixed_team_list(teams: &[Vec<usize>]) -> String {
    if teams.is_empty() {
        return "none".to_string();
    }
    let mut names: Vec<String> = teams.iter().take(LISTED).map(|t| fixed_team(t)).collect();
    if teams.len() > LISTED {
        names.push(format!("and {} more", teams.len() - LISTED));
    }
    names.join(", ")
}

/// How far the true-Elo estimates can be trusted to rank teams.
fn repeatability(a: &Analysis) -> String {
    match &a.reliability {
        None => "Repeatability of these ratings: not measured (one game per pairing; \
                 `--trials 2` or more measures it)."
            .to_string(),
        Some(r) => format!(
            "Repeatability of these ratings: rated from two disjoint halves of the trials ({} \
             each), the teams' ratings correlate {:.3} (Spearman {:.3}); the reliability of the \
             full estimate is {:.3} (Spearman–Brown), so no selector's occurrence can correlate \
             with these ratings beyond about {:.2}.",
            r.trials_per_half,
            r.split_half,
            r.split_half_spearman,
            r.full,
            r.ceiling()
        ),
    }
}

/// BERTeam's occurrence beside its buffer's teams.
fn buffer_fit(a: &Analysis) -> Option<String> {
    let f = a.buffer_fit.as_ref()?;
    let against_elo = f.elo_spearman.map_or(String::new(), |r| {
        format!(
            " The buffer's shares against the teams' true Elo: Spearman {}.",
            Num(r)
        )
    });
    Some(format!(
        "BERTeam against its buffer: the buffer's {} items put at most {:.4} on one team \
         (perplexity {:.0} of {} teams); BERTeam's occurrence at most {:.4} (perplexity {:.0}); \
         Spearman between the two {}.{against_elo}",
        f.items,
        f.buffer_max,
        f.buffer_perplexity,
        a.teams.len(),
        a.plain.most_probable_p,
        f.occurrence_perplexity,
        Num(f.spearman.unwrap_or(f64::NAN))
    ))
}

/// The teams rated against the population's own, beside the true Elo and BERTeam.
fn in_population(a: &Analysis) -> Option<String> {
    let p = a.in_population.as_ref()?;
    let reliability = p.reliability.map_or(String::new(), |r| {
        format!("; split-half reliability {}", Num(r))
    });
    let buffer = p.buffer_spearman.map_or(String::new(), |r| {
        format!(", the buffer's shares {}", Num(r))
    });
    let rater = p.rater.map_or(String::new(), |(rho, rank)| {
        format!(
            " The rater's occurrence follows them at {}; its most probable team ranks {rank}.",
            Num(rho.unwrap_or(f64::NAN))
        )
    });
    Some(format!(
        "Rated against the population's own teams (each team starts {} games against a \
         uniformly drawn other team{reliability}): Spearman with the true Elo {}; with them, \
         BERTeam's occurrence {}{buffer}. BERTeam's most probable team ranks {} of {} in the \
         population; the population's best team {} ranks {} by true Elo.{rater}",
        p.games_per_team,
        Num(p.true_spearman.unwrap_or(f64::NAN)),
        Num(p.occurrence_spearman.unwrap_or(f64::NAN)),
        p.most_probable_rank,
        a.teams.len(),
        team(&p.best_team),
        p.best_true_rank
    ))
}

/// How BERTeam orders its favourite agent's teams, beside their true Elo.
fn partner_order(a: &Analysis) -> Option<String> {
    let p = a.partner_order()?;
    let buffer = p.buffer_spearman.map_or(String::new(), |r| {
        format!(" (the buffer's shares of them: {})", Num(r))
    });
    Some(format!(
        "Over the {} teams of BERTeam's favourite agent {} (they hold {:.3} of its mass), \
         occurrence against true Elo: Spearman {}{buffer}.",
        p.teams,
        p.agent,
        p.share,
        Num(p.occurrence_spearman)
    ))
}

/// BERTeam's favourite agent beside the strongest, each agent rated by the mean true Elo of
/// the teams that hold it (an agent's rating averages 50 teams' at N = 50, so it is far less
/// noisy than one team's).
fn agent_strength(a: &Analysis) -> Option<String> {
    let ranking = a.agent_ranking()?;
    let (favourite, strongest) = (ranking.favourite(), &ranking.by_strength[0]);
    Some(format!(
        "Agents, each rated by the mean true Elo of its teams: BERTeam's favourite, agent {} \
         (its teams hold {:.3} of BERTeam's mass), ranks {} of {} ({:.0}); the strongest, \
         agent {} ({:.0}), is in teams holding {:.3}. Spearman between the agents' shares and \
         ratings {}.",
        favourite.agent,
        favourite.share,
        ranking.favourite + 1,
        ranking.by_strength.len(),
        favourite.mean_elo,
        strongest.agent,
        strongest.mean_elo,
        strongest.share,
        Num(ranking.spearman)
    ))
}

/// The report: clusters, team-type mass, true-Elo statistics, the best team.
pub fn markdown(a: &Analysis) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "## Figure 2 analysis, generation {}\n", a.generation);
    let scale = match a.config.scoring {
        Scoring::Mle => {
            "this project's: fixed teams rated in the run's game by maximum likelihood, each \
             team's maximum-likelihood rating, its side drawn per game"
        }
        Scoring::Research => {
            "the research's: fixed teams rated in a keepout-5 tournament by its Adam fit, each \
             team always blue, rated by online steps of 0.1"
        }
    };
    let _ = writeln!(o, "Rating scale: {scale}.\n");
    clusters(&mut o, a);
    occurrence_table(&mut o, a);
    let _ = writeln!(o, "\n{}", repeatability(a));
    for line in [
        buffer_fit(a),
        agent_strength(a),
        partner_order(a),
        in_population(a),
    ]
    .into_iter()
    .flatten()
    {
        let _ = writeln!(o, "\n{line}");
    }
    let is_argmax = a.plain.most_probable == a.best_team;
    let _ = writeln!(
        o,
        "\nThe best team {} BERTeam's most probable one. It is rated above {} of the {} fixed teams; \
         at or below: {}.",
        if is_argmax { "is" } else { "is not" },
        a.best_beats.len(),
        a.fixed_teams.len(),
        fixed_team_list(&a.best_trails)
    );
    let _ = writeln!(
        o,
        "\nThe paper (8000 generations): Balanced 73 %; best team ≈ 1017, BERTeam's most probable, \
         stronger than every fixed team without agent 2."
    );
    o
}

/// The agents' clusters and BERTeam's mass per team type, as a table.
fn clusters(o: &mut String, a: &Analysis) {
    let aggressive = a.agents.iter().filter(|r| r.aggressive).count();
    let _ = writeln!(
        o,
        "Clusters (aggression > 1 is aggressive): {aggressive} aggressive, {} defensive of {} agents.\n",
        a.agents.len() - aggressive,
        a.agents.len()
    );
    let _ = writeln!(o, "| team type | BERTeam mass | compensated |");
    let _ = writeln!(o, "|---|---:|---:|");
    // A mass missing from an edited file shows as a dash.
    let mass = |s: &OccurrenceStats, i: usize| Num(s.type_mass.get(i).copied().unwrap_or(f64::NAN));
    for (i, name) in a.type_names.iter().enumerate() {
        let _ = writeln!(
            o,
            "| {name} | {} | {} |",
            mass(&a.plain, i),
            mass(&a.compensated, i)
        );
    }
}

/// The teams' true Elo, then BERTeam's occurrence (plain, compensated, the rater's) against
/// it as a table, and where the rater's most probable team ranks.
fn occurrence_table(o: &mut String, a: &Analysis) {
    let _ = writeln!(
        o,
        "\nTrue Elo of all {} unordered teams ({} game(s) against each of the {} fixed teams, \
         fixed teams held at their own tournament Elo): mean {:.0}, max {:.0} ({}), {} teams above 950.\n",
        a.teams.len(),
        a.config.trials,
        a.fixed_teams.len(),
        a.mean_elo,
        a.best_elo,
        team(&a.best_team),
        a.count_above_950
    );
    if a.berteam_games > 0 {
        let _ = writeln!(
            o,
            "BERTeam learned from {} games a generation between uniformly formed teams, not \
             from the training games it formed.\n",
            a.berteam_games
        );
    }
    let _ = writeln!(
        o,
        "| occurrence | expected Elo | most probable team (p) | its Elo | mass above 950 | Spearman | R² |"
    );
    let _ = writeln!(o, "|---|---:|---|---:|---:|---:|---:|");
    stats_row(o, "plain", &a.plain);
    stats_row(o, "compensated", &a.compensated);
    if let Some(r) = &a.rater {
        stats_row(o, "rater", r);
        let source = match a.rater_games {
            0 => "on the same outcomes weighted by inverse formation probability".to_string(),
            k => format!("on {k} extra games a generation between uniformly formed teams"),
        };
        let _ = writeln!(
            o,
            "\nThe rater, a second BERTeam trained {source} (it forms no teams): its most \
             probable team ranks {} of {} by true Elo, BERTeam's {}.",
            a.rank_of(r.most_probable_elo),
            a.teams.len(),
            a.rank_of(a.plain.most_probable_elo)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undefined_statistics_and_long_lists_stay_readable() {
        assert_eq!(Num(f64::NAN).to_string(), "—");
        assert_eq!(Num(0.1234).to_string(), "0.123");
        assert_eq!(fixed_team_list(&[]), "none");
        let two = fixed_team_list(&[vec![0, 2], vec![2, 5]]);
        assert_eq!(two, "{0 att easy, 2 att hard}, {2 att hard, 5 def hard}");
        let many: Vec<Vec<usize>> = (0..20).map(|i| vec![i % 7, 6]).collect();
        let listed = fixed_team_list(&many);
        assert!(listed.ends_with(", and 4 more"), "{listed}");
        assert_eq!(listed.matches('{').count(), LISTED);
    }

    #[test]
    fn the_agents_line_names_the_favourite_and_the_strongest() {
        use crate::coevolution::analysis::tests::three_agent_analysis;
        // Agent 0: mean 1000, share 0.7 (the favourite); agent 1: 916.7, 0.6; agent 2:
        // 1083.3, 0.5 (the strongest).
        let a = three_agent_analysis(
            [900.0, 1000.0, 1100.0, 800.0, 950.0, 1200.0],
            [0.1, 0.4, 0.2, 0.0, 0.2, 0.1],
        );
        let line = agent_strength(&a).expect("a line");
        assert!(
            line.contains(
                "favourite, agent 0 (its teams hold 0.700 of BERTeam's mass), ranks 2 of 3 (1000)"
            ),
            "{line}"
        );
        assert!(
            line.contains("the strongest, agent 2 (1083), is in teams holding 0.500"),
            "{line}"
        );
        // Shares 0.7, 0.6, 0.5 against ratings 1000, 917, 1083: ranks (3, 2, 1) against (2, 1, 3).
        assert!(line.ends_with("ratings -0.500."), "{line}");
        assert!(markdown(&a).contains(&line));
    }

    #[test]
    fn the_partner_line_orders_the_favourites_teams() {
        use crate::coevolution::analysis::tests::three_agent_analysis;
        let mut a = three_agent_analysis(
            [900.0, 1000.0, 1100.0, 800.0, 950.0, 1200.0],
            [0.1, 0.4, 0.2, 0.0, 0.2, 0.1],
        );
        let line = partner_order(&a).expect("a line");
        assert_eq!(
            line,
            "Over the 3 teams of BERTeam's favourite agent 0 (they hold 0.700 of its mass), \
             occurrence against true Elo: Spearman 0.500."
        );
        assert!(markdown(&a).contains(&line));
        for row in &mut a.teams {
            row.buffer_share = Some(row.elo / 1e4);
        }
        let line = partner_order(&a).expect("a line");
        assert!(
            line.ends_with("Spearman 0.500 (the buffer's shares of them: 1.000)."),
            "{line}"
        );
    }

    /// Every committed Figure 2 report is what `markdown` writes for its committed results.
    /// With `BERTEAM_BLESS=1` the test rewrites the reports instead (after a change of the
    /// report's format; review the diff before committing it).
    #[test]
    fn the_committed_reports_are_rendered_from_their_results() {
        let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/coevolve");
        let mut checked = 0;
        for run in [
            "capture/seed-0",
            "capture/seed-1",
            "capture/seed-2",
            "recorded",
            "study/k15np-s0",
            "study/k15np-s1",
            "study/fixed-s0",
            "study/capture-pp1-s0",
            "study/capture-pp1-s1",
            "study/capture-pp1-s2",
            "study/team-ppw3-s0",
            "study/team-ppw3-s1",
            "study/team-ppw3-s2",
            "study/ipw-s0",
            "study/wdqn-s0",
            "study/wdqn-s1",
            "study/wdqn-s2",
            "study/rater-s0",
            "study/rater-s1",
            "study/pop-s0",
            "study/pop-s1",
            "study/rg-s0",
            "study/rg-s1",
            "study/rgx4-s0",
            "study/rgx4-s1",
            "study/tp-s0",
            "study/tp-s1",
            "study/buf-s0",
            "study/buf-s1",
            "study/def-s0",
            "study/def-s1",
            "study/cdef-s0",
            "study/cdef-s1",
        ] {
            for suffix in ["", "-research"] {
                let results = docs.join(format!("{run}/results{suffix}.json"));
                if !results.exists() {
                    continue;
                }
                let text = std::fs::read_to_string(&results).expect("readable results");
                let analysis: Analysis = serde_json::from_str(&text).expect("an analysis");
                let report = docs.join(format!("{run}/figure2{suffix}.md"));
                if std::env::var_os("BERTEAM_BLESS").is_some() {
                    std::fs::write(&report, markdown(&analysis)).expect("a writable report");
                }
                let committed = std::fs::read_to_string(&report).expect("its report");
                assert_eq!(markdown(&analysis), committed, "{}", report.display());
                checked += 1;
            }
        }
        assert_eq!(
            checked, 39,
            "three capture seeds and three DQN-member seeds on two scales, the recorded run, the \
             study's twenty-six other analyses"
        );
    }
}
