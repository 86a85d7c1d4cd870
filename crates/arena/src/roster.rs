//! Who can be put in a team: a roster of agents, each able to make a fresh policy.

use mctf::{CtfConfig, FixedAgent, Policy};

/// A set of agents, indexed `0..len`, from which teams are drawn.
pub trait Roster: Sync {
    /// Number of agents.
    fn len(&self) -> usize;

    /// Whether the roster is empty.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A short human-readable name of agent `i`.
    fn label(&self, i: usize) -> String;

    /// The identifier of agent `i` in results (the research index for fixed agents).
    fn id(&self, i: usize) -> usize;

    /// A fresh policy playing agent `i` in games of `config`.
    fn policy(&self, i: usize, config: &CtfConfig) -> Box<dyn Policy>;

    /// Whether agent `i` draws nothing from the game's generator and keeps nothing between
    /// games, so that a game of such agents always plays out the same (a tournament plays it
    /// once for all its samples). Default: no.
    fn is_deterministic(&self, _i: usize) -> bool {
        false
    }
}

/// A roster of the fixed research agents.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FixedRoster(pub Vec<FixedAgent>);

impl Roster for FixedRoster {
    fn len(&self) -> usize {
        self.0.len()
    }

    fn label(&self, i: usize) -> String {
        self.0[i].label().to_string()
    }

    fn id(&self, i: usize) -> usize {
        self.0[i].index() as usize
    }

    fn policy(&self, i: usize, config: &CtfConfig) -> Box<dyn Policy> {
        Box::new(self.0[i].policy(config))
    }

    fn is_deterministic(&self, i: usize) -> bool {
        self.0[i].is_deterministic()
    }
}

/// Every unordered team of `size` members drawn with repetition from `0..n`
/// (`a ≤ b ≤ …`), in lexicographic order: `C(n + size − 1, size)` teams.
pub fn unordered_teams(n: usize, size: usize) -> Vec<Vec<usize>> {
    fn extend(n: usize, size: usize, prefix: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if prefix.len() == size {
            out.push(prefix.clone());
            return;
        }
        let start = prefix.last().copied().unwrap_or(0);
        for a in start..n {
            prefix.push(a);
            extend(n, size, prefix, out);
            prefix.pop();
        }
    }
    let mut out = Vec::new();
    extend(n, size, &mut Vec::with_capacity(size), &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn teams_with_repetition() {
        let t = unordered_teams(3, 2);
        assert_eq!(
            t,
            vec![
                vec![0, 0],
                vec![0, 1],
                vec![0, 2],
                vec![1, 1],
                vec![1, 2],
                vec![2, 2]
            ]
        );
        assert_eq!(unordered_teams(7, 2).len(), 28);
        assert_eq!(unordered_teams(6, 2).len(), 21);
        assert_eq!(unordered_teams(4, 3).len(), 20);
    }
}
