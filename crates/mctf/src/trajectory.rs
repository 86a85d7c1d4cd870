//! Recorded games, in the format of the reference traces (`tests/data`), so that recordings
//! of either simulator can be compared, replayed and rendered.

use serde::{Deserialize, Serialize};

use crate::action::Action;
use crate::env::CtfEnv;
use crate::score::Score;

/// One player's state: `[x, y, speed, heading, thrust, has_flag, is_tagged, on_own_side,
/// tagging_cooldown]` in JSON.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "PlayerTuple", into = "PlayerTuple")]
pub struct PlayerState {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Speed (m/s).
    pub speed: f64,
    /// Heading (nautical degrees).
    pub heading: f64,
    /// Thrust.
    pub thrust: f64,
    /// Carries the opponents' flag.
    pub has_flag: bool,
    /// Tagged.
    pub is_tagged: bool,
    /// On its own side.
    pub on_own_side: bool,
    /// Tagging cooldown (s).
    pub tagging_cooldown: f64,
}

type PlayerTuple = (f64, f64, f64, f64, f64, bool, bool, bool, f64);

impl From<PlayerTuple> for PlayerState {
    fn from(t: PlayerTuple) -> Self {
        Self {
            x: t.0,
            y: t.1,
            speed: t.2,
            heading: t.3,
            thrust: t.4,
            has_flag: t.5,
            is_tagged: t.6,
            on_own_side: t.7,
            tagging_cooldown: t.8,
        }
    }
}

impl From<PlayerState> for PlayerTuple {
    fn from(p: PlayerState) -> Self {
        (
            p.x,
            p.y,
            p.speed,
            p.heading,
            p.thrust,
            p.has_flag,
            p.is_tagged,
            p.on_own_side,
            p.tagging_cooldown,
        )
    }
}

/// The state after a reset (no actions) or after a step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// The actions applied in this step, by player; `None` for the reset snapshot.
    pub actions: Option<Vec<Action>>,
    /// Every player's state.
    pub players: Vec<PlayerState>,
    /// Blue and red flag positions.
    pub flags: [[f64; 2]; 2],
    /// Whether each flag is taken (0/1).
    pub flag_taken: [u8; 2],
    /// Score counters.
    pub score: Score,
    /// Normalised observations by player (omitted when not recorded).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obs: Vec<Vec<f32>>,
}

impl Snapshot {
    /// The env's current state, with the actions that led to it.
    pub fn capture(env: &CtfEnv, actions: Option<&[Action]>, with_obs: bool) -> Self {
        let players = env
            .players()
            .iter()
            .map(|p| PlayerState {
                x: p.pos[0],
                y: p.pos[1],
                speed: p.speed.value,
                heading: p.heading,
                thrust: p.thrust,
                has_flag: p.has_flag,
                is_tagged: p.is_tagged,
                on_own_side: p.on_own_side,
                tagging_cooldown: p.tagging_cooldown,
            })
            .collect();
        let flags = env.flags();
        let obs = if with_obs {
            (0..players_len(env))
                .map(|i| env.observation(crate::team::PlayerId(i)).to_vec())
                .collect()
        } else {
            Vec::new()
        };
        Self {
            actions: actions.map(<[Action]>::to_vec),
            players,
            flags: [flags[0].pos, flags[1].pos],
            flag_taken: [u8::from(flags[0].taken), u8::from(flags[1].taken)],
            score: *env.score(),
            obs,
        }
    }
}

fn players_len(env: &CtfEnv) -> usize {
    env.players().len()
}

/// A whole game, snapshot 0 being the reset state.
pub type Trajectory = Vec<Snapshot>;
