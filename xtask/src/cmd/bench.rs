//! `cargo xtask bench`: end-to-end timing of the default `branches` job (computation and
//! writing of every file, plots included), repeated, in this process.

use std::time::Instant;

use anyhow::Result;

use hbcont::cmd::branches::write_outputs;
use hbcont::io::{read_model, Staging, DEFAULT_CONFIG};
use hbcont::jobs::branches::{branches, zones_of, BranchesRequest};

/// Options of `bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Repetitions.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// Scratch output folder.
    #[arg(long, default_value = "out/bench")]
    pub out: std::path::PathBuf,
}

/// Runs the benchmark and prints a Markdown table row per run and a summary.
pub fn run(args: &BenchArgs) -> Result<()> {
    let mut total = Vec::new();
    // Floquet and the error estimates of the branch points run on a second thread alongside
    // the continuation: their columns are that thread's time, the wait for it is its own column.
    println!("| run | total (s) | continuation (s) | waiting for the analysis (s) | location (s) | switching and rest (s) | Floquet, alongside (s) | error estimates, alongside (s) | writing (s) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for i in 0..args.runs.max(1) {
        let config = std::path::PathBuf::from(DEFAULT_CONFIG);
        let t0 = Instant::now();
        let staging = Staging::claim(&args.out, std::slice::from_ref(&config))?;
        let c = branches(
            &BranchesRequest::default(),
            read_model(&config)?,
            &mut |_, _| {},
        )?;
        let tc = t0.elapsed();
        let t1 = Instant::now();
        let zones = zones_of(&c)?;
        write_outputs(&args.out, &c, &zones, true, staging)?;
        let tw = t1.elapsed();
        let t = c.diagram.timings;
        let all = t0.elapsed().as_secs_f64();
        total.push(all);
        println!(
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
            i + 1,
            all,
            t.continuation.as_secs_f64(),
            t.waiting.as_secs_f64(),
            t.location.as_secs_f64(),
            t.switching.as_secs_f64() + tc.saturating_sub(t.wall()).as_secs_f64(),
            t.floquet.as_secs_f64(),
            t.estimates.as_secs_f64(),
            tw.as_secs_f64()
        );
    }
    total.sort_by(f64::total_cmp);
    println!(
        "\nmin {:.3} s, median {:.3} s, max {:.3} s over {} runs",
        total[0],
        total[total.len() / 2],
        total[total.len() - 1],
        total.len()
    );
    Ok(())
}
