//! `berteam bench dqn`: the DQN learner's gradient step, decisions, games and what absorbing
//! one game costs, for the two network sizes of the Table 2 islands.

use anyhow::Result;
use berteam_arena::{play_round, Seed};
use berteam_dqn::update::{gradient_step, StepScratch};
use berteam_dqn::{DqnAgent, DqnConfig, DqnRecord};
use berteam_kernels::AdamState;
use mctf::{CtfConfig, GameOptions, GameRng, RewardFn};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::median_ms;

/// The figures of one network size (medians over the repetitions).
#[derive(Debug, Serialize)]
pub struct DqnFigures {
    hidden: Vec<usize>,
    gradient_step_us: f64,
    decision_us: f64,
    game_4dqn_ms: f64,
    absorb_game_ms: f64,
    absorb_game_steps: f64,
    threads: usize,
}

/// Plays `count` games of four copies of `agent` (recording), on all threads.
fn games(agent: &DqnAgent, count: usize, key: u64) -> Result<Vec<DqnRecord>> {
    let seats = (0..count)
        .map(|_| (0..4).map(|_| agent.actor(true)).collect())
        .collect::<Result<Vec<Vec<_>>, _>>()?;
    let options = GameOptions {
        reward: RewardFn::CustomRew2,
        ..GameOptions::default()
    };
    let played = play_round(&CtfConfig::default(), options, seats, Seed(key), 0, &|| {})?;
    Ok(played
        .into_iter()
        .flat_map(|(_, seats)| seats.into_iter().filter_map(|s| s.into_record()))
        .collect())
}

/// The figures of a DQN learner with these hidden widths, medians of `reps`.
fn measure(hidden: Vec<usize>, reps: usize) -> Result<DqnFigures> {
    let config = DqnConfig {
        hidden: hidden.clone(),
        ..DqnConfig::mctf()
    };
    let (mut agent, mut key) = with_full_buffer(&config)?;
    let gradient_step_us = time_gradient_step(&config, &agent, reps)?;
    let decision_us = time_decision(&agent, reps)?;
    let game_4dqn_ms = median_ms(reps * 4, || {
        key += 1;
        let mut seats: Vec<_> = (0..4)
            .map(|_| agent.actor(true))
            .collect::<Result<_, _>>()?;
        berteam_arena::play_seats(
            &CtfConfig::default(),
            &mut seats,
            &mut GameRng::seed_from_u64(key),
            GameOptions::default(),
        )?;
        Ok(())
    })?;
    // One player's game after another, each taken in by the same learner.
    let records = games(&agent, reps.div_ceil(4) + 1, 999)?;
    let mut next = records.iter().cycle();
    let absorb_game_ms = median_ms(reps, || {
        agent.absorb(next.next().expect("a cycle"))?;
        Ok(())
    })?;
    let absorb_game_steps =
        records.iter().map(|r| r.len() as f64).sum::<f64>() / records.len() as f64;
    Ok(DqnFigures {
        hidden,
        gradient_step_us,
        decision_us,
        game_4dqn_ms,
        absorb_game_ms,
        absorb_game_steps,
        threads: rayon::current_num_threads(),
    })
}

/// A fresh learner whose replay buffer is full of real game transitions, and the first game
/// key its filling did not use.
fn with_full_buffer(config: &DqnConfig) -> Result<(DqnAgent, u64)> {
    let mut agent = DqnAgent::new(config.clone(), 7)?;
    let mut key = 0;
    while agent.buffer().len() < config.buffer_size {
        for rec in games(&agent, 4, key)? {
            agent.absorb(&rec)?;
        }
        key += 1;
    }
    Ok((agent, key))
}

/// One gradient step on `agent`'s buffer, in µs (the median of `reps` runs of 200).
fn time_gradient_step(config: &DqnConfig, agent: &DqnAgent, reps: usize) -> Result<f64> {
    let (mut q, target) = (agent.q().clone(), agent.target().clone());
    let mut adam = AdamState::new(q.params.len());
    let (mut rng, mut scratch) = (ChaCha8Rng::seed_from_u64(0), StepScratch::default());
    let steps = 200;
    let ms = median_ms(reps, || {
        for _ in 0..steps {
            gradient_step(
                config,
                &mut q,
                &target,
                &mut adam,
                agent.buffer(),
                &mut rng,
                &mut scratch,
            );
        }
        Ok(())
    })?;
    Ok(ms * 1000.0 / steps as f64)
}

/// A greedy decision (what an actor does when it does not explore), in µs.
fn time_decision(agent: &DqnAgent, reps: usize) -> Result<f64> {
    let (buf, net) = (agent.buffer(), agent.q());
    let n = buf.len().min(2000);
    let (mut out, mut tmp) = (Vec::new(), Vec::new());
    let ms = median_ms(reps, || {
        let mut sink = 0;
        for i in 0..n {
            net.forward_one(buf.get(i).obs, &mut out, &mut tmp);
            sink += berteam_dqn::update::argmax(&out);
        }
        std::hint::black_box(sink);
        Ok(())
    })?;
    Ok(ms * 1000.0 / n as f64)
}

/// Measures and prints.
pub fn run(json: bool, reps: usize) -> Result<()> {
    let reps = reps.max(1);
    let figures = [measure(vec![64, 64], reps)?, measure(vec![96, 96], reps)?];
    if json {
        println!("{}", serde_json::to_string(&figures)?);
        return Ok(());
    }
    for f in &figures {
        println!(
            "DQN, {:?} ReLU Q-network, replay 10000, batch 32 (median of {reps}):",
            f.hidden
        );
        println!(
            "  gradient step (target, loss, clip, Adam):  {:8.1} us",
            f.gradient_step_us
        );
        println!(
            "  one decision (greedy, batch 1):            {:8.2} us",
            f.decision_us
        );
        println!(
            "  game of 4 DQN agents, recording:           {:8.2} ms",
            f.game_4dqn_ms
        );
        println!(
            "  absorbing one game ({:.0} transitions, 1 step per 4): {:6.2} ms",
            f.absorb_game_steps, f.absorb_game_ms
        );
    }
    Ok(())
}
