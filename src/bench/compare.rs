//! `berteam bench compare`: one generation of Table 2's setup (4 islands × 15 PPO and DQN
//! agents, 16 games, every learning update, fitness, breeding) for coevolution and for
//! MAP-Elites (with its behaviour games every generation), and the team selectors' updates.

use anyhow::Result;
use berteam_experiments::comparison::{
    Algorithm, BreederKind, ComparisonConfig, ComparisonRun, SelectorKind,
};
use serde::Serialize;

use super::coevolve::{berteam_update_ms, peak_rss_mb};
use super::threads_label;

/// The figures, in milliseconds (medians).
#[derive(Debug, Serialize)]
pub struct CompareFigures {
    /// A generation of BERTeam + coevolution without the selector's update.
    coevolution_generation_ms: f64,
    /// Its games.
    coevolution_games_ms: f64,
    /// A generation of BERTeam + MAP-Elites (behaviour games every generation).
    map_elites_generation_ms: f64,
    /// Its behaviour games per generation (median).
    map_elites_behaviour_games: f64,
    /// Learning updates per generation of the coevolution run (PPO updates + DQN steps).
    updates: f64,
    /// One BERTeam update (512 samples in minibatches of 64, N = 60).
    berteam_update_ms: f64,
    /// One MCAA mainland update.
    mcaa_update_ms: f64,
    /// Generations measured after the warm-up.
    generations: usize,
    /// Warm-up generations.
    warmup: usize,
    /// Peak resident memory of the process (MB).
    peak_rss_mb: f64,
    /// Worker threads.
    threads: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Medians of (generation ms, games ms, selector-update ms, behaviour games, updates).
fn measure(algorithm: Algorithm, generations: usize, warmup: usize) -> Result<[f64; 5]> {
    let mut config = ComparisonConfig::new(algorithm);
    // Every generation measures behaviour (nothing is protected) and updates the selector.
    config.breeding.protect_new = 0;
    config.team_training.train_freq = 1;
    config.generations = warmup + generations.max(1);
    let mut run = ComparisonRun::new(config)?;
    let mut cols: [Vec<f64>; 5] = Default::default();
    for g in 0..warmup + generations.max(1) {
        let s = run.step_generation(&|| {})?;
        if g >= warmup {
            let row = [
                1000.0 * (s.seconds[0] + s.seconds[1]),
                1000.0 * s.seconds[0],
                1000.0 * s.seconds[2],
                s.behaviour_games as f64,
                s.updates as f64,
            ];
            for (c, v) in cols.iter_mut().zip(row) {
                c.push(v);
            }
        }
    }
    Ok(cols.map(median))
}

/// Measures and prints.
pub fn run(json: bool, generations: usize, warmup: usize) -> Result<()> {
    let algorithm = |selector, breeder| Algorithm { selector, breeder };
    let coevo = measure(
        algorithm(SelectorKind::Berteam, BreederKind::Fitness),
        generations,
        warmup,
    )?;
    let elites = measure(
        algorithm(SelectorKind::Berteam, BreederKind::NicheProtected),
        generations,
        warmup,
    )?;
    let mcaa = measure(algorithm(SelectorKind::Mcaa, BreederKind::Fitness), 3, 0)?;
    // The runs' own BERTeam updates have little to learn from early on (few wins); this is
    // one on a full buffer.
    let base = ComparisonConfig::new(Algorithm::TABLE2[0]);
    let t = &base.team_training;
    let berteam_update = berteam_update_ms(&base.model, t.batch_size, t.minibatch)?;
    let f = CompareFigures {
        coevolution_generation_ms: coevo[0],
        coevolution_games_ms: coevo[1],
        map_elites_generation_ms: elites[0],
        map_elites_behaviour_games: elites[3],
        updates: coevo[4],
        berteam_update_ms: berteam_update,
        mcaa_update_ms: mcaa[2],
        generations,
        warmup,
        peak_rss_mb: peak_rss_mb(),
        threads: rayon::current_num_threads(),
    };
    if json {
        println!("{}", serde_json::to_string(&f)?);
        return Ok(());
    }
    println!(
        "Table 2 setup, 4 islands x 15 (PPO and DQN), 16 games per generation (median of {generations} after {warmup} warm-up, {}):",
        threads_label(f.threads)
    );
    println!(
        "  coevolution generation (games, learning, Elo, breeding): {:8.1} ms (games {:.1} ms, {:.0} updates)",
        f.coevolution_generation_ms, f.coevolution_games_ms, f.updates
    );
    println!(
        "  MAP-Elites generation (+ {:.0} behaviour games):           {:8.1} ms",
        f.map_elites_behaviour_games, f.map_elites_generation_ms
    );
    println!(
        "  BERTeam update, 512 samples in minibatches of 64, N = 60: {:8.1} ms",
        f.berteam_update_ms
    );
    println!(
        "  MCAA mainland update:                                     {:8.4} ms",
        f.mcaa_update_ms
    );
    println!(
        "  peak memory:                                              {:8.0} MB",
        f.peak_rss_mb
    );
    Ok(())
}
