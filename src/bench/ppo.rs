//! `berteam bench ppo`: the PPO learner's update, decisions and games, with the same update
//! through burn for comparison.

use std::time::Instant;

use anyhow::Result;
use berteam_ppo::reference::{self, BurnActorCritic};
use berteam_ppo::{ppo, BufferEnd, EpisodeRecord, PpoActor, PpoAgent, PpoConfig, RolloutBuffer};
use burn::prelude::Device;
use mctf::{play_game, CtfConfig, GameOptions, GameResult, GameRng, Policy, RewardFn};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::{median_ms, threads_label};

/// The figures (medians over the repetitions).
#[derive(Debug, Serialize)]
pub struct PpoFigures {
    ppo_update_ms: f64,
    ppo_update_ms_burn: f64,
    decision_us: f64,
    decision_act_us: f64,
    decision_value_us: f64,
    game_4ppo_ms: f64,
    game_4ppo_steps: f64,
    threads: usize,
}

/// The buffers end with a finished game.
const END: BufferEnd = BufferEnd {
    next_value: 0.0,
    done: true,
};

/// One training game of four recording actors of `agent`, rewarded by `custom_rew2`: the
/// result and the four records.
fn game_of_four(agent: &PpoAgent, rng: &mut GameRng) -> Result<(GameResult, Vec<EpisodeRecord>)> {
    let mut actors = (0..4)
        .map(|_| agent.actor(false))
        .collect::<Result<Vec<_>, _>>()?;
    let mut refs: Vec<&mut dyn Policy> = actors.iter_mut().map(|a| a as &mut dyn Policy).collect();
    let options = GameOptions {
        reward: RewardFn::CustomRew2,
        ..GameOptions::default()
    };
    let result = play_game(&CtfConfig::default(), &mut refs, rng, options)?;
    Ok((
        result,
        actors
            .into_iter()
            .filter_map(PpoActor::into_record)
            .collect(),
    ))
}

/// A full buffer of real game transitions (four fresh agents' games).
fn full_buffer(config: &PpoConfig) -> Result<(PpoAgent, RolloutBuffer)> {
    let agent = PpoAgent::new(config.clone(), 7)?;
    let mut buf = RolloutBuffer::new(config.n_steps, config.net.obs_len);
    let mut game = 0;
    while !buf.is_full() {
        let (_, records) = game_of_four(&agent, &mut GameRng::seed_from_u64(game))?;
        game += 1;
        for r in records {
            for t in 0..r.len() {
                if !buf.is_full() {
                    buf.push(r.step(t));
                }
            }
        }
    }
    Ok((agent, buf))
}

/// Measures and prints.
pub fn run(json: bool, reps: usize) -> Result<()> {
    let reps = reps.max(1);
    let config = PpoConfig::mctf();
    let (agent, buf) = full_buffer(&config)?;
    let (ppo_update_ms, ppo_update_ms_burn) = time_updates(&config, &agent, &buf, reps)?;
    let (act_us, value_us) = time_decision(&config, &agent, &buf);
    let (mut game, mut steps) = (0u64, Vec::new());
    let game_4ppo_ms = median_ms(20 * reps, || {
        let mut rng = GameRng::seed_from_u64(1000 + game);
        let (result, _) = game_of_four(&agent, &mut rng)?;
        game += 1;
        steps.push(result.steps as f64);
        Ok(())
    })?;
    let figures = PpoFigures {
        ppo_update_ms,
        ppo_update_ms_burn,
        decision_us: act_us + value_us,
        decision_act_us: act_us,
        decision_value_us: value_us,
        game_4ppo_ms,
        game_4ppo_steps: steps.iter().sum::<f64>() / steps.len() as f64,
        threads: rayon::current_num_threads(),
    };
    if json {
        println!("{}", serde_json::to_string(&figures)?);
    } else {
        print(&figures, reps);
    }
    Ok(())
}

/// The median update on `buf`, in ms: the project's kernels (of `reps`), and burn's (of at
/// most 3) from the same weights.
fn time_updates(
    config: &PpoConfig,
    agent: &PpoAgent,
    buf: &RolloutBuffer,
    reps: usize,
) -> Result<(f64, f64)> {
    let (mut net, mut rng) = (agent.net().clone(), ChaCha8Rng::seed_from_u64(0));
    let mut optim = ppo::Optimizer::new(&net);
    let native = median_ms(reps, || {
        ppo::update(config, &mut net, &mut optim, buf, END, &mut rng);
        Ok(())
    })?;
    let device = Device::flex().autodiff();
    let mut model = Some(BurnActorCritic::from_net(agent.net(), &device));
    let mut optim = reference::optimizer(config);
    let burn = median_ms(reps.min(3), || {
        let m = model
            .take()
            .expect("the model is put back after each update");
        model = Some(reference::update(
            config, m, &mut optim, buf, END, &mut rng, &device,
        ));
        Ok(())
    })?;
    Ok((native, burn))
}

/// A decision as in a game, in µs: the sampled action of one observation, and its share of
/// the value pass the actor runs over the whole episode at its end.
fn time_decision(config: &PpoConfig, agent: &PpoAgent, buf: &RolloutBuffer) -> (f64, f64) {
    let net = agent.net();
    let d = config.net.obs_len;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut scratch = berteam_ppo::Scratch::default();
    let n = buf.len();
    let rounds = 50;
    let t = Instant::now();
    let mut sink = 0.0f32;
    for _ in 0..rounds {
        for i in 0..n {
            let obs = &buf.obs[i * d..(i + 1) * d];
            sink += net.act_one(obs, false, &mut rng, &mut scratch).log_prob;
        }
    }
    let act_us = t.elapsed().as_secs_f64() * 1e6 / (rounds * n) as f64;
    let mut cache = berteam_kernels::mlp::ForwardCache::default();
    let t = Instant::now();
    for _ in 0..rounds {
        // One episode's worth of observations at a time.
        for chunk in buf.obs.chunks(420 * d) {
            net.value.forward(chunk, chunk.len() / d, &mut cache);
            sink += cache.output()[0];
        }
    }
    let value_us = t.elapsed().as_secs_f64() * 1e6 / (rounds * n) as f64;
    std::hint::black_box(sink);
    (act_us, value_us)
}

/// The figures as lines.
fn print(figures: &PpoFigures, reps: usize) {
    println!(
        "PPO, 64x64 tanh policy and value MLPs ({}, median of {reps}):",
        threads_label(figures.threads)
    );
    println!(
        "  update, 2048 samples, 10 epochs, minibatch 64:  {:8.1} ms",
        figures.ppo_update_ms
    );
    println!(
        "  same update through burn (flex, autodiff):      {:8.1} ms  ({:.1}x)",
        figures.ppo_update_ms_burn,
        figures.ppo_update_ms_burn / figures.ppo_update_ms
    );
    println!(
        "  one decision (sampled action + value):          {:8.2} us  (action {:.2}, value {:.2} batched per episode)",
        figures.decision_us, figures.decision_act_us, figures.decision_value_us
    );
    println!(
        "  game of 4 PPO agents, recording ({:.0} steps):   {:8.2} ms",
        figures.game_4ppo_steps, figures.game_4ppo_ms
    );
}
