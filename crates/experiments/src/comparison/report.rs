//! Table 2: the algorithm Elo of each algorithm (per seed, and mean and spread over seeds) with
//! its timings, beside the paper's.

use berteam_dqn::DqnTraining;
use serde::{Deserialize, Serialize};

use super::algorithm_elo::{AlgorithmElo, Opponent};
use super::config::{Algorithm, ComparisonConfig, IslandConfig};
use super::run::ComparisonStats;
use super::ComparisonError;
use crate::population::fixed_teams::record_index;
use crate::stats::std_dev;

/// Generations per bucket of [`RunSummary::decisive`].
pub const DECISIVE_BUCKET: usize = 1000;

/// What one run's history says beside the table: its timings and its decisive training games.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Mean seconds per generation: games, learning, breeding; not the selector's update.
    pub seconds_per_generation: f64,
    /// Mean seconds per team-selector update (`train_freq` generations apart).
    pub seconds_per_update: f64,
    /// Decisive (not tied) training games per [`DECISIVE_BUCKET`] generations.
    pub decisive: Vec<usize>,
}

/// The [`RunSummary`] of one run's history.
pub fn summarize(history: &[ComparisonStats], train_freq: usize) -> RunSummary {
    let n = history.len().max(1) as f64;
    let per_generation = history
        .iter()
        .map(|g| g.seconds[0] + g.seconds[1])
        .sum::<f64>()
        / n;
    let updates: Vec<f64> = history
        .iter()
        .filter(|g| (g.generation + 1) % train_freq.max(1) == 0)
        .map(|g| g.seconds[2])
        .collect();
    let per_update = updates.iter().sum::<f64>() / updates.len().max(1) as f64;
    let decisive = history
        .chunks(DECISIVE_BUCKET)
        .map(|c| c.iter().map(|g| g.games - g.ties).sum())
        .collect();
    RunSummary {
        seconds_per_generation: per_generation,
        seconds_per_update: per_update,
        decisive,
    }
}

/// One algorithm's row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The algorithm.
    pub algorithm: Algorithm,
    /// Its name.
    pub name: String,
    /// `A[Elo]` per seed.
    pub elo: Vec<f64>,
    /// The 95 % bootstrap interval per seed.
    pub interval: Vec<[f64; 2]>,
    /// Mean `A[Elo]` over seeds.
    pub elo_mean: f64,
    /// Population standard deviation over seeds (0 for one seed).
    pub elo_sd: f64,
    /// Mean seconds per generation, over seeds.
    pub seconds_per_generation: f64,
    /// Mean seconds per team-selector update, over seeds.
    pub seconds_per_update: f64,
    /// Decisive training games per 1,000 generations, per seed (empty in results written
    /// before it was recorded).
    #[serde(default)]
    pub decisive: Vec<Vec<usize>>,
    /// The paper's `A[Elo]`, seconds per epoch and per update, if it reports this algorithm.
    pub paper: Option<(f64, f64, f64)>,
}

/// The whole table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table2 {
    /// Generations each run had when evaluated.
    pub generations: usize,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// One row per algorithm.
    pub rows: Vec<Row>,
    /// Each seed's evaluation.
    pub evaluations: Vec<AlgorithmElo>,
    /// How the DQN islands learned; written to `results.json` only when it is not the default
    /// (files from before it was recorded are SB3-DQN tables).
    #[serde(default, skip_serializing_if = "is_sb3")]
    pub dqn_training: DqnTraining,
    /// The game, when it is not the research's (`None`: the research's 2v2 game; files from
    /// before it was recorded are of that game).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub game: Option<mctf::CtfConfig>,
    /// The islands, when they are not the research's four (`None`: those).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub islands: Option<Vec<IslandConfig>>,
}

impl Table2 {
    /// The table with `config`'s game and islands recorded where they differ from the
    /// research's, so that tables of other setups never merge with it.
    pub fn with_setup(mut self, config: &ComparisonConfig) -> Self {
        let research = ComparisonConfig::new(config.algorithm);
        self.game = (config.game != research.game).then(|| config.game.clone());
        self.islands = (config.islands != research.islands).then(|| config.islands.clone());
        self
    }
}

fn is_sb3(training: &DqnTraining) -> bool {
    *training == DqnTraining::Sb3
}

/// Builds the table from each seed's evaluation and each (seed, algorithm)'s run summary;
/// `dqn_training` is how the runs' DQN islands learned.
pub fn table2(
    algorithms: &[Algorithm],
    generations: usize,
    seeds: &[u64],
    evaluations: Vec<AlgorithmElo>,
    summaries: &[Vec<RunSummary>],
    dqn_training: DqnTraining,
) -> Table2 {
    let rows = algorithms
        .iter()
        .enumerate()
        .map(|(a, algorithm)| {
            let elo: Vec<f64> = evaluations.iter().map(|e| e.elo[a]).collect();
            let interval = evaluations.iter().map(|e| e.interval[a]).collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            let gen: Vec<f64> = summaries
                .iter()
                .map(|t| t[a].seconds_per_generation)
                .collect();
            let upd: Vec<f64> = summaries.iter().map(|t| t[a].seconds_per_update).collect();
            Row {
                algorithm: *algorithm,
                name: algorithm.name(),
                elo_mean: mean(&elo),
                elo_sd: if elo.len() > 1 { std_dev(&elo) } else { 0.0 },
                elo,
                interval,
                seconds_per_generation: mean(&gen),
                seconds_per_update: mean(&upd),
                decisive: summaries.iter().map(|t| t[a].decisive.clone()).collect(),
                paper: algorithm.paper(),
            }
        })
        .collect();
    Table2 {
        generations,
        seeds: seeds.to_vec(),
        rows,
        evaluations,
        dqn_training,
        game: None,
        islands: None,
    }
}

/// Several tables of the same algorithms at the same generation, each of its own seeds, as
/// one: every seed keeps its evaluation and decisive games, and the seconds are averaged over
/// every seed (a part's figures are already its seeds' mean, so each counts once per seed).
/// This is how seeds trained and evaluated on different machines, or sittings, make one table.
pub fn merge(parts: &[Table2]) -> Result<Table2, ComparisonError> {
    let first = parts
        .first()
        .ok_or_else(|| ComparisonError::Config("no table to merge".into()))?;
    let algorithms: Vec<Algorithm> = first.rows.iter().map(|r| r.algorithm).collect();
    let (mut seeds, mut evaluations, mut summaries) = (Vec::new(), Vec::new(), Vec::new());
    for (i, t) in parts.iter().enumerate() {
        check_part(t, i, &algorithms, first)?;
        for (s, (seed, evaluation)) in t.seeds.iter().zip(&t.evaluations).enumerate() {
            if seeds.contains(seed) {
                return Err(ComparisonError::Config(format!(
                    "table {}: seed {seed} is already in an earlier table",
                    i + 1
                )));
            }
            seeds.push(*seed);
            evaluations.push(evaluation.clone());
            let summary = |r: &Row| RunSummary {
                seconds_per_generation: r.seconds_per_generation,
                seconds_per_update: r.seconds_per_update,
                decisive: r.decisive.get(s).cloned().unwrap_or_default(),
            };
            summaries.push(t.rows.iter().map(summary).collect::<Vec<_>>());
        }
    }
    Ok(Table2 {
        game: first.game.clone(),
        islands: first.islands.clone(),
        ..table2(
            &algorithms,
            first.generations,
            &seeds,
            evaluations,
            &summaries,
            first.dqn_training,
        )
    })
}

/// That table `i` (counted from 0) of a merge has `algorithms` in order, at the `first`
/// table's generations and DQN training, and one evaluation of every algorithm per seed.
fn check_part(
    t: &Table2,
    i: usize,
    algorithms: &[Algorithm],
    first: &Table2,
) -> Result<(), ComparisonError> {
    let generations = first.generations;
    let fail = |what: String| Err(ComparisonError::Config(format!("table {}: {what}", i + 1)));
    if !t
        .rows
        .iter()
        .map(|r| r.algorithm)
        .eq(algorithms.iter().copied())
    {
        return fail("its algorithms differ from the first table's (names and order)".into());
    }
    if t.generations != generations {
        return fail(format!(
            "evaluated at {} generations, the first table at {generations}",
            t.generations
        ));
    }
    if t.dqn_training != first.dqn_training {
        return fail(format!(
            "its DQN islands learned the {} way, the first table's the {} way \
             (`--dqn-training`); such tables do not merge",
            t.dqn_training.slug(),
            first.dqn_training.slug()
        ));
    }
    if (&t.game, &t.islands) != (&first.game, &first.islands) {
        return fail(
            "its game or islands differ from the first table's; such tables do not merge (a \
             table written before 2026-12-20 records neither and counts as the research's)"
                .into(),
        );
    }
    if t.seeds.is_empty() || t.evaluations.len() != t.seeds.len() {
        return fail(format!(
            "{} seeds but {} evaluations",
            t.seeds.len(),
            t.evaluations.len()
        ));
    }
    let n = algorithms.len();
    if t.evaluations
        .iter()
        .any(|e| e.elo.len() != n || e.interval.len() != n)
    {
        return fail(format!("an evaluation does not rate all {n} algorithms"));
    }
    Ok(())
}

/// The table as Markdown.
pub fn markdown(t: &Table2) -> String {
    let mut s = format!(
        "# Table 2: algorithm Elo after {} generations (seeds {:?})\n\n",
        t.generations, t.seeds
    );
    if t.dqn_training != DqnTraining::Sb3 {
        s += &format!(
            "DQN islands: `--dqn-training {}`.\n\n",
            t.dqn_training.slug()
        );
    }
    s += "A[Elo]: classic Elo, 1000 = the average fixed-policy team; the interval is the 95 % \
          bootstrap interval of one seed (the mean of the seeds' bounds for several), ± the \
          spread over seeds. Seconds: per generation without the team selector's update, and \
          per update.\n\n";
    s += "| algorithm | A[Elo] | 95 % interval | paper | s / generation | paper | s / update | paper |\n";
    s += "|---|---|---|---|---|---|---|---|\n";
    for r in &t.rows {
        let n = r.interval.len().max(1) as f64;
        let lo = r.interval.iter().map(|i| i[0]).sum::<f64>() / n;
        let hi = r.interval.iter().map(|i| i[1]).sum::<f64>() / n;
        let elo = if r.elo.len() > 1 {
            format!("{:.0} ± {:.0}", r.elo_mean, r.elo_sd)
        } else {
            format!("{:.0}", r.elo_mean)
        };
        let (pe, pg, pu) = match r.paper {
            Some((e, g, u)) => (
                format!("{e:.0}"),
                format!("{g:.0}"),
                if u > 0.0 {
                    format!("{u:.0}")
                } else {
                    "≈0".into()
                },
            ),
            None => ("–".into(), "–".into(), "–".into()),
        };
        s += &format!(
            "| {} | {elo} | [{lo:.0}, {hi:.0}] | {pe} | {:.3} | {pg} | {:.4} | {pu} |\n",
            r.name, r.seconds_per_generation, r.seconds_per_update
        );
    }
    s += &beside_the_table(t);
    s
}

/// What the table does not show: decisive training games, the record against the fixed
/// teams, and which islands' agents the evaluation teams came from (sections whose data an
/// older results file lacks are left out).
fn beside_the_table(t: &Table2) -> String {
    per_seed_section(t) + &decisive_section(t) + &fixed_record_section(t) + &islands_section(t)
}

/// Each seed's A[Elo] with its own 95 % interval, beside the mean and spread (only with
/// several seeds: one seed's are the main table's).
fn per_seed_section(t: &Table2) -> String {
    if t.seeds.len() < 2 {
        return String::new();
    }
    let mut s = String::from("\n## A[Elo] per seed (95 % interval)\n\n| algorithm |");
    for seed in &t.seeds {
        s += &format!(" seed {seed} |");
    }
    s += " mean ± spread | paper |\n|---|";
    s += &"---|".repeat(t.seeds.len() + 2);
    s += "\n";
    for r in &t.rows {
        let cells: Vec<String> = r
            .elo
            .iter()
            .zip(&r.interval)
            .map(|(e, [lo, hi])| format!("{e:.0} [{lo:.0}, {hi:.0}]"))
            .collect();
        let paper = r
            .paper
            .map_or_else(|| "–".into(), |(e, _, _)| format!("{e:.0}"));
        s += &format!(
            "| {} | {} | {:.0} ± {:.0} | {paper} |\n",
            r.name,
            cells.join(" | "),
            r.elo_mean,
            r.elo_sd
        );
    }
    s
}

/// Decisive training games per [`DECISIVE_BUCKET`] generations, per seed and algorithm.
fn decisive_section(t: &Table2) -> String {
    if t.rows.iter().all(|r| r.decisive.iter().all(Vec::is_empty)) {
        return String::new();
    }
    let mut s =
        format!("\n## Decisive training games per {DECISIVE_BUCKET} generations\n\n| algorithm |");
    for seed in &t.seeds {
        s += &format!(" seed {seed} |");
    }
    s += &format!("\n|---|{}\n", "---|".repeat(t.seeds.len()));
    for r in &t.rows {
        let cells: Vec<String> = r.decisive.iter().map(|d| join(d)).collect();
        s += &format!("| {} | {} |\n", r.name, cells.join(" | "));
    }
    s
}

/// Each algorithm's won / tied / lost against the fixed teams, over every seed.
fn fixed_record_section(t: &Table2) -> String {
    let mut s = String::from(
        "\n## Against the fixed teams (every seed)\n\n| algorithm | won | tied | lost |\n|---|---|---|---|\n",
    );
    for (a, r) in t.rows.iter().enumerate() {
        let mut record = [0usize; 3];
        let matchups = t.evaluations.iter().flat_map(|e| &e.matchups);
        for m in
            matchups.filter(|m| m.algorithm == a && matches!(m.opponent, Opponent::Fixed { .. }))
        {
            m.scores
                .iter()
                .for_each(|&score| record[record_index(score)] += 1);
        }
        let [won, tied, lost] = record;
        s += &format!("| {} | {won} | {tied} | {lost} |\n", r.name);
    }
    s
}

/// Each island's share of the members of every evaluation team and of the winning ones, per
/// algorithm over every seed.
fn islands_section(t: &Table2) -> String {
    let Some(labels) = t
        .evaluations
        .first()
        .and_then(|e| e.islands.first())
        .map(|i| &i.labels)
    else {
        return String::new();
    };
    let mut s = String::from(
        "\n## Islands in the evaluation teams: share of members in every game / in won games\n\n| algorithm |",
    );
    for l in labels {
        s += &format!(" {l} |");
    }
    s += &format!("\n|---|{}\n", "---|".repeat(labels.len()));
    for (a, r) in t.rows.iter().enumerate() {
        let (mut played, mut won) = (vec![0usize; labels.len()], vec![0usize; labels.len()]);
        for u in t.evaluations.iter().filter_map(|e| e.islands.get(a)) {
            played.iter_mut().zip(&u.played).for_each(|(p, x)| *p += x);
            won.iter_mut().zip(&u.won).for_each(|(w, x)| *w += x);
        }
        let percent = |counts: &[usize], i: usize| {
            100.0 * counts[i] as f64 / counts.iter().sum::<usize>().max(1) as f64
        };
        let cells: Vec<String> = (0..labels.len())
            .map(|i| format!("{:.0} % / {:.0} %", percent(&played, i), percent(&won, i)))
            .collect();
        s += &format!("| {} | {} |\n", r.name, cells.join(" | "));
    }
    s
}

fn join(values: &[usize]) -> String {
    values
        .iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comparison::algorithm_elo::IslandUse;

    #[test]
    fn summaries_split_generations_from_updates_and_count_decisive_games() {
        let g = |generation, seconds| ComparisonStats {
            generation,
            seconds,
            games: 16,
            ties: 16 - generation,
            ..ComparisonStats::default()
        };
        let h = [
            g(0, [1.0, 2.0, 0.0]),
            g(1, [1.0, 1.0, 5.0]),
            g(2, [0.0, 1.0, 0.0]),
        ];
        let r = summarize(&h, 2);
        assert!((r.seconds_per_generation - 2.0).abs() < 1e-12);
        assert!((r.seconds_per_update - 5.0).abs() < 1e-12);
        assert_eq!(
            r.decisive,
            [3],
            "0 + 1 + 2 decisive games in the first thousand"
        );
    }

    /// The 2,000-generation table once committed (kept in `testdata/`) predates the
    /// decisive-game and island records: its report has the fixed teams' record and leaves
    /// the other two sections out.
    #[test]
    fn an_older_results_file_reports_what_it_has() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/src/comparison/testdata/results-2000-generations.json"
        );
        let t: Table2 = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        let text = markdown(&t);
        assert!(text.contains("## Against the fixed teams"), "{text}");
        assert!(
            !text.contains("## Decisive") && !text.contains("## Islands"),
            "{text}"
        );
        // 50 games against each of the 28 fixed teams per algorithm, one seed.
        let row = text
            .lines()
            .find(|l| l.starts_with("| BERTeam + coevolution | ") && l.split('|').count() == 6);
        let cells: Vec<usize> = row
            .unwrap()
            .split('|')
            .skip(2)
            .take(3)
            .map(|c| c.trim().parse().unwrap())
            .collect();
        assert_eq!(cells.iter().sum::<usize>(), 50 * 28);
    }

    #[test]
    fn several_seeds_get_each_seeds_elo_and_interval_beside_the_mean() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../docs/compare/seed-0/results.json"
        );
        let one: Table2 = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        assert!(
            !markdown(&one).contains("## A[Elo] per seed"),
            "one seed: the main table says it"
        );
        let algorithms: Vec<Algorithm> = one.rows.iter().map(|r| r.algorithm).collect();
        let mut second = one.evaluations[0].clone();
        second.elo.iter_mut().for_each(|e| *e += 20.0);
        second
            .interval
            .iter_mut()
            .for_each(|i| *i = [i[0] + 20.0, i[1] + 20.0]);
        let summary = RunSummary {
            seconds_per_generation: 1.0,
            seconds_per_update: 0.5,
            decisive: Vec::new(),
        };
        let summaries = vec![vec![summary; algorithms.len()]; 2];
        let first = &one.evaluations[0];
        let t = table2(
            &algorithms,
            one.generations,
            &[0, 1],
            vec![first.clone(), second],
            &summaries,
            DqnTraining::Sb3,
        );
        let text = markdown(&t);
        let (e, [lo, hi]) = (first.elo[0], first.interval[0]);
        let row = format!(
            "| BERTeam + coevolution | {e:.0} [{lo:.0}, {hi:.0}] | {:.0} [{:.0}, {:.0}] | {:.0} ± 10 | 919 |",
            e + 20.0,
            lo + 20.0,
            hi + 20.0,
            e + 10.0
        );
        assert!(text.contains(&row), "{row}\n{text}");
    }

    /// Seed 0's committed table and a copy of it as another seed, its ratings moved by
    /// `shift`, its seconds by `seconds`.
    fn seed_zero_and(seed: u64, shift: f64, seconds: f64) -> (Table2, Table2) {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../docs/compare/seed-0/results.json"
        );
        let zero: Table2 = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        let mut other = zero.clone();
        other.seeds = vec![seed];
        let e = &mut other.evaluations[0];
        e.elo.iter_mut().for_each(|x| *x += shift);
        e.interval
            .iter_mut()
            .for_each(|i| *i = [i[0] + shift, i[1] + shift]);
        for r in &mut other.rows {
            r.elo = vec![r.elo[0] + shift];
            r.elo_mean += shift;
            r.seconds_per_generation = seconds;
            r.decisive = vec![vec![7, 8]];
        }
        (zero, other)
    }

    #[test]
    fn merged_seeds_make_the_table_of_all_of_them() {
        let (zero, one) = seed_zero_and(1, 20.0, 3.0);
        let (_, two) = seed_zero_and(2, -20.0, 6.0);
        let t = merge(&[zero.clone(), one.clone(), two.clone()]).unwrap();
        assert_eq!(t.seeds, [0, 1, 2]);
        assert_eq!(t.evaluations.len(), 3);
        let (z, r) = (&zero.rows[0], &t.rows[0]);
        assert_eq!(r.elo, [z.elo[0], z.elo[0] + 20.0, z.elo[0] - 20.0]);
        assert!((r.elo_mean - z.elo[0]).abs() < 1e-9);
        // The population standard deviation of {e, e + 20, e − 20}.
        assert!(
            (r.elo_sd - (800.0f64 / 3.0).sqrt()).abs() < 1e-9,
            "{}",
            r.elo_sd
        );
        let seconds = (z.seconds_per_generation + 3.0 + 6.0) / 3.0;
        assert!((r.seconds_per_generation - seconds).abs() < 1e-9);
        assert_eq!(r.decisive[1], [7, 8]);
        assert_eq!(r.decisive[0], z.decisive[0]);
        // A merged table merges again as its seeds would: each counts once.
        let nested = merge(&[merge(&[zero, one]).unwrap(), two]).unwrap();
        assert_eq!(nested.seeds, t.seeds);
        assert!((nested.rows[0].seconds_per_generation - seconds).abs() < 1e-9);
        assert!(markdown(&t).contains("## A[Elo] per seed"));
    }

    #[test]
    fn tables_that_do_not_belong_together_are_refused_by_name() {
        let (zero, one) = seed_zero_and(1, 0.0, 1.0);
        let message = |parts: &[Table2]| merge(parts).unwrap_err().to_string();
        assert!(message(&[]).contains("no table"));
        let e = message(&[zero.clone(), zero.clone()]);
        assert!(e.contains("table 2") && e.contains("seed 0"), "{e}");
        let mut later = one.clone();
        later.generations = 2000;
        let e = message(&[zero.clone(), later]);
        assert!(e.contains("2000 generations"), "{e}");
        let mut fewer = one.clone();
        fewer.rows.pop();
        assert!(message(&[zero.clone(), fewer]).contains("algorithms differ"));
        let mut short = one.clone();
        short.evaluations[0].elo.pop();
        assert!(message(&[zero.clone(), short]).contains("does not rate all 4"));
        let mut unevaluated = one.clone();
        unevaluated.evaluations.clear();
        assert!(message(&[zero.clone(), unevaluated]).contains("1 seeds but 0 evaluations"));
        // A research-DQN table does not join an SB3-DQN one, in either order.
        let research = Table2 {
            dqn_training: DqnTraining::Research,
            ..one
        };
        let e = message(&[zero.clone(), research.clone()]);
        assert!(
            e.contains("the research way") && e.contains("the sb3 way"),
            "{e}"
        );
        assert!(message(&[research, zero]).contains("table 2: its DQN islands learned the sb3"));
    }

    #[test]
    fn the_dqn_training_is_recorded_only_where_it_is_the_research_one() {
        let (zero, one) = seed_zero_and(1, 0.0, 1.0);
        let json = serde_json::to_string(&zero).unwrap();
        assert!(
            !json.contains("dqn_training"),
            "SB3 tables keep their old files"
        );
        assert!(!markdown(&zero).contains("--dqn-training"));
        let parts: Vec<Table2> = [zero, one]
            .into_iter()
            .map(|t| Table2 {
                dqn_training: DqnTraining::Research,
                ..t
            })
            .collect();
        let merged = merge(&parts).unwrap();
        assert_eq!(merged.dqn_training, DqnTraining::Research);
        assert!(markdown(&merged).contains("DQN islands: `--dqn-training research`."));
        let back: Table2 = serde_json::from_str(&serde_json::to_string(&merged).unwrap()).unwrap();
        assert_eq!(back, merged);
    }

    #[test]
    fn tables_of_other_games_or_islands_record_them_and_do_not_merge() {
        let (zero, one) = seed_zero_and(1, 0.0, 1.0);
        let research = ComparisonConfig::new(zero.rows[0].algorithm);
        let same = zero.clone().with_setup(&research);
        assert_eq!((&same.game, &same.islands), (&None, &None));
        assert!(!serde_json::to_string(&same).unwrap().contains("\"game\""));
        let mut three = research.clone();
        three.game.team_size = 3;
        let other = one.with_setup(&three);
        assert_eq!(other.game.as_ref().map(|g| g.team_size), Some(3));
        let err = merge(&[same, other.clone()]).unwrap_err().to_string();
        assert!(err.contains("game or islands differ"), "{err}");
        let back: Table2 = serde_json::from_str(&serde_json::to_string(&other).unwrap()).unwrap();
        assert_eq!(back, other);
    }

    #[test]
    fn decisive_games_and_islands_are_reported_per_seed_and_algorithm() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../docs/compare/seed-0/results.json"
        );
        let mut t: Table2 = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        t.rows
            .iter_mut()
            .for_each(|r| r.decisive = vec![vec![12, 345]]);
        t.evaluations[0].islands = (0..t.rows.len())
            .map(|_| IslandUse {
                labels: vec!["PPO[64,64]".into(), "DQN[64,64]".into()],
                played: vec![30, 10],
                won: vec![1, 3],
            })
            .collect();
        let text = markdown(&t);
        assert!(
            text.contains("| BERTeam + coevolution | 12, 345 |"),
            "{text}"
        );
        assert!(text.contains("| PPO[64,64] | DQN[64,64] |"), "{text}");
        assert!(
            text.contains("| MCAA + MAP-Elites | 75 % / 25 % | 25 % / 75 % |"),
            "{text}"
        );
    }
}
