//! `cargo xtask convergence`: the discretisation study behind the `converged` preset.
//!
//! Solves the period-1 orbit at one Omega for a grid of harmonics `H` and samples `N`, and
//! prints the relative deviation of the means and first-harmonic amplitudes of x and y from a
//! fine solution (`H = 64`, `N = 8192`), as a Markdown table.

use std::path::PathBuf;

use anyhow::Result;
use hb_core::newton;
use hb_core::{Discretisation, HarmonicBalance};

use crate::io::read_model;

/// Options of `convergence`.
#[derive(Debug, clap::Args)]
pub struct ConvergenceArgs {
    /// Cage speed Omega (rad/s).
    #[arg(long, default_value_t = 500.0, allow_negative_numbers = true)]
    pub omega: f64,
    /// Model file (`--config` is the old name).
    #[arg(long = "model", alias = "config", default_value = crate::io::DEFAULT_CONFIG)]
    pub config: PathBuf,
}

/// `(x mean, |x_1|, y mean, |y_1|)` of the period-1 solution with `disc`.
fn key_values(args: &ConvergenceArgs, disc: Discretisation) -> Result<[f64; 4]> {
    let bearing = read_model(&args.config)?.model;
    let mut hb = HarmonicBalance::new(bearing, 1, disc)?;
    let lay = hb.layout();
    let mut p = hb.system().cold_start(lay);
    newton::solve(&mut hb, &mut p, args.omega, &Default::default())?;
    Ok([
        p[lay.mean(0)],
        p[lay.cos(0, 1)].hypot(p[lay.sin(0, 1)]),
        p[lay.mean(1)],
        p[lay.cos(1, 1)].hypot(p[lay.sin(1, 1)]),
    ])
}

/// Runs the study.
pub fn run(args: &ConvergenceArgs) -> Result<()> {
    let fine = key_values(args, Discretisation::sampled(64, 8192))?;
    println!(
        "Relative deviation from H = 64, N = 8192 at Omega = {} rad/s (period 1):\n",
        args.omega
    );
    println!("| H | N | x mean | x first harmonic | y mean | y first harmonic |");
    println!("|---|---|---|---|---|---|");
    for &(h, n) in &[
        (4, 16),
        (4, 64),
        (4, 256),
        (4, 1024),
        (8, 256),
        (8, 1024),
        (16, 128),
        (16, 256),
        (16, 512),
        (16, 1024),
        (16, 2048),
        (32, 512),
        (32, 1024),
        (32, 2048),
        (32, 4096),
        (64, 1024),
        (64, 4096),
    ] {
        let v = key_values(args, Discretisation::sampled(h, n))?;
        let rel: Vec<String> = v
            .iter()
            .zip(&fine)
            .map(|(a, b)| format!("{:.1e}", ((a - b) / b).abs()))
            .collect();
        println!("| {h} | {n} | {} |", rel.join(" | "));
    }
    Ok(())
}
