//! The one checkpointed loop of every long command (`fixed`, `coevolve`, `compare`,
//! `train-ppo`): a locked run folder, `--resume`, atomic checkpoints on a cadence and at the
//! end, and a progress bar.
//!
//! A checkpoint is written only between steps, atomically (a killed process leaves the last
//! one intact), and each run's `from_bytes` refuses other settings; so a run killed at any
//! moment and resumed ends in the same state as one never interrupted.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use berteam_io::{lock_folder, write_atomic};
use indicatif::ProgressBar;

use crate::tournament::progress;

/// The checkpoint's name in a run folder.
pub const CHECKPOINT: &str = "checkpoint.bin";

/// A run folder, locked for as long as this value lives (one process per folder).
pub struct RunFolder {
    dir: PathBuf,
    _lock: File,
}

impl RunFolder {
    /// Creates `dir` if needed, claims it for `command` ([`claim`]) and locks it; a folder
    /// another run holds is refused.
    pub fn lock(dir: &Path, command: &str) -> Result<Self> {
        // Claimed first, so that a refused folder gets no lock file.
        claim(dir, command)?;
        Ok(Self {
            _lock: lock_folder(dir)?,
            dir: dir.to_path_buf(),
        })
    }

    /// A file of the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The checkpoint's path.
    pub fn checkpoint(&self) -> PathBuf {
        self.file(CHECKPOINT)
    }

    /// The checkpoint to continue from, if any: `--resume` with a checkpoint continues it;
    /// `--resume` without one (a run killed before its first checkpoint, or a new folder)
    /// starts the run and says so; without `--resume` a folder that holds a checkpoint is
    /// refused rather than overwritten.
    pub fn resume_from(&self, resume: bool) -> Result<Option<Vec<u8>>> {
        let ckpt = self.checkpoint();
        match (resume, ckpt.exists()) {
            (true, true) => self.read_checkpoint().map(Some),
            (true, false) => {
                eprintln!(
                    "--resume: nothing to resume yet ({} does not exist): starting the run",
                    ckpt.display()
                );
                Ok(None)
            }
            (false, true) => bail!(
                "{} already holds a run: pass --resume to continue it, or another --out (or \
                 delete the folder) to start afresh",
                ckpt.display()
            ),
            (false, false) => Ok(None),
        }
    }

    /// The checkpoint's bytes.
    pub fn read_checkpoint(&self) -> Result<Vec<u8>> {
        read_checkpoint(&self.dir)
    }

    /// Writes `name` atomically.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        let path = self.file(name);
        write_atomic(&path, bytes).with_context(|| format!("cannot write {}", path.display()))
    }
}

/// The file naming the command whose outputs a folder holds.
const COMMAND_FILE: &str = ".berteam-command";

/// The checkpoints' format tags (the first 7 bytes of each run's checkpoint) by command, to
/// recognise folders written before [`COMMAND_FILE`] existed.
const CHECKPOINT_TAGS: [(&[u8; 7], &str); 4] = [
    (b"BTFIXED", "fixed"),
    (b"BTCOEVO", "coevolve"),
    (b"BTCOMPA", "compare"),
    (b"BTPPOTR", "train-ppo"),
];

/// The command whose outputs `dir` holds, if any: its [`COMMAND_FILE`], else its
/// checkpoint's format tag, else `compare` for a folder of `seed-*` folders of runs.
fn folder_command(dir: &Path) -> Result<Option<String>> {
    let named = dir.join(COMMAND_FILE);
    if named.exists() {
        let text = berteam_io::read_text(&named)?;
        return Ok(Some(text.trim().to_string()));
    }
    let mut head = [0u8; 7];
    let tagged = File::open(dir.join(CHECKPOINT))
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok();
    if let Some((_, command)) = CHECKPOINT_TAGS
        .iter()
        .find(|(tag, _)| tagged && **tag == head)
    {
        return Ok(Some(command.to_string()));
    }
    // `compare`'s layout: `seed-<s>/<algorithm>/checkpoint.bin`.
    let runs_below = |d: &Path| {
        std::fs::read_dir(d).is_ok_and(|entries| {
            entries
                .flatten()
                .any(|e| e.path().join(CHECKPOINT).is_file())
        })
    };
    let compare = std::fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with("seed-") && runs_below(&e.path()))
    });
    Ok(compare.then(|| "compare".to_string()))
}

/// Claims `dir` (created if needed) for the outputs of `berteam command`: a folder holding
/// another command's outputs is refused rather than written over.
pub fn claim(dir: &Path, command: &str) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create folder {}", dir.display()))?;
    match folder_command(dir)? {
        Some(other) if other != command => bail!(
            "{} holds the outputs of `berteam {other}`; `berteam {command}` will not write into \
             it: choose another --out",
            dir.display()
        ),
        Some(_) => Ok(()),
        None => write_atomic(&dir.join(COMMAND_FILE), format!("{command}\n").as_bytes())
            .with_context(|| format!("cannot write {}", dir.join(COMMAND_FILE).display())),
    }
}

/// The bytes of the checkpoint in `dir`, without locking it (to read a finished run).
pub fn read_checkpoint(dir: &Path) -> Result<Vec<u8>> {
    let ckpt = dir.join(CHECKPOINT);
    Ok(berteam_io::read_file(&ckpt)?)
}

/// A JSON output of an earlier run (`what` names the kind, for the error).
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text = berteam_io::read_text(path)?;
    serde_json::from_str(&text).with_context(|| format!("{}: not {what}", path.display()))
}

/// A long run the driver steps and checkpoints.
pub trait Steps {
    /// Steps done and in all, in the progress bar's unit.
    fn progress(&self) -> (u64, u64);
    /// Whether every step has run.
    fn finished(&self) -> bool;
    /// One step. Returns whether a checkpoint may follow it (a run may prefer some
    /// boundaries, e.g. after an update).
    fn step(&mut self) -> Result<bool>;
    /// Writes the checkpoint and the files kept beside it (e.g. `history.json`).
    fn save(&self, folder: &RunFolder) -> Result<()>;
}

/// [`Steps`] for a library run stepped by generations that keeps `history.json` beside its
/// checkpoint (a coevolution or comparison run): one definition for both.
macro_rules! generation_steps {
    ($run:ty) => {
        /// A generation a step; the checkpoint keeps `history.json` beside it.
        impl $crate::driver::Steps for $run {
            fn progress(&self) -> (u64, u64) {
                (self.generation() as u64, self.config().generations as u64)
            }

            fn finished(&self) -> bool {
                <$run>::finished(self)
            }

            fn step(&mut self) -> anyhow::Result<bool> {
                self.step_generation(&|| {})?;
                Ok(true)
            }

            fn save(&self, folder: &$crate::driver::RunFolder) -> anyhow::Result<()> {
                folder.write($crate::driver::CHECKPOINT, &self.to_bytes()?)?;
                let history = serde_json::to_string(self.history())?;
                folder.write("history.json", history.as_bytes())
            }
        }
    };
}
pub(crate) use generation_steps;

/// How often the driver checkpoints, besides at the end.
#[derive(Debug, Clone, Copy)]
pub enum Cadence {
    /// After every `n`-th step of this process.
    Steps(usize),
    /// After the first step allowing it once this long has passed since the last.
    Every(Duration),
}

/// Steps `run` to its end under a progress bar labelled `unit`, checkpointing on `cadence`
/// and at the end; `report(run, bar)` runs after every step (for progress lines).
pub fn drive<R: Steps>(
    run: &mut R,
    folder: &RunFolder,
    cadence: Cadence,
    unit: &str,
    mut report: impl FnMut(&R, &ProgressBar),
) -> Result<()> {
    let (done, total) = run.progress();
    let bar = progress(total, unit);
    bar.set_position(done);
    let (mut steps, mut last) = (0usize, Instant::now());
    while !run.finished() {
        let may_save = run.step()?;
        steps += 1;
        bar.set_position(run.progress().0);
        let due = match cadence {
            Cadence::Steps(n) => steps.is_multiple_of(n),
            Cadence::Every(d) => last.elapsed() >= d,
        };
        if may_save && due && !run.finished() {
            run.save(folder)?;
            last = Instant::now();
        }
        report(run, &bar);
    }
    bar.finish_and_clear();
    run.save(folder)
}

/// Prints a line above the progress bar (or plainly when the bar is hidden, e.g. not a
/// terminal).
pub fn println(bar: &ProgressBar, line: String) {
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}
