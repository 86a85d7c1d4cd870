//! `berteam coevolve`: PPO agents coevolving with BERTeam (paper Figure 2), with checkpoints,
//! `--resume` and the Figure 2 analysis.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::network_args::NetworkArgs;
use anyhow::{Context, Result};
use berteam_arena::io::write_atomic;
use berteam_experiments::coevolution::analysis::analysis_games;
use berteam_experiments::coevolution::{report, AnalysisConfig, CoevolutionConfig, CoevolutionRun};
use berteam_experiments::plots;

use crate::teams::{parse_agents, parse_widths};
use crate::tournament::{progress, set_threads};
use mctf::CtfConfig;

fn d() -> CoevolutionConfig {
    CoevolutionConfig::default()
}

/// The run's options; every default comes from `CoevolutionConfig::default()` (the recorded
/// coevolution run of the research).
#[derive(Debug, Clone, clap::Args)]
pub struct CoevolveArgs {
    /// Generations to run (the paper's count; `--resume` may raise it).
    #[arg(long, default_value_t = d().generations)]
    generations: usize,
    /// Seed of the run.
    #[arg(long, default_value_t = d().seed)]
    seed: u64,
    /// Output folder (checkpoint, history, analysis, plots).
    #[arg(long, default_value = "out/coevolve")]
    out: PathBuf,
    /// Continue from the checkpoint in --out (same settings; --generations may grow).
    #[arg(long)]
    resume: bool,
    /// Only analyse the checkpoint in --out (no training).
    #[arg(long)]
    analyze_only: bool,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Generations between checkpoints.
    #[arg(long, default_value_t = 50)]
    checkpoint_every: usize,
    /// Generations between the short progress lines.
    #[arg(long, default_value_t = 100)]
    report_every: usize,
    /// PPO agents in the population.
    #[arg(long, default_value_t = d().ppo_agents)]
    ppo_agents: usize,
    /// DQN agents in the population, after the PPO agents (ε-greedy explorers, as Table 2's
    /// DQN islands; SB3's DQN with a 10,000-transition replay). Clones stay within a kind.
    #[arg(long, default_value_t = 0)]
    dqn_agents: usize,
    /// Fixed-policy members (agent indices 0-6, e.g. 0,2,5), never cloned or replaced.
    #[arg(long, value_name = "LIST")]
    fixed: Option<String>,
    /// A JSON file of game settings (keys of `mctf::CtfConfig`): the keys it sets replace the
    /// command's defaults (the recorded run's game), and --flag-keepout and --untag-patch, when
    /// given, replace the file's.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Flag keepout radius in metres [default: the --config file's, else the recorded run's 15].
    #[arg(long)]
    flag_keepout: Option<f64>,
    /// The untag-radius patch the recorded run assumed (catch + keepout) [default: the
    /// --config file's, else true].
    #[arg(long, action = clap::ArgAction::Set)]
    untag_patch: Option<bool>,
    /// Agents younger than this (generations) are never replaced.
    #[arg(long, default_value_t = d().breeding.protect_new)]
    protect_new: u64,
    /// Probability per eligible agent and generation of a fresh replacement.
    #[arg(long, default_value_t = d().breeding.mutation_prob)]
    mutation_prob: f64,
    /// Clones per generation.
    #[arg(long, default_value_t = d().breeding.clone_replacements)]
    clone_replacements: usize,
    /// Top agents by captain Elo never replaced.
    #[arg(long, default_value_t = d().breeding.elite_protection)]
    elite_protection: usize,
    /// Push a replaced agent's rollout buffer into its clone (the research's bug, §9.17).
    #[arg(long)]
    push_old_rollout: bool,
    /// Generations between BERTeam updates.
    #[arg(long, default_value_t = d().team_training.train_freq)]
    train_freq: usize,
    /// Samples per BERTeam update.
    #[arg(long, default_value_t = d().team_training.batch_size)]
    batch_size: usize,
    /// Minibatch size of a BERTeam update.
    #[arg(long, default_value_t = d().team_training.minibatch)]
    minibatch: usize,
    /// BERTeam's learning rate.
    #[arg(long, default_value_t = d().team_training.learning_rate)]
    lr: f64,
    /// BERTeam's buffer capacity.
    #[arg(long, default_value_t = d().team_training.capacity)]
    capacity: usize,
    /// Inverse-probability weights with this cap (off unless given; v3 used 13).
    #[arg(long)]
    ipw_cap: Option<f64>,
    /// Age decay of BERTeam's buffer, half-life in pushes (off unless given).
    #[arg(long)]
    buffer_half_life: Option<f64>,
    /// Exploration-noise half-life in generations.
    #[arg(long, default_value_t = d().team_training.noise_half_life)]
    noise_half_life: f64,
    /// Classic Elo step of the captains.
    #[arg(long, default_value_t = d().k_captain)]
    k_captain: f64,
    /// Classic Elo step of every member.
    #[arg(long, default_value_t = d().k_member)]
    k_member: f64,
    #[command(flatten)]
    network: NetworkArgs,
    /// PPO learning rate.
    #[arg(long, default_value_t = d().ppo.adam.learning_rate)]
    ppo_lr: f32,
    /// PPO transitions per update.
    #[arg(long, default_value_t = d().ppo.n_steps)]
    n_steps: usize,
    /// PPO minibatch size.
    #[arg(long, default_value_t = d().ppo.minibatch)]
    ppo_minibatch: usize,
    /// PPO epochs per update.
    #[arg(long, default_value_t = d().ppo.n_epochs)]
    ppo_epochs: usize,
    /// PPO entropy coefficient.
    #[arg(long, default_value_t = d().ppo.ent_coef)]
    ent_coef: f32,
    /// At the 420-step time limit, bootstrap the last reward with `γ·V(final observation)`
    /// (SB3's time-limit handling); `false` treats the timeout as terminal, as the research's
    /// runs do (Pyquaticus 847b reports no truncation to SB3).
    #[arg(long, action = clap::ArgAction::Set, default_value_t = d().ppo.timeout_bootstrap)]
    timeout_bootstrap: bool,
    /// Weight of a potential-based shaping reward (distance to the opponents' flag, then to
    /// home while carrying; it keeps the optimal policy). 0: off.
    #[arg(long, default_value_t = d().ppo.potential_shaping)]
    potential_shaping: f32,
    /// Hidden layer sizes of the PPO policy and value networks.
    #[arg(long, value_name = "LIST", default_value = "64,64")]
    hidden: String,
    /// Generations between the aggression snapshots of the training curves (0: none).
    #[arg(long, default_value_t = d().snapshot_every)]
    snapshot_every: usize,
    /// Generations between the probes of BERTeam's teams against the 28 fixed teams (win,
    /// tie and loss counts in history.json; 0: none).
    #[arg(long, default_value_t = d().probe_every)]
    probe_every: usize,
    /// Teams each probe samples from BERTeam.
    #[arg(long, default_value_t = d().probe_teams)]
    probe_teams: usize,
    /// Analysis: games per (team, fixed team) pairing and per aggression opponent.
    #[arg(long, default_value_t = AnalysisConfig::default().trials)]
    trials: usize,
    /// Analysis: games per pairing and side of the fixed teams' tournament.
    #[arg(long, default_value_t = AnalysisConfig::default().fixed_samples)]
    fixed_samples: usize,
    /// Skip the analysis at the end of training.
    #[arg(long)]
    no_analysis: bool,
}

impl CoevolveArgs {
    /// The game: the command's defaults (the recorded run's game), the keys of `--config`
    /// over them, `--flag-keepout` and `--untag-patch` over both.
    fn game(&self) -> Result<CtfConfig> {
        let mut game = match &self.config {
            None => d().game,
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read config {}", path.display()))?;
                let keys: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text)
                    .with_context(|| format!("{}: expected a JSON object", path.display()))?;
                let mut merged = serde_json::to_value(d().game)?;
                if let Some(defaults) = merged.as_object_mut() {
                    defaults.extend(keys);
                }
                CtfConfig::from_json(&merged.to_string())
                    .with_context(|| format!("in {}", path.display()))?
            }
        };
        if let Some(keepout) = self.flag_keepout {
            game.flag_keepout = keepout;
        }
        if let Some(patch) = self.untag_patch {
            game.untag_radius_patch = patch;
        }
        Ok(game)
    }

    fn config(&self) -> Result<CoevolutionConfig> {
        let game = self.game()?;
        let fixed = match &self.fixed {
            Some(list) if !list.trim().is_empty() => parse_agents(list, "--fixed")?,
            _ => Vec::new(),
        };
        let mut c = CoevolutionConfig::new(self.ppo_agents, fixed, game);
        c.dqn_agents = self.dqn_agents;
        c.generations = self.generations;
        c.seed = self.seed;
        let b = &mut c.breeding;
        b.protect_new = self.protect_new;
        b.mutation_prob = self.mutation_prob;
        b.clone_replacements = self.clone_replacements;
        b.elite_protection = self.elite_protection;
        b.push_old_rollout = self.push_old_rollout;
        let t = &mut c.team_training;
        t.train_freq = self.train_freq;
        t.batch_size = self.batch_size;
        t.minibatch = self.minibatch;
        t.learning_rate = self.lr;
        t.capacity = self.capacity;
        t.ipw_cap = self.ipw_cap;
        t.buffer_half_life = self.buffer_half_life;
        t.noise_half_life = self.noise_half_life;
        c.k_captain = self.k_captain;
        c.k_member = self.k_member;
        c.model = self.network.config(c.population());
        let hidden = parse_widths(&self.hidden, "--hidden")?;
        let p = &mut c.ppo;
        p.adam.learning_rate = self.ppo_lr;
        p.n_steps = self.n_steps;
        p.minibatch = self.ppo_minibatch;
        p.n_epochs = self.ppo_epochs;
        p.ent_coef = self.ent_coef;
        p.timeout_bootstrap = self.timeout_bootstrap;
        p.potential_shaping = self.potential_shaping;
        p.net.policy_hidden = hidden.clone();
        p.net.value_hidden = hidden;
        c.snapshot_every = self.snapshot_every;
        c.probe_every = self.probe_every;
        c.probe_teams = self.probe_teams;
        c.validate()?;
        Ok(c)
    }

    fn analysis(&self) -> AnalysisConfig {
        AnalysisConfig {
            trials: self.trials,
            fixed_samples: self.fixed_samples,
        }
    }
}

fn checkpoint_path(out: &Path) -> PathBuf {
    out.join("checkpoint.bin")
}

fn load(path: &Path, config: &CoevolutionConfig) -> Result<CoevolutionRun> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    CoevolutionRun::from_bytes(&bytes, config).with_context(|| format!("in {}", path.display()))
}

fn save(run: &CoevolutionRun, out: &Path) -> Result<()> {
    write_atomic(&checkpoint_path(out), &run.to_bytes()?)?;
    write_atomic(
        &out.join("history.json"),
        serde_json::to_string(run.history())?.as_bytes(),
    )?;
    Ok(())
}

/// Runs (or resumes, or only analyses) the experiment and writes every output.
pub fn run(args: &CoevolveArgs) -> Result<()> {
    set_threads(args.threads)?;
    let config = args.config()?;
    if args.checkpoint_every == 0 || args.report_every == 0 {
        anyhow::bail!("--checkpoint-every and --report-every must be at least 1");
    }
    let _lock = berteam_arena::io::lock_folder(&args.out)?;
    let ckpt = checkpoint_path(&args.out);
    let resuming = args.analyze_only || crate::resume::from_checkpoint(&ckpt, args.resume)?;
    let mut run = if resuming {
        let mut c = config.clone();
        if args.analyze_only {
            // Analyse whatever the checkpoint reached, whatever --generations says.
            c.generations = usize::MAX;
        }
        let run = load(&ckpt, &c)?;
        eprintln!(
            "loaded {} (generation {})",
            ckpt.display(),
            run.generation()
        );
        run
    } else {
        CoevolutionRun::new(config.clone())?
    };
    if !args.analyze_only {
        train(&mut run, args)?;
    }
    if args.no_analysis {
        return Ok(());
    }
    analyze(&run, args)
}

fn train(run: &mut CoevolutionRun, args: &CoevolveArgs) -> Result<()> {
    let c = run.config().clone();
    eprintln!(
        "{} PPO agents{}{}, {} games per generation, generations {}..{}",
        c.ppo_agents,
        if c.dqn_agents == 0 {
            String::new()
        } else {
            format!(" + {} DQN", c.dqn_agents)
        },
        if c.fixed.is_empty() {
            String::new()
        } else {
            format!(" + {} fixed", c.fixed.len())
        },
        c.games_per_generation(),
        run.generation(),
        c.generations
    );
    let bar = progress(c.generations as u64, "generations");
    bar.set_position(run.generation() as u64);
    let started = Instant::now();
    let first = run.generation();
    while !run.finished() {
        let s = run.step_generation(&|| {})?;
        bar.inc(1);
        let g = run.generation();
        if g.is_multiple_of(args.checkpoint_every) || run.finished() {
            save(run, &args.out)?;
        }
        if g.is_multiple_of(args.report_every) {
            let all = &run.history().generations;
            let recent = &all[all.len().saturating_sub(args.report_every)..];
            let ties = recent.iter().map(|s| s.ties).sum::<usize>() as f64
                / recent.iter().map(|s| s.games).sum::<usize>().max(1) as f64;
            let ret = recent.iter().map(|s| s.mean_return).sum::<f64>() / recent.len() as f64;
            let per_gen = started.elapsed().as_secs_f64() / (g - first) as f64;
            let line = format!(
                "generation {g}: tie rate {ties:.2}, mean return {ret:.2}, captain-Elo spread {:.0}, \
                 clones so far {}, {:.2} s/generation",
                s.elo_spread,
                run.history().generations.iter().map(|s| s.clones).sum::<usize>(),
                per_gen
            );
            if bar.is_hidden() {
                eprintln!("{line}");
            } else {
                bar.println(line);
            }
        }
    }
    bar.finish_and_clear();
    save(run, &args.out)?;
    eprintln!(
        "generation {}: state digest {}",
        run.generation(),
        run.state_digest()?
    );
    Ok(())
}

fn analyze(run: &CoevolutionRun, args: &CoevolveArgs) -> Result<()> {
    let config = args.analysis();
    let n = run.members().len();
    let games = analysis_games(n, run.config().game.team_size, &config);
    let bar = progress(games as u64, "analysis games");
    let analysis = run.analyze(&config, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let out = &args.out;
    let text = report::markdown(&analysis);
    write_atomic(&out.join("figure2.md"), text.as_bytes())?;
    write_atomic(
        &out.join("results.json"),
        serde_json::to_string_pretty(&analysis)?.as_bytes(),
    )?;
    plots::coevolution_aggression(&out.join("aggression_vs_elo.png"), &analysis)?;
    plots::coevolution_type_mass(&out.join("team_types.png"), &analysis)?;
    plots::coevolution_occurrence(&out.join("occurrence_vs_elo.png"), &analysis)?;
    plots::coevolution_training(
        &out.join("training_curves.png"),
        run.history(),
        &analysis.type_names,
    )?;
    println!("{text}");
    println!(
        "analysis: {} games in {:.1} s; outputs in {}",
        analysis.games,
        analysis.seconds,
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: CoevolveArgs,
    }

    fn game(args: &[&str]) -> CtfConfig {
        let cli = Cli::try_parse_from([&["coevolve"][..], args].concat()).unwrap();
        cli.args.game().unwrap()
    }

    #[test]
    fn a_config_file_sets_what_it_names_and_flags_win_over_it() {
        let dir = std::env::temp_dir().join(format!("berteam-coevolve-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("game.json");
        std::fs::write(
            &file,
            r#"{"flag_keepout": 5.0, "untag_radius_patch": false}"#,
        )
        .unwrap();
        let path = file.to_str().unwrap();
        let recorded = d().game;
        assert_eq!(game(&[]), recorded, "no file: the recorded run's game");
        let from_file = game(&["--config", path]);
        assert_eq!(
            (from_file.flag_keepout, from_file.untag_radius_patch),
            (5.0, false)
        );
        assert_eq!(
            from_file.max_time, recorded.max_time,
            "keys it does not set keep the defaults"
        );
        let flags = game(&[
            "--config",
            path,
            "--flag-keepout",
            "10",
            "--untag-patch",
            "true",
        ]);
        assert_eq!((flags.flag_keepout, flags.untag_radius_patch), (10.0, true));
        std::fs::write(&file, r#"{"no_such_key": 1}"#).unwrap();
        let cli = Cli::try_parse_from(["coevolve", "--config", path]).unwrap();
        assert!(format!("{:#}", cli.args.game().unwrap_err()).contains("no_such_key"));
    }
}
