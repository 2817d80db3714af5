//! Plots (placeholder until the plotting issue lands).
use std::path::Path;

use anyhow::Result;
use hb_core::{Orbit, System};

/// Orbit and spectrum plots of one solution.
pub fn orbit_plots<S: System>(_dir: &Path, _system: &S, _orbit: &Orbit) -> Result<()> {
    anyhow::bail!("--plot is not available yet")
}

/// Diagram plots.
pub fn diagram_plots(_dir: &Path, _c: &crate::branches::Computed) -> Result<()> {
    Ok(())
}
