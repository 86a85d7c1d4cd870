//! A run's history in blocks of generations: the per-100-generation tables of the study
//! (`docs/coevolve/study.md`), from `history.json` alone, so that they are reproducible from a
//! command (`berteam coevolve-history`).

use std::fmt::Write;

use serde::Serialize;

use super::run::{saturating_sum, GenerationStats, History, Partner};
use crate::population::behaviour::is_aggressive;

/// One block of consecutive generations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Block {
    /// First generation of the block.
    pub start: usize,
    /// One past its last generation (the generations completed at its end).
    pub end: usize,
    /// Training games played.
    pub games: usize,
    /// Of them, decisive (not tied).
    pub decisive: usize,
    /// Clones made.
    pub clones: usize,
    /// The probe taken when the block ended: won, tied and lost against the fixed teams.
    pub probe: Option<[usize; 3]>,
    /// BERTeam's favourite partner at that probe.
    pub partner: Option<Partner>,
    /// The first generation in the block whose breeding cloned over the slot of the partner
    /// BERTeam had when the block began (its last probe at or before the start): the partner
    /// log shows the same slot afterwards, with another policy in it.
    pub partner_replaced: Option<usize>,
    /// Mean policy entropy (nats) over the block's generations with PPO updates.
    pub entropy: Option<f64>,
    /// Aggressive agents and all agents at the block's end, where a snapshot was taken.
    pub aggressive: Option<(usize, usize)>,
    /// BERTeam's mass per team type (by aggressive members) at that snapshot.
    pub type_mass: Option<Vec<f64>>,
    /// Mean seconds a generation (games, agents and breeding, BERTeam's update).
    pub seconds_per_generation: f64,
}

/// The history in blocks of `every` generations (the last one may be shorter).
///
/// # Panics
/// If `every` is 0.
pub fn blocks(history: &History, every: usize) -> Vec<Block> {
    assert!(every > 0, "blocks of at least one generation");
    history
        .generations
        .chunks(every)
        .map(|chunk| {
            let start = chunk[0].generation;
            // Saturating: an edited file's counts may be anything.
            let end = start.saturating_add(chunk.len());
            let entropies: Vec<f64> = history
                .policy_entropy
                .iter()
                .filter(|(g, _)| (start..end).contains(g))
                .map(|&(_, e)| e)
                .collect();
            let snapshot = history.snapshots.iter().find(|s| s.generation == end);
            let partner_before = history.partners.iter().rfind(|p| p.generation <= start);
            let partner_replaced = partner_before.and_then(|p| {
                history
                    .clones
                    .iter()
                    .find(|c| (start..end).contains(&c.generation) && c.target == p.agent)
                    .map(|c| c.generation)
            });
            Block {
                start,
                end,
                games: saturating_sum(chunk.iter().map(|g| g.games)),
                decisive: saturating_sum(chunk.iter().map(GenerationStats::decisive)),
                clones: saturating_sum(chunk.iter().map(|g| g.clones)),
                probe: history
                    .probes
                    .iter()
                    .find(|p| p.generation == end)
                    .map(|p| p.record),
                partner: history
                    .partners
                    .iter()
                    .find(|p| p.generation == end)
                    .copied(),
                partner_replaced,
                entropy: (!entropies.is_empty())
                    .then(|| entropies.iter().sum::<f64>() / entropies.len() as f64),
                aggressive: snapshot.map(|s| {
                    let aggressive = s.aggression.iter().filter(|&&a| is_aggressive(a));
                    (aggressive.count(), s.aggression.len())
                }),
                type_mass: snapshot.map(|s| s.type_mass.clone()),
                seconds_per_generation: chunk
                    .iter()
                    .map(|g| g.seconds.iter().sum::<f64>())
                    .sum::<f64>()
                    / chunk.len() as f64,
            }
        })
        .collect()
}

/// The blocks as a Markdown table.
pub fn markdown(blocks: &[Block]) -> String {
    let mut o = String::from(
        "| generations | decisive games | clones | probe won / tied / lost | partner (share) | \
         policy entropy | aggressive agents | team-type mass | s / generation |\n\
         |---|---:|---:|---|---|---:|---|---|---:|\n",
    );
    let dash = || "—".to_string();
    for b in blocks {
        let _ = writeln!(
            o,
            "| {}–{} | {} of {} | {} | {} | {} | {} | {} | {} | {:.2} |",
            b.start,
            b.end - 1,
            b.decisive,
            b.games,
            b.clones,
            b.probe
                .map_or_else(dash, |[w, t, l]| format!("{w} / {t} / {l}")),
            b.partner
                .map_or_else(dash, |p| format!("{} ({:.2})", p.agent, p.share))
                + &b.partner_replaced
                    .map_or_else(String::new, |g| format!(", its slot cloned over at {g}")),
            b.entropy.map_or_else(dash, |e| format!("{e:.3}")),
            b.aggressive
                .map_or_else(dash, |(a, n)| format!("{a} of {n}")),
            b.type_mass.as_ref().map_or_else(dash, |m| {
                m.iter()
                    .map(|x| format!("{x:.2}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }),
            b.seconds_per_generation
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    fn committed(run: &str) -> History {
        let path = format!(
            "{}/../../docs/coevolve/{run}/history.json",
            env!("CARGO_MANIFEST_DIR")
        );
        serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
    }

    /// The capture preset's seed 2 in blocks of 1,000: the decisive games the study quotes.
    #[test]
    fn the_committed_run_gives_the_studys_decisive_games() {
        let b = blocks(&committed("capture/seed-2"), 1000);
        let decisive: Vec<usize> = b.iter().map(|b| b.decisive).collect();
        assert_eq!(
            decisive,
            [9372, 3841, 4081, 5975, 6230, 5913, 5915, 4831],
            "docs/coevolve/study.md, full runs"
        );
        assert!(b.iter().all(|b| b.games == 25_000));
        assert_eq!(b.iter().map(|b| b.clones).sum::<usize>(), 349);
        // Snapshots every 500 generations: one at each block's end.
        assert!(b.iter().all(|b| b.aggressive.is_some_and(|(_, n)| n == 50)));
    }

    /// The late clones over the partner's slot that the study found in two arms.
    #[test]
    fn a_clone_over_the_partners_slot_is_flagged() {
        for (run, block, generation) in [("study/dqn-s0", 14, 1483), ("study/k15np-s0", 13, 1363)] {
            let b = blocks(&committed(run), 100);
            assert_eq!(b[block].partner_replaced, Some(generation), "{run}");
            let flagged = b.iter().filter(|b| b.partner_replaced.is_some()).count();
            assert_eq!(flagged, 1, "{run}: the partner's slot was cloned over once");
            let row = format!("its slot cloned over at {generation}");
            assert!(markdown(&b).contains(&row), "{run}");
        }
    }

    #[test]
    fn a_short_last_block_and_the_table() {
        let h = committed("capture/seed-0");
        let n = h.generations.len();
        let b = blocks(&h, 3000);
        assert_eq!(b.len(), n.div_ceil(3000));
        assert_eq!(b.last().unwrap().end, n);
        let table = markdown(&b);
        assert_eq!(table.lines().count(), 2 + b.len());
        assert!(table.contains("| 0–2999 | "), "{table}");
    }
}
