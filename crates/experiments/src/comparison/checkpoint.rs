//! Checkpoints of a comparison run, written at generation boundaries: settings and bookkeeping
//! (JSON, MCAA's mainland included), every agent, and BERTeam, in one
//! [`berteam_io::frame`].

use berteam_dqn::DqnAgent;
use berteam_io::{fnv1a, frame, unframe};
use berteam_ppo::PpoAgent;
use berteam_selector::{BerteamSelector, McaaSelector};

use burn::prelude::Device;
use serde::{Deserialize, Serialize};

use super::config::{AgentKind, ComparisonConfig};
use super::run::{ComparisonRun, ComparisonStats, Fitness, Selector, SlotInfo};
use super::ComparisonError;
use crate::member::{Member, MemberError};

const MAGIC: &[u8; 8] = b"BTCOMPA\x01";

#[derive(Serialize, Deserialize)]
struct Header {
    config: ComparisonConfig,
    slots: Vec<SlotInfo>,
    fitness: Fitness,
    generation: usize,
    history: Vec<ComparisonStats>,
    mcaa: Option<McaaSelector>,
}

fn bad(m: impl Into<String>) -> ComparisonError {
    ComparisonError::Checkpoint(m.into())
}

impl ComparisonRun {
    fn header(&self, timeless: bool) -> Header {
        let mut history = self.history.clone();
        if timeless {
            history.iter_mut().for_each(|g| g.seconds = [0.0; 3]);
        }
        Header {
            config: self.config.clone(),
            slots: self.slots.clone(),
            fitness: self.fitness.clone(),
            generation: self.generation,
            history,
            mcaa: match &self.selector {
                Selector::Mcaa(m) => Some(m.clone()),
                Selector::Berteam(_) => None,
            },
        }
    }

    /// The whole run as bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ComparisonError> {
        let header = serde_json::to_vec(&self.header(false)).map_err(|e| bad(e.to_string()))?;
        let agents: Vec<Vec<u8>> = self.members.iter().map(Member::to_bytes).collect();
        let selector = match &self.selector {
            Selector::Berteam(b) => b.to_bytes(None)?,
            Selector::Mcaa(_) => Vec::new(),
        };
        let mut sections: Vec<&[u8]> = vec![&header];
        sections.extend(agents.iter().map(Vec::as_slice));
        sections.push(&selector);
        Ok(frame(MAGIC, &sections))
    }

    /// A digest of the run's state without timings (see the coevolution run's).
    pub fn state_digest(&self) -> Result<String, ComparisonError> {
        let mut bytes = serde_json::to_vec(&self.header(true)).map_err(|e| bad(e.to_string()))?;
        for m in &self.members {
            bytes.extend_from_slice(&m.to_bytes());
        }
        let dist = self.selector.distribution(self.config.game.team_size)?;
        for p in dist.probs {
            bytes.extend_from_slice(&p.to_le_bytes());
        }
        if let Selector::Berteam(b) = &self.selector {
            bytes.extend(serde_json::to_vec(b.buffer()).map_err(|e| bad(e.to_string()))?);
        }
        Ok(format!("{:016x}", fnv1a(&bytes)))
    }

    /// Restores a run; `config` must equal the saved one except for `generations`, which may
    /// grow.
    pub fn from_bytes(bytes: &[u8], config: &ComparisonConfig) -> Result<Self, ComparisonError> {
        let sections =
            unframe(MAGIC, bytes).map_err(|e| bad(format!("comparison checkpoint: {e}")))?;
        let first = sections.first().ok_or_else(|| bad("no header section"))?;
        let header: Header =
            serde_json::from_slice(first).map_err(|e| bad(format!("bad header: {e}")))?;
        check_header(&header, config)?;
        let n = config.population();
        if sections.len() != n + 2 || header.slots.len() != n || header.fitness.values().len() != n
        {
            return Err(bad(
                "the checkpoint's population does not match its settings",
            ));
        }
        let island_of = config.island_of();
        let members = members_from(&sections[1..=n], config, &island_of)?;
        let selector = selector_from(header.mcaa, sections[n + 1], config, &island_of)?;
        Ok(Self {
            config: config.clone(),
            members,
            slots: header.slots,
            island_of,
            fitness: header.fitness,
            selector,
            generation: header.generation,
            history: header.history,
        })
    }
}

/// Whether a checkpoint's header fits `config`: the same settings but for `generations`, not
/// fewer than it has run.
fn check_header(header: &Header, config: &ComparisonConfig) -> Result<(), ComparisonError> {
    let saved = ComparisonConfig {
        generations: config.generations,
        ..header.config.clone()
    };
    if saved != *config {
        return Err(bad(
            "the checkpoint was made with other settings (only --generations may change on --resume)",
        ));
    }
    if config.generations < header.generation {
        return Err(bad(format!(
            "the checkpoint has already run {} generations",
            header.generation
        )));
    }
    Ok(())
}

/// The agents of `sections` (one a slot), each of its island's kind and settings (`island_of`:
/// [`ComparisonConfig::island_of`]).
fn members_from(
    sections: &[&[u8]],
    config: &ComparisonConfig,
    island_of: &[usize],
) -> Result<Vec<Member>, ComparisonError> {
    let mut members = Vec::with_capacity(sections.len());
    for (slot, bytes) in sections.iter().enumerate() {
        let island = &config.islands[island_of[slot]];
        members.push(match island.kind {
            AgentKind::Ppo => {
                let a = PpoAgent::from_bytes(bytes).map_err(MemberError::from)?;
                if *a.config() != config.ppo_for(island) {
                    return Err(bad(format!("agent {slot} has other PPO settings")));
                }
                Member::Ppo(Box::new(a))
            }
            AgentKind::Dqn => {
                let a = DqnAgent::from_bytes(bytes).map_err(MemberError::from)?;
                if *a.config() != config.dqn_for(island) {
                    return Err(bad(format!("agent {slot} has other DQN settings")));
                }
                Member::Dqn(Box::new(a))
            }
        });
    }
    Ok(members)
}

/// The team selector: the header's MCAA mainland, or BERTeam from its own section; either
/// must be the kind `config` names.
fn selector_from(
    mcaa: Option<McaaSelector>,
    berteam: &[u8],
    config: &ComparisonConfig,
    island_of: &[usize],
) -> Result<Selector, ComparisonError> {
    let selector = match mcaa {
        Some(m) => {
            m.check()?;
            if m.island_of() != island_of {
                return Err(bad("the mainland's islands do not match the settings"));
            }
            Selector::Mcaa(m)
        }
        None => {
            let (b, _) =
                BerteamSelector::from_bytes(berteam, &Device::flex(), Some(&config.model))?;
            Selector::Berteam(Box::new(b))
        }
    };
    let kind_matches = matches!(
        (&selector, config.algorithm.selector),
        (Selector::Mcaa(_), super::config::SelectorKind::Mcaa)
            | (Selector::Berteam(_), super::config::SelectorKind::Berteam)
    );
    if !kind_matches {
        return Err(bad("the checkpoint holds another team selector"));
    }
    Ok(selector)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comparison::Algorithm;

    #[test]
    fn a_well_framed_checkpoint_without_sections_is_refused_not_a_panic() {
        let empty = frame(MAGIC, &[]);
        let config = ComparisonConfig::new(Algorithm::TABLE2[0]);
        let err = ComparisonRun::from_bytes(&empty, &config).err().unwrap();
        assert!(err.to_string().contains("no header section"), "{err}");
    }
}
