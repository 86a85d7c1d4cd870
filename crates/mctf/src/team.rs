//! Teams and player slots.

use serde::{Deserialize, Serialize};

/// One of the two teams. Blue (team 0) owns the right half, red (team 1) the left half.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Team {
    /// Team 0: env players `0..n`, flag home at `(W − W/8, H/2)`.
    Blue,
    /// Team 1: env players `n..2n`, flag home at `(W/8, H/2)`.
    Red,
}

impl Team {
    /// Both teams, blue first (the reference's iteration order).
    pub const BOTH: [Team; 2] = [Team::Blue, Team::Red];

    /// 0 for blue, 1 for red.
    pub const fn index(self) -> usize {
        match self {
            Team::Blue => 0,
            Team::Red => 1,
        }
    }

    /// The other team.
    pub const fn other(self) -> Team {
        match self {
            Team::Blue => Team::Red,
            Team::Red => Team::Blue,
        }
    }

    /// Heading at the start of a game: blue faces west (−90°), red east (90°).
    pub const fn start_heading(self) -> f64 {
        match self {
            Team::Blue => -90.0,
            Team::Red => 90.0,
        }
    }

    /// Lower-case name, as used in score counter names.
    pub const fn name(self) -> &'static str {
        match self {
            Team::Blue => "blue",
            Team::Red => "red",
        }
    }
}

/// Index of a player in the environment (`0..2n`: blue players first, then red).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct PlayerId(pub usize);

impl PlayerId {
    /// The player's team in an `n`-v-`n` game.
    pub const fn team(self, team_size: usize) -> Team {
        if self.0 < team_size {
            Team::Blue
        } else {
            Team::Red
        }
    }
}
