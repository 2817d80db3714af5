//! `hbcont simulate` (one speed in the time domain) and `hbcont sweep` (the
//! brute-force bifurcation diagram and the largest-Lyapunov curve, swept up and down).

use std::path::PathBuf;

use crate::error::{bail, Result};
use hb_core::System;
use indicatif::{ProgressBar, ProgressStyle};

use crate::io::{read_model, to_json, Loaded, Staging};
use crate::jobs::simulate::{simulate, sweep, Settings, Simulation, Sweep};
use crate::wire::{
    nums, Named, Num, PoincareJson, SimulationJson, SweepJson, SweepPoint, SCHEMA_VERSION,
};
use hb_core::models::Model;

/// The options `simulate` and `sweep` share: the transient's cap, the classification and the
/// Lyapunov exponent's error target.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct StatsArgs {
    /// Cap on the transient: it grows past `--transient` in windows of 32 periods until the
    /// last two windows of Poincare points agree.
    #[arg(long, default_value_t = 3000, value_parser = super::count0, allow_negative_numbers = true)]
    pub max_transient: usize,
    /// The largest period tried when classifying the motion (period-1 .. period-K).
    #[arg(long, default_value_t = 16, value_parser = super::count, allow_negative_numbers = true)]
    pub max_motion_period: usize,
    /// Absolute target of the Lyapunov exponent's error (1/s), > 0.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub lyapunov_error: f64,
    /// Relative target of the Lyapunov exponent's error, >= 0.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub lyapunov_relative: f64,
}

impl StatsArgs {
    /// The integration settings with these statistics.
    fn settings(
        &self,
        steps_per_period: usize,
        transient: usize,
        periods: usize,
        max_periods: usize,
        spectrum: bool,
    ) -> Settings {
        Settings {
            steps_per_period,
            transient,
            periods,
            max_periods,
            lyapunov_absolute: self.lyapunov_error,
            lyapunov_relative: self.lyapunov_relative,
            spectrum,
            max_transient: self.max_transient,
            max_motion_period: self.max_motion_period,
        }
    }
}

/// Options of `simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Cage speed Omega (rad/s), > 0.
    #[arg(long, allow_negative_numbers = true)]
    pub omega: f64,
    /// Sampled ball-passage periods (Poincare points), >= 1.
    #[arg(long, default_value_t = 100, value_parser = super::count, allow_negative_numbers = true)]
    pub periods: usize,
    /// Transient ball-passage periods before sampling.
    #[arg(long, default_value_t = 300, value_parser = super::count0, allow_negative_numbers = true)]
    pub transient: usize,
    /// RK4 steps per ball-passage period, >= 1.
    #[arg(long, default_value_t = 256, value_parser = super::count, allow_negative_numbers = true)]
    pub steps_per_period: usize,
    /// Cap on sampled periods: sampling goes on past `--periods` until the Lyapunov
    /// exponent's error is at most max(--lyapunov-error, --lyapunov-relative |exponent|).
    #[arg(long, default_value_t = 20000, value_parser = super::count, allow_negative_numbers = true)]
    pub max_periods: usize,
    /// Settledness, classification and Lyapunov error targets.
    #[command(flatten)]
    pub stats: StatsArgs,
    /// Model file (`--config` is the old name).
    #[arg(long = "model", alias = "config", default_value = crate::io::DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Also compute the full Lyapunov spectrum (2 n exponents) over the sampled periods.
    #[arg(long)]
    pub spectrum: bool,
    /// Write plots (orbit, Poincare map, spectrum) to this folder.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// The Lyapunov error targets: absolute > 0, relative >= 0, both finite.
fn check_targets(absolute: f64, relative: f64) -> Result<()> {
    if !(absolute.is_finite() && absolute > 0.0) {
        bail!("invalid --lyapunov-error {absolute}: must be a finite number > 0 (1/s)");
    }
    if !(relative.is_finite() && relative >= 0.0) {
        bail!("invalid --lyapunov-relative {relative}: must be a finite number >= 0");
    }
    Ok(())
}

fn check(name: &str, omega: f64, periods: usize, steps: usize) -> Result<()> {
    super::check_omega(name, omega)?;
    if periods == 0 {
        bail!("invalid --periods 0: must be an integer >= 1");
    }
    if steps == 0 {
        bail!("invalid --steps-per-period 0: must be an integer >= 1");
    }
    Ok(())
}

/// Bytes one simulation keeps: per sampled period a Poincare point (`2 n` numbers) and per
/// step the displacements (`n + 1` numbers), with the vectors' own overhead.
fn simulation_memory(ndof: usize, periods: usize, steps: usize) -> f64 {
    let (n, p, s) = (ndof as f64, periods as f64, steps as f64);
    8.0 * p * (s * (n + 1.0) + 2.0 * n + 3.0)
}

/// Checks the options of `simulate` against the model before any work.
///
/// # Errors
/// An option out of range, or a run that does not fit in memory.
pub fn check_args(args: &SimulateArgs, loaded: &Loaded) -> Result<()> {
    check("--omega", args.omega, args.periods, args.steps_per_period)?;
    check_targets(args.stats.lyapunov_error, args.stats.lyapunov_relative)?;
    super::check_fits(
        &format!(
            "--periods {} (up to --max-periods {}) x --steps-per-period {}",
            args.periods, args.max_periods, args.steps_per_period
        ),
        simulation_memory(
            loaded.model.dofs.len(),
            args.periods.max(args.max_periods),
            args.steps_per_period,
        ),
    )
}

/// One run's results with its document (what `--json` prints).
pub struct SimulationOut {
    /// The run.
    pub simulation: Simulation,
    /// The `hbcont.simulation` document.
    pub json: SimulationJson,
}

/// Integrates `args` on `bearing` (options checked by [`check_args`]).
///
/// # Errors
/// A diverged or failed integration.
pub fn simulation(args: &SimulateArgs, bearing: &Model) -> Result<SimulationOut> {
    let simulation = simulate(
        bearing,
        args.omega,
        args.stats.settings(
            args.steps_per_period,
            args.transient,
            args.periods,
            args.max_periods,
            args.spectrum,
        ),
    )?;
    let Simulation {
        poincare: p,
        period,
        motion,
        classified,
        spectrum,
        monodromy_exponent,
        lyapunov_spectrum,
    } = &simulation;
    let (p, period) = (p, *period);
    let json = SimulationJson {
        schema: "hbcont.simulation",
        schema_version: SCHEMA_VERSION,
        omega: Num(args.omega),
        transient_periods: p.transient_periods,
        settled: p.settled,
        sampled_periods: p.points.len(),
        steps_per_period: args.steps_per_period,
        motion: motion.clone(),
        distinct_points: classified.distinct_points,
        curve_test: classified.curve_test.map(Num),
        lyapunov: Num(p.lyapunov),
        lyapunov_per_period: Num(p.lyapunov * period),
        lyapunov_error: p
            .lyapunov_error
            .is_finite()
            .then_some(Num(p.lyapunov_error)),
        lyapunov_target: Num(args
            .stats
            .lyapunov_error
            .max(args.stats.lyapunov_relative * p.lyapunov.abs())),
        lyapunov_target_met: p.target_met,
        lyapunov_monodromy: monodromy_exponent.map(Num),
        lyapunov_spectrum: lyapunov_spectrum.as_ref().map(|l| nums(l)),
        poincare: p
            .points
            .iter()
            .map(|v| {
                let n = bearing.ndof();
                let named = |off: usize| {
                    Named(
                        bearing
                            .dofs
                            .iter()
                            .enumerate()
                            .map(|(i, d)| (d.clone(), Num(v[off + i])))
                            .collect(),
                    )
                };
                PoincareJson {
                    q: named(0),
                    qd: named(n),
                }
            })
            .collect(),
        spectrum_frequency: nums(&spectrum.iter().map(|s| s.0).collect::<Vec<_>>()),
        spectrum_amplitude: nums(&spectrum.iter().map(|s| s.1).collect::<Vec<_>>()),
    };
    Ok(SimulationOut { simulation, json })
}

/// Runs `simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let loaded = read_model(&args.config)?;
    check_args(args, &loaded)?;
    let staging = args
        .plot
        .as_deref()
        .map(|dir| Staging::claim(dir, &loaded.inputs))
        .transpose()?;
    let (bearing, loaded_value) = (loaded.model, loaded.value);
    let SimulationOut {
        simulation:
            Simulation {
                poincare: p,
                period,
                motion,
                spectrum,
                ..
            },
        json: out,
    } = simulation(args, &bearing)?;
    if let Some(mut staging) = staging {
        crate::plot::simulation_plots(
            &mut staging,
            args.omega,
            &p,
            &spectrum,
            &motion.clone(),
            &bearing.dofs,
            hb_core::models::file::is_bearing_file(&loaded_value),
        )?;
        staging.commit()?;
    }
    if args.json {
        let bytes = to_json(&out)?;
        print!("{}", String::from_utf8_lossy(&bytes));
        return Ok(());
    }
    println!(
        "Omega = {} rad/s: {} (largest Lyapunov exponent {:.4e} 1/s, {:.4e} per ball passage)",
        args.omega,
        motion.clone(),
        p.lyapunov,
        p.lyapunov * period
    );
    println!(
        "Poincare points (last 8 of {}), x and y in m:",
        p.points.len()
    );
    for v in p.points.iter().rev().take(8).rev() {
        println!("  {:+.10e} {:+.10e}", v[0], v[1]);
    }
    Ok(())
}

/// Options of `sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Lower end (rad/s).
    #[arg(long, default_value_t = 480.0, allow_negative_numbers = true)]
    pub omega_min: f64,
    /// Upper end (rad/s).
    #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
    pub omega_max: f64,
    /// Speed step (rad/s), > 0.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub step: f64,
    /// Transient ball-passage periods at each speed.
    #[arg(long, default_value_t = 300, value_parser = super::count0, allow_negative_numbers = true)]
    pub transient: usize,
    /// Sampled ball-passage periods at each speed, >= 1.
    #[arg(long, default_value_t = 100, value_parser = super::count, allow_negative_numbers = true)]
    pub periods: usize,
    /// RK4 steps per ball-passage period, >= 1.
    #[arg(long, default_value_t = 128, value_parser = super::count, allow_negative_numbers = true)]
    pub steps_per_period: usize,
    /// Cap on sampled periods: sampling goes on past `--periods` until the Lyapunov
    /// exponent's error is at most max(--lyapunov-error, --lyapunov-relative |exponent|); 400
    /// by default, which keeps the default sweep near 30 s.
    #[arg(long, default_value_t = 400, value_parser = super::count, allow_negative_numbers = true)]
    pub max_periods: usize,
    /// Settledness, classification and Lyapunov error targets.
    #[command(flatten)]
    pub stats: StatsArgs,
    /// Model file (`--config` is the old name).
    #[arg(long = "model", alias = "config", default_value = crate::io::DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
    /// Do not overlay the HB branches (saves computing them).
    #[arg(long)]
    pub no_hb: bool,
}

/// Checks the options of `sweep` against the model before any work: the speeds, up.
///
/// # Errors
/// An option out of range, or a sweep that does not fit in memory.
pub fn check_sweep(a: &SweepArgs, bearing: &Model) -> Result<Vec<f64>> {
    if !(a.step.is_finite() && a.step > 0.0) {
        bail!(
            "invalid --step {}: must be a finite number > 0 (rad/s)",
            a.step
        );
    }
    check("--omega-min", a.omega_min, a.periods, a.steps_per_period)?;
    check_targets(a.stats.lyapunov_error, a.stats.lyapunov_relative)?;
    super::check_omega("--omega-max", a.omega_max)?;
    super::check_range(("--omega-min", a.omega_min), ("--omega-max", a.omega_max))?;
    let speeds = ((a.omega_max - a.omega_min) / a.step + 1e-9).floor() + 1.0;
    // Kept per speed and direction: the Poincare x values and a few numbers; meanwhile one
    // simulation per direction.
    let kept = a.periods.max(a.max_periods);
    let per_speed = 8.0 * (kept as f64 + 8.0) + 64.0;
    let need = 2.0 * speeds * per_speed
        + 2.0 * simulation_memory(bearing.dofs.len(), kept, a.steps_per_period);
    super::check_fits(
        &format!(
            "--step {} ({speeds} speeds from {} to {}) with --periods {}",
            a.step, a.omega_min, a.omega_max, a.periods
        ),
        need,
    )?;
    let n = speeds as usize;
    Ok((0..n).map(|i| a.omega_min + i as f64 * a.step).collect())
}

/// A sweep's two directions and its document.
pub struct SweepOut {
    /// Up in speed.
    pub up: Sweep,
    /// Down.
    pub down: Sweep,
    /// The `hbcont.sweep` document.
    pub json: SweepJson,
}

/// Sweeps `up` and back down on `bearing`, the two directions in parallel (rayon), calling
/// `step` after each speed (from either thread).
///
/// # Errors
/// A failed integration.
pub fn sweep_of(
    a: &SweepArgs,
    bearing: &Model,
    up: Vec<f64>,
    step: &(dyn Fn() + Sync),
) -> Result<SweepOut> {
    let down: Vec<f64> = up.iter().rev().copied().collect();
    let t0 = std::time::Instant::now();
    let settings = a.stats.settings(
        a.steps_per_period,
        a.transient,
        a.periods,
        a.max_periods,
        false,
    );
    let (ru, rd) = rayon::join(
        || sweep(bearing, &up, settings, &step),
        || sweep(bearing, &down, settings, &step),
    );
    let (ru, rd) = (ru?, rd?);
    log::info!(
        "sweep of {} speeds x 2 directions in {:.2} s",
        up.len(),
        t0.elapsed().as_secs_f64()
    );
    let to_json_points = |r: &Sweep| -> Vec<SweepPoint> {
        r.iter()
            .map(|(w, x, l, m, e, tr, st)| SweepPoint {
                omega: Num(*w),
                x: nums(x),
                lyapunov: Num(*l),
                lyapunov_error: e.is_finite().then_some(Num(*e)),
                transient_periods: *tr,
                settled: *st,
                motion: m.clone(),
            })
            .collect()
    };
    let json = SweepJson {
        schema: "hbcont.sweep",
        schema_version: SCHEMA_VERSION,
        transient_periods: a.transient,
        sampled_periods: a.periods,
        steps_per_period: a.steps_per_period,
        up: to_json_points(&ru),
        down: to_json_points(&rd),
    };
    Ok(SweepOut {
        up: ru,
        down: rd,
        json,
    })
}

/// Runs `sweep`: the two directions in parallel (rayon), with a progress bar.
pub fn run_sweep(a: &SweepArgs) -> Result<()> {
    let loaded = read_model(&a.config)?;
    let bearing = loaded.model;
    let up = check_sweep(a, &bearing)?;
    let n = up.len();
    let bar = ProgressBar::new(2 * n as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} speeds [{elapsed_precise}, eta {eta}]")
            .expect("template"),
    );
    let mut staging = Staging::claim(&a.out, &loaded.inputs)?;
    let t0 = std::time::Instant::now();
    let SweepOut {
        up: ru,
        down: rd,
        json: doc,
    } = sweep_of(a, &bearing, up, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let bytes = to_json(&doc)?;
    // HB branches for the overlay: stroboscopic x of every orbit at the ball-passage instants.
    let hb = if a.no_hb {
        None
    } else {
        let args = super::branches::BranchesArgs {
            out: a.out.clone(),
            omega_min: Some(a.omega_min),
            omega_max: Some(a.omega_max),
            no_plots: true,
            ..super::branches::BranchesArgs::defaults(a.config.clone())
        };
        Some(super::branches::computed(&args, &mut |_, _| {})?.0)
    };
    staging.write(&a.out.join("sweep.json"), &bytes)?;
    crate::plot::sweep_plots(&mut staging, &a.out, &ru, &rd, hb.as_ref())?;
    staging.commit()?;
    let chaotic = ru.iter().chain(&rd).filter(|r| r.3 == "chaotic").count();
    println!(
        "{} speeds swept up and down in {:.1} s; {} of {} runs chaotic; files in {}",
        n,
        t0.elapsed().as_secs_f64(),
        chaotic,
        2 * n,
        a.out.display()
    );
    Ok(())
}
