//! `hbcont`: the command line (see the README); `cargo install --path crates/hbcont` puts it on
//! the PATH, and it runs from any directory (the default bearing is built in).

use clap::Parser;

/// Periodic responses of forced and parametrically excited nonlinear vibration systems:
/// harmonic balance, continuation, Floquet stability, special points, time-domain checks.
#[derive(Debug, Parser)]
#[command(name = "hbcont", version)]
struct Cli {
    #[command(subcommand)]
    command: hbcont::cmd::Command,
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    hbcont::cmd::quiet_broken_pipe();
    if let Err(e) = Cli::parse().command.run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
