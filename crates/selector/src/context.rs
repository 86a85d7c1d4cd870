//! What a team saw in a game: the observation context BERTeam can be conditioned on
//! (spec §1.5).

use serde::{Deserialize, Serialize};

/// Each player's observation sequence from one game (the research: the observations after
/// every step, 45 values each for 2v2 Marine CTF).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeamContext {
    /// Length of one observation.
    pub obs_dim: usize,
    /// Per player, its observations `[steps][obs_dim]`, concatenated.
    pub players: Vec<Vec<f32>>,
}

impl TeamContext {
    /// A context, checked: at least one player, every sequence a positive whole number of
    /// observations, every value finite.
    pub fn new(obs_dim: usize, players: Vec<Vec<f32>>) -> Result<Self, String> {
        let context = Self { obs_dim, players };
        context.validate()?;
        Ok(context)
    }

    /// The checks of [`new`](Self::new), for a context built field by field.
    pub fn validate(&self) -> Result<(), String> {
        let obs_dim = self.obs_dim;
        if obs_dim == 0 || self.players.is_empty() {
            return Err("a context needs obs_dim ≥ 1 and at least one player".into());
        }
        for (p, seq) in self.players.iter().enumerate() {
            if seq.is_empty() || seq.len() % obs_dim != 0 {
                return Err(format!(
                    "player {p}: {} values is not a positive multiple of obs_dim {obs_dim}",
                    seq.len()
                ));
            }
            if seq.iter().any(|x| !x.is_finite()) {
                return Err(format!("player {p}: non-finite observation"));
            }
        }
        Ok(())
    }

    /// Steps of player `p`'s sequence.
    pub fn steps(&self, p: usize) -> usize {
        self.players[p].len() / self.obs_dim
    }
}
