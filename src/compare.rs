//! `berteam compare`: the paper's Table 2 — the four hybrids of BERTeam or MCAA with
//! coevolution or MAP-Elites, each trained with checkpoints and `--resume`, then rated against
//! each other and the fixed teams.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use berteam_dqn::DqnTraining;
use berteam_experiments::comparison::algorithm_elo::{evaluation_games, AlgorithmElo};
use berteam_experiments::comparison::report::{self, markdown, table2, RunSummary, Table2};
use berteam_experiments::comparison::{
    evaluate_seed, AgentKind, Algorithm, ComparisonConfig, ComparisonRun, EvalConfig, IslandConfig,
};
use berteam_experiments::plots;
use berteam_io::write_atomic;

use crate::driver::{
    claim, drive, generation_steps, read_checkpoint, read_json, Cadence, RunFolder, CHECKPOINT,
};
use crate::network_args::NetworkArgs;
use crate::teams::{load_config, parse_widths};
use crate::tournament::{progress, set_threads};

fn d() -> ComparisonConfig {
    ComparisonConfig::new(Algorithm::TABLE2[0])
}

fn e() -> EvalConfig {
    EvalConfig::default()
}

/// The comparison's options; every default comes from the library (the research's setup).
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// Algorithms to run, comma-separated: berteam-coevolution, mcaa-coevolution,
    /// berteam-map-elites, mcaa-map-elites, and the grid-archive variants
    /// berteam-map-elites-grid, mcaa-map-elites-grid.
    #[arg(
        long,
        value_name = "LIST",
        default_value = "berteam-coevolution,mcaa-coevolution,berteam-map-elites,mcaa-map-elites"
    )]
    algorithms: String,
    /// Seeds, comma-separated (each runs every algorithm; Table 2 reports mean and spread).
    #[arg(long, value_name = "LIST", default_value = "0")]
    seeds: String,
    /// Generations per run (`--resume` may raise it).
    #[arg(long, default_value_t = d().generations)]
    generations: usize,
    /// Output folder: one sub-folder per seed and algorithm, and the table.
    #[arg(long, default_value = "out/compare")]
    out: PathBuf,
    /// Continue the runs in --out (same settings; --generations may grow).
    #[arg(long)]
    resume: bool,
    /// Only evaluate the checkpoints in --out.
    #[arg(long, conflicts_with = "resume")]
    evaluate_only: bool,
    /// Only merge these tables (`results.json` of earlier runs, each of its own seeds, the
    /// same algorithms at the same generation) into one in --out; nothing trains or plays.
    #[arg(long, value_name = "FILE", num_args = 1.., conflicts_with_all = ["resume", "evaluate_only", "algorithms", "seeds", "islands", "bootstrap"])]
    merge: Vec<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Generations between checkpoints.
    #[arg(long, default_value_t = 50)]
    checkpoint_every: usize,
    /// Islands: `kind:widths:agents` separated by `;`, kind `ppo` or `dqn`
    /// [default: the research's ppo:64,64:15;ppo:96,96:15;dqn:64,64:15;dqn:96,96:15].
    #[arg(long, value_name = "SPEC")]
    islands: Option<String>,
    /// A JSON file of game settings (keys of `mctf::CtfConfig`).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Games per generation.
    #[arg(long, default_value_t = d().games_per_generation)]
    games_per_generation: usize,
    /// Clones per generation.
    #[arg(long, default_value_t = d().breeding.clone_replacements)]
    clone_replacements: usize,
    /// Make the clones drawn every generation only every K-th (1: every one, the research's).
    #[arg(long, default_value_t = d().breeding.clone_every)]
    clone_every: u64,
    /// The agents the team selector puts in teams most often that are never replaced (0: none,
    /// the research's).
    #[arg(long, default_value_t = d().breeding.protect_partners)]
    protect_partners: usize,
    /// Agents younger than this (generations) are never replaced.
    #[arg(long, default_value_t = d().breeding.protect_new)]
    protect_new: u64,
    /// Top agents of an island by fitness never replaced.
    #[arg(long, default_value_t = d().breeding.elite_protection)]
    elite_protection: usize,
    /// Generations between team-selector updates.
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
    /// Exploration-noise half-life in generations (BERTeam runs).
    #[arg(long, default_value_t = d().team_training.noise_half_life)]
    noise_half_life: f64,
    /// Classic Elo step of the captains (BERTeam runs' fitness).
    #[arg(long, default_value_t = d().k_captain)]
    k_captain: f64,
    /// MCAA's island-logit step.
    #[arg(long, default_value_t = d().mcaa_update_rate)]
    mcaa_update_rate: f64,
    /// MCAA's fitness EMA rate.
    #[arg(long, default_value_t = d().fitness_rate)]
    fitness_rate: f64,
    /// MAP-Elites' niche radius in aggression.
    #[arg(long, default_value_t = d().niches.radius)]
    niche_radius: f64,
    /// The grid archive's cell width in log2(aggression).
    #[arg(long, default_value_t = d().niches.cell_width)]
    cell_width: f64,
    /// Games per opponent team when measuring an agent's aggression.
    #[arg(long, default_value_t = d().niches.trials)]
    behaviour_trials: usize,
    /// DQN's learning loop: `sb3` (proper: target sync, ε schedule) or `research` (one step
    /// per game, no target sync, §9.15).
    #[arg(long, default_value = "sb3")]
    dqn_training: String,
    /// DQN's replay buffer capacity.
    #[arg(long, default_value_t = d().dqn.buffer_size)]
    replay_buffer_capacity: usize,
    #[command(flatten)]
    network: NetworkArgs,
    /// Evaluation: games between each pair of algorithms.
    #[arg(long, default_value_t = e().games_per_pair)]
    games_per_pair: usize,
    /// Evaluation: games of each algorithm against each fixed team.
    #[arg(long, default_value_t = e().games_per_fixed)]
    games_per_fixed: usize,
    /// Evaluation: games per pairing and side of the fixed teams' tournament.
    #[arg(long, default_value_t = e().fixed_samples)]
    fixed_samples: usize,
    /// Evaluation: bootstrap resamples of the intervals.
    #[arg(long, default_value_t = e().bootstrap)]
    bootstrap: usize,
}

fn parse_islands(spec: &str) -> Result<Vec<IslandConfig>> {
    spec.split(';')
        .map(|part| {
            let fields: Vec<&str> = part.split(':').map(str::trim).collect();
            let [kind, widths, agents] = fields[..] else {
                bail!("--islands: {part:?} is not kind:widths:agents");
            };
            let kind = match kind {
                "ppo" => AgentKind::Ppo,
                "dqn" => AgentKind::Dqn,
                other => bail!("--islands: unknown agent kind {other:?} (ppo or dqn)"),
            };
            let agents = agents
                .parse()
                .with_context(|| format!("--islands: agents {agents:?}"))?;
            Ok(IslandConfig {
                kind,
                hidden: parse_widths(widths, "--islands")?,
                agents,
            })
        })
        .collect()
}

fn parse_list<T>(list: &str, what: &str, f: impl Fn(&str) -> Option<T>) -> Result<Vec<T>> {
    let items: Vec<T> = list
        .split(',')
        .map(|s| f(s.trim()).with_context(|| format!("{what}: {s:?} is not valid")))
        .collect::<Result<_>>()?;
    if items.is_empty() {
        bail!("{what}: empty list");
    }
    Ok(items)
}

impl CompareArgs {
    fn algorithms(&self) -> Result<Vec<Algorithm>> {
        let list = parse_list(&self.algorithms, "--algorithms", Algorithm::from_slug)?;
        if (1..list.len()).any(|i| list[..i].contains(&list[i])) {
            bail!("--algorithms: an algorithm is listed twice");
        }
        Ok(list)
    }

    fn seeds(&self) -> Result<Vec<u64>> {
        let seeds = parse_list(&self.seeds, "--seeds", |s| s.parse().ok())?;
        if (1..seeds.len()).any(|i| seeds[..i].contains(&seeds[i])) {
            bail!("--seeds: a seed is listed twice");
        }
        Ok(seeds)
    }

    fn config(&self, algorithm: Algorithm, seed: u64) -> Result<ComparisonConfig> {
        let mut c = ComparisonConfig::new(algorithm);
        c.game = load_config(self.config.as_deref())?;
        c.ppo.net.obs_len = c.game.obs_len();
        c.dqn.obs_len = c.game.obs_len();
        if let Some(spec) = &self.islands {
            c.islands = parse_islands(spec)?;
        }
        c.generations = self.generations;
        c.seed = seed;
        c.games_per_generation = self.games_per_generation;
        let b = &mut c.breeding;
        b.clone_replacements = self.clone_replacements;
        b.clone_every = self.clone_every;
        b.protect_partners = self.protect_partners;
        b.protect_new = self.protect_new;
        b.elite_protection = self.elite_protection;
        let t = &mut c.team_training;
        t.train_freq = self.train_freq;
        t.batch_size = self.batch_size;
        t.minibatch = self.minibatch;
        t.learning_rate = self.lr;
        t.capacity = self.capacity;
        t.noise_half_life = self.noise_half_life;
        c.k_captain = self.k_captain;
        c.mcaa_update_rate = self.mcaa_update_rate;
        c.fitness_rate = self.fitness_rate;
        c.niches.radius = self.niche_radius;
        c.niches.cell_width = self.cell_width;
        c.niches.trials = self.behaviour_trials;
        c.dqn.training = DqnTraining::from_slug(&self.dqn_training).with_context(|| {
            format!(
                "--dqn-training: {:?} is not sb3 or research",
                self.dqn_training
            )
        })?;
        c.dqn.buffer_size = self.replay_buffer_capacity;
        c.model = self.network.config(c.population());
        c.validate()?;
        Ok(c)
    }

    fn eval(&self) -> Result<EvalConfig> {
        if self.games_per_pair == 0 && self.games_per_fixed == 0 {
            bail!("--games-per-pair and --games-per-fixed cannot both be 0");
        }
        if !(1..=100_000).contains(&self.bootstrap) || self.fixed_samples == 0 {
            bail!("--bootstrap must be in 1..=100000 and --fixed-samples at least 1");
        }
        Ok(EvalConfig {
            games_per_pair: self.games_per_pair,
            games_per_fixed: self.games_per_fixed,
            fixed_samples: self.fixed_samples,
            bootstrap: self.bootstrap,
        })
    }
}

fn run_dir(out: &Path, seed: u64, algorithm: Algorithm) -> PathBuf {
    out.join(format!("seed-{seed}")).join(algorithm.slug())
}

fn load(dir: &Path, config: &ComparisonConfig) -> Result<ComparisonRun> {
    let bytes = read_checkpoint(dir)?;
    ComparisonRun::from_bytes(&bytes, config)
        .with_context(|| format!("in {}", dir.join(CHECKPOINT).display()))
}

generation_steps!(ComparisonRun);

/// Trains (or resumes) one run to its end.
fn train(config: ComparisonConfig, dir: &Path, args: &CompareArgs) -> Result<ComparisonRun> {
    // One run per folder at a time; other algorithms may train into the same --out at once.
    let folder = RunFolder::lock(dir, "compare")?;
    let mut run = match folder.resume_from(args.resume)? {
        Some(bytes) => ComparisonRun::from_bytes(&bytes, &config)
            .with_context(|| format!("in {}", folder.checkpoint().display()))?,
        None => ComparisonRun::new(config.clone())?,
    };
    let name = format!("{} (seed {})", config.algorithm.name(), config.seed);
    if run.finished() {
        eprintln!(
            "{name}: already at generation {}, state digest {}",
            run.generation(),
            run.state_digest()?
        );
        return Ok(run);
    }
    eprintln!(
        "{name}: generations {}..{}",
        run.generation(),
        config.generations
    );
    let started = Instant::now();
    let first = run.generation();
    let cadence = Cadence::Steps(args.checkpoint_every);
    drive(&mut run, &folder, cadence, "generations", |_, _| {})?;
    eprintln!(
        "{name}: {:.2} s/generation, state digest {}",
        started.elapsed().as_secs_f64() / (run.generation() - first).max(1) as f64,
        run.state_digest()?
    );
    Ok(run)
}

/// Runs every algorithm for every seed, then the evaluation, and writes the table.
pub fn run(args: &CompareArgs) -> Result<()> {
    if !args.merge.is_empty() {
        return merge(&args.merge, &args.out);
    }
    set_threads(args.threads)?;
    if args.checkpoint_every == 0 {
        bail!("--checkpoint-every must be at least 1");
    }
    let (algorithms, seeds, eval) = (args.algorithms()?, args.seeds()?, args.eval()?);
    let configs = seeds
        .iter()
        .map(|&s| {
            algorithms
                .iter()
                .map(|&a| args.config(a, s))
                .collect::<Result<Vec<_>>>()
        })
        .collect::<Result<Vec<_>>>()?;
    claim(&args.out, "compare")?;
    if args.resume {
        check_saved(args, &seeds, &configs)?;
    }
    if !args.evaluate_only {
        for (seed, cs) in seeds.iter().zip(&configs) {
            for c in cs {
                train(c.clone(), &run_dir(&args.out, *seed, c.algorithm), args)?;
            }
        }
    }
    let (evaluations, times, generations) = evaluate_all(args, &seeds, &configs, &eval)?;
    write_table(
        &table2(
            &algorithms,
            generations,
            &seeds,
            evaluations,
            &times,
            // Every config has the one `--dqn-training`, game and islands; the lists are
            // never empty.
            configs[0][0].dqn.training,
        )
        .with_setup(&configs[0][0]),
        &args.out,
    )
}

/// `--resume`: every saved run loads before any trains (a damaged last one would otherwise be
/// found only after hours of training the others).
fn check_saved(args: &CompareArgs, seeds: &[u64], configs: &[Vec<ComparisonConfig>]) -> Result<()> {
    for (seed, cs) in seeds.iter().zip(configs) {
        for c in cs {
            let dir = run_dir(&args.out, *seed, c.algorithm);
            if dir.join(CHECKPOINT).exists() {
                load(&dir, c)?;
            }
        }
    }
    Ok(())
}

/// Each seed's evaluation of its saved runs, its timings, and the fewest generations any run
/// reached.
fn evaluate_all(
    args: &CompareArgs,
    seeds: &[u64],
    configs: &[Vec<ComparisonConfig>],
    eval: &EvalConfig,
) -> Result<(Vec<AlgorithmElo>, Vec<Vec<RunSummary>>, usize)> {
    let (mut evaluations, mut times) = (Vec::new(), Vec::new());
    let mut generations = usize::MAX;
    for (seed, cs) in seeds.iter().zip(configs) {
        let runs = cs
            .iter()
            .map(|c| {
                let mut c = c.clone();
                if args.evaluate_only {
                    c.generations = usize::MAX;
                }
                load(&run_dir(&args.out, *seed, c.algorithm), &c)
            })
            .collect::<Result<Vec<_>>>()?;
        generations = generations.min(runs.iter().map(|r| r.generation()).min().unwrap_or(0));
        for r in runs.iter().filter(|r| r.generation() != args.generations) {
            eprintln!(
                "note: {} (seed {seed}) is evaluated at its checkpoint's generation {}, not \
                 --generations {}",
                r.config().algorithm.name(),
                r.generation(),
                args.generations
            );
        }
        let k = runs[0].config().game.team_size;
        let bar = progress(
            evaluation_games(runs.len(), k, eval) as u64,
            &format!("evaluation games, seed {seed}"),
        );
        let (result, t) = evaluate_seed(&runs, eval, *seed, &|| bar.inc(1))?;
        bar.finish_and_clear();
        times.push(t);
        evaluations.push(result);
    }
    Ok((evaluations, times, generations))
}

/// `--merge`: the tables in `files` as one, written to `out`.
fn merge(files: &[PathBuf], out: &Path) -> Result<()> {
    let parts = files
        .iter()
        .map(|f| read_json(f, "a Table 2 results file"))
        .collect::<Result<Vec<Table2>>>()?;
    claim(out, "compare")?;
    write_table(&report::merge(&parts)?, out)
}

/// Writes `table2.md`, `results.json` and the plot to `out`, and prints the table.
fn write_table(table: &Table2, out: &Path) -> Result<()> {
    let text = markdown(table);
    write_atomic(&out.join("table2.md"), text.as_bytes())?;
    write_atomic(
        &out.join("results.json"),
        serde_json::to_string_pretty(table)?.as_bytes(),
    )?;
    plots::table2(&out.join("table2.png"), table)?;
    println!("{text}");
    println!("outputs in {}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn islands_parse_and_bad_specs_are_named() {
        let i = parse_islands("ppo:64,64:15; dqn:32:2").unwrap();
        assert_eq!(i[1].label(), "DQN[32]");
        assert_eq!(i[1].agents, 2);
        let e = parse_islands("sac:64:3").unwrap_err().to_string();
        assert!(e.contains("sac"), "{e}");
        assert!(parse_islands("ppo:64").is_err());
    }
}
