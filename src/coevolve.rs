//! `berteam coevolve`: PPO agents coevolving with BERTeam (paper Figure 2), with checkpoints,
//! `--resume` and the Figure 2 analysis.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::network_args::NetworkArgs;
use anyhow::{bail, Context, Result};
use berteam_experiments::coevolution::analysis::{analysis_games, Analysis};
use berteam_experiments::coevolution::summary::{self, SeedTargets};
use berteam_experiments::coevolution::timeline;
use berteam_experiments::coevolution::{
    report, AnalysisConfig, CoevolutionConfig, CoevolutionRun, History, Preset,
};
use berteam_experiments::plots;
use berteam_experiments::population::Scoring;
use berteam_io::write_atomic;
use berteam_ppo::Potential;

use crate::driver::{drive, generation_steps, println, read_json, Cadence, RunFolder};
use crate::teams::{parse_agents, parse_widths};
use crate::tournament::{progress, set_threads};
use mctf::CtfConfig;

/// The presets of `--preset` (the library's [`Preset`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum PresetArg {
    /// The research's recorded run as always run here (keepout 15, untag patch, timeout
    /// bootstrapped, no shaping): its digests do not change.
    Recorded,
    /// The study's setting (docs/coevolve/study.md): keepout 5, no untag patch, the timeout
    /// terminal as in the research's rollouts, potential-based shaping of weight 1.
    Capture,
}

/// The potentials of `--shaping-potential` (the library's [`Potential`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PotentialArg {
    /// The player's own distances.
    Own,
    /// The team's: its member nearest the opponents' flag, or its carrier.
    Team,
    /// The team's minus the opponents' (zero-sum between the teams: defending earns it too).
    ZeroSum,
}

/// The rating scales of `--scoring` (the library's [`Scoring`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ScoringArg {
    /// This project's maximum-likelihood scale.
    Mle,
    /// The research's scale.
    Research,
}

impl From<PresetArg> for Preset {
    fn from(p: PresetArg) -> Self {
        match p {
            PresetArg::Recorded => Preset::Recorded,
            PresetArg::Capture => Preset::Capture,
        }
    }
}

/// The run's options. Every setting left out takes the preset's value (`--print-config`
/// shows them all); the presets live in the library (`coevolution::Preset`).
#[derive(Debug, Clone, clap::Args)]
pub struct CoevolveArgs {
    /// The settings to start from; every option given overrides the preset's value.
    #[arg(long, value_enum, default_value = "capture")]
    preset: PresetArg,
    /// Print the resolved settings as JSON and exit (with --analyze-only, those saved in the
    /// checkpoint in --out).
    #[arg(long)]
    print_config: bool,
    /// Generations to run (the paper's count; `--resume` may raise it).
    #[arg(long)]
    generations: Option<usize>,
    /// Seed of the run.
    #[arg(long)]
    seed: Option<u64>,
    /// Output folder (checkpoint, history, analysis, plots).
    #[arg(long, default_value = "out/coevolve")]
    out: PathBuf,
    /// Continue from the checkpoint in --out (same settings; --generations may grow).
    #[arg(long)]
    resume: bool,
    /// Only analyse the checkpoint in --out (no training), with the settings it was trained
    /// with: the training options need not be repeated and are not used.
    #[arg(long, conflicts_with_all = ["resume", "no_analysis"])]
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
    #[arg(long)]
    ppo_agents: Option<usize>,
    /// DQN agents in the population, after the PPO agents (ε-greedy explorers, as Table 2's
    /// DQN islands; SB3's DQN with a 10,000-transition replay). Clones stay within a kind.
    #[arg(long)]
    dqn_agents: Option<usize>,
    /// The last N PPO agents shape their rewards for defending (the opponents' team
    /// potential negated: keeping them from the own flag pays) instead of by
    /// `--shaping-potential`; clones stay within a role. Needs shaping (the capture preset's).
    #[arg(long, value_name = "N")]
    defence_agents: Option<usize>,
    /// Fixed-policy members (agent indices 0-6, e.g. 0,2,5), never cloned or replaced.
    #[arg(long, value_name = "LIST")]
    fixed: Option<String>,
    /// A JSON file of game settings (keys of `mctf::CtfConfig`): the keys it sets replace the
    /// preset's game, and --flag-keepout and --untag-patch, when given, replace the file's.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Flag keepout radius in metres [default: the --config file's, else the preset's].
    #[arg(long)]
    flag_keepout: Option<f64>,
    /// The untag-radius patch the recorded run assumed (catch + keepout) [default: the
    /// --config file's, else the preset's].
    #[arg(long, action = clap::ArgAction::Set)]
    untag_patch: Option<bool>,
    /// Agents younger than this (generations) are never replaced.
    #[arg(long)]
    protect_new: Option<u64>,
    /// Probability per eligible agent and generation of a fresh replacement.
    #[arg(long)]
    mutation_prob: Option<f64>,
    /// Clones per generation.
    #[arg(long)]
    clone_replacements: Option<usize>,
    /// Make the clones drawn every generation only every K-th (1: every one, the research's).
    #[arg(long)]
    clone_every: Option<u64>,
    /// The agents BERTeam puts in teams most often that are never replaced (0: none, the
    /// research's).
    #[arg(long)]
    protect_partners: Option<usize>,
    /// Also never replace BERTeam's favourite partners recorded at the last N probes (one a
    /// probe; needs --probe-every > 0; 0: none, the research's).
    #[arg(long, value_name = "N")]
    protect_probed_partners: Option<usize>,
    /// Top agents by captain Elo never replaced.
    #[arg(long)]
    elite_protection: Option<usize>,
    /// Push a replaced agent's rollout buffer into its clone (the research's bug, §9.17).
    #[arg(long)]
    push_old_rollout: bool,
    /// Generations between BERTeam updates.
    #[arg(long)]
    train_freq: Option<usize>,
    /// Samples per BERTeam update.
    #[arg(long)]
    batch_size: Option<usize>,
    /// Minibatch size of a BERTeam update.
    #[arg(long)]
    minibatch: Option<usize>,
    /// BERTeam's learning rate.
    #[arg(long)]
    lr: Option<f64>,
    /// BERTeam's buffer capacity.
    #[arg(long)]
    capacity: Option<usize>,
    /// Inverse-probability weights with this cap (off unless given; v3 used 13).
    #[arg(long)]
    ipw_cap: Option<f64>,
    /// Also train a rater: a second BERTeam on the same outcomes weighted by inverse formation
    /// probability with this cap, forming no teams (the training is unchanged); the analysis
    /// reports its selection beside BERTeam's (off unless given).
    #[arg(long, value_name = "CAP")]
    rater_ipw_cap: Option<f64>,
    /// Also train a rater that learns instead from K extra games a generation between
    /// uniformly formed teams (nobody learns from them: the training is unchanged); the
    /// analysis reports its selection beside BERTeam's (0, the default: none).
    #[arg(long, value_name = "K")]
    rater_games: Option<usize>,
    /// BERTeam learns from K extra games a generation between uniformly formed teams instead
    /// of from the training games, which it still forms (0, the default: from the training
    /// games, as the research's).
    #[arg(long, value_name = "K")]
    berteam_games: Option<usize>,
    /// The rater's buffer capacity (default: BERTeam's).
    #[arg(long, value_name = "N")]
    rater_capacity: Option<usize>,
    /// Samples per rater update (default: BERTeam's).
    #[arg(long, value_name = "N")]
    rater_batch_size: Option<usize>,
    /// Age decay of BERTeam's buffer, half-life in pushes (off unless given).
    #[arg(long)]
    buffer_half_life: Option<f64>,
    /// Outcomes BERTeam's buffer keeps: those above this (0.5: wins only, as the original;
    /// e.g. 0.25 keeps ties too).
    #[arg(long)]
    min_outcome: Option<f64>,
    /// Exploration-noise half-life in generations.
    #[arg(long)]
    noise_half_life: Option<f64>,
    /// Classic Elo step of the captains.
    #[arg(long)]
    k_captain: Option<f64>,
    /// Classic Elo step of every member.
    #[arg(long)]
    k_member: Option<f64>,
    #[command(flatten)]
    network: NetworkArgs,
    /// PPO learning rate.
    #[arg(long)]
    ppo_lr: Option<f32>,
    /// PPO transitions per update.
    #[arg(long)]
    n_steps: Option<usize>,
    /// PPO minibatch size.
    #[arg(long)]
    ppo_minibatch: Option<usize>,
    /// PPO epochs per update.
    #[arg(long)]
    ppo_epochs: Option<usize>,
    /// PPO entropy coefficient.
    #[arg(long)]
    ent_coef: Option<f32>,
    /// At the 420-step time limit, bootstrap the last reward with `γ·V(final observation)`
    /// (SB3's time-limit handling); `false` treats the timeout as terminal, as the research's
    /// runs do (Pyquaticus 847b reports no truncation to SB3).
    #[arg(long, action = clap::ArgAction::Set)]
    timeout_bootstrap: Option<bool>,
    /// Weight of a potential-based shaping reward (distance to the opponents' flag, then to
    /// home while carrying; it keeps the optimal policy). 0: off.
    #[arg(long)]
    potential_shaping: Option<f32>,
    /// Whose distances the shaping potential measures: `own` (the player's), `team` (the
    /// team member nearest the opponents' flag, or the carrier: one attacker earns it for
    /// the team, so a teammate may defend) or `zero-sum` (the team's minus the opponents',
    /// so keeping them from the own flag earns it too) [default: the preset's, own].
    #[arg(long, value_enum)]
    shaping_potential: Option<PotentialArg>,
    /// Hidden layer sizes of the PPO policy and value networks (the presets': 64,64).
    #[arg(long, value_name = "LIST")]
    hidden: Option<String>,
    /// Generations between the aggression snapshots of the training curves (0: none).
    #[arg(long)]
    snapshot_every: Option<usize>,
    /// Generations between the probes of BERTeam's teams against the 28 fixed teams (win,
    /// tie and loss counts in history.json; 0: none).
    #[arg(long)]
    probe_every: Option<usize>,
    /// Teams each probe samples from BERTeam.
    #[arg(long)]
    probe_teams: Option<usize>,
    /// Analysis: games per (team, fixed team) pairing and per aggression opponent.
    #[arg(long, default_value_t = AnalysisConfig::default().trials)]
    trials: usize,
    /// Analysis: games per pairing and side of the fixed teams' tournament.
    #[arg(long, default_value_t = AnalysisConfig::default().fixed_samples)]
    fixed_samples: usize,
    /// Analysis: the rating scale. `mle` (this project's: fixed teams rated in the run's game,
    /// maximum-likelihood fits, random sides); `research` (the paper's: fixed teams rated in a
    /// keepout-5 tournament by the research's fit, the team always blue, online steps of 0.1),
    /// written to figure2-research.md and results-research.json.
    #[arg(long, value_enum, default_value = "mle")]
    scoring: ScoringArg,
    /// Analysis: games each team starts against a uniformly drawn other team of the
    /// population, for its in-population rating beside the true Elo (0: none).
    #[arg(long, default_value_t = AnalysisConfig::default().population_games)]
    population_games: usize,
    /// Skip the analysis at the end of training.
    #[arg(long)]
    no_analysis: bool,
}

impl CoevolveArgs {
    /// The game: the preset's, the keys of `--config` over it, `--flag-keepout` and
    /// `--untag-patch` over both.
    fn game(&self, preset: CtfConfig) -> Result<CtfConfig> {
        let mut game = match &self.config {
            None => preset,
            Some(path) => {
                let text = berteam_io::read_text(path)?;
                CtfConfig::from_json_over(&preset, &text)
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

    /// The preset's settings with every option given over them.
    fn config(&self) -> Result<CoevolutionConfig> {
        let mut c = Preset::from(self.preset).config();
        c.game = self.game(c.game.clone())?;
        // The networks' input follows the game (its team size sets the observation).
        c.ppo.net.obs_len = c.game.obs_len();
        if let Some(list) = &self.fixed {
            c.fixed = if list.trim().is_empty() {
                Vec::new()
            } else {
                parse_agents(list, "--fixed")?
            };
        }
        // A value given replaces the preset's (an optional setting's as `Some`, turning it on).
        macro_rules! set {
            ($($field:expr => $arg:expr),* $(,)?) => {
                $(if let Some(v) = $arg.clone() {
                    $field = v;
                })*
            };
        }
        set! {
            c.generations => self.generations,
            c.ppo_agents => self.ppo_agents,
            c.seed => self.seed,
            c.dqn_agents => self.dqn_agents,
            c.defence_agents => self.defence_agents,
            c.breeding.protect_new => self.protect_new,
            c.breeding.mutation_prob => self.mutation_prob,
            c.breeding.clone_replacements => self.clone_replacements,
            c.breeding.clone_every => self.clone_every,
            c.breeding.protect_partners => self.protect_partners,
            c.breeding.elite_protection => self.elite_protection,
            c.team_training.train_freq => self.train_freq,
            c.team_training.batch_size => self.batch_size,
            c.team_training.minibatch => self.minibatch,
            c.team_training.learning_rate => self.lr,
            c.team_training.capacity => self.capacity,
            c.team_training.noise_half_life => self.noise_half_life,
            c.team_training.min_outcome => self.min_outcome,
            c.k_captain => self.k_captain,
            c.k_member => self.k_member,
            c.ppo.adam.learning_rate => self.ppo_lr,
            c.ppo.n_steps => self.n_steps,
            c.ppo.minibatch => self.ppo_minibatch,
            c.ppo.n_epochs => self.ppo_epochs,
            c.ppo.ent_coef => self.ent_coef,
            c.ppo.timeout_bootstrap => self.timeout_bootstrap,
            c.ppo.potential_shaping => self.potential_shaping,
            c.snapshot_every => self.snapshot_every,
            c.probe_every => self.probe_every,
            c.probe_teams => self.probe_teams,
            c.protect_probed_partners => self.protect_probed_partners,
            c.rater_games => self.rater_games,
            c.berteam_games => self.berteam_games,
            c.team_training.ipw_cap => self.ipw_cap.map(Some),
            c.team_training.buffer_half_life => self.buffer_half_life.map(Some),
            c.rater_ipw_cap => self.rater_ipw_cap.map(Some),
            c.rater_capacity => self.rater_capacity.map(Some),
            c.rater_batch_size => self.rater_batch_size.map(Some),
        }
        self.set_learners(&mut c)?;
        c.model = self.network.config(c.population());
        c.validate()?;
        Ok(c)
    }

    /// The options of the learners that are not plain values: the potential, the rollout
    /// pushed into clones, the hidden layers.
    fn set_learners(&self, c: &mut CoevolutionConfig) -> Result<()> {
        if let Some(p) = self.shaping_potential {
            c.ppo.shaping_potential = match p {
                PotentialArg::Own => Potential::Own,
                PotentialArg::Team => Potential::Team,
                PotentialArg::ZeroSum => Potential::ZeroSum,
            };
        }
        if self.push_old_rollout {
            c.breeding.push_old_rollout = true;
        }
        if let Some(list) = &self.hidden {
            let hidden = parse_widths(list, "--hidden")?;
            c.ppo.net.policy_hidden = hidden.clone();
            c.ppo.net.value_hidden = hidden;
        }
        Ok(())
    }

    fn analysis(&self) -> AnalysisConfig {
        AnalysisConfig {
            trials: self.trials,
            fixed_samples: self.fixed_samples,
            scoring: match self.scoring {
                ScoringArg::Mle => Scoring::Mle,
                ScoringArg::Research => Scoring::Research,
            },
            population_games: self.population_games,
        }
    }
}

generation_steps!(CoevolutionRun);

/// The settings of a bare `berteam coevolve` (to tell whether a command line set any).
fn defaults() -> Result<CoevolutionConfig> {
    use clap::Parser;
    #[derive(Parser)]
    struct Bare {
        #[command(flatten)]
        args: CoevolveArgs,
    }
    Bare::try_parse_from(["coevolve"])?.args.config()
}

/// Runs (or resumes, or only analyses) the experiment and writes every output.
pub fn run(args: &CoevolveArgs) -> Result<()> {
    set_threads(args.threads)?;
    let config = args.config()?;
    if args.print_config {
        let shown = if args.analyze_only {
            // What the analysis would use: the run's own settings.
            let bytes = crate::driver::read_checkpoint(&args.out)?;
            CoevolutionRun::saved_config(&bytes)?
        } else {
            config
        };
        println!("{}", serde_json::to_string_pretty(&shown)?);
        return Ok(());
    }
    if args.checkpoint_every == 0 || args.report_every == 0 {
        anyhow::bail!("--checkpoint-every and --report-every must be at least 1");
    }
    if !args.no_analysis {
        args.analysis()
            .validate(config.population(), config.game.team_size)?;
    }
    let folder = RunFolder::lock(&args.out, "coevolve")?;
    let saved = if args.analyze_only {
        Some(folder.read_checkpoint()?)
    } else {
        folder.resume_from(args.resume)?
    };
    let mut run = match saved {
        Some(bytes) => {
            let mut c = config.clone();
            if args.analyze_only {
                // Analyse the run as it was trained, whatever the training options say, and
                // whatever generation it reached.
                c = CoevolutionRun::saved_config(&bytes)
                    .with_context(|| format!("in {}", folder.checkpoint().display()))?;
                if !c.trains_as(&config) && config != defaults()? {
                    eprintln!(
                        "note: the run is analysed with the settings saved in its checkpoint; \
                         the training settings given on this command line differ from them and \
                         are not used"
                    );
                }
                c.generations = usize::MAX;
            }
            let ckpt = folder.checkpoint();
            let run = CoevolutionRun::from_bytes(&bytes, &c)
                .with_context(|| format!("in {}", ckpt.display()))?;
            eprintln!(
                "loaded {} (generation {})",
                ckpt.display(),
                run.generation()
            );
            run
        }
        None => CoevolutionRun::new(config.clone())?,
    };
    if !args.analyze_only {
        train(&mut run, &folder, args)?;
    }
    if args.no_analysis {
        return Ok(());
    }
    analyze(&run, args)
}

fn train(run: &mut CoevolutionRun, folder: &RunFolder, args: &CoevolveArgs) -> Result<()> {
    let c = run.config().clone();
    eprintln!(
        "{} PPO agents{}{}{}, {} games per generation, generations {}..{}",
        c.ppo_agents,
        if c.defence_agents == 0 {
            String::new()
        } else {
            format!(" ({} shaped to defend)", c.defence_agents)
        },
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
    let started = Instant::now();
    let first = run.generation();
    let cadence = Cadence::Steps(args.checkpoint_every);
    drive(run, folder, cadence, "generations", |run, bar| {
        let g = run.generation();
        if g.is_multiple_of(args.report_every) {
            let per_gen = started.elapsed().as_secs_f64() / (g - first) as f64;
            println(bar, report_line(run, args.report_every, per_gen));
        }
    })?;
    eprintln!(
        "generation {}: state digest {}",
        run.generation(),
        run.state_digest()?
    );
    Ok(())
}

/// The progress line of generation `g`: the last `window` generations' tie rate and return,
/// the Elo spread, the clones so far, the latest probe (if one ran in the window) with
/// BERTeam's favourite partner then, and the window's mean policy entropy.
fn report_line(run: &CoevolutionRun, window: usize, per_gen: f64) -> String {
    let g = run.generation();
    let all = &run.history().generations;
    let recent = &all[all.len().saturating_sub(window)..];
    let ties = recent.iter().map(|s| s.ties).sum::<usize>() as f64
        / recent.iter().map(|s| s.games).sum::<usize>().max(1) as f64;
    let ret = recent.iter().map(|s| s.mean_return).sum::<f64>() / recent.len().max(1) as f64;
    let spread = recent.last().map_or(0.0, |s| s.elo_spread);
    let probe = run
        .history()
        .probes
        .last()
        .filter(|p| p.generation + window > g)
        .map_or(String::new(), |p| {
            let [w, t, l] = p.record;
            let partner = run
                .history()
                .partners
                .last()
                .filter(|q| q.generation == p.generation);
            let partner = partner.map_or(String::new(), |q| {
                format!(
                    ", BERTeam's partner {} in {:.0} % of teams",
                    q.agent,
                    100.0 * q.share
                )
            });
            format!(", probe won/tied/lost {w}/{t}/{l}{partner}")
        });
    let clones = all.iter().map(|s| s.clones).sum::<usize>();
    let entropy: Vec<f64> = run
        .history()
        .policy_entropy
        .iter()
        .filter(|(gen, _)| gen + window >= g)
        .map(|&(_, h)| h)
        .collect();
    let entropy = if entropy.is_empty() {
        String::new()
    } else {
        let mean = entropy.iter().sum::<f64>() / entropy.len() as f64;
        format!(", policy entropy {mean:.2}")
    };
    format!(
        "generation {g}: tie rate {ties:.2}, mean return {ret:.2}, captain-Elo spread {spread:.0}, \
         clones so far {clones}{probe}{entropy}, {per_gen:.2} s/generation"
    )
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
    let suffix = match config.scoring {
        Scoring::Mle => "",
        Scoring::Research => "-research",
    };
    write_atomic(&out.join(format!("figure2{suffix}.md")), text.as_bytes())?;
    write_atomic(
        &out.join(format!("results{suffix}.json")),
        serde_json::to_string_pretty(&analysis)?.as_bytes(),
    )?;
    if config.scoring == Scoring::Research {
        // The plots and the training curves are the maximum-likelihood run's.
        println!("{text}");
        return Ok(());
    }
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

/// What `coevolve-summary` and `coevolve-history` read, for their errors.
const OUTPUT: &str = "a coevolution output";

/// `berteam coevolve-summary`: the Figure 2 targets of every run folder, and their spread.
pub fn summary(runs: &[PathBuf], out: Option<&Path>) -> Result<()> {
    let mut targets = Vec::with_capacity(runs.len());
    let mut first: Option<(usize, Scoring)> = None;
    let real = |d: &PathBuf| std::fs::canonicalize(d).unwrap_or_else(|_| d.clone());
    for (i, dir) in runs.iter().enumerate() {
        if runs[..i].iter().any(|d| real(d) == real(dir)) {
            bail!("{} is listed twice: each run counts once", dir.display());
        }
        let analysis: Analysis = read_json(&dir.join("results.json"), OUTPUT)?;
        // Targets of other team sizes or scoring scales do not average.
        let setup = (analysis.best_team.len(), analysis.config.scoring);
        match first {
            None => first = Some(setup),
            Some(f) if f != setup => bail!(
                "{} analyses teams of {} with --scoring {}, the first run teams of {} with \
                 --scoring {}: such runs are not summarised together",
                dir.display(),
                setup.0,
                setup.1.slug(),
                f.0,
                f.1.slug()
            ),
            Some(_) => {}
        }
        let history: History = read_json(&dir.join("history.json"), OUTPUT)?;
        if history.generations.len() != analysis.generation {
            bail!(
                "{}: results.json analyses generation {}, but history.json reaches generation \
                 {} (run `berteam coevolve --analyze-only` on it again)",
                dir.display(),
                analysis.generation,
                history.generations.len()
            );
        }
        let label = dir
            .file_name()
            .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into());
        targets.push(SeedTargets::of(&label, &analysis, &history));
    }
    let text = summary::markdown(&targets);
    if let Some(path) = out {
        write_atomic(path, text.as_bytes())?;
        write_atomic(
            &path.with_extension("json"),
            serde_json::to_string_pretty(&targets)?.as_bytes(),
        )?;
    }
    print!("{text}");
    Ok(())
}

/// `berteam coevolve-history`: each run's history in blocks of `every` generations.
pub fn history(runs: &[PathBuf], every: usize) -> Result<()> {
    for dir in runs {
        let history: History = read_json(&dir.join("history.json"), OUTPUT)?;
        let blocks = timeline::blocks(&history, every);
        println!("## {}\n\n{}", dir.display(), timeline::markdown(&blocks));
    }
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

    fn config(args: &[&str]) -> CoevolutionConfig {
        let cli = Cli::try_parse_from([&["coevolve"][..], args].concat()).unwrap();
        cli.args.config().unwrap()
    }

    fn game(args: &[&str]) -> CtfConfig {
        config(args).game
    }

    #[test]
    fn a_preset_gives_every_default_and_options_override_it() {
        assert_eq!(
            config(&[]),
            Preset::Capture.config(),
            "the study's setting by default"
        );
        assert_eq!(config(&["--preset", "recorded"]), Preset::Recorded.config());
        let capture = config(&["--preset", "capture"]);
        assert_eq!(capture, Preset::Capture.config());
        assert_ne!(capture, Preset::Recorded.config());
        let c = config(&[
            "--preset",
            "capture",
            "--potential-shaping",
            "0",
            "--ppo-agents",
            "10",
            "--dqn-agents",
            "4",
            "--fixed",
            "0,2",
            "--protect-probed-partners",
            "3",
        ]);
        assert_eq!(
            c.ppo.potential_shaping, 0.0,
            "an option overrides the preset"
        );
        assert!(
            !c.ppo.timeout_bootstrap,
            "what is not given stays the preset's"
        );
        assert_eq!(c.game.flag_keepout, 5.0);
        assert_eq!((c.ppo_agents, c.dqn_agents, c.fixed.len()), (10, 4, 2));
        assert_eq!(c.protect_probed_partners, 3);
        assert_eq!(c.model.num_agents, 16, "BERTeam covers every member");
        let c = config(&["--defence-agents", "5"]);
        assert_eq!(c.defence_agents, 5);
        assert!(c.is_defence_slot(45) && !c.is_defence_slot(44) && !c.is_defence_slot(50));
        // A 3v3 game from a file: the networks' input follows it.
        let dir = std::env::temp_dir().join(format!("berteam-coevolve-3v3-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("game.json");
        std::fs::write(&file, r#"{"team_size": 3}"#).unwrap();
        let c = config(&["--preset", "capture", "--config", file.to_str().unwrap()]);
        assert_eq!(c.ppo.net.obs_len, c.game.obs_len());
        assert_eq!(c.game.team_size, 3);
    }

    #[test]
    fn a_config_file_sets_what_it_names_and_flags_win_over_it() {
        let dir = std::env::temp_dir().join(format!("berteam-coevolve-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("game.json");
        std::fs::write(
            &file,
            r#"{"flag_keepout": 10.0, "untag_radius_patch": true}"#,
        )
        .unwrap();
        let path = file.to_str().unwrap();
        let preset = Preset::default().config().game;
        assert_eq!(game(&[]), preset, "no file: the preset's game");
        let from_file = game(&["--config", path]);
        assert_eq!(
            (from_file.flag_keepout, from_file.untag_radius_patch),
            (10.0, true)
        );
        assert_eq!(
            from_file.max_time, preset.max_time,
            "keys it does not set keep the defaults"
        );
        let flags = game(&[
            "--config",
            path,
            "--flag-keepout",
            "12",
            "--untag-patch",
            "false",
        ]);
        assert_eq!(
            (flags.flag_keepout, flags.untag_radius_patch),
            (12.0, false)
        );
        std::fs::write(&file, r#"{"no_such_key": 1}"#).unwrap();
        let cli = Cli::try_parse_from(["coevolve", "--config", path]).unwrap();
        assert!(format!("{:#}", cli.args.config().unwrap_err()).contains("no_such_key"));
        // A repeated key is refused (a map would keep its last value), a wrong type names
        // its key, and the file is named.
        for (text, needle) in [
            (r#"{"max_time": 1, "max_time": 2}"#, "duplicate field"),
            (r#"{"max_time": "abc"}"#, "\"max_time\""),
        ] {
            std::fs::write(&file, text).unwrap();
            let cli = Cli::try_parse_from(["coevolve", "--config", path]).unwrap();
            let err = format!("{:#}", cli.args.config().unwrap_err());
            assert!(err.contains(needle) && err.contains(path), "{err}");
        }
    }
}
