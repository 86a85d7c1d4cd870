//! Short Table 2 runs end to end: every algorithm runs, the result does not depend on the thread
//! count, resuming equals an uninterrupted run, clones stay on their island, the MAP-Elites
//! breeders measure behaviour, damaged checkpoints are refused, and the algorithm Elo is
//! consistent.

use berteam_arena::Seed;
use berteam_experiments::coevolution::Member;
use berteam_experiments::comparison::algorithm_elo::evaluation_games;
use berteam_experiments::comparison::{
    evaluate, AgentKind, Algorithm, BreederKind, ComparisonConfig, ComparisonRun, EvalConfig,
    IslandConfig, SelectorKind,
};
use berteam_selector::BerteamConfig;
use mctf::CtfConfig;

/// Two islands of three (PPO [8], DQN [8]), 200-step games, breeding from the second
/// generation, small networks.
fn small(algorithm: Algorithm) -> ComparisonConfig {
    let mut c = ComparisonConfig::new(algorithm);
    c.game = CtfConfig {
        max_time: 200.0,
        ..CtfConfig::default()
    };
    c.islands = vec![
        IslandConfig {
            kind: AgentKind::Ppo,
            hidden: vec![8],
            agents: 3,
        },
        IslandConfig {
            kind: AgentKind::Dqn,
            hidden: vec![8],
            agents: 3,
        },
    ];
    c.generations = 6;
    c.seed = 5;
    c.games_per_generation = 3;
    c.ppo.n_steps = 96;
    c.ppo.minibatch = 32;
    c.ppo.n_epochs = 2;
    c.dqn.buffer_size = 500;
    c.breeding.protect_new = 1;
    c.breeding.clone_replacements = 2;
    c.team_training.train_freq = 2;
    c.team_training.batch_size = 32;
    c.team_training.minibatch = 16;
    c.model = BerteamConfig {
        d_model: 16,
        n_heads: 2,
        encoder_layers: 1,
        decoder_layers: 1,
        d_ff: 32,
        ..BerteamConfig::new(6)
    };
    c
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

fn run_to_end(run: &mut ComparisonRun) {
    while !run.finished() {
        run.step_generation(&|| {}).unwrap();
    }
}

fn all_algorithms() -> Vec<Algorithm> {
    let mut all = Algorithm::TABLE2.to_vec();
    all.push(Algorithm {
        selector: SelectorKind::Berteam,
        breeder: BreederKind::GridArchive,
    });
    all
}

#[test]
fn every_algorithm_is_the_same_for_any_thread_count_and_after_resume() {
    for algorithm in all_algorithms() {
        let config = small(algorithm);
        let one = in_pool(1, || {
            let mut run = ComparisonRun::new(config.clone()).unwrap();
            run_to_end(&mut run);
            run
        });
        let two = in_pool(2, || {
            let mut run = ComparisonRun::new(config.clone()).unwrap();
            for _ in 0..3 {
                run.step_generation(&|| {}).unwrap();
            }
            let bytes = run.to_bytes().unwrap();
            let mut resumed = ComparisonRun::from_bytes(&bytes, &config).unwrap();
            assert_eq!(resumed.state_digest().unwrap(), run.state_digest().unwrap());
            run_to_end(&mut resumed);
            resumed
        });
        let name = algorithm.name();
        assert_eq!(
            one.state_digest().unwrap(),
            two.state_digest().unwrap(),
            "{name}"
        );
        let h = one.history();
        assert_eq!(h.len(), 6);
        assert!(h.iter().all(|g| g.games == 3), "{name}");
        let updates: usize = h.iter().map(|g| g.updates).sum();
        let clones: usize = h.iter().map(|g| g.clones).sum();
        assert!(updates > 0 && clones > 0, "{name}: {updates} {clones}");
        // Clones stay on their island: slots 0-2 hold PPO agents, 3-5 DQN.
        for (slot, m) in one.members().iter().enumerate() {
            let ppo = matches!(m, Member::Ppo(_));
            assert_eq!(ppo, slot < 3, "{name}: slot {slot} is {}", m.label());
        }
        let behaviour: usize = h.iter().map(|g| g.behaviour_games).sum();
        if algorithm.breeder == BreederKind::Fitness {
            assert_eq!(behaviour, 0, "{name}");
        } else {
            // 10 opponent teams per measured agent.
            assert!(
                behaviour > 0 && behaviour.is_multiple_of(10),
                "{name}: {behaviour}"
            );
            assert!(one.slots().iter().all(|s| s.behaviour.is_some()), "{name}");
        }
    }
}

#[test]
fn breeding_honours_clone_every_and_protected_partners() {
    for algorithm in [Algorithm::TABLE2[0], Algorithm::TABLE2[3]] {
        let name = algorithm.name();
        let mut config = small(algorithm);
        config.breeding.clone_every = 2;
        let mut run = ComparisonRun::new(config.clone()).unwrap();
        run_to_end(&mut run);
        let clones: Vec<usize> = run.history().iter().map(|g| g.clones).collect();
        assert!(clones.iter().sum::<usize>() > 0, "{name}: {clones:?}");
        assert!(
            clones.iter().skip(1).step_by(2).all(|&c| c == 0),
            "{name}: {clones:?}"
        );
        // Every agent a protected partner: no clone at all.
        config.breeding.clone_every = 1;
        config.breeding.protect_partners = config.population();
        let mut run = ComparisonRun::new(config).unwrap();
        run_to_end(&mut run);
        assert!(run.history().iter().all(|g| g.clones == 0), "{name}");
    }
}

#[test]
fn damaged_or_mismatched_checkpoints_are_refused() {
    let config = small(Algorithm::TABLE2[1]);
    let mut run = ComparisonRun::new(config.clone()).unwrap();
    run.step_generation(&|| {}).unwrap();
    let bytes = run.to_bytes().unwrap();
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    assert!(ComparisonRun::from_bytes(&flipped, &config).is_err());
    assert!(ComparisonRun::from_bytes(&bytes[..bytes.len() - 3], &config).is_err());
    let other = ComparisonConfig {
        seed: 6,
        ..config.clone()
    };
    let err = ComparisonRun::from_bytes(&bytes, &other).err().unwrap();
    assert!(err.to_string().contains("other settings"), "{err}");
    let longer = ComparisonConfig {
        generations: 10,
        ..config
    };
    assert!(ComparisonRun::from_bytes(&bytes, &longer).is_ok());
}

#[test]
fn the_algorithm_elo_plays_every_matchup() {
    let runs: Vec<ComparisonRun> = [Algorithm::TABLE2[0], Algorithm::TABLE2[1]]
        .into_iter()
        .map(|a| {
            let mut c = small(a);
            c.generations = 2;
            let mut run = ComparisonRun::new(c).unwrap();
            run_to_end(&mut run);
            run
        })
        .collect();
    let config = EvalConfig {
        games_per_pair: 4,
        games_per_fixed: 1,
        fixed_samples: 1,
        bootstrap: 20,
    };
    let refs: Vec<&ComparisonRun> = runs.iter().collect();
    let result = evaluate(&refs, &config, Seed(1), &|| {}).unwrap();
    assert_eq!(result.games, evaluation_games(2, 2, &config));
    assert_eq!(result.games, 4 + 2 * 28);
    assert_eq!(result.matchups.len(), 1 + 2 * 28);
    assert_eq!(result.fixed_elo.len(), 28);
    for (e, [lo, hi]) in result.elo.iter().zip(&result.interval) {
        assert!(e.is_finite() && lo <= hi, "{e} [{lo}, {hi}]");
    }
    // Every algorithm's evaluation teams, by island: two members a team in each of its games
    // (4 against the other algorithm, 28 against the fixed teams); won games count only wins.
    assert_eq!(result.islands.len(), 2);
    for (a, use_) in result.islands.iter().enumerate() {
        assert_eq!(use_.labels, ["PPO[8]", "DQN[8]"]);
        assert_eq!(use_.played.iter().sum::<usize>(), 2 * (4 + 28));
        let wins: usize = result
            .matchups
            .iter()
            .map(|m| {
                let own = m.algorithm == a;
                let against = m.opponent
                    == berteam_experiments::comparison::algorithm_elo::Opponent::Algorithm(a);
                m.scores
                    .iter()
                    .filter(|&&s| (own && s == 1.0) || (against && s == 0.0))
                    .count()
            })
            .sum();
        assert_eq!(use_.won.iter().sum::<usize>(), 2 * wins);
    }
}
