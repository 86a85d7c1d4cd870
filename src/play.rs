//! `berteam play` and `berteam render`: one game between two teams of fixed agents.

use std::path::Path;

use anyhow::Result;
use berteam_arena::{play_one, FixedRoster, GameRecord, Seed};
use mctf::render::render_svg;
use mctf::{play_game, FixedAgent, GameOptions, Policy};

use crate::teams::{describe, load_config, parse_team};
use crate::GameArgs;
use berteam_io::write_atomic;

fn outcome_text(blue_outcome: f64) -> &'static str {
    if blue_outcome == 1.0 {
        "blue wins"
    } else if blue_outcome == 0.0 {
        "red wins"
    } else {
        "tie (no capture)"
    }
}

/// Prints one game's result, as text or as one JSON object.
pub fn play(blue: &str, red: &str, game: &GameArgs, json: bool) -> Result<()> {
    let cfg = load_config(game.config.as_deref())?;
    let blue = parse_team(blue, "--blue", cfg.team_size)?;
    let red = parse_team(red, "--red", cfg.team_size)?;
    let roster = FixedRoster(blue.iter().chain(&red).copied().collect());
    let k = cfg.team_size;
    let members: Vec<usize> = (0..2 * k).collect();
    let record = play_one(
        &roster,
        &cfg,
        &members[..k],
        &members[k..],
        Seed(game.seed),
        0,
    )?;
    if json {
        println!("{}", serde_json::to_string(&record)?);
    } else {
        print_record(&record, &blue, &red);
    }
    Ok(())
}

fn print_record(r: &GameRecord, blue: &[FixedAgent], red: &[FixedAgent]) {
    let s = &r.score;
    println!("blue [{}] vs red [{}]", describe(blue), describe(red));
    println!(
        "result: {} (blue_outcome {}) after {} steps",
        outcome_text(r.blue_outcome),
        r.blue_outcome,
        r.steps
    );
    println!(
        "score:  blue captures {}, tags {}, grabs {} | red captures {}, tags {}, grabs {}",
        s.blue_captures, s.blue_tags, s.blue_grabs, s.red_captures, s.red_tags, s.red_grabs
    );
}

/// Plays one game with its trajectory and writes the picture.
pub fn render(blue: &str, red: &str, game: &GameArgs, out: &Path) -> Result<()> {
    let cfg = load_config(game.config.as_deref())?;
    let blue = parse_team(blue, "--blue", cfg.team_size)?;
    let red = parse_team(red, "--red", cfg.team_size)?;
    let mut policies: Vec<_> = blue.iter().chain(&red).map(|a| a.policy(&cfg)).collect();
    let mut refs: Vec<&mut dyn Policy> =
        policies.iter_mut().map(|p| p as &mut dyn Policy).collect();
    let options = GameOptions {
        record_trajectory: true,
        ..GameOptions::default()
    };
    // Stream 0 of the seed: the same game `berteam play` reports.
    let result = play_game(&cfg, &mut refs, &mut Seed(game.seed).rng(0), options)?;
    let labels: Vec<String> = blue.iter().chain(&red).map(|a| a.to_string()).collect();
    let s = &result.score;
    let caption = format!(
        "{} after {} steps ({} s)   blue: {} captures, {} tags, {} grabs   red: {} captures, {} tags, {} grabs   seed {}",
        outcome_text(result.blue_outcome), result.steps, result.steps as f64 * cfg.step_seconds(),
        s.blue_captures, s.blue_tags, s.blue_grabs, s.red_captures, s.red_tags, s.red_grabs, game.seed
    );
    let trajectory = result.trajectory.unwrap_or_default();
    write_atomic(
        out,
        render_svg(&cfg, &trajectory, &labels, &caption).as_bytes(),
    )?;
    eprintln!(
        "wrote {} ({} steps, {})",
        out.display(),
        result.steps,
        outcome_text(result.blue_outcome)
    );
    Ok(())
}
