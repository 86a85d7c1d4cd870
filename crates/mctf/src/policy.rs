//! The interface between the game and whatever controls a player.

use rand_chacha::ChaCha8Rng;

use crate::action::Action;
use crate::observation::ObsNormalizer;
use crate::team::{PlayerId, Team};

/// The random generator of one game. Every random draw of a game (random agents, sampled
/// actions of learners) comes from it, in player order, so a game is a pure function of its
/// seed.
pub type GameRng = ChaCha8Rng;

/// What a policy sees when it must act.
#[derive(Debug, Clone, Copy)]
pub struct Decision<'a> {
    /// The player's normalised observation (spec §3.2–3.3).
    pub obs: &'a [f32],
    /// The normaliser, for policies that work on raw values (the heuristics).
    pub normalizer: &'a ObsNormalizer,
    /// The env slot the policy plays.
    pub player: PlayerId,
    /// The player's team.
    pub team: Team,
}

/// What a policy is told after each step.
#[derive(Debug, Clone, Copy)]
pub struct Feedback<'a> {
    /// The player's observation after the step.
    pub next_obs: &'a [f32],
    /// The player's reward for the step (0 unless the env has a reward function set).
    pub reward: f64,
    /// The game ended with a win (no bootstrap past this step).
    pub terminated: bool,
    /// The game hit the time limit (bootstrap from `next_obs`).
    pub truncated: bool,
}

/// Anything that plays a player: heuristics, random agents, learners.
pub trait Policy: Send {
    /// Chooses an action.
    fn act(&mut self, decision: &Decision<'_>, rng: &mut GameRng) -> Action;

    /// Receives the outcome of the step just played. Fixed policies ignore it.
    fn observe(&mut self, _feedback: &Feedback<'_>) {}
}

impl<P: Policy + ?Sized> Policy for Box<P> {
    fn act(&mut self, decision: &Decision<'_>, rng: &mut GameRng) -> Action {
        (**self).act(decision, rng)
    }

    fn observe(&mut self, feedback: &Feedback<'_>) {
        (**self).observe(feedback)
    }
}
