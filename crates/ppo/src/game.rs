//! Playing Marine CTF games with PPO agents among the players.

use mctf::{
    play_game, Action, CtfConfig, Decision, Feedback, FixedAgent, FixedPolicy, GameError,
    GameOptions, GameResult, GameRng, Policy, RewardFn,
};

use crate::agent::{EpisodeRecord, PpoActor};

/// Who plays a seat of a game.
#[derive(Debug, Clone)]
pub enum Seat {
    /// A PPO agent's actor (records its transitions unless deterministic).
    Ppo(PpoActor),
    /// A fixed-policy agent.
    Fixed(FixedPolicy),
}

impl Seat {
    /// A fixed agent's seat in games of `config`.
    pub fn fixed(agent: FixedAgent, config: &CtfConfig) -> Self {
        Seat::Fixed(agent.policy(config))
    }
}

impl Seat {
    /// What the seat recorded: a recording PPO actor's transitions, `None` otherwise.
    pub fn into_record(self) -> Option<EpisodeRecord> {
        match self {
            Seat::Ppo(a) => a.into_record(),
            Seat::Fixed(_) => None,
        }
    }
}

impl Policy for Seat {
    fn act(&mut self, decision: &Decision<'_>, rng: &mut GameRng) -> Action {
        match self {
            Seat::Ppo(a) => a.act(decision, rng),
            Seat::Fixed(f) => f.act(decision, rng),
        }
    }

    fn observe(&mut self, feedback: &Feedback<'_>) {
        match self {
            Seat::Ppo(a) => a.observe(feedback),
            Seat::Fixed(f) => f.observe(feedback),
        }
    }
}

/// Plays one game (`seats[0..n]` blue, the rest red) with every player rewarded by
/// `custom_rew2` (spec §5.3), as the research trains its agents. Returns the result and, per
/// seat, the PPO record (`None` for fixed seats and deterministic actors).
pub fn play_with_records(
    config: &CtfConfig,
    mut seats: Vec<Seat>,
    rng: &mut GameRng,
) -> Result<(GameResult, Vec<Option<EpisodeRecord>>), GameError> {
    let mut refs: Vec<&mut dyn Policy> = seats.iter_mut().map(|s| s as &mut dyn Policy).collect();
    let options = GameOptions {
        reward: RewardFn::CustomRew2,
        ..GameOptions::default()
    };
    let result = play_game(config, &mut refs, rng, options)?;
    let records = seats.into_iter().map(Seat::into_record).collect();
    Ok((result, records))
}
