//! Table 2: the algorithm Elo of each algorithm (per seed, and mean and spread over seeds) with
//! its timings, beside the paper's.

use serde::{Deserialize, Serialize};

use super::algorithm_elo::AlgorithmElo;
use super::config::Algorithm;
use super::run::ComparisonStats;
use crate::stats::std_dev;

/// Mean seconds per generation (games, learning, breeding; not the selector's update) and
/// per team-selector update of one run's history (`train_freq` generations apart).
pub fn timings(history: &[ComparisonStats], train_freq: usize) -> (f64, f64) {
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
    (per_generation, per_update)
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
    /// Standard deviation over seeds (0 for one seed).
    pub elo_sd: f64,
    /// Mean seconds per generation, over seeds.
    pub seconds_per_generation: f64,
    /// Mean seconds per team-selector update, over seeds.
    pub seconds_per_update: f64,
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
}

/// Builds the table from each seed's evaluation and each (seed, algorithm)'s timings.
pub fn table2(
    algorithms: &[Algorithm],
    generations: usize,
    seeds: &[u64],
    evaluations: Vec<AlgorithmElo>,
    timings: &[Vec<(f64, f64)>],
) -> Table2 {
    let rows = algorithms
        .iter()
        .enumerate()
        .map(|(a, algorithm)| {
            let elo: Vec<f64> = evaluations.iter().map(|e| e.elo[a]).collect();
            let interval = evaluations.iter().map(|e| e.interval[a]).collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            let gen: Vec<f64> = timings.iter().map(|t| t[a].0).collect();
            let upd: Vec<f64> = timings.iter().map(|t| t[a].1).collect();
            Row {
                algorithm: *algorithm,
                name: algorithm.name(),
                elo_mean: mean(&elo),
                elo_sd: if elo.len() > 1 { std_dev(&elo) } else { 0.0 },
                elo,
                interval,
                seconds_per_generation: mean(&gen),
                seconds_per_update: mean(&upd),
                paper: algorithm.paper(),
            }
        })
        .collect();
    Table2 {
        generations,
        seeds: seeds.to_vec(),
        rows,
        evaluations,
    }
}

/// The table as Markdown.
pub fn markdown(t: &Table2) -> String {
    let mut s = format!(
        "# Table 2: algorithm Elo after {} generations (seeds {:?})\n\n",
        t.generations, t.seeds
    );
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
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timings_split_generations_from_updates() {
        let g = |generation, seconds| ComparisonStats {
            generation,
            seconds,
            ..ComparisonStats::default()
        };
        let h = [
            g(0, [1.0, 2.0, 0.0]),
            g(1, [1.0, 1.0, 5.0]),
            g(2, [0.0, 1.0, 0.0]),
        ];
        let (gen, upd) = timings(&h, 2);
        assert!((gen - 2.0).abs() < 1e-12);
        assert!((upd - 5.0).abs() < 1e-12);
    }
}
