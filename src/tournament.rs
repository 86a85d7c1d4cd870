//! `berteam tournament`: a round robin between every team of a pool.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Result};
use berteam_arena::{
    round_robin_games, summarize, FixedRoster, Roster, Seed, TeamSummary, Tournament,
};
use indicatif::{ProgressBar, ProgressStyle};

use crate::teams::{load_config, parse_agents};
use crate::GameArgs;
use berteam_io::write_atomic;

/// The most threads `--threads` may ask for.
pub const MAX_THREADS: usize = 1024;

/// Sets the size of rayon's global pool (once per process).
pub fn set_threads(threads: Option<usize>) -> Result<()> {
    if let Some(t) = threads {
        if !(1..=MAX_THREADS).contains(&t) {
            bail!("--threads {t}: expected a thread count from 1 to {MAX_THREADS}");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()?;
    }
    Ok(())
}

/// A progress bar on stderr for `len` items.
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({per_sec}, eta {eta})")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// Runs the tournament, writes the JSON lines and prints the summary table.
pub fn run(
    pool: &str,
    samples: usize,
    jsonl: Option<&Path>,
    threads: Option<usize>,
    game: &GameArgs,
) -> Result<()> {
    if samples == 0 {
        bail!("--samples must be at least 1");
    }
    set_threads(threads)?;
    let cfg = load_config(game.config.as_deref())?;
    let mut agents = parse_agents(pool, "--pool")?;
    agents.sort();
    agents.dedup();
    let roster = FixedRoster(agents);
    round_robin_games(roster.len(), cfg.team_size, samples).map_err(anyhow::Error::msg)?;
    let t = Tournament::round_robin(roster.len(), samples, Seed(game.seed), cfg);
    let bar = progress(t.num_games() as u64, "games");
    let start = std::time::Instant::now();
    let records = t.run(&roster, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    if let Some(path) = jsonl {
        let mut text = String::new();
        for r in &records {
            writeln!(text, "{}", serde_json::to_string(r)?)?;
        }
        write_atomic(path, text.as_bytes())?;
    }
    let mut summary = summarize(&t, &roster, &records)?;
    summary.sort_by(|a, b| b.elo.total_cmp(&a.elo));
    println!(
        "{} games in {:.2} s ({:.0} games/s), seed {}",
        records.len(),
        secs,
        records.len() as f64 / secs,
        game.seed
    );
    print_table(&summary);
    if let Some(path) = jsonl {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// The teams as a table, in the order given: rank, members, wins, ties, losses and Elo.
fn print_table(summary: &[TeamSummary]) {
    let names: Vec<String> = summary
        .iter()
        .map(|s| {
            let members: Vec<String> = s
                .team
                .iter()
                .map(|&i| format!("{} {}", i, mctf::FixedAgent::ALL[i].label()))
                .collect();
            members.join(" + ")
        })
        .collect();
    // The team column fits the longest name (teams of any size).
    let width = names
        .iter()
        .map(|n| n.chars().count())
        .max()
        .unwrap_or(0)
        .max(24);
    println!(
        "{:>4}  {:<width$} {:>5} {:>5} {:>5}  {:>7}",
        "rank", "team", "wins", "ties", "losses", "elo"
    );
    for (rank, (s, name)) in summary.iter().zip(&names).enumerate() {
        println!(
            "{:>4}  {:<width$} {:>5} {:>5} {:>5}  {:>7.1}",
            rank + 1,
            name,
            s.wins,
            s.ties,
            s.losses,
            s.elo
        );
    }
}
