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
            run.step_round().unwrap();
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
    let truth = true_strength(&config, &|| {}).unwrap();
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
    assert!(first.step_round().unwrap(), "a round ends with an update");
    let bytes = first.to_bytes().unwrap();
    drop(first);
    let mut resumed = FixedRun::from_bytes(&bytes, &config).unwrap();
    assert_eq!((resumed.games_played(), resumed.epoch()), (50, 2));
    while !resumed.finished() {
        resumed.step_round().unwrap();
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

/// A checkpoint whose header (valid frame and checksum) was edited by `edit`.
fn with_header(bytes: &[u8], edit: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    const MAGIC: &[u8; 8] = b"BTFIXED\x02";
    let sections = berteam_io::unframe(MAGIC, bytes).unwrap();
    let mut header: serde_json::Value = serde_json::from_slice(sections[0]).unwrap();
    edit(&mut header);
    let header = serde_json::to_vec(&header).unwrap();
    berteam_io::frame(MAGIC, &[&header, sections[1]])
}

#[test]
fn an_inconsistent_checkpoint_header_is_refused_by_name() {
    let config = short();
    let mut run = FixedRun::new(config.clone()).unwrap();
    for _ in 0..2 {
        run.step_round().unwrap();
    }
    let bytes = run.to_bytes().unwrap();
    let err = |b: Vec<u8>| FixedRun::from_bytes(&b, &config).err().unwrap().to_string();
    let short_elo = with_header(&bytes, |h| {
        h["elo"]["ratings"].as_array_mut().unwrap().truncate(2);
    });
    assert!(err(short_elo).contains("2 Elo ratings"));
    let short_row = with_header(&bytes, |h| {
        h["history"]["unordered"][0].as_array_mut().unwrap().pop();
    });
    assert!(err(short_row).contains("distribution of the history has 27 entries"));
    let lost_record = with_header(&bytes, |h| {
        h["history"]["games"].as_array_mut().unwrap().pop();
    });
    assert!(err(lost_record).contains("records"));
    assert!(FixedRun::from_bytes(&with_header(&bytes, |_| {}), &config).is_ok());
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

/// The game setting reaches every part: teams of three in the training games, BERTeam's
/// distributions, the true-strength tournament and the comparison; a checkpoint of another
/// game is refused, and an old settings file without a game gets the research's.
#[test]
fn the_game_setting_is_honoured_everywhere() {
    let game = mctf::CtfConfig {
        team_size: 3,
        max_time: 30.0,
        ..mctf::CtfConfig::default()
    };
    // 30-second games rarely end in a capture: ties are stored too, so the buffer fills.
    let config = FixedConfig {
        games: 100,
        min_outcome: 0.25,
        game: game.clone(),
        ..short()
    };
    let run = play(&config, 2);
    let teams_of_three = 84; // multisets of 3 of 7 agents
    for d in &run.history().unordered {
        assert_eq!(d.len(), teams_of_three);
        assert!((d.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
    let stored = run.selector().buffer().items();
    assert!(!stored.is_empty(), "ties were stored");
    assert!(stored.iter().all(|item| item.team.len() == 3));
    let truth = true_strength(&config, &|| {}).unwrap();
    assert_eq!(truth.teams.len(), teams_of_three);
    assert_eq!(truth.games, teams_of_three * teams_of_three);
    let results = compare(&run, &truth, 0.0, 0.0).unwrap();
    let mut ranks: Vec<usize> = results.teams.iter().map(|t| t.berteam_rank).collect();
    ranks.sort_unstable();
    assert_eq!(ranks, (1..=teams_of_three).collect::<Vec<_>>());

    let bytes = run.to_bytes().unwrap();
    let research_game = FixedConfig {
        game: mctf::CtfConfig::default(),
        ..config.clone()
    };
    assert!(FixedRun::from_bytes(&bytes, &research_game).is_err());
    assert!(FixedRun::from_bytes(&bytes, &config).is_ok());

    let mut json = serde_json::to_value(FixedConfig::default()).unwrap();
    json.as_object_mut().unwrap().remove("game");
    let from_file: FixedConfig = serde_json::from_value(json).unwrap();
    assert_eq!(from_file.game, mctf::CtfConfig::default());
    let bad = FixedConfig {
        game: mctf::CtfConfig {
            team_size: 0,
            ..game
        },
        ..config
    };
    let err = bad.validate().unwrap_err().to_string();
    assert!(err.contains("team_size"), "{err}");
}
