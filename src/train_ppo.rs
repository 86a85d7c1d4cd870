//! `berteam train-ppo`: one PPO agent trained against a fixed team, with a learning curve.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use berteam_experiments::train_ppo::TrainPpoRun;
use berteam_experiments::{plots, Teammate, TrainPpoConfig, TrainPpoReport};
use mctf::FixedAgent;

use crate::driver::{drive, Cadence, RunFolder, Steps, CHECKPOINT};
use crate::teams::{describe, load_config, parse_agents, parse_team, parse_widths};
use crate::tournament::set_threads;

/// The run's options; PPO's are stable-baselines3's defaults.
/// The library's defaults (one source of truth; clap shows them in `--help`).
fn t() -> TrainPpoConfig {
    TrainPpoConfig::new(
        vec![FixedAgent::AttackerEasy, FixedAgent::DefenderEasy],
        Teammate::Itself,
    )
}

#[derive(Debug, Clone, clap::Args)]
pub struct TrainPpoArgs {
    /// The opposing fixed team, e.g. `0,3` (easy attacker and easy defender).
    #[arg(long, default_value = "0,3")]
    opponents: String,
    /// The teammate: `self` (the agent plays every member of its team) or a fixed agent's
    /// index (every other member).
    #[arg(long, default_value = "self")]
    teammate: String,
    /// Env steps of training.
    #[arg(long, default_value_t = t().env_steps)]
    steps: u64,
    /// Seed of the run.
    #[arg(long, default_value_t = t().seed)]
    seed: u64,
    /// Output folder (report.json, learning_curve.png, agent.json, checkpoint.bin).
    #[arg(long, default_value = "out/train-ppo")]
    out: PathBuf,
    /// Continue the run in --out (same settings; --steps may grow).
    #[arg(long)]
    resume: bool,
    /// Rounds of games between checkpoints.
    #[arg(long, default_value_t = 20)]
    checkpoint_every: usize,
    /// Worker threads for games (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Games played in parallel on the same weights.
    #[arg(long, default_value_t = t().games_per_round)]
    games_per_round: usize,
    /// Training games per point of the learning curve.
    #[arg(long, default_value_t = t().window)]
    window: usize,
    /// Games of the evaluations before and after training.
    #[arg(long, default_value_t = t().eval_games)]
    eval_games: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = t().ppo.adam.learning_rate)]
    lr: f32,
    /// Transitions per PPO update.
    #[arg(long, default_value_t = t().ppo.n_steps)]
    n_steps: usize,
    /// Minibatch size.
    #[arg(long, default_value_t = t().ppo.minibatch)]
    minibatch: usize,
    /// Passes over the buffer per update.
    #[arg(long, default_value_t = t().ppo.n_epochs)]
    epochs: usize,
    /// Discount.
    #[arg(long, default_value_t = t().ppo.gamma)]
    gamma: f32,
    /// GAE λ.
    #[arg(long, default_value_t = t().ppo.gae_lambda)]
    gae_lambda: f32,
    /// Clip range.
    #[arg(long, default_value_t = t().ppo.clip_range)]
    clip_range: f32,
    /// Entropy coefficient.
    #[arg(long, default_value_t = t().ppo.ent_coef)]
    ent_coef: f32,
    /// At the 420-step time limit, bootstrap the last reward with `γ·V(final observation)`
    /// (SB3's time-limit handling); `false` treats the timeout as terminal, as the research's
    /// runs do (Pyquaticus 847b reports no truncation to SB3).
    #[arg(long, action = clap::ArgAction::Set, default_value_t = t().ppo.timeout_bootstrap)]
    timeout_bootstrap: bool,
    /// Weight of a potential-based shaping reward (distance to the opponents' flag, then to
    /// home while carrying; it keeps the optimal policy). 0: off.
    #[arg(long, default_value_t = t().ppo.potential_shaping)]
    potential_shaping: f32,
    /// Value-loss coefficient.
    #[arg(long, default_value_t = t().ppo.vf_coef)]
    vf_coef: f32,
    /// Global gradient-norm bound.
    #[arg(long, default_value_t = t().ppo.max_grad_norm)]
    max_grad_norm: f32,
    /// Hidden widths of both networks, e.g. `64,64` (the research also uses `96,96`).
    #[arg(long, default_value = "64,64")]
    hidden: String,
    /// A JSON file of game settings (keys of `mctf::CtfConfig`); with another `team_size`,
    /// `--opponents` names that many agents and the teammate fills the other seats.
    #[arg(long)]
    config: Option<PathBuf>,
}

impl TrainPpoArgs {
    fn config(&self) -> Result<TrainPpoConfig> {
        let game = load_config(self.config.as_deref())?;
        let opponents = parse_team(&self.opponents, "--opponents", game.team_size)?;
        let teammate = match self.teammate.as_str() {
            "self" => Teammate::Itself,
            other => {
                let agents = parse_agents(other, "--teammate")?;
                if agents.len() != 1 {
                    bail!("--teammate: `self` or one agent index, got {other}");
                }
                Teammate::Fixed(agents[0])
            }
        };
        let hidden = parse_widths(&self.hidden, "--hidden")?;
        let mut config = TrainPpoConfig::new(opponents, teammate);
        config.ppo.net.obs_len = game.obs_len();
        config.game = game;
        config.env_steps = self.steps;
        config.seed = self.seed;
        config.games_per_round = self.games_per_round;
        config.window = self.window;
        config.eval_games = self.eval_games;
        let p = &mut config.ppo;
        p.adam.learning_rate = self.lr;
        p.n_steps = self.n_steps;
        p.minibatch = self.minibatch;
        p.n_epochs = self.epochs;
        p.gamma = self.gamma;
        p.gae_lambda = self.gae_lambda;
        p.clip_range = self.clip_range;
        p.ent_coef = self.ent_coef;
        p.timeout_bootstrap = self.timeout_bootstrap;
        p.potential_shaping = self.potential_shaping;
        p.vf_coef = self.vf_coef;
        p.max_grad_norm = self.max_grad_norm;
        p.net.policy_hidden = hidden.clone();
        p.net.value_hidden = hidden;
        Ok(config)
    }
}

fn print_report(r: &TrainPpoReport, opponents: &[FixedAgent]) {
    println!("PPO against {}:", describe(opponents));
    println!("| env steps | games | win | tie | loss | win or tie | mean return |");
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    let row = |steps: String, games: String, o: &berteam_experiments::Outcomes| {
        println!(
            "| {steps} | {games} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            o.win,
            o.tie,
            o.loss,
            o.win + o.tie,
            o.mean_return
        );
    };
    for p in &r.curve {
        row(p.env_steps.to_string(), p.games.to_string(), &p.outcomes);
    }
    println!();
    row(
        "untrained (eval)".into(),
        r.untrained.games.to_string(),
        &r.untrained,
    );
    row(
        "trained (eval)".into(),
        r.trained.games.to_string(),
        &r.trained,
    );
}

/// The run and the wall time it had used before this process (kept in its checkpoint).
struct Timed {
    run: TrainPpoRun,
    started: std::time::Instant,
    env_steps: u64,
}

/// A round of games a step; the bar counts env steps.
impl Steps for Timed {
    fn progress(&self) -> (u64, u64) {
        (self.run.steps(), self.env_steps)
    }

    fn finished(&self) -> bool {
        self.run.finished()
    }

    fn step(&mut self) -> Result<bool> {
        self.run.step_round()?;
        Ok(true)
    }

    fn save(&self, folder: &RunFolder) -> Result<()> {
        let seconds = self.started.elapsed().as_secs_f64();
        folder.write(CHECKPOINT, &self.run.to_bytes(seconds))
    }
}

/// Trains and writes every output.
pub fn run(args: &TrainPpoArgs) -> Result<()> {
    set_threads(args.threads)?;
    let config = args.config()?;
    let folder = RunFolder::lock(&args.out, "train-ppo")?;
    if args.checkpoint_every == 0 {
        bail!("--checkpoint-every must be at least 1");
    }
    let started = std::time::Instant::now();
    let run = match folder.resume_from(args.resume)? {
        Some(bytes) => TrainPpoRun::from_bytes(&bytes, &config)
            .with_context(|| format!("in {}", folder.checkpoint().display()))?,
        None => TrainPpoRun::new(config.clone())?,
    };
    let mut timed = Timed {
        run,
        started,
        env_steps: config.env_steps,
    };
    let cadence = Cadence::Steps(args.checkpoint_every);
    drive(&mut timed, &folder, cadence, "env steps", |_, _| {})?;
    let (agent, report) = timed.run.finish(started.elapsed().as_secs_f64())?;
    folder.write(
        "report.json",
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    folder.write("agent.json", &agent.to_bytes())?;
    plots::learning_curve(&folder.file("learning_curve.png"), &report)?;
    print_report(&report, &config.opponents);
    println!(
        "{} updates, wall {:.1} s; outputs in {}",
        report.updates,
        report.wall_seconds,
        args.out.display()
    );
    Ok(())
}
