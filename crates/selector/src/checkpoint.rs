//! Checkpoints of a [`BerteamSelector`]: network, optimiser state, replay buffer, settings and
//! (optionally) the caller's generator, in one self-checking byte string.
//!
//! Layout: magic `BERTEAM\x03` (format version 3), then three length-prefixed sections — a
//! JSON header (settings, buffer, generator), the network's burnpack record, the optimiser's
//! state (burn's record, or the native kernels' Adam moments, by the settings' backend) — and
//! an FNV-1a checksum of everything before it. A truncated or corrupted file, or one made for another
//! architecture, is refused with an error saying which.

use burn::module::Module;
use burn::optim::{AdamConfig, ModuleOptimizer, OptimizerRecord};
use burn::prelude::Device;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use serde::{Deserialize, Serialize};

use crate::berteam::{BerteamSelector, TrainConfig};
use crate::buffer::ReplayBuffer;
use crate::model::BerteamConfig;
use crate::native::adam::Adam;
use crate::selector::{SelectorError, SelectorRng};

/// Magic number and format version (3: the native kernels' optimiser state; 2: the crate's
/// own encoder layers and the optional LSTM input). Older files are refused by the magic
/// check.
const MAGIC: &[u8; 8] = b"BERTEAM\x03";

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

/// burn's optimiser from its record's bytes.
fn burn_optimizer(bytes: &[u8]) -> Result<ModuleOptimizer, SelectorError> {
    let record = OptimizerRecord::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| err(e.to_string()))?;
    // burn's optimiser loader has no fallible variant and panics on a malformed record (a
    // file damaged behind a recomputed checksum: the fuzz tests make them); the panic is
    // turned into an error here.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        AdamConfig::new()
            .with_epsilon(1e-8)
            .init()
            .load_record(record)
    }))
    .map_err(|_| err("the optimiser state is malformed"))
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
            .into_record()
            .into_bytes()
            .map_err(|e| err(e.to_string()))?;
        let optim = match self.optimizer() {
            Ok(burn) => burn
                .to_record()
                .into_bytes()
                .map_err(|e| err(e.to_string()))?
                .to_vec(),
            Err(native) => native.to_bytes(),
        };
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
                "not a BERTeam checkpoint of this version (bad magic number; files of format \
                 versions 1 and 2, written before the native kernels, cannot be read)",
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
        let optim = if sel.train_config().uses_native(sel.config()) {
            Err(Adam::from_bytes(optim_bytes).map_err(err)?)
        } else {
            Ok(burn_optimizer(optim_bytes)?)
        };
        sel.restore(model, optim, header.buffer)?;
        Ok((sel, header.rng))
    }
}
