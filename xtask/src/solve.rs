//! `cargo xtask solve`: one periodic orbit at one Omega.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use cont::branches::period_doubled_orbit;
use cont::stability::{orbit_stability, StabilitySettings};
use hb_core::newton::{self, error_estimate};
use hb_core::{HarmonicBalance, Preset};

use crate::io::read_model;
use crate::point::point_json;
use cont::branches::HbProblem;
use hb_core::models::Model;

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
    #[arg(long)]
    pub harmonics: Option<usize>,
    /// Override the preset's period-1 samples per ball passage (period 2 uses twice as many),
    /// > 2 * harmonics.
    #[arg(long)]
    pub samples: Option<usize>,
}

/// A period-2 orbit at `omega` taken from the period-2 branches born at the period-1 PD points
/// (continued over a range containing `omega`), corrected at `omega`. Of several coexisting
/// orbits the first stable one is reported (the others are logged).
fn from_branches(
    hb1: &HarmonicBalance<Model>,
    omega: f64,
    disc2: hb_core::Discretisation,
    preset: Preset,
) -> Result<(HarmonicBalance<Model>, Vec<f64>, newton::NewtonReport)> {
    let (d0, d1) = hb1.system().omega_range.unwrap_or((480.0, 1000.0));
    let (w0, w1) = ((0.9 * omega).min(d0), (1.1 * omega).max(d1));
    let mut hb = hb1.clone();
    let mut u0 = hb.system().cold_start(hb.layout());
    newton::solve(&mut hb, &mut u0, w0, &Default::default())?;
    let mut bs = cont::branches::BranchSettings::new(w0, w1).scales_for(&u0, hb.layout());
    if preset == Preset::Paper {
        bs.stability = StabilitySettings::paper();
    }
    let d = cont::branches::diagram(
        HbProblem::in_omega(hb),
        &u0,
        |p| if p == 1 { hb1.discretisation() } else { disc2 },
        2,
        &bs,
        &mut |_, _| {},
    )?;
    let mut hb2 = hb1.with(2, disc2)?;
    let mut found: Vec<(Vec<f64>, newton::NewtonReport, bool)> = Vec::new();
    for b in d.branches.iter().filter(|b| b.branch.period == 2) {
        for w in b.branch.points.windows(2) {
            let (wa, wb) = (w[0].omega(), w[1].omega());
            if (wa - omega) * (wb - omega) > 0.0 || wa == wb {
                continue;
            }
            let t = (omega - wa) / (wb - wa);
            let mut u: Vec<f64> = w[0]
                .point
                .u
                .iter()
                .zip(&w[1].point.u)
                .map(|(a, b)| a + t * (b - a))
                .collect();
            if let Ok(rep) = newton::solve(&mut hb2, &mut u, omega, &Default::default()) {
                if cont::branches::odd_fraction(&u, hb2.layout()) < 1e-8 {
                    continue;
                }
                hb_core::orbit::flip_odd_if_positive(hb2.layout(), &mut u);
                let dup = found.iter().any(|(v, _, _)| {
                    v.iter()
                        .zip(&u)
                        .all(|(a, b)| (a - b).abs() <= 1e-9 * u[0].abs())
                });
                if !dup {
                    let orbit = newton::orbit(&hb2, &u, omega);
                    let st = orbit_stability(
                        hb2.system(),
                        &orbit,
                        &StabilitySettings {
                            cross_check: false,
                            ..bs.stability
                        },
                    )?;
                    found.push((u, rep, st.stable()));
                }
            }
        }
    }
    log::info!(
        "{} period-2 orbits at Omega = {omega} rad/s on the branches ({} stable)",
        found.len(),
        found.iter().filter(|f| f.2).count()
    );
    let pick = found
        .iter()
        .position(|f| f.2)
        .or(if found.is_empty() { None } else { Some(0) });
    match pick {
        Some(i) => {
            if found.len() > 1 {
                eprintln!("note: {} period-2 orbits coexist at Omega = {omega} rad/s; reporting {} one", found.len(), if found[i].2 { "the stable" } else { "the first" });
            }
            let (u, rep, _) = found.swap_remove(i);
            Ok((hb2, u, rep))
        }
        None => anyhow::bail!(
            "no period-2 orbit at Omega = {omega} rad/s: none near the doubled period-1 orbit, and no period-2 branch \
             born at a period-doubling point of period 1 passes through this speed"
        ),
    }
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
    let loaded = read_model(&args.config)?;
    let si = hb_core::models::file::is_bearing_file(&loaded.value);
    let bearing = loaded.model;
    let settings = newton::NewtonSettings::default();
    let choice = crate::io::discretisation_for(&bearing, preset, args.omega)?;
    let mut disc1 = choice.period1();
    disc1.harmonics = args.harmonics.unwrap_or(disc1.harmonics);
    disc1.samples = args.samples.unwrap_or(disc1.samples);
    let custom = args.harmonics.is_some() || args.samples.is_some();
    let disc2 = if custom {
        hb_core::Discretisation {
            harmonics: 2 * disc1.harmonics,
            samples: 2 * disc1.samples,
        }
    } else {
        choice.period(2, preset)
    };
    let hb1 = HarmonicBalance::new(bearing, 1, disc1)?;
    let cold = hb1.system().cold_start(hb1.layout());
    let mut problem = HbProblem::in_omega(hb1);
    let mut p1 = cont::branches::solve_with_fallback(
        &mut problem,
        &cold,
        args.omega,
        &cont::branches::BranchSettings::new(args.omega / 2.0, args.omega * 2.0),
    )
    .context("period-1 orbit")?;
    let mut hb1 = problem.hb;
    let rep1 = newton::solve(&mut hb1, &mut p1, args.omega, &settings).context("period-1 orbit")?;
    let (hb, p, rep) = if args.period == 1 {
        (hb1, p1, rep1)
    } else {
        match period_doubled_orbit(&hb1, &p1, args.omega, disc2, &settings) {
            Ok(found) => found,
            Err(e) => {
                log::info!("no period-2 orbit next to the doubled period-1 orbit ({e}); following the period-2 branches");
                from_branches(&hb1, args.omega, disc2, preset)?
            }
        }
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
        &hb.system().dofs,
        args.omega,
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
        crate::plot::orbit_plots(dir, &orbit, &hb.system().dofs, si)?;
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
        "Error estimate (samples doubled): mean {:.2e}, first harmonic {:.2e} relative; {:.2e} m absolute",
        err.mean, err.first_harmonic, err.absolute
    );
    let names = &hb.system().dofs;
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
        hb.period(),
        point.floquet.method
    );
    for m in &stab.multipliers.values {
        println!("  {:+.10} {:+.10}i   |mu| = {:.10}", m.re, m.im, m.norm());
    }
    if args.cage_multipliers {
        println!("over the cage period 2 pi / Omega:");
        match cont::stability::cage_multipliers(hb.system(), &orbit, &stab.multipliers) {
            Some(c) => {
                for m in &c.values {
                    println!("  {:+.10e} {:+.10e}i", m.re, m.im);
                }
            }
            None => println!("  (the cage period is not a whole number of orbit periods)"),
        }
    }
    println!(
        "{}; Hsu vs Magnus-6 difference {:.2e}, Magnus-6 error estimate {:.2e}",
        if stab.stable() { "stable" } else { "unstable" },
        stab.method_difference.unwrap_or(f64::NAN),
        stab.accurate_error.unwrap_or(f64::NAN)
    );
    Ok(())
}
