//! True team strength and the Table-1 comparison.

use std::fmt::Write;

use berteam_arena::{summarize, FixedRoster, Seed, Tournament};
use berteam_selector::TeamDistribution;
use mctf::FixedAgent;
use serde::Serialize;

use crate::fixed::{FixedConfig, FixedError, FixedRun, Timings, TRUTH_STREAM};
use crate::stats::{kendall_tau_b, spearman, top_k_overlap};

/// One row of the table: a team, its true strength and what BERTeam makes of it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TeamRow {
    /// The unordered team (agent indices, sorted).
    pub team: Vec<usize>,
    /// Bradley–Terry Elo from the tournament (mean 1000).
    pub true_elo: f64,
    /// Rank by true Elo (1 = strongest).
    pub true_rank: usize,
    /// BERTeam's probability of generating the team (both orderings).
    pub occurrence: f64,
    /// Rank by occurrence.
    pub berteam_rank: usize,
    /// Occurrence "compensated" for orderings (spec §3.6): a team of two equal members has
    /// one ordering where a mixed team has two, so under a sampler that tracks win rates per
    /// ordered team it gets half the mass at equal strength; compensation doubles it, then
    /// renormalises.
    pub compensated_occurrence: f64,
    /// Rank by compensated occurrence.
    pub compensated_rank: usize,
}

/// Everything the experiment reports (`results.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixedResults {
    /// Every unordered team (28 of two members), by true rank.
    pub teams: Vec<TeamRow>,
    /// Spearman correlation between true Elo and occurrence.
    pub spearman: f64,
    /// Kendall τ-b between true Elo and occurrence.
    pub kendall: f64,
    /// Teams in both top-7 lists.
    pub top7_overlap: usize,
    /// Spearman correlation between true Elo and compensated occurrence.
    pub spearman_compensated: f64,
    /// Kendall τ-b between true Elo and compensated occurrence.
    pub kendall_compensated: f64,
    /// Teams in both top-7 lists, compensated.
    pub top7_overlap_compensated: usize,
    /// Training games played.
    pub games: usize,
    /// Tournament games played to measure true strength.
    pub truth_games: usize,
    /// The run's seed.
    pub seed: u64,
    /// Wall time of the whole run (s).
    pub wall_seconds: f64,
    /// Time spent playing training games (s).
    pub simulation_seconds: f64,
    /// Time spent in BERTeam: sampling, exact distributions, updates (s).
    pub training_seconds: f64,
    /// Time spent on the true-strength tournament (s).
    pub tournament_seconds: f64,
    /// Final captain Elo per agent (classic, mean 1000), by agent index.
    pub agent_elo: Vec<f64>,
}

fn ranks(values: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]).then(a.cmp(&b)));
    let mut r = vec![0; values.len()];
    for (rank, &i) in order.iter().enumerate() {
        r[i] = rank + 1;
    }
    r
}

/// The fitted strength of every unordered team of a population.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueStrength {
    /// The teams, each in sorted order.
    pub teams: Vec<Vec<usize>>,
    /// Each team's classic Elo (mean 1000), parallel to `teams`.
    pub elo: Vec<f64>,
    /// Games played to fit it.
    pub games: usize,
}

/// True strength of every unordered team of the seven agents in the run's game: each against
/// each, both sides, `truth_samples` games per pairing and side, fitted by maximum-likelihood
/// Bradley–Terry (ties count half).
pub fn true_strength(
    config: &FixedConfig,
    on_game: &(dyn Fn() + Sync),
) -> Result<TrueStrength, FixedError> {
    let roster = FixedRoster(FixedAgent::ALL.to_vec());
    let t = truth_tournament(config);
    let records = t.run(&roster, on_game)?;
    let summary =
        summarize(&t, &roster, &records).map_err(|e| FixedError::Config(e.to_string()))?;
    Ok(TrueStrength {
        teams: summary.iter().map(|s| s.team.clone()).collect(),
        elo: summary.iter().map(|s| s.elo).collect(),
        games: records.len(),
    })
}

/// Games [`true_strength`] plays (for a progress bar).
pub fn truth_games(config: &FixedConfig) -> usize {
    truth_tournament(config).num_games()
}

fn truth_tournament(config: &FixedConfig) -> Tournament {
    Tournament::round_robin(
        FixedAgent::ALL.len(),
        config.truth_samples,
        Seed(config.seed).derive(TRUTH_STREAM),
        config.game.clone(),
    )
}

/// Builds the comparison from a finished run and the true strengths.
pub fn compare(
    run: &FixedRun,
    truth: &TrueStrength,
    tournament_seconds: f64,
    wall_seconds: f64,
) -> Result<FixedResults, FixedError> {
    let (teams, true_elo) = (&truth.teams, &truth.elo);
    let dist = run
        .selector()
        .exact_distribution(run.config().team_size(), None, None)?;
    let occurrence = occurrence_of(&dist, teams);
    let compensated = compensate(teams, &occurrence);
    let (true_rank, berteam_rank, compensated_rank) =
        (ranks(true_elo), ranks(&occurrence), ranks(&compensated));
    let mut rows: Vec<TeamRow> = (0..teams.len())
        .map(|i| TeamRow {
            team: teams[i].clone(),
            true_elo: true_elo[i],
            true_rank: true_rank[i],
            occurrence: occurrence[i],
            berteam_rank: berteam_rank[i],
            compensated_occurrence: compensated[i],
            compensated_rank: compensated_rank[i],
        })
        .collect();
    rows.sort_by_key(|r| r.true_rank);
    let Timings {
        simulation,
        training,
    } = run.timings();
    Ok(FixedResults {
        spearman: spearman(true_elo, &occurrence),
        kendall: kendall_tau_b(true_elo, &occurrence),
        top7_overlap: top_k_overlap(true_elo, &occurrence, 7),
        spearman_compensated: spearman(true_elo, &compensated),
        kendall_compensated: kendall_tau_b(true_elo, &compensated),
        top7_overlap_compensated: top_k_overlap(true_elo, &compensated, 7),
        teams: rows,
        games: run.games_played(),
        truth_games: truth.games,
        seed: run.config().seed,
        wall_seconds,
        simulation_seconds: simulation,
        training_seconds: training,
        tournament_seconds,
        agent_elo: run.agent_elo(),
    })
}

/// The unordered probability of each of `teams` (members sorted) under `dist`.
pub fn occurrence_of(dist: &TeamDistribution, teams: &[Vec<usize>]) -> Vec<f64> {
    let unordered: std::collections::BTreeMap<Vec<usize>, f64> =
        dist.unordered().into_iter().collect();
    teams
        .iter()
        .map(|t| unordered.get(t).copied().unwrap_or(0.0))
        .collect()
}

/// `order_compensate_dist`: each team times `Π_members (count!)^(1/count)`, renormalised.
pub fn compensate(teams: &[Vec<usize>], occurrence: &[f64]) -> Vec<f64> {
    let factor = |t: &[usize]| -> f64 {
        t.iter()
            .map(|a| {
                let c = t.iter().filter(|b| *b == a).count();
                ((1..=c).product::<usize>() as f64).powf(1.0 / c as f64)
            })
            .product()
    };
    let raw: Vec<f64> = teams
        .iter()
        .zip(occurrence)
        .map(|(t, p)| p * factor(t))
        .collect();
    let total: f64 = raw.iter().sum();
    raw.iter().map(|v| v / total).collect()
}

fn team_name(team: &[usize]) -> String {
    let names: Vec<String> = team
        .iter()
        .map(|&a| format!("{a} {}", FixedAgent::ALL[a].label()))
        .collect();
    format!("{{{}}}", names.join(", "))
}

/// The table as Markdown (also printed).
pub fn markdown(r: &FixedResults) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| true rank | team | true Elo | BERTeam rank | occurrence | compensated rank | compensated occurrence |");
    let _ = writeln!(s, "|---:|---|---:|---:|---:|---:|---:|");
    for row in &r.teams {
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {} | {:.4} | {} | {:.4} |",
            row.true_rank,
            team_name(&row.team),
            row.true_elo,
            row.berteam_rank,
            row.occurrence,
            row.compensated_rank,
            row.compensated_occurrence
        );
    }
    let _ = writeln!(
        s,
        "\nOccurrence: Spearman {:.3}, Kendall τ-b {:.3}, top-7 overlap {}/7. Compensated: Spearman {:.3}, Kendall τ-b {:.3}, top-7 overlap {}/7.",
        r.spearman, r.kendall, r.top7_overlap, r.spearman_compensated, r.kendall_compensated, r.top7_overlap_compensated
    );
    let _ = writeln!(
        s,
        "{} training games, {} tournament games, seed {}.",
        r.games, r.truth_games, r.seed
    );
    s
}
