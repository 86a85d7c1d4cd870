//! The agent in Marine CTF games: records, episode ends, buffer boundaries, save/load.

use berteam_ppo::{EpisodeRecord, PpoActor, PpoAgent, PpoConfig};
use mctf::{
    play_game, CtfConfig, Feedback, FixedAgent, GameOptions, GameRng, Policy, RewardFn, Team,
};
use rand::SeedableRng;

fn small_config() -> PpoConfig {
    let mut c = PpoConfig::mctf();
    c.n_steps = 300;
    c
}

/// Two recording actors of `agent` (blue) against a fixed attacker and defender, rewarded by
/// `custom_rew2`: the result and a record per seat (`None` for the fixed ones).
fn game(agent: &PpoAgent, seed: u64) -> (mctf::GameResult, Vec<Option<EpisodeRecord>>) {
    let config = CtfConfig::default();
    let mut actors = [agent.actor(false).unwrap(), agent.actor(false).unwrap()];
    let mut fixed = [FixedAgent::ALL[0], FixedAgent::ALL[3]].map(|f| f.policy(&config));
    let mut refs: Vec<&mut dyn Policy> = actors.iter_mut().map(|a| a as &mut dyn Policy).collect();
    refs.extend(fixed.iter_mut().map(|f| f as &mut dyn Policy));
    let options = GameOptions {
        reward: RewardFn::CustomRew2,
        ..GameOptions::default()
    };
    let result = play_game(
        &config,
        &mut refs,
        &mut GameRng::seed_from_u64(seed),
        options,
    )
    .unwrap();
    let mut records: Vec<_> = actors.into_iter().map(|a| a.into_record()).collect();
    records.extend([None, None]);
    (result, records)
}

#[test]
fn games_record_every_step_and_are_reproducible() {
    let agent = PpoAgent::new(small_config(), 1).unwrap();
    let (result, records) = game(&agent, 4);
    assert_eq!(records.len(), 4);
    assert!(
        records[2].is_none() && records[3].is_none(),
        "fixed seats record nothing"
    );
    for rec in records.iter().take(2) {
        let rec = rec.as_ref().unwrap();
        assert_eq!(rec.len(), result.steps);
        assert_eq!(rec.obs.len(), 45 * result.steps);
        assert_eq!(rec.rewards.len(), result.steps);
        assert!(rec.ended);
        assert_eq!(
            rec.truncated,
            result.blue_outcome == 0.5 && result.steps == 420
        );
        assert!(rec
            .obs
            .iter()
            .all(|x| x.is_finite() && x.abs() <= 1.0 + 1e-6));
    }
    let (again, records_again) = game(&agent, 4);
    assert_eq!(
        (result.steps, result.blue_outcome),
        (again.steps, again.blue_outcome)
    );
    assert_eq!(records, records_again);
    let (_, other) = game(&agent, 5);
    assert_ne!(records, other, "another seed, another game");
}

/// One step of `actor`: it acts on `obs`, then sees `next` with `reward` and the ending
/// `(terminated, truncated)`.
fn step(actor: &mut PpoActor, obs: &[f32], next: &[f32], reward: f64, end: (bool, bool)) {
    let env = mctf::CtfEnv::new(CtfConfig::default()).unwrap();
    let decision = mctf::Decision {
        obs,
        normalizer: env.normalizer(),
        player: mctf::PlayerId(0),
        team: Team::Blue,
    };
    actor.act(&decision, &mut GameRng::seed_from_u64(0));
    actor.observe(&Feedback {
        next_obs: next,
        reward,
        terminated: end.0,
        truncated: end.1,
    });
}

#[test]
fn truncation_adds_the_discounted_final_value() {
    let agent = PpoAgent::new(small_config(), 2).unwrap();
    let mut actor = agent.actor(false).unwrap();
    let obs = vec![0.1f32; 45];
    let next = vec![-0.2f32; 45];
    step(&mut actor, &obs, &next, 0.5, (false, true));
    let rec = actor.record().unwrap();
    let v = agent
        .net()
        .value_one(&next, &mut berteam_ppo::Scratch::default());
    assert!((rec.rewards[0] - (0.5 + 0.99 * v)).abs() < 1e-6);
    assert!(rec.ended && rec.truncated);
    assert!((rec.reward_sum() - 0.5).abs() < 1e-6);

    // A terminated step is not bootstrapped.
    let mut actor = agent.actor(false).unwrap();
    step(&mut actor, &obs, &next, 1.0, (true, false));
    assert_eq!(actor.record().unwrap().rewards, vec![1.0]);

    // With the research's handling a timeout is terminal: no bootstrap either.
    let research = PpoAgent::new(
        PpoConfig {
            timeout_bootstrap: false,
            ..small_config()
        },
        2,
    )
    .unwrap();
    let mut actor = research.actor(false).unwrap();
    step(&mut actor, &obs, &next, 0.5, (false, true));
    let rec = actor.record().unwrap();
    assert!(rec.ended && rec.truncated);
    assert_eq!(rec.rewards, vec![0.5]);
    assert_eq!(
        rec.values.len(),
        1,
        "every recorded step still has its value"
    );
}

#[test]
fn buffer_fills_across_games_and_continues_after_an_update() {
    let mut agent = PpoAgent::new(small_config(), 3).unwrap();
    let mut absorbed = 0;
    let mut updates = 0;
    let mut seed = 0;
    while updates == 0 {
        let (_, records) = game(&agent, seed);
        seed += 1;
        for rec in records.into_iter().flatten() {
            absorbed += rec.len();
            updates += agent.absorb(&rec).unwrap().len();
        }
    }
    assert_eq!(agent.updates(), updates as u64);
    assert_eq!(agent.buffer().len(), absorbed - 300 * updates);
    // The update cut a game: the buffer resumes mid-episode (no episode start at 0) unless the
    // game ended exactly at the boundary.
    if !agent.buffer().is_empty() {
        assert!(agent.buffer().episode_starts.iter().filter(|&&s| s).count() <= 1);
    }
}

#[test]
fn save_and_load_round_trip_exactly() {
    let mut agent = PpoAgent::new(small_config(), 4).unwrap();
    for seed in 0..2 {
        let (_, records) = game(&agent, seed);
        for rec in records.into_iter().flatten() {
            agent.absorb(&rec).unwrap();
        }
    }
    assert!(agent.updates() >= 1 && !agent.buffer().is_empty());
    let mut loaded = PpoAgent::from_bytes(&agent.to_bytes()).unwrap();
    assert_eq!(loaded, agent);
    // Same next game, same next update.
    let (_, a) = game(&agent, 10);
    let (_, b) = game(&loaded, 10);
    assert_eq!(a, b);
    for (ra, rb) in a.iter().flatten().zip(b.iter().flatten()) {
        assert_eq!(agent.absorb(ra).unwrap(), loaded.absorb(rb).unwrap());
    }
    assert_eq!(loaded, agent);
}

#[test]
fn bad_files_and_settings_are_refused() {
    assert!(PpoAgent::from_bytes(b"not json").is_err());
    let agent = PpoAgent::new(small_config(), 5).unwrap();
    let text = String::from_utf8(agent.to_bytes()).unwrap();
    let other_format = text.replacen("berteam-ppo-agent/1", "berteam-ppo-agent/0", 1);
    let err = PpoAgent::from_bytes(other_format.as_bytes())
        .unwrap_err()
        .to_string();
    assert!(err.contains("format"), "{err}");
    let truncated = &text.as_bytes()[..text.len() / 2];
    assert!(PpoAgent::from_bytes(truncated).is_err());
    let mut bad = small_config();
    bad.minibatch = 0;
    assert!(PpoAgent::new(bad, 0).is_err());
    let mut bad = small_config();
    bad.gamma = 1.5;
    assert!(PpoAgent::new(bad, 0).is_err());
    let toy = PpoAgent::new(PpoConfig::new(6, 2), 0).unwrap();
    assert!(
        toy.actor(false).is_err(),
        "a 2-action network cannot play Marine CTF"
    );
}

#[test]
fn potential_shaping_adds_the_discounted_difference_and_is_kept_apart() {
    use mctf::observation::idx;
    let shaped = PpoAgent::new(
        PpoConfig {
            potential_shaping: 2.0,
            ..small_config()
        },
        3,
    )
    .unwrap();
    let mut obs = vec![0.0f32; 45];
    obs[idx::HAS_FLAG] = -1.0;
    obs[idx::OPPONENT_HOME_DISTANCE] = 0.5;
    let mut actor = shaped.actor(false).unwrap();
    // Closer to the opponents' flag: Φ goes from −0.5 to −0.3.
    let mut next = obs.clone();
    next[idx::OPPONENT_HOME_DISTANCE] = 0.3;
    step(&mut actor, &obs, &next, 0.25, (false, false));
    let f = 2.0 * (0.99 * -0.3f32 - -0.5);
    let rec = actor.record().unwrap();
    assert!((rec.rewards[0] - (0.25 + f)).abs() < 1e-6);
    assert!(
        (rec.reward_sum() - 0.25).abs() < 1e-6,
        "the game's own return"
    );
    // Carrying: Φ = 1 − distance home; a terminal step has Φ(s′) = 0.
    let mut carrying = obs.clone();
    carrying[idx::HAS_FLAG] = 1.0;
    carrying[idx::OWN_HOME_DISTANCE] = 0.2;
    step(&mut actor, &carrying, &next, 1.0, (true, false));
    let rec = actor.record().unwrap();
    assert!((rec.rewards[1] - (1.0 + 2.0 * (0.0 - 0.8))).abs() < 1e-6);
    assert!((rec.reward_sum() - 1.25).abs() < 1e-6);
    // Off by default: the rewards are the game's.
    let mut plain = PpoAgent::new(small_config(), 3)
        .unwrap()
        .actor(false)
        .unwrap();
    step(&mut plain, &carrying, &next, 1.0, (true, false));
    assert_eq!(plain.record().unwrap().rewards, vec![1.0]);
}

#[test]
fn a_damaged_rollout_buffer_is_refused_by_name() {
    let mut agent = PpoAgent::new(small_config(), 6).unwrap();
    let (_, records) = game(&agent, 0);
    for rec in records.into_iter().flatten() {
        agent.absorb(&rec).unwrap();
    }
    assert!(!agent.buffer().is_empty());
    let saved: serde_json::Value = serde_json::from_slice(&agent.to_bytes()).unwrap();
    let damaged = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = saved.clone();
        edit(&mut v["buffer"]);
        let err = PpoAgent::from_bytes(&serde_json::to_vec(&v).unwrap()).unwrap_err();
        err.to_string()
    };
    assert!(damaged(&|b| b["obs_len"] = 3.into()).contains("observation length 3"));
    assert!(damaged(&|b| {
        b["rewards"].as_array_mut().unwrap().pop();
    })
    .contains("rewards"));
    assert!(damaged(&|b| {
        b["obs"].as_array_mut().unwrap().truncate(5);
    })
    .contains("observations"));
    assert!(damaged(&|b| b["actions"][0] = 99.into()).contains("action 99"));
}
