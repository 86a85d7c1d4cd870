//! Checkpoints of a [`BerteamSelector`]: network, optimiser state, replay buffer, settings and
//! (optionally) the caller's generator, in one self-checking byte string.
//!
//! Layout: a [`berteam_io::frame`] (the container of every berteam checkpoint) with magic
//! `BERTEAM\x04` (format version 4) and three sections — a JSON header (settings, buffer,
//! generator), the network's burnpack record, the optimiser's state (burn's record, or the
//! native kernels' Adam moments, by the settings' backend). A truncated or corrupted file, one
//! of an older format, or one made for another architecture, is refused with an error saying
//! which.

use berteam_io::{frame, unframe};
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

/// Magic number and format version (4: the shared frame; 3: the native kernels' optimiser
/// state in the crate's own frame; 2: the crate's own encoder layers and the optional LSTM
/// input). Other versions are refused with their version named (by `unframe`).
const MAGIC: &[u8; 8] = b"BERTEAM\x04";

#[derive(Serialize, Deserialize)]
struct Header {
    config: BerteamConfig,
    train: TrainConfig,
    buffer: ReplayBuffer,
    rng: Option<SelectorRng>,
}

fn err(msg: impl Into<String>) -> SelectorError {
    SelectorError::Checkpoint(msg.into())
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
        Ok(frame(MAGIC, &[&header, &model, &optim]))
    }

    /// Restores a selector saved by [`to_bytes`](Self::to_bytes) onto `device`. With
    /// `expected`, a checkpoint of another architecture (other `N`, other `d_model`, …) is
    /// refused.
    pub fn from_bytes(
        bytes: &[u8],
        device: &Device,
        expected: Option<&BerteamConfig>,
    ) -> Result<(Self, Option<SelectorRng>), SelectorError> {
        let sections =
            unframe(MAGIC, bytes).map_err(|e| err(format!("BERTeam checkpoint: {e}")))?;
        let [header, model_bytes, optim_bytes] = sections[..] else {
            return Err(err(format!(
                "BERTeam checkpoint: {} sections, expected 3",
                sections.len()
            )));
        };
        let header: Header =
            serde_json::from_slice(header).map_err(|e| err(format!("bad header: {e}")))?;
        if let Some(want) = expected {
            if *want != header.config {
                return Err(err(format!(
                    "architecture mismatch: the checkpoint has {} agents and d_model {}, expected {} agents and d_model {} \
                     (or another setting differs)",
                    header.config.num_agents, header.config.d_model, want.num_agents, want.d_model
                )));
            }
        }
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
