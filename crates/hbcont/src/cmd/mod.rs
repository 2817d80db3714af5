//! The commands: options, validation, a job, its files and its table.

pub mod branches;
pub mod chart;
pub mod simulate;
pub mod solve;

/// The commands of `hbcont` (also `cargo xtask`'s, which flattens them in).
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// The main job: period-1 and period-2 branches, stability and special points.
    Branches(branches::BranchesArgs),
    /// One periodic orbit at one Omega.
    Solve(solve::SolveArgs),
    /// The design chart: fold and period-doubling curves in the (Omega, parameter) plane.
    Chart(chart::ChartArgs),
    /// Time-domain integration at one speed: Poincare points, kind of motion, largest Lyapunov exponent.
    Simulate(simulate::SimulateArgs),
    /// Brute-force bifurcation diagram and Lyapunov curve, swept up and down (in parallel).
    Sweep(simulate::SweepArgs),
}

/// Makes a closed standard output (`hbcont solve ... | head`) end the process quietly, as the
/// default `SIGPIPE` would, instead of with the panic `println!` raises there.
pub fn quiet_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let text = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if text.starts_with("failed printing to stdout") && text.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info);
    }));
}

impl Command {
    /// Runs the command.
    ///
    /// # Errors
    /// The command's.
    pub fn run(&self) -> Result<()> {
        match self {
            Self::Branches(a) => branches::run(a),
            Self::Chart(a) => chart::run(a),
            Self::Solve(a) => solve::run(a),
            Self::Simulate(a) => simulate::run(a),
            Self::Sweep(a) => simulate::run_sweep(a),
        }
    }
}

use crate::error::{bail, Result};

/// The share of the available memory a job may plan to use.
const MEMORY_SHARE: f64 = 0.8;

/// Refuses a model above the dense path's size for a command the large-model path does not
/// serve yet (`chart`), before any work: with thousands of dofs the dense static start alone
/// would take minutes.
///
/// # Errors
/// When the model has more than [`crate::jobs::solve::LARGE_DOFS`] dofs.
pub fn within_dense_path(command: &str, model: &hb_core::models::Model) -> Result<()> {
    let (n, max) = (model.dofs.len(), crate::jobs::solve::LARGE_DOFS);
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
    model: &hb_core::models::Model,
    disc: hb_core::Discretisation,
    extra: f64,
) -> Result<usize> {
    let s = cont::large::LargeStability::default();
    let need = |r: usize| hb_core::condensed::memory_estimate(model, disc, s.steps << r) + extra;
    let avail = MEMORY_SHARE * crate::io::available_memory();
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

/// Bytes of the condensed balance with twice the harmonics and samples of `disc` (the error
/// estimates' and error bars' refined systems), without its integration.
pub fn refined_condensed(model: &hb_core::models::Model, disc: hb_core::Discretisation) -> f64 {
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

/// Fails, naming the options in `what`, unless `need` bytes fit in the memory this machine has
/// available; checked before anything is allocated.
pub fn check_fits(what: &str, need: f64) -> Result<()> {
    let avail = crate::io::available_memory();
    if need.is_nan() || need > MEMORY_SHARE * avail {
        bail!(
            "invalid {what}: needs {} GiB of memory, more than {:.0}% of the {:.1} GiB this machine has available",
            if need / GIB < 1e4 { format!("{:.3}", need / GIB) } else { format!("{:.2e}", need / GIB) },
            100.0 * MEMORY_SHARE,
            avail / GIB
        );
    }
    Ok(())
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// The Omega window of a run: `--omega-min` and `--omega-max`, else the model file's
/// `omega` range, else 480..1000 rad/s; checked positive and in order.
///
/// # Errors
/// An end that is not a finite number > 0, or a reversed range.
pub fn omega_window(
    model: &hb_core::models::Model,
    min: Option<f64>,
    max: Option<f64>,
) -> Result<(f64, f64)> {
    let (dmin, dmax) = model.omega_range.unwrap_or((480.0, 1000.0));
    let (lo, hi) = (min.unwrap_or(dmin), max.unwrap_or(dmax));
    check_omega("--omega-min", lo)?;
    check_omega("--omega-max", hi)?;
    check_range(("--omega-min", lo), ("--omega-max", hi))?;
    Ok((lo, hi))
}

/// The largest modulus an Omega or a parameter value may have: squared, and times the
/// highest harmonics' orders and a model's matrices, it stays far from overflow.
pub const VALUE_LIMIT: f64 = hb_core::models::file::OMEGA_LIMIT;

/// An Omega option: a number > 0 and at most [`VALUE_LIMIT`].
///
/// # Errors
/// Naming the option `name`, when `v` is not.
pub fn check_omega(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0 && v <= VALUE_LIMIT) {
        bail!("invalid {name} {v}: must be a finite number > 0 (rad/s), at most {VALUE_LIMIT:e}");
    }
    Ok(())
}

/// A parameter value: a number of modulus at most [`VALUE_LIMIT`].
///
/// # Errors
/// Naming the option `name`, when `v` is not.
pub fn check_value(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v.abs() <= VALUE_LIMIT) {
        bail!("invalid {name} {v}: must be a finite number of modulus at most {VALUE_LIMIT:e}");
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

/// A count option: an integer >= 1 (negative numbers reach this check).
pub fn count(text: &str) -> std::result::Result<usize, String> {
    at_least(text, 1)
}

/// A count option that may be zero: an integer >= 0.
pub fn count0(text: &str) -> std::result::Result<usize, String> {
    at_least(text, 0)
}

/// A width or tolerance option: a finite number > 0 (negative numbers reach this check).
pub fn positive(text: &str) -> std::result::Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("must be a finite number > 0 (got {text})")),
    }
}

/// An integer `>= min` that fits a `usize`, parsed wide so that a negative one gets this
/// message rather than a parse error.
fn at_least(text: &str, min: i128) -> std::result::Result<usize, String> {
    match text.trim().parse::<i128>() {
        Ok(v) if v >= min && v <= usize::MAX as i128 => Ok(v as usize),
        _ => Err(format!("must be an integer >= {min} (got {text})")),
    }
}
