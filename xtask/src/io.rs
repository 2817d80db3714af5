//! Files: model reading (JSON pointers on errors) and atomic writes.

use std::path::Path;

use anyhow::{Context, Result};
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
    let read = |rel: &str| -> std::result::Result<String, String> {
        std::fs::read_to_string(base.join(rel)).map_err(|e| e.to_string())
    };
    let wrap = |e: hb_core::HbError| anyhow::anyhow!("model `{}`: {e}", path.display());
    let mut value: Value = serde_json::from_str(&text)
        .map_err(|_| wrap(hb_core::models::file::model_from_str(&text, &read).unwrap_err()))?;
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

/// Output files staged as temporary files in their folder and renamed into place together by
/// [`Staging::commit`]; dropped uncommitted, it removes its temporaries, so a failure part-way
/// leaves no partial output.
#[derive(Debug, Default)]
pub struct Staging {
    files: Vec<(std::path::PathBuf, std::path::PathBuf)>,
    committed: bool,
}

impl Staging {
    /// A temporary path next to `dest` for a writer that needs a path (PNG encoders).
    pub fn temp_for(&mut self, dest: &Path) -> Result<std::path::PathBuf> {
        let dir = dest
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = dest
            .file_name()
            .context("output path has no file name")?
            .to_string_lossy();
        let ext = dest
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        let tmp = dir.join(format!(".{name}.tmp{}{ext}", std::process::id()));
        self.files.push((tmp.clone(), dest.to_path_buf()));
        Ok(tmp)
    }

    /// Writes `bytes` to a temporary file for `dest`.
    pub fn write(&mut self, dest: &Path, bytes: &[u8]) -> Result<()> {
        let tmp = self.temp_for(dest)?;
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write `{}`", tmp.display()))
    }

    /// Renames every staged file into place.
    pub fn commit(mut self) -> Result<()> {
        for (tmp, dest) in &self.files {
            std::fs::rename(tmp, dest).with_context(|| {
                format!("cannot rename `{}` to `{}`", tmp.display(), dest.display())
            })?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            for (tmp, _) in &self.files {
                let _ = std::fs::remove_file(tmp);
            }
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
