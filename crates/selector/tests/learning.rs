//! Tests that BERTeam learns, on toy team games whose best teams are known.

use berteam_selector::{
    BerteamConfig, BerteamSelector, BufferConfig, NoiseModel, SelectorRng, TeamDistribution,
    TrainConfig,
};
use burn::prelude::Device;
use rand::{Rng, SeedableRng};

fn small(num_agents: usize, seed: u64) -> BerteamSelector {
    let config = BerteamConfig {
        d_model: 32,
        n_heads: 2,
        encoder_layers: 1,
        decoder_layers: 2,
        d_ff: 64,
        dropout: 0.1,
        ..BerteamConfig::new(num_agents)
    };
    BerteamSelector::new(
        config,
        TrainConfig::default(),
        BufferConfig::default(),
        &Device::flex(),
        seed,
    )
    .unwrap()
}

fn mass(d: &TeamDistribution, team: &[usize]) -> f64 {
    let mut t = team.to_vec();
    t.sort_unstable();
    d.unordered()
        .into_iter()
        .find(|(u, _)| *u == t)
        .map_or(0.0, |(_, p)| p)
}

/// Win probability of a team in the "dominant pair" game: {1, 3} always wins, every other
/// team wins 5 % of its games.
fn dominant_pair(team: &[usize]) -> f64 {
    let mut t = team.to_vec();
    t.sort_unstable();
    if t == [1, 3] {
        1.0
    } else {
        0.05
    }
}

#[test]
fn exact_distribution_sums_to_one_and_matches_sampling() {
    let mut rng = SelectorRng::seed_from_u64(1);
    let mut sel = small(4, 2);
    // Give the network some structure first.
    for _ in 0..40 {
        sel.record(vec![rng.random_range(0..2), 3], 1.0, 1.0)
            .unwrap();
    }
    sel.update(256, 64, &mut rng).unwrap();
    let noise = NoiseModel {
        towards_uniform: vec![0.3, 0.0, 0.1, 0.5],
    };
    for noise in [None, Some(&noise)] {
        let d = sel.exact_distribution(2, noise, None).unwrap();
        assert!((d.total() - 1.0).abs() < 1e-9, "total {}", d.total());
        let samples = sel.sample(20_000, 2, None, noise, &mut rng).unwrap();
        let mut freq = [0.0; 16];
        for s in &samples {
            freq[d.index(&s.members)] += 1.0 / samples.len() as f64;
        }
        // 20 000 samples: the standard error of a frequency is at most 0.0035; allow 4 of them.
        for (i, (f, p)) in freq.iter().zip(&d.probs).enumerate() {
            assert!(
                (f - p).abs() < 0.015,
                "team {:?}: sampled {f:.4}, exact {p:.4}",
                d.team(i)
            );
        }
    }
    assert!(sel.exact_distribution(0, None, None).is_err());
}

#[test]
fn learns_the_dominant_pair_from_uniform_play() {
    let mut rng = SelectorRng::seed_from_u64(3);
    let mut sel = small(5, 4);
    // Uniformly drawn teams play; winners are recorded with weight 1 (uniform ⇒ IPW = 1).
    for _ in 0..3000 {
        let team: Vec<usize> = (0..2).map(|_| rng.random_range(0..5)).collect();
        let won = rng.random::<f64>() < dominant_pair(&team);
        sel.record(team, if won { 1.0 } else { 0.0 }, 1.0).unwrap();
    }
    for _ in 0..60 {
        sel.update(256, 64, &mut rng).unwrap();
    }
    let d = sel.exact_distribution(2, None, None).unwrap();
    let best = d
        .unordered()
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    // Expected mass of {1,3} in the data: 2 orderings × 1.0 against 23 × 0.05 → 0.63.
    println!("mass on the dominant pair: {:.3}", mass(&d, &[1, 3]));
    assert_eq!(best.0, vec![1, 3], "{:?}", d.unordered());
    assert!(
        mass(&d, &[1, 3]) > 0.45,
        "mass on the dominant pair: {}",
        mass(&d, &[1, 3])
    );
}

#[test]
fn inverse_probability_weights_track_win_rates_under_self_play() {
    // Teams are drawn from BERTeam itself (with some noise), weighted by 1 / (p(team)·N^k)
    // using the exact probability; the learned distribution should approach the win rates.
    let strengths: [f64; 4] = [0.9, 0.6, 0.3, 0.1];
    let win = |t: &[usize]| (strengths[t[0]] * strengths[t[1]]).sqrt();
    let mut rng = SelectorRng::seed_from_u64(5);
    let mut sel = small(4, 6);
    let noise = NoiseModel {
        towards_uniform: vec![0.5; 4],
    };
    for _round in 0..30 {
        let d = sel.exact_distribution(2, Some(&noise), None).unwrap();
        for s in sel.sample(100, 2, None, Some(&noise), &mut rng).unwrap() {
            let weight = (1.0 / (d.prob(&s.members) * 16.0)).min(13.0);
            let won = rng.random::<f64>() < win(&s.members);
            sel.record(s.members, if won { 1.0 } else { 0.0 }, weight)
                .unwrap();
        }
        sel.update(512, 128, &mut rng).unwrap();
    }
    for _ in 0..20 {
        sel.update(512, 128, &mut rng).unwrap();
    }
    let d = sel.exact_distribution(2, None, None).unwrap();
    let total: f64 = (0..16).map(|i| win(&d.team(i))).sum();
    let tv: f64 = (0..16)
        .map(|i| (d.probs[i] - win(&d.team(i)) / total).abs())
        .sum::<f64>()
        / 2.0;
    // Tolerance: total-variation distance 0.15 between the learned distribution and the
    // normalised win rates (sampling noise of ~3000 games plus the ordering symmetry).
    println!("total variation to the win rates: {tv:.4}");
    assert!(tv < 0.15, "total variation {tv}: {:?}", d.probs);
}

#[test]
fn captains_are_always_in_their_teams() {
    let mut rng = SelectorRng::seed_from_u64(7);
    let sel = small(6, 8);
    for s in sel.sample(50, 3, Some(4), None, &mut rng).unwrap() {
        assert!(s.members.contains(&4));
        assert!(s.path_log_prob <= 0.0);
    }
    assert!(sel.sample(1, 2, Some(9), None, &mut rng).is_err());
}

/// Team rock-paper-scissors: a team of two agents from {0: rock, 1: paper, 2: scissors} plays
/// the shared strategy when both members agree; a mixed team is confused and loses to every
/// agreeing team. Agreeing teams play rock-paper-scissors. Outcome for `a` (1, ½, 0).
fn team_rps(a: &[usize], b: &[usize]) -> f64 {
    let pure = |t: &[usize]| (t[0] == t[1]).then_some(t[0]);
    match (pure(a), pure(b)) {
        (Some(x), Some(y)) if x == y => 0.5,
        // x beats y when x = y + 1 (mod 3): paper beats rock, scissors paper, rock scissors.
        (Some(x), Some(y)) => f64::from(u8::from((y + 1) % 3 == x)),
        (Some(_), None) => 1.0,
        (None, Some(_)) => 0.0,
        (None, None) => 0.5,
    }
}

#[test]
fn team_rock_paper_scissors_learns_the_three_agreeing_teams_equally() {
    // Self-play: both teams drawn from the noisy BERTeam, winners weighted by the inverse of
    // their exact probability. No team dominates the cycle, every mixed team is dominated, so
    // the learned distribution should split its mass evenly over {0,0}, {1,1}, {2,2}.
    let mut rng = SelectorRng::seed_from_u64(11);
    let mut sel = small(3, 12);
    let noise = NoiseModel {
        towards_uniform: vec![0.5; 3],
    };
    for _round in 0..30 {
        let d = sel.exact_distribution(2, Some(&noise), None).unwrap();
        let teams = sel.sample(200, 2, None, Some(&noise), &mut rng).unwrap();
        for pair in teams.chunks(2) {
            let s = team_rps(&pair[0].members, &pair[1].members);
            for (team, outcome) in [(&pair[0], s), (&pair[1], 1.0 - s)] {
                let weight = (1.0 / (d.prob(&team.members) * 9.0)).min(13.0);
                sel.record(team.members.clone(), outcome, weight).unwrap();
            }
        }
        sel.update(512, 128, &mut rng).unwrap();
    }
    let d = sel.exact_distribution(2, None, None).unwrap();
    let pure: Vec<f64> = (0..3).map(|a| mass(&d, &[a, a])).collect();
    println!("mass on the agreeing teams: {pure:?}");
    assert!(
        pure.iter().sum::<f64>() > 0.85,
        "mixed teams keep {:?}",
        d.unordered()
    );
    // Even split: each agreeing team within 0.2 of a third.
    for p in &pure {
        assert!((p - 1.0 / 3.0).abs() < 0.2, "{pure:?}");
    }
}
