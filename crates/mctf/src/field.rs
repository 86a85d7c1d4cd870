//! Field geometry (spec §1): flag homes, walls in team-relative order, scrimmage line, starts.

use crate::config::CtfConfig;
use crate::geometry::Segment;
use crate::team::{PlayerId, Team};

/// Geometry derived from a config.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Width and height (m).
    pub size: [f64; 2],
    /// x of the scrimmage line (`W / 2`).
    pub scrimmage: f64,
    /// The scrimmage line from `(W/2, 0)` to `(W/2, H)`.
    pub scrimmage_line: Segment,
    /// Flag homes by team index: blue `(W − W/8, H/2)`, red `(W/8, H/2)`.
    pub flag_home: [[f64; 2]; 2],
    /// Walls in each team's observation order (spec §3.2): wall 1 is behind the own flag.
    pub walls: [[Segment; 4]; 2],
}

impl Field {
    /// The geometry of a (validated) config.
    pub fn new(cfg: &CtfConfig) -> Self {
        let [w, h] = cfg.world_size;
        let (wf, hf) = (w as f32, h as f32);
        let ll = [0.0, 0.0];
        let lr = [wf, 0.0];
        let ul = [0.0, hf];
        let ur = [wf, hf];
        let blue_walls = [(ul, ur), (ur, lr), (lr, ll), (ll, ul)].map(|(a, b)| Segment::new(a, b));
        let red_walls = [blue_walls[2], blue_walls[3], blue_walls[0], blue_walls[1]];
        let scrimmage = 0.5 * w;
        Self {
            size: cfg.world_size,
            scrimmage,
            scrimmage_line: Segment::new([scrimmage as f32, 0.0], [scrimmage as f32, hf]),
            flag_home: [[w - w / 8.0, h / 2.0], [w / 8.0, h / 2.0]],
            walls: [blue_walls, red_walls],
        }
    }

    /// Start position of a player (`random_init = False`, spec §1).
    pub fn start(&self, id: PlayerId, team_size: usize) -> [f64; 2] {
        let [w, h] = self.size;
        let x = match id.team(team_size) {
            Team::Red => w / 4.0,
            Team::Blue => w - w / 4.0,
        };
        let y = (h / (team_size as f64 + 1.0)) * ((id.0 % team_size) as f64 + 1.0);
        [x, y]
    }

    /// Whether a position is on a team's own half (a point on the line counts for both).
    pub fn on_side(&self, team: Team, x: f64) -> bool {
        match team {
            Team::Blue => x >= self.scrimmage,
            Team::Red => x <= self.scrimmage,
        }
    }

    /// Largest distance in the observation bounds: `‖(W, H)‖ + 10`.
    pub fn max_distance(&self) -> f64 {
        let [w, h] = self.size;
        (w * w + h * h).sqrt() + 10.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn research_field_matches_the_spec() {
        let cfg = CtfConfig::default();
        let f = Field::new(&cfg);
        assert_eq!(f.flag_home, [[175.0, 50.0], [25.0, 50.0]]);
        assert_eq!(f.start(PlayerId(0), 2), [150.0, 100.0 / 3.0]);
        assert_eq!(f.start(PlayerId(1), 2), [150.0, 200.0 / 3.0]);
        assert_eq!(f.start(PlayerId(2), 2), [50.0, 100.0 / 3.0]);
        assert_eq!(f.start(PlayerId(3), 2), [50.0, 200.0 / 3.0]);
        // Wall 1 is always behind the own flag.
        assert_eq!(
            (f.walls[0][1].a, f.walls[0][1].b),
            ([200.0, 100.0], [200.0, 0.0])
        );
        assert_eq!(
            (f.walls[1][1].a, f.walls[1][1].b),
            ([0.0, 0.0], [0.0, 100.0])
        );
        assert!((f.max_distance() - 233.606_797_749_979).abs() < 1e-9);
    }
}
