//! `cargo xtask`: the command line of the workspace (see the README).

use clap::{Parser, Subcommand};
use hbcont::cmd::{branches, chart, simulate, solve};
use xtask::cmd::{bench, convergence, model, schema, test};

/// Harmonic balance, continuation and Floquet stability of the ball-bearing rotor.
#[derive(Debug, Parser)]
#[command(name = "cargo xtask", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The main job: period-1 and period-2 branches, stability and special points.
    Branches(branches::BranchesArgs),
    /// End-to-end timing of the default `branches` job (repeated).
    Bench(bench::BenchArgs),
    /// One periodic orbit at one Omega.
    Solve(solve::SolveArgs),
    /// Write (or check) the JSON Schema files of the outputs, or validate an output folder.
    Schema(schema::SchemaArgs),
    /// The design chart: fold and period-doubling curves in the (Omega, parameter) plane.
    Chart(chart::ChartArgs),
    /// Time-domain integration at one speed: Poincare points, kind of motion, largest Lyapunov exponent.
    Simulate(simulate::SimulateArgs),
    /// Brute-force bifurcation diagram and Lyapunov curve, swept up and down (in parallel).
    Sweep(simulate::SweepArgs),
    /// The discretisation convergence study (Markdown table on stdout).
    Convergence(convergence::ConvergenceArgs),
    /// Generated example models (a chain of masses with the ball bearing on the last).
    Model(model::ModelArgs),
    /// The whole test suite: the Rust tests, then the Python package's (in a virtual
    /// environment under target/).
    Test(test::TestArgs),
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Bench(a) => bench::run(a),
        Command::Branches(a) => branches::run(a),
        Command::Chart(a) => chart::run(a),
        Command::Solve(a) => solve::run(a),
        Command::Convergence(a) => convergence::run(a),
        Command::Model(a) => model::run(a),
        Command::Schema(a) => schema::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Sweep(a) => simulate::run_sweep(a),
        Command::Test(a) => test::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
