//! How every long command treats `--resume` and an output folder that already holds a run.

use std::path::Path;

use anyhow::{bail, Context, Result};

/// Whether the run continues from `ckpt`: `--resume` with a checkpoint continues it;
/// `--resume` without one (a run killed before its first checkpoint, or a new folder) starts
/// the run and says so; without `--resume` a folder that holds a checkpoint is refused rather
/// than overwritten.
pub fn from_checkpoint(ckpt: &Path, resume: bool) -> Result<bool> {
    match (resume, ckpt.exists()) {
        (true, true) => Ok(true),
        (true, false) => {
            eprintln!(
                "--resume: nothing to resume yet ({} does not exist): starting the run",
                ckpt.display()
            );
            Ok(false)
        }
        (false, true) => bail!(
            "{} already holds a run: pass --resume to continue it, or another --out (or delete \
             the folder) to start afresh",
            ckpt.display()
        ),
        (false, false) => Ok(false),
    }
}

/// The checkpoint's bytes.
pub fn read(ckpt: &Path) -> Result<Vec<u8>> {
    std::fs::read(ckpt).with_context(|| format!("--resume: cannot read {}", ckpt.display()))
}
