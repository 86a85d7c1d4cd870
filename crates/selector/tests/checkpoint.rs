//! Checkpoints round-trip exactly and refuse bad files.

use berteam_selector::{
    BerteamConfig, BerteamSelector, BufferConfig, SelectorError, SelectorRng, TrainConfig,
};
use burn::prelude::Device;
use rand::{Rng, SeedableRng};

fn trained() -> (BerteamSelector, SelectorRng) {
    let config = BerteamConfig {
        d_model: 16,
        n_heads: 2,
        encoder_layers: 1,
        decoder_layers: 1,
        d_ff: 32,
        ..BerteamConfig::new(5)
    };
    let buffer = BufferConfig {
        half_life: Some(50.0),
        ..BufferConfig::default()
    };
    let mut sel =
        BerteamSelector::new(config, TrainConfig::default(), buffer, &Device::flex(), 11).unwrap();
    let mut rng = SelectorRng::seed_from_u64(12);
    for _ in 0..100 {
        sel.record(
            vec![rng.random_range(0..5), rng.random_range(0..5)],
            1.0,
            2.0,
        )
        .unwrap();
    }
    sel.update(64, 16, &mut rng).unwrap();
    (sel, rng)
}

#[test]
fn round_trip_gives_identical_samples_and_training() {
    let (mut a, mut rng_a) = trained();
    let bytes = a.to_bytes(Some(&rng_a)).unwrap();
    let (mut b, rng_b) =
        BerteamSelector::from_bytes(&bytes, &Device::flex(), Some(a.config())).unwrap();
    let mut rng_b = rng_b.expect("the generator was saved");
    assert_eq!(a.buffer(), b.buffer());
    let sa = a.sample(20, 2, None, None, &mut rng_a).unwrap();
    let sb = b.sample(20, 2, None, None, &mut rng_b).unwrap();
    assert_eq!(sa, sb);
    let la = a.update(32, 16, &mut rng_a).unwrap().unwrap();
    let lb = b.update(32, 16, &mut rng_b).unwrap().unwrap();
    assert_eq!(la, lb, "the next training step is the same");
    assert_eq!(
        a.exact_distribution(2, None, None).unwrap(),
        b.exact_distribution(2, None, None).unwrap()
    );
}

#[test]
fn corrupt_truncated_and_mismatched_checkpoints_are_refused() {
    let (a, rng) = trained();
    let bytes = a.to_bytes(Some(&rng)).unwrap();
    let device = Device::flex();
    let msg = |r: Result<(BerteamSelector, Option<SelectorRng>), SelectorError>| match r {
        Err(e) => e.to_string(),
        Ok(_) => panic!("should be refused"),
    };
    assert!(msg(BerteamSelector::from_bytes(
        &bytes[..bytes.len() / 2],
        &device,
        None
    ))
    .contains("checksum"));
    let mut flipped = bytes.clone();
    flipped[100] ^= 0x40;
    assert!(msg(BerteamSelector::from_bytes(&flipped, &device, None)).contains("corrupted"));
    assert!(msg(BerteamSelector::from_bytes(
        b"hello world, not a checkpoint",
        &device,
        None
    ))
    .contains("magic"));
    // A file of the previous format (its own frame) names its version.
    let mut old = bytes.clone();
    old[7] = 3;
    let e = msg(BerteamSelector::from_bytes(&old, &device, None));
    assert!(e.contains("format version 3") && e.contains("older"), "{e}");
    let other_n = BerteamConfig {
        num_agents: 7,
        ..a.config().clone()
    };
    assert!(msg(BerteamSelector::from_bytes(&bytes, &device, Some(&other_n))).contains("7 agents"));
    let other_d = BerteamConfig {
        d_model: 32,
        ..a.config().clone()
    };
    assert!(
        msg(BerteamSelector::from_bytes(&bytes, &device, Some(&other_d))).contains("d_model 32")
    );
}
