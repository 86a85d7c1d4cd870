//! `BaseDefender` (spec §6.4): guards the own flag.

use super::view::{add, avoid, scale, unit, Polar, Steering, View};
use super::Difficulty;
use crate::action::Action;
use crate::geometry::{closest_point_on_segment_f64, distance};

/// The research constructs defenders with `flag_keepout = 5`, `catch_radius = 10`.
const KEEPOUT: f64 = 5.0;
const CATCH: f64 = 10.0;
/// Easy and medium defenders approach beyond this distance and retreat inside it.
const STANDOFF: f64 = KEEPOUT + CATCH + 1.0;
/// The hard defender's perimeter.
const PERIMETER: f64 = 5.0 * KEEPOUT;
/// Distance under which a wall becomes a pseudo-obstacle for the hard defender.
const HARD_WALL: f64 = 7.0;
/// Avoidance radius for those pseudo-obstacles (the `get_avoid_vect` default).
const WALL_AVOID: f64 = 10.0;

/// The defender's action for an unnormalised observation.
pub fn act(
    mode: Difficulty,
    view: &View<'_>,
    num_teammates: usize,
    scratch: &mut Vec<Polar>,
) -> Action {
    match mode {
        Difficulty::Easy => Steering::Half.towards(standoff(view)),
        Difficulty::Medium => {
            let v = if view.opp_team_has_flag {
                unit(view.my_flag.b)
            } else {
                standoff(view)
            };
            Steering::Half.towards(v)
        }
        Difficulty::Hard => {
            scratch.clear();
            view.wall_pseudo_obstacles(HARD_WALL, scratch);
            let v = if view.opp_team_has_flag {
                unit(view.my_flag.b)
            } else {
                guard_point(view, num_teammates)
            };
            Steering::FullOrStop.towards(add(v, avoid(scratch, WALL_AVOID)))
        }
    }
}

/// Towards the own flag (or its carrier) from afar, away from it when within the standoff.
fn standoff(view: &View<'_>) -> [f64; 2] {
    let u = unit(view.my_flag.b);
    if view.my_flag.d > STANDOFF {
        u
    } else {
        scale(-1.0, u)
    }
}

/// The hard defender's guide point while its flag is home (spec §6.4, sign bug included).
fn guard_point(view: &View<'_>, num_teammates: usize) -> [f64; 2] {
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
    if distance(e, f) > PERIMETER || enemy_tagged {
        if d_to_f > PERIMETER || enemy_tagged {
            [f[0] + u[0] * PERIMETER, f[1] + u[1] * PERIMETER]
        } else {
            d
        }
    } else {
        e
    }
}
