//! The 17 discrete actions (spec §3.1).

use serde::{Deserialize, Serialize};

use crate::dynamics::{Command, Speed};

/// Number of discrete actions.
pub const NUM_ACTIONS: usize = 17;

/// A discrete action `0..17`: a desired speed and a heading change relative to the current
/// heading. 0–7: full speed (1.5 m/s) at 180°, 135°, …, −135°; 8–15: half speed (0.75 m/s)
/// at the same headings; 16: stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub struct Action(u8);

impl Action {
    /// Stop: speed 0, heading unchanged.
    pub const STOP: Action = Action(16);
    /// Full speed straight ahead.
    pub const FULL_AHEAD: Action = Action(4);
    /// Full speed, 90° right.
    pub const FULL_RIGHT: Action = Action(2);
    /// Full speed, 90° left.
    pub const FULL_LEFT: Action = Action(6);
    /// Half speed straight ahead.
    pub const HALF_AHEAD: Action = Action(12);
    /// Half speed, 90° right.
    pub const HALF_RIGHT: Action = Action(10);
    /// Half speed, 90° left.
    pub const HALF_LEFT: Action = Action(14);

    /// The action with this index, if it is below 17.
    pub const fn new(index: u8) -> Option<Action> {
        if (index as usize) < NUM_ACTIONS {
            Some(Action(index))
        } else {
            None
        }
    }

    /// The action's index.
    pub const fn index(self) -> u8 {
        self.0
    }

    /// Desired speed (m/s) and relative heading (degrees) of the reference's `ACTION_MAP`.
    pub fn speed_heading(self) -> (f64, f64) {
        match self.0 {
            16 => (0.0, 0.0),
            i => {
                let speed = if i < 8 { 1.5 } else { 0.75 };
                (speed, 180.0 - 45.0 * (i % 8) as f64)
            }
        }
    }

    /// The command the reference derives from this action; its values are `float32`.
    /// `ACTION_MAP` uses the module constant 1.5 m/s, whatever the config's `max_speed`.
    pub(crate) fn command(self) -> Command {
        let (speed, heading) = self.speed_heading();
        Command {
            speed: Speed {
                value: speed as f32 as f64,
                is_f32: true,
            },
            heading_error: heading as f32 as f64,
        }
    }
}

impl TryFrom<u8> for Action {
    type Error = String;

    fn try_from(index: u8) -> Result<Self, Self::Error> {
        Action::new(index).ok_or_else(|| format!("action {index} is out of range 0..{NUM_ACTIONS}"))
    }
}

impl From<Action> for u8 {
    fn from(a: Action) -> u8 {
        a.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_map_matches_the_reference() {
        assert_eq!(Action(0).speed_heading(), (1.5, 180.0));
        assert_eq!(Action(2).speed_heading(), (1.5, 90.0));
        assert_eq!(Action(4).speed_heading(), (1.5, 0.0));
        assert_eq!(Action(7).speed_heading(), (1.5, -135.0));
        assert_eq!(Action(8).speed_heading(), (0.75, 180.0));
        assert_eq!(Action(14).speed_heading(), (0.75, -90.0));
        assert_eq!(Action(16).speed_heading(), (0.0, 0.0));
        assert!(Action::new(17).is_none());
        assert!(Action::try_from(200).is_err());
    }
}
