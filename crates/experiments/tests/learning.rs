//! Does offence get learned? A small population (8 PPO agents, 4 games a generation, seed 0)
//! of each preset for 300 generations, counting decisive games (a capture ended them) in
//! generations 200–299. Measured when this test was written (docs/coevolve/study.md): the
//! `capture` preset 54 of 400 with seed 0 (64 and 44 with seeds 1 and 2), the `recorded`
//! preset 0 of 400 (every game of its 400 generations a tie). The thresholds leave room for
//! last-bit changes of the kernels: a capture preset that no longer attacks fails here.

use berteam_experiments::coevolution::{CoevolutionConfig, CoevolutionRun, Preset};
use berteam_selector::BerteamConfig;

fn decisive_games_200_to_299(preset: Preset) -> usize {
    let mut c: CoevolutionConfig = preset.config();
    c.ppo_agents = 8;
    c.model = BerteamConfig::new(8);
    c.generations = 300;
    c.snapshot_every = 0;
    c.probe_every = 0;
    let mut run = CoevolutionRun::new(c).unwrap();
    while !run.finished() {
        run.step_generation(&|| {}).unwrap();
    }
    let g = &run.history().generations[200..300];
    g.iter().map(|s| s.games - s.ties).sum()
}

#[test]
fn the_capture_preset_learns_to_attack() {
    let decisive = decisive_games_200_to_299(Preset::Capture);
    assert!(
        decisive >= 20,
        "{decisive} decisive games of 400, expected at least 20"
    );
}

#[test]
fn the_recorded_preset_stays_a_stalemate() {
    let decisive = decisive_games_200_to_299(Preset::Recorded);
    assert!(
        decisive <= 4,
        "{decisive} decisive games of 400, expected at most 4"
    );
}
