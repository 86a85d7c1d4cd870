//! Differential tests against episodes recorded from the real Pyquaticus 847b
//! (`tests/data/pyquaticus-847b-traces.jsonl`, see `tests/data/README.md`).
//!
//! Tolerances. The port repeats the reference's arithmetic operation for operation, including
//! its numpy-1.x `float32` round-trips; the differences left are last-bit ones:
//! * numpy's vectorised `arccos` and `**` (SVML on AVX-512 machines) in the keepout slide
//!   differ from the C library in the last bit, and the keepout geometry amplifies that ulp;
//! * the substep takes the sine and cosine of the new and the mean heading from direction
//!   cosines instead of `sin(atan2(..))` (exact identities, ~1.4× faster; last-bit
//!   differences), see `dynamics.rs`.
//!
//! Over all ten episodes the largest differences seen are 6.0e-6 m in position, 5.7e-5° in
//! heading, 1.2e-7 m/s in speed (one `float32` ulp) and 1.1e-10 in thrust, so the test allows
//! 1e-4 m, 1e-3°, 1e-6 m/s and 1e-9, and exact equality for every flag, counter and cooldown
//! (and every whole-game result). Observations were recorded rounded to 6 decimals, so they
//! are compared within 1e-6 (the rounding plus a `float32` ulp), plus, for the angle to another
//! player, the effect of one `float32` ulp of position at that distance (`angular_slack`).

use mctf::observation::ObsNormalizer;
use mctf::{
    Action, CtfConfig, CtfEnv, Decision, FixedAgent, GameOptions, GameRng, PlayerId, Policy, Score,
    Snapshot,
};
use rand::SeedableRng;
use serde::Deserialize;

const POS_TOL: f64 = 1e-4;
const SPEED_TOL: f64 = 1e-6;
const HEADING_TOL: f64 = 1e-3;
const THRUST_TOL: f64 = 1e-9;
const OBS_TOL: f32 = 1e-6;

#[derive(Deserialize)]
struct Episode {
    blue: Vec<u8>,
    red: Vec<u8>,
    seed: u64,
    steps: Vec<Snapshot>,
    result: RecordedResult,
}

#[derive(Deserialize)]
struct RecordedResult {
    steps: usize,
    blue_outcome: f64,
    score: Score,
}

impl Episode {
    fn agents(&self) -> Vec<FixedAgent> {
        self.blue
            .iter()
            .chain(&self.red)
            .map(|&i| FixedAgent::from_index(i).unwrap())
            .collect()
    }
}

fn episodes() -> Vec<Episode> {
    let text = include_str!("data/pyquaticus-847b-traces.jsonl");
    text.lines()
        .map(|l| serde_json::from_str(l).expect("a valid trace line"))
        .collect()
}

/// Extra tolerance for the bearing and relative heading of another player: both are
/// computed from `float32` positions, whose rounding can move a point by one `float32` ulp
/// (1.5e-5 m at 200 m) for a position difference far below the tolerance. Seen from a
/// distance `d`, that is an angle of up to `2 · 1.5e-5 / d` radians (normalised by π).
fn angular_slack(k: usize, rec_obs: &[f32]) -> f32 {
    use mctf::observation::idx;
    if k < idx::OTHERS {
        return 0.0;
    }
    let field = (k - idx::OTHERS) % idx::OTHER_LEN;
    if field != idx::other::BEARING && field != idx::other::RELATIVE_HEADING {
        return 0.0;
    }
    let block = k - field;
    let dmax = 233.606_8_f32;
    let d = (rec_obs[block + idx::other::DISTANCE] + 1.0) * dmax / 2.0;
    2.0 * 1.5e-5 / d.max(1e-3) / std::f32::consts::PI
}

#[derive(Default, Debug)]
struct MaxErrors {
    pos: f64,
    speed: f64,
    heading: f64,
    thrust: f64,
    obs: f32,
}

fn compare(env: &CtfEnv, rec: &Snapshot, label: &str, err: &mut MaxErrors) {
    for (i, (p, r)) in env.players().iter().zip(&rec.players).enumerate() {
        let at = format!("{label} player {i}");
        let pos = (p.pos[0] - r.x).abs().max((p.pos[1] - r.y).abs());
        err.pos = err.pos.max(pos);
        err.speed = err.speed.max((p.speed.value - r.speed).abs());
        err.heading = err.heading.max((p.heading - r.heading).abs());
        err.thrust = err.thrust.max((p.thrust - r.thrust).abs());
        assert!(
            pos <= POS_TOL,
            "{at}: position {:?} vs ({}, {})",
            p.pos,
            r.x,
            r.y
        );
        assert!(
            (p.speed.value - r.speed).abs() <= SPEED_TOL,
            "{at}: speed {} vs {}",
            p.speed.value,
            r.speed
        );
        assert!(
            (p.heading - r.heading).abs() <= HEADING_TOL,
            "{at}: heading {} vs {}",
            p.heading,
            r.heading
        );
        assert!(
            (p.thrust - r.thrust).abs() <= THRUST_TOL,
            "{at}: thrust {} vs {}",
            p.thrust,
            r.thrust
        );
        assert_eq!(
            (p.has_flag, p.is_tagged, p.on_own_side),
            (r.has_flag, r.is_tagged, r.on_own_side),
            "{at}: flags"
        );
        assert_eq!(p.tagging_cooldown, r.tagging_cooldown, "{at}: cooldown");
        let obs = env.observation(PlayerId(i));
        for (k, (a, b)) in obs.iter().zip(&rec.obs[i]).enumerate() {
            let tol = OBS_TOL + angular_slack(k, &rec.obs[i]);
            err.obs = err.obs.max((a - b).abs());
            assert!(
                (a - b).abs() <= tol,
                "{at}: obs[{k}] {a} vs {b} (tolerance {tol})"
            );
        }
    }
    for t in 0..2 {
        let d = (env.flags()[t].pos[0] - rec.flags[t][0])
            .abs()
            .max((env.flags()[t].pos[1] - rec.flags[t][1]).abs());
        assert!(
            d <= POS_TOL,
            "{label}: flag {t} at {:?} vs {:?}",
            env.flags()[t].pos,
            rec.flags[t]
        );
        assert_eq!(
            env.flags()[t].taken,
            rec.flag_taken[t] == 1,
            "{label}: flag {t} taken"
        );
    }
    assert_eq!(env.score(), &rec.score, "{label}: score");
}

/// Replays every recorded episode's actions and compares all state and observations at
/// every step, and the final result.
#[test]
fn replayed_actions_reproduce_every_recorded_step() {
    let mut err = MaxErrors::default();
    for ep in episodes() {
        let mut env = CtfEnv::new(CtfConfig::default()).unwrap();
        compare(
            &env,
            &ep.steps[0],
            &format!("seed {} reset", ep.seed),
            &mut err,
        );
        for (k, snap) in ep.steps.iter().enumerate().skip(1) {
            assert!(
                !env.terminated() && !env.truncated(),
                "seed {}: ended early at {k}",
                ep.seed
            );
            env.step(snap.actions.as_ref().unwrap()).unwrap();
            compare(&env, snap, &format!("seed {} step {k}", ep.seed), &mut err);
        }
        assert!(
            env.terminated() || env.truncated(),
            "seed {}: did not end",
            ep.seed
        );
        assert_eq!(env.steps(), ep.result.steps);
        assert_eq!(env.score().blue_outcome(), ep.result.blue_outcome);
        assert_eq!(env.score(), &ep.result.score);
    }
    println!("largest differences over all episodes: {err:?}");
}

fn chosen_action(
    policy: &mut mctf::FixedPolicy,
    obs: &[f32],
    normalizer: &ObsNormalizer,
    player: usize,
) -> Action {
    let id = PlayerId(player);
    let decision = Decision {
        obs,
        normalizer,
        player: id,
        team: id.team(2),
    };
    policy.heuristic_action(&decision, 1).unwrap()
}

/// Feeds each heuristic agent the recorded observation (and our own) and checks it chooses
/// the recorded action.
#[test]
fn heuristics_choose_the_recorded_actions() {
    let env = CtfEnv::new(CtfConfig::default()).unwrap();
    let normalizer = env.normalizer().clone();
    let (mut checked, mut differ_on_rounded) = (0, 0);
    for ep in episodes() {
        let mut replay = CtfEnv::new(CtfConfig::default()).unwrap();
        let agents = ep.agents();
        let mut policies: Vec<_> = agents
            .iter()
            .map(|a| a.policy(&CtfConfig::default()))
            .collect();
        for k in 1..ep.steps.len() {
            let actions = ep.steps[k].actions.as_ref().unwrap();
            for (i, agent) in agents.iter().enumerate() {
                if *agent == FixedAgent::Random {
                    continue;
                }
                let own = chosen_action(
                    &mut policies[i],
                    replay.observation(PlayerId(i)),
                    &normalizer,
                    i,
                );
                assert_eq!(
                    own, actions[i],
                    "seed {} step {k} player {i} ({agent})",
                    ep.seed
                );
                let rounded =
                    chosen_action(&mut policies[i], &ep.steps[k - 1].obs[i], &normalizer, i);
                if rounded != actions[i] {
                    differ_on_rounded += 1;
                }
                checked += 1;
            }
            replay.step(actions).unwrap();
        }
    }
    println!("{checked} decisions checked; {differ_on_rounded} differ when fed the 6-decimal recorded observation");
    // The recorded observations are rounded; a decision may only flip where a bearing sits
    // within rounding of a ±1° threshold, which must be rare.
    assert!(
        differ_on_rounded * 1000 <= checked,
        "{differ_on_rounded} of {checked}"
    );
}

/// Whole games of heuristic teams, with no recorded actions, reproduce the recorded results.
#[test]
fn heuristic_games_reproduce_recorded_results() {
    let mut played = 0;
    for ep in episodes() {
        let agents = ep.agents();
        if agents.contains(&FixedAgent::Random) {
            continue;
        }
        let mut policies: Vec<_> = agents
            .iter()
            .map(|a| a.policy(&CtfConfig::default()))
            .collect();
        let mut refs: Vec<&mut dyn Policy> =
            policies.iter_mut().map(|p| p as &mut dyn Policy).collect();
        let options = GameOptions {
            record_trajectory: true,
            ..GameOptions::default()
        };
        let result = mctf::play_game(
            &CtfConfig::default(),
            &mut refs,
            &mut GameRng::seed_from_u64(0),
            options,
        )
        .unwrap();
        assert_eq!(result.steps, ep.result.steps, "seed {}", ep.seed);
        assert_eq!(
            result.blue_outcome, ep.result.blue_outcome,
            "seed {}",
            ep.seed
        );
        assert_eq!(result.score, ep.result.score, "seed {}", ep.seed);
        let trajectory = result.trajectory.unwrap();
        for (k, (ours, theirs)) in trajectory.iter().zip(&ep.steps).enumerate().skip(1) {
            assert_eq!(ours.actions, theirs.actions, "seed {} step {k}", ep.seed);
        }
        played += 1;
    }
    assert_eq!(played, 7, "seven recorded episodes have no random agent");
}

#[derive(Deserialize)]
struct RecordedGame {
    blue: Vec<u8>,
    red: Vec<u8>,
    steps: usize,
    blue_outcome: f64,
    score: Score,
}

/// Every unordered heuristic team (agents 0-5) against every other, both sides: 441 games
/// played by the real Pyquaticus 847b. Each must end on the same step with the same score.
#[test]
fn heuristic_round_robin_reproduces_the_reference() {
    let text = include_str!("data/pyquaticus-847b-heuristic-games.jsonl");
    let games: Vec<RecordedGame> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(games.len(), 441);
    for g in &games {
        let mut policies: Vec<_> = g
            .blue
            .iter()
            .chain(&g.red)
            .map(|&i| {
                FixedAgent::from_index(i)
                    .unwrap()
                    .policy(&CtfConfig::default())
            })
            .collect();
        let mut refs: Vec<&mut dyn Policy> =
            policies.iter_mut().map(|p| p as &mut dyn Policy).collect();
        let result = mctf::play_game(
            &CtfConfig::default(),
            &mut refs,
            &mut GameRng::seed_from_u64(0),
            GameOptions::default(),
        )
        .unwrap();
        let at = format!("blue {:?} vs red {:?}", g.blue, g.red);
        assert_eq!(
            (result.steps, result.blue_outcome),
            (g.steps, g.blue_outcome),
            "{at}"
        );
        assert_eq!(result.score, g.score, "{at}");
    }
}

#[derive(Deserialize)]
struct RecordedConfigGame {
    config: String,
    ctf: CtfConfig,
    #[serde(flatten)]
    game: RecordedGame,
}

/// Heuristic round robins played by the real Pyquaticus 847b under other configurations,
/// the defenders built with the game's keepout and catch radius as the research does:
/// A keepout 15; B a 160 × 90 field, keepout 8, catch radius 7, 300 s, first to 2 captures;
/// C three players a side (teams from agents 0, 2, 3, 5); D as A with the untag-radius patch.
/// Each game must end on the same step with the same score.
#[test]
fn heuristic_games_under_other_configurations_reproduce_the_reference() {
    let text = include_str!("data/pyquaticus-847b-config-games.jsonl");
    let games: Vec<RecordedConfigGame> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let mut per_config = std::collections::BTreeMap::new();
    for rec in &games {
        let (cfg, g) = (&rec.ctf, &rec.game);
        cfg.validate().unwrap();
        let mut policies: Vec<_> = g
            .blue
            .iter()
            .chain(&g.red)
            .map(|&i| FixedAgent::from_index(i).unwrap().policy(cfg))
            .collect();
        let mut refs: Vec<&mut dyn Policy> =
            policies.iter_mut().map(|p| p as &mut dyn Policy).collect();
        let result = mctf::play_game(
            cfg,
            &mut refs,
            &mut GameRng::seed_from_u64(0),
            GameOptions::default(),
        )
        .unwrap();
        let at = format!(
            "config {}: blue {:?} vs red {:?}",
            rec.config, g.blue, g.red
        );
        assert_eq!(
            (result.steps, result.blue_outcome),
            (g.steps, g.blue_outcome),
            "{at}"
        );
        assert_eq!(result.score, g.score, "{at}");
        *per_config.entry(rec.config.as_str()).or_insert(0) += 1;
    }
    let counts: Vec<_> = per_config.into_iter().collect();
    assert_eq!(counts, vec![("A", 441), ("B", 441), ("C", 400), ("D", 441)]);
}
