//! The game-score counters of the reference (spec §4.5).

use serde::{Deserialize, Serialize};

use crate::team::Team;

/// Counters kept by the reference, with its names. `tags` include the opponents' out-of-bounds
/// events when `oob_counts_as_tag` is set (spec §10 A1).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Score {
    /// Blue flag captures.
    pub blue_captures: u32,
    /// Tags made by blue (plus red out-of-bounds events, see A1).
    pub blue_tags: u32,
    /// Red-flag pickups by blue.
    pub blue_grabs: u32,
    /// Red flag captures.
    pub red_captures: u32,
    /// Tags made by red (plus blue out-of-bounds events, see A1).
    pub red_tags: u32,
    /// Blue-flag pickups by red.
    pub red_grabs: u32,
}

impl Score {
    /// Captures of a team.
    pub fn captures(&self, team: Team) -> u32 {
        match team {
            Team::Blue => self.blue_captures,
            Team::Red => self.red_captures,
        }
    }

    /// Tags credited to a team.
    pub fn tags(&self, team: Team) -> u32 {
        match team {
            Team::Blue => self.blue_tags,
            Team::Red => self.red_tags,
        }
    }

    /// Grabs of a team.
    pub fn grabs(&self, team: Team) -> u32 {
        match team {
            Team::Blue => self.blue_grabs,
            Team::Red => self.red_grabs,
        }
    }

    pub(crate) fn add_capture(&mut self, team: Team) {
        match team {
            Team::Blue => self.blue_captures += 1,
            Team::Red => self.red_captures += 1,
        }
    }

    pub(crate) fn add_tag(&mut self, team: Team) {
        match team {
            Team::Blue => self.blue_tags += 1,
            Team::Red => self.red_tags += 1,
        }
    }

    pub(crate) fn add_grab(&mut self, team: Team) {
        match team {
            Team::Blue => self.blue_grabs += 1,
            Team::Red => self.red_grabs += 1,
        }
    }

    /// Blue's result: 1 if blue captured more, 0 if red did, 0.5 for a tie (spec §7.1).
    pub fn blue_outcome(&self) -> f64 {
        match self.blue_captures.cmp(&self.red_captures) {
            std::cmp::Ordering::Greater => 1.0,
            std::cmp::Ordering::Less => 0.0,
            std::cmp::Ordering::Equal => 0.5,
        }
    }
}
