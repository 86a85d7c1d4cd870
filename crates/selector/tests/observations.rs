//! The observation-conditioned path (spec §1.4–1.5) learns the original's sequence task
//! (`team_trainer.py`, `__main__`): the team is `(basic_team + Σ input) mod 4` position by
//! position, where the input is a sequence of integers seen through the context.

use berteam_selector::{
    BerteamConfig, BerteamSelector, BufferConfig, ObservationConfig, SelectorRng, TeamContext,
    TrainConfig,
};
use burn::prelude::Device;
use rand::{Rng, SeedableRng};

const BASIC_TEAM: [usize; 2] = [0, 1];

fn selector() -> BerteamSelector {
    let config = BerteamConfig {
        d_model: 32,
        n_heads: 2,
        encoder_layers: 1,
        decoder_layers: 2,
        d_ff: 64,
        dropout: 0.0,
        observations: Some(ObservationConfig {
            obs_dim: 4,
            lstm_layers: 2,
        }),
        ..BerteamConfig::new(4)
    };
    BerteamSelector::new(
        config,
        TrainConfig::default(),
        BufferConfig::default(),
        &Device::flex(),
        21,
    )
    .unwrap()
}

/// A context of one "player" seeing 1–3 integers in 0..4 (one-hot), and the sum mod 4.
fn random_context(rng: &mut SelectorRng) -> (TeamContext, usize) {
    let len = rng.random_range(1..=3);
    let mut seq = Vec::new();
    let mut sum = 0;
    for _ in 0..len {
        let x = rng.random_range(0..4);
        sum += x;
        seq.extend((0..4).map(|i| if i == x { 1.0 } else { 0.0 }));
    }
    (TeamContext::new(4, vec![seq]).unwrap(), sum % 4)
}

fn target(shift: usize) -> Vec<usize> {
    BASIC_TEAM.iter().map(|b| (b + shift) % 4).collect()
}

#[test]
fn learns_basic_team_plus_sum_of_input_mod_4() {
    let mut rng = SelectorRng::seed_from_u64(4);
    let mut sel = selector();
    for i in 0..2400 {
        if i % 6 == 5 {
            // Items without a context share the minibatches (the research pushes both kinds):
            // without one, the team is the basic team.
            assert!(sel.record(BASIC_TEAM.to_vec(), 1.0, 1.0).unwrap());
            continue;
        }
        let (ctx, s) = random_context(&mut rng);
        assert!(sel.record_with_context(target(s), 1.0, 1.0, ctx).unwrap());
    }
    for _ in 0..150 {
        sel.update(256, 64, &mut rng).unwrap();
    }
    let mut correct = 0;
    let mut mass = 0.0;
    let trials = 40;
    for _ in 0..trials {
        let (ctx, s) = random_context(&mut rng);
        let d = sel
            .exact_distribution_given(Some(&ctx), 2, None, None)
            .unwrap();
        assert!((d.total() - 1.0).abs() < 1e-9);
        let best = (0..d.probs.len())
            .max_by(|&a, &b| d.probs[a].total_cmp(&d.probs[b]))
            .unwrap();
        correct += usize::from(d.team(best) == target(s));
        mass += d.prob(&target(s)) / trials as f64;
        // Sampling given the context agrees.
        let t = sel
            .sample_given(Some(&ctx), 1, 2, None, None, &mut rng)
            .unwrap();
        assert_eq!(t[0].members.len(), 2);
    }
    println!("{correct}/{trials} contexts decoded; mean mass on the target {mass:.3}");
    let plain = sel.exact_distribution(2, None, None).unwrap();
    assert!(
        plain.prob(&BASIC_TEAM) > 0.5,
        "without context: {:?}",
        plain.probs
    );
    assert!(correct >= 36, "{correct}/{trials} contexts decoded");
    assert!(mass > 0.6, "mean mass on the target {mass}");
}

#[test]
fn contexts_that_do_not_fit_are_refused() {
    let mut sel = selector();
    let wrong = TeamContext::new(3, vec![vec![0.0; 6]]).unwrap();
    assert!(sel
        .record_with_context(vec![0, 1], 1.0, 1.0, wrong.clone())
        .is_err());
    assert!(sel
        .exact_distribution_given(Some(&wrong), 2, None, None)
        .is_err());
    assert!(
        TeamContext::new(4, vec![vec![0.0; 6]]).is_err(),
        "not a whole number of steps"
    );
    assert!(TeamContext::new(4, vec![]).is_err());
    assert!(TeamContext::new(1, vec![vec![f32::NAN]]).is_err());
    let plain = BerteamSelector::new(
        BerteamConfig::new(4),
        TrainConfig::default(),
        BufferConfig::default(),
        &Device::flex(),
        0,
    )
    .unwrap();
    let ctx = TeamContext::new(4, vec![vec![0.0; 4]]).unwrap();
    assert!(plain
        .exact_distribution_given(Some(&ctx), 2, None, None)
        .is_err());
}

#[test]
fn checkpoints_keep_the_observation_input_and_contexts() {
    let mut rng = SelectorRng::seed_from_u64(8);
    let mut sel = selector();
    for _ in 0..50 {
        let (ctx, s) = random_context(&mut rng);
        sel.record_with_context(target(s), 1.0, 1.0, ctx).unwrap();
    }
    sel.update(64, 32, &mut rng).unwrap();
    let bytes = sel.to_bytes(Some(&rng)).unwrap();
    let (loaded, _) = BerteamSelector::from_bytes(&bytes, &Device::flex(), None).unwrap();
    assert_eq!(
        loaded.buffer(),
        sel.buffer(),
        "the contexts are saved with the buffer"
    );
    let (ctx, _) = random_context(&mut rng);
    let a = sel
        .exact_distribution_given(Some(&ctx), 2, None, None)
        .unwrap();
    let b = loaded
        .exact_distribution_given(Some(&ctx), 2, None, None)
        .unwrap();
    assert_eq!(a, b);
}
