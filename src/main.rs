//! `berteam`: the command-line front end. It parses and reports; the library crates do the work.

mod bench;
mod coevolve;
mod compare;
mod driver;
mod fixed;
mod network_args;
mod play;
mod teams;
mod tournament;
mod train_ppo;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Team selection in multi-agent adversarial games (BERTeam, AAMAS 2025), with a
/// step-for-step port of the Marine Capture-the-Flag simulator (Pyquaticus 847b).
#[derive(Debug, Parser)]
#[command(name = "berteam", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options shared by every command that plays games.
#[derive(Debug, Clone, clap::Args)]
struct GameArgs {
    /// Seed of the run's random generator (random agents draw from it).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A JSON file overriding simulator settings (keys as in `mctf::CtfConfig`, e.g.
    /// {"max_time": 120, "oob_counts_as_tag": false}); unknown keys are refused.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The fixed-policy experiment (paper Table 1): BERTeam learns which teams of the seven
    /// fixed agents are strong, compared with a tournament's true ranking.
    Fixed(fixed::FixedArgs),
    /// PPO agents coevolving with BERTeam (paper Figure 2): train, checkpoint, resume and
    /// analyse.
    Coevolve(Box<coevolve::CoevolveArgs>),
    /// Figure 2 over several analysed coevolution runs (seeds): each run's targets, their
    /// mean ± standard deviation, and the paper's figures.
    CoevolveSummary {
        /// Run folders, each holding the results.json and history.json of `coevolve`.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Also write the table here (Markdown), and the targets beside it (same name, .json).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// A coevolution run's history in blocks of generations: decisive games, clones, probes,
    /// BERTeam's partner, policy entropy, aggression and time (the study's tables).
    CoevolveHistory {
        /// Run folders, each holding the history.json of `coevolve`.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Generations per block.
        #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
        every: u64,
    },
    /// The paper's Table 2: BERTeam or MCAA with coevolution or MAP-Elites on islands of PPO
    /// and DQN agents, rated by algorithm Elo.
    Compare(Box<compare::CompareArgs>),
    /// Train one PPO agent against a fixed team and print its learning curve.
    TrainPpo(train_ppo::TrainPpoArgs),
    /// Play one game between two teams of fixed agents and print the result.
    Play {
        /// Blue team: agent indices (0-2 attacker easy/medium/hard, 3-5 defender, 6 random).
        #[arg(long, value_name = "A,B")]
        blue: String,
        /// Red team, as for --blue.
        #[arg(long, value_name = "A,B")]
        red: String,
        #[command(flatten)]
        game: GameArgs,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Every unordered team from a pool against every other, as blue and as red.
    Tournament {
        /// Agent indices to draw teams from (with repetition).
        #[arg(long, value_name = "LIST", default_value = "0,1,2,3,4,5")]
        pool: String,
        /// Games per (blue team, red team) pairing.
        #[arg(long, default_value_t = 1)]
        samples: usize,
        /// Write one JSON line per game to this file.
        #[arg(long, value_name = "FILE")]
        jsonl: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        #[command(flatten)]
        game: GameArgs,
    },
    /// Draw a whole game as an SVG picture.
    Render {
        /// Blue team, as for `play`.
        #[arg(long, value_name = "A,B")]
        blue: String,
        /// Red team, as for `play`.
        #[arg(long, value_name = "A,B")]
        red: String,
        /// Output file.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        #[command(flatten)]
        game: GameArgs,
    },
    /// Measure performance.
    Bench {
        #[command(subcommand)]
        target: bench::Target,
        /// Thread counts to measure at, each in a pool of its own (comma-separated). Default:
        /// 1 and every core (just 1 on a one-core machine).
        #[arg(long, global = true, value_name = "LIST")]
        threads: Option<String>,
    },
}

/// The command line as parsed, with negative numbers taken as the values of the options
/// that take one (`--seed -1` is then refused by the option's own check, not as an unknown
/// argument `-1`).
fn parse_cli() -> Cli {
    use clap::{Arg, CommandFactory, FromArgMatches};
    fn negatives(a: Arg) -> Arg {
        if a.get_action().takes_values() {
            a.allow_negative_numbers(true)
        } else {
            a
        }
    }
    let mut command = Cli::command().mut_subcommands(|c| {
        c.mut_args(negatives)
            .mut_subcommands(|c| c.mut_args(negatives))
    });
    let matches = command.clone().get_matches();
    Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.format(&mut command).exit())
}

fn main() -> ExitCode {
    let cli = parse_cli();
    let result = match cli.command {
        Command::Fixed(args) => fixed::run(&args),
        Command::TrainPpo(args) => train_ppo::run(&args),
        Command::Coevolve(args) => coevolve::run(&args),
        Command::CoevolveSummary { runs, out } => coevolve::summary(&runs, out.as_deref()),
        Command::CoevolveHistory { runs, every } => coevolve::history(&runs, every as usize),
        Command::Compare(args) => compare::run(&args),
        Command::Play {
            blue,
            red,
            game,
            json,
        } => play::play(&blue, &red, &game, json),
        Command::Render {
            blue,
            red,
            out,
            game,
        } => play::render(&blue, &red, &game, &out),
        Command::Tournament {
            pool,
            samples,
            jsonl,
            threads,
            game,
        } => tournament::run(&pool, samples, jsonl.as_deref(), threads, &game),
        Command::Bench { target, threads } => bench::run(&target, threads.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
