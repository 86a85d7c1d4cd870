//! `berteam bench`: performance figures a user can reproduce on their machine.

mod berteam;
mod coevolve;
mod compare;
mod dqn;
mod ppo;

use std::time::{Duration, Instant};

use anyhow::Result;
use berteam_arena::{FixedRoster, Seed, Tournament};

use crate::tournament::MAX_THREADS;
use clap::Subcommand;
use mctf::{
    play_game, Action, CtfConfig, CtfEnv, FixedAgent, GameOptions, GameRng, Policy, NUM_ACTIONS,
};
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// What to measure.
#[derive(Debug, Subcommand)]
pub enum Target {
    /// The simulator: env steps per second (one core) and tournament games per second.
    Sim {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Seconds to spend on each single-core measurement (0.1 to 3600).
        #[arg(long, default_value_t = 2.0, value_parser = seconds_arg)]
        seconds: f64,
    },
    /// The BERTeam selector: training update, sampling, exact distributions.
    Berteam {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Repetitions of each measurement, 1 to 1000 (the median is reported).
        #[arg(long, default_value_t = 5, value_parser = count_arg::<1, 1000>)]
        reps: usize,
    },
    /// A generation of the default coevolution and BERTeam's update in it.
    Coevolve {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Generations measured, 1 to 10,000 (the median is reported).
        #[arg(long, default_value_t = 20, value_parser = count_arg::<1, 10_000>)]
        generations: usize,
        /// Generations run first, at most 10,000 (the rollout buffers fill, the PPO updates
        /// reach their rate).
        #[arg(long, default_value_t = 5, value_parser = count_arg::<0, 10_000>)]
        warmup: usize,
        /// The coevolution preset measured.
        #[arg(long, value_enum, default_value = "capture")]
        preset: crate::coevolve::PresetArg,
        /// DQN agents among the 50 (the rest PPO).
        #[arg(long, default_value_t = 0)]
        dqn_agents: usize,
        /// Shape with the team potential (`coevolve --shaping-potential team`).
        #[arg(long)]
        team_potential: bool,
        /// PPO agents shaped to defend (`coevolve --defence-agents`).
        #[arg(long, default_value_t = 0)]
        defence_agents: usize,
    },
    /// A generation of Table 2's setup (coevolution and MAP-Elites) and the selectors' updates.
    Compare {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Generations measured, 1 to 10,000 (the median is reported).
        #[arg(long, default_value_t = 10, value_parser = count_arg::<1, 10_000>)]
        generations: usize,
        /// Generations run first, at most 10,000 (buffers fill, updates reach their rate).
        #[arg(long, default_value_t = 5, value_parser = count_arg::<0, 10_000>)]
        warmup: usize,
    },
    /// The DQN learner: gradient step, decision, game, absorbing a game (`[64,64]` and `[96,96]`).
    Dqn {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Repetitions of each measurement, 1 to 1000 (the median is reported).
        #[arg(long, default_value_t = 5, value_parser = count_arg::<1, 1000>)]
        reps: usize,
    },
    /// The PPO learner: update, decision, game of four PPO agents, and burn's update.
    Ppo {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Repetitions of each measurement, 1 to 1000 (the median is reported).
        #[arg(long, default_value_t = 5, value_parser = count_arg::<1, 1000>)]
        reps: usize,
    },
}

/// Runs `f` once to warm up, then `reps` times; the median time in milliseconds.
pub fn median_ms(reps: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    f()?;
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        f()?;
        times.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

#[derive(Debug, Serialize)]
struct SimFigures {
    env_steps_per_s_1core: f64,
    env_steps_per_s_1core_random: f64,
    games_per_s: f64,
    games_per_s_threads: usize,
    tournament_games: usize,
}

/// A measurement's length in seconds, 0.1 to 3600.
fn seconds_arg(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if (0.1..=3600.0).contains(&x) => Ok(x),
        _ => Err(format!("{s:?} is not a number of seconds from 0.1 to 3600")),
    }
}

/// A count from `LO` to `HI`.
fn count_arg<const LO: usize, const HI: usize>(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (LO..=HI).contains(&n) => Ok(n),
        _ => Err(format!("{s:?} is not a whole number from {LO} to {HI}")),
    }
}

/// The thread counts to measure at: `list` (comma-separated, each in 1..=1024), or 1 and
/// every core.
fn thread_counts(list: Option<&str>) -> Result<Vec<usize>> {
    let Some(list) = list else {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let mut counts = vec![1, cores];
        counts.dedup();
        return Ok(counts);
    };
    list.split(',')
        .map(|t| match t.trim().parse::<usize>() {
            Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
            _ => anyhow::bail!("--threads: {t:?} is not a thread count from 1 to {MAX_THREADS}"),
        })
        .collect()
}

/// Runs a benchmark target once per thread count, each time in a rayon pool of that size
/// (the figures print the count; with `--json`, one object a line per count).
pub fn run(target: &Target, threads: Option<&str>) -> Result<()> {
    for n in thread_counts(threads)? {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
        pool.install(|| run_at(target))?;
    }
    Ok(())
}

/// "1 thread", "2 threads": the thread count as the figures' headings print it.
fn threads_label(n: usize) -> String {
    if n == 1 {
        "1 thread".to_string()
    } else {
        format!("{n} threads")
    }
}

/// Runs a benchmark target on the current rayon pool.
fn run_at(target: &Target) -> Result<()> {
    match *target {
        Target::Berteam { json, reps } => berteam::run(json, reps)?,
        Target::Ppo { json, reps } => ppo::run(json, reps)?,
        Target::Dqn { json, reps } => dqn::run(json, reps)?,
        Target::Compare {
            json,
            generations,
            warmup,
        } => compare::run(json, generations, warmup)?,
        Target::Coevolve {
            json,
            generations,
            warmup,
            preset,
            dqn_agents,
            team_potential,
            defence_agents,
        } => {
            let mut config = berteam_experiments::coevolution::Preset::from(preset).config();
            if team_potential {
                config.ppo.shaping_potential = berteam_ppo::Potential::Team;
            }
            config.defence_agents = defence_agents;
            coevolve::run(json, generations, warmup, config, dqn_agents)?
        }
        Target::Sim { json, seconds } => {
            let duration = Duration::from_secs_f64(seconds);
            let figures = SimFigures {
                env_steps_per_s_1core: heuristic_steps_per_s(duration),
                env_steps_per_s_1core_random: random_steps_per_s(duration),
                games_per_s: 0.0,
                games_per_s_threads: rayon::current_num_threads(),
                tournament_games: 0,
            };
            let (games, gps) = tournament_games_per_s();
            let figures = SimFigures {
                games_per_s: gps,
                tournament_games: games,
                ..figures
            };
            if json {
                println!("{}", serde_json::to_string(&figures)?);
            } else {
                println!(
                    "env steps/s, 1 core, 4 heuristic agents (full games, resets included): {:.0}",
                    figures.env_steps_per_s_1core
                );
                println!(
                    "env steps/s, 1 core, uniform random actions:                            {:.0}",
                    figures.env_steps_per_s_1core_random
                );
                println!(
                    "tournament games/s ({} games, {}):                            {:.1}",
                    games,
                    threads_label(figures.games_per_s_threads),
                    gps
                );
            }
        }
    }
    Ok(())
}

/// Full games of heuristic teams (cycling over pairings of agents 0-5), one after another.
fn heuristic_steps_per_s(duration: Duration) -> f64 {
    let cfg = CtfConfig::default();
    let heuristics = &FixedAgent::ALL[..6];
    let mut rng = GameRng::seed_from_u64(0);
    let (mut steps, mut game) = (0usize, 0usize);
    let start = Instant::now();
    while start.elapsed() < duration {
        let team: Vec<FixedAgent> = (0..4)
            .map(|i| heuristics[(game * 7 + i * 5 + game / 6) % 6])
            .collect();
        let mut ps: Vec<_> = team.iter().map(|a| a.policy(&cfg)).collect();
        let mut refs: Vec<&mut dyn Policy> = ps.iter_mut().map(|p| p as &mut dyn Policy).collect();
        steps += play_game(&cfg, &mut refs, &mut rng, GameOptions::default())
            .expect("valid game")
            .steps;
        game += 1;
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

/// Stepping with uniformly random actions, resetting when a game ends.
fn random_steps_per_s(duration: Duration) -> f64 {
    let mut env = CtfEnv::new(CtfConfig::default()).expect("default config is valid");
    let mut rng = GameRng::seed_from_u64(1);
    let mut actions = [Action::STOP; 4];
    let mut steps = 0usize;
    let start = Instant::now();
    while start.elapsed() < duration {
        for _ in 0..1000 {
            for a in &mut actions {
                *a = Action::new(rng.random_range(0..NUM_ACTIONS as u8)).expect("in range");
            }
            env.step(&actions).expect("running");
            steps += 1;
            if env.terminated() || env.truncated() {
                env.reset();
            }
        }
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

/// The default `berteam tournament` (pool 0-5, 441 games) on all threads.
fn tournament_games_per_s() -> (usize, f64) {
    let roster = FixedRoster(FixedAgent::ALL[..6].to_vec());
    let t = Tournament::round_robin(6, 1, Seed(0), CtfConfig::default());
    let start = Instant::now();
    let records = t.run(&roster, &|| {}).expect("valid games");
    (
        records.len(),
        records.len() as f64 / start.elapsed().as_secs_f64(),
    )
}
