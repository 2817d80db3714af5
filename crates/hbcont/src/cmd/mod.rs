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

use crate::error::Result;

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
