//! Checkpoints of a [`BerteamSelector`]: network, optimiser state, replay buffer, settings and
//! (optionally) the caller's generator, in one self-checking byte string.
//!
//! Layout: magic `BERTEAM\x02` (format version 2), then three length-prefixed sections — a JSON header (settings,
//! buffer, generator), the network's burnpack record, the optimiser's record — and an FNV-1a
//! checksum of everything before it. A truncated or corrupted file, or one made for another
//! architecture, is refused with an error saying which.

use burn::module::Module;
use burn::optim::{AdamConfig, OptimizerRecord};
use burn::prelude::Device;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use serde::{Deserialize, Serialize};

use crate::berteam::{BerteamSelector, TrainConfig};
use crate::buffer::ReplayBuffer;
use crate::model::BerteamConfig;
use crate::selector::{SelectorError, SelectorRng};

/// Magic number and format version (2: the crate's own encoder layers and the optional LSTM
/// input; version-1 files are refused by the magic check).
const MAGIC: &[u8; 8] = b"BERTEAM\x02";

#[derive(Serialize, Deserialize)]
struct Header {
    config: BerteamConfig,
    train: TrainConfig,
    buffer: ReplayBuffer,
    rng: Option<SelectorRng>,
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn err(msg: impl Into<String>) -> SelectorError {
    SelectorError::Checkpoint(msg.into())
}

fn section(out: &mut Vec<u8>, bytes: &[u8]) {
    out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    out.extend_from_slice(bytes);
}

fn read_section<'a>(
    bytes: &'a [u8],
    at: &mut usize,
    what: &str,
) -> Result<&'a [u8], SelectorError> {
    let truncated = || err(format!("truncated in the {what} section"));
    let len_bytes = bytes.get(*at..*at + 8).ok_or_else(truncated)?;
    let len = u64::from_le_bytes(len_bytes.try_into().expect("8 bytes")) as usize;
    let body = bytes
        .get(*at + 8..(*at + 8).checked_add(len).ok_or_else(truncated)?)
        .ok_or_else(truncated)?;
    *at += 8 + len;
    Ok(body)
}

impl BerteamSelector {
    /// Serialises the whole selector, with the caller's generator if given.
    pub fn to_bytes(&self, rng: Option<&SelectorRng>) -> Result<Vec<u8>, SelectorError> {
        let header = Header {
            config: self.config().clone(),
            train: self.train_config().clone(),
            buffer: self.buffer().clone(),
            rng: rng.cloned(),
        };
        let header = serde_json::to_vec(&header).map_err(|e| err(e.to_string()))?;
        let model = self
            .network()
            .clone()
            .into_record()
            .into_bytes()
            .map_err(|e| err(e.to_string()))?;
        let optim = self
            .optimizer()
            .to_record()
            .into_bytes()
            .map_err(|e| err(e.to_string()))?;
        let mut out = MAGIC.to_vec();
        section(&mut out, &header);
        section(&mut out, &model);
        section(&mut out, &optim);
        let sum = fnv1a(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        Ok(out)
    }

    /// Restores a selector saved by [`to_bytes`](Self::to_bytes) onto `device`. With
    /// `expected`, a checkpoint of another architecture (other `N`, other `d_model`, …) is
    /// refused.
    pub fn from_bytes(
        bytes: &[u8],
        device: &Device,
        expected: Option<&BerteamConfig>,
    ) -> Result<(Self, Option<SelectorRng>), SelectorError> {
        if bytes.len() < MAGIC.len() + 8 || &bytes[..MAGIC.len()] != MAGIC {
            return Err(err(
                "not a BERTeam checkpoint of this version (bad magic number; files from before \
                 version 2 cannot be read)",
            ));
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        if fnv1a(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
            return Err(err("checksum mismatch: the file is truncated or corrupted"));
        }
        let mut at = MAGIC.len();
        let header: Header = serde_json::from_slice(read_section(body, &mut at, "header")?)
            .map_err(|e| err(format!("bad header: {e}")))?;
        if let Some(want) = expected {
            if *want != header.config {
                return Err(err(format!(
                    "architecture mismatch: the checkpoint has {} agents and d_model {}, expected {} agents and d_model {} \
                     (or another setting differs)",
                    header.config.num_agents, header.config.d_model, want.num_agents, want.d_model
                )));
            }
        }
        let model_bytes = read_section(body, &mut at, "network")?;
        let optim_bytes = read_section(body, &mut at, "optimiser")?;
        let mut sel = BerteamSelector::new(
            header.config,
            header.train,
            header.buffer.config().clone(),
            device,
            0,
        )?;
        let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(model_bytes.to_vec()))
            .map_err(|e| err(e.to_string()))?;
        let model = sel
            .network()
            .clone()
            .try_load_record(record)
            .map_err(|e| err(format!("the network does not match its settings: {e}")))?;
        let optim_record = OptimizerRecord::from_bytes(Bytes::from_bytes_vec(optim_bytes.to_vec()))
            .map_err(|e| err(e.to_string()))?;
        // burn's optimiser loader has no fallible variant and panics on a malformed record (a
        // file damaged behind a recomputed checksum: the fuzz tests make them); the panic is
        // turned into an error here.
        let optim = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            AdamConfig::new()
                .with_epsilon(1e-8)
                .init()
                .load_record(optim_record)
        }))
        .map_err(|_| err("the optimiser state is malformed"))?;
        sel.restore(model, optim, header.buffer);
        Ok((sel, header.rng))
    }
}
