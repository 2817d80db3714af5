//! The continuation problem: what a branch needs of the balance it follows ([`BranchProblem`]:
//! orbits, multipliers, error estimates and the refined systems of the error bars), the
//! harmonic balance of a system with the continuation parameter as a lens ([`HbProblem`],
//! [`Parameter`]: `Omega`, or a number of the model rebuilt at every value), and a robust first
//! solution.

use hb_core::newton::{self, ErrorEstimate, NewtonReport, NewtonSettings};
use hb_core::{Balance, Discretisation, HarmonicBalance, HbError, Layout, Orbit, System};
use nalgebra::DMatrix;

use super::BranchSettings;
use crate::engine::{self, Continuation, Point, StepOutcome, TerminationReason};
use crate::stability::{orbit_stability, StabilityReport, StabilitySettings};
use crate::ContError;

/// What the branch follower, the period-doubling switch and the diagram need of the balance
/// they continue, beyond the engine's `R`, `R_u`, `R_lambda`: its orbits and their multipliers,
/// the error estimates and the refined systems of the special points' error bars. The dense
/// harmonic balance ([`HbProblem`], the full monodromy matrix) and a large model's condensed
/// balance ([`crate::large::LargeProblem`], the leading multipliers by Arnoldi) implement it,
/// so detection, location, switching and the diagram's checks are one code for both.
pub trait BranchProblem: engine::Problem + Clone + Send + Sync {
    /// The refined balance of the error estimates and error bars (built once per branch).
    type Refined: Clone + Send + Sync;
    /// Layout of the unknowns.
    fn layout(&self) -> Layout;
    /// The orbits' period in excitation periods.
    fn period(&self) -> usize;
    /// The discretisation.
    fn discretisation(&self) -> Discretisation;
    /// Whether the continuation parameter is `Omega`.
    fn in_omega(&self) -> bool;
    /// `Omega` at the parameter value `lambda`.
    fn omega(&self, lambda: f64) -> f64;
    /// Puts the problem at `lambda` (a model rebuilt in a model parameter).
    ///
    /// # Errors
    /// The rebuild's error.
    fn prepare(&mut self, lambda: f64) -> Result<(), HbError>;
    /// The orbit (every dof) of the solution `u` at `lambda`.
    ///
    /// # Errors
    /// As [`BranchProblem::prepare`].
    fn orbit(&mut self, u: &[f64], lambda: f64) -> Result<Orbit, HbError>;
    /// The multipliers of the solution `u`, whose orbit is `orbit`, under `settings`.
    ///
    /// # Errors
    /// The stability layer's.
    fn stability(
        &self,
        u: &[f64],
        orbit: &Orbit,
        settings: &StabilitySettings,
    ) -> Result<StabilityReport, ContError>;
    /// The same problem for another period and discretisation.
    ///
    /// # Errors
    /// When the balance cannot be built.
    fn with(&self, period: usize, disc: Discretisation) -> Result<Self, HbError>;
    /// Newton at fixed `lambda`.
    ///
    /// # Errors
    /// Newton's.
    fn solve(
        &mut self,
        u: &mut [f64],
        lambda: f64,
        settings: &NewtonSettings,
    ) -> Result<NewtonReport, HbError>;
    /// The balance at `lambda` (for its Jacobian).
    ///
    /// # Errors
    /// As [`BranchProblem::prepare`].
    fn balance_at(&mut self, lambda: f64) -> Result<&mut dyn Balance, HbError>;
    /// The refined balance of the points' error estimates ([`newton::refined_discretisation`]).
    ///
    /// # Errors
    /// When it cannot be built.
    fn refined(&self) -> Result<Self::Refined, HbError>;
    /// The balance with twice the harmonics and twice the samples of the special points' error
    /// bars ([`newton::fully_refined`]); a copy of `estimates` when that is the same one.
    ///
    /// # Errors
    /// When it cannot be built.
    fn refined_fully(&self, estimates: Option<&Self::Refined>) -> Result<Self::Refined, HbError>;
    /// The error estimate of the solution `point` on `fine`, a [`BranchProblem::refined`]
    /// (with the corrector's factorisation where the point has one,
    /// [`newton::error_estimate_with`]).
    ///
    /// # Errors
    /// A singular refined Jacobian, a failed rebuild.
    fn estimate(
        &mut self,
        fine: &mut Self::Refined,
        point: &Point,
    ) -> Result<ErrorEstimate, ContError>;
    /// The first-order shift of the fold `u` at `lambda` on `full`, a
    /// [`BranchProblem::refined_fully`] ([`newton::fold_shift_on`]).
    ///
    /// # Errors
    /// As [`newton::fold_shift_on`].
    fn fold_shift(
        &mut self,
        full: &mut Self::Refined,
        u: &[f64],
        lambda: f64,
    ) -> Result<f64, ContError>;
    /// The multipliers of `u` at `lambda` corrected once on `full`
    /// ([`newton::refined_solution_on`]): what the error bars and the stability notes compare.
    ///
    /// # Errors
    /// A singular refined Jacobian, the stability layer's.
    fn refined_stability(
        &mut self,
        full: &mut Self::Refined,
        u: &[f64],
        lambda: f64,
        settings: &StabilitySettings,
    ) -> Result<StabilityReport, ContError>;
    /// Whether the follower analyses the points (multipliers, error estimates) on a second
    /// thread while the continuation steps: true unless the analysis itself already uses both
    /// cores and most of the memory (the large-model path's Arnoldi).
    fn analysis_alongside(&self) -> bool {
        true
    }
    /// Whether the parameter may take the value `lambda` (an excitation frequency must be
    /// positive; a model number may take any value its model admits).
    fn admits(&self, lambda: f64) -> bool {
        lambda.is_finite()
    }
}

/// A model rebuilt at a value of its parameter (continuation in a model parameter).
pub type Rebuild<S> = std::sync::Arc<dyn Fn(f64) -> Result<S, HbError> + Send + Sync>;

/// The continuation parameter `lambda` (a lens onto one number of the problem): the
/// excitation frequency `Omega`, or a number of the model at a fixed `Omega`.
#[derive(Clone)]
pub enum Parameter<S> {
    /// `lambda = Omega`; `dR/dOmega` is analytic.
    Omega,
    /// `lambda` is a model number (for example a JSON pointer into the model file), `Omega`
    /// fixed. `dR/dlambda` is a central difference with step `eps^(1/3) max(|lambda|, scale)`
    /// (balances the `h^2` truncation error against the `eps / h` rounding error; relative
    /// error about `1e-10` for a smooth residual), or exact where the residual is linear in it.
    Model {
        /// Its name in outputs (the JSON pointer).
        name: String,
        /// The fixed `Omega`.
        omega: f64,
        /// Scale of the parameter (its magnitude at the start, or the range).
        scale: f64,
        /// The model at a value of the parameter.
        build: Rebuild<S>,
    },
}

/// The central difference step of `dR/dlambda` at `lambda` for a parameter of scale `scale`:
/// `eps^(1/3) max(|lambda|, scale)`, the step that balances the difference's `h^2` truncation
/// against its `eps / h` rounding.
pub fn difference_step(lambda: f64, scale: f64) -> f64 {
    f64::EPSILON.cbrt() * lambda.abs().max(scale)
}

impl<S> std::fmt::Debug for Parameter<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Parameter::Omega => write!(f, "Omega"),
            Parameter::Model { name, omega, .. } => write!(f, "{name} at Omega = {omega}"),
        }
    }
}

/// A point whose tangent's `Omega` component is below this (scaled, of a unit tangent) has its
/// error estimated normal to the branch ([`newton::error_estimate_normal`]): at fixed `Omega`
/// the correction there is that of a nearly singular Jacobian.
const STEEP_TANGENT: f64 = 0.1;

/// The HB equations of one period as a continuation [`engine::Problem`] in a [`Parameter`].
#[derive(Debug, Clone)]
pub struct HbProblem<S> {
    /// The harmonic balance (its model is the one at the last prepared parameter).
    pub hb: HarmonicBalance<S>,
    /// The continuation parameter.
    pub param: Parameter<S>,
    at: f64,
    scratch: Vec<f64>,
}

impl<S: System + Clone> HbProblem<S> {
    /// Continuation in `Omega`.
    pub fn in_omega(hb: HarmonicBalance<S>) -> Self {
        Self::new(hb, Parameter::Omega)
    }
    /// Continuation in `param`.
    pub fn new(hb: HarmonicBalance<S>, param: Parameter<S>) -> Self {
        let n = hb.layout().len();
        Self {
            hb,
            param,
            at: f64::NAN,
            scratch: vec![0.0; 2 * n],
        }
    }
    /// `Omega` at the parameter value `lambda`.
    pub fn omega(&self, lambda: f64) -> f64 {
        match &self.param {
            Parameter::Omega => lambda,
            Parameter::Model { omega, .. } => *omega,
        }
    }
    /// Puts the model at `lambda` (a rebuild when continuing in a model parameter).
    ///
    /// # Errors
    /// The rebuild's error, or [`HbError::InvalidParameter`] when the value changes the
    /// model's period or size.
    pub fn prepare(&mut self, lambda: f64) -> Result<(), HbError> {
        let Parameter::Model { build, name, .. } = &self.param else {
            return Ok(());
        };
        if self.at == lambda {
            return Ok(());
        }
        let m = build(lambda)?;
        if m.ndof() != self.hb.system().ndof()
            || m.phase_period() != self.hb.system().phase_period()
        {
            return Err(HbError::InvalidParameter {
                field: name.clone(),
                value: lambda.to_string(),
                allowed:
                    "a value that keeps the model's dofs and period (ball count, harmonic orders)"
                        .into(),
            });
        }
        self.hb.set_system(m);
        self.at = lambda;
        Ok(())
    }
    /// The orbit of `u` at `lambda` (the model is prepared there).
    ///
    /// # Errors
    /// As [`HbProblem::prepare`].
    pub fn orbit(&mut self, u: &[f64], lambda: f64) -> Result<Orbit, HbError> {
        self.prepare(lambda)?;
        Ok(hb_core::newton::orbit(&self.hb, u, self.omega(lambda)))
    }
    /// The same problem for another period and discretisation.
    ///
    /// # Errors
    /// As [`HarmonicBalance::new`].
    pub fn with(&self, period: usize, disc: Discretisation) -> Result<Self, HbError> {
        let mut p = Self::new(self.hb.with(period, disc)?, self.param.clone());
        p.at = self.at;
        Ok(p)
    }
    /// Newton at fixed `lambda`.
    ///
    /// # Errors
    /// As [`newton::solve`].
    pub fn solve(
        &mut self,
        u: &mut [f64],
        lambda: f64,
        settings: &NewtonSettings,
    ) -> Result<NewtonReport, HbError> {
        self.prepare(lambda)?;
        let omega = self.omega(lambda);
        newton::solve(&mut self.hb, u, omega, settings)
    }
}

impl<S: System + Clone> engine::Problem for HbProblem<S> {
    fn dim(&self) -> usize {
        self.hb.layout().len()
    }
    fn residual(&mut self, u: &[f64], lambda: f64, r: &mut [f64]) {
        if self.prepare(lambda).is_err() {
            r.fill(f64::NAN);
            return;
        }
        let omega = self.omega(lambda);
        self.hb.residual(u, omega, r);
    }
    fn jacobian(
        &mut self,
        u: &[f64],
        lambda: f64,
        r: &mut [f64],
        ju: &mut DMatrix<f64>,
        jl: &mut [f64],
    ) {
        if let Parameter::Model { scale, omega, .. } = &self.param {
            let (scale, omega) = (*scale, *omega);
            let h = difference_step(lambda, scale);
            let n = u.len();
            let mut s = std::mem::take(&mut self.scratch);
            let (rp, rm) = s.split_at_mut(n);
            let ok = self.prepare(lambda + h).is_ok() && {
                self.hb.residual(u, omega, rp);
                self.prepare(lambda - h).is_ok()
            };
            if ok {
                self.hb.residual(u, omega, rm);
            }
            for i in 0..n {
                jl[i] = if ok {
                    (rp[i] - rm[i]) / (2.0 * h)
                } else {
                    f64::NAN
                };
            }
            self.scratch = s;
            if self.prepare(lambda).is_err() {
                r.fill(f64::NAN);
                return;
            }
            let mut dw = std::mem::take(&mut self.scratch);
            self.hb.residual_and_jacobian(u, omega, r, ju, &mut dw[..n]);
            self.scratch = dw;
        } else {
            self.hb.residual_and_jacobian(u, lambda, r, ju, jl);
        }
    }
    /// The balance's residual is exact and costs about a third of its residual, Jacobian and
    /// factorisation together.
    fn chord_steps(&self) -> bool {
        true
    }
}

impl<S: System + Clone> HbProblem<S> {
    /// `full` holding the model at `lambda`.
    fn hold(&mut self, full: &mut HarmonicBalance<S>, lambda: f64) -> Result<(), HbError> {
        self.prepare(lambda)?;
        if let Parameter::Model { .. } = self.param {
            full.set_system(self.hb.system().clone());
        }
        Ok(())
    }
}

impl<S: System + Clone> BranchProblem for HbProblem<S> {
    /// Omega must be positive; a model number may take any finite value (its model says
    /// when one is refused).
    fn admits(&self, lambda: f64) -> bool {
        lambda.is_finite() && (!matches!(self.param, Parameter::Omega) || lambda > 0.0)
    }
    type Refined = HarmonicBalance<S>;
    fn layout(&self) -> Layout {
        self.hb.layout()
    }
    fn period(&self) -> usize {
        self.hb.period()
    }
    fn discretisation(&self) -> Discretisation {
        self.hb.discretisation()
    }
    fn in_omega(&self) -> bool {
        matches!(self.param, Parameter::Omega)
    }
    fn omega(&self, lambda: f64) -> f64 {
        HbProblem::omega(self, lambda)
    }
    fn prepare(&mut self, lambda: f64) -> Result<(), HbError> {
        HbProblem::prepare(self, lambda)
    }
    fn orbit(&mut self, u: &[f64], lambda: f64) -> Result<Orbit, HbError> {
        HbProblem::orbit(self, u, lambda)
    }
    fn stability(
        &self,
        _u: &[f64],
        orbit: &Orbit,
        settings: &StabilitySettings,
    ) -> Result<StabilityReport, ContError> {
        orbit_stability(self.hb.system(), orbit, settings)
    }
    fn with(&self, period: usize, disc: Discretisation) -> Result<Self, HbError> {
        HbProblem::with(self, period, disc)
    }
    fn solve(
        &mut self,
        u: &mut [f64],
        lambda: f64,
        settings: &NewtonSettings,
    ) -> Result<NewtonReport, HbError> {
        HbProblem::solve(self, u, lambda, settings)
    }
    fn balance_at(&mut self, lambda: f64) -> Result<&mut dyn Balance, HbError> {
        HbProblem::prepare(self, lambda)?;
        Ok(&mut self.hb)
    }
    fn refined(&self) -> Result<Self::Refined, HbError> {
        newton::refined(&self.hb)
    }
    fn refined_fully(&self, estimates: Option<&Self::Refined>) -> Result<Self::Refined, HbError> {
        // With the event-driven AFT the error estimates' refined system is this one.
        match estimates.filter(|f| f.discretisation() == newton::fully_refined(&self.hb)) {
            Some(f) => Ok(f.clone()),
            None => newton::refined_fully(&self.hb),
        }
    }
    fn estimate(
        &mut self,
        fine: &mut Self::Refined,
        point: &Point,
    ) -> Result<ErrorEstimate, ContError> {
        self.hold(fine, point.lambda)?;
        let omega = HbProblem::omega(self, point.lambda);
        let n = point.u.len();
        if matches!(self.param, Parameter::Omega)
            && point.tangent.len() == n + 1
            && point.tangent_lambda().abs() < STEEP_TANGENT
        {
            return Ok(newton::error_estimate_normal(
                fine,
                self.hb.layout(),
                &point.u,
                omega,
                &point.tangent[..n],
            )?);
        }
        // Without factors the solve declines at once and the block is factorised.
        let coarse = |y: &[f64]| point.solve_jacobian(y);
        Ok(newton::error_estimate_with(
            fine,
            self.hb.layout(),
            &point.u,
            omega,
            Some(&coarse),
        )?)
    }
    fn fold_shift(
        &mut self,
        full: &mut Self::Refined,
        u: &[f64],
        lambda: f64,
    ) -> Result<f64, ContError> {
        self.hold(full, lambda)?;
        let omega = HbProblem::omega(self, lambda);
        Ok(newton::fold_shift_on(full, self.hb.layout(), u, omega)?)
    }
    fn refined_stability(
        &mut self,
        full: &mut Self::Refined,
        u: &[f64],
        lambda: f64,
        settings: &StabilitySettings,
    ) -> Result<StabilityReport, ContError> {
        self.hold(full, lambda)?;
        let omega = HbProblem::omega(self, lambda);
        let (refined, _) = newton::refined_solution_on(full, self.hb.layout(), u, omega)?;
        let orbit = newton::orbit(full, &refined, omega);
        orbit_stability(full.system(), &orbit, settings)
    }
}

/// A converged period-`nu` solution at `omega` from a cold start `cold`. When Newton fails
/// there (for example next to a resonance, far from the cold start), cold starts are tried at
/// speeds stepping away from `omega` (by 2% of `omega`, alternately above and below, within
/// `[omega / 2, 2 omega]`), and the first one that converges is continued to `omega` by
/// pseudo-arclength (through any folds on the way).
///
/// # Errors
/// The Newton error at `omega` when no start converges or no continuation reaches `omega`.
pub fn solve_with_fallback<P: BranchProblem>(
    hb: &mut P,
    cold: &[f64],
    omega: f64,
    settings: &BranchSettings,
) -> Result<Vec<f64>, ContError> {
    let mut u = cold.to_vec();
    let first = match hb.solve(&mut u, omega, &NewtonSettings::default()) {
        Ok(_) => return Ok(u),
        Err(e) => e,
    };
    log::info!("cold start failed at {omega} ({first}); trying nearby values");
    // Steps of 2 % of the value's scale: its modulus, or a tenth of the range where that is
    // smaller (a start at or near zero), down to half the scale below and up to the scale
    // above; values the problem does not admit (Omega <= 0) are skipped.
    let width = (settings.cont.lambda_max - settings.cont.lambda_min).abs();
    let scale = omega.abs().max(0.1 * width);
    for k in 1..=25 {
        for sign in [1.0, -1.0] {
            let w = omega + sign * 0.02 * k as f64 * scale;
            if w - omega <= -0.5 * scale || w - omega >= scale || !hb.admits(w) {
                continue;
            }
            let mut v = cold.to_vec();
            if hb.solve(&mut v, w, &NewtonSettings::default()).is_err() {
                continue;
            }
            let mut s = settings.cont;
            s.lambda_min = w.min(omega);
            s.lambda_max = w.max(omega);
            // Start strictly inside the range so that the bound at `omega` ends the run.
            let direction = if omega > w { 1.0 } else { -1.0 };
            let Ok(mut c) = Continuation::new(hb.clone(), &v, w, direction, s) else {
                continue;
            };
            while let Ok(StepOutcome::Point(p)) = c.step() {
                if c.termination() == Some(TerminationReason::LambdaBound { lambda: omega }) {
                    log::info!("reached {omega} by continuation from {w}");
                    // Polish at exactly `omega`.
                    let mut u = p.u;
                    hb.solve(&mut u, omega, &NewtonSettings::default())?;
                    return Ok(u);
                }
            }
        }
    }
    Err(first.into())
}
