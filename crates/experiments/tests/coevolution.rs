//! Short coevolution runs end to end: the result does not depend on the thread count,
//! resuming from a checkpoint equals an uninterrupted run, breeding and mutation happen, a
//! diverging network stops the run with a clear error, and the analysis is consistent.

use berteam_experiments::coevolution::{
    Analysis, AnalysisConfig, CoevolutionConfig, CoevolutionError, CoevolutionRun, Member,
};
use berteam_experiments::population::{PopulationError, Scoring};
use berteam_selector::BerteamConfig;
use mctf::{CtfConfig, FixedAgent};

/// Six PPO agents, a fixed defender and a fixed attacker (so some teams win and BERTeam
/// trains), 300-step games, small networks, breeding from the first generation on.
fn small() -> CoevolutionConfig {
    let game = CtfConfig {
        max_time: 300.0,
        flag_keepout: 15.0,
        untag_radius_patch: true,
        ..CtfConfig::default()
    };
    let mut c = CoevolutionConfig::new(
        6,
        vec![FixedAgent::DefenderHard, FixedAgent::AttackerHard],
        game,
    );
    c.generations = 6;
    c.seed = 3;
    c.ppo.n_steps = 96;
    c.ppo.minibatch = 32;
    c.ppo.n_epochs = 2;
    c.breeding.protect_new = 1;
    c.breeding.elite_protection = 1;
    c.breeding.clone_replacements = 2;
    c.breeding.mutation_prob = 0.3;
    c.team_training.train_freq = 2;
    c.team_training.batch_size = 32;
    c.team_training.minibatch = 16;
    c.model = BerteamConfig {
        d_model: 16,
        n_heads: 2,
        encoder_layers: 1,
        decoder_layers: 1,
        d_ff: 32,
        ..BerteamConfig::new(8)
    };
    c.snapshot_every = 3;
    c.probe_every = 3;
    c.probe_teams = 2;
    c
}

/// The members as saved (a generator's serialised form is its stream position; its
/// in-memory buffering may differ after a reload).
fn member_bytes(run: &CoevolutionRun) -> Vec<Vec<u8>> {
    run.members()
        .iter()
        .map(|m| match m {
            Member::Fixed(f) => vec![f.index()],
            learner => learner.to_bytes(),
        })
        .collect()
}

/// Everything a run holds except timings.
fn fingerprint(run: &CoevolutionRun) -> String {
    let mut history = run.history().clone();
    history
        .generations
        .iter_mut()
        .for_each(|g| g.seconds = [0.0; 3]);
    let dist = run.selector().exact_distribution(2, None, None).unwrap();
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{}",
        member_bytes(run),
        run.agent_elo(),
        run.slots(),
        history,
        dist.probs,
        run.generation()
    )
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// The analysis with one game per pairing and one per side of the fixed teams' tournament.
fn one_game_analysis(run: &CoevolutionRun, scoring: Scoring) -> Analysis {
    let config = AnalysisConfig {
        trials: 1,
        fixed_samples: 1,
        scoring,
        population_games: 0,
    };
    run.analyze(&config, &|| {}).unwrap()
}

fn run_to_end(run: &mut CoevolutionRun) {
    while !run.finished() {
        run.step_generation(&|| {}).unwrap();
    }
}

/// Runs `config` to the end on one thread, and on two threads stopped after 3 generations,
/// saved, restored and finished; checks both end in the same state and returns the first.
fn uninterrupted_and_resumed(config: &CoevolutionConfig) -> CoevolutionRun {
    let one = in_pool(1, || {
        let mut run = CoevolutionRun::new(config.clone()).unwrap();
        run_to_end(&mut run);
        run
    });
    let two = in_pool(2, || {
        let mut run = CoevolutionRun::new(config.clone()).unwrap();
        for _ in 0..3 {
            run.step_generation(&|| {}).unwrap();
        }
        let bytes = run.to_bytes().unwrap();
        let mut resumed = CoevolutionRun::from_bytes(&bytes, config).unwrap();
        assert_eq!(fingerprint(&resumed), fingerprint(&run));
        run_to_end(&mut resumed);
        resumed
    });
    assert_eq!(fingerprint(&one), fingerprint(&two));
    one
}

#[test]
fn same_result_for_any_thread_count_and_after_resume() {
    let config = small();
    let one = uninterrupted_and_resumed(&config);

    let h = one.history();
    assert_eq!(h.generations.len(), 6);
    assert!(h.generations.iter().all(|g| g.games == 4));
    assert!(
        h.generations.iter().any(|g| g.berteam_loss.is_some()),
        "BERTeam trained on wins"
    );
    let clones: usize = h.generations.iter().map(|g| g.clones).sum();
    let mutants: usize = h.generations.iter().map(|g| g.mutants).sum();
    let updates: usize = h.generations.iter().map(|g| g.ppo_updates).sum();
    assert!(
        clones > 0 && mutants > 0 && updates > 0,
        "{clones} {mutants} {updates}"
    );
    // The clone log has one entry per clone, each naming a learning slot and its source.
    assert_eq!(h.clones.len(), clones);
    for c in &h.clones {
        assert!(h.generations[c.generation].clones > 0);
        assert!(one.members()[c.target].learns() && one.members()[c.source].learns());
        assert!(c.target_age > 1, "protect_new = 1 spares younger agents");
    }
    let last = h.clones.last().unwrap();
    if one.slots()[last.target].born == last.generation + 1 {
        assert_eq!(one.slots()[last.target].cloned_from, Some(last.source));
    }
    assert_eq!(h.snapshots.len(), 2);
    assert!(h.snapshots[1].type_mass.iter().sum::<f64>() > 0.999);
    // One entropy per generation with PPO updates, between 0 and that of the uniform policy
    // over the 17 actions (fresh agents are near it).
    let with_updates = h.generations.iter().filter(|g| g.ppo_updates > 0).count();
    assert_eq!(h.policy_entropy.len(), with_updates);
    let uniform = (mctf::NUM_ACTIONS as f64).ln();
    for &(g, e) in &h.policy_entropy {
        assert!(h.generations[g].ppo_updates > 0);
        assert!(
            e > 0.5 * uniform && e <= uniform + 1e-6,
            "generation {g}: {e}"
        );
    }
    // The fixed members are never replaced and stay where they were.
    assert_eq!(one.members()[6], Member::Fixed(FixedAgent::DefenderHard));
    assert_eq!(one.members()[7], Member::Fixed(FixedAgent::AttackerHard));
    assert!(one.slots()[6].cloned_from.is_none() && one.slots()[7].cloned_from.is_none());
    // Captain Elo is re-centred after every breeding step.
    let mean = one.agent_elo().iter().sum::<f64>() / 8.0;
    assert!((mean - 1000.0).abs() < 1e-9);
}

#[test]
fn cloning_rounds_come_every_clone_every_generations_and_partners_can_be_protected() {
    let mut config = small();
    config.breeding.mutation_prob = 0.0;
    config.breeding.clone_every = 2;
    // Resumed after generation 3, between two rounds.
    let one = uninterrupted_and_resumed(&config);
    let h = one.history();
    assert!(!h.clones.is_empty(), "breeding ran");
    assert!(
        h.clones.iter().all(|c| c.generation % 2 == 0),
        "{:?}",
        h.clones
    );
    // The same draws every generation: until a clone is made the run is the research's.
    let (mut every, mut spread) = (small(), small());
    every.breeding.protect_new = 100;
    spread.breeding.protect_new = 100;
    spread.breeding.clone_every = 3;
    let run = |c: CoevolutionConfig| {
        let mut run = CoevolutionRun::new(c).unwrap();
        run_to_end(&mut run);
        fingerprint(&run)
    };
    assert_eq!(run(every), run(spread));
    // Every agent protected as a partner: nothing is cloned.
    let mut all = small();
    all.breeding.protect_partners = all.population();
    let mut run = CoevolutionRun::new(all).unwrap();
    run_to_end(&mut run);
    assert!(run.history().clones.is_empty());
    config.breeding.clone_every = 0;
    let err = CoevolutionRun::new(config).err().unwrap();
    assert!(err.to_string().contains("clone_every"), "{err}");
}

/// The clones of `history` whose target was BERTeam's favourite partner at one of the
/// `last` probes at or before the clone's generation.
fn clones_over_probed_partners(
    history: &berteam_experiments::coevolution::History,
    last: usize,
) -> usize {
    let recent = |g: usize| {
        let before = history.partners.iter().filter(|p| p.generation <= g);
        let agents: Vec<usize> = before.rev().take(last).map(|p| p.agent).collect();
        agents
    };
    history
        .clones
        .iter()
        .filter(|c| recent(c.generation).contains(&c.target))
        .count()
}

#[test]
fn partners_recorded_at_recent_probes_are_never_cloned_over() {
    // Learners only (a fixed member, never replaced, would be the favourite here).
    let mut config = small();
    config.ppo_agents += config.fixed.len();
    config.fixed.clear();
    config.generations = 10;
    config.breeding.mutation_prob = 0.0;
    config.breeding.clone_replacements = 4;
    config.probe_every = 1;
    // Without the option the favourite is cloned over (this seed's run does it).
    let mut plain = CoevolutionRun::new(config.clone()).unwrap();
    run_to_end(&mut plain);
    assert!(clones_over_probed_partners(plain.history(), 3) > 0);
    config.protect_probed_partners = 3;
    let one = uninterrupted_and_resumed(&config);
    let h = one.history();
    assert!(h.clones.len() > 3, "breeding ran: {:?}", h.clones);
    assert_eq!(
        clones_over_probed_partners(h, 3),
        0,
        "{:?} {:?}",
        h.clones,
        h.partners
    );
    // The probes' cadence is part of the training now: fixed on resume.
    let mut run = CoevolutionRun::new(config.clone()).unwrap();
    run.step_generation(&|| {}).unwrap();
    let bytes = run.to_bytes().unwrap();
    let sparser = CoevolutionConfig {
        probe_every: 2,
        ..config.clone()
    };
    let e = CoevolutionRun::from_bytes(&bytes, &sparser).err().unwrap();
    assert!(e.to_string().contains("--protect-probed-partners"), "{e}");
    config.probe_every = 0;
    let e = CoevolutionRun::new(config).err().unwrap();
    assert!(e.to_string().contains("protect_probed_partners"), "{e}");
}

#[test]
fn a_checkpoint_refuses_other_settings_and_damage() {
    let config = small();
    let mut run = CoevolutionRun::new(config.clone()).unwrap();
    run.step_generation(&|| {}).unwrap();
    let bytes = run.to_bytes().unwrap();
    let mut other = config.clone();
    other.breeding.protect_new = 7;
    let e = CoevolutionRun::from_bytes(&bytes, &other).err().unwrap();
    assert!(e.to_string().contains("other settings"), "{e}");
    let longer = CoevolutionConfig {
        generations: 60,
        ..config.clone()
    };
    assert!(CoevolutionRun::from_bytes(&bytes, &longer).is_ok());
    let e = CoevolutionRun::from_bytes(&bytes[..bytes.len() / 2], &config)
        .err()
        .unwrap();
    assert!(e.to_string().contains("checksum"), "{e}");
}

#[test]
fn a_diverging_agent_stops_the_run_with_a_clear_error() {
    let mut config = small();
    config.ppo.adam.learning_rate = 1e38;
    config.ppo.max_grad_norm = 1e30;
    let mut run = CoevolutionRun::new(config).unwrap();
    let err = loop {
        match run.step_generation(&|| {}) {
            Ok(_) if run.finished() => panic!("no divergence detected"),
            Ok(_) => continue,
            Err(e) => break e,
        }
    };
    assert!(
        matches!(
            err,
            CoevolutionError::Population(PopulationError::NotFinite { .. })
        ),
        "{err}"
    );
    assert!(err.to_string().contains("became non-finite"), "{err}");
}

#[test]
fn the_analysis_covers_every_team_and_agent() {
    let mut config = small();
    config.generations = 2;
    let mut run = CoevolutionRun::new(config).unwrap();
    run_to_end(&mut run);
    let a = one_game_analysis(&run, Scoring::Mle);
    assert_eq!(a.agents.len(), 8);
    assert_eq!(a.teams.len(), 36, "8·9/2 unordered teams");
    assert_eq!(a.fixed_teams.len(), 28);
    let total: f64 = a.teams.iter().map(|t| t.occurrence).sum();
    assert!((total - 1.0).abs() < 1e-6, "{total}");
    assert!((a.plain.type_mass.iter().sum::<f64>() - 1.0).abs() < 1e-6);
    assert!(a.teams.iter().all(|t| t.record.iter().sum::<usize>() == 28));
    let best = a.teams.iter().map(|t| t.elo).fold(f64::MIN, f64::max);
    assert_eq!(best, a.best_elo);
    assert_eq!(a.best_beats.len() + a.best_trails.len(), 28);
    assert!(a.plain.expected_elo <= a.best_elo + 1e-9);
    // A fixed member's aggression does not depend on the population: the hard defender is
    // in the defensive cluster, the hard attacker in the aggressive one.
    assert!(!a.agents[6].aggressive, "{:?}", a.agents[6]);
    assert!(a.agents[7].aggressive, "{:?}", a.agents[7]);

    // The research's scale: the same teams and games, other ratings.
    let r = one_game_analysis(&run, Scoring::Research);
    assert_eq!(r.teams.len(), 36);
    assert!(r.teams.iter().all(|t| t.elo.is_finite()));
    let mean = r.fixed_teams.iter().map(|t| t.1).sum::<f64>() / 28.0;
    // Near 1000 but not on it: Adam scales each team's step on its own, so the zero-sum
    // gradient does not keep the mean (the research's ratings are "centred near 0" too).
    assert!((mean - 1000.0).abs() < 50.0, "{mean}");
    assert_ne!(
        r.fixed_teams, a.fixed_teams,
        "a keepout-5 tournament, another fit"
    );
    // A team that never loses rates at least at the fixed teams' centre.
    for t in r.teams.iter().filter(|t| t.record[2] == 0) {
        assert!(t.elo > 950.0, "{t:?}");
    }
}

#[test]
fn probes_count_every_game_and_leave_the_run_untouched() {
    let mut with = CoevolutionRun::new(small()).unwrap();
    let mut without = CoevolutionRun::new(CoevolutionConfig {
        probe_every: 0,
        ..small()
    })
    .unwrap();
    for _ in 0..6 {
        with.step_generation(&|| {}).unwrap();
        without.step_generation(&|| {}).unwrap();
    }
    let probes = &with.history().probes;
    assert_eq!(
        probes.iter().map(|p| p.generation).collect::<Vec<_>>(),
        vec![3, 6]
    );
    for p in probes {
        assert_eq!(p.teams.len(), 2);
        // Two teams, each against the 28 fixed teams of 2v2.
        assert_eq!(p.record.iter().sum::<usize>(), 2 * 28);
        assert!((0.0..=1.0).contains(&p.win_rate()));
    }
    assert!(without.history().probes.is_empty());
    // Each probe logs BERTeam's favourite partner: every team holds at least one of the 8
    // agents, so the most frequent is in at least 1 / 8 of the teams.
    let partners = &with.history().partners;
    assert_eq!(partners.len(), with.history().probes.len());
    for (q, p) in partners.iter().zip(&with.history().probes) {
        assert_eq!(q.generation, p.generation);
        assert!(
            q.agent < 8 && (0.125 - 1e-9..=1.0 + 1e-9).contains(&q.share),
            "{q:?}"
        );
    }
    // The probe draws on streams of its own: training is the same with and without it.
    assert_eq!(member_bytes(&with), member_bytes(&without));
    assert_eq!(with.agent_elo(), without.agent_elo());
    assert_eq!(
        with.selector()
            .exact_distribution(2, None, None)
            .unwrap()
            .probs,
        without
            .selector()
            .exact_distribution(2, None, None)
            .unwrap()
            .probs
    );
}

#[test]
fn dqn_members_learn_clone_within_their_kind_and_resume_exactly() {
    let mut config = small();
    config.ppo_agents = 3;
    config.dqn_agents = 3;
    let mut dqn = config.dqn_config();
    dqn.hidden = vec![16];
    dqn.learning_starts = 50;
    dqn.batch_size = 16;
    config.dqn = Some(dqn);
    config.breeding.mutation_prob = 0.0;
    let one = uninterrupted_and_resumed(&config);
    let kinds: Vec<String> = one.members().iter().map(Member::label).collect();
    assert_eq!(&kinds[..6], ["ppo", "ppo", "ppo", "dqn", "dqn", "dqn"]);
    let h = one.history();
    assert!(!h.clones.is_empty(), "breeding ran");
    for c in &h.clones {
        assert_eq!(
            c.target < 3,
            c.source < 3,
            "a clone stays within its kind: {c:?}"
        );
    }
    let updates: usize = h.generations.iter().map(|g| g.ppo_updates).sum();
    assert!(
        updates > 3 * 6,
        "the DQN agents took gradient steps: {updates}"
    );
    // A checkpoint names the kind it expects.
    let mut other = config.clone();
    other.dqn.as_mut().unwrap().hidden = vec![8];
    let err = CoevolutionRun::from_bytes(&one.to_bytes().unwrap(), &other)
        .err()
        .unwrap();
    assert!(err.to_string().contains("other settings"), "{err}");
}

#[test]
fn defence_agents_shape_to_defend_clone_within_their_role_and_resume_exactly() {
    use berteam_ppo::Potential;
    let mut config = small();
    config.ppo.potential_shaping = 1.0;
    config.defence_agents = 3;
    let one = uninterrupted_and_resumed(&config);
    let h = one.history();
    assert!(!h.clones.is_empty(), "breeding ran");
    assert!(h.generations.iter().any(|g| g.mutants > 0), "mutation ran");
    // Fresh, cloned and mutated agents alike carry their slot's potential.
    for (slot, member) in one.members()[..6].iter().enumerate() {
        let Member::Ppo(agent) = member else {
            panic!("slot {slot} is a PPO agent")
        };
        let role = if slot >= 3 {
            Potential::Defence
        } else {
            Potential::Own
        };
        assert_eq!(agent.config().shaping_potential, role, "slot {slot}");
    }
    for c in &h.clones {
        assert_eq!(
            c.target >= 3,
            c.source >= 3,
            "a clone stays within its role: {c:?}"
        );
    }
    // A checkpoint refuses other roles.
    let mut other = config.clone();
    other.defence_agents = 2;
    let err = CoevolutionRun::from_bytes(&one.to_bytes().unwrap(), &other)
        .err()
        .unwrap();
    assert!(err.to_string().contains("other settings"), "{err}");
    // Defenders need the shaping, and cannot outnumber the PPO agents.
    let mut unshaped = config.clone();
    unshaped.ppo.potential_shaping = 0.0;
    let err = unshaped.validate().unwrap_err().to_string();
    assert!(err.contains("potential_shaping > 0"), "{err}");
    let mut many = config;
    many.defence_agents = 7;
    let err = many.validate().unwrap_err().to_string();
    assert!(err.contains("defence_agents (7) cannot exceed"), "{err}");
}

#[test]
fn a_resume_may_change_the_measurements_cadence_and_trains_the_same() {
    let config = small();
    let mut run = CoevolutionRun::new(config.clone()).unwrap();
    for _ in 0..2 {
        run.step_generation(&|| {}).unwrap();
    }
    let bytes = run.to_bytes().unwrap();
    let quiet = CoevolutionConfig {
        snapshot_every: 0,
        probe_every: 0,
        ..config.clone()
    };
    let mut resumed = CoevolutionRun::from_bytes(&bytes, &quiet).unwrap();
    run_to_end(&mut run);
    run_to_end(&mut resumed);
    assert_eq!(member_bytes(&resumed), member_bytes(&run));
    assert_eq!(resumed.agent_elo(), run.agent_elo());
    assert!(resumed.history().probes.len() < run.history().probes.len());
}

#[test]
fn a_rater_learns_beside_the_run_without_changing_it_and_resumes_exactly() {
    // Weighted training outcomes: the same pushes as BERTeam's.
    let weighted = CoevolutionConfig {
        rater_ipw_cap: Some(13.0),
        ..small()
    };
    let one = check_rater(&weighted);
    let rater = one.rater().unwrap();
    assert_eq!(rater.buffer().len(), one.selector().buffer().len());
    let report =
        berteam_experiments::coevolution::report::markdown(&one_game_analysis(&one, Scoring::Mle));
    assert!(report.contains("weighted by inverse formation"), "{report}");

    // Games of its own, ties kept so that every game reaches the buffer: its winner, or
    // both tied teams.
    let mut own = CoevolutionConfig {
        rater_games: 3,
        ..small()
    };
    own.team_training.min_outcome = 0.25;
    let one = check_rater(&own);
    assert_every_game_kept(one.rater().unwrap(), 3 * own.generations);
    let analysis = one_game_analysis(&one, Scoring::Mle);
    assert_eq!(analysis.rater_games, 3);
    let report = berteam_experiments::coevolution::report::markdown(&analysis);
    assert!(report.contains("on 3 extra games a generation"), "{report}");

    // Its own buffer and batch: the buffer full at its capacity, BERTeam's untouched.
    let sized = CoevolutionConfig {
        rater_capacity: Some(10),
        rater_batch_size: Some(8),
        ..own.clone()
    };
    let one = check_rater(&sized);
    assert_eq!(one.rater().unwrap().buffer().len(), 10);
    assert!(one.selector().buffer().len() > 10);
    let alone = CoevolutionConfig {
        rater_capacity: Some(10),
        ..small()
    };
    let err = CoevolutionRun::new(alone).err().unwrap();
    assert!(err.to_string().contains("needs a rater"), "{err}");

    let both = CoevolutionConfig {
        rater_ipw_cap: Some(13.0),
        ..own.clone()
    };
    let err = CoevolutionRun::new(both).err().unwrap();
    assert!(err.to_string().contains("not both"), "{err}");
}

#[test]
fn berteam_may_learn_from_uniformly_formed_games_instead_and_resumes_exactly() {
    let mut config = CoevolutionConfig {
        berteam_games: 3,
        ..small()
    };
    // Ties kept, so that every game reaches the buffer: its winner, or both tied teams.
    config.team_training.min_outcome = 0.25;
    let one = uninterrupted_and_resumed(&config);
    // Only the uniform games reach BERTeam.
    assert_every_game_kept(one.selector(), 3 * config.generations);
    let plain = in_pool(1, || {
        let mut run = CoevolutionRun::new(CoevolutionConfig {
            berteam_games: 0,
            ..config.clone()
        })
        .unwrap();
        run_to_end(&mut run);
        run
    });
    assert_ne!(
        fingerprint(&one),
        fingerprint(&plain),
        "BERTeam forms the teams, so its data changes the training"
    );
    let analysis = one_game_analysis(&one, Scoring::Mle);
    assert_eq!(analysis.berteam_games, 3);
    let report = berteam_experiments::coevolution::report::markdown(&analysis);
    assert!(
        report.contains("BERTeam learned from 3 games a generation"),
        "{report}"
    );
    // The note stands before the occurrence table, whose rows follow its header unbroken.
    assert!(
        report.contains("|---|---:|---|---:|---:|---:|---:|\n| plain |"),
        "{report}"
    );
    for (bad, needle) in [
        (
            CoevolutionConfig {
                rater_games: 2,
                ..config.clone()
            },
            "cannot both learn",
        ),
        (
            {
                let mut c = config.clone();
                c.team_training.ipw_cap = Some(13.0);
                c
            },
            "IPW cap",
        ),
    ] {
        let err = CoevolutionRun::new(bad).err().unwrap();
        assert!(err.to_string().contains(needle), "{err}");
    }
}

/// With ties kept, each of `games` games puts its winner, or both tied teams, in the buffer of
/// `selector` (and nothing else does).
fn assert_every_game_kept(selector: &berteam_selector::BerteamSelector, games: usize) {
    let kept = selector.buffer().len();
    assert!(
        (games..=2 * games).contains(&kept),
        "{kept} items of {games} games"
    );
}

/// Runs `config` (which has a rater) to the end on one thread and on two with a save and
/// restore in between; checks that the rater changes nothing of the training, learns
/// otherwise than BERTeam, resumes exactly and is analysed. The one-thread run.
fn check_rater(config: &CoevolutionConfig) -> CoevolutionRun {
    let plain = CoevolutionConfig {
        rater_ipw_cap: None,
        rater_games: 0,
        rater_capacity: None,
        rater_batch_size: None,
        ..config.clone()
    };
    let without = in_pool(1, || {
        let mut run = CoevolutionRun::new(plain.clone()).unwrap();
        run_to_end(&mut run);
        run
    });
    let one = in_pool(1, || {
        let mut run = CoevolutionRun::new(config.clone()).unwrap();
        run_to_end(&mut run);
        run
    });
    // It forms no teams and draws from streams of its own: the training is the same.
    assert_eq!(fingerprint(&one), fingerprint(&without));
    let rater = one.rater().expect("a rater");
    assert!(without.rater().is_none());
    let dist = |s: &berteam_selector::BerteamSelector| s.exact_distribution(2, None, None).unwrap();
    assert_ne!(
        dist(rater).probs,
        dist(one.selector()).probs,
        "it learns otherwise"
    );
    assert_ne!(one.state_digest().unwrap(), without.state_digest().unwrap());

    // Two threads, stopped, saved, restored and finished: the same state, the rater included.
    let two = in_pool(2, || {
        let mut run = CoevolutionRun::new(config.clone()).unwrap();
        for _ in 0..3 {
            run.step_generation(&|| {}).unwrap();
        }
        let bytes = run.to_bytes().unwrap();
        let refused = CoevolutionRun::from_bytes(&bytes, &plain).err().unwrap();
        assert!(refused.to_string().contains("other settings"), "{refused}");
        let mut resumed = CoevolutionRun::from_bytes(&bytes, config).unwrap();
        assert_eq!(resumed.state_digest().unwrap(), run.state_digest().unwrap());
        run_to_end(&mut resumed);
        resumed
    });
    assert_eq!(two.state_digest().unwrap(), one.state_digest().unwrap());

    let a = one_game_analysis(&one, Scoring::Mle);
    let r = a.rater.as_ref().expect("the rater's statistics");
    assert!(a.teams.iter().any(|t| t.team == r.most_probable));
    assert!((r.type_mass.iter().sum::<f64>() - 1.0).abs() < 1e-6);
    let report = berteam_experiments::coevolution::report::markdown(&a);
    assert!(report.contains("| rater |"), "{report}");
    assert!(report.contains("The rater, a second BERTeam"), "{report}");
    one
}
