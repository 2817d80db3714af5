//! Files: model reading (JSON pointers on errors) and atomic writes.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use hb_core::models::file::{inline_files, model_from_value};

pub use crate::jobs::model::Loaded;
use serde_json::Value;

/// The default model file, relative to the workspace root.
pub const DEFAULT_CONFIG: &str = "data/bearing.json";

/// Reads and validates a model file (`hbcont.model`) or a six-field bearing file.
///
/// # Errors
/// Unreadable file, malformed JSON (with line and column), or any model error, naming the
/// JSON pointer of the field and what is allowed.
pub fn read_model(path: &Path) -> Result<Loaded> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read config `{}`", path.display()))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    model_from_text(&text, &base, &path.display().to_string())
}

/// A model from the text of a model file, its Matrix Market files read relative to `base`;
/// errors name the model as `label` (the file's path, or what the text came from).
///
/// # Errors
/// Malformed JSON (with line and column), an unreadable Matrix Market file, or any model
/// error, naming the JSON pointer of the field and what is allowed.
pub fn model_from_text(text: &str, base: &Path, label: &str) -> Result<Loaded> {
    let read = |rel: &str| -> std::result::Result<String, String> {
        std::fs::read_to_string(base.join(rel)).map_err(|e| e.to_string())
    };
    let wrap = |e: hb_core::HbError| anyhow::anyhow!("model `{label}`: {e}");
    let mut value: Value = serde_json::from_str(text)
        .map_err(|_| wrap(hb_core::models::file::model_from_str(text, &read).unwrap_err()))?;
    inline_files(&mut value, &read).map_err(wrap)?;
    let model = model_from_value(&value, &read).map_err(wrap)?;
    Ok(Loaded { model, value })
}

/// Serialises `value` as pretty JSON with a trailing newline; fails on a non-finite number.
///
/// # Errors
/// When a number is not finite.
pub fn to_json<T: serde::Serialize>(value: &T) -> Result<Vec<u8>> {
    let mut v = serde_json::to_vec_pretty(value).context("serialising output")?;
    v.push(b'\n');
    Ok(v)
}

/// Replaces the single file `path` by `bytes` in one step (a temporary file beside it, renamed
/// over it), for files that live in a folder of their own kind (the schema files).
///
/// # Errors
/// When the temporary cannot be written or renamed.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path.file_name().context("path has no file name")?;
    let tmp = path.with_file_name(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write `{}`", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot rename `{}` to `{}`", tmp.display(), path.display())
    })
}

/// An output folder written as one unit. [`Staging::claim`] takes the folder for this run
/// before any computation: it checks that the path can be a folder, takes an exclusive lock
/// beside it (`.<name>.lock`, released by the system when the process ends, however it ends),
/// removes what killed runs left there (`.<name>.staging-*`), and creates the staging folder
/// `.<name>.staging-<pid>` beside the target. Every file goes into the staging folder;
/// [`Staging::commit`] swaps it with the target in one `renameat2(RENAME_EXCHANGE)` (Linux), so
/// a reader sees the old folder or the new one, never a mix and never a stale file, and then
/// removes the old one. Dropped uncommitted, it removes the staging folder.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    staging: PathBuf,
    _lock: std::fs::File,
    committed: bool,
}

/// Where a fault-injection test asks the process to die (`HBCONT_FAULT_AT`): `staged` (every
/// file written, before the swap), `swapped` (after the swap, before the old folder is
/// removed).
fn fault(step: &str) {
    if std::env::var("HBCONT_FAULT_AT").is_ok_and(|s| s == step) {
        std::process::abort();
    }
}

impl Staging {
    /// Claims the output folder `target` for this run (see [`Staging`]).
    ///
    /// # Errors
    /// When `target` exists and is not a folder, its parent cannot be created, or another run
    /// holds the folder.
    pub fn claim(target: &Path) -> Result<Self> {
        if target.exists() && !target.is_dir() {
            bail!(
                "output folder `{}` exists and is not a folder",
                target.display()
            );
        }
        let name = target
            .file_name()
            .with_context(|| format!("output folder `{}` has no name", target.display()))?
            .to_string_lossy()
            .into_owned();
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_path_buf();
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("cannot create output folder `{}`", target.display()))?;
        let lock_path = parent.join(format!(".{name}.lock"));
        let lock = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .with_context(|| format!("cannot open lock `{}`", lock_path.display()))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => bail!(
                "output folder `{}` is being written by another run (lock `{}` held): wait for it or choose another --out",
                target.display(),
                lock_path.display()
            ),
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("cannot lock `{}`", lock_path.display()))
            }
        }
        // Holding the lock, nothing else writes here: what a killed run left can go.
        let prefix = format!(".{name}.staging-");
        for e in std::fs::read_dir(&parent)
            .with_context(|| format!("cannot read folder `{}`", parent.display()))?
        {
            let e = e?;
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                log::info!("removing `{}`, left by a killed run", e.path().display());
                std::fs::remove_dir_all(e.path())
                    .with_context(|| format!("cannot remove `{}`", e.path().display()))?;
            }
        }
        if target.is_dir() {
            check_ours(target)?;
        }
        let staging = parent.join(format!("{prefix}{}", std::process::id()));
        std::fs::create_dir(&staging)
            .with_context(|| format!("cannot create `{}`", staging.display()))?;
        std::fs::write(staging.join(MARKER), MARKER_TEXT)
            .with_context(|| format!("cannot write `{}`", staging.display()))?;
        Ok(Self {
            target: target.to_path_buf(),
            staging,
            _lock: lock,
            committed: false,
        })
    }

    /// The target folder.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Where the file `dest` (in the target folder) is written until the commit, for a writer
    /// that needs a path (PNG encoders).
    pub fn temp_for(&self, dest: &Path) -> Result<PathBuf> {
        let name = dest.file_name().context("output path has no file name")?;
        Ok(self.staging.join(name))
    }

    /// Writes `bytes` as the file `dest` of the target folder (into the staging folder).
    pub fn write(&self, dest: &Path, bytes: &[u8]) -> Result<()> {
        let tmp = self.temp_for(dest)?;
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write `{}`", tmp.display()))
    }

    /// Puts the staged folder in place of the target in one step, then removes the old one.
    pub fn commit(mut self) -> Result<()> {
        fault("staged");
        if self.target.exists() {
            swap(&self.staging, &self.target).with_context(|| {
                format!(
                    "cannot swap `{}` into `{}`",
                    self.staging.display(),
                    self.target.display()
                )
            })?;
            fault("swapped");
            // The staging path now holds the old folder.
            std::fs::remove_dir_all(&self.staging)
                .with_context(|| format!("cannot remove `{}`", self.staging.display()))?;
        } else {
            std::fs::rename(&self.staging, &self.target).with_context(|| {
                format!(
                    "cannot rename `{}` to `{}`",
                    self.staging.display(),
                    self.target.display()
                )
            })?;
        }
        self.committed = true;
        Ok(())
    }
}

/// The file that marks a folder as written by hbcont (so that a later run may replace it).
pub const MARKER: &str = ".hbcont-output";
const MARKER_TEXT: &str =
    "This folder is written by hbcont and replaced as a whole by the next run into it.\n";

/// A folder may be replaced when hbcont wrote it (its marker), when it is empty, or when it
/// holds only what earlier versions wrote (JSON, SVG and PNG files, their hidden temporaries);
/// anything else means a user's folder, which is never replaced.
fn check_ours(target: &Path) -> Result<()> {
    if target.join(MARKER).is_file() {
        return Ok(());
    }
    for e in std::fs::read_dir(target)
        .with_context(|| format!("cannot read folder `{}`", target.display()))?
    {
        let p = e?.path();
        let ours = p.is_file()
            && p.extension()
                .is_some_and(|x| x == "json" || x == "svg" || x == "png");
        if !ours {
            bail!(
                "output folder `{}` holds `{}`, which hbcont did not write; the folder is replaced as a whole, so choose a new or empty one",
                target.display(),
                p.file_name().unwrap_or_default().to_string_lossy()
            );
        }
    }
    Ok(())
}

/// Exchanges two folders atomically (Linux `renameat2(RENAME_EXCHANGE)`). Where the file
/// system refuses it, the target is moved onto the staging path's place first, leaving a moment
/// with no target (never a mixed one).
fn swap(staging: &Path, target: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{renameat_with, RenameFlags, CWD};
        match renameat_with(CWD, staging, CWD, target, RenameFlags::EXCHANGE) {
            Ok(()) => return Ok(()),
            Err(e) => log::info!("RENAME_EXCHANGE refused ({e}); swapping in two renames"),
        }
    }
    let aside = staging.with_extension("old");
    std::fs::rename(target, &aside)?;
    std::fs::rename(staging, target)?;
    std::fs::rename(&aside, staging)
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// The memory this machine has available for a job (bytes): `MemAvailable` of /proc/meminfo,
/// or 4 GiB where that cannot be read.
pub fn available_memory() -> f64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map(|kb| kb * 1024.0)
        .unwrap_or(4.0 * 1024.0 * 1024.0 * 1024.0)
}
