//! `BaseDefender` (spec §6.4): guards the own flag.

use super::view::{add, avoid, scale, unit, Polar, Steering, View};
use super::Difficulty;
use crate::action::Action;
use crate::geometry::{closest_point_on_segment_f64, distance};

/// What a defender is built with: the research passes the game's `flag_keepout` and
/// `catch_radius` (`BaseDefender(..., flag_keepout=config['flag_keepout'],
/// catch_radius=config['catch_radius'])`; 5 and 10 in the research configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefenderParams {
    /// Flag keepout (m).
    pub keepout: f64,
    /// Catch radius (m).
    pub catch: f64,
}

impl DefenderParams {
    /// The parameters a game's config gives its defenders.
    pub fn from_config(cfg: &crate::config::CtfConfig) -> Self {
        Self {
            keepout: cfg.flag_keepout,
            catch: cfg.catch_radius,
        }
    }

    /// Easy and medium defenders approach beyond this distance and retreat inside it.
    fn standoff(self) -> f64 {
        self.keepout + self.catch + 1.0
    }

    /// The hard defender's perimeter.
    fn perimeter(self) -> f64 {
        5.0 * self.keepout
    }
}
/// Distance under which a wall becomes a pseudo-obstacle for the hard defender.
const HARD_WALL: f64 = 7.0;
/// Avoidance radius for those pseudo-obstacles (the `get_avoid_vect` default).
const WALL_AVOID: f64 = 10.0;

/// The defender's action for an unnormalised observation.
pub fn act(
    mode: Difficulty,
    params: DefenderParams,
    view: &View<'_>,
    num_teammates: usize,
    scratch: &mut Vec<Polar>,
) -> Action {
    match mode {
        Difficulty::Easy => Steering::Half.towards(standoff(params, view)),
        Difficulty::Medium => {
            let v = if view.opp_team_has_flag {
                unit(view.my_flag.b)
            } else {
                standoff(params, view)
            };
            Steering::Half.towards(v)
        }
        Difficulty::Hard => {
            scratch.clear();
            view.wall_pseudo_obstacles(HARD_WALL, scratch);
            let v = if view.opp_team_has_flag {
                unit(view.my_flag.b)
            } else {
                guard_point(params.perimeter(), view, num_teammates)
            };
            Steering::FullOrStop.towards(add(v, avoid(scratch, WALL_AVOID)))
        }
    }
}

/// Towards the own flag (or its carrier) from afar, away from it when within the standoff.
fn standoff(params: DefenderParams, view: &View<'_>) -> [f64; 2] {
    let u = unit(view.my_flag.b);
    if view.my_flag.d > params.standoff() {
        u
    } else {
        scale(-1.0, u)
    }
}

/// The hard defender's guide point while its flag is home (spec §6.4, sign bug included).
fn guard_point(perimeter: f64, view: &View<'_>, num_teammates: usize) -> [f64; 2] {
    let opponents = view.opponents(num_teammates);
    let mut nearest: Option<usize> = None;
    let mut best = 1000.0;
    for k in opponents.clone() {
        let d = view.other(k).d;
        if d < best && !view.other_tagged(k) {
            best = d;
            nearest = Some(k);
        }
    }
    // All tagged: the nearest overall (the first of equals).
    let enemy = nearest.unwrap_or_else(|| {
        opponents
            .clone()
            .fold(None, |acc: Option<usize>, k| match acc {
                Some(j) if view.other(j).d <= view.other(k).d => Some(j),
                _ => Some(k),
            })
            .expect("a game has at least one opponent")
    });
    let enemy_tagged = view.other_tagged(enemy);
    let e = view.other(enemy).rect();
    let f = view.my_flag.rect();
    let d = closest_point_on_segment_f64(f, e, [0.0, 0.0]);
    let d_to_f = distance(d, f);
    let u = [(f[0] - d[0]) / d_to_f, (f[1] - d[1]) / d_to_f];
    if distance(e, f) > perimeter || enemy_tagged {
        if d_to_f > perimeter || enemy_tagged {
            [f[0] + u[0] * perimeter, f[1] + u[1] * perimeter]
        } else {
            d
        }
    } else {
        e
    }
}
