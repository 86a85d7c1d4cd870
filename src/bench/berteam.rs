//! `berteam bench berteam`: the team selector's update, sampling and exact distribution.

use anyhow::Result;
use berteam_selector::{BerteamConfig, BerteamSelector, BufferConfig, SelectorRng, TrainConfig};
use burn::prelude::Device;
use rand::{Rng, SeedableRng};
use serde::Serialize;

use super::{median_ms, threads_label};

/// The figures, in milliseconds (medians over the repetitions).
#[derive(Debug, Serialize)]
pub struct BerteamFigures {
    update_1024_ms_n7: f64,
    update_1024_ms_n50: f64,
    update_1024_ms_n7_full_attention: f64,
    update_512_64_ms_n50: f64,
    sample25_ms_n7: f64,
    total_dist_ms_n7: f64,
    total_dist_ms_n50: f64,
    threads: usize,
}

fn selector(n: usize, shortcut: bool) -> Result<(BerteamSelector, SelectorRng)> {
    let train = TrainConfig {
        single_token_shortcut: shortcut,
        ..TrainConfig::default()
    };
    let mut sel = BerteamSelector::new(
        BerteamConfig::new(n),
        train,
        BufferConfig::default(),
        &Device::flex(),
        0,
    )?;
    let mut rng = SelectorRng::seed_from_u64(1);
    for _ in 0..2000 {
        let team = vec![rng.random_range(0..n), rng.random_range(0..n)];
        sel.record(team, 1.0, rng.random_range(0.5..2.0))?;
    }
    Ok((sel, rng))
}

/// Measures and prints.
pub fn run(json: bool, reps: usize) -> Result<()> {
    let reps = reps.max(1);
    let update = |n: usize, shortcut: bool, batch: usize, minibatch: usize| -> Result<f64> {
        let (mut sel, mut rng) = selector(n, shortcut)?;
        median_ms(reps, || {
            sel.update(batch, minibatch, &mut rng)?;
            Ok(())
        })
    };
    let (sel7, mut rng7) = selector(7, true)?;
    let (sel50, _) = selector(50, true)?;
    let figures = BerteamFigures {
        update_1024_ms_n7: update(7, true, 1024, 256)?,
        update_1024_ms_n50: update(50, true, 1024, 256)?,
        update_1024_ms_n7_full_attention: update(7, false, 1024, 256)?,
        update_512_64_ms_n50: update(50, true, 512, 64)?,
        sample25_ms_n7: median_ms(reps, || {
            sel7.sample(25, 2, None, None, &mut rng7)?;
            Ok(())
        })?,
        total_dist_ms_n7: median_ms(reps, || {
            sel7.exact_distribution(2, None, None)?;
            Ok(())
        })?,
        total_dist_ms_n50: median_ms(reps, || {
            sel50.exact_distribution(2, None, None)?;
            Ok(())
        })?,
        threads: rayon::current_num_threads(),
    };
    if json {
        println!("{}", serde_json::to_string(&figures)?);
    } else {
        println!(
            "BERTeam, d_model 128, 4 heads, 3+3 layers, ff 512 (median of {reps}, {}):",
            threads_label(figures.threads)
        );
        println!(
            "  update, 1024 samples in minibatches of 256, N = 7:   {:8.1} ms",
            figures.update_1024_ms_n7
        );
        println!(
            "  update, 1024 samples in minibatches of 256, N = 50:  {:8.1} ms",
            figures.update_1024_ms_n50
        );
        println!(
            "  same, N = 7, full cross-attention (burn; no shortcut): {:6.1} ms",
            figures.update_1024_ms_n7_full_attention
        );
        println!(
            "  coevolution's update, 512 in minibatches of 64, N = 50: {:5.1} ms",
            figures.update_512_64_ms_n50
        );
        println!(
            "  sample 25 teams, N = 7:                              {:8.1} ms",
            figures.sample25_ms_n7
        );
        println!(
            "  exact distribution over teams of 2, N = 7:           {:8.1} ms",
            figures.total_dist_ms_n7
        );
        println!(
            "  exact distribution over teams of 2, N = 50:          {:8.1} ms",
            figures.total_dist_ms_n50
        );
    }
    Ok(())
}
