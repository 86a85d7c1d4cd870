//! Members of an evolving population (PPO, DQN or fixed-policy agents), the players they send to
//! games, and what those players bring back to learn from.

use berteam_dqn::{DqnActor, DqnAgent, DqnRecord};
use berteam_ppo::{EpisodeRecord, PpoActor, PpoAgent};
use mctf::{Action, CtfConfig, Decision, Feedback, FixedAgent, FixedPolicy, GameRng, Policy};
use rayon::prelude::*;
use thiserror::Error;

/// Why a member could not play or learn.
#[derive(Debug, Error)]
pub enum MemberError {
    /// A PPO agent failed.
    #[error(transparent)]
    Ppo(#[from] berteam_ppo::PpoError),
    /// A DQN agent failed.
    #[error(transparent)]
    Dqn(#[from] berteam_dqn::DqnError),
    /// A network produced a non-finite value.
    #[error("agent {agent}'s networks are no longer finite (NaN or infinity)")]
    NotFinite {
        /// The member's slot.
        agent: usize,
    },
}

/// A member of the population.
#[derive(Debug, Clone, PartialEq)]
pub enum Member {
    /// A PPO learner.
    Ppo(Box<PpoAgent>),
    /// A DQN learner.
    Dqn(Box<DqnAgent>),
    /// A fixed-policy agent (never cloned, cloned over or mutated).
    Fixed(FixedAgent),
}

impl Member {
    /// A player in a game of `game`. Learners explore as in training (PPO samples its actions,
    /// DQN is ε-greedy); with `record` they record their transitions, otherwise the game is an
    /// evaluation (the research's trials sample too; a DQN evaluation actor uses its
    /// evaluation ε, see [`DqnAgent::actor`]).
    pub fn player(&self, game: &CtfConfig, record: bool) -> Result<Player, MemberError> {
        Ok(match self {
            Member::Ppo(a) if record => Player::Ppo(a.actor(false)?),
            Member::Ppo(a) => Player::Ppo(a.actor(false)?.without_record()),
            Member::Dqn(a) => Player::Dqn(a.actor(record)?),
            Member::Fixed(f) => Player::Fixed(f.policy(game)),
        })
    }

    /// The players of one game: `seats[i]` indexes `members`, in seat order (blue's, then
    /// red's), each a [`Member::player`].
    pub(crate) fn players<'a>(
        members: &[Member],
        seats: impl IntoIterator<Item = &'a usize>,
        game: &CtfConfig,
        record: bool,
    ) -> Result<Vec<Player>, MemberError> {
        seats
            .into_iter()
            .map(|&m| members[m].player(game, record))
            .collect()
    }

    /// Whether it learns (and so can be cloned and cloned over).
    pub fn learns(&self) -> bool {
        !matches!(self, Member::Fixed(_))
    }

    /// A short name: `ppo`, `dqn` or the fixed agent's label.
    pub fn label(&self) -> String {
        match self {
            Member::Ppo(_) => "ppo".into(),
            Member::Dqn(_) => "dqn".into(),
            Member::Fixed(f) => f.label().into(),
        }
    }

    /// A copy with its own generator for its minibatch draws (a clone's stream of its own).
    pub fn reseeded(&self, seed: u64) -> Member {
        let mut m = self.clone();
        match &mut m {
            Member::Ppo(a) => a.reseed(seed),
            Member::Dqn(a) => a.reseed(seed),
            Member::Fixed(_) => {}
        }
        m
    }

    /// Takes in one game's record; returns what it learned from it.
    pub fn absorb(&mut self, record: &Record) -> Result<Learned, MemberError> {
        Ok(match (self, record) {
            (Member::Ppo(a), Record::Ppo(r)) => {
                let stats = a.absorb(r)?;
                Learned {
                    ppo_updates: stats.len(),
                    ppo_entropy_sum: stats.iter().map(|s| s.entropy as f64).sum(),
                    ..Learned::default()
                }
            }
            (Member::Dqn(a), Record::Dqn(r)) => Learned {
                dqn_steps: a.absorb(r)?,
                ..Learned::default()
            },
            _ => Learned::default(),
        })
    }

    /// Whether every weight is finite.
    pub fn is_finite(&self) -> bool {
        match self {
            Member::Ppo(a) => a.is_finite(),
            Member::Dqn(a) => a.is_finite(),
            Member::Fixed(_) => true,
        }
    }

    /// The member as bytes (empty for a fixed agent).
    pub fn to_bytes(&self) -> Vec<u8> {
        match self {
            Member::Ppo(a) => a.to_bytes(),
            Member::Dqn(a) => a.to_bytes(),
            Member::Fixed(_) => Vec::new(),
        }
    }
}

/// A player in a game.
#[derive(Debug, Clone)]
pub enum Player {
    /// A PPO agent's actor.
    Ppo(PpoActor),
    /// A DQN agent's actor.
    Dqn(DqnActor),
    /// A fixed policy.
    Fixed(FixedPolicy),
}

impl Player {
    /// A fixed agent's player in games of `game`.
    pub fn fixed(agent: FixedAgent, game: &CtfConfig) -> Self {
        Player::Fixed(agent.policy(game))
    }

    /// What the player recorded, if it records.
    pub fn into_record(self) -> Option<Record> {
        match self {
            Player::Ppo(a) => a.into_record().map(Record::Ppo),
            Player::Dqn(a) => a.into_record().map(Record::Dqn),
            Player::Fixed(_) => None,
        }
    }
}

impl Policy for Player {
    fn act(&mut self, decision: &Decision<'_>, rng: &mut GameRng) -> Action {
        match self {
            Player::Ppo(a) => a.act(decision, rng),
            Player::Dqn(a) => a.act(decision, rng),
            Player::Fixed(f) => f.act(decision, rng),
        }
    }

    fn observe(&mut self, feedback: &Feedback<'_>) {
        match self {
            Player::Ppo(a) => a.observe(feedback),
            Player::Dqn(a) => a.observe(feedback),
            Player::Fixed(f) => f.observe(feedback),
        }
    }
}

/// One game's transitions of one learning player.
#[derive(Debug, Clone, PartialEq)]
pub enum Record {
    /// A PPO actor's.
    Ppo(EpisodeRecord),
    /// A DQN actor's.
    Dqn(DqnRecord),
}

impl Record {
    /// The undiscounted return of the episode.
    pub fn reward_sum(&self) -> f64 {
        match self {
            Record::Ppo(r) => r.reward_sum(),
            Record::Dqn(r) => r.reward_sum(),
        }
    }
}

/// What members learned from some records.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Learned {
    /// PPO updates.
    pub ppo_updates: usize,
    /// DQN gradient steps.
    pub dqn_steps: usize,
    /// The sum over those PPO updates of each one's mean policy entropy (nats; SB3's
    /// `train/entropy_loss` with the sign flipped).
    pub ppo_entropy_sum: f64,
}

impl Learned {
    fn add(self, other: Learned) -> Learned {
        Learned {
            ppo_updates: self.ppo_updates + other.ppo_updates,
            dqn_steps: self.dqn_steps + other.dqn_steps,
            ppo_entropy_sum: self.ppo_entropy_sum + other.ppo_entropy_sum,
        }
    }

    /// Learning updates: PPO updates and DQN gradient steps.
    pub fn updates(&self) -> usize {
        self.ppo_updates + self.dqn_steps
    }

    /// The mean policy entropy of the PPO updates, if any ran.
    pub fn ppo_entropy(&self) -> Option<f64> {
        (self.ppo_updates > 0).then(|| self.ppo_entropy_sum / self.ppo_updates as f64)
    }
}

/// Every member takes in its records in the given order (members in parallel: each one's
/// result depends only on its own records, so this equals the sequential order). Returns what
/// they learned, summed in member order.
pub fn absorb_all(
    members: &mut [Member],
    records: Vec<Vec<Record>>,
) -> Result<Learned, MemberError> {
    let learned = members
        .par_iter_mut()
        .zip(records)
        .enumerate()
        .map(|(agent, (member, recs))| {
            let mut learned = Learned::default();
            for rec in &recs {
                learned = learned.add(member.absorb(rec)?);
            }
            if learned.updates() > 0 && !member.is_finite() {
                return Err(MemberError::NotFinite { agent });
            }
            Ok(learned)
        })
        .collect::<Result<Vec<Learned>, MemberError>>()?;
    Ok(learned.into_iter().fold(Learned::default(), Learned::add))
}
