//! Time-domain jobs: one speed, and the sweep up and down: typed results, no files.

use crate::error::{Context, Result};
use hb_core::models::Model;
use hb_core::System;
use sim::{amplitude_spectrum, classify_motion, Classified, Motion, Poincare, Simulator, Until};

/// Integration settings shared by `simulate` and `sweep`.
#[derive(Debug, Clone, Copy)]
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

    fn until(&self) -> Until {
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
fn start_state(model: &Model) -> Vec<f64> {
    let mut y = model.static_guess();
    y.resize(2 * model.ndof(), 0.0);
    y
}

/// One speed's motion.
pub struct Simulation {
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
