//! PPO learns a task whose optimal policy is known: a corridor of 6 cells, start in cell 0,
//! actions left/right, reward 1 on reaching cell 5 (terminated), a time limit of 20 steps
//! (truncated, bootstrapped). The optimal policy walks right: 5 steps.

use berteam_ppo::{ActorCritic, EpisodeRecord, PpoAgent, PpoConfig, Scratch};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const CELLS: usize = 6;
const LIMIT: usize = 20;

fn one_hot(cell: usize) -> Vec<f32> {
    (0..CELLS)
        .map(|c| if c == cell { 1.0 } else { 0.0 })
        .collect()
}

/// Plays one episode; returns its record (stochastic) or just the steps to the goal.
fn episode(
    net: &ActorCritic,
    deterministic: bool,
    gamma: f32,
    rng: &mut ChaCha8Rng,
) -> (EpisodeRecord, usize) {
    let mut s = Scratch::default();
    let mut rec = EpisodeRecord::default();
    let mut cell = 0usize;
    for t in 0..LIMIT {
        let obs = one_hot(cell);
        let out = net.act_one(&obs, deterministic, rng, &mut s);
        rec.obs.extend_from_slice(&obs);
        rec.actions.push(out.action as u32);
        rec.log_probs.push(out.log_prob);
        rec.values.push(net.value_one(&obs, &mut s));
        cell = if out.action == 1 {
            cell + 1
        } else {
            cell.saturating_sub(1)
        };
        if cell == CELLS - 1 {
            rec.rewards.push(1.0);
            rec.ended = true;
            return (rec, t + 1);
        }
        let mut r = 0.0;
        if t + 1 == LIMIT {
            // Truncated: bootstrap from the value of the state it stopped in.
            r += gamma * net.value_one(&one_hot(cell), &mut s);
            rec.truncated = true;
            rec.ended = true;
        }
        rec.rewards.push(r);
    }
    (rec, LIMIT)
}

#[test]
fn ppo_learns_to_walk_the_corridor() {
    let mut config = PpoConfig::new(CELLS, 2);
    config.n_steps = 256;
    let mut agent = PpoAgent::new(config, 5).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let greedy_steps =
        |agent: &PpoAgent, rng: &mut ChaCha8Rng| episode(agent.net(), true, 0.99, rng).1;
    let before: f64 = (0..50)
        .map(|_| episode(agent.net(), false, 0.99, &mut rng).1 as f64)
        .sum::<f64>()
        / 50.0;
    while agent.transitions() < 40_000 {
        let (rec, _) = episode(agent.net(), false, 0.99, &mut rng);
        agent.absorb(&rec).unwrap();
    }
    let after: f64 = (0..50)
        .map(|_| episode(agent.net(), false, 0.99, &mut rng).1 as f64)
        .sum::<f64>()
        / 50.0;
    eprintln!("mean episode length: {before:.1} untrained, {after:.1} trained");
    assert_eq!(
        greedy_steps(&agent, &mut rng),
        CELLS - 1,
        "the greedy policy walks straight to the goal"
    );
    assert!(
        after < 6.0 && after < before,
        "mean episode length {before} before, {after} after"
    );
    assert!(agent.updates() >= 150);
}
