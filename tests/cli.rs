//! End-to-end tests of the `berteam` binary.

use std::path::{Path, PathBuf};
use std::process::Command;

fn berteam(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_berteam"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Starts the run `args()` gives at each fraction of `elapsed` and SIGKILLs it then if it is
/// still running; returns how many runs were killed.
fn kill_at(
    elapsed: std::time::Duration,
    fractions: &[f64],
    args: impl Fn() -> Vec<String>,
) -> usize {
    let mut kills = 0;
    for &fraction in fractions {
        let mut child = Command::new(env!("CARGO_BIN_EXE_berteam"))
            .args(args())
            .stderr(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(elapsed.mul_f64(fraction));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
    }
    kills
}

/// Runs `args(folder)` to its end in a fresh folder, then the same run in another one
/// SIGKILLed at each fraction of the first run's time (always with `--resume`: a run killed
/// before its first checkpoint starts afresh), then resumed to its end. Each attempt resumes
/// where the last one's checkpoint left it, so equal fractions (e.g. a fifth each) interrupt
/// the run at growing points of its progress and still kill at least two attempts if the
/// machine gets up to twice as fast between the runs. Returns the
/// uninterrupted and the resumed run's output and folder.
fn whole_and_interrupted(
    name: &str,
    fractions: &[f64],
    args: impl Fn(&Path) -> Vec<String>,
) -> [(std::process::Output, PathBuf); 2] {
    let run = |a: Vec<String>| {
        let out = berteam(&a.iter().map(String::as_str).collect::<Vec<_>>());
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{err}");
        out
    };
    let whole = tmp(&format!("{name}-whole"));
    let start = std::time::Instant::now();
    let whole_out = run(args(&whole));
    let elapsed = start.elapsed();
    let killed = tmp(&format!("{name}-killed"));
    let resumed = || {
        let mut a = args(&killed);
        a.push("--resume".into());
        a
    };
    let kills = kill_at(elapsed, fractions, resumed);
    assert!(
        kills >= 2,
        "the run was too short to interrupt ({elapsed:?})"
    );
    [(whole_out, whole), (run(resumed()), killed)]
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("berteam-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn play_json_reports_the_recorded_game() {
    // The first recorded Pyquaticus episode: blue [2, 5] beats red [2, 2] after 258 steps.
    let out = berteam(&["play", "--blue", "2,5", "--red", "2,2", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["blue"], serde_json::json!([2, 5]));
    assert_eq!(v["red"], serde_json::json!([2, 2]));
    assert_eq!(v["blue_outcome"], 1.0);
    assert_eq!(v["steps"], 258);
    for key in [
        "blue_captures",
        "blue_tags",
        "blue_grabs",
        "red_captures",
        "red_tags",
        "red_grabs",
    ] {
        assert!(v["score"][key].is_u64(), "score.{key}");
    }
    let text = berteam(&["play", "--blue", "2,5", "--red", "2,2"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("blue wins"));
}

#[test]
fn bad_arguments_get_a_clear_error() {
    for (args, needle) in [
        (
            vec!["play", "--blue", "2,9", "--red", "2,2"],
            "unknown agent 9",
        ),
        (
            vec!["play", "--blue", "2", "--red", "2,2"],
            "a team has 2 members",
        ),
        (
            vec!["play", "--blue", "x,2", "--red", "2,2"],
            "not an agent index",
        ),
        (
            vec!["tournament", "--pool", "0,1", "--samples", "0"],
            "--samples must be at least 1",
        ),
        (
            vec![
                "play",
                "--blue",
                "2,5",
                "--red",
                "2,2",
                "--config",
                "/nonexistent.json",
            ],
            "cannot read config",
        ),
    ] {
        let out = berteam(&args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let cfg = tmp("bad.json");
    std::fs::write(&cfg, r#"{"team_size": 2, "bogus": 1}"#).unwrap();
    let out = berteam(&[
        "play",
        "--blue",
        "2,5",
        "--red",
        "2,2",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown field `bogus`"));
}

#[test]
fn tournament_output_does_not_depend_on_threads() {
    let (a, b) = (tmp("t1.jsonl"), tmp("t2.jsonl"));
    for (path, threads) in [(&a, "1"), (&b, "2")] {
        let out = berteam(&[
            "tournament",
            "--pool",
            "2,5,6",
            "--seed",
            "4",
            "--threads",
            threads,
            "--jsonl",
            path.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let table = String::from_utf8_lossy(&out.stdout);
        assert!(
            table.contains("elo") && table.contains("2 att hard + 5 def hard"),
            "{table}"
        );
    }
    let (ta, tb) = (
        std::fs::read_to_string(&a).unwrap(),
        std::fs::read_to_string(&b).unwrap(),
    );
    assert_eq!(ta, tb);
    // 6 unordered teams of {2, 5, 6}, every ordered pairing once.
    assert_eq!(ta.lines().count(), 36);
    let first: serde_json::Value = serde_json::from_str(ta.lines().next().unwrap()).unwrap();
    assert_eq!(first["blue"], serde_json::json!([2, 2]));
}

#[test]
fn render_writes_an_svg() {
    let path = tmp("game.svg");
    let out = berteam(&[
        "render",
        "--blue",
        "2,5",
        "--red",
        "2,2",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("blue wins after 258 steps"));
}

/// `fixed` into `dir` with a tiny network and a one-game-per-pairing tournament.
fn small_fixed(dir: &str) -> Vec<&str> {
    vec![
        "fixed",
        "--out",
        dir,
        "--truth-samples",
        "1",
        "--d-model",
        "16",
        "--heads",
        "2",
        "--encoder-layers",
        "1",
        "--decoder-layers",
        "1",
        "--batch-size",
        "64",
        "--minibatch",
        "32",
    ]
}

#[test]
fn fixed_writes_every_output_and_resumes() {
    let out = tmp("fixed");
    let dir = out.to_str().unwrap();
    let common = [&small_fixed(dir)[..], &["--threads", "2"]].concat();
    let first = berteam(&[&common[..], &["--games", "100"]].concat());
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    assert!(String::from_utf8_lossy(&first.stdout).contains("Spearman"));
    for file in [
        "table1.md",
        "results.json",
        "history.json",
        "total_distribution.png",
        "empty_team_marginal.png",
        "checkpoint.bin",
    ] {
        let len = std::fs::metadata(out.join(file))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 0, "{file} written");
    }
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(v["games"], 100);
    assert_eq!(v["teams"].as_array().unwrap().len(), 28);
    for key in [
        "team",
        "true_elo",
        "true_rank",
        "occurrence",
        "berteam_rank",
    ] {
        assert!(!v["teams"][0][key].is_null(), "teams[].{key}");
    }
    for key in ["spearman", "kendall", "seed", "wall_seconds"] {
        assert!(v[key].is_number(), "{key}");
    }
    let more = berteam(&[&common[..], &["--games", "150", "--resume"]].concat());
    assert!(
        more.status.success(),
        "{}",
        String::from_utf8_lossy(&more.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(v["games"], 150);
}

#[test]
fn fixed_plays_the_game_of_its_config() {
    let out = tmp("fixed-three");
    let game = out.with_extension("json");
    std::fs::write(&game, r#"{"team_size": 3, "max_time": 30}"#).unwrap();
    let dir = out.to_str().unwrap();
    let extra = ["--config", game.to_str().unwrap(), "--games", "50"];
    let run = berteam(&[&small_fixed(dir)[..], &extra, &["--min-outcome", "0.25"]].concat());
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let teams = v["teams"].as_array().unwrap();
    assert_eq!(teams.len(), 84, "every unordered team of three");
    assert!(teams
        .iter()
        .all(|t| t["team"].as_array().unwrap().len() == 3));
    assert_eq!(v["truth_games"], 84 * 84);
}

#[test]
fn fixed_rejects_bad_settings() {
    let dir = tmp("fixed-bad");
    let write = |name: &str, json: &str| {
        let path = dir.with_extension(name);
        std::fs::write(&path, json).unwrap();
        path.to_str().unwrap().to_string()
    };
    let zero_team = write("zero.json", r#"{"team_size": 0}"#);
    let unknown_key = write("unknown.json", r#"{"flag_keepout_radius": 3}"#);
    let dir = dir.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--games", "0"],
            "games and games_per_epoch must be at least 1",
        ),
        (vec!["--lr=-1"], "learning rate must be positive"),
        (
            vec!["--min-outcome", "1.5"],
            "min_outcome must lie in [0, 1)",
        ),
        (vec!["--config", &zero_team], "team_size"),
        (vec!["--config", &unknown_key], "flag_keepout_radius"),
        (vec!["--config", "/no/such/game.json"], "cannot read config"),
    ] {
        let out = berteam(&[&["fixed", "--out", dir][..], &args[..]].concat());
        assert!(!out.status.success(), "{args:?} must fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn train_ppo_plays_the_game_of_its_config() {
    let out = tmp("train-ppo-three");
    let game = out.with_extension("json");
    std::fs::write(&game, r#"{"team_size": 3, "max_time": 60}"#).unwrap();
    let (game, dir) = (game.to_str().unwrap(), out.to_str().unwrap());
    let common = [
        "train-ppo",
        "--config",
        game,
        "--steps",
        "600",
        "--n-steps",
        "256",
    ];
    let small = [
        "--games-per-round",
        "2",
        "--window",
        "2",
        "--eval-games",
        "2",
        "--out",
        dir,
    ];
    let o = berteam(&[&common[..], &["--opponents", "0,3,5"], &small].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(v["config"]["game"]["team_size"], 3);
    // 60 s is too short to reach a flag: both evaluation games last all 60 steps.
    assert_eq!(v["untrained"]["env_steps"], 2 * 60);
    assert!(v["updates"].as_u64().unwrap() >= 1);
    let o = berteam(&[&common[..], &["--opponents", "0,3"], &small].concat());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("a team has 3 members"),
        "{err}"
    );
}

#[test]
fn train_ppo_writes_a_curve_and_does_not_depend_on_threads() {
    let run = |threads: &str| {
        let out = tmp(&format!("train-ppo-{threads}"));
        let o = berteam(&[
            "train-ppo",
            "--steps",
            "2500",
            "--n-steps",
            "256",
            "--games-per-round",
            "4",
            "--window",
            "2",
            "--eval-games",
            "4",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("trained (eval)"));
        for file in ["report.json", "agent.json", "learning_curve.png"] {
            assert!(out.join(file).exists(), "{file} written");
        }
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        assert!(v["updates"].as_u64().unwrap() >= 1);
        assert!(!v["curve"].as_array().unwrap().is_empty());
        v["wall_seconds"] = serde_json::Value::Null;
        (v, std::fs::read(out.join("agent.json")).unwrap())
    };
    assert_eq!(run("1"), run("2"));
    for (args, needle) in [
        (vec!["--opponents", "0"], "a team has 2 members"),
        (vec!["--teammate", "0,1"], "--teammate"),
        (vec!["--hidden", "64,x"], "--hidden"),
        (vec!["--gamma", "2"], "gamma"),
    ] {
        let o = berteam(&[&["train-ppo", "--steps", "10"][..], &args[..]].concat());
        assert!(!o.status.success(), "{args:?} must fail");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

/// A small coevolution run of the CLI: 4 PPO agents and a fixed defender, short games, small
/// networks, a checkpoint every generation.
fn coevolve_args(out: &Path, config: &Path) -> Vec<String> {
    [
        "coevolve",
        "--ppo-agents",
        "4",
        "--fixed",
        "5",
        "--generations",
        "10",
        "--checkpoint-every",
        "1",
        "--n-steps",
        "128",
        "--ppo-minibatch",
        "64",
        "--ppo-epochs",
        "2",
        "--d-model",
        "16",
        "--heads",
        "2",
        "--encoder-layers",
        "1",
        "--decoder-layers",
        "1",
        "--train-freq",
        "2",
        "--batch-size",
        "16",
        "--minibatch",
        "8",
        "--protect-new",
        "2",
        "--snapshot-every",
        "0",
        "--no-analysis",
        "--threads",
        "1",
        "--seed",
        "5",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([
        "--out".to_string(),
        out.display().to_string(),
        "--config".to_string(),
        config.display().to_string(),
    ])
    .collect()
}

fn digest(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    text.lines()
        .find_map(|l| l.split("state digest ").nth(1))
        .unwrap_or_else(|| panic!("no digest in: {text}"))
        .trim()
        .to_string()
}

#[test]
fn coevolve_killed_at_any_moment_resumes_to_the_same_state() {
    let config = tmp("coevolve-game.json");
    std::fs::write(&config, r#"{"max_time": 150}"#).unwrap();
    let [(whole, _), (resumed, _)] =
        whole_and_interrupted("coevolve", &[0.2; 4], |out| coevolve_args(out, &config));
    assert_eq!(digest(&resumed.stderr), digest(&whole.stderr));
}

#[test]
fn coevolve_refuses_bad_settings_and_foreign_checkpoints() {
    for (args, needle) in [
        (vec!["coevolve", "--ppo-agents", "1"], "at least 2 agents"),
        (
            vec!["coevolve", "--ppo-agents", "100000"],
            "more than this implementation",
        ),
        (vec!["coevolve", "--mutation-prob", "2"], "mutation_prob"),
        (vec!["coevolve", "--fixed", "9"], "unknown agent 9"),
        (vec!["coevolve", "--hidden", "64,x"], "--hidden"),
        (vec!["coevolve", "--flag-keepout", "80"], "do not fit"),
        (
            vec!["coevolve", "--min-outcome", "1"],
            "least kept outcome (1) must lie in [0, 1)",
        ),
        (
            vec!["coevolve", "--rater-ipw-cap", "0"],
            "the rater's IPW cap (0) must be positive and finite",
        ),
        (
            vec!["coevolve", "--rater-games", "5", "--rater-ipw-cap", "13"],
            "not both",
        ),
        (
            vec!["coevolve", "--rater-games", "100000"],
            "rater_games 100000 is above the limit",
        ),
        (vec!["coevolve", "--ppo-lr", "inf"], "positive and finite"),
        (
            vec!["coevolve", "--ppo-agents", "0", "--fixed", "0,1"],
            "at least one learner",
        ),
        (
            vec!["coevolve", "--ent-coef", "inf"],
            "finite and not negative",
        ),
        // The analysis's settings are checked before hours of training, not after.
        (
            vec!["coevolve", "--trials", "0"],
            "trials is 0, it must be in 1..=1000",
        ),
        (
            vec!["coevolve", "--analyze-only", "--resume"],
            "cannot be used with",
        ),
        (vec!["coevolve", "--seed", "-1"], "invalid value '-1'"),
        (vec!["fixed", "--lr", "inf"], "the learning rate finite"),
        (vec!["bench", "berteam", "--reps", "0"], "from 1 to 1000"),
        (
            vec!["bench", "coevolve", "--warmup", "18446744073709551615"],
            "from 0 to 10000",
        ),
    ] {
        let out = berteam(&args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let whole = tmp("coevolve-overwrite");
    std::fs::create_dir_all(&whole).unwrap();
    std::fs::write(whole.join("checkpoint.bin"), b"an earlier run").unwrap();
    let whole_s = whole.display().to_string();
    let out = berteam(&["coevolve", "--out", &whole_s]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("pass --resume"));
    assert_eq!(
        std::fs::read(whole.join("checkpoint.bin")).unwrap(),
        b"an earlier run"
    );
    let dir = tmp("coevolve-foreign");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("checkpoint.bin"), b"BTFIXED\x01 not ours").unwrap();
    let dir_s = dir.display().to_string();
    let out = berteam(&["coevolve", "--resume", "--out", &dir_s]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("holds the outputs of `berteam fixed`"),
        "{err}"
    );
    // A folder another command claimed is not written into by this one.
    for (command, extra) in [("fixed", "--games=25"), ("compare", "--generations=1")] {
        let out = berteam(&[command, extra, "--out", &whole_s]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("holds the outputs of `berteam coevolve`"),
            "{err}"
        );
    }
    assert!(!whole.join("results.json").exists());
    // A comparison folder from before the command file is recognised by its layout.
    let table = tmp("compare-legacy");
    std::fs::create_dir_all(table.join("seed-0/bc")).unwrap();
    std::fs::write(table.join("seed-0/bc/checkpoint.bin"), b"BTCOMPA\x01").unwrap();
    let out = berteam(&["fixed", "--games=25", "--out", &table.display().to_string()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("holds the outputs of `berteam compare`"),
        "{err}"
    );
}

#[test]
fn play_tournament_and_render_take_teams_of_the_configs_size() {
    let cfg = tmp("three.json");
    std::fs::write(&cfg, r#"{"team_size": 3}"#).unwrap();
    let cfg = cfg.display().to_string();
    let out = berteam(&[
        "play", "--blue", "2,5,3", "--red", "2,2,1", "--config", &cfg, "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["blue"], serde_json::json!([2, 5, 3]));
    let out = berteam(&["play", "--blue", "2,5", "--red", "2,2,1", "--config", &cfg]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("a team has 3 members"));
    let out = berteam(&["tournament", "--pool", "2,5", "--config", &cfg]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    // C(2 + 3 − 1, 3) = 4 teams, 16 games.
    assert!(text.starts_with("16 games"), "{text}");
    assert!(
        text.contains("2 att hard + 2 att hard + 2 att hard"),
        "{text}"
    );
    let svg = tmp("three.svg");
    let svg_s = svg.display().to_string();
    let out = berteam(&[
        "render", "--blue", "2,5,3", "--red", "2,2,1", "--config", &cfg, "--out", &svg_s,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
}

fn compare_args(out: &Path, config: &Path) -> Vec<String> {
    [
        "compare",
        "--islands",
        "ppo:8:2;dqn:8:2",
        "--generations",
        "8",
        "--games-per-generation",
        "2",
        "--checkpoint-every",
        "1",
        "--protect-new",
        "2",
        "--train-freq",
        "2",
        "--batch-size",
        "16",
        "--minibatch",
        "8",
        "--d-model",
        "16",
        "--heads",
        "2",
        "--encoder-layers",
        "1",
        "--decoder-layers",
        "1",
        "--replay-buffer-capacity",
        "300",
        "--games-per-pair",
        "2",
        "--games-per-fixed",
        "1",
        "--fixed-samples",
        "1",
        "--bootstrap",
        "10",
        "--threads",
        "1",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([
        "--out".to_string(),
        out.display().to_string(),
        "--config".to_string(),
        config.display().to_string(),
    ])
    .collect()
}

fn digests(stderr: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(stderr)
        .lines()
        .filter_map(|l| Some(l.split("state digest ").nth(1)?.trim().to_string()))
        .collect()
}

#[test]
fn compare_killed_at_any_moment_resumes_to_the_same_state() {
    let config = tmp("compare-game.json");
    std::fs::write(&config, r#"{"max_time": 100}"#).unwrap();
    let [(whole, dir), (resumed, _)] =
        whole_and_interrupted("compare", &[0.2; 3], |out| compare_args(out, &config));
    let expected = digests(&whole.stderr);
    assert_eq!(
        expected.len(),
        4,
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    let table = std::fs::read_to_string(dir.join("table2.md")).unwrap();
    assert!(table.contains("MCAA + MAP-Elites"), "{table}");
    assert!(dir.join("table2.png").exists() && dir.join("results.json").exists());
    assert_eq!(digests(&resumed.stderr), expected);
}

#[test]
fn compare_refuses_bad_settings_and_overwrites() {
    for (args, needle) in [
        (
            vec!["compare", "--algorithms", "berteam-sgd"],
            "--algorithms",
        ),
        (
            vec![
                "compare",
                "--algorithms",
                "mcaa-coevolution,mcaa-coevolution",
            ],
            "twice",
        ),
        (vec!["compare", "--seeds", "1,x"], "--seeds"),
        (
            vec!["compare", "--islands", "sac:64:3"],
            "unknown agent kind",
        ),
        (
            vec!["compare", "--islands", "ppo:64:0"],
            "at least one agent",
        ),
        (vec!["compare", "--dqn-training", "fast"], "--dqn-training"),
        (vec!["compare", "--fitness-rate", "2"], "fitness rate"),
        (
            vec!["compare", "--replay-buffer-capacity", "0"],
            "buffer_size",
        ),
        (
            vec!["compare", "--generations", "0"],
            "generations must be in",
        ),
        (
            vec!["compare", "--mcaa-update-rate", "NaN"],
            "MCAA update rate NaN",
        ),
        (
            vec!["compare", "--evaluate-only", "--resume"],
            "cannot be used with",
        ),
    ] {
        let out = berteam(&args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let dir = tmp("compare-overwrite");
    let run = dir.join("seed-0").join("berteam-coevolution");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("checkpoint.bin"), b"an earlier run").unwrap();
    let dir_s = dir.display().to_string();
    let out = berteam(&["compare", "--out", &dir_s]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("pass --resume"));
    assert_eq!(
        std::fs::read(run.join("checkpoint.bin")).unwrap(),
        b"an earlier run"
    );
    // On --resume every saved run must load before any trains: a damaged last one stops the
    // command before the first trains.
    let config = tmp("compare-resume-game.json");
    std::fs::write(&config, r#"{"max_time": 50}"#).unwrap();
    let dir = tmp("compare-resume-damaged");
    let last = dir.join("seed-0").join("mcaa-map-elites");
    std::fs::create_dir_all(&last).unwrap();
    std::fs::write(last.join("checkpoint.bin"), b"damaged").unwrap();
    let mut args = compare_args(&dir, &config);
    args.push("--resume".into());
    let out = berteam(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mcaa-map-elites"), "{err}");
    assert!(
        !dir.join("seed-0/berteam-coevolution/checkpoint.bin")
            .exists(),
        "nothing trained: {err}"
    );
}

#[test]
fn compare_merges_tables_and_names_a_bad_one() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/compare");
    let committed = docs.join("seed-0/results.json").display().to_string();
    let committed = committed.as_str();
    let out = tmp("compare-merge");
    let out_s = out.display().to_string();
    let merged = |parts: &[String]| {
        let mut line = vec!["compare", "--out", &out_s, "--merge"];
        line.extend(parts.iter().map(String::as_str));
        let run = berteam(&line);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        std::fs::read_to_string(out.join("table2.md")).unwrap()
    };
    // One table merged alone is itself.
    let seed_zero = std::fs::read_to_string(docs.join("seed-0/table2.md")).unwrap();
    assert_eq!(merged(&[committed.to_string()]), seed_zero);
    assert!(out.join("table2.png").exists());
    // The committed table is the merge of every committed seed.
    let mut seeds: Vec<String> = std::fs::read_dir(&docs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("seed-")
        })
        .map(|p| p.join("results.json").display().to_string())
        .collect();
    seeds.sort();
    let table = std::fs::read_to_string(docs.join("table2.md")).unwrap();
    assert_eq!(merged(&seeds), table);
    let results = std::fs::read(docs.join("results.json")).unwrap();
    assert_eq!(std::fs::read(out.join("results.json")).unwrap(), results);
    let garbage = tmp("not-results.json");
    std::fs::write(&garbage, b"{\"seeds\": [").unwrap();
    let garbage_s = garbage.display().to_string();
    for (args, needle) in [
        (vec![committed, committed], "seed 0 is already"),
        (vec![committed, &garbage_s], "not a Table 2 results file"),
    ] {
        let mut line = vec!["compare", "--out", &out_s, "--merge"];
        line.extend(args);
        let run = berteam(&line);
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success() && err.contains(needle), "{err}");
    }
    let run = berteam(&["compare", "--merge", committed, "--resume"]);
    assert!(String::from_utf8_lossy(&run.stderr).contains("cannot be used with"));
}

#[test]
fn two_runs_in_one_folder_are_refused_and_a_read_only_folder_is_named() {
    let config = tmp("lock-game.json");
    std::fs::write(&config, r#"{"max_time": 100}"#).unwrap();
    let out = tmp("lock-coevolve");
    let mut args = coevolve_args(&out, &config);
    args.iter_mut()
        .filter(|a| *a == "10")
        .for_each(|a| *a = "400".into());
    let mut first = Command::new(env!("CARGO_BIN_EXE_berteam"))
        .args(&args)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the first run holds the folder.
    let lock = out.join(".lock");
    let start = std::time::Instant::now();
    while !lock.exists() && start.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let mut second = coevolve_args(&out, &config);
    second.push("--resume".into());
    let refused = berteam(&second.iter().map(String::as_str).collect::<Vec<_>>());
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("another berteam run is using"), "{err}");

    // A folder that cannot be written: the error names it.
    let blocked = tmp("not-a-folder");
    std::fs::write(&blocked, b"a file where the output folder should be").unwrap();
    let out_s = blocked.join("run").display().to_string();
    let out = berteam(&["coevolve", "--out", &out_s, "--generations", "1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot create folder") && err.contains("not-a-folder"),
        "{err}"
    );
}

/// `results.json` without its wall-clock timings.
fn timeless(path: &Path) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                map.retain(|k, _| !k.contains("seconds") && !k.contains("timings"));
                map.values_mut().for_each(strip);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    strip(&mut v);
    v
}

#[test]
fn fixed_killed_at_any_moment_resumes_to_the_same_results() {
    let args = |out: &Path| -> Vec<String> {
        [
            "fixed",
            "--games",
            "2500",
            "--truth-samples",
            "1",
            "--d-model",
            "16",
            "--heads",
            "2",
            "--encoder-layers",
            "1",
            "--decoder-layers",
            "1",
            "--batch-size",
            "64",
            "--minibatch",
            "32",
            "--threads",
            "1",
            "--checkpoint-seconds",
            "0",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.display().to_string()])
        .collect()
    };
    let [(_, whole), (_, killed)] = whole_and_interrupted("fixed", &[0.2; 3], args);
    assert_eq!(
        timeless(&killed.join("results.json")),
        timeless(&whole.join("results.json"))
    );
}

#[test]
fn train_ppo_killed_at_any_moment_resumes_to_the_same_agent() {
    let args = |out: &Path| -> Vec<String> {
        [
            "train-ppo",
            "--steps",
            "40000",
            "--n-steps",
            "512",
            "--games-per-round",
            "4",
            "--window",
            "4",
            "--eval-games",
            "4",
            "--checkpoint-every",
            "1",
            "--threads",
            "1",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.display().to_string()])
        .collect()
    };
    let [(_, whole), (_, killed)] = whole_and_interrupted("train-ppo", &[0.2; 3], args);
    assert_eq!(
        timeless(&killed.join("report.json")),
        timeless(&whole.join("report.json"))
    );
    assert_eq!(
        std::fs::read(killed.join("agent.json")).unwrap(),
        std::fs::read(whole.join("agent.json")).unwrap()
    );
}

#[test]
fn compare_reports_mean_and_spread_over_seeds() {
    let config = tmp("seeds-game.json");
    std::fs::write(&config, r#"{"max_time": 60}"#).unwrap();
    let out = tmp("compare-seeds");
    let mut args = compare_args(&out, &config);
    args.extend(
        [
            "--seeds",
            "0,1",
            "--algorithms",
            "berteam-coevolution,mcaa-coevolution",
        ]
        .map(String::from),
    );
    let o = berteam(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(v["seeds"], serde_json::json!([0, 1]));
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for row in rows {
        let elo: Vec<f64> = row["elo"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_f64().unwrap())
            .collect();
        assert_eq!(elo.len(), 2);
        let mean = (elo[0] + elo[1]) / 2.0;
        assert!((row["elo_mean"].as_f64().unwrap() - mean).abs() < 1e-9);
        assert!(row["elo_sd"].as_f64().unwrap() >= 0.0);
    }
    for seed in ["seed-0", "seed-1"] {
        assert!(out
            .join(seed)
            .join("mcaa-coevolution")
            .join("checkpoint.bin")
            .exists());
    }
    assert!(String::from_utf8_lossy(&o.stdout).contains(" ± "));
}

#[test]
fn resume_without_a_checkpoint_starts_and_a_finished_folder_is_not_overwritten() {
    let out = tmp("fixed-resume-fresh");
    let dir = out.to_str().unwrap();
    let args = [&small_fixed(dir)[..], &["--games", "50"]].concat();
    let first = berteam(&[&args[..], &["--resume"]].concat());
    let stderr = String::from_utf8_lossy(&first.stderr);
    assert!(first.status.success(), "{stderr}");
    assert!(stderr.contains("nothing to resume yet"), "{stderr}");
    let again = berteam(&args);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("already holds a run"));
}

#[test]
fn coevolve_analyses_on_both_scales_and_summarises_seeds() {
    let config = tmp("coevolve-summary-game.json");
    std::fs::write(&config, r#"{"max_time": 150}"#).unwrap();
    let dir = tmp("coevolve-summary");
    let mut args = coevolve_args(&dir, &config);
    args.retain(|a| a != "--no-analysis");
    args.extend(["--fixed-samples".into(), "1".into()]);
    let run = |args: &[String]| {
        let out = berteam(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    run(&args);
    assert!(dir.join("results.json").exists() && !dir.join("results-research.json").exists());
    // The analysis alone takes the run's settings from its checkpoint: none is repeated, and
    // a training setting given anyway is said not to be used.
    let dir_s = dir.display().to_string();
    let analysis = [
        "coevolve",
        "--out",
        &dir_s,
        "--analyze-only",
        "--fixed-samples",
        "1",
        "--scoring",
        "research",
        "--population-games",
        "2",
    ];
    let out = berteam(&analysis);
    let (text, err) = (
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success() && !err.contains("note:"), "{err}");
    let out = berteam(&[
        "coevolve",
        "--out",
        &dir_s,
        "--analyze-only",
        "--print-config",
    ]);
    let saved: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        saved["ppo_agents"], 4,
        "the checkpoint's settings, not the defaults"
    );
    let out = berteam(&[&analysis[..], &["--seed", "4"]].concat());
    let noted = String::from_utf8_lossy(&out.stderr);
    assert!(
        noted.contains("settings saved in its checkpoint"),
        "{noted}"
    );
    assert!(text.contains("Rating scale: the research's"), "{text}");
    assert!(
        text.contains("Rated against the population's own teams (each team starts 2 games"),
        "{text}"
    );
    let research: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("results-research.json")).unwrap()).unwrap();
    assert_eq!(research["config"]["scoring"], "research");
    assert_eq!(research["in_population"]["games_per_team"], 2);
    assert!(research["teams"]
        .as_array()
        .unwrap()
        .iter()
        .all(|t| t["population_elo"].is_f64()));
    assert_eq!(
        research["teams"].as_array().unwrap().len(),
        15,
        "5·6/2 teams"
    );

    let table = tmp("coevolve-summary.md");
    // A second seed: the same run's files in another folder (the same folder twice is refused).
    let twin = tmp("coevolve-summary-twin");
    std::fs::create_dir_all(&twin).unwrap();
    for file in ["results.json", "history.json"] {
        std::fs::copy(dir.join(file), twin.join(file)).unwrap();
    }
    let out = berteam(&["coevolve-summary", &dir_s, &dir_s]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is listed twice"));
    let text = run(&[
        "coevolve-summary".into(),
        dir_s.clone(),
        twin.display().to_string(),
        "--out".into(),
        table.display().to_string(),
    ]);
    assert!(
        text.contains("best team's true Elo") && text.contains("mean ± sd"),
        "{text}"
    );
    let targets: serde_json::Value =
        serde_json::from_slice(&std::fs::read(table.with_extension("json")).unwrap()).unwrap();
    assert_eq!(targets.as_array().unwrap().len(), 2);
    let share = targets[0]["decisive_share"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&share));
    // A folder without a run is named in the error.
    let out = berteam(&["coevolve-summary", "/no/such/run"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/no/such/run/results.json"));
    // Runs of another team size do not average with these.
    let bigger = tmp("coevolve-summary-3v3");
    std::fs::create_dir_all(&bigger).unwrap();
    std::fs::copy(dir.join("history.json"), bigger.join("history.json")).unwrap();
    let mut results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("results.json")).unwrap()).unwrap();
    results["best_team"].as_array_mut().unwrap().push(0.into());
    std::fs::write(bigger.join("results.json"), results.to_string()).unwrap();
    let out = berteam(&[
        "coevolve-summary",
        &dir.display().to_string(),
        &bigger.display().to_string(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("are not summarised together"), "{err}");
    assert!(err.contains("--scoring mle"), "{err}");
    // An analysis older than its history (a resume with --no-analysis) is named.
    let mut stale: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("results.json")).unwrap()).unwrap();
    stale["generation"] = (stale["generation"].as_u64().unwrap() - 1).into();
    std::fs::write(twin.join("results.json"), stale.to_string()).unwrap();
    let out = berteam(&["coevolve-summary", &dir_s, &twin.display().to_string()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--analyze-only"), "{err}");
}

#[test]
fn coevolve_history_prints_a_runs_blocks_and_names_bad_input() {
    let run = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/coevolve/capture/seed-2");
    let out = berteam(&["coevolve-history", run, "--every", "4000"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    // Two blocks of the committed 8,000-generation run: 9,372 + 3,841 + 4,081 + 5,975 and the rest.
    assert!(text.contains("| 0–3999 | 23269 of 100000 |"), "{text}");
    assert!(text.contains("| 4000–7999 | 22889 of 100000 |"), "{text}");
    let out = berteam(&["coevolve-history", run, "--every", "0"]);
    assert!(!out.status.success());
    let out = berteam(&["coevolve-history", "/no/such/run"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/no/such/run/history.json"));
}

/// Finds `key` in `value` (an object, or an array of objects: the first that has it).
fn figure(value: &serde_json::Value, key: &str) -> Option<f64> {
    match value {
        serde_json::Value::Array(items) => items.iter().find_map(|v| figure(v, key)),
        v => v.get(key)?.as_f64(),
    }
}

/// Every bench runs at its smallest size and reports its headline figure (a positive,
/// finite number): benchmarks are measured by hand, but CI checks they still run.
#[test]
fn every_bench_runs_and_reports_its_figures() {
    for (args, key) in [
        (vec!["sim", "--seconds", "0.1"], "env_steps_per_s_1core"),
        (vec!["berteam", "--reps", "1"], "update_1024_ms_n7"),
        (vec!["ppo", "--reps", "1"], "ppo_update_ms"),
        (vec!["dqn", "--reps", "1"], "gradient_step_us"),
        (
            vec!["coevolve", "--generations", "1", "--warmup", "0"],
            "generation_ms",
        ),
        (
            vec![
                "coevolve",
                "--generations",
                "1",
                "--warmup",
                "0",
                "--dqn-agents",
                "5",
                "--team-potential",
                "--defence-agents",
                "5",
            ],
            "generation_ms",
        ),
        (
            vec!["compare", "--generations", "1", "--warmup", "0"],
            "map_elites_generation_ms",
        ),
    ] {
        let args: Vec<&str> = ["bench"]
            .into_iter()
            .chain(args)
            .chain(["--json", "--threads", "1"])
            .collect();
        let out = berteam(&args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{args:?} prints JSON: {e}"));
        let value = figure(&json, key).unwrap_or_else(|| panic!("{args:?}: no {key} in {json}"));
        assert!(
            value.is_finite() && value > 0.0,
            "{args:?}: {key} = {value}"
        );
    }
}
