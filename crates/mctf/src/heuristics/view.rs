//! What the heuristics compute from their raw observation before deciding (`update_state`,
//! spec §6.2), and the helpers they share.

use crate::action::Action;
use crate::geometry::{angle180, DEG_TO_RAD, RAD_TO_DEG};
use crate::observation::idx;

/// A point in the agent's polar frame: distance and relative bearing (degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polar {
    /// Distance (m).
    pub d: f64,
    /// Bearing relative to the agent's heading (degrees, clockwise).
    pub b: f64,
}

impl Polar {
    /// Its "rectangular" form `(d·cos b, d·sin b)` (x forward, y right): `rb_to_rect`.
    pub fn rect(self) -> [f64; 2] {
        let u = unit(self.b);
        [self.d * u[0], self.d * u[1]]
    }
}

/// `bearing_to_vec`: `(cos b, sin b)`.
pub fn unit(b: f64) -> [f64; 2] {
    let r = b * DEG_TO_RAD;
    [r.cos(), r.sin()]
}

/// `vec_to_heading`: `angle180(atan2d(y, x))` — NaN for a NaN vector.
pub fn heading_of(v: [f64; 2]) -> f64 {
    angle180(v[1].atan2(v[0]) * RAD_TO_DEG)
}

/// `get_avoid_vect`: the unit vector away from every entry closer than `threshold`, weighted
/// by `threshold / d`; `(0, 0)` when none is that close.
pub fn avoid(entries: &[Polar], threshold: f64) -> [f64; 2] {
    let mut sum = [0.0, 0.0];
    let mut any = false;
    for e in entries.iter().filter(|e| e.d < threshold) {
        let coeff = threshold / e.d;
        let u = unit(e.b);
        sum[0] += coeff * u[0];
        sum[1] += coeff * u[1];
        any = true;
    }
    if !any {
        return [0.0, 0.0];
    }
    let norm = (sum[0] * sum[0] + sum[1] * sum[1]).sqrt();
    [-(sum[0] / norm), -(sum[1] / norm)]
}

/// Component-wise `a + b`.
pub fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

/// Component-wise `k · a`.
pub fn scale(k: f64, a: [f64; 2]) -> [f64; 2] {
    [k * a[0], k * a[1]]
}

/// Bang-bang steering at a given speed: straight if the heading of `v` is within ±1°,
/// else a 90° turn towards it (the turn is held for the whole step).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Steering {
    /// Actions 12 / 14 / 10 (0.75 m/s); NaN → straight.
    Half,
    /// Actions 4 / 6 / 2 (1.5 m/s); NaN → straight.
    Full,
    /// Actions 4 / 6 / 2; NaN → stop (the hard defender's initial `act_index = 16`).
    FullOrStop,
}

impl Steering {
    /// The action steering towards `v`.
    pub fn towards(self, v: [f64; 2]) -> Action {
        let h = angle180(heading_of(v));
        let (ahead, left, right) = match self {
            Steering::Half => (Action::HALF_AHEAD, Action::HALF_LEFT, Action::HALF_RIGHT),
            Steering::Full | Steering::FullOrStop => {
                (Action::FULL_AHEAD, Action::FULL_LEFT, Action::FULL_RIGHT)
            }
        };
        if (-1.0..=1.0).contains(&h) {
            ahead
        } else if h < -1.0 {
            left
        } else if h > 1.0 {
            right
        } else if self == Steering::FullOrStop {
            Action::STOP
        } else {
            ahead
        }
    }
}

/// The raw observation as the heuristics read it, plus what `update_state` derives.
#[derive(Debug, Clone)]
pub struct View<'a> {
    raw: &'a [f64],
    /// Own flag home, or the opponent carrying the own flag.
    pub my_flag: Polar,
    /// Opponent flag home, or the teammate carrying it, or `(0, 0)` if I carry it.
    pub opp_flag: Polar,
    /// A teammate carries the opponents' flag.
    pub my_team_has_flag: bool,
    /// An opponent carries the own flag.
    pub opp_team_has_flag: bool,
}

impl<'a> View<'a> {
    /// Builds the view from an unnormalised observation of `num_others` other players, of
    /// which the first `num_teammates` are teammates.
    pub fn new(raw: &'a [f64], num_teammates: usize) -> Self {
        let mut view = Self {
            raw,
            my_flag: Polar {
                d: raw[idx::OWN_HOME_DISTANCE],
                b: raw[idx::OWN_HOME_BEARING],
            },
            opp_flag: Polar {
                d: raw[idx::OPPONENT_HOME_DISTANCE],
                b: raw[idx::OPPONENT_HOME_BEARING],
            },
            my_team_has_flag: false,
            opp_team_has_flag: false,
        };
        for k in 0..view.num_others() {
            if view.other_has_flag(k) {
                if k < num_teammates {
                    view.my_team_has_flag = true;
                    view.opp_flag = view.other(k);
                } else {
                    view.opp_team_has_flag = true;
                    view.my_flag = view.other(k);
                }
            }
        }
        if view.has_flag() {
            view.opp_flag = Polar { d: 0.0, b: 0.0 };
        }
        view
    }

    fn num_others(&self) -> usize {
        (self.raw.len() - idx::OTHERS) / idx::OTHER_LEN
    }

    fn other_field(&self, k: usize, field: usize) -> f64 {
        self.raw[idx::OTHERS + idx::OTHER_LEN * k + field]
    }

    /// Other player `k` (teammates first) in polar form.
    pub fn other(&self, k: usize) -> Polar {
        Polar {
            d: self.other_field(k, idx::other::DISTANCE),
            b: self.other_field(k, idx::other::BEARING),
        }
    }

    fn other_has_flag(&self, k: usize) -> bool {
        self.other_field(k, idx::other::HAS_FLAG) != 0.0
    }

    /// Whether other player `k` is tagged.
    pub fn other_tagged(&self, k: usize) -> bool {
        self.other_field(k, idx::other::IS_TAGGED) != 0.0
    }

    /// Indices (into the others) of the opponents, in order.
    pub fn opponents(&self, num_teammates: usize) -> std::ops::Range<usize> {
        num_teammates..self.num_others()
    }

    /// I carry the opponents' flag.
    pub fn has_flag(&self) -> bool {
        self.raw[idx::HAS_FLAG] != 0.0
    }

    /// Raw own-home bearing (not replaced by a carrier).
    pub fn own_home_bearing(&self) -> f64 {
        self.raw[idx::OWN_HOME_BEARING]
    }

    /// Wall `k` (team-relative numbering) in polar form.
    pub fn wall(&self, k: usize) -> Polar {
        Polar {
            d: self.raw[idx::WALL + 2 * k + 1],
            b: self.raw[idx::WALL + 2 * k],
        }
    }

    /// The wall pseudo-obstacles of the hard modes (quirk A6): for a close wall ahead-ish, the
    /// pair `(d²·cos b, d²·sin b)`, which `avoid` then reads as (distance, bearing). Wall 0
    /// else wall 2, then wall 1 else wall 3.
    pub fn wall_pseudo_obstacles(&self, threshold: f64, out: &mut Vec<Polar>) {
        for pair in [[0, 2], [1, 3]] {
            for k in pair {
                let w = self.wall(k);
                if w.d < threshold && -90.0 < w.b && w.b < 90.0 {
                    let r = w.rect();
                    out.push(Polar {
                        d: w.d * r[0],
                        b: w.d * r[1],
                    });
                    break;
                }
            }
        }
    }
}
