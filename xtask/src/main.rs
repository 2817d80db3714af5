//! `cargo xtask`: the command line of the workspace (see the README).

use clap::{Parser, Subcommand};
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
    /// The commands of `hbcont`.
    #[command(flatten)]
    Hbcont(Box<hbcont::cmd::Command>),
    /// End-to-end timing of the default `branches` job (repeated).
    Bench(bench::BenchArgs),
    /// Write (or check) the JSON Schema files of the outputs, or validate an output folder.
    Schema(schema::SchemaArgs),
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
    hbcont::cmd::quiet_broken_pipe();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Hbcont(c) => c.run().map_err(anyhow::Error::from),
        Command::Bench(a) => bench::run(a),
        Command::Convergence(a) => convergence::run(a),
        Command::Model(a) => model::run(a),
        Command::Schema(a) => schema::run(a),
        Command::Test(a) => test::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
