//! Time-domain jobs: one speed, and the sweep up and down: typed results, no files.

use super::checks::{check_count, check_omega, check_range};
use crate::error::{bail, Context, Result};
use hb_core::models::Model;
use hb_core::System;
use sim::{amplitude_spectrum, classify_motion, Classified, Motion, Poincare, Simulator, Until};

/// Integration settings shared by `simulate` and `sweep`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// RK4 steps per excitation period.
    pub steps_per_period: usize,
    /// Transient periods.
    pub transient: usize,
    /// Sampled periods (at least; then more until the Lyapunov error meets its target, up to
    /// `max_periods`).
    pub periods: usize,
    /// The cap on sampled periods.
    pub max_periods: usize,
    /// Absolute target of the Lyapunov exponent's error (1/s).
    pub lyapunov_absolute: f64,
    /// Also the full Lyapunov spectrum over the sampled periods (from the final state).
    pub spectrum: bool,
    /// The cap on the transient, grown in windows of 32 periods until settled.
    pub max_transient: usize,
    /// The largest period tried when classifying the motion.
    pub max_motion_period: usize,
    /// Relative target of the Lyapunov exponent's error.
    pub lyapunov_relative: f64,
}

impl Settings {
    /// The command line's `simulate` defaults: 256 RK4 steps per period, 300 transient
    /// periods (grown up to 3000 until settled), 100 to 20000 sampled periods until the
    /// Lyapunov exponent's error is 1 1/s or 1 %, periods up to 16 recognised.
    pub const SIMULATE: Settings = Settings {
        steps_per_period: 256,
        transient: 300,
        periods: 100,
        max_periods: 20000,
        lyapunov_absolute: 1.0,
        spectrum: false,
        max_transient: 3000,
        max_motion_period: 16,
        lyapunov_relative: 0.01,
    };

    /// The command line's `sweep` defaults: as [`Settings::SIMULATE`] with 128 steps per
    /// period and at most 400 sampled periods per speed.
    pub const SWEEP: Settings = Settings {
        steps_per_period: 128,
        max_periods: 400,
        ..Settings::SIMULATE
    };

    /// Checks the settings for `ndof` dofs before any work (counts, targets, memory of
    /// `runs` simulations at once).
    ///
    /// # Errors
    /// A count or target out of range, naming the option.
    fn check(&self) -> Result<()> {
        check_count("--periods", self.periods, 1)?;
        check_count("--steps-per-period", self.steps_per_period, 1)?;
        check_count("--max-periods", self.max_periods, 1)?;
        check_count("--max-motion-period", self.max_motion_period, 1)?;
        let (absolute, relative) = (self.lyapunov_absolute, self.lyapunov_relative);
        if !(absolute.is_finite() && absolute > 0.0) {
            bail!("invalid --lyapunov-error {absolute}: must be a finite number > 0 (1/s)");
        }
        if !(relative.is_finite() && relative >= 0.0) {
            bail!("invalid --lyapunov-relative {relative}: must be a finite number >= 0");
        }
        Ok(())
    }

    /// Bytes one simulation of `ndof` dofs keeps: per sampled period a Poincare point (`2 n`
    /// numbers) and per step the displacements (`n + 1` numbers), with the vectors' own
    /// overhead.
    fn memory(&self, ndof: usize) -> f64 {
        let (n, p, s) = (
            ndof as f64,
            self.periods.max(self.max_periods) as f64,
            self.steps_per_period as f64,
        );
        8.0 * p * (s * (n + 1.0) + 2.0 * n + 3.0)
    }

    /// The class of a run's motion (recurrence within 1e-6 of the state's scale).
    fn classify(&self, p: &Poincare) -> Classified {
        classify_motion(
            &p.points,
            p.lyapunov,
            p.lyapunov_error,
            p.settled,
            p.target_met,
            self.max_motion_period,
            1e-6,
        )
    }

    pub(super) fn until(&self) -> Until {
        Until {
            min_periods: self.periods,
            max_periods: self.max_periods.max(self.periods),
            absolute: self.lyapunov_absolute,
            relative: self.lyapunov_relative,
            settle_window: SETTLE_WINDOW,
            max_transient: self.max_transient.max(self.transient),
        }
    }
}

/// The settledness window (periods): the transient ends when the last two windows of its
/// Poincare points agree ([`sim::settled`]).
pub const SETTLE_WINDOW: usize = 32;

/// The start of a time integration: the static estimate, at rest.
pub(super) fn start_state(model: &Model) -> Vec<f64> {
    let mut y = model.static_guess();
    y.resize(2 * model.ndof(), 0.0);
    y
}

/// What `simulate` computes: the motion at one speed in the time domain, from the static
/// estimate at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateRequest {
    /// Omega (rad/s), > 0.
    pub omega: f64,
    /// The integration and its statistics.
    pub settings: Settings,
}

impl SimulateRequest {
    /// The run at `omega` with the command line's defaults ([`Settings::SIMULATE`]).
    pub fn new(omega: f64) -> Self {
        Self {
            omega,
            settings: Settings::SIMULATE,
        }
    }

    /// Checks the request against `model` before any work.
    ///
    /// # Errors
    /// An option out of range, or a run that does not fit in memory.
    pub fn check(&self, model: &Model) -> Result<()> {
        check_omega("--omega", self.omega)?;
        let s = &self.settings;
        s.check()?;
        crate::memory::check_fits(
            &format!(
                "--periods {} (up to --max-periods {}) x --steps-per-period {}",
                s.periods, s.max_periods, s.steps_per_period
            ),
            s.memory(model.dofs.len()),
        )
    }
}

/// What `sweep` computes: the brute-force diagram, each speed started from the last one's
/// final state, up and down.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRequest {
    /// Lower end (rad/s).
    pub omega_min: f64,
    /// Upper end (rad/s).
    pub omega_max: f64,
    /// Speed step (rad/s), > 0.
    pub step: f64,
    /// The integration and its statistics at every speed.
    pub settings: Settings,
}

impl SweepRequest {
    /// The command line's defaults: 480 to 1000 rad/s in steps of 1 ([`Settings::SWEEP`]).
    pub const DEFAULT: SweepRequest = SweepRequest {
        omega_min: 480.0,
        omega_max: 1000.0,
        step: 1.0,
        settings: Settings::SWEEP,
    };
}

impl Default for SweepRequest {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl SweepRequest {
    /// Checks the request against `model` before any work: the speeds, up.
    ///
    /// # Errors
    /// An option out of range, or a sweep that does not fit in memory.
    pub fn speeds(&self, model: &Model) -> Result<Vec<f64>> {
        let a = self;
        if !(a.step.is_finite() && a.step > 0.0) {
            bail!(
                "invalid --step {}: must be a finite number > 0 (rad/s)",
                a.step
            );
        }
        check_omega("--omega-min", a.omega_min)?;
        a.settings.check()?;
        check_omega("--omega-max", a.omega_max)?;
        check_range(("--omega-min", a.omega_min), ("--omega-max", a.omega_max))?;
        let speeds = ((a.omega_max - a.omega_min) / a.step + 1e-9).floor() + 1.0;
        // Kept per speed and direction: the Poincare x values and a few numbers; meanwhile
        // one simulation per direction.
        let kept = a.settings.periods.max(a.settings.max_periods);
        let per_speed = 8.0 * (kept as f64 + 8.0) + 64.0;
        let need = 2.0 * speeds * per_speed + 2.0 * a.settings.memory(model.dofs.len());
        crate::memory::check_fits(
            &format!(
                "--step {} ({speeds} speeds from {} to {}) with --periods {}",
                a.step, a.omega_min, a.omega_max, a.settings.periods
            ),
            need,
        )?;
        let n = speeds as usize;
        Ok((0..n).map(|i| a.omega_min + i as f64 * a.step).collect())
    }
}

/// One speed's motion.
pub struct Simulation {
    /// The speed (rad/s).
    pub omega: f64,
    /// The settings it ran with.
    pub settings: Settings,
    /// The model's dof names.
    pub dofs: Vec<String>,
    /// Poincare points, samples, Lyapunov exponent, final state.
    pub poincare: Poincare,
    /// The excitation period (s).
    pub period: f64,
    /// The kind of motion.
    pub motion: String,
    /// The class with its evidence.
    pub classified: Classified,
    /// The amplitude spectrum of the samples up to 4 times the excitation frequency.
    pub spectrum: Vec<(f64, f64)>,
    /// For a settled periodic motion of `k` periods: the exact largest Lyapunov exponent,
    /// `ln |mu_1| / (k T)` from the monodromy of the settled orbit (1/s).
    pub monodromy_exponent: Option<f64>,
    /// The full Lyapunov spectrum (1/s, descending), when asked for.
    pub lyapunov_spectrum: Option<Vec<f64>>,
}

/// Integrates `model` at `omega` from the static estimate at rest.
///
/// # Errors
/// As [`Simulator::poincare`].
pub fn simulate(model: &Model, omega: f64, s: Settings) -> Result<Simulation> {
    let mut sim = Simulator::new(model, omega)?;
    let p = sim.poincare_until(
        0.0,
        &start_state(model),
        s.steps_per_period,
        s.transient,
        s.until(),
    )?;
    let period = sim.period();
    let classified = s.classify(&p);
    let motion = classified.motion.label();
    let monodromy_exponent = match classified.motion {
        Motion::Periodic(k) => {
            let m = sim.monodromy(p.t, &p.state, s.steps_per_period, k)?;
            let leading = m
                .complex_eigenvalues()
                .iter()
                .fold(0.0_f64, |a, z| a.max(z.norm()));
            Some(leading.ln() / (k as f64 * period))
        }
        _ => None,
    };
    let lyapunov_spectrum = if s.spectrum {
        Some(
            sim.spectrum(p.t, &p.state, s.steps_per_period, p.points.len())?
                .0,
        )
    } else {
        None
    };
    let dt = period / s.steps_per_period as f64;
    let spectrum = amplitude_spectrum(&p.samples, dt)
        .into_iter()
        .filter(|(w, _)| *w <= 4.0 * model.period_order() as f64 * omega)
        .collect();
    Ok(Simulation {
        omega,
        settings: s,
        dofs: model.dofs.clone(),
        poincare: p,
        period,
        motion,
        classified,
        spectrum,
        monodromy_exponent,
        lyapunov_spectrum,
    })
}

/// The result of one direction of a sweep: `(omega, first-dof Poincare samples, lyapunov,
/// motion, lyapunov error, transient periods used and whether settled)` per speed.
pub type Sweep = Vec<(f64, Vec<f64>, f64, String, f64, usize, bool)>;

/// Sweeps `speeds` in order, each started from the previous speed's final state; `step` is
/// called after each speed.
///
/// # Errors
/// As [`Simulator::poincare`], naming the speed.
pub fn sweep(
    model: &Model,
    speeds: &[f64],
    s: Settings,
    step: &(dyn Fn() + Sync),
) -> Result<Sweep> {
    let mut state = start_state(model);
    let mut out = Vec::with_capacity(speeds.len());
    for &w in speeds {
        let mut sim = Simulator::new(model, w)?;
        let p = sim
            .poincare_until(0.0, &state, s.steps_per_period, s.transient, s.until())
            .with_context(|| format!("sweep at Omega = {w} rad/s"))?;
        state = p.state.clone();
        let motion = s.classify(&p).motion.label();
        out.push((
            w,
            p.points.iter().map(|v| v[0]).collect(),
            p.lyapunov,
            motion,
            p.lyapunov_error,
            p.transient_periods,
            p.settled,
        ));
        step();
    }
    Ok(out)
}

/// Both directions of a sweep.
pub struct SweepBoth {
    /// Up in speed.
    pub up: Sweep,
    /// Down.
    pub down: Sweep,
    /// The settings at every speed.
    pub settings: Settings,
}

/// Sweeps `up` (the speeds of [`SweepRequest::speeds`]) and back down on `model`, the two
/// directions in parallel (rayon), calling `step` after each speed (from either thread).
///
/// # Errors
/// A failed integration.
pub fn sweep_both(
    req: &SweepRequest,
    model: &Model,
    up: &[f64],
    step: &(dyn Fn() + Sync),
) -> Result<SweepBoth> {
    let down: Vec<f64> = up.iter().rev().copied().collect();
    let t0 = std::time::Instant::now();
    let settings = req.settings;
    let (ru, rd) = rayon::join(
        || sweep(model, up, settings, &step),
        || sweep(model, &down, settings, &step),
    );
    let (up_runs, down_runs) = (ru?, rd?);
    log::info!(
        "sweep of {} speeds x 2 directions in {:.2} s",
        up.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(SweepBoth {
        up: up_runs,
        down: down_runs,
        settings,
    })
}
