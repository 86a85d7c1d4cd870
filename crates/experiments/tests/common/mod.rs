//! What the fuzzing tests share: the case count and a seeded runner.

use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Cases per target: 256 in CI, `BERTEAM_FUZZ_CASES` for a longer run.
pub fn cases() -> u32 {
    std::env::var("BERTEAM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

/// A runner of [`cases`] cases from a fixed seed, never persisting failures to files.
pub fn runner(seed: u8) -> TestRunner {
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]),
    )
}
