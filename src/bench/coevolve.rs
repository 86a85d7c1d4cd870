//! `berteam bench coevolve`: one generation of the default coevolution (50 PPO agents, 25
//! games, every PPO update, Elo, buffer pushes, breeding) and BERTeam's update, separately.

use anyhow::Result;
use berteam_experiments::coevolution::{CoevolutionConfig, CoevolutionRun};
use berteam_selector::{BerteamConfig, BerteamSelector, BufferConfig, SelectorRng, TrainConfig};
use burn::prelude::Device;
use rand::{Rng, SeedableRng};
use serde::Serialize;

use super::{median_ms, threads_label};

/// The figures, in milliseconds (medians).
#[derive(Debug, Serialize)]
pub struct CoevolveFigures {
    /// A whole generation without BERTeam's update.
    generation_ms: f64,
    /// Its games.
    games_ms: f64,
    /// Its PPO updates, Elo, buffer pushes and breeding.
    agents_ms: f64,
    /// Learning updates per generation (median): PPO updates and DQN gradient steps.
    ppo_updates: f64,
    /// One BERTeam update: 512 samples in minibatches of 64, N = 50.
    berteam_update_ms: f64,
    /// Generations measured (after the warm-up).
    generations: usize,
    /// Warm-up generations.
    warmup: usize,
    /// Peak resident memory of the process (MB).
    peak_rss_mb: f64,
    /// Worker threads.
    threads: usize,
    /// The game's flag keepout (5: capture, 15: recorded).
    flag_keepout: f64,
    /// The shaping weight (1: capture, 0: recorded) and its potential (`own` or `team`).
    shaping: (f32, String),
    /// DQN agents among the 50.
    dqn_agents: usize,
    /// PPO agents shaped to defend (`coevolve --defence-agents`).
    defence_agents: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Peak resident set size in MB (Linux; 0 elsewhere).
pub fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// One BERTeam update (median of 5) of the network `model` on a full buffer of random
/// winning pairs.
pub fn berteam_update_ms(model: &BerteamConfig, batch: usize, minibatch: usize) -> Result<f64> {
    let mut sel = BerteamSelector::new(
        model.clone(),
        TrainConfig::default(),
        BufferConfig::default(),
        &Device::flex(),
        0,
    )?;
    let mut rng = SelectorRng::seed_from_u64(1);
    let n = model.num_agents;
    for _ in 0..5000 {
        sel.record(
            vec![rng.random_range(0..n), rng.random_range(0..n)],
            1.0,
            1.0,
        )?;
    }
    median_ms(5, || {
        sel.update(batch, minibatch, &mut rng)?;
        Ok(())
    })
}

/// Measures and prints: a generation of `config` (a preset's) with `dqn_agents` of its
/// learners DQN.
pub fn run(
    json: bool,
    generations: usize,
    warmup: usize,
    mut config: CoevolutionConfig,
    dqn_agents: usize,
) -> Result<()> {
    anyhow::ensure!(
        dqn_agents < config.ppo_agents,
        "--dqn-agents must be below {}",
        config.ppo_agents
    );
    config.ppo_agents -= dqn_agents;
    config.dqn_agents = dqn_agents;
    // BERTeam's update is measured on its own below.
    config.team_training.train_freq = usize::MAX;
    config.snapshot_every = 0;
    config.generations = warmup + generations.max(1);
    let mut run = CoevolutionRun::new(config)?;
    let (mut total, mut games, mut agents, mut updates) = (vec![], vec![], vec![], vec![]);
    for g in 0..warmup + generations.max(1) {
        let s = run.step_generation(&|| {})?;
        if g >= warmup {
            total.push(1000.0 * (s.seconds[0] + s.seconds[1]));
            games.push(1000.0 * s.seconds[0]);
            agents.push(1000.0 * s.seconds[1]);
            updates.push(s.ppo_updates as f64);
        }
    }
    let t = &run.config().team_training;
    let berteam_update_ms = berteam_update_ms(&run.config().model, t.batch_size, t.minibatch)?;
    let f = CoevolveFigures {
        generation_ms: median(total),
        games_ms: median(games),
        agents_ms: median(agents),
        ppo_updates: median(updates),
        berteam_update_ms,
        generations,
        warmup,
        peak_rss_mb: peak_rss_mb(),
        threads: rayon::current_num_threads(),
        flag_keepout: run.config().game.flag_keepout,
        shaping: (
            run.config().ppo.potential_shaping,
            format!("{:?}", run.config().ppo.shaping_potential).to_lowercase(),
        ),
        dqn_agents,
        defence_agents: run.config().defence_agents,
    };
    if json {
        println!("{}", serde_json::to_string(&f)?);
    } else {
        print(&f, run.config().ppo_agents);
    }
    Ok(())
}

/// The figures as lines, for a population of `ppo_agents` PPO agents and `f.dqn_agents` DQN.
fn print(f: &CoevolveFigures, ppo_agents: usize) {
    println!(
        "coevolution (keepout {}, shaping {} {}), {} PPO ({} shaped to defend) + {} DQN agents, 25 games per generation (median of {} after {} warm-up, {}):",
        f.flag_keepout,
        f.shaping.0,
        f.shaping.1,
        ppo_agents,
        f.defence_agents,
        f.dqn_agents,
        f.generations,
        f.warmup,
        threads_label(f.threads)
    );
    println!(
        "  generation (games, PPO updates, Elo, buffer, breeding): {:8.1} ms",
        f.generation_ms
    );
    println!(
        "    games:                                                {:8.1} ms",
        f.games_ms
    );
    println!(
        "    learning updates ({:.0} per generation), Elo, breeding:  {:8.1} ms",
        f.ppo_updates, f.agents_ms
    );
    println!(
        "  BERTeam update, 512 samples in minibatches of 64, N = 50: {:8.1} ms",
        f.berteam_update_ms
    );
    println!(
        "  peak memory:                                            {:8.0} MB",
        f.peak_rss_mb
    );
}
