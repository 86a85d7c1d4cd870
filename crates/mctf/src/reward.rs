//! Rewards (spec §5): the reference's `sparse` and the research's `custom_rew2`.
//!
//! Both compare the step's snapshot of game events with the previous step's ("rising edge").
//! As upstream, the first snapshot of an env is compared with itself, and snapshots are not
//! cleared by `reset()` (quirk A5): a fresh env per game gives the research's behaviour.

use serde::{Deserialize, Serialize};

/// Which reward function an agent gets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardFn {
    /// Always 0, and no snapshot is kept (the reference's `None` entry).
    #[default]
    None,
    /// The reference's `sparse` reward (±50/±100 events).
    Sparse,
    /// The research's `custom_rew2` (±1 flag events, ±0.05 tags, −1 out of bounds).
    CustomRew2,
}

/// The part of the reference's reward `params` that the reward functions read, from the
/// viewpoint of one agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RewardParams {
    /// The agent's team has picked up the opponents' flag (and still holds it).
    pub team_flag_pickup: bool,
    /// The agent's team captured this step.
    pub team_flag_capture: bool,
    /// The opponents have picked up the agent's flag.
    pub opponent_flag_pickup: bool,
    /// The opponents captured this step.
    pub opponent_flag_capture: bool,
    /// The agent carries the flag.
    pub has_flag: bool,
    /// The agent is tagged (`agent_tagged[self]`).
    pub tagged: bool,
    /// The player the agent tagged this step, if any (`agent_captures[self]`).
    pub tagged_player: Option<usize>,
    /// The agent left the field in the step's last substep (`agent_oob[self]`).
    pub out_of_bounds: bool,
    /// Bit `k` set when player `k` carries a flag.
    pub carriers: u64,
}

impl RewardParams {
    fn carries(&self, player: usize) -> bool {
        self.carriers >> player & 1 == 1
    }
}

impl RewardFn {
    /// The reward for a step, given this step's and the previous step's params.
    pub fn reward(self, now: &RewardParams, prev: &RewardParams) -> f64 {
        match self {
            RewardFn::None => 0.0,
            RewardFn::Sparse => sparse(now, prev),
            RewardFn::CustomRew2 => custom_rew2(now, prev),
        }
    }
}

fn rose(now: bool, prev: bool) -> bool {
    now && !prev
}

fn sparse(now: &RewardParams, prev: &RewardParams) -> f64 {
    let mut r = 0.0;
    if rose(now.opponent_flag_pickup, prev.opponent_flag_pickup) {
        r -= 50.0;
    }
    if rose(now.opponent_flag_capture, prev.opponent_flag_capture) {
        r -= 100.0;
    }
    if rose(now.team_flag_pickup, prev.team_flag_pickup) {
        r += 50.0;
    }
    if rose(now.team_flag_capture, prev.team_flag_capture) {
        r += 100.0;
    }
    // Level, not edge: every step while tagged.
    if now.tagged {
        r -= if prev.has_flag { 100.0 } else { 50.0 };
    }
    if let Some(k) = now.tagged_player {
        r += if prev.carries(k) { 50.0 } else { 100.0 };
    }
    if now.out_of_bounds {
        r -= 100.0;
    }
    r
}

fn custom_rew2(now: &RewardParams, prev: &RewardParams) -> f64 {
    const FLAG_CAPTURE: f64 = 1.0;
    const FLAG_PICKUP: f64 = 1.0;
    const TAG: f64 = 0.05;
    const OOB: f64 = 1.0;
    let mut r = 0.0;
    if rose(now.opponent_flag_pickup, prev.opponent_flag_pickup) {
        r -= FLAG_PICKUP;
    }
    if rose(now.has_flag, prev.has_flag) {
        r += FLAG_PICKUP;
    }
    // Lost the flag (tagged or out of bounds) without a capture.
    if !now.team_flag_capture && prev.has_flag && !now.has_flag {
        r -= FLAG_PICKUP;
    }
    if rose(now.opponent_flag_capture, prev.opponent_flag_capture) {
        r -= FLAG_CAPTURE;
    }
    if rose(now.team_flag_capture, prev.team_flag_capture) {
        r += FLAG_CAPTURE;
    }
    if rose(now.tagged, prev.tagged) {
        r -= TAG;
    }
    if let Some(k) = now.tagged_player {
        r += TAG;
        if prev.carries(k) {
            r += FLAG_PICKUP;
        }
    }
    if now.out_of_bounds {
        r -= OOB;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> RewardParams {
        RewardParams {
            team_flag_pickup: false,
            team_flag_capture: false,
            opponent_flag_pickup: false,
            opponent_flag_capture: false,
            has_flag: false,
            tagged: false,
            tagged_player: None,
            out_of_bounds: false,
            carriers: 0,
        }
    }

    #[test]
    fn custom_rew2_rewards_rising_edges_only() {
        let prev = quiet();
        let grab = RewardParams {
            has_flag: true,
            team_flag_pickup: true,
            carriers: 1,
            ..quiet()
        };
        assert_eq!(RewardFn::CustomRew2.reward(&grab, &prev), 1.0);
        assert_eq!(
            RewardFn::CustomRew2.reward(&grab, &grab),
            0.0,
            "holding is not rewarded"
        );
        let capture = RewardParams {
            team_flag_capture: true,
            ..quiet()
        };
        // Capturing: +1 for the capture, and the lost flag is not penalised.
        assert_eq!(RewardFn::CustomRew2.reward(&capture, &grab), 1.0);
        let dropped = quiet();
        assert_eq!(RewardFn::CustomRew2.reward(&dropped, &grab), -1.0);
    }

    #[test]
    fn custom_rew2_tags_and_bounds() {
        let carrier_was_2 = RewardParams {
            carriers: 1 << 2,
            ..quiet()
        };
        let tag = RewardParams {
            tagged_player: Some(2),
            ..quiet()
        };
        assert_eq!(RewardFn::CustomRew2.reward(&tag, &carrier_was_2), 1.05);
        assert_eq!(RewardFn::CustomRew2.reward(&tag, &quiet()), 0.05);
        let tagged = RewardParams {
            tagged: true,
            ..quiet()
        };
        assert_eq!(RewardFn::CustomRew2.reward(&tagged, &quiet()), -0.05);
        assert_eq!(RewardFn::CustomRew2.reward(&tagged, &tagged), 0.0);
        let oob = RewardParams {
            out_of_bounds: true,
            ..quiet()
        };
        assert_eq!(
            RewardFn::CustomRew2.reward(&oob, &oob),
            -1.0,
            "level, not edge"
        );
    }

    #[test]
    fn sparse_penalises_being_tagged_every_step() {
        let tagged = RewardParams {
            tagged: true,
            ..quiet()
        };
        assert_eq!(RewardFn::Sparse.reward(&tagged, &tagged), -50.0);
        let had_flag = RewardParams {
            has_flag: true,
            ..quiet()
        };
        assert_eq!(RewardFn::Sparse.reward(&tagged, &had_flag), -100.0);
        let tag = RewardParams {
            tagged_player: Some(3),
            ..quiet()
        };
        assert_eq!(RewardFn::Sparse.reward(&tag, &quiet()), 100.0);
        let grab = RewardParams {
            team_flag_pickup: true,
            ..quiet()
        };
        assert_eq!(RewardFn::Sparse.reward(&grab, &quiet()), 50.0);
        assert_eq!(RewardFn::None.reward(&grab, &quiet()), 0.0);
    }
}
