//! `cargo xtask solve`: one periodic orbit at one Omega.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use cont::branches::period_doubled_orbit;
use cont::stability::{orbit_stability, StabilitySettings};
use hb_core::newton::{self, error_estimate};
use hb_core::{HarmonicBalance, Preset, System};

use crate::io::read_bearing;
use crate::point::point_json;

/// Options of `solve`.
#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// Cage speed Omega (rad/s), > 0.
    #[arg(long)]
    pub omega: f64,
    /// Orbit period in ball passages: 1 or 2.
    #[arg(long, default_value_t = 1)]
    pub period: usize,
    /// Discretisation preset: paper or converged.
    #[arg(long, default_value = "converged")]
    pub preset: String,
    /// Model file.
    #[arg(long, default_value = crate::io::DEFAULT_CONFIG)]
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
    #[arg(long)]
    pub harmonics: Option<usize>,
    /// Override the preset's period-1 samples per ball passage (period 2 uses twice as many),
    /// > 2 * harmonics.
    #[arg(long)]
    pub samples: Option<usize>,
}

/// Runs `solve`.
pub fn run(args: &SolveArgs) -> Result<()> {
    if !(args.omega.is_finite() && args.omega > 0.0) {
        bail!(
            "invalid --omega {}: must be a finite number > 0 (rad/s)",
            args.omega
        );
    }
    if !(1..=2).contains(&args.period) {
        bail!("invalid --period {}: must be 1 or 2", args.period);
    }
    let preset: Preset = args.preset.parse()?;
    let bearing = read_bearing(&args.config)?;
    let x0 = bearing.static_deflection();
    let settings = newton::NewtonSettings::default();
    let mut disc1 = preset.discretisation(1);
    disc1.harmonics = args.harmonics.unwrap_or(disc1.harmonics);
    disc1.samples = args.samples.unwrap_or(disc1.samples);
    let custom = args.harmonics.is_some() || args.samples.is_some();
    let disc2 = if custom {
        hb_core::Discretisation {
            harmonics: 2 * disc1.harmonics,
            samples: 2 * disc1.samples,
        }
    } else {
        preset.discretisation(2)
    };
    let mut hb1 = HarmonicBalance::new(bearing, 1, disc1)?;
    let mut p1 = vec![0.0; hb1.layout().len()];
    p1[hb1.layout().mean(0)] = x0;
    let rep1 = newton::solve(&mut hb1, &mut p1, args.omega, &settings).context("period-1 orbit")?;
    let (hb, p, rep) = if args.period == 1 {
        (hb1, p1, rep1)
    } else {
        period_doubled_orbit(&hb1, &p1, args.omega, disc2, &settings).with_context(|| {
            format!(
                "no period-2 orbit found near the doubled period-1 orbit at Omega = {} rad/s \
                 (period-2 orbits exist only past a period-doubling point; `cargo xtask branches` lists them)",
                args.omega
            )
        })?
    };
    let orbit = newton::orbit(&hb, &p, args.omega);
    let stab_settings = match preset {
        Preset::Paper => StabilitySettings::paper(),
        Preset::Converged => StabilitySettings::accurate(),
    };
    let stab = orbit_stability(hb.system(), &orbit, &stab_settings)?;
    let err = error_estimate(&hb, &p, args.omega)?;
    log::info!(
        "Omega = {} rad/s: {} Newton iterations, residual {:.3e} N, error estimate {:?}",
        args.omega,
        rep.iterations,
        rep.residual_norm,
        err
    );
    let mut point = point_json(
        hb.system(),
        &orbit,
        &stab,
        rep.iterations,
        rep.residual_norm,
        Some(&err),
        args.cage_multipliers,
    );
    let disc = hb.discretisation();
    point.period = Some(hb.period());
    point.harmonics = Some(disc.harmonics);
    point.samples = Some(disc.samples);
    if let Some(dir) = &args.plot {
        crate::plot::orbit_plots(dir, &orbit)?;
    }
    if args.json {
        let text = serde_json::to_string_pretty(&point)?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "Period-{} orbit at Omega = {} rad/s ({} preset: {} harmonics of omega_f = {:.6} rad/s, {} samples)",
        hb.period(), args.omega, preset.name(), disc.harmonics, orbit.omega_f(), disc.samples
    );
    println!(
        "Newton: {} iterations, residual {:.3e} N",
        rep.iterations, rep.residual_norm
    );
    println!(
        "Error estimate (doubled H and N): mean {:.2e}, first harmonic {:.2e} relative; {:.2e} m absolute",
        err.mean, err.first_harmonic, err.absolute
    );
    println!(
        "{:>3} {:>17} {:>17} {:>17} {:>17}",
        "k", "x cos", "x sin", "y cos", "y sin"
    );
    println!(
        "{:>3} {:>17.10e} {:>17} {:>17.10e} {:>17}",
        0,
        orbit.mean(0),
        "",
        orbit.mean(1),
        ""
    );
    let (xc, xs, yc, ys) = (orbit.cos(0), orbit.sin(0), orbit.cos(1), orbit.sin(1));
    for k in 0..disc.harmonics {
        println!(
            "{:>3} {:>17.10e} {:>17.10e} {:>17.10e} {:>17.10e}",
            k + 1,
            xc[k],
            xs[k],
            yc[k],
            ys[k]
        );
    }
    println!("peak x = {:.10e} m", orbit.peak(0));
    println!(
        "Floquet multipliers over {} ball passage(s) ({}):",
        hb.period(),
        point.floquet.method
    );
    for m in &stab.multipliers.values {
        println!("  {:+.10} {:+.10}i   |mu| = {:.10}", m.re, m.im, m.norm());
    }
    if args.cage_multipliers {
        println!("over the cage period 2 pi / Omega:");
        for m in &cont::stability::cage_multipliers(hb.system(), &orbit, &stab.multipliers).values {
            println!("  {:+.10e} {:+.10e}i", m.re, m.im);
        }
    }
    println!(
        "{}; Hsu vs Magnus-4 difference {:.2e}, Magnus-4 error estimate {:.2e}",
        if stab.stable() { "stable" } else { "unstable" },
        stab.method_difference.unwrap_or(f64::NAN),
        stab.accurate_error.unwrap_or(f64::NAN)
    );
    let _ = hb.system().ndof();
    Ok(())
}
