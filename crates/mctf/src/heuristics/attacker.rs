//! `BaseAttacker` (spec §6.3): heads for the opponents' flag, then home.

use super::view::{add, avoid, scale, unit, Polar, Steering, View};
use super::Difficulty;
use crate::action::Action;

/// Avoidance radius of the medium attacker (the `get_avoid_vect` default).
const MEDIUM_AVOID: f64 = 10.0;
/// Avoidance radius of the hard attacker.
const HARD_AVOID: f64 = 30.0;
/// Distance under which a wall becomes a pseudo-obstacle for the hard attacker.
const HARD_WALL: f64 = 10.0;

/// The attacker's action for an unnormalised observation.
pub fn act(
    mode: Difficulty,
    view: &View<'_>,
    num_teammates: usize,
    scratch: &mut Vec<Polar>,
) -> Action {
    let carrying = view.has_flag() || view.my_team_has_flag;
    match mode {
        Difficulty::Easy => {
            let target = if carrying {
                view.own_home_bearing()
            } else {
                view.opp_flag.b
            };
            Steering::Half.towards(unit(target))
        }
        Difficulty::Medium => {
            let target = if carrying {
                view.own_home_bearing()
            } else {
                view.opp_flag.b
            };
            scratch.clear();
            scratch.extend(view.opponents(num_teammates).map(|k| view.other(k)));
            Steering::Half.towards(add(scale(2.0, unit(target)), avoid(scratch, MEDIUM_AVOID)))
        }
        Difficulty::Hard => {
            scratch.clear();
            scratch.extend(view.opponents(num_teammates).map(|k| view.other(k)));
            view.wall_pseudo_obstacles(HARD_WALL, scratch);
            let a = avoid(scratch, HARD_AVOID);
            let v = if carrying {
                add(scale(1.25, unit(view.own_home_bearing())), a)
            } else {
                let g = unit(view.opp_flag.b);
                let sum = add(g, a);
                let cancels = (sum[0] == 0.0 && sum[1] == 0.0)
                    || (0..2).all(|i| (g[i].abs() - a[i].abs()).abs() <= 0.1);
                if cancels {
                    // Head for the farther side wall (a bias towards wall 2 keeps it decided).
                    let (top, bottom) = (view.wall(0), view.wall(2));
                    if top.d > 1.25 * bottom.d {
                        top.rect()
                    } else {
                        bottom.rect()
                    }
                } else {
                    add(scale(1.25, g), a)
                }
            };
            Steering::Full.towards(v)
        }
    }
}
