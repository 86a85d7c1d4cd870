//! A short fixed-policy run end to end: distributions sum to 1, the result does not depend on
//! the thread count, and resuming from a checkpoint equals an uninterrupted run.

use berteam_experiments::{compare, true_strength, FixedConfig, FixedRun};
use berteam_selector::BerteamConfig;

fn short() -> FixedConfig {
    FixedConfig {
        games: 150,
        train_freq: 2,
        batch_size: 128,
        minibatch: 64,
        model: BerteamConfig {
            d_model: 32,
            n_heads: 2,
            encoder_layers: 1,
            decoder_layers: 2,
            d_ff: 64,
            ..BerteamConfig::new(7)
        },
        truth_samples: 1,
        seed: 9,
        ..FixedConfig::default()
    }
}

/// Everything a run produces except timings.
fn fingerprint(run: &FixedRun) -> String {
    let d = run.selector().exact_distribution(2, None, None).unwrap();
    format!(
        "{:?}|{:?}|{:?}|{}",
        run.history(),
        d.probs,
        run.agent_elo(),
        run.games_played()
    )
}

fn play(config: &FixedConfig, threads: usize) -> FixedRun {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut run = FixedRun::new(config.clone()).unwrap();
        while !run.finished() {
            run.step_epoch().unwrap();
        }
        run
    })
}

#[test]
fn short_run_is_consistent_and_thread_independent() {
    let config = short();
    let one = play(&config, 1);
    let two = play(&config, 2);
    assert_eq!(
        fingerprint(&one),
        fingerprint(&two),
        "1 and 2 threads give the same run"
    );
    assert_eq!(one.games_played(), 150);
    let h = one.history();
    assert_eq!(
        h.games.len(),
        1 + 3,
        "a record at the start and after each of the 3 updates"
    );
    for d in &h.unordered {
        assert_eq!(d.len(), 28);
        assert!((d.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
    for m in &h.empty_marginal {
        assert!((m.iter().sum::<f64>() - 1.0).abs() < 1e-5);
    }
    assert!(one.selector().buffer().len() > 20, "wins were stored");
    let truth = true_strength(1, config.seed, &|| {}).unwrap();
    assert_eq!((truth.teams.len(), truth.games), (28, 784));
    let results = compare(&one, &truth, 0.0, 0.0).unwrap();
    assert!((results.teams.iter().map(|t| t.occurrence).sum::<f64>() - 1.0).abs() < 1e-9);
    assert!(results.spearman.is_finite() && (-1.0..=1.0).contains(&results.spearman));
    let mut ranks: Vec<usize> = results.teams.iter().map(|t| t.berteam_rank).collect();
    ranks.sort_unstable();
    assert_eq!(ranks, (1..=28).collect::<Vec<_>>());
}

#[test]
fn resume_equals_an_uninterrupted_run() {
    let config = short();
    let straight = play(&config, 2);
    let mut first = FixedRun::new(config.clone()).unwrap();
    for _ in 0..3 {
        first.step_epoch().unwrap();
    }
    let bytes = first.to_bytes().unwrap();
    drop(first);
    let mut resumed = FixedRun::from_bytes(&bytes, &config).unwrap();
    assert_eq!(resumed.games_played(), 75);
    while !resumed.finished() {
        resumed.step_epoch().unwrap();
    }
    assert_eq!(fingerprint(&resumed), fingerprint(&straight));
    let other = FixedConfig {
        batch_size: 256,
        ..config.clone()
    };
    assert!(
        FixedRun::from_bytes(&bytes, &other).is_err(),
        "other settings are refused"
    );
    assert!(
        FixedRun::from_bytes(&bytes[..100], &config).is_err(),
        "truncated files are refused"
    );
}

#[test]
fn the_buffer_half_life_follows_the_capacity_unless_set() {
    let mut c = FixedConfig::default();
    assert_eq!(c.buffer_half_life(), 625.0, "capacity 5000 / 8");
    c.capacity = 10_000;
    assert_eq!(
        c.buffer_half_life(),
        1250.0,
        "the library, not the CLI, derives it"
    );
    c.buffer_half_life = Some(100.0);
    assert_eq!(c.buffer_half_life(), 100.0);
    // A settings file that leaves it out (a Python sweep) gets the same rule.
    let mut json = serde_json::to_value(FixedConfig::default()).unwrap();
    json["capacity"] = 800.into();
    let from_file: FixedConfig = serde_json::from_value(json).unwrap();
    assert_eq!(from_file.buffer_half_life(), 100.0);
}
