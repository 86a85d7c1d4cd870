//! The fixed-policy agents of the research (spec §6): Pyquaticus' attacker and defender in
//! three difficulties, and the uniform random agent.
//!
//! The heuristics see what the research wrapper gives them: their own normalised observation,
//! unnormalised in `float32`. Their upstream bugs are kept (spec §10 A6).

mod attacker;
mod defender;
mod view;

use std::fmt;
use std::str::FromStr;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::action::{Action, NUM_ACTIONS};
use crate::config::CtfConfig;
use crate::policy::{Decision, GameRng, Policy};
pub use defender::DefenderParams;
use view::{Polar, View};

/// Difficulty of a heuristic agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Difficulty {
    /// Straight to the target at half speed.
    Easy,
    /// Easy plus avoidance (attacker) or chasing a carrier (defender).
    Medium,
    /// Full speed, wall pseudo-obstacles, wider avoidance / perimeter defence.
    Hard,
}

/// The research's fixed agents, with their indices (spec §6.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum FixedAgent {
    /// 0: attacker, easy.
    AttackerEasy,
    /// 1: attacker, medium.
    AttackerMedium,
    /// 2: attacker, hard.
    AttackerHard,
    /// 3: defender, easy.
    DefenderEasy,
    /// 4: defender, medium.
    DefenderMedium,
    /// 5: defender, hard.
    DefenderHard,
    /// 6: uniform random over the 17 actions.
    Random,
}

impl FixedAgent {
    /// All seven, by index.
    pub const ALL: [FixedAgent; 7] = [
        FixedAgent::AttackerEasy,
        FixedAgent::AttackerMedium,
        FixedAgent::AttackerHard,
        FixedAgent::DefenderEasy,
        FixedAgent::DefenderMedium,
        FixedAgent::DefenderHard,
        FixedAgent::Random,
    ];

    /// The agent with research index `i` (0–6).
    pub fn from_index(i: u8) -> Option<FixedAgent> {
        Self::ALL.get(i as usize).copied()
    }

    /// The research index (0–6).
    pub fn index(self) -> u8 {
        self as u8
    }

    /// The research's plot label ("att easy", …, "random").
    pub fn label(self) -> &'static str {
        [
            "att easy", "att mid", "att hard", "def easy", "def mid", "def hard", "random",
        ][self as usize]
    }

    /// Whether the agent's actions are a function of its observations alone: every agent but
    /// the random one. The game's start is fixed and its dynamics draw nothing, so a game
    /// whose seats are all deterministic always plays out the same (`berteam_arena::GameMemo`
    /// plays such a game once).
    pub fn is_deterministic(self) -> bool {
        self != FixedAgent::Random
    }

    /// A fresh policy playing this agent in games of `cfg` (defenders take the config's
    /// flag keepout and catch radius, as the research builds them).
    pub fn policy(self, cfg: &CtfConfig) -> FixedPolicy {
        FixedPolicy {
            agent: self,
            defender: DefenderParams::from_config(cfg),
            raw: Vec::new(),
            scratch: Vec::new(),
        }
    }
}

impl fmt::Display for FixedAgent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.index(), self.label())
    }
}

impl TryFrom<u8> for FixedAgent {
    type Error = String;

    fn try_from(i: u8) -> Result<Self, Self::Error> {
        FixedAgent::from_index(i).ok_or_else(|| format!("unknown agent {i}: fixed agents are 0-6"))
    }
}

impl From<FixedAgent> for u8 {
    fn from(a: FixedAgent) -> u8 {
        a.index()
    }
}

impl FromStr for FixedAgent {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let i: u8 = s
            .trim()
            .parse()
            .map_err(|_| format!("`{s}` is not an agent index (0-6)"))?;
        FixedAgent::try_from(i)
    }
}

/// A fixed agent ready to play, with its scratch buffers.
#[derive(Debug, Clone)]
pub struct FixedPolicy {
    agent: FixedAgent,
    defender: DefenderParams,
    raw: Vec<f64>,
    scratch: Vec<Polar>,
}

impl FixedPolicy {
    /// Which agent this is.
    pub fn agent(&self) -> FixedAgent {
        self.agent
    }

    /// The heuristic's action for a normalised observation (`None` for the random agent,
    /// which needs a generator). `num_teammates` is `team_size − 1`.
    pub fn heuristic_action(
        &mut self,
        decision: &Decision<'_>,
        num_teammates: usize,
    ) -> Option<Action> {
        use FixedAgent::*;
        let (attacker, mode) = match self.agent {
            AttackerEasy => (true, Difficulty::Easy),
            AttackerMedium => (true, Difficulty::Medium),
            AttackerHard => (true, Difficulty::Hard),
            DefenderEasy => (false, Difficulty::Easy),
            DefenderMedium => (false, Difficulty::Medium),
            DefenderHard => (false, Difficulty::Hard),
            Random => return None,
        };
        decision.normalizer.unnormalize(decision.obs, &mut self.raw);
        let view = View::new(&self.raw, num_teammates);
        Some(if attacker {
            attacker::act(mode, &view, num_teammates, &mut self.scratch)
        } else {
            defender::act(mode, self.defender, &view, num_teammates, &mut self.scratch)
        })
    }
}

impl Policy for FixedPolicy {
    fn act(&mut self, decision: &Decision<'_>, rng: &mut GameRng) -> Action {
        let others = (decision.obs.len() - crate::observation::idx::OTHERS)
            / crate::observation::idx::OTHER_LEN;
        // others = (n − 1) teammates + n opponents.
        let num_teammates = (others - 1) / 2;
        match self.heuristic_action(decision, num_teammates) {
            Some(a) => a,
            None => Action::new(rng.random_range(0..NUM_ACTIONS as u8)).expect("in range"),
        }
    }
}
