//! Files: configuration reading (with line and column on errors) and atomic writes.

use std::path::Path;

use anyhow::{Context, Result};
use hb_core::models::{Bearing, BearingParams};

/// The bearing configuration's fields and their allowed ranges.
const FIELDS: [(&str, &str); 6] = [
    ("balls", "an integer from 1 to 1000"),
    ("clearance", "a finite number > 0 (m)"),
    ("contact_stiffness", "a finite number > 0 (N/m^1.5)"),
    ("mass", "a finite number > 0 (kg)"),
    ("load", "a finite number > 0 (N)"),
    ("damping", "a finite number > 0 (N s/m)"),
];

/// The default model file, relative to the workspace root.
pub const DEFAULT_CONFIG: &str = "data/bearing.json";

/// Reads and validates a bearing configuration.
///
/// # Errors
/// Unreadable file, malformed JSON (with line and column), a missing or unknown field, or a
/// value out of range (naming the field and the range).
pub fn read_bearing(path: &Path) -> Result<Bearing> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read config `{}`", path.display()))?;
    let params: BearingParams = serde_json::from_str(&text).map_err(|e| {
        // serde names missing and unknown fields itself; for a bad value (NaN, Infinity, 1e999,
        // a string) it gives only line and column, so name the field found on that line.
        let line = text
            .lines()
            .nth(e.line().saturating_sub(1))
            .unwrap_or("")
            .trim();
        let field = line
            .strip_prefix('"')
            .and_then(|l| l.split('"').next())
            .filter(|f| FIELDS.iter().any(|(n, _)| n == f));
        match field {
            Some(f) => {
                let allowed = FIELDS
                    .iter()
                    .find(|(n, _)| *n == f)
                    .map(|(_, a)| *a)
                    .unwrap_or("");
                anyhow::anyhow!(
                    "config `{}`: invalid value of field `{f}` ({e}; `{line}`): must be {allowed}",
                    path.display()
                )
            }
            None => anyhow::anyhow!("config `{}`: {e}", path.display()),
        }
    })?;
    Bearing::new(params).with_context(|| format!("config `{}`", path.display()))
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
