//! Files: model reading (JSON pointers on errors) and atomic writes.

use std::path::Path;

use anyhow::{Context, Result};
use cont::branches::Rebuild;
use hb_core::models::file::{inline_files, model_from_value};
use hb_core::models::Model;
use serde_json::Value;

/// The default model file, relative to the workspace root.
pub const DEFAULT_CONFIG: &str = "data/bearing.json";

/// A model read from its file, with the parsed file (Matrix Market inlined) for rebuilding it
/// at other parameter values.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The model.
    pub model: Model,
    /// The file's JSON, Matrix Market files inlined as triplets.
    pub value: Value,
}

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

/// How the period-1 discretisation of a model was chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DiscretisationChoice {
    /// The preset's values (the published one, or the bearing's committed convergence study,
    /// which holds for every model with a ball bearing).
    Preset(hb_core::Discretisation),
    /// Chosen from the a-posteriori error estimate of a model nobody has studied.
    Auto {
        /// The choice.
        discretisation: hb_core::Discretisation,
        /// The target of the relative error.
        target: f64,
        /// Whether the target was met within the limits.
        met: bool,
    },
}

impl DiscretisationChoice {
    /// For a chosen discretisation whose sampling error estimate exceeds the target somewhere
    /// in the diagram (a contact that starts part-way): the same harmonics with twice the
    /// samples, within the limits; `None` when the target is met everywhere or the
    /// discretisation is a preset's. At the limits the same discretisation comes back, marked
    /// `met: false`.
    pub fn refined(&self, d: &cont::branches::Diagram, model: Option<&Model>) -> Option<Self> {
        let Self::Auto {
            discretisation: disc,
            target,
            ..
        } = *self
        else {
            return None;
        };
        let limits = hb_core::preset::AutoDiscretisation::default();
        let mut sampled = 0.0_f64;
        // The period-1 point whose upper half of the harmonics is largest: where the
        // truncation matters most.
        let (mut tail, mut worst) = (0.0_f64, None);
        for b in &d.branches {
            for p in &b.branch.points {
                let scale = p.point.u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                if let (Some(e), true) = (&p.error, scale > 0.0) {
                    sampled = sampled.max(e.absolute / scale);
                }
                let lay = p.orbit.layout;
                if b.branch.period == 1 && scale > 0.0 {
                    let mut top = 0.0_f64;
                    for dof in 0..lay.ndof {
                        for k in lay.harmonics / 2 + 1..=lay.harmonics {
                            top = top
                                .max(p.point.u[lay.cos(dof, k)].hypot(p.point.u[lay.sin(dof, k)]));
                        }
                    }
                    if top / scale > tail {
                        (tail, worst) = (top / scale, Some(p));
                    }
                }
            }
        }
        // The harmonics, at that point (continuation in Omega only: the model there is known).
        let truncated = match (model, worst) {
            (Some(m), Some(p)) if 2 * disc.harmonics <= limits.max_harmonics => {
                hb_core::preset::AutoDiscretisation::truncation(m, disc, p.omega(), &p.point.u)
                    .map(|(t, _)| t > target)
                    .unwrap_or(false)
            }
            _ => false,
        };
        if sampled <= target && !truncated {
            return None;
        }
        let finer = if truncated {
            hb_core::Discretisation {
                harmonics: 2 * disc.harmonics,
                samples: disc.samples.max(16 * disc.harmonics),
            }
        } else if 2 * disc.samples <= limits.max_samples {
            hb_core::Discretisation {
                harmonics: disc.harmonics,
                samples: 2 * disc.samples,
            }
        } else {
            disc
        };
        Some(Self::Auto {
            discretisation: finer,
            target,
            met: finer != disc,
        })
    }

    /// The period-1 discretisation.
    pub fn period1(&self) -> hb_core::Discretisation {
        match *self {
            Self::Preset(d)
            | Self::Auto {
                discretisation: d, ..
            } => d,
        }
    }
    /// The discretisation of period `nu`: `nu H`, `nu N` (embeds period 1 exactly), as published
    /// for the paper preset.
    pub fn period(&self, nu: usize, preset: hb_core::Preset) -> hb_core::Discretisation {
        match (self, preset) {
            (Self::Preset(_), p) => p.discretisation(nu),
            (
                Self::Auto {
                    discretisation: d, ..
                },
                _,
            ) => hb_core::Discretisation {
                harmonics: nu * d.harmonics,
                samples: nu * d.samples,
            },
        }
    }
}

/// The period-1 discretisation of `model` at `omega` for `preset`: the converged preset uses
/// the bearing's convergence study for models with a ball bearing and chooses from the error
/// estimate for any other model ([`hb_core::preset::AutoDiscretisation`], target 1e-5).
///
/// # Errors
/// When Newton fails at the first discretisation tried.
pub fn discretisation_for(
    model: &Model,
    preset: hb_core::Preset,
    omega: f64,
) -> Result<DiscretisationChoice> {
    let has_bearing = model
        .elements()
        .iter()
        .any(|e| matches!(e, hb_core::models::Element::BallBearing { .. }));
    if preset == hb_core::Preset::Paper || has_bearing {
        return Ok(DiscretisationChoice::Preset(preset.discretisation(1)));
    }
    let auto = hb_core::preset::AutoDiscretisation::default();
    let c = auto
        .choose(model, omega, &model.static_guess())
        .with_context(|| format!("choosing the discretisation at Omega = {omega}"))?;
    if !c.met {
        log::warn!(
            "discretisation target {:e} not met within H <= {}, N <= {}: truncation {:.2e}, sampling error {:.2e} (H = {}, N = {})",
            auto.target,
            auto.max_harmonics,
            auto.max_samples,
            c.truncation,
            c.estimate.absolute,
            c.discretisation.harmonics,
            c.discretisation.samples
        );
    }
    log::info!(
        "discretisation chosen for this model: H = {}, N = {}",
        c.discretisation.harmonics,
        c.discretisation.samples
    );
    Ok(DiscretisationChoice::Auto {
        discretisation: c.discretisation,
        target: auto.target,
        met: c.met,
    })
}

impl Loaded {
    /// The number at the JSON pointer `pointer` and a rebuild of the model with another value
    /// there.
    ///
    /// # Errors
    /// When the pointer does not resolve to a number.
    pub fn parameter(&self, pointer: &str) -> Result<(f64, Rebuild<Model>)> {
        let v = self
            .value
            .pointer(pointer)
            .and_then(Value::as_f64)
            .with_context(|| {
                format!("--param `{pointer}` does not point to a number of the model file (an RFC 6901 JSON pointer such as /elements/0/gap or /load)")
            })?;
        let base = self.value.clone();
        let ptr = pointer.to_string();
        let no_files =
            |_: &str| -> std::result::Result<String, String> { Err("files are inlined".into()) };
        let build: Rebuild<Model> = std::sync::Arc::new(move |x: f64| {
            let mut v = base.clone();
            if let Some(slot) = v.pointer_mut(&ptr) {
                *slot = serde_json::Number::from_f64(x)
                    .map(Value::Number)
                    .unwrap_or(Value::Null);
            }
            model_from_value(&v, &no_files)
        });
        Ok((v, build))
    }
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
