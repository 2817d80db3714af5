//! Files: configuration reading (with line and column on errors) and atomic writes.

use std::path::Path;

use anyhow::{Context, Result};
use hb_core::models::{Bearing, BearingParams};

/// The default model file, relative to the workspace root.
pub const DEFAULT_CONFIG: &str = "data/bearing.json";

/// Reads and validates a bearing configuration.
///
/// # Errors
/// Unreadable file, malformed JSON (with line and column), a missing or unknown field, or a
/// value out of range (naming the field and the range).
pub fn read_bearing(path: &Path) -> Result<Bearing> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read config `{}`", path.display()))?;
    let params: BearingParams = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("config `{}`: {e}", path.display()))?;
    Bearing::new(params).with_context(|| format!("config `{}`", path.display()))
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename.
///
/// # Errors
/// When the folder cannot be written.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().context("output path has no file name")?.to_string_lossy();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write `{}`", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        anyhow::anyhow!("cannot rename `{}` to `{}`: {e}", tmp.display(), path.display())
    })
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
