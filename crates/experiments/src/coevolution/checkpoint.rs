//! Checkpoints of a coevolution run, written at generation boundaries: the settings and
//! bookkeeping (JSON), every learner (weights, optimiser moments, rollout or replay buffer,
//! generator) and
//! BERTeam (network, optimiser, buffer), in one [`berteam_io::frame`].

use berteam_arena::CaptainElo;
use berteam_dqn::DqnAgent;
use berteam_io::{fnv1a, frame, unframe};
use berteam_ppo::PpoAgent;
use berteam_selector::BerteamSelector;
use burn::prelude::Device;
use serde::{Deserialize, Serialize};

use super::config::CoevolutionConfig;
use super::run::{CoevolutionRun, History, SlotInfo};
use super::CoevolutionError;
use crate::member::{Member, MemberError};

const MAGIC: &[u8; 8] = b"BTCOEVO\x01";

#[derive(Serialize, Deserialize)]
struct Header {
    config: CoevolutionConfig,
    slots: Vec<SlotInfo>,
    elo: CaptainElo,
    generation: usize,
    history: History,
}

/// A checkpoint's sections and its header (the first section), or why they are not one.
fn read_header(bytes: &[u8]) -> Result<(Vec<&[u8]>, Header), CoevolutionError> {
    let sections =
        unframe(MAGIC, bytes).map_err(|e| bad(format!("coevolution checkpoint: {e}")))?;
    let first = sections.first().ok_or_else(|| bad("no header section"))?;
    let header = serde_json::from_slice(first).map_err(|e| bad(format!("bad header: {e}")))?;
    Ok((sections, header))
}

fn bad(m: impl Into<String>) -> CoevolutionError {
    CoevolutionError::Checkpoint(m.into())
}

impl CoevolutionRun {
    /// The whole run as bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CoevolutionError> {
        let header = Header {
            config: self.config.clone(),
            slots: self.slots.clone(),
            elo: self.elo.clone(),
            generation: self.generation,
            history: self.history.clone(),
        };
        let header = serde_json::to_vec(&header).map_err(|e| bad(e.to_string()))?;
        let agents: Vec<Vec<u8>> = self.members.iter().map(Member::to_bytes).collect();
        let selector = self.selector.to_bytes(None)?;
        let rater = self.rater.as_ref().map(|r| r.to_bytes(None)).transpose()?;
        let mut sections: Vec<&[u8]> = vec![&header];
        sections.extend(agents.iter().map(Vec::as_slice));
        sections.push(&selector);
        sections.extend(rater.as_deref());
        Ok(frame(MAGIC, &sections))
    }

    /// A digest of everything the run holds except wall-clock timings (agents, ratings,
    /// bookkeeping, history; BERTeam's buffer and its exact team distribution, which its
    /// weights determine; the checkpoint bytes themselves carry burn's per-process parameter
    /// ids): two runs with equal digests are in the same state.
    pub fn state_digest(&self) -> Result<String, CoevolutionError> {
        let mut timeless = self.history.clone();
        timeless
            .generations
            .iter_mut()
            .for_each(|g| g.seconds = [0.0; 3]);
        // The clone, entropy and partner logs are derived from the state (they came after the
        // digest was defined), but for the partners when breeding protects them: then they
        // are state.
        timeless.clones.clear();
        timeless.policy_entropy.clear();
        if self.config.protect_probed_partners == 0 {
            timeless.partners.clear();
        }
        let header = Header {
            config: self.config.clone(),
            slots: self.slots.clone(),
            elo: self.elo.clone(),
            generation: self.generation,
            history: timeless,
        };
        let mut bytes = serde_json::to_vec(&header).map_err(|e| bad(e.to_string()))?;
        for m in &self.members {
            bytes.extend_from_slice(&m.to_bytes());
        }
        let k = self.config.game.team_size;
        for selector in std::iter::once(&self.selector).chain(&self.rater) {
            for p in selector.exact_distribution(k, None, None)?.probs {
                bytes.extend_from_slice(&p.to_le_bytes());
            }
            bytes.extend(serde_json::to_vec(selector.buffer()).map_err(|e| bad(e.to_string()))?);
        }
        Ok(format!("{:016x}", fnv1a(&bytes)))
    }

    /// The settings a checkpoint was made with (what `--analyze-only` analyses it with).
    pub fn saved_config(bytes: &[u8]) -> Result<CoevolutionConfig, CoevolutionError> {
        Ok(read_header(bytes)?.1.config)
    }

    /// Restores a run. `config` is what the caller asks for now: it must equal the saved one
    /// except for `generations` (which may grow to extend the run) and the cadence of the
    /// snapshots and probes (which do not touch the training, unless the probes' partners are
    /// protected: then `probe_every` is part of the training and must stay).
    pub fn from_bytes(bytes: &[u8], config: &CoevolutionConfig) -> Result<Self, CoevolutionError> {
        let (sections, header) = read_header(bytes)?;
        if !header.config.trains_as(config) {
            return Err(bad(
                "the checkpoint was made with other settings (only --generations, \
                 --snapshot-every, --probe-every and --probe-teams may change on --resume, \
                 and --probe-every not with --protect-probed-partners)",
            ));
        }
        if config.generations < header.generation {
            return Err(bad(format!(
                "the checkpoint has already run {} generations",
                header.generation
            )));
        }
        let n = config.population();
        let raters = usize::from(config.has_rater());
        if sections.len() != n + 2 + raters
            || header.slots.len() != n
            || header.elo.ratings.len() != n
        {
            return Err(bad(
                "the checkpoint's population does not match its settings",
            ));
        }
        let mut members = Vec::with_capacity(n);
        for (i, bytes) in sections[1..=n].iter().enumerate() {
            members.push(if i < config.ppo_agents {
                let agent = PpoAgent::from_bytes(bytes)?;
                if *agent.config() != config.ppo_config(i) {
                    return Err(bad(format!("agent {i} has other PPO settings")));
                }
                Member::Ppo(Box::new(agent))
            } else if i < config.learners() {
                let agent = DqnAgent::from_bytes(bytes).map_err(MemberError::from)?;
                if *agent.config() != config.dqn_config() {
                    return Err(bad(format!("agent {i} has other DQN settings")));
                }
                Member::Dqn(Box::new(agent))
            } else {
                Member::Fixed(config.fixed[i - config.learners()])
            });
        }
        let selector_at = |i: usize| {
            BerteamSelector::from_bytes(sections[i], &Device::flex(), Some(&config.model))
                .map(|(s, _)| s)
        };
        let selector = selector_at(n + 1)?;
        let rater = (raters == 1).then(|| selector_at(n + 2)).transpose()?;
        Ok(Self {
            config: config.clone(),
            members,
            slots: header.slots,
            elo: header.elo,
            selector,
            rater,
            generation: header.generation,
            history: header.history,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_well_framed_checkpoint_without_sections_is_refused_not_a_panic() {
        let empty = frame(MAGIC, &[]);
        let err = CoevolutionRun::saved_config(&empty).unwrap_err();
        assert!(err.to_string().contains("no header section"), "{err}");
        let config = CoevolutionConfig::default();
        let err = CoevolutionRun::from_bytes(&empty, &config).err().unwrap();
        assert!(err.to_string().contains("no header section"), "{err}");
    }
}
