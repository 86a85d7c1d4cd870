//! `berteam fixed`: the fixed-policy experiment (paper Table 1), end to end.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::network_args::NetworkArgs;
use anyhow::Result;
use berteam_experiments::{
    compare, markdown, plots, true_strength, truth_games, FixedConfig, FixedRun, IpwTeam,
};
use berteam_io::write_atomic;
use berteam_selector::TrainBackend;
use mctf::FixedAgent;

use crate::driver::{drive, Cadence, RunFolder, Steps, CHECKPOINT};
use crate::teams::load_config;
use crate::tournament::{progress, set_threads};

/// The library's defaults (one source of truth; clap shows them in `--help`).
fn d() -> FixedConfig {
    FixedConfig::default()
}

/// The experiment's options; defaults are the paper's (the research's v3 script).
#[derive(Debug, Clone, clap::Args)]
pub struct FixedArgs {
    /// Training games in all (600 epochs of 25).
    #[arg(long, default_value_t = d().games)]
    games: usize,
    /// Seed of the run.
    #[arg(long, default_value_t = d().seed)]
    seed: u64,
    /// Output folder (table, results.json, plots, checkpoint).
    #[arg(long, default_value = "out/fixed")]
    out: PathBuf,
    /// Continue from the checkpoint in --out (same settings; --games may grow).
    #[arg(long)]
    resume: bool,
    /// Worker threads for games (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Least seconds between two checkpoints (one is written after an update once this
    /// much time has passed since the last, and one at the end; 0: after every update).
    /// Results do not depend on it.
    #[arg(long, default_value_t = 10.0, value_parser = checkpoint_seconds)]
    checkpoint_seconds: f64,
    /// Games per epoch.
    #[arg(long, default_value_t = d().games_per_epoch)]
    games_per_epoch: usize,
    /// Samples per BERTeam update.
    #[arg(long, default_value_t = d().batch_size)]
    batch_size: usize,
    /// Minibatch size of an update.
    #[arg(long, default_value_t = d().minibatch)]
    minibatch: usize,
    /// Epochs between BERTeam updates.
    #[arg(long, default_value_t = d().train_freq)]
    train_freq: usize,
    /// Replay-buffer capacity.
    #[arg(long, default_value_t = d().capacity)]
    capacity: usize,
    /// Outcomes kept in the buffer: those above this (0.5: wins only, as the original; e.g.
    /// 0.25 keeps ties too).
    #[arg(long, default_value_t = d().min_outcome)]
    min_outcome: f64,
    /// Age-decay half-life of buffer items, in pushes [default: capacity / 8].
    #[arg(long)]
    buffer_half_life: Option<f64>,
    /// Exploration-noise half-life, in epochs.
    #[arg(long, default_value_t = d().noise_half_life)]
    noise_half_life: f64,
    /// Upper bound of the inverse-probability weights.
    #[arg(long, default_value_t = d().ipw_cap)]
    ipw_cap: f64,
    /// Which team probability the inverse-probability weights invert: `ordered` (the
    /// original's) or `unordered` (no ordering factor in the learned occurrence).
    #[arg(long, value_enum, default_value_t = IpwArg::Ordered)]
    ipw_team: IpwArg,
    /// Adam learning rate.
    #[arg(long, default_value_t = d().learning_rate)]
    lr: f64,
    /// Which computation trains BERTeam: `native` (the crate's kernels) or `burn` (burn's
    /// autodiff, the computation of the results recorded before the native kernels; it
    /// reproduces them bit for bit, at about twice the time).
    #[arg(long, value_enum, default_value_t = BackendArg::Native)]
    berteam_backend: BackendArg,
    #[command(flatten)]
    network: NetworkArgs,
    /// Games per pairing and side in the true-strength tournament.
    #[arg(long, default_value_t = d().truth_samples)]
    truth_samples: usize,
    /// A JSON file of game settings (keys of `mctf::CtfConfig`, e.g. {"team_size": 3,
    /// "flag_keepout": 10}) for the training games and the true-strength tournament; its
    /// team size is BERTeam's. Default: the research's game.
    #[arg(long)]
    config: Option<PathBuf>,
}

/// `--berteam-backend` values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum BackendArg {
    Native,
    Burn,
}

/// `--ipw-team` values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum IpwArg {
    Ordered,
    Unordered,
}

impl FixedArgs {
    fn config(&self) -> Result<FixedConfig> {
        Ok(FixedConfig {
            games: self.games,
            games_per_epoch: self.games_per_epoch,
            seed: self.seed,
            batch_size: self.batch_size,
            minibatch: self.minibatch,
            train_freq: self.train_freq,
            capacity: self.capacity,
            min_outcome: self.min_outcome,
            buffer_half_life: self.buffer_half_life,
            noise_half_life: self.noise_half_life,
            ipw_cap: self.ipw_cap,
            ipw_team: match self.ipw_team {
                IpwArg::Ordered => IpwTeam::Ordered,
                IpwArg::Unordered => IpwTeam::Unordered,
            },
            k_captain: d().k_captain,
            k_member: d().k_member,
            learning_rate: self.lr,
            backend: match self.berteam_backend {
                BackendArg::Native => TrainBackend::Native,
                BackendArg::Burn => TrainBackend::Burn,
            },
            model: self.network.config(FixedAgent::ALL.len()),
            truth_samples: self.truth_samples,
            game: load_config(self.config.as_deref())?,
        })
    }
}

/// `--checkpoint-seconds`: a number of seconds from 0 to a day.
fn checkpoint_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if (0.0..=86_400.0).contains(&s) => Ok(s),
        _ => Err(format!(
            "{text:?} is not a number of seconds from 0 to 86400"
        )),
    }
}

/// A round of epochs (to the next update) a step; a checkpoint may follow any.
impl Steps for FixedRun {
    fn progress(&self) -> (u64, u64) {
        (self.epoch() as u64, self.config().epochs() as u64)
    }

    fn finished(&self) -> bool {
        FixedRun::finished(self)
    }

    fn step(&mut self) -> Result<bool> {
        Ok(self.step_round()?)
    }

    fn save(&self, folder: &RunFolder) -> Result<()> {
        folder.write(CHECKPOINT, &self.to_bytes()?)
    }
}

/// Runs (or resumes) the experiment and writes every output.
pub fn run(args: &FixedArgs) -> Result<()> {
    set_threads(args.threads)?;
    let config = args.config()?;
    config.validate()?;
    let folder = RunFolder::lock(&args.out, "fixed")?;
    let started = Instant::now();
    let mut run = match folder.resume_from(args.resume)? {
        Some(bytes) => {
            let run = FixedRun::from_bytes(&bytes, &config)?;
            eprintln!(
                "resuming from {} ({} games played)",
                folder.checkpoint().display(),
                run.games_played()
            );
            run
        }
        None => FixedRun::new(config.clone())?,
    };
    // A checkpoint holds the selector's network and optimiser (17 MB at the defaults): one
    // after every update would cost a fifth of the run.
    let cadence = Cadence::Every(Duration::from_secs_f64(args.checkpoint_seconds));
    drive(&mut run, &folder, cadence, "epochs", |_, _| {})?;

    let bar = progress(truth_games(&config) as u64, "true strength");
    let t0 = Instant::now();
    let truth = true_strength(&config, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let tournament_seconds = t0.elapsed().as_secs_f64();
    let results = compare(
        &run,
        &truth,
        tournament_seconds,
        started.elapsed().as_secs_f64(),
    )?;
    let table = markdown(&results);
    write_atomic(&args.out.join("table1.md"), table.as_bytes())?;
    write_atomic(
        &args.out.join("results.json"),
        serde_json::to_string_pretty(&results)?.as_bytes(),
    )?;
    write_atomic(
        &args.out.join("history.json"),
        serde_json::to_string(run.history())?.as_bytes(),
    )?;
    plots::total_distribution(
        &args.out.join("total_distribution.png"),
        run.history(),
        &truth.teams,
        10,
    )?;
    plots::empty_team_marginal(&args.out.join("empty_team_marginal.png"), run.history())?;

    println!("{table}");
    println!(
        "wall {:.1} s (simulation {:.1} s, BERTeam {:.1} s, true-strength tournament {:.1} s); outputs in {}",
        results.wall_seconds,
        results.simulation_seconds,
        results.training_seconds,
        results.tournament_seconds,
        args.out.display()
    );
    Ok(())
}
