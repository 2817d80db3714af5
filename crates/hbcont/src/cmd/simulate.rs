//! `hbcont simulate` (one speed in the time domain) and `hbcont sweep` (the
//! brute-force bifurcation diagram and the largest-Lyapunov curve, swept up and down).

use std::path::PathBuf;

use crate::error::Result;
use indicatif::{ProgressBar, ProgressStyle};

use crate::io::{read_model, Staging};
use crate::jobs::branches::{branches, BranchesRequest};
use crate::jobs::simulate::{
    simulate, sweep_both, Settings, SimulateRequest, Simulation, SweepRequest,
};
use crate::wire::{to_json, SimulationJson, SweepJson};

/// The options `simulate` and `sweep` share: the transient's cap, the classification and the
/// Lyapunov exponent's error target.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct StatsArgs {
    /// Cap on the transient: it grows past `--transient` in windows of 32 periods until the
    /// last two windows of Poincare points agree.
    #[arg(long, default_value_t = Settings::SIMULATE.max_transient, value_parser = super::count0, allow_negative_numbers = true)]
    pub max_transient: usize,
    /// The largest period tried when classifying the motion (period-1 .. period-K).
    #[arg(long, default_value_t = Settings::SIMULATE.max_motion_period, value_parser = super::count, allow_negative_numbers = true)]
    pub max_motion_period: usize,
    /// Absolute target of the Lyapunov exponent's error (1/s), > 0.
    #[arg(long, default_value_t = Settings::SIMULATE.lyapunov_absolute, allow_negative_numbers = true)]
    pub lyapunov_error: f64,
    /// Relative target of the Lyapunov exponent's error, >= 0.
    #[arg(long, default_value_t = Settings::SIMULATE.lyapunov_relative, allow_negative_numbers = true)]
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
    /// Excitation frequency Omega (rad/s; a ball bearing's cage speed), > 0.
    #[arg(long, allow_negative_numbers = true)]
    pub omega: f64,
    /// Sampled ball-passage periods (Poincare points), >= 1.
    #[arg(long, default_value_t = Settings::SIMULATE.periods, value_parser = super::count, allow_negative_numbers = true)]
    pub periods: usize,
    /// Transient ball-passage periods before sampling.
    #[arg(long, default_value_t = Settings::SIMULATE.transient, value_parser = super::count0, allow_negative_numbers = true)]
    pub transient: usize,
    /// RK4 steps per ball-passage period, >= 1.
    #[arg(long, default_value_t = Settings::SIMULATE.steps_per_period, value_parser = super::count, allow_negative_numbers = true)]
    pub steps_per_period: usize,
    /// Cap on sampled periods: sampling goes on past `--periods` until the Lyapunov
    /// exponent's error is at most max(--lyapunov-error, --lyapunov-relative |exponent|).
    #[arg(long, default_value_t = Settings::SIMULATE.max_periods, value_parser = super::count, allow_negative_numbers = true)]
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

impl SimulateArgs {
    /// The request these options make.
    pub fn request(&self) -> SimulateRequest {
        SimulateRequest {
            omega: self.omega,
            settings: self.stats.settings(
                self.steps_per_period,
                self.transient,
                self.periods,
                self.max_periods,
                self.spectrum,
            ),
        }
    }
}

/// Runs `simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let loaded = read_model(&args.config)?;
    let req = args.request();
    req.check(&loaded.model)?;
    let staging = args
        .plot
        .as_deref()
        .map(|dir| Staging::claim(dir, &loaded.inputs))
        .transpose()?;
    let (bearing, loaded_value) = (loaded.model, loaded.value);
    let simulation = simulate(&bearing, req.omega, req.settings)?;
    let out = SimulationJson::from(&simulation);
    let Simulation {
        poincare: p,
        period,
        motion,
        spectrum,
        ..
    } = simulation;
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

/// The sweep's defaults.
const SWEEP: SweepRequest = SweepRequest::DEFAULT;

/// Options of `sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Lower end (rad/s).
    #[arg(long, default_value_t = SWEEP.omega_min, allow_negative_numbers = true)]
    pub omega_min: f64,
    /// Upper end (rad/s).
    #[arg(long, default_value_t = SWEEP.omega_max, allow_negative_numbers = true)]
    pub omega_max: f64,
    /// Speed step (rad/s), > 0.
    #[arg(long, default_value_t = SWEEP.step, allow_negative_numbers = true)]
    pub step: f64,
    /// Transient ball-passage periods at each speed.
    #[arg(long, default_value_t = Settings::SWEEP.transient, value_parser = super::count0, allow_negative_numbers = true)]
    pub transient: usize,
    /// Sampled ball-passage periods at each speed, >= 1.
    #[arg(long, default_value_t = Settings::SWEEP.periods, value_parser = super::count, allow_negative_numbers = true)]
    pub periods: usize,
    /// RK4 steps per ball-passage period, >= 1.
    #[arg(long, default_value_t = Settings::SWEEP.steps_per_period, value_parser = super::count, allow_negative_numbers = true)]
    pub steps_per_period: usize,
    /// Cap on sampled periods: sampling goes on past `--periods` until the Lyapunov
    /// exponent's error is at most max(--lyapunov-error, --lyapunov-relative |exponent|); 400
    /// by default, which keeps the default sweep near 30 s.
    #[arg(long, default_value_t = Settings::SWEEP.max_periods, value_parser = super::count, allow_negative_numbers = true)]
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

impl SweepArgs {
    /// The request these options make.
    pub fn request(&self) -> SweepRequest {
        SweepRequest {
            omega_min: self.omega_min,
            omega_max: self.omega_max,
            step: self.step,
            settings: self.stats.settings(
                self.steps_per_period,
                self.transient,
                self.periods,
                self.max_periods,
                false,
            ),
        }
    }
}

/// Runs `sweep`: the two directions in parallel (rayon), with a progress bar.
pub fn run_sweep(a: &SweepArgs) -> Result<()> {
    let loaded = read_model(&a.config)?;
    let bearing = &loaded.model;
    let req = a.request();
    let up = req.speeds(bearing)?;
    let n = up.len();
    let bar = ProgressBar::new(2 * n as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} speeds [{elapsed_precise}, eta {eta}]")
            .expect("template"),
    );
    let mut staging = Staging::claim(&a.out, &loaded.inputs)?;
    let t0 = std::time::Instant::now();
    let both = sweep_both(&req, bearing, &up, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let bytes = to_json(&SweepJson::from(&both))?;
    let (ru, rd) = (&both.up, &both.down);
    // HB branches for the overlay: stroboscopic x of every orbit at the ball-passage instants.
    let hb = if a.no_hb {
        None
    } else {
        let req = BranchesRequest::default().omega_range(a.omega_min, a.omega_max);
        Some(branches(&req, read_model(&a.config)?, &mut |_, _| {})?)
    };
    staging.write(&a.out.join("sweep.json"), &bytes)?;
    let labels = (
        bearing.dofs[0].as_str(),
        hb_core::models::file::is_bearing_file(&loaded.value),
    );
    crate::plot::sweep_plots(&mut staging, &a.out, (ru, rd), hb.as_ref(), labels)?;
    staging.commit()?;
    let chaotic = ru.iter().chain(rd).filter(|r| r.3 == "chaotic").count();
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
