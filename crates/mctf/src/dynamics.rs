//! Boat dynamics: one substep of one player (spec §2.4), with every quirk of the reference.
//!
//! The reference runs on numpy 1.x scalars, where a `float32` combined with a Python float
//! becomes `float64` but two `float32`s stay `float32`. Two places round in `float32` because
//! of that: the speed error (commanded speed minus stored speed) and the sum of the old and
//! new speed in the position update, whenever both operands are `float32`. A [`Speed`] carries
//! its numpy type so those roundings happen exactly when they do upstream.

use crate::config::CtfConfig;
use crate::geometry::{
    angle180, mag_heading_f32, mag_heading_f64, py_mod, range_bearing_f64, DEG_TO_RAD,
};
use crate::keepout;
use crate::team::Team;

/// A speed value together with the numpy type it has in the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Speed {
    /// The value (m/s).
    pub value: f64,
    /// Whether the reference holds it as a `float32`.
    pub is_f32: bool,
}

impl Speed {
    /// A `float64` (or Python float) speed.
    pub const fn f64(value: f64) -> Self {
        Self {
            value,
            is_f32: false,
        }
    }

    /// `a − b` with the reference's promotion.
    fn minus(self, other: Speed) -> f64 {
        if self.is_f32 && other.is_f32 {
            (self.value as f32 - other.value as f32) as f64
        } else {
            self.value - other.value
        }
    }

    /// `(a + b) / 2` with the reference's promotion.
    fn mean(self, other: Speed) -> f64 {
        let sum = if self.is_f32 && other.is_f32 {
            (self.value as f32 + other.value as f32) as f64
        } else {
            self.value + other.value
        };
        sum / 2.0
    }
}

/// What a player is told to do for one env step: a desired speed and a heading error,
/// both held for every substep of the step (spec §3.1, quirk A3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Desired speed (m/s).
    pub speed: Speed,
    /// Heading error (degrees, clockwise positive), used directly by the heading PID.
    pub heading_error: f64,
}

/// The full physical state of one player.
#[derive(Debug, Clone, PartialEq)]
pub struct Player {
    /// The player's team.
    pub team: Team,
    /// Position (m).
    pub pos: [f64; 2],
    /// Position at the start of the previous substep (used by the keepout and boundary rules).
    pub prev_pos: [f64; 2],
    /// Where the player starts (and is teleported to with `teleport_on_tag`).
    pub start: [f64; 2],
    /// Speed (m/s), stored clipped to `[0, max_speed]`.
    pub speed: Speed,
    /// Heading (nautical degrees).
    pub heading: f64,
    /// Thrust: persistent, it integrates the speed error.
    pub thrust: f64,
    /// Carries the opponents' flag.
    pub has_flag: bool,
    /// Was tagged and is driving home to be untagged.
    pub is_tagged: bool,
    /// On its own half, as of the start of the last substep (quirk A4).
    pub on_own_side: bool,
    /// Seconds since it last tagged, capped at the configured cooldown.
    pub tagging_cooldown: f64,
    /// The heading PID's previous error (never reset by `reset()`, quirk A5).
    pid_prev_error: f64,
    /// Results of the last trigonometric calls, reused when the inputs repeat bit for bit.
    memo: TrigMemo,
}

/// One-entry caches of the substep's transcendental functions, keyed by the exact bits of
/// their inputs. A boat going straight at steady speed repeats the same inputs every
/// substep; reusing the previous results skips the work and changes nothing.
#[derive(Debug, Clone, Copy)]
struct TrigMemo {
    /// heading (degrees) → (sin, cos) of it in radians.
    heading: (u64, f64, f64),
    /// heading → (cos, sin) of `(90 − heading) mod 360` in radians (`mag_heading_to_vec`).
    direction: (u64, f64, f64),
    /// `float32` velocity → its magnitude, heading, and the heading's (sin, cos).
    velocity: ([u32; 2], f32, f64, f64, f64),
}

impl TrigMemo {
    const EMPTY: TrigMemo = TrigMemo {
        heading: (u64::MAX, 0.0, 0.0),
        direction: (u64::MAX, 0.0, 0.0),
        velocity: ([u32::MAX; 2], 0.0, 0.0, 0.0, 0.0),
    };

    fn heading_sin_cos(&mut self, heading: f64) -> (f64, f64) {
        if self.heading.0 != heading.to_bits() {
            let (s, c) = (heading * DEG_TO_RAD).sin_cos();
            self.heading = (heading.to_bits(), s, c);
        }
        (self.heading.1, self.heading.2)
    }

    fn velocity_of(&mut self, speed: f64, heading: f64) -> [f32; 2] {
        if self.direction.0 != heading.to_bits() {
            let angle = py_mod(90.0 - heading, 360.0) * DEG_TO_RAD;
            self.direction = (heading.to_bits(), angle.cos(), angle.sin());
        }
        [
            (speed * self.direction.1) as f32,
            (speed * self.direction.2) as f32,
        ]
    }

    /// `vec_to_mag_heading` of a `float32` velocity, plus the (sin, cos) of that heading,
    /// which are the velocity's direction cosines `(v_x, v_y) / |v|` (an exact identity that
    /// saves a `sin_cos`; it may differ from libm's in the last bit).
    fn magnitude_heading(&mut self, v: [f32; 2]) -> (f32, f64, f64, f64) {
        let key = [v[0].to_bits(), v[1].to_bits()];
        if self.velocity.0 != key {
            let (m, h) = mag_heading_f32(v[0], v[1]);
            let (x, y) = (v[0] as f64, v[1] as f64);
            let inv = 1.0 / (x * x + y * y).sqrt();
            self.velocity = (key, m, h, x * inv, y * inv);
        }
        let (_, m, h, s, c) = self.velocity;
        (m, h, s, c)
    }
}

impl PartialEq for TrigMemo {
    /// A cache is not state: two players are equal whatever their caches hold.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// A player left the field this substep (spec §2.4 step 12); it has not been moved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutOfBounds;

impl Player {
    /// A player at its start position, at rest, facing the scrimmage line.
    pub fn new(team: Team, start: [f64; 2], cooldown: f64) -> Self {
        Self {
            team,
            pos: start,
            prev_pos: start,
            start,
            speed: Speed::f64(0.0),
            heading: team.start_heading(),
            thrust: 0.0,
            has_flag: false,
            is_tagged: false,
            on_own_side: true,
            tagging_cooldown: cooldown,
            pid_prev_error: 0.0,
            memo: TrigMemo::EMPTY,
        }
    }

    /// Puts the player back at its start as `reset()` does; the PID memory survives (A5).
    pub fn reset(&mut self, cooldown: f64) {
        let pid = self.pid_prev_error;
        *self = Self::new(self.team, self.start, cooldown);
        self.pid_prev_error = pid;
    }

    /// The reference's `rotate()` after leaving the field: stop, turn 180°, drop the flag and
    /// go back to the position at the start of the previous substep.
    pub fn bounce(&mut self) {
        self.speed = Speed::f64(0.0);
        self.thrust = 0.0;
        self.has_flag = false;
        self.heading = angle180(self.heading + 180.0);
        self.pos = self.prev_pos;
    }

    /// The teleport variant (`teleport_on_tag`): `Player.reset()` of the reference, which
    /// keeps the cooldown.
    pub fn teleport_home(&mut self) {
        self.prev_pos = self.pos;
        self.pos = self.start;
        self.speed = Speed::f64(0.0);
        self.heading = self.team.start_heading();
        self.thrust = 0.0;
        self.is_tagged = false;
        self.has_flag = false;
        self.on_own_side = true;
    }

    /// Runs one substep of length `dt` (spec §2.4). `home` is the own flag home; `keepout`
    /// is true when the own flag is at home and the keepout rule applies.
    pub fn substep(
        &mut self,
        cfg: &CtfConfig,
        command: Command,
        dt: f64,
        home: [f64; 2],
        keepout: bool,
    ) -> Result<(), OutOfBounds> {
        let [x, y] = self.pos;
        let scrimmage = 0.5 * cfg.world_size[0];
        self.on_own_side = match self.team {
            Team::Blue => x >= scrimmage,
            Team::Red => x <= scrimmage,
        };
        let command = if self.is_tagged && !cfg.teleport_on_tag {
            Command {
                speed: Speed::f64(cfg.max_speed),
                heading_error: range_bearing_f64(self.pos, home, self.heading).1,
            }
        } else {
            command
        };

        let speed_error = command.speed.minus(self.speed);
        let rudder = self.heading_pid(command.heading_error, cfg.tau);
        let thrust = clip(
            self.thrust + cfg.speed_factor * speed_error,
            -cfg.max_thrust,
            cfg.max_thrust,
        );
        let rudder = clip(rudder, -cfg.max_rudder, cfg.max_rudder);

        let raw_speed = interp(thrust, &cfg.thrust_map[0], &cfg.thrust_map[1]);
        // Subtractive turn loss (operator precedence upstream; MOOS multiplies).
        let mut new_speed = py_min(
            raw_speed - (rudder.abs() / 100.0) * cfg.turn_loss,
            cfg.max_speed,
        );
        // The acceleration "limit" offsets the new speed instead of clamping from the old one.
        if (new_speed - self.speed.value) / dt > cfg.max_acc {
            new_speed += cfg.max_acc * dt;
        } else if (self.speed.value - new_speed) / dt > cfg.max_dec {
            new_speed -= cfg.max_dec * dt;
        }

        let mut turn = rudder * (cfg.turn_rate / 100.0) * dt;
        turn *= 1.0 + (thrust.abs() - 50.0) / 50.0;
        if thrust < 0.0 {
            turn = -turn;
        }
        if (new_speed + self.speed.value) / 2.0 < 0.5 {
            turn = 0.0;
        }
        let mut new_heading = angle180(self.heading + turn);
        let vel = self.memo.velocity_of(new_speed, new_heading);

        let r = cfg.agent_radius;
        let [w, h] = cfg.world_size;
        if !((r <= x && x <= w - r) && (r <= y && y <= h - r)) {
            return Err(OutOfBounds);
        }

        let mut start = self.pos;
        let mut new_speed = Speed::f64(new_speed);
        // (sin, cos) of the new heading when the velocity gives it directly.
        let mut direction = None;
        if keepout && cfg.flag_keepout > 0.0 && near(self.pos, home, cfg.flag_keepout) {
            let hit = keepout::slide(self.pos, self.prev_pos, vel, home, cfg.flag_keepout);
            start = hit.pos;
            if new_speed.value > 0.1 {
                let (mag, hdg) = mag_heading_f64(hit.vel[0], hit.vel[1]);
                new_speed = Speed::f64(mag);
                new_heading = hdg;
            }
        } else if new_speed.value > 0.1 {
            let (mag, hdg, s, c) = self.memo.magnitude_heading(vel);
            new_speed = Speed {
                value: mag as f64,
                is_f32: true,
            };
            new_heading = hdg;
            direction = Some((s, c));
        }

        let (old_sin, old_cos) = self.memo.heading_sin_cos(self.heading);
        let (new_sin, new_cos) =
            direction.unwrap_or_else(|| self.memo.heading_sin_cos(new_heading));
        let avg_speed = new_speed.mean(self.speed);
        let (avg_sin, avg_cos) = mean_direction(new_sin + old_sin, new_cos + old_cos);
        let next = [
            start[0] + avg_sin * avg_speed * dt,
            start[1] + avg_cos * avg_speed * dt,
        ];

        self.prev_pos = self.pos;
        self.pos = next;
        self.speed = if new_speed.value > cfg.max_speed {
            Speed::f64(cfg.max_speed)
        } else if new_speed.value < 0.0 {
            Speed::f64(0.0)
        } else {
            new_speed
        };
        self.heading = angle180(new_heading);
        self.memo.heading = (self.heading.to_bits(), new_sin, new_cos);
        self.thrust = thrust;
        Ok(())
    }

    /// Heading PID (kp 0.35, ki 0, kd 0.07); the derivative uses the previous call's error.
    fn heading_pid(&mut self, error: f64, dt: f64) -> f64 {
        let derivative = (error - self.pid_prev_error) / dt;
        self.pid_prev_error = error;
        0.35 * error + 0.07 * derivative
    }
}

/// (sin, cos) of the circular mean `atan2(s, c)` of two headings, as `(s, c) / |(s, c)|`
/// (the same quantity without the `atan2`, `sin` and `cos` calls; it may differ from libm's
/// in the last bit). Opposite headings (`s = c = 0`) keep the reference's `atan2` result.
#[inline]
fn mean_direction(s: f64, c: f64) -> (f64, f64) {
    let r = (s * s + c * c).sqrt();
    if r > 0.0 {
        let inv = 1.0 / r;
        (s * inv, c * inv)
    } else {
        s.atan2(c).sin_cos()
    }
}

/// `distance(a, b) < r`, skipping the square root when the squared distance is clearly
/// beyond `r²` (the square root is only needed to decide the borderline case exactly).
#[inline]
fn near(a: [f64; 2], b: [f64; 2], r: f64) -> bool {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    let d2 = dx * dx + dy * dy;
    d2 <= 1.01 * r * r && d2.sqrt() < r
}

/// The reference's `clip`: `max` if above, `min` if below, else the value.
#[inline]
fn clip(v: f64, min: f64, max: f64) -> f64 {
    if v > max {
        max
    } else if v < min {
        min
    } else {
        v
    }
}

/// Python's `min(a, b)`: `a` unless `b < a`.
#[inline]
fn py_min(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

/// `numpy.interp` for one point on an increasing grid (clamps at both ends; NaN gives NaN).
fn interp(x: f64, xs: &[f64], ys: &[f64]) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let last = xs.len() - 1;
    if x < xs[0] {
        return ys[0];
    }
    if x > xs[last] {
        return ys[last];
    }
    let j = xs.partition_point(|&v| v <= x) - 1;
    if j == last || xs[j] == x {
        return ys[j];
    }
    let slope = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]);
    slope * (x - xs[j]) + ys[j]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight() -> Command {
        Command {
            speed: Speed {
                value: 1.5,
                is_f32: true,
            },
            heading_error: 0.0,
        }
    }

    #[test]
    fn interp_matches_numpy() {
        let cfg = CtfConfig::default();
        let [xs, ys] = &cfg.thrust_map;
        assert_eq!(interp(30.0, xs, ys), 1.5);
        assert_eq!(interp(-150.0, xs, ys), -2.0);
        assert_eq!(interp(20.0, xs, ys), 1.0);
        assert_eq!(interp(100.0, xs, ys), 5.0);
        assert_eq!(interp(70.0, xs, ys), 4.0);
    }

    /// The hand-computed trace of spec §2.4: from rest with action 4 (1.5 m/s, 0°).
    #[test]
    fn first_step_from_rest_follows_the_spec_trace() {
        let cfg = CtfConfig::default();
        let mut p = Player::new(Team::Red, [50.0, 50.0], 30.0);
        p.heading = 0.0; // north, so the motion is along +y
        let home = [25.0, 50.0];
        p.substep(&cfg, straight(), 0.1, home, true).unwrap();
        // thrust 0 + 20·1.5 = 30 → raw speed 1.5; accel quirk → 1.6; avg (1.6+0)/2 = 0.8.
        assert_eq!(p.thrust, 30.0);
        assert!(
            (p.pos[1] - 50.08).abs() < 1e-6,
            "first substep advances 0.08 m: {:?}",
            p.pos
        );
        assert!(
            (p.speed.value - 1.5).abs() < 1e-6,
            "stored speed clipped to 1.5"
        );
        for _ in 1..10 {
            p.substep(&cfg, straight(), 0.1, home, true).unwrap();
        }
        assert!(
            (p.pos[1] - 51.43).abs() < 1e-5,
            "one step moves 1.43 m: {:?}",
            p.pos
        );
        assert!((p.pos[0] - 50.0).abs() < 1e-9 && p.heading.abs() < 1e-9);
        assert!(
            (p.thrust - 30.0).abs() < 1e-4,
            "steady thrust 30: {}",
            p.thrust
        );
    }

    #[test]
    fn slow_boats_cannot_turn() {
        let cfg = CtfConfig::default();
        let mut p = Player::new(Team::Blue, [150.0, 50.0], 30.0);
        let half_right = Command {
            speed: Speed {
                value: 0.0,
                is_f32: true,
            },
            heading_error: 90.0,
        };
        p.substep(&cfg, half_right, 0.1, [175.0, 50.0], true)
            .unwrap();
        assert_eq!(p.heading, -90.0, "at rest the rudder has no effect");
    }

    #[test]
    fn leaving_the_field_is_reported_before_moving() {
        let cfg = CtfConfig::default();
        let mut p = Player::new(Team::Blue, [150.0, 1.9], 30.0);
        let before = p.clone();
        assert_eq!(
            p.substep(&cfg, straight(), 0.1, [175.0, 50.0], true),
            Err(OutOfBounds)
        );
        assert_eq!(p.pos, before.pos);
        p.bounce();
        assert_eq!(p.heading, 90.0);
        assert_eq!(p.speed.value, 0.0);
    }

    #[test]
    fn keepout_keeps_players_out_of_their_own_flag_zone() {
        let cfg = CtfConfig::default();
        let home = [175.0, 50.0];
        let mut p = Player::new(Team::Blue, [165.0, 50.0], 30.0);
        p.heading = 90.0;
        let mut min_dist = f64::INFINITY;
        for _ in 0..300 {
            p.substep(&cfg, straight(), 0.1, home, true).unwrap();
            min_dist = min_dist.min(crate::geometry::distance(p.pos, home));
        }
        assert!(min_dist > 4.5, "closest approach {min_dist}");
    }
}
