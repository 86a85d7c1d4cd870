//! Game configuration: the research values of spec §0 as defaults, validated.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a [`CtfConfig`] was refused.
#[derive(Debug, Error, PartialEq)]
pub enum ConfigError {
    /// A value that must be finite and strictly positive was not.
    #[error("config: `{field}` must be a finite number > 0, got {value}")]
    NotPositive {
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value that must be finite and non-negative was not.
    #[error("config: `{field}` must be a finite number >= 0, got {value}")]
    Negative {
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A count that must be at least one was zero.
    #[error("config: `{field}` must be at least 1, got 0")]
    ZeroCount {
        /// The offending field.
        field: &'static str,
    },
    /// The thrust map is malformed.
    #[error("config: `thrust_map` {0}")]
    ThrustMap(&'static str),
    /// Agents, flags and keepout zones do not fit in the field (the reference asserts this).
    #[error(
        "config: agent_radius {agent_radius} and flag_keepout {flag_keepout} do not fit in a \
         {width} x {height} field (need 2*radius + 2*keepout < width/2 and keepout + radius < height/2)"
    )]
    DoesNotFit {
        /// Agent radius (m).
        agent_radius: f64,
        /// Flag keepout (m).
        flag_keepout: f64,
        /// Field width (m).
        width: f64,
        /// Field height (m).
        height: f64,
    },
    /// A config file could not be parsed (unknown option, wrong type, bad syntax).
    #[error("config: {0}")]
    Parse(String),
    /// A value is valid in principle but far beyond what a game can use: refused up front
    /// instead of running for hours (or for ever).
    #[error(
        "config: `{field}` {} is above this implementation's limit of {}",
        plain(*value),
        plain(*limit)
    )]
    TooLarge {
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The largest value accepted.
        limit: f64,
    },
}

/// A number as a user wrote it: whole numbers in digits (`1000`), others as Rust prints
/// them, very large or small ones in exponent form (`1e300`).
fn plain(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.0}")
    } else if v != 0.0 && !(1e-4..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// The largest values a config may hold (each at least 100× the research's).
pub mod limits {
    /// Players per team.
    pub const TEAM_SIZE: usize = 32;
    /// Substeps per env step.
    pub const SIM_SPEEDUP_FACTOR: u32 = 1000;
    /// Captures that end a game.
    pub const MAX_SCORE: u32 = 1_000_000;
    /// Env steps per game (`max_time / (sim_speedup_factor · tau)`).
    pub const STEPS_PER_GAME: f64 = 1e6;
    /// Field side, metres.
    pub const WORLD_SIDE: f64 = 1e5;
    /// Any speed (m/s), acceleration (m/s²), rate (°/s), time (s) or other magnitude.
    pub const MAGNITUDE: f64 = 1e6;
    /// Player-substeps per game (`steps · sim_speedup_factor · players`): about 130 ns each,
    /// so a game of this many takes about half a minute (the research's: 16,800).
    pub const WORK_PER_GAME: f64 = 2e8;
}

fn at_most(field: &'static str, value: f64, limit: f64) -> Result<(), ConfigError> {
    if value <= limit {
        Ok(())
    } else {
        Err(ConfigError::TooLarge {
            field,
            value,
            limit,
        })
    }
}

/// Every setting of the simulator. Defaults are the values the BERTeam research used
/// (spec §0): 2v2 in a 200 × 100 m field, 10 substeps of 0.1 s per step, 420 s games.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CtfConfig {
    /// Players per team (research: 2).
    pub team_size: usize,
    /// Field width and height in metres (research: 200 × 100; library default 160 × 80).
    pub world_size: [f64; 2],
    /// Agent radius (m): boundary margin. Default 2.
    pub agent_radius: f64,
    /// Tag, flag-pickup and untag radius (m). Default 10.
    pub catch_radius: f64,
    /// Radius of the disc around its own flag that a team may not enter (m). Research: 5.
    pub flag_keepout: f64,
    /// Maximum speed (m/s). Default 1.5.
    pub max_speed: f64,
    /// Substep length (s). Default 0.1.
    pub tau: f64,
    /// Substeps per env step. Research: 10 (library default 1).
    pub sim_speedup_factor: u32,
    /// Game length in seconds of simulated time. Research: 420 (library default 120).
    pub max_time: f64,
    /// Captures needed to win. Default 1.
    pub max_score: u32,
    /// Seconds a tagger must wait before it can tag again. Default 30.
    pub tagging_cooldown: f64,
    /// Thrust gained per m/s of speed error per substep. Default 20.
    pub speed_factor: f64,
    /// Piecewise-linear thrust → speed map: `[thrusts, speeds]`.
    pub thrust_map: [Vec<f64>; 2],
    /// Thrust limit. Default 70.
    pub max_thrust: f64,
    /// Rudder limit. Default 100.
    pub max_rudder: f64,
    /// Speed lost at full rudder (subtracted, spec §2.4 step 8). Default 0.85.
    pub turn_loss: f64,
    /// Turn rate in percent of rudder per second. Default 70.
    pub turn_rate: f64,
    /// Acceleration "limit" (m/s², applied as an offset, spec §2.4 step 9). Default 1.
    pub max_acc: f64,
    /// Deceleration "limit" (m/s²). Default 1.
    pub max_dec: f64,
    /// Tagged players (and players leaving the field) are teleported home. Default false.
    pub teleport_on_tag: bool,
    /// Leaving the field also tags the player. Default false.
    pub tag_on_wall_collision: bool,
    /// Leaving the field credits the other team's `tags` counter, as the pinned commit does
    /// (spec §10 A1). Default true (the reference); false is the author's local patch.
    pub oob_counts_as_tag: bool,
    /// The BERTeam research's local patch of the untag check (its `arg_parser` asks for it
    /// whenever `flag_keepout` is not 5): a tagged player is untagged within
    /// `catch_radius + flag_keepout` of its flag home instead of `catch_radius`. Without it a
    /// keepout of at least the catch radius leaves tagged players unable to ever untag.
    /// Default false (the pinned commit); the recorded coevolution run (keepout 15) assumed
    /// it, and `berteam coevolve --preset recorded` turns it on.
    pub untag_radius_patch: bool,
}

impl Default for CtfConfig {
    fn default() -> Self {
        Self {
            team_size: 2,
            world_size: [200.0, 100.0],
            agent_radius: 2.0,
            catch_radius: 10.0,
            flag_keepout: 5.0,
            max_speed: 1.5,
            tau: 0.1,
            sim_speedup_factor: 10,
            max_time: 420.0,
            max_score: 1,
            tagging_cooldown: 30.0,
            speed_factor: 20.0,
            thrust_map: [
                vec![-100.0, 0.0, 20.0, 40.0, 60.0, 80.0, 100.0],
                vec![-2.0, 0.0, 1.0, 2.0, 3.0, 5.0, 5.0],
            ],
            max_thrust: 70.0,
            max_rudder: 100.0,
            turn_loss: 0.85,
            turn_rate: 70.0,
            max_acc: 1.0,
            max_dec: 1.0,
            teleport_on_tag: false,
            tag_on_wall_collision: false,
            oob_counts_as_tag: true,
            untag_radius_patch: false,
        }
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::NotPositive { field, value })
    }
}

fn non_negative(field: &'static str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::Negative { field, value })
    }
}

impl CtfConfig {
    /// Parses a JSON config; missing keys take their defaults, unknown keys are refused.
    /// The result is validated.
    pub fn from_json(text: &str) -> Result<Self, ConfigError> {
        let config = Self::parse(text)?;
        config.validate()?;
        Ok(config)
    }

    /// Parses a JSON config over `base`: the keys it names replace `base`'s, the rest keep
    /// `base`'s values (a preset's game with a user's changes). Refused as by
    /// [`CtfConfig::from_json`] (unknown or repeated keys, wrong types, named); the result
    /// is validated.
    pub fn from_json_over(base: &Self, text: &str) -> Result<Self, ConfigError> {
        // The keys alone must parse, so that a bad one is named and a repeated one refused
        // (a map would keep only its last value).
        Self::parse(text)?;
        let keys: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        let mut merged =
            serde_json::to_value(base).map_err(|e| ConfigError::Parse(e.to_string()))?;
        if let Some(values) = merged.as_object_mut() {
            values.extend(keys);
        }
        let config: Self =
            serde_json::from_value(merged).map_err(|e| ConfigError::Parse(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// [`CtfConfig::from_json`] without the validation.
    fn parse(text: &str) -> Result<Self, ConfigError> {
        // serde would also take a JSON array as the fields in order; a config names its keys.
        if let Ok(value) = serde_json::from_str::<serde_json::Value>(text) {
            if !value.is_object() {
                return Err(ConfigError::Parse(
                    "a config is a JSON object of settings (e.g. {\"team_size\": 3})".into(),
                ));
            }
        }
        serde_json::from_str(text).map_err(|e| {
            ConfigError::Parse(match Self::offending_key(text) {
                Some(key) => format!("key {key:?}: {e}"),
                None => e.to_string(),
            })
        })
    }

    /// The first key of a JSON object that does not parse on its own (serde's message for a
    /// wrong type does not name the field).
    fn offending_key(text: &str) -> Option<String> {
        let serde_json::Value::Object(map) = serde_json::from_str(text).ok()? else {
            return None;
        };
        map.into_iter().find_map(|(key, value)| {
            let one = serde_json::Value::Object([(key.clone(), value)].into_iter().collect());
            serde_json::from_value::<Self>(one).is_err().then_some(key)
        })
    }

    /// Checks every value; the simulator only accepts validated configs.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.team_size == 0 {
            return Err(ConfigError::ZeroCount { field: "team_size" });
        }
        if self.sim_speedup_factor == 0 {
            return Err(ConfigError::ZeroCount {
                field: "sim_speedup_factor",
            });
        }
        if self.max_score == 0 {
            return Err(ConfigError::ZeroCount { field: "max_score" });
        }
        positive("world_size[0]", self.world_size[0])?;
        positive("world_size[1]", self.world_size[1])?;
        positive("agent_radius", self.agent_radius)?;
        positive("catch_radius", self.catch_radius)?;
        non_negative("flag_keepout", self.flag_keepout)?;
        positive("max_speed", self.max_speed)?;
        positive("tau", self.tau)?;
        positive("max_time", self.max_time)?;
        positive("tagging_cooldown", self.tagging_cooldown)?;
        non_negative("speed_factor", self.speed_factor)?;
        positive("max_thrust", self.max_thrust)?;
        positive("max_rudder", self.max_rudder)?;
        non_negative("turn_loss", self.turn_loss)?;
        non_negative("turn_rate", self.turn_rate)?;
        non_negative("max_acc", self.max_acc)?;
        non_negative("max_dec", self.max_dec)?;
        self.validate_thrust_map()?;
        self.validate_limits()?;
        let [w, h] = self.world_size;
        let fits = 2.0 * self.agent_radius + 2.0 * self.flag_keepout < w / 2.0
            && self.flag_keepout + self.agent_radius < h / 2.0;
        if !fits {
            return Err(ConfigError::DoesNotFit {
                agent_radius: self.agent_radius,
                flag_keepout: self.flag_keepout,
                width: w,
                height: h,
            });
        }
        Ok(())
    }

    fn validate_limits(&self) -> Result<(), ConfigError> {
        use limits::*;
        at_most("team_size", self.team_size as f64, TEAM_SIZE as f64)?;
        at_most(
            "sim_speedup_factor",
            self.sim_speedup_factor as f64,
            SIM_SPEEDUP_FACTOR as f64,
        )?;
        at_most("max_score", self.max_score as f64, MAX_SCORE as f64)?;
        at_most("world_size[0]", self.world_size[0], WORLD_SIDE)?;
        at_most("world_size[1]", self.world_size[1], WORLD_SIDE)?;
        for (field, value) in [
            ("agent_radius", self.agent_radius),
            ("catch_radius", self.catch_radius),
            ("flag_keepout", self.flag_keepout),
            ("max_speed", self.max_speed),
            ("tau", self.tau),
            ("max_time", self.max_time),
            ("tagging_cooldown", self.tagging_cooldown),
            ("speed_factor", self.speed_factor),
            ("max_thrust", self.max_thrust),
            ("max_rudder", self.max_rudder),
            ("turn_loss", self.turn_loss),
            ("turn_rate", self.turn_rate),
            ("max_acc", self.max_acc),
            ("max_dec", self.max_dec),
        ] {
            at_most(field, value, MAGNITUDE)?;
        }
        let steps = self.max_time / self.step_seconds();
        if steps > STEPS_PER_GAME {
            return Err(ConfigError::TooLarge {
                field: "max_time / (sim_speedup_factor * tau) (steps per game)",
                value: steps.ceil(),
                limit: STEPS_PER_GAME,
            });
        }
        let work = steps.ceil() * self.sim_speedup_factor as f64 * (2 * self.team_size) as f64;
        if work > WORK_PER_GAME {
            return Err(ConfigError::TooLarge {
                field: "steps * sim_speedup_factor * players (work per game)",
                value: work,
                limit: WORK_PER_GAME,
            });
        }
        Ok(())
    }

    fn validate_thrust_map(&self) -> Result<(), ConfigError> {
        let [xs, ys] = &self.thrust_map;
        if xs.len() != ys.len() {
            return Err(ConfigError::ThrustMap("rows must have the same length"));
        }
        if xs.len() < 2 {
            return Err(ConfigError::ThrustMap("needs at least two points"));
        }
        if xs.iter().chain(ys).any(|v| !v.is_finite()) {
            return Err(ConfigError::ThrustMap("values must be finite"));
        }
        if xs.windows(2).any(|w| w[0] >= w[1]) {
            return Err(ConfigError::ThrustMap(
                "thrust values must be strictly increasing",
            ));
        }
        Ok(())
    }

    /// Seconds of simulated time per env step (`sim_speedup_factor · tau`).
    pub fn step_seconds(&self) -> f64 {
        self.sim_speedup_factor as f64 * self.tau
    }

    /// Distance from its flag home within which a tagged player is untagged: the catch
    /// radius, or with [`untag_radius_patch`](Self::untag_radius_patch) catch + keepout.
    pub fn untag_radius(&self) -> f64 {
        if self.untag_radius_patch {
            self.catch_radius + self.flag_keepout
        } else {
            self.catch_radius
        }
    }

    /// Number of players in the game (`2 · team_size`).
    pub fn num_players(&self) -> usize {
        2 * self.team_size
    }

    /// Length of one agent's observation: `21 + 8·(n−1) + 8·n` (spec §3.2).
    pub fn obs_len(&self) -> usize {
        21 + 8 * (2 * self.team_size - 1)
    }

    /// The most env steps a game can last (`ceil(max_time / step_seconds)`).
    pub fn max_steps(&self) -> usize {
        (self.max_time / self.step_seconds()).ceil() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_named_in_the_numbers_a_user_writes() {
        let big = CtfConfig {
            team_size: 1000,
            ..CtfConfig::default()
        };
        let err = big.validate().unwrap_err().to_string();
        assert_eq!(
            err,
            "config: `team_size` 1000 is above this implementation's limit of 32"
        );
        assert_eq!(plain(1e300), "1e300");
        assert_eq!(plain(2.5), "2.5");
        assert_eq!(plain(1e-9), "1e-9");
    }

    #[test]
    fn defaults_are_the_research_values() {
        let c = CtfConfig::default();
        assert_eq!(c.validate(), Ok(()));
        assert_eq!(
            (c.team_size, c.world_size, c.max_time, c.sim_speedup_factor),
            (2, [200.0, 100.0], 420.0, 10)
        );
        assert_eq!(
            (c.obs_len(), c.max_steps(), c.step_seconds()),
            (45, 420, 1.0)
        );
    }

    #[test]
    fn bad_values_are_refused_with_their_name() {
        let neg = CtfConfig {
            world_size: [-200.0, 100.0],
            ..CtfConfig::default()
        };
        assert_eq!(
            neg.validate(),
            Err(ConfigError::NotPositive {
                field: "world_size[0]",
                value: -200.0
            })
        );
        let zero = CtfConfig {
            sim_speedup_factor: 0,
            ..CtfConfig::default()
        };
        assert_eq!(
            zero.validate(),
            Err(ConfigError::ZeroCount {
                field: "sim_speedup_factor"
            })
        );
        let tau = CtfConfig {
            tau: 0.0,
            ..CtfConfig::default()
        };
        assert!(tau.validate().unwrap_err().to_string().contains("`tau`"));
        let nan = CtfConfig {
            max_speed: f64::NAN,
            ..CtfConfig::default()
        };
        assert!(nan.validate().is_err());
        let crowded = CtfConfig {
            flag_keepout: 60.0,
            ..CtfConfig::default()
        };
        assert!(matches!(
            crowded.validate(),
            Err(ConfigError::DoesNotFit { .. })
        ));
        let map = CtfConfig {
            thrust_map: [vec![0.0, 0.0], vec![1.0, 2.0]],
            ..CtfConfig::default()
        };
        assert!(matches!(map.validate(), Err(ConfigError::ThrustMap(_))));
        assert!(crate::CtfEnv::new(neg).is_err());
    }

    #[test]
    fn json_configs_override_defaults_and_refuse_unknown_keys() {
        let c = CtfConfig::from_json(r#"{"max_time": 120, "oob_counts_as_tag": false}"#).unwrap();
        assert_eq!(
            (c.max_time, c.oob_counts_as_tag, c.team_size),
            (120.0, false, 2)
        );
        let err = CtfConfig::from_json(r#"{"max_tme": 120}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `max_tme`"), "{err}");
        assert!(CtfConfig::from_json(r#"{"tau": -1}"#).is_err());
        assert!(CtfConfig::from_json("{not json").is_err());
        for positional in ["[3]", "[]", "3"] {
            let err = CtfConfig::from_json(positional).unwrap_err().to_string();
            assert!(
                err.contains("a JSON object of settings"),
                "{positional}: {err}"
            );
        }
        for (json, field) in [
            (r#"{"turn_rate": 1e308}"#, "turn_rate"),
            (r#"{"tau": 1e12}"#, "tau"),
            (
                r#"{"sim_speedup_factor": 1000000000}"#,
                "sim_speedup_factor",
            ),
            (r#"{"world_size": [1000000, 100]}"#, "world_size[0]"),
            (r#"{"max_time": 100000, "tau": 0.001}"#, "steps per game"),
            (
                r#"{"max_time": 1000000, "sim_speedup_factor": 1000, "team_size": 32}"#,
                "work per game",
            ),
        ] {
            let err = CtfConfig::from_json(json).unwrap_err().to_string();
            assert!(
                err.contains(field) && err.contains("limit"),
                "{json}: {err}"
            );
        }
        let err = CtfConfig::from_json(r#"{"tau": 0.1, "max_time": "long"}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("\"max_time\""), "{err}");
    }
}
