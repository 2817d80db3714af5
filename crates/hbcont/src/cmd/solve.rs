//! `hbcont solve`: one periodic orbit at one Omega.

use std::path::PathBuf;

use crate::error::{bail, Result};
use hb_core::Preset;

use crate::io::{read_model, Loaded, Staging};
use crate::jobs::solve::{solve, Request, Solved};
use crate::wire::{point_json, PointJson};
use hb_core::models::Model;

/// Options of `solve`.
#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// Cage speed Omega (rad/s), > 0.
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

/// Checks the options against the model before any work: the preset.
///
/// # Errors
/// An option out of range, or a discretisation that does not fit in memory.
pub fn check(args: &SolveArgs, loaded: &Loaded) -> Result<Preset> {
    super::check_omega("--omega", args.omega)?;
    if !(1..=2).contains(&args.period) {
        bail!("invalid --period {}: must be 1 or 2", args.period);
    }
    let preset = args.preset;
    // The largest systems of the job: the period-`nu` balance and its error estimate (samples
    // doubled), plus period 1 when `nu` = 2.
    let base = preset.discretisation(1);
    let (h, n) = (
        args.harmonics.unwrap_or(base.harmonics) as f64,
        args.samples.unwrap_or(base.samples) as f64,
    );
    let nu = args.period as f64;
    let ndof = loaded.model.dofs.len();
    if ndof > crate::jobs::solve::LARGE_DOFS {
        large_refinements(args, &loaded.model, preset)?;
        return Ok(preset);
    }
    let size = |h: f64, n: f64| {
        hb_core::balance::memory_estimate(
            ndof,
            hb_core::Discretisation::sampled(
                h.min(usize::MAX as f64) as usize,
                n.min(usize::MAX as f64) as usize,
            ),
        )
    };
    let need = size(nu * h, 2.0 * nu * n) + size(nu * h, nu * n) + size(h, n);
    super::check_fits(
        &format!(
            "--harmonics {} / --samples {} (period {})",
            h, n, args.period
        ),
        need,
    )?;
    Ok(preset)
}

/// The step doublings of the large-model path's multipliers for `args` on `model` (see
/// [`super::large_refinements`]).
///
/// # Errors
/// When not even the first attempt fits in memory.
fn large_refinements(args: &SolveArgs, model: &Model, preset: Preset) -> Result<usize> {
    let base = preset.discretisation(1);
    let disc = hb_core::Discretisation {
        harmonics: args.period * args.harmonics.unwrap_or(base.harmonics),
        samples: args.period * args.samples.unwrap_or(base.samples),
        ..base
    };
    super::large_refinements(
        &format!(
            "--harmonics {} / --samples {} for {} dofs (large-model path)",
            disc.harmonics,
            disc.samples,
            model.dofs.len()
        ),
        model,
        disc,
        super::refined_condensed(model, disc),
    )
}

/// One solved orbit with its point object (what `--json` prints).
pub struct Solution {
    /// The orbit, its balance, multipliers and estimate.
    pub solved: Solved,
    /// The point object.
    pub point: PointJson,
}

impl Solution {
    /// The point object as `solve --json` prints it.
    ///
    /// # Errors
    /// A non-finite number.
    pub fn json(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(&self.point)? + "\n")
    }
}

/// Solves the orbit of `args` on `model` (options checked by [`check`]).
///
/// # Errors
/// Newton failure with its numbers, or no period-2 orbit at Omega.
pub fn solution(args: &SolveArgs, model: Model, preset: Preset) -> Result<Solution> {
    let large_refinements = if model.dofs.len() > crate::jobs::solve::FASTER_LARGE_DOFS {
        large_refinements(args, &model, preset)?
    } else {
        0
    };
    let solved = solve(&Request {
        large_refinements,
        model,
        omega: args.omega,
        period: args.period,
        preset,
        harmonics: args.harmonics,
        samples: args.samples,
        aft: args.aft,
    })?;
    let Solved {
        model,
        period,
        disc,
        report: rep,
        orbit,
        stability: stab,
        error: err,
        ..
    } = &solved;
    let mut point = point_json(
        model,
        &model.dofs,
        args.omega,
        orbit,
        stab,
        rep.iterations,
        rep.residual_norm,
        Some(err),
        args.cage_multipliers,
    );
    point.period = Some(*period);
    point.harmonics = Some(disc.harmonics);
    point.samples = Some(disc.samples);
    point.aft = Some(disc.aft.name());
    Ok(Solution { solved, point })
}

/// Runs `solve`.
pub fn run(args: &SolveArgs) -> Result<()> {
    let loaded = read_model(&args.config)?;
    let preset = check(args, &loaded)?;
    let si = hb_core::models::file::is_bearing_file(&loaded.value);
    let mut staging = args
        .plot
        .as_deref()
        .map(|dir| Staging::claim(dir, &loaded.inputs))
        .transpose()?;
    let solution = solution(args, loaded.model, preset)?;
    let Solved {
        model,
        period,
        disc,
        report: rep,
        orbit,
        stability: stab,
        error: err,
        coexisting: (count, stable),
    } = &solution.solved;
    let (disc, period) = (*disc, *period);
    let (count, stable) = (*count, *stable);
    let point = &solution.point;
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
        print!("{}", solution.json()?);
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
        period, point.floquet.method
    );
    for m in &stab.multipliers.values {
        println!("  {:+.10} {:+.10}i   |mu| = {:.10}", m.re, m.im, m.norm());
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
