//! Fuzzed game configs: every key of `CtfConfig` with wild, boundary and wrongly typed values.
//! Every input either is refused with an error naming the problem or gives a config whose
//! game is bounded by the stated limits — and a game of it, when small, plays to its end. No
//! input panics.
//!
//! CI runs 256 cases from a fixed seed; `BERTEAM_FUZZ_CASES=10000` runs more.

use mctf::config::limits;
use mctf::{play_game, CtfConfig, FixedAgent, GameOptions, GameRng, Policy};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use rand::SeedableRng;
use serde_json::{json, Value};

const KEYS: [&str; 23] = [
    "team_size",
    "world_size",
    "agent_radius",
    "catch_radius",
    "flag_keepout",
    "max_speed",
    "tau",
    "sim_speedup_factor",
    "max_time",
    "max_score",
    "tagging_cooldown",
    "speed_factor",
    "thrust_map",
    "max_thrust",
    "max_rudder",
    "turn_loss",
    "turn_rate",
    "max_acc",
    "max_dec",
    "teleport_on_tag",
    "tag_on_wall_collision",
    "oob_counts_as_tag",
    "untag_radius_patch",
];

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(json!(0)),
        Just(json!(-1)),
        Just(json!(1)),
        Just(json!(3)),
        Just(json!(0.5)),
        Just(json!(1e-300)),
        Just(json!(1e308)),
        Just(json!(-1e308)),
        Just(json!(4294967296u64)),
        Just(json!(u64::MAX)),
        (0.0f64..500.0).prop_map(|v| json!(v)),
        (1u64..40).prop_map(|v| json!(v)),
    ]
}

fn value() -> impl Strategy<Value = Value> {
    prop_oneof![
        4 => number(),
        1 => Just(json!(null)),
        1 => Just(json!(true)),
        1 => Just(json!("10")),
        1 => prop::collection::vec(number(), 0..4).prop_map(Value::Array),
        1 => (prop::collection::vec(number(), 0..4), prop::collection::vec(number(), 0..4))
            .prop_map(|(a, b)| json!([a, b])),
        1 => Just(json!({"nested": 1})),
    ]
}

fn config_text() -> impl Strategy<Value = String> {
    let entry = (0..KEYS.len() + 1, value());
    prop::collection::vec(entry, 0..6).prop_map(|entries| {
        let map: serde_json::Map<String, Value> = entries
            .into_iter()
            .map(|(k, v)| {
                let key = KEYS.get(k).copied().unwrap_or("no_such_key");
                (key.to_string(), v)
            })
            .collect();
        Value::Object(map).to_string()
    })
}

fn cases() -> u32 {
    std::env::var("BERTEAM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

#[test]
fn fuzzed_configs_are_refused_clearly_or_play() {
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let (accepted, played) = (std::cell::Cell::new(0), std::cell::Cell::new(0));
    runner
        .run(&config_text(), |text| {
            match CtfConfig::from_json(&text) {
                Err(e) => {
                    let msg = e.to_string();
                    prop_assert!(
                        msg.starts_with("config: ") && msg.len() > 12,
                        "{text}: {msg}"
                    );
                }
                Ok(cfg) => {
                    accepted.set(accepted.get() + 1);
                    let steps = (cfg.max_time / cfg.step_seconds()).ceil();
                    prop_assert!(steps <= limits::STEPS_PER_GAME);
                    let work = steps * cfg.sim_speedup_factor as f64 * cfg.num_players() as f64;
                    prop_assert!(work <= limits::WORK_PER_GAME);
                    // Small games are played to their end, random players against heuristics.
                    if work <= 2e5 {
                        played.set(played.get() + 1);
                        let agents = [FixedAgent::Random, FixedAgent::AttackerHard];
                        let mut ps: Vec<_> = (0..cfg.num_players())
                            .map(|p| agents[p % 2].policy(&cfg))
                            .collect();
                        let mut refs: Vec<&mut dyn Policy> =
                            ps.iter_mut().map(|p| p as &mut dyn Policy).collect();
                        let mut rng = GameRng::seed_from_u64(1);
                        let result = play_game(&cfg, &mut refs, &mut rng, GameOptions::default());
                        let result = result.map_err(|e| TestCaseError::fail(e.to_string()))?;
                        prop_assert!(result.steps as f64 <= steps);
                    }
                }
            }
            Ok(())
        })
        .unwrap();
    let (accepted, played) = (accepted.get(), played.get());
    eprintln!("{} cases: {accepted} accepted, {played} played", cases());
    assert!(
        accepted > 0 && played > 0,
        "{accepted} accepted, {played} played"
    );
}
