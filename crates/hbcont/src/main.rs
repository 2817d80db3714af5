//! `hbcont`: the command line (see the README); `cargo install --path crates/hbcont` puts it on
//! the PATH, and it runs from any directory (the default bearing is built in).

use clap::{Parser, Subcommand};
use hbcont::cmd::{branches, chart, simulate, solve};

/// Periodic responses of forced and parametrically excited nonlinear vibration systems:
/// harmonic balance, continuation, Floquet stability, special points, time-domain checks.
#[derive(Debug, Parser)]
#[command(name = "hbcont", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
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

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Branches(a) => branches::run(a),
        Command::Chart(a) => chart::run(a),
        Command::Solve(a) => solve::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Sweep(a) => simulate::run_sweep(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
