//! Fuzzed command lines: every long subcommand on a tiny run, with one to three of its options
//! set to wild values (negative, zero, huge, not a number, empty, malformed lists). Every
//! command either runs or exits with a clear error; none panics.
//!
//! CI runs 48 cases from a fixed seed; `BERTEAM_FUZZ_CASES` runs more.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::process::Command;

/// A subcommand's tiny run (`OUT` is replaced by a fresh folder) and its options to damage.
fn commands() -> Vec<(Vec<&'static str>, Vec<&'static str>)> {
    let net = [
        "--d-model",
        "8",
        "--heads",
        "2",
        "--encoder-layers",
        "1",
        "--decoder-layers",
        "1",
    ];
    vec![
        (
            vec!["play", "--blue", "2,5", "--red", "1,3"],
            vec!["--blue", "--red", "--seed"],
        ),
        (
            vec!["tournament", "--pool", "0,2", "--samples", "1"],
            vec!["--pool", "--samples", "--threads"],
        ),
        (
            [
                &[
                    "fixed",
                    "--games",
                    "25",
                    "--truth-samples",
                    "1",
                    "--batch-size",
                    "8",
                    "--minibatch",
                    "4",
                    "--out",
                    "OUT",
                ][..],
                &net[..],
            ]
            .concat(),
            vec![
                "--games",
                "--truth-samples",
                "--batch-size",
                "--minibatch",
                "--d-model",
                "--heads",
                "--ipw-cap",
                "--lr",
            ],
        ),
        (
            [
                &[
                    "coevolve",
                    "--ppo-agents",
                    "2",
                    "--generations",
                    "1",
                    "--n-steps",
                    "64",
                    "--ppo-minibatch",
                    "32",
                    "--ppo-epochs",
                    "1",
                    "--no-analysis",
                    "--snapshot-every",
                    "0",
                    "--out",
                    "OUT",
                ][..],
                &net[..],
            ]
            .concat(),
            vec![
                "--ppo-agents",
                "--generations",
                "--n-steps",
                "--ppo-minibatch",
                "--protect-new",
                "--mutation-prob",
                "--hidden",
                "--fixed",
                "--k-captain",
            ],
        ),
        (
            vec![
                "train-ppo",
                "--steps",
                "100",
                "--n-steps",
                "64",
                "--games-per-round",
                "1",
                "--window",
                "1",
                "--eval-games",
                "1",
                "--out",
                "OUT",
            ],
            vec![
                "--steps",
                "--n-steps",
                "--games-per-round",
                "--window",
                "--eval-games",
                "--opponents",
                "--teammate",
                "--gamma",
                "--hidden",
            ],
        ),
        (
            [
                &[
                    "compare",
                    "--islands",
                    "ppo:4:2;dqn:4:2",
                    "--generations",
                    "1",
                    "--games-per-generation",
                    "1",
                    "--games-per-pair",
                    "1",
                    "--games-per-fixed",
                    "1",
                    "--fixed-samples",
                    "1",
                    "--bootstrap",
                    "2",
                    "--out",
                    "OUT",
                ][..],
                &net[..],
            ]
            .concat(),
            vec![
                "--islands",
                "--generations",
                "--games-per-generation",
                "--seeds",
                "--algorithms",
                "--niche-radius",
                "--fitness-rate",
                "--replay-buffer-capacity",
                "--bootstrap",
            ],
        ),
    ]
}

const VALUES: [&str; 14] = [
    "-1",
    "0",
    "1",
    "2",
    "1e308",
    "NaN",
    "",
    "x",
    "99999999999999999999",
    "0,0",
    "7,7",
    "3:4:5",
    "0.5",
    "inf",
];

fn cases() -> u32 {
    std::env::var("BERTEAM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(48)
}

#[test]
fn fuzzed_command_lines_run_or_fail_cleanly() {
    let root = std::env::temp_dir().join(format!("berteam-fuzz-cli-{}", std::process::id()));
    let commands = commands();
    let strategy = (
        0..commands.len(),
        prop::collection::vec((0usize..16, 0..VALUES.len()), 1..4),
    );
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[5; 32]);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let case = std::cell::Cell::new(0usize);
    runner
        .run(&strategy, |(c, changes)| {
            let (base, options) = &commands[c];
            let out = root.join(case.get().to_string());
            case.set(case.get() + 1);
            let mut args: Vec<String> = base
                .iter()
                .map(|a| {
                    if *a == "OUT" {
                        out.display().to_string()
                    } else {
                        a.to_string()
                    }
                })
                .collect();
            for (o, v) in changes {
                let option = options[o % options.len()];
                match args.iter().position(|a| a == option) {
                    Some(i) => args[i + 1] = VALUES[v].to_string(),
                    None => args.extend([option.to_string(), VALUES[v].to_string()]),
                }
            }
            let output = Command::new(env!("CARGO_BIN_EXE_berteam"))
                .args(&args)
                .output()
                .expect("the binary runs");
            let err = String::from_utf8_lossy(&output.stderr);
            let code = output.status.code();
            prop_assert!(
                !err.contains("panicked") && matches!(code, Some(0..=2)),
                "{args:?}: exit {code:?}\n{err}"
            );
            if !output.status.success() {
                prop_assert!(err.contains("error"), "{args:?}: {err}");
            }
            Ok(())
        })
        .unwrap();
}
