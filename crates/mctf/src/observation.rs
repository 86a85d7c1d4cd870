//! The per-agent observation (spec §3.2) and its normalisation (spec §3.3).
//!
//! Layout for an `n`-v-`n` game: 21 own features, then 8 features for each teammate
//! (ascending id) and each opponent (ascending id): `21 + 8·(2n − 1)` values, 45 for 2v2.
//! Values are normalised per feature as `(x − centre) / half_range` in `float32` and are
//! not clipped (quirk A7).

use crate::config::CtfConfig;
use crate::dynamics::Player;
use crate::field::Field;
use crate::geometry::{heading_of, py_mod, range_bearing_f32, range_bearing_f64, relative_bearing};
use crate::score::Score;

/// Indices of the own features in an observation vector.
pub mod idx {
    /// Bearing to the opponent flag home (degrees).
    pub const OPPONENT_HOME_BEARING: usize = 0;
    /// Distance to the opponent flag home (m).
    pub const OPPONENT_HOME_DISTANCE: usize = 1;
    /// Bearing to the own flag home.
    pub const OWN_HOME_BEARING: usize = 2;
    /// Distance to the own flag home.
    pub const OWN_HOME_DISTANCE: usize = 3;
    /// Bearing of wall `k` is at `WALL + 2k`, its distance at `WALL + 2k + 1`.
    pub const WALL: usize = 4;
    /// Bearing to the closest point of the scrimmage line.
    pub const SCRIMMAGE_BEARING: usize = 12;
    /// Distance to the scrimmage line.
    pub const SCRIMMAGE_DISTANCE: usize = 13;
    /// Own speed (m/s).
    pub const SPEED: usize = 14;
    /// Own flag status.
    pub const HAS_FLAG: usize = 15;
    /// On own side.
    pub const ON_SIDE: usize = 16;
    /// Tagging cooldown (s; full = can tag).
    pub const TAGGING_COOLDOWN: usize = 17;
    /// Is tagged.
    pub const IS_TAGGED: usize = 18;
    /// Own team's captures.
    pub const TEAM_SCORE: usize = 19;
    /// Opponent team's captures.
    pub const OPPONENT_SCORE: usize = 20;
    /// First feature of the first other player.
    pub const OTHERS: usize = 21;
    /// Features per other player.
    pub const OTHER_LEN: usize = 8;
    /// Offsets within one other player's block.
    pub mod other {
        /// Bearing from me.
        pub const BEARING: usize = 0;
        /// Distance from me.
        pub const DISTANCE: usize = 1;
        /// Its heading relative to the direction towards me (0 = pointed at me).
        pub const RELATIVE_HEADING: usize = 2;
        /// Its speed.
        pub const SPEED: usize = 3;
        /// Carries a flag.
        pub const HAS_FLAG: usize = 4;
        /// On its own side.
        pub const ON_SIDE: usize = 5;
        /// Its tagging cooldown.
        pub const TAGGING_COOLDOWN: usize = 6;
        /// Is tagged.
        pub const IS_TAGGED: usize = 7;
    }
}

/// Normalisation constants for every feature, in registration order.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsNormalizer {
    center: Vec<f32>,
    half_range: Vec<f32>,
}

impl ObsNormalizer {
    /// Bounds of spec §3.2 for a config.
    pub fn new(cfg: &CtfConfig, field: &Field) -> Self {
        let bearing = (-180.0f32, 180.0f32);
        let dist = (0.0f32, field.max_distance() as f32);
        let boolean = (0.0f32, 1.0f32);
        let speed = (0.0f32, cfg.max_speed as f32);
        let cooldown = (0.0f32, cfg.tagging_cooldown as f32);
        let score = (0.0f32, cfg.max_score as f32);
        let mut bounds = vec![bearing, dist, bearing, dist];
        for _ in 0..4 {
            bounds.extend([bearing, dist]);
        }
        bounds.extend([bearing, (0.0, field.scrimmage as f32)]);
        bounds.extend([speed, boolean, boolean, cooldown, boolean, score, score]);
        for _ in 0..(2 * cfg.team_size - 1) {
            bounds.extend([
                bearing, dist, bearing, speed, boolean, boolean, cooldown, boolean,
            ]);
        }
        Self {
            center: bounds.iter().map(|&(lo, hi)| (hi + lo) / 2.0).collect(),
            half_range: bounds.iter().map(|&(lo, hi)| (hi - lo) / 2.0).collect(),
        }
    }

    /// Observation length.
    pub fn len(&self) -> usize {
        self.center.len()
    }

    /// Always false: an observation has at least the 21 own features.
    pub fn is_empty(&self) -> bool {
        self.center.is_empty()
    }

    /// Normalises raw values in place.
    pub fn normalize(&self, values: &mut [f32]) {
        for ((v, c), r) in values.iter_mut().zip(&self.center).zip(&self.half_range) {
            *v = (*v - c) / r;
        }
    }

    /// Undoes the normalisation (in `float32`, as the reference's `unnormalized`), writing
    /// the raw values as `f64` (what a Python policy sees after `.item()`).
    pub fn unnormalize(&self, normalized: &[f32], out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            normalized
                .iter()
                .zip(&self.center)
                .zip(&self.half_range)
                .map(|((v, c), r)| (r * v + c) as f64),
        );
    }
}

/// Distance and heading from every player to every other, from their `float32` positions.
///
/// Player `i`'s observation of `j` needs the vector `j − i` (bearing, distance) and `i − j`
/// (for `j`'s relative heading); `j`'s observation of `i` needs the same two vectors. Computing
/// each once per step halves the `atan2` calls and changes no result.
#[derive(Debug, Clone, Default)]
pub struct Sightlines {
    n: usize,
    /// `[i * n + j]`: (`|p_j − p_i|` in `float32`, heading of `p_j − p_i`).
    lines: Vec<(f32, f64)>,
}

impl Sightlines {
    /// Fills the table for the players' current positions.
    pub fn update(&mut self, players: &[Player]) {
        let n = players.len();
        self.n = n;
        self.lines.resize(n * n, (0.0, 0.0));
        let pos: Vec<[f32; 2]> = players
            .iter()
            .map(|p| [p.pos[0] as f32, p.pos[1] as f32])
            .collect();
        for i in 0..n {
            for j in i + 1..n {
                let d = [pos[j][0] - pos[i][0], pos[j][1] - pos[i][1]];
                let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
                self.lines[i * n + j] = (dist, heading_of(d[0] as f64, d[1] as f64));
                // −d is exact in float32, and its norm has the same bits.
                self.lines[j * n + i] = (dist, heading_of(-d[0] as f64, -d[1] as f64));
            }
        }
    }

    fn get(&self, from: usize, to: usize) -> (f32, f64) {
        self.lines[from * self.n + to]
    }
}

/// Writes the raw (unnormalised) observation of player `me` into `out`; `sight` must be
/// up to date for the players' positions.
pub fn raw_observation(
    me: usize,
    players: &[Player],
    sight: &Sightlines,
    field: &Field,
    score: &Score,
    out: &mut [f32],
) {
    let agent = &players[me];
    let team = agent.team;
    let heading = agent.heading;
    let pos32 = [agent.pos[0] as f32, agent.pos[1] as f32];
    let pos64 = [pos32[0] as f64, pos32[1] as f64];

    let (d, b) = range_bearing_f64(pos64, field.flag_home[team.other().index()], heading);
    out[idx::OPPONENT_HOME_BEARING] = b as f32;
    out[idx::OPPONENT_HOME_DISTANCE] = d as f32;
    let (d, b) = range_bearing_f64(pos64, field.flag_home[team.index()], heading);
    out[idx::OWN_HOME_BEARING] = b as f32;
    out[idx::OWN_HOME_DISTANCE] = d as f32;
    for (k, wall) in field.walls[team.index()].iter().enumerate() {
        let point = wall.closest_point(pos32);
        let (d, b) = range_bearing_f32(pos32, point, heading);
        out[idx::WALL + 2 * k] = b as f32;
        out[idx::WALL + 2 * k + 1] = d;
    }
    let point = field.scrimmage_line.closest_point(pos32);
    let (d, b) = range_bearing_f32(pos32, point, heading);
    out[idx::SCRIMMAGE_BEARING] = b as f32;
    out[idx::SCRIMMAGE_DISTANCE] = d;

    out[idx::SPEED] = agent.speed.value as f32;
    out[idx::HAS_FLAG] = flag(agent.has_flag);
    out[idx::ON_SIDE] = flag(agent.on_own_side);
    out[idx::TAGGING_COOLDOWN] = agent.tagging_cooldown as f32;
    out[idx::IS_TAGGED] = flag(agent.is_tagged);
    out[idx::TEAM_SCORE] = score.captures(team) as f32;
    out[idx::OPPONENT_SCORE] = score.captures(team.other()) as f32;

    let others = players
        .iter()
        .enumerate()
        .filter(|&(i, p)| i != me && p.team == team)
        .chain(players.iter().enumerate().filter(|&(_, p)| p.team != team));
    for (slot, (j, other)) in others.enumerate() {
        let o = &mut out[idx::OTHERS + idx::OTHER_LEN * slot..][..idx::OTHER_LEN];
        let (d, towards_other) = sight.get(me, j);
        let (_, towards_me) = sight.get(j, me);
        write_other(
            d,
            relative_bearing(towards_other, heading),
            py_mod(towards_me, 360.0),
            other,
            o,
        );
    }
}

fn write_other(d: f32, bearing: f64, heading_to_me: f64, other: &Player, o: &mut [f32]) {
    use idx::other::*;
    o[BEARING] = bearing as f32;
    o[DISTANCE] = d;
    o[RELATIVE_HEADING] = relative_bearing(other.heading, heading_to_me) as f32;
    o[SPEED] = other.speed.value as f32;
    o[HAS_FLAG] = flag(other.has_flag);
    o[ON_SIDE] = flag(other.on_own_side);
    o[TAGGING_COOLDOWN] = other.tagging_cooldown as f32;
    o[IS_TAGGED] = flag(other.is_tagged);
}

#[inline]
fn flag(b: bool) -> f32 {
    if b {
        1.0
    } else {
        0.0
    }
}
