//! `cargo xtask convergence`: the discretisation study behind the `converged` preset.
//!
//! Solves the period-1 orbit at one Omega for a grid of harmonics `H` and samples `N`, and
//! prints the relative deviation of the means and first-harmonic amplitudes of x and y from a
//! fine solution (`H = 64`, `N = 8192`), as a Markdown table. With `--cost`, the error of the
//! whole solution against the event-driven AFT at `H = 64` for both AFTs (the sampled one at
//! `H = 16` and a range of `N`, the event-driven one at a range of `H`), with the points each
//! evaluates the force at and the time of one residual plus Jacobian; `--out DIR` draws it
//! (`DIR/convergence.{svg,png}`).

use std::path::PathBuf;

use anyhow::Result;
use hb_core::newton;
use hb_core::{Aft, Discretisation, HarmonicBalance};
use nalgebra::DMatrix;

use hbcont::io::{read_model, Staging};

/// Options of `convergence`.
#[derive(Debug, clap::Args)]
pub struct ConvergenceArgs {
    /// Cage speed Omega (rad/s).
    #[arg(long, default_value_t = 500.0, allow_negative_numbers = true)]
    pub omega: f64,
    /// Model file (`--config` is the old name).
    #[arg(long = "model", alias = "config", default_value = hbcont::io::DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// The error-against-cost study of both AFTs instead of the table of H and N.
    #[arg(long)]
    pub cost: bool,
    /// With `--cost`: draw it into this folder (`convergence.svg`, `convergence.png`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One row of the cost study.
pub struct CostRow {
    /// The discretisation.
    pub disc: Discretisation,
    /// Largest error of a retained coefficient, relative to the largest coefficient.
    pub error: f64,
    /// The same over the means and first harmonics.
    pub key: f64,
    /// Points the force is evaluated at per residual.
    pub points: usize,
    /// Median time of one residual plus Jacobian (s).
    pub seconds: f64,
}

/// The solution with `disc` from `start` (layout of `disc` rebased), Newton to round-off.
fn solve_with(
    model: &hb_core::models::Model,
    disc: Discretisation,
    start: &[f64],
    start_layout: hb_core::Layout,
    omega: f64,
) -> Result<(HarmonicBalance<hb_core::models::Model>, Vec<f64>)> {
    let mut hb = HarmonicBalance::new(model.clone(), 1, disc)?;
    let mut p = hb_core::layout::rebase(start, start_layout, hb.layout(), 1);
    let tight = newton::NewtonSettings {
        step_tolerance: 1e-14,
        ..Default::default()
    };
    newton::solve(&mut hb, &mut p, omega, &tight)?;
    Ok((hb, p))
}

/// The error-against-cost study (see the module).
pub fn cost_study(args: &ConvergenceArgs) -> Result<Vec<CostRow>> {
    let model = read_model(&args.config)?.model;
    let coarse = Discretisation::sampled(16, 1024);
    let mut hb = HarmonicBalance::new(model.clone(), 1, coarse)?;
    let lay = hb.layout();
    let mut start = model.cold_start(lay);
    newton::solve(&mut hb, &mut start, args.omega, &Default::default())?;
    let (_, reference) = solve_with(
        &model,
        Discretisation::sampled(64, 8192).with_aft(Aft::Events),
        &start,
        lay,
        args.omega,
    )?;
    let rlay = hb_core::Layout {
        ndof: lay.ndof,
        harmonics: 64,
    };
    let size = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut discs: Vec<Discretisation> = [64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384]
        .iter()
        .map(|&n| Discretisation::sampled(16, n))
        .collect();
    discs.extend(
        [4, 6, 8, 12, 16, 24, 32]
            .iter()
            .map(|&h| Discretisation::sampled(h, 64 * h).with_aft(Aft::Events)),
    );
    let mut rows = Vec::new();
    for disc in discs {
        let (mut hb, p) = solve_with(&model, disc, &start, lay, args.omega)?;
        let plen = hb.layout();
        // The retained coefficients against the reference's, and the means and first
        // harmonics alone (what the presets are judged by).
        let cut = hb_core::layout::rebase(&reference, rlay, plen, 1);
        let error = p
            .iter()
            .zip(&cut)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
            / size;
        let key = (0..plen.ndof)
            .flat_map(|d| [plen.mean(d), plen.cos(d, 1), plen.sin(d, 1)])
            .fold(0.0_f64, |m, i| m.max((p[i] - cut[i]).abs()))
            / size;
        let n = p.len();
        let (mut r, mut dw, mut j) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
        hb.residual_and_jacobian(&p, args.omega, &mut r, &mut j, &mut dw);
        let points = hb
            .event_quadrature()
            .map_or(disc.samples, |(_, nodes)| nodes);
        // Median of 7 batches of at least 20 ms each.
        let mut reps = 1usize;
        loop {
            let t = std::time::Instant::now();
            for _ in 0..reps {
                hb.residual_and_jacobian(&p, args.omega, &mut r, &mut j, &mut dw);
            }
            if t.elapsed().as_secs_f64() > 0.02 {
                break;
            }
            reps *= 2;
        }
        let mut times: Vec<f64> = (0..7)
            .map(|_| {
                let t = std::time::Instant::now();
                for _ in 0..reps {
                    hb.residual_and_jacobian(&p, args.omega, &mut r, &mut j, &mut dw);
                }
                t.elapsed().as_secs_f64() / reps as f64
            })
            .collect();
        times.sort_by(f64::total_cmp);
        rows.push(CostRow {
            disc,
            error,
            key,
            points,
            seconds: times[3],
        });
    }
    Ok(rows)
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
    if args.cost {
        let rows = cost_study(args)?;
        println!(
            "Error of the retained coefficients against the event-driven AFT at H = 64 (relative to the largest coefficient), at Omega = {} rad/s (period 1), and the cost of one residual plus Jacobian:\n",
            args.omega
        );
        println!("| AFT | H | N | points per residual | error, every coefficient | error, means and first harmonics | residual + Jacobian (us) |");
        println!("|---|---|---|---|---|---|---|");
        for r in &rows {
            let n = match r.disc.aft {
                Aft::Sampled => r.disc.samples.to_string(),
                Aft::Events => "-".to_string(),
            };
            println!(
                "| {} | {} | {n} | {} | {:.1e} | {:.1e} | {:.1} |",
                r.disc.aft.name(),
                r.disc.harmonics,
                r.points,
                r.error,
                r.key,
                r.seconds * 1e6
            );
        }
        if let Some(dir) = &args.out {
            let mut staging = Staging::claim(dir, std::slice::from_ref(&args.config))?;
            let series: Vec<(String, Vec<(f64, f64)>)> = [
                (Aft::Sampled, "sampled AFT, H = 16, N = 64 .. 16384"),
                (Aft::Events, "event-driven AFT, H = 4 .. 32"),
            ]
            .iter()
            .map(|&(aft, label)| {
                let pts = rows
                    .iter()
                    .filter(|r| r.disc.aft == aft)
                    .map(|r| (r.seconds * 1e6, r.error.max(1e-16)))
                    .collect();
                (label.to_string(), pts)
            })
            .collect();
            hbcont::plot::cost_plot(&mut staging, &series, args.omega)?;
            staging.commit()?;
        }
        return Ok(());
    }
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
