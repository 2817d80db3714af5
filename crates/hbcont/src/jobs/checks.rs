//! The checks every request shares, made before any work: numbers in range, a range in order,
//! a model the path serves, a plan that fits in memory.

use crate::error::{bail, Result};
use crate::memory::{available_memory, check_fits, MEMORY_SHARE};
use hb_core::models::Model;

/// The largest modulus an Omega or a parameter value may have: squared, and times the
/// highest harmonics' orders and a model's matrices, it stays far from overflow.
pub const VALUE_LIMIT: f64 = hb_core::models::file::OMEGA_LIMIT;

/// `v` as the user would write it: in full, or in scientific notation where that is long
/// (`1e300`, not 301 digits).
pub fn shown(v: f64) -> String {
    let full = v.to_string();
    if full.len() > 24 {
        format!("{v:e}")
    } else {
        full
    }
}

/// An Omega: a number > 0 and at most [`VALUE_LIMIT`].
///
/// # Errors
/// Naming the option `name`, when `v` is not.
pub fn check_omega(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0 && v <= VALUE_LIMIT) {
        bail!(
            "invalid {name} {}: must be a finite number > 0 (rad/s), at most {VALUE_LIMIT:e}",
            shown(v)
        );
    }
    Ok(())
}

/// A parameter value: a number of modulus at most [`VALUE_LIMIT`].
///
/// # Errors
/// Naming the option `name`, when `v` is not.
pub fn check_value(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v.abs() <= VALUE_LIMIT) {
        bail!(
            "invalid {name} {}: must be a finite number of modulus at most {VALUE_LIMIT:e}",
            shown(v)
        );
    }
    Ok(())
}

/// A continuation range `lo < hi` wide enough to be resolved at its values: at least `1e-9`
/// of their modulus (a continuation steps and locates to `1e-7` of its scale).
///
/// # Errors
/// Naming both options, when the range is reversed, empty or too narrow.
pub fn check_range((lo_name, lo): (&str, f64), (hi_name, hi): (&str, f64)) -> Result<()> {
    if lo >= hi {
        bail!("invalid range: {lo_name} {lo} must be less than {hi_name} {hi}");
    }
    if hi - lo < 1e-9 * lo.abs().max(hi.abs()) {
        bail!(
            "invalid range: {lo_name} {lo} to {hi_name} {hi} is narrower than 1e-9 of its values, below what a continuation resolves: widen it"
        );
    }
    Ok(())
}

/// A count: an integer `>= min`.
///
/// # Errors
/// Naming the option `name`, when `v` is less.
pub fn check_count(name: &str, v: usize, min: usize) -> Result<()> {
    if v < min {
        bail!("invalid {name} {v}: must be an integer >= {min}");
    }
    Ok(())
}

/// The Omega window of a run: `min` and `max`, else the model file's `omega` range, else
/// 480..1000 rad/s; checked positive and in order.
///
/// # Errors
/// An end that is not a finite number > 0, or a reversed range.
pub fn omega_window(model: &Model, min: Option<f64>, max: Option<f64>) -> Result<(f64, f64)> {
    let (dmin, dmax) = model.omega_range.unwrap_or((480.0, 1000.0));
    let (lo, hi) = (min.unwrap_or(dmin), max.unwrap_or(dmax));
    check_omega("--omega-min", lo)?;
    check_omega("--omega-max", hi)?;
    check_range(("--omega-min", lo), ("--omega-max", hi))?;
    Ok((lo, hi))
}

/// Refuses a model above the dense path's size for a job the large-model path does not serve
/// yet (`chart`), before any work: with thousands of dofs the dense static start alone would
/// take minutes.
///
/// # Errors
/// When the model has more than [`super::solve::LARGE_DOFS`] dofs.
pub fn within_dense_path(command: &str, model: &Model) -> Result<()> {
    let (n, max) = (model.dofs.len(), super::solve::LARGE_DOFS);
    if n > max {
        bail!(
            "invalid --model: {n} dofs; `{command}` supports models of up to {max} dofs so far \
             (the full monodromy); above that `branches` (in Omega) and `solve` take the \
             large-model path"
        );
    }
    Ok(())
}

/// The step doublings the large-model path's leading multipliers may take (up to the default
/// of [`cont::large::LargeStability`]) within the memory share: the most whose integration
/// meshes fit for `model` with `disc` (the largest discretisation of the job) beside `extra`
/// bytes (the refined systems of the error estimates).
///
/// # Errors
/// Naming `what`, when not even the first attempt fits.
pub fn large_refinements(
    what: &str,
    model: &Model,
    disc: hb_core::Discretisation,
    extra: f64,
) -> Result<usize> {
    let s = cont::large::LargeStability::default();
    let need = |r: usize| hb_core::condensed::memory_estimate(model, disc, s.steps << r) + extra;
    let avail = MEMORY_SHARE * available_memory();
    match (0..=s.refinements).rev().find(|&r| need(r) <= avail) {
        Some(r) => {
            if r < s.refinements {
                log::info!(
                    "the leading multipliers may double their steps {r} times (not {}) in the memory available",
                    s.refinements
                );
            }
            Ok(r)
        }
        None => {
            check_fits(what, need(0))?;
            Ok(0)
        }
    }
}

/// Bytes of the dense balance of `ndof` dofs with `harmonics` and `samples` (as numbers, so
/// that an absurd request saturates instead of overflowing before the check).
pub fn dense_balance_bytes(ndof: usize, harmonics: f64, samples: f64) -> f64 {
    hb_core::balance::memory_estimate(
        ndof,
        hb_core::Discretisation::sampled(
            harmonics.min(usize::MAX as f64) as usize,
            samples.min(usize::MAX as f64) as usize,
        ),
    )
}

/// Bytes of the condensed balance with twice the harmonics and samples of `disc` (the error
/// estimates' and error bars' refined systems), without its integration.
pub fn refined_condensed(model: &Model, disc: hb_core::Discretisation) -> f64 {
    hb_core::condensed::memory_estimate(
        model,
        hb_core::Discretisation {
            harmonics: 2 * disc.harmonics,
            samples: 2 * disc.samples,
            ..disc
        },
        0,
    )
}
