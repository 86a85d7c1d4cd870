//! The two MAP-Elites breeders' choices of targets and sources, on one island's agents with
//! their behaviour (aggression) and fitness. Pure functions; the run applies them.
//!
//! * **Niche-protected rule** (the research's "MAP-Elites", spec §6.2): the niche of `j` is
//!   every agent of the island within `radius` of it in behaviour space. An agent alone in its
//!   niche is protected; the others are targets weighted by their *comparative* fitness
//!   `f_j − mean(f over j's niche, j included)`, and sources are weighted by raw fitness.
//! * **Grid archive** (MAP-Elites proper): the behaviour axis cut into cells of
//!   `cell_width` in `log2(aggression)`; each occupied cell's fittest agent is its elite. Elites
//!   are never targets and are the only sources: the population keeps the best agent found for
//!   every behaviour, and new agents are copies of archive members.

use crate::population::breeding::Selection;

/// Comparative fitness of every agent of `pool` (indexed by slot; other slots 0), and the
/// agents of `pool` with at least one other agent within `radius` (the unprotected ones).
pub fn niche_protected(
    behaviour: &[f64],
    fitness: &[f64],
    pool: &[usize],
    radius: f64,
) -> (Vec<f64>, Vec<usize>) {
    let mut comparative = vec![0.0; fitness.len()];
    let mut crowded = Vec::new();
    for &j in pool {
        let niche: Vec<usize> = pool
            .iter()
            .copied()
            .filter(|&i| (behaviour[i] - behaviour[j]).abs() <= radius)
            .collect();
        let mean = niche.iter().map(|&i| fitness[i]).sum::<f64>() / niche.len() as f64;
        comparative[j] = fitness[j] - mean;
        if niche.len() > 1 {
            crowded.push(j);
        }
    }
    (comparative, crowded)
}

/// The grid cell of an aggression value (cells of `width` in `log2`).
pub fn cell(aggression: f64, width: f64) -> i64 {
    (aggression.max(1e-9).log2() / width).floor() as i64
}

/// The elites of the archive over `pool`: the fittest agent of each occupied cell (ties: the
/// lower slot), in slot order.
pub fn grid_elites(behaviour: &[f64], fitness: &[f64], pool: &[usize], width: f64) -> Vec<usize> {
    let mut best: Vec<(i64, usize)> = Vec::new();
    for &j in pool {
        let c = cell(behaviour[j], width);
        match best.iter_mut().find(|(bc, _)| *bc == c) {
            Some((_, e)) if fitness[j] > fitness[*e] => *e = j,
            Some(_) => {}
            None => best.push((c, j)),
        }
    }
    let mut elites: Vec<usize> = best.into_iter().map(|(_, e)| e).collect();
    elites.sort_unstable();
    elites
}

/// Targets weighted by comparative fitness, sources by raw fitness, both through the
/// weighting of the run's fitness (softmax for Elo, proportional for a win rate).
pub struct NicheSelection<'a> {
    /// The run's weighting on raw fitness.
    pub raw: &'a dyn Selection,
    /// The same weighting on comparative fitness.
    pub comparative: &'a dyn Selection,
}

impl Selection for NicheSelection<'_> {
    fn target_probs(&self, pool: &[usize]) -> Vec<f64> {
        self.comparative.target_probs(pool)
    }
    fn source_probs(&self, pool: &[usize]) -> Vec<f64> {
        self.raw.source_probs(pool)
    }
    fn score(&self, slot: usize) -> f64 {
        self.raw.score(slot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lonely_agents_are_protected_and_fitness_is_relative_to_the_niche() {
        // Agents 0-2 crowd around 1.0; agent 3 is alone at 5.0.
        let behaviour = [1.0, 1.4, 0.8, 5.0];
        let fitness = [0.9, 0.3, 0.6, 0.1];
        let (comp, crowded) = niche_protected(&behaviour, &fitness, &[0, 1, 2, 3], 1.0);
        assert_eq!(crowded, vec![0, 1, 2]);
        assert!((comp[0] - (0.9 - 0.6)).abs() < 1e-12);
        // Agent 1's niche is {0, 1, 2} (|1.4 − 0.8| ≤ 1), mean 0.6.
        assert!((comp[1] - (0.3 - 0.6)).abs() < 1e-12);
        assert_eq!(comp[3], 0.0, "alone: its own mean");
        // With a radius of 0.5, agent 2 is within reach of 0 only, agent 1 of 0 only.
        let (_, crowded) = niche_protected(&behaviour, &fitness, &[0, 1, 2, 3], 0.5);
        assert_eq!(crowded, vec![0, 1, 2]);
        let (_, crowded) = niche_protected(&behaviour, &fitness, &[1, 2, 3], 0.5);
        assert!(crowded.is_empty(), "1.4 and 0.8 are 0.6 apart");
    }

    #[test]
    fn the_archive_keeps_the_fittest_of_each_cell() {
        // Cells of width 1 in log2: [0.5, 1) → −1, [1, 2) → 0, [2, 4) → 1.
        assert_eq!(cell(0.7, 1.0), -1);
        assert_eq!(cell(1.0, 1.0), 0);
        assert_eq!(cell(3.9, 1.0), 1);
        assert_eq!(
            cell(0.0, 1.0),
            cell(1e-9, 1.0),
            "zero aggression has a cell"
        );
        let behaviour = [1.2, 1.9, 0.6, 3.0, 2.5];
        let fitness = [0.2, 0.5, 0.1, 0.4, 0.4];
        assert_eq!(
            grid_elites(&behaviour, &fitness, &[0, 1, 2, 3, 4], 1.0),
            vec![1, 2, 3]
        );
    }
}
