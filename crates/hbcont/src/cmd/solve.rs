//! `hbcont solve`: one periodic orbit at one Omega.

use std::path::PathBuf;

use crate::error::Result;
use hb_core::Preset;

use crate::io::{read_model, Staging};
use crate::jobs::solve::{solve, SolveRequest, Solved};
use crate::wire::{point_document, PointJson};

/// Options of `solve`.
#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// Excitation frequency Omega (rad/s; a ball bearing's cage speed), > 0.
    #[arg(long, allow_negative_numbers = true)]
    pub omega: f64,
    /// Orbit period in ball passages: 1 or 2.
    #[arg(long, default_value_t = 1, value_parser = super::count, allow_negative_numbers = true)]
    pub period: usize,
    /// Discretisation preset: paper or converged.
    #[arg(long, default_value = "converged")]
    pub preset: Preset,
    /// Model file (`--config` is the old name).
    #[arg(long = "model", alias = "config", default_value = crate::io::DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// Print one JSON point object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also report the multipliers over the cage period 2 pi / Omega (the literature's habit).
    #[arg(long)]
    pub cage_multipliers: bool,
    /// Write plots of the orbit (x-y) and its spectrum to this folder.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Override the preset's period-1 harmonics (period 2 uses twice as many), >= 1.
    #[arg(long, value_parser = super::count, allow_negative_numbers = true)]
    pub harmonics: Option<usize>,
    /// Override the preset's period-1 samples per ball passage (period 2 uses twice as many),
    /// > 2 * harmonics.
    #[arg(long, value_parser = super::count, allow_negative_numbers = true)]
    pub samples: Option<usize>,
    /// Fourier coefficients of the force: `sampled` (FFT on the samples) or `events`
    /// (quadrature between the contact instants, exact to round-off; see docs/convergence.md);
    /// default: the preset's (`events` for `converged`, `sampled` for `paper`).
    #[arg(long)]
    pub aft: Option<hb_core::Aft>,
}

impl SolveArgs {
    /// The request these options make.
    pub fn request(&self) -> SolveRequest {
        SolveRequest {
            omega: self.omega,
            period: self.period,
            preset: self.preset,
            harmonics: self.harmonics,
            samples: self.samples,
            aft: self.aft,
            cage_multipliers: self.cage_multipliers,
        }
    }
}

/// Runs `solve`.
pub fn run(args: &SolveArgs) -> Result<()> {
    let loaded = read_model(&args.config)?;
    let plan = args.request().plan(loaded.model)?;
    let preset = plan.request.preset;
    let si = hb_core::models::file::is_bearing_file(&loaded.value);
    let mut staging = args
        .plot
        .as_deref()
        .map(|dir| Staging::claim(dir, &loaded.inputs))
        .transpose()?;
    let solved = solve(&plan)?;
    let Solved {
        model,
        period,
        disc,
        report: rep,
        orbit,
        stability: stab,
        error: err,
        coexisting: (count, stable),
        ..
    } = &solved;
    let (disc, period) = (*disc, *period);
    let (count, stable) = (*count, *stable);
    if count > 1 {
        eprintln!(
            "note: {count} period-{} orbits coexist at Omega = {} rad/s; reporting {} one",
            args.period,
            args.omega,
            if stable > 0 {
                "the stable"
            } else {
                "the first"
            }
        );
    }
    log::info!(
        "Omega = {} rad/s: {} Newton iterations, residual {:.3e} N, error estimate {:?}",
        args.omega,
        rep.iterations,
        rep.residual_norm,
        err
    );
    if let Some(mut staging) = staging.take() {
        crate::plot::orbit_plots(&mut staging, orbit, &model.dofs, si)?;
        staging.commit()?;
    }
    if args.json {
        print!("{}", point_document(&solved)?);
        return Ok(());
    }
    println!(
        "Period-{} orbit at Omega = {} rad/s ({} preset: {} harmonics of omega_f = {:.6} rad/s, {} samples)",
        period, args.omega, preset.name(), disc.harmonics, orbit.omega_f(), disc.samples
    );
    println!(
        "Newton: {} iterations, residual {:.3e} N",
        rep.iterations, rep.residual_norm
    );
    println!(
        "Error estimate (samples doubled): mean {:.2e}, first harmonic {:.2e} relative; {:.2e} m absolute",
        err.mean, err.first_harmonic, err.absolute
    );
    let names = &model.dofs;
    for (d, name) in names.iter().enumerate() {
        println!("{:>3} {:>17} {:>17}   dof {name}", "k", "cos", "sin");
        println!("{:>3} {:>17.10e}", 0, orbit.mean(d));
        let (c, s) = (orbit.cos(d), orbit.sin(d));
        for k in 0..disc.harmonics {
            println!("{:>3} {:>17.10e} {:>17.10e}", k + 1, c[k], s[k]);
        }
        println!("peak {name} = {:.10e}", orbit.peak(d));
    }
    println!(
        "Floquet multipliers over {} ball passage(s) ({}):",
        period,
        PointJson::from(&solved).floquet.method
    );
    for m in &stab.multipliers.values {
        if m.norm() >= 1e-4 {
            println!("  {:+.10} {:+.10}i   |mu| = {:.10}", m.re, m.im, m.norm());
        } else {
            // Strongly damped over a long period: the digits are in the exponent.
            println!(
                "  {:+.10e} {:+.10e}i   |mu| = {:.10e}",
                m.re,
                m.im,
                m.norm()
            );
        }
    }
    if args.cage_multipliers {
        match cont::stability::cage_multipliers(model, orbit, &stab.multipliers) {
            Some(c) => {
                if c.cage_periods == 1 {
                    println!("over the cage period 2 pi / Omega:");
                } else {
                    println!(
                        "over {} cage periods 2 pi / Omega ({} orbit periods; one cage period is not a whole number of orbit periods):",
                        c.cage_periods, c.orbit_periods
                    );
                }
                for m in &c.multipliers.values {
                    println!("  {:+.10e} {:+.10e}i", m.re, m.im);
                }
            }
            None => println!("  (the cage period is not a rational multiple of the orbit period)"),
        }
    }
    let verdict = if stab.stable() { "stable" } else { "unstable" };
    match stab.method_difference {
        Some(d) => println!(
            "{verdict}; Hsu vs Magnus-6 difference {d:.2e}, Magnus-6 error estimate {:.2e}",
            stab.accurate_error.unwrap_or(f64::NAN)
        ),
        None => {
            println!(
            "{verdict}; the {} leading multipliers by Arnoldi on the monodromy action (SDIRK3, \
             {} steps, extrapolated to order 5), error estimate {:.2e}{}",
            stab.multipliers.values.len(),
            stab.accurate_steps.unwrap_or(0),
            stab.accurate_error.unwrap_or(f64::NAN),
            if stab.converged { "" } else { " (not converged)" }
        )
        }
    }
    Ok(())
}
