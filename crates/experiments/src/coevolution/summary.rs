//! Figure 2 over several seeds: each run's targets and their mean ± spread, beside the paper.
//!
//! A run is its analysis (`results.json`) and its history (`history.json`). The targets are
//! those of the project's study (`docs/coevolve/study.md`): decisive training games in the
//! last 1,000 generations, the best team against the fixed teams, the rank of BERTeam's most
//! probable team by true Elo, the occurrence–Elo correlation and the Balanced share.

use std::fmt::Write;

use serde::{Deserialize, Serialize};

use super::analysis::Analysis;
use super::run::{saturating_sum, GenerationStats, History};
use crate::stats::std_dev;

/// The generations the decisive-game share is measured over (the last ones of a run).
pub const LAST_GENERATIONS: usize = 1000;

/// The research's agent index of the hard attacker, the fixed agent the paper's best team
/// could not beat the teams of.
const HARD_ATTACKER: usize = 2;

/// One run's Figure 2 targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedTargets {
    /// The run's label (its folder).
    pub label: String,
    /// Generations trained.
    pub generation: usize,
    /// Share of decisive training games in the last [`LAST_GENERATIONS`] generations.
    pub decisive_share: f64,
    /// The best team's true Elo.
    pub best_elo: f64,
    /// Fixed teams rated at or above the best team.
    pub fixed_not_beaten: usize,
    /// Whether every fixed team without the hard attacker is rated below the best team.
    pub beats_all_without_hard_attacker: bool,
    /// Rank (1 = best) of BERTeam's most probable team among all teams by true Elo.
    pub most_probable_rank: usize,
    /// Spearman correlation of BERTeam's occurrence with true Elo.
    pub spearman: f64,
    /// The most any selector's occurrence could correlate with these ratings, from their
    /// measured repeatability (analyses with `--trials` ≥ 2 only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spearman_ceiling: Option<f64>,
    /// BERTeam's mass on Balanced teams (one aggressive member; 2v2 only, else `None`).
    pub balanced_share: Option<f64>,
    /// Not a target: the rank (1 = strongest) of BERTeam's favourite agent among the agents
    /// rated by the mean true Elo of their teams ([`Analysis::agent_ranking`]; absent in
    /// summaries saved before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub favourite_rank: Option<usize>,
    /// Not a target: the Spearman correlation, over the agents, of BERTeam's shares with
    /// those ratings (none where undefined).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent_spearman: Option<f64>,
    /// Not a target: over the teams of BERTeam's favourite agent, the Spearman correlation of
    /// its occurrence with their true Elo ([`Analysis::partner_order`]; none where undefined,
    /// and in summaries saved before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partner_spearman: Option<f64>,
    /// Not a target: the Spearman correlation of the replay buffer's team shares with the
    /// teams' true Elo ([`super::analysis::BufferFit::elo_spearman`]; none in analyses saved
    /// before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub buffer_spearman: Option<f64>,
    /// Not a target: the rank by true Elo of the rater's most probable team, for runs with a
    /// rater ([`super::CoevolutionConfig::has_rater`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rater_rank: Option<usize>,
}

impl SeedTargets {
    /// The targets of one analysed run.
    pub fn of(label: &str, analysis: &Analysis, history: &History) -> Self {
        let g = &history.generations;
        let last = &g[g.len().saturating_sub(LAST_GENERATIONS)..];
        let games = saturating_sum(last.iter().map(|s| s.games));
        let decisive = saturating_sum(last.iter().map(GenerationStats::decisive));
        let ranking = analysis.agent_ranking();
        Self {
            label: label.to_string(),
            generation: analysis.generation,
            decisive_share: decisive as f64 / games.max(1) as f64,
            best_elo: analysis.best_elo,
            fixed_not_beaten: analysis.best_trails.len(),
            beats_all_without_hard_attacker: analysis
                .best_trails
                .iter()
                .all(|t| t.contains(&HARD_ATTACKER)),
            most_probable_rank: analysis.rank_of(analysis.plain.most_probable_elo),
            spearman: analysis.plain.spearman,
            spearman_ceiling: analysis.reliability.as_ref().map(|r| r.ceiling()),
            balanced_share: analysis
                .plain
                .type_mass
                .get(1)
                .copied()
                .filter(|_| analysis.type_names.len() == 3),
            favourite_rank: ranking.as_ref().map(|r| r.favourite + 1),
            agent_spearman: ranking.map(|r| r.spearman).filter(|r| r.is_finite()),
            partner_spearman: analysis
                .partner_order()
                .map(|p| p.occurrence_spearman)
                .filter(|r| r.is_finite()),
            buffer_spearman: analysis.buffer_fit.as_ref().and_then(|f| f.elo_spearman),
            rater_rank: analysis
                .rater
                .as_ref()
                .map(|r| analysis.rank_of(r.most_probable_elo)),
        }
    }
}

/// `mean ± standard deviation` with `digits` decimals.
fn mean_spread(values: &[f64], digits: usize) -> String {
    let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
    format!("{mean:.digits$} ± {:.digits$}", std_dev(values))
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

/// The Markdown table: one column per run, then mean ± standard deviation, and the paper.
pub fn markdown(runs: &[SeedTargets]) -> String {
    let mut table = Table {
        runs,
        out: String::new(),
    };
    table.header();
    table.targets();
    table.diagnostics();
    table.out
}

/// A measure of a run, where it has one.
type Measure<'a> = &'a dyn Fn(&SeedTargets) -> Option<f64>;

/// The summary table being written: a row per measure, a column per run.
struct Table<'a> {
    runs: &'a [SeedTargets],
    out: String,
}

impl Table<'_> {
    fn header(&mut self) {
        let o = &mut self.out;
        let _ = write!(o, "| target | paper |");
        for r in self.runs {
            let _ = write!(o, " {} (gen {}) |", r.label, r.generation);
        }
        let _ = writeln!(o, " mean ± sd |");
        let _ = writeln!(o, "|---|---|{}---|", "---|".repeat(self.runs.len()));
    }

    fn row(&mut self, name: &str, paper: &str, (cells, summary): (Vec<String>, String)) {
        let cells = cells.join(" | ");
        let _ = writeln!(self.out, "| {name} | {paper} | {cells} | {summary} |");
    }

    /// A measured value per run, then mean ± sd.
    fn numeric(&self, f: Measure, digits: usize) -> (Vec<String>, String) {
        let cells = self
            .runs
            .iter()
            .map(|r| f(r).map_or("—".into(), |v| format!("{v:.digits$}")))
            .collect();
        let values: Vec<f64> = self.runs.iter().filter_map(f).collect();
        let summary = if values.is_empty() {
            "—".to_string()
        } else {
            mean_spread(&values, digits)
        };
        (cells, summary)
    }

    /// A yes / no (or a rank) per run, then how many runs meet the target.
    fn met(
        &self,
        cell: &dyn Fn(&SeedTargets) -> String,
        ok: &dyn Fn(&SeedTargets) -> bool,
    ) -> (Vec<String>, String) {
        let count = self.runs.iter().filter(|r| ok(r)).count();
        let cells = self.runs.iter().map(cell).collect();
        (cells, format!("{count} of {}", self.runs.len()))
    }

    /// The study's targets.
    fn targets(&mut self) {
        let decisive = self.numeric(&|r| Some(r.decisive_share), 3);
        let name = format!("decisive training games, last {LAST_GENERATIONS} generations (≥ 0.20)");
        self.row(&name, "—", decisive);
        let best = self.numeric(&|r| Some(r.best_elo), 0);
        self.row("best team's true Elo", "≈ 1017", best);
        let without_2 = self.met(&|r| yes(r.beats_all_without_hard_attacker).into(), &|r| {
            r.beats_all_without_hard_attacker
        });
        self.row("above every fixed team without agent 2", "yes", without_2);
        let all = self.met(&|r| yes(r.fixed_not_beaten == 0).into(), &|r| {
            r.fixed_not_beaten == 0
        });
        self.row("above every fixed team (stretch)", "no", all);
        let (ranks, within) = self.met(&|r| r.most_probable_rank.to_string(), &|r| {
            r.most_probable_rank <= 5
        });
        let name = "rank of BERTeam's most probable team by true Elo (≤ 5)";
        self.row(name, "1", (ranks, format!("{within} within 5")));
        let spearman = self.numeric(&|r| Some(r.spearman), 3);
        let name = "Spearman, occurrence against true Elo (≥ 0.5)";
        self.row(name, "correlated", spearman);
        if self.runs.iter().any(|r| r.spearman_ceiling.is_some()) {
            let ceiling = self.numeric(&|r| r.spearman_ceiling, 3);
            let name = "the ratings' ceiling on that correlation (their repeatability)";
            self.row(name, "—", ceiling);
        }
        let balanced = self.numeric(&|r| r.balanced_share, 3);
        self.row(
            "BERTeam's mass on Balanced teams (≥ 0.73)",
            "0.73",
            balanced,
        );
    }

    /// The measures that are not targets: the favourite agent's two where a run has its
    /// rank, the others where a run has them (summaries saved before a measure existed lack
    /// it).
    fn diagnostics(&mut self) {
        if self.runs.iter().any(|r| r.favourite_rank.is_some()) {
            let rank = self.numeric(&|r| r.favourite_rank.map(|k| k as f64), 0);
            let name =
                "not a target: rank of BERTeam's favourite agent by the mean Elo of its teams";
            self.row(name, "—", rank);
            let agents = self.numeric(&|r| r.agent_spearman, 3);
            let name = "not a target: Spearman over agents, BERTeam's share against that rating";
            self.row(name, "—", agents);
        }
        let later: [(&str, Measure, usize); 3] = [
            (
                "not a target: Spearman over the favourite agent's teams, occurrence against true Elo",
                &|r| r.partner_spearman,
                3,
            ),
            (
                "not a target: rank of the rater's most probable team by true Elo",
                &|r| r.rater_rank.map(|k| k as f64),
                0,
            ),
            (
                "not a target: Spearman, the buffer's team shares against true Elo",
                &|r| r.buffer_spearman,
                3,
            ),
        ];
        for (name, measure, digits) in later {
            if self.runs.iter().any(|r| measure(r).is_some()) {
                let cells = self.numeric(measure, digits);
                self.row(name, "—", cells);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed three-seed tables are what `markdown` makes of the committed targets.
    #[test]
    fn the_committed_summaries_are_rebuilt_from_their_targets() {
        let docs = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/coevolve/");
        for stem in [
            "capture/summary",
            "study/capture-pp1-summary",
            "study/wdqn-summary",
        ] {
            let json = std::fs::read(format!("{docs}{stem}.json")).unwrap();
            let runs: Vec<SeedTargets> = serde_json::from_slice(&json).unwrap();
            let table = std::fs::read_to_string(format!("{docs}{stem}.md")).unwrap();
            assert_eq!(markdown(&runs), table, "{stem}");
        }
    }

    #[test]
    fn a_run_without_team_types_shows_a_dash() {
        let run = |label: &str, balanced: Option<f64>| SeedTargets {
            label: label.into(),
            generation: 10,
            decisive_share: 0.5,
            best_elo: 1000.0,
            fixed_not_beaten: 0,
            beats_all_without_hard_attacker: true,
            most_probable_rank: 7,
            spearman: 0.25,
            spearman_ceiling: balanced.map(|_| 0.8),
            balanced_share: balanced,
            favourite_rank: balanced.map(|_| 3),
            agent_spearman: None,
            partner_spearman: None,
            buffer_spearman: balanced.map(|_| 0.4),
            rater_rank: None,
        };
        let table = markdown(&[run("a", Some(0.5)), run("b", None)]);
        assert!(table.contains("| 0.73 | 0.500 | — | 0.500 ± "), "{table}");
        assert!(table.contains("| 1 | 7 | 7 | 0 of 2 within 5 |"), "{table}");
        assert!(table.contains("| no | yes | yes | 2 of 2 |"), "{table}");
        assert!(
            table.contains("(their repeatability) | — | 0.800 | — | 0.800 ± "),
            "{table}"
        );
        assert!(
            table.contains("of its teams | — | 3 | — | 3 ± 0 |"),
            "{table}"
        );
        assert!(
            table.contains("against that rating | — | — | — | "),
            "{table}"
        );
        assert!(!table.contains("favourite agent's teams"), "{table}");
        assert!(
            table.contains("shares against true Elo | — | 0.400 | — | 0.400 ± "),
            "{table}"
        );
    }

    /// A committed analysis gives the favourite's rank and the agent-level Spearman its
    /// report states.
    #[test]
    fn the_targets_carry_the_favourite_agent_of_the_report() {
        let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/coevolve");
        let run = docs.join("capture/seed-1");
        let analysis: Analysis =
            serde_json::from_slice(&std::fs::read(run.join("results.json")).unwrap()).unwrap();
        let history: History =
            serde_json::from_slice(&std::fs::read(run.join("history.json")).unwrap()).unwrap();
        let targets = SeedTargets::of("seed-1", &analysis, &history);
        // figure2.md: "BERTeam's favourite, agent 44 (...), ranks 1 of 50 (1031)"; "... 0.528."
        assert_eq!(targets.favourite_rank, Some(1));
        assert!((targets.agent_spearman.unwrap() - 0.528).abs() < 5e-4);
    }
}
