//! Periodic-orbit branches of an HB system along `Omega`: stability at every point, special
//! points, and switching onto the period-doubled branches.

use hb_core::newton::{self, NewtonReport, NewtonSettings};
use hb_core::{Discretisation, HarmonicBalance, HbError, System};
use nalgebra::DMatrix;

pub use hb_core::layout::{odd_fraction, odd_indices, rebase};

/// The direction of the period-doubled branch at a doubled orbit `p2` (odd harmonics zero):
/// the right singular vector of the odd-harmonic block of `dR/dP` with the smallest singular
/// value, scattered into the full vector (unit max-norm). At a period-doubling point this
/// block is singular and the vector is the Floquet eigenvector of `-1` in the doubled
/// harmonics. Returns the vector and the block's smallest singular value relative to its largest.
pub fn odd_null_direction<S: System>(
    hb: &mut HarmonicBalance<S>,
    p2: &[f64],
    omega: f64,
) -> (Vec<f64>, f64) {
    let lay = hb.layout();
    let n = lay.len();
    let (mut r, mut dw, mut jac) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
    hb.residual_and_jacobian(p2, omega, &mut r, &mut jac, &mut dw);
    let odd = odd_indices(lay);
    let block = DMatrix::from_fn(odd.len(), odd.len(), |i, j| jac[(odd[i], odd[j])]);
    let svd = block.svd(false, true);
    let v_t = svd.v_t.expect("requested V^T");
    let sv = &svd.singular_values;
    let imin = (0..sv.len()).fold(0, |b, i| if sv[i] < sv[b] { i } else { b });
    let smax = sv.iter().fold(0.0_f64, |m, v| m.max(*v));
    let mut v = vec![0.0; n];
    for (j, &i) in odd.iter().enumerate() {
        v[i] = v_t[(imin, j)];
    }
    let m = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    v.iter_mut().for_each(|x| *x /= m);
    (v, sv[imin] / smax)
}

/// A period-`2 nu` orbit at `omega` started from the doubled period-`nu` solution `p1` plus a
/// perturbation of the odd (half) harmonics along [`odd_null_direction`]; amplitudes from 1% to
/// 100% of the mean deflection's harmonic scale are tried with both signs. The result is put
/// in the reported phase copy (`xc_1 <= 0`).
///
/// # Errors
/// [`HbError::NewtonDiverged`] (with the last attempt's numbers) when every start fails or
/// falls back onto the period-`nu` orbit.
pub fn period_doubled_orbit<S: System + Clone>(
    hb1: &HarmonicBalance<S>,
    p1: &[f64],
    omega: f64,
    disc2: Discretisation,
    settings: &NewtonSettings,
) -> Result<(HarmonicBalance<S>, Vec<f64>, NewtonReport), HbError> {
    let mut hb2 = hb1.with(2 * hb1.period(), disc2)?;
    let (l1, l2) = (hb1.layout(), hb2.layout());
    let base = rebase(p1, l1, l2, 2);
    let (dir, _) = odd_null_direction(&mut hb2, &base, omega);
    let scale = (1..=l1.harmonics)
        .map(|k| p1[l1.cos(0, k)].hypot(p1[l1.sin(0, k)]))
        .fold(0.0_f64, f64::max)
        .max(1e-3 * p1[l1.mean(0)].abs());
    let mut last = HbError::NewtonDiverged {
        omega,
        iterations: 0,
        residual_norm: f64::NAN,
        step_norm: f64::NAN,
    };
    for amp in [0.05, 0.2, 0.5, 1.0, 2.0] {
        for sign in [1.0, -1.0] {
            let mut p: Vec<f64> = base
                .iter()
                .zip(&dir)
                .map(|(b, d)| b + sign * amp * scale * d)
                .collect();
            match newton::solve(&mut hb2, &mut p, omega, settings) {
                Ok(rep) if odd_fraction(&p, l2) > 1e-6 => {
                    hb_core::orbit::flip_odd_if_positive(l2, &mut p);
                    return Ok((hb2, p, rep));
                }
                Ok(rep) => {
                    last = HbError::NewtonDiverged {
                        omega,
                        iterations: rep.iterations,
                        residual_norm: rep.residual_norm,
                        step_norm: rep.step_norm,
                    };
                }
                Err(e) => last = e,
            }
        }
    }
    Err(last)
}

// ---------------------------------------------------------------------------------------------
// Periodic-orbit continuation.

use floquet::Multipliers;
use nalgebra::Complex;

use crate::engine::{self, Continuation, Point, StepOutcome, TerminationReason};
use crate::stability::{orbit_stability, StabilityReport, StabilitySettings};
use crate::ContError;
use hb_core::Orbit;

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

impl<S> std::fmt::Debug for Parameter<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Parameter::Omega => write!(f, "Omega"),
            Parameter::Model { name, omega, .. } => write!(f, "{name} at Omega = {omega}"),
        }
    }
}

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
            let h = f64::EPSILON.cbrt() * lambda.abs().max(scale);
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
}

/// Kinds of special points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SpecialKind {
    /// Fold (limit point): the tangent's `Omega` component changes sign.
    Fold,
    /// Branch point: the bordered determinant changes sign.
    BranchPoint,
    /// Period doubling: a real multiplier crosses -1.
    PeriodDoubling,
    /// Neimark-Sacker: a complex pair crosses the unit circle.
    NeimarkSacker,
}

impl SpecialKind {
    /// The label of the output files: `fold`, `bp`, `pd`, `ns`.
    pub fn label(self) -> &'static str {
        match self {
            SpecialKind::Fold => "fold",
            SpecialKind::BranchPoint => "bp",
            SpecialKind::PeriodDoubling => "pd",
            SpecialKind::NeimarkSacker => "ns",
        }
    }
}

/// One analysed point of a branch.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchPoint {
    /// The continuation point (unknowns, `Omega`, tangent, ...).
    pub point: Point,
    /// The orbit.
    pub orbit: Orbit,
    /// Its Floquet multipliers and error bars.
    pub stability: StabilityReport,
    /// A-posteriori discretisation error (when the settings ask for it).
    pub error: Option<hb_core::newton::ErrorEstimate>,
}

impl BranchPoint {
    /// The excitation frequency `Omega` of the orbit.
    pub fn omega(&self) -> f64 {
        self.orbit.omega
    }
    /// The continuation parameter's value (`Omega` when continuing in `Omega`).
    pub fn parameter(&self) -> f64 {
        self.point.lambda
    }
}

/// A located special point.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecialPoint {
    /// Kind.
    pub kind: SpecialKind,
    /// The excitation frequency `Omega`.
    pub omega: f64,
    /// The continuation parameter's value (`Omega` when continuing in `Omega`).
    pub parameter: f64,
    /// The critical multiplier.
    pub multiplier: Complex<f64>,
    /// Argument of the critical multiplier (NS only, rad).
    pub angle: Option<f64>,
    /// Whether the location met the tolerance.
    pub located: bool,
    /// Location tolerance in the continuation parameter.
    pub tolerance: f64,
    /// The special point lies between `points[after]` and `points[after + 1]` of its branch.
    pub after: usize,
    /// The located point.
    pub at: BranchPoint,
    /// Test-function value at the located point.
    pub test_value: f64,
}

/// How a branch ended.
#[derive(Debug, Clone, PartialEq)]
pub enum BranchEnd {
    /// Left the parameter range at this bound.
    Range(f64),
    /// Reached the step limit.
    MaxSteps,
    /// Stopped by the caller.
    Stopped,
    /// Closed on itself.
    ClosedLoop,
    /// Returned to the parent period (odd harmonics vanish) at this `Omega`: a PD point of the
    /// parent branch.
    Returned(f64),
    /// The continuation failed; the points so far are kept.
    Failed(ContError),
}

/// Wall time spent in the parts of a computation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// Predictor-corrector steps (HB residuals, Jacobians, factorisations).
    pub continuation: std::time::Duration,
    /// Floquet multipliers of the branch points.
    pub floquet: std::time::Duration,
    /// Location of special points (correctors and multipliers inside the bracket).
    pub location: std::time::Duration,
    /// Branch switching (doubled systems, null vectors, first corrector).
    pub switching: std::time::Duration,
    /// A-posteriori error estimates of the points.
    pub estimates: std::time::Duration,
}

impl std::ops::AddAssign for Timings {
    fn add_assign(&mut self, o: Self) {
        self.continuation += o.continuation;
        self.floquet += o.floquet;
        self.location += o.location;
        self.switching += o.switching;
        self.estimates += o.estimates;
    }
}

/// A continued branch.
#[derive(Debug, Clone)]
pub struct Branch {
    /// Where the time went.
    pub timings: Timings,
    /// Period in ball passages.
    pub period: usize,
    /// Discretisation.
    pub discretisation: Discretisation,
    /// Points in continuation order.
    pub points: Vec<BranchPoint>,
    /// Special points in continuation order.
    pub specials: Vec<SpecialPoint>,
    /// How it ended.
    pub end: BranchEnd,
}

/// Settings of branch computations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchSettings {
    /// Continuation settings (`lambda` is `Omega`).
    pub cont: engine::Settings,
    /// Stability settings at every point.
    pub stability: StabilitySettings,
    /// Location tolerance in the continuation parameter (`1e-7 lambda_scale` by default:
    /// `1e-6` rad/s for the bearing).
    pub omega_tolerance: f64,
    /// Odd-harmonic amplitude of the first point of a switched branch (scaled units).
    pub switch_amplitude: f64,
    /// Cross-check the multipliers with the other Floquet method at every point (by default
    /// only at special points; every point carries the accurate method's own error estimate).
    pub cross_check_every_point: bool,
    /// Give every point an a-posteriori discretisation error (one Newton correction on the
    /// grid with twice the samples).
    pub error_estimates: bool,
}

impl BranchSettings {
    /// Defaults for continuation over `[lambda_min, lambda_max]`, with the scales derived from
    /// the range (see [`BranchSettings::scales_for`] for the unknowns' scale):
    /// `lambda_scale = 10^round(log10((lambda_max - lambda_min) / 50))` (10 rad/s for the
    /// bearing's 480..1000) and the location tolerance `1e-7 lambda_scale`. Powers of ten keep
    /// the path, and so every located point, unchanged under small changes of the inputs.
    pub fn new(omega_min: f64, omega_max: f64) -> Self {
        let width = (omega_max - omega_min).abs();
        let lambda_scale = if width.is_finite() && width > 0.0 {
            power_of_ten((width / 50.0).log10().round())
        } else {
            1.0
        };
        Self {
            cont: engine::Settings {
                ds: 0.2,
                ds_min: 1e-7,
                ds_max: 2.0,
                lambda_min: omega_min,
                lambda_max: omega_max,
                max_steps: 2000,
                tolerance: 1e-9,
                max_corrector_iterations: 8,
                max_angle: 0.3,
                max_lambda_step: f64::INFINITY,
                u_scale: 1e-7,
                lambda_scale,
            },
            stability: StabilitySettings::accurate(),
            omega_tolerance: 1e-7 * lambda_scale,
            switch_amplitude: 0.02,
            cross_check_every_point: false,
            error_estimates: true,
        }
    }

    /// Sets the unknowns' scale from a solution `u0` of layout `lay`:
    /// `u_scale = 10^floor(log10(max(0.01 |means|_inf, |harmonics|_inf)))`. Along a branch the
    /// harmonics move and a static mean barely does, so the scale is that of the harmonics,
    /// but not below 1% of the mean (1e-7 m for the bearing, whose mean deflection is
    /// 2.1e-5 m); 1 when `u0` is zero. Powers of ten keep the path unchanged under small
    /// changes of the model.
    pub fn scales_for(mut self, u0: &[f64], lay: hb_core::Layout) -> Self {
        let (mut mean, mut harm) = (0.0_f64, 0.0_f64);
        for (i, v) in u0.iter().enumerate() {
            if i % lay.block() == 0 {
                mean = mean.max(v.abs());
            } else {
                harm = harm.max(v.abs());
            }
        }
        let m = (0.01 * mean).max(harm);
        self.cont.u_scale = if m > 0.0 && m.is_finite() {
            power_of_ten(m.log10().floor())
        } else {
            1.0
        };
        self
    }
}

/// `10^e` for an integer-valued `e`, as the nearest double (`1e-7` exactly, which
/// `10f64.powf(-7.0)` is not).
fn power_of_ten(e: f64) -> f64 {
    format!("1e{}", e as i32)
        .parse()
        .expect("a decimal power of ten")
}

/// Test functions of one point: fold, branch point (sign), PD, NS.
#[derive(Debug, Clone, Copy)]
struct Tests {
    fold: f64,
    bp: f64,
    pd: f64,
    ns: f64,
}

fn multiplier_tests(m: &Multipliers) -> (f64, f64) {
    // det(M + I) = prod (mu + 1): changes sign when a real multiplier crosses -1.
    let pd = m
        .values
        .iter()
        .fold(Complex::new(1.0, 0.0), |p, mu| p * (mu + 1.0))
        .re;
    // Bialternate product prod_{i<j} (mu_i mu_j - 1): vanishes when a pair has unit product,
    // in particular when a complex pair crosses the unit circle.
    let mut ns = Complex::new(1.0, 0.0);
    for i in 0..m.values.len() {
        for j in i + 1..m.values.len() {
            ns *= m.values[i] * m.values[j] - 1.0;
        }
    }
    (pd, ns.re)
}

fn tests_of(p: &BranchPoint) -> Tests {
    let (pd, ns) = multiplier_tests(&p.stability.multipliers);
    Tests {
        fold: p.point.tangent_lambda(),
        bp: p.point.det_sign,
        pd,
        ns,
    }
}

/// The critical multiplier of a special point.
fn critical(kind: SpecialKind, m: &Multipliers) -> Complex<f64> {
    let target = match kind {
        SpecialKind::PeriodDoubling => Complex::new(-1.0, 0.0),
        SpecialKind::Fold | SpecialKind::BranchPoint => Complex::new(1.0, 0.0),
        SpecialKind::NeimarkSacker => {
            return *m
                .values
                .iter()
                .filter(|v| v.im > 0.0)
                .min_by(|a, b| (a.norm() - 1.0).abs().total_cmp(&(b.norm() - 1.0).abs()))
                .unwrap_or(&m.values[0]);
        }
    };
    *m.values
        .iter()
        .min_by(|a, b| (*a - target).norm().total_cmp(&(*b - target).norm()))
        .expect("multipliers")
}

/// Continues one branch from a converged point, analysing every point (multipliers, error
/// estimate) and detecting and locating special points. A switched branch ends where its odd
/// harmonics vanish, at the nearest of `junctions` (the parent's PD points).
struct Follower<'a, S: System + Clone> {
    settings: &'a BranchSettings,
    cont: Continuation<HbProblem<S>>,
    switched: bool,
    /// For a switched branch: the parent's PD points written in this branch's layout
    /// (`Omega`, odd-free solution). A branch whose odd harmonics pass through zero ends at the
    /// nearest one.
    junctions: Vec<(f64, Vec<f64>)>,
    progress: &'a mut dyn FnMut(f64),
    timings: Timings,
    /// The refined system of the error estimates, built on first use.
    fine: Option<HarmonicBalance<S>>,
}

impl<S: System + Clone> Follower<'_, S> {
    /// Orbit and multipliers of a point; the Hsu cross-check only where `cross_check`.
    fn analyse_with(&mut self, point: Point, cross_check: bool) -> Result<BranchPoint, ContError> {
        let orbit = self.cont.problem_mut().orbit(&point.u, point.lambda)?;
        let hb = &self.cont.problem().hb;
        let settings = StabilitySettings {
            cross_check: cross_check && self.settings.stability.cross_check,
            ..self.settings.stability
        };
        let t0 = std::time::Instant::now();
        let stability = orbit_stability(hb.system(), &orbit, &settings)?;
        self.timings.floquet += t0.elapsed();
        let error = if self.settings.error_estimates {
            let t1 = std::time::Instant::now();
            let lay = hb.layout();
            if self.fine.is_none() {
                self.fine = Some(hb_core::newton::refined(hb)?);
            }
            let fine = self.fine.as_mut().expect("built above");
            if let Parameter::Model { .. } = self.cont.problem().param {
                fine.set_system(hb.system().clone());
            }
            let e = hb_core::newton::error_estimate_on(fine, lay, &point.u, orbit.omega)?;
            self.timings.estimates += t1.elapsed();
            Some(e)
        } else {
            None
        };
        Ok(BranchPoint {
            point,
            orbit,
            stability,
            error,
        })
    }

    fn analyse(&mut self, point: Point) -> Result<BranchPoint, ContError> {
        let all = self.settings.cross_check_every_point;
        self.analyse_with(point, all)
    }

    /// A point at a junction with the parent branch (odd harmonics zero), with the tangent and
    /// orientation of the neighbouring point `near`.
    fn junction_point(&mut self, u: &[f64], omega: f64, near: &Point) -> Point {
        let n = u.len();
        let mut r = vec![0.0; n];
        engine::Problem::residual(self.cont.problem_mut(), u, omega, &mut r);
        Point {
            u: u.to_vec(),
            lambda: omega,
            tangent: near.tangent.clone(),
            iterations: 0,
            residual_norm: r.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
            det_sign: near.det_sign,
            arclength: 0.0,
        }
    }

    fn odd_dot(&self, a: &[f64], b: &[f64]) -> f64 {
        odd_indices(self.cont.problem().hb.layout())
            .iter()
            .map(|&i| a[i] * b[i])
            .sum()
    }

    fn locate(
        &mut self,
        kind: SpecialKind,
        a: &BranchPoint,
        b: &BranchPoint,
        after: usize,
    ) -> Result<SpecialPoint, ContError> {
        let (ta, tb) = (tests_of(a), tests_of(b));
        let pick = |t: &Tests| match kind {
            SpecialKind::Fold => t.fold,
            SpecialKind::BranchPoint => t.bp,
            SpecialKind::PeriodDoubling => t.pd,
            SpecialKind::NeimarkSacker => t.ns,
        };
        let stab = self.settings.stability;
        let tol = self.settings.omega_tolerance;
        let (p, value, located) =
            self.cont
                .locate(&a.point, &b.point, pick(&ta), pick(&tb), tol, |c, p| {
                    Ok::<f64, ContError>(match kind {
                        SpecialKind::Fold => p.tangent_lambda(),
                        SpecialKind::BranchPoint => p.det_sign,
                        _ => {
                            let orbit = c.problem_mut().orbit(&p.u, p.lambda)?;
                            let hb = &c.problem().hb;
                            let s = orbit_stability(
                                hb.system(),
                                &orbit,
                                &StabilitySettings {
                                    cross_check: false,
                                    ..stab
                                },
                            )?;
                            let (pd, ns) = multiplier_tests(&s.multipliers);
                            if kind == SpecialKind::PeriodDoubling {
                                pd
                            } else {
                                ns
                            }
                        }
                    })
                })?;
        let at = self.analyse_with(p, true)?;
        let multiplier = critical(kind, &at.stability.multipliers);
        Ok(SpecialPoint {
            kind,
            omega: at.omega(),
            parameter: at.parameter(),
            multiplier,
            angle: (kind == SpecialKind::NeimarkSacker).then(|| multiplier.arg()),
            located,
            tolerance: tol,
            after,
            at,
            test_value: value,
        })
    }

    /// Special points between two consecutive analysed points.
    fn detect(
        &mut self,
        a: &BranchPoint,
        b: &BranchPoint,
        after: usize,
    ) -> Result<Vec<SpecialPoint>, ContError> {
        let t0 = std::time::Instant::now();
        let (floquet_before, estimates_before) = (self.timings.floquet, self.timings.estimates);
        let found = self.detect_untimed(a, b, after);
        // Multipliers and estimates computed while locating count as location time.
        let spent = t0.elapsed();
        self.timings.floquet = floquet_before;
        self.timings.estimates = estimates_before;
        self.timings.location += spent;
        found
    }

    fn detect_untimed(
        &mut self,
        a: &BranchPoint,
        b: &BranchPoint,
        after: usize,
    ) -> Result<Vec<SpecialPoint>, ContError> {
        let (ta, tb) = (tests_of(a), tests_of(b));
        let mut found = Vec::new();
        if ta.fold * tb.fold < 0.0 {
            found.push(self.locate(SpecialKind::Fold, a, b, after)?);
        }
        if ta.bp * tb.bp < 0.0 {
            found.push(self.locate(SpecialKind::BranchPoint, a, b, after)?);
        }
        if ta.pd * tb.pd < 0.0 {
            found.push(self.locate(SpecialKind::PeriodDoubling, a, b, after)?);
        }
        if ta.ns * tb.ns < 0.0 {
            let sp = self.locate(SpecialKind::NeimarkSacker, a, b, after)?;
            // A pair of real multipliers with unit product (a neutral saddle) also zeroes the
            // bialternate product; only a complex pair on the unit circle is a Neimark-Sacker point.
            if sp.multiplier.im.abs() > 1e-6 && (sp.multiplier.norm() - 1.0).abs() < 1e-4 {
                found.push(sp);
            }
        }
        found.sort_by(|x, y| {
            let sx = (x.parameter - a.parameter()).abs();
            let sy = (y.parameter - a.parameter()).abs();
            sx.total_cmp(&sy)
        });
        Ok(found)
    }

    fn run(mut self, birth: Option<Point>, first: Point) -> Result<Branch, ContError> {
        let hb = &self.cont.problem().hb;
        let (period, discretisation) = (hb.period(), hb.discretisation());
        let mut points = Vec::new();
        if let Some(b) = birth {
            points.push(self.analyse(b)?);
        }
        points.push(self.analyse(first)?);
        let mut specials = Vec::new();
        (self.progress)(points[0].parameter());
        let end = loop {
            let t0 = std::time::Instant::now();
            let stepped = self.cont.step();
            self.timings.continuation += t0.elapsed();
            match stepped {
                Ok(StepOutcome::Point(p)) => {
                    // A point whose analysis fails (multipliers not converged, ...) ends the
                    // branch with the error; the points so far are kept.
                    let b = match self.analyse(p) {
                        Ok(b) => b,
                        Err(e) => break BranchEnd::Failed(e),
                    };
                    let a = points.last().expect("first point").clone();
                    log::debug!(
                        "period {period}: tau_lambda {:.3e} -> {:.3e}, Omega {:.6}, odd-harmonic product {:.3e}, {} corrector iterations, ds {:.3e}, odd fraction {:.3e}, leading |mu| {:.6}",
                        a.point.tangent_lambda(),
                        b.point.tangent_lambda(),
                        b.omega(),
                        self.odd_dot(&a.point.u, &b.point.u),
                        b.point.iterations,
                        self.cont.step_length(),
                        odd_fraction(&b.point.u, self.cont.problem().hb.layout()),
                        b.stability.multipliers.leading().norm()
                    );
                    (self.progress)(b.parameter());
                    if self.switched && self.odd_dot(&a.point.u, &b.point.u) < 0.0 {
                        // Odd harmonics passed through zero: back on the parent branch, at one of
                        // its period-doubling points (a branch point of this system, where the
                        // corrector is singular). End exactly on the nearest parent PD point.
                        let (oa, ob) = (
                            self.odd_dot(&a.point.u, &a.point.u),
                            self.odd_dot(&a.point.u, &b.point.u),
                        );
                        let omega_c =
                            a.parameter() + (b.parameter() - a.parameter()) * oa / (oa - ob);
                        let close = 1e-4 * self.cont.settings().lambda_scale;
                        let near = self
                            .junctions
                            .iter()
                            .min_by(|x, y| (x.0 - omega_c).abs().total_cmp(&(y.0 - omega_c).abs()))
                            .filter(|j| {
                                (j.0 - omega_c).abs()
                                    <= (b.parameter() - a.parameter()).abs().max(close)
                            })
                            .cloned();
                        if let Some((w, u)) = near {
                            let mut end = self.junction_point(&u, w, &a.point);
                            end.arclength = a.point.arclength
                                + (self
                                    .cont
                                    .w(&end)
                                    .iter()
                                    .zip(self.cont.w(&a.point))
                                    .map(|(x, y)| (x - y) * (x - y))
                                    .sum::<f64>())
                                .sqrt();
                            match self.analyse(end) {
                                Ok(e) => points.push(e),
                                Err(e) => break BranchEnd::Failed(e),
                            }
                            break BranchEnd::Returned(w);
                        }
                        break BranchEnd::Returned(omega_c);
                    }
                    let found = match self.detect(&a, &b, points.len() - 1) {
                        Ok(f) => f,
                        Err(e) => break BranchEnd::Failed(e),
                    };
                    specials.extend(found);
                    points.push(b);
                }
                Ok(StepOutcome::Done(reason)) => {
                    break match reason {
                        TerminationReason::LambdaBound { lambda } => BranchEnd::Range(lambda),
                        TerminationReason::MaxSteps => BranchEnd::MaxSteps,
                        TerminationReason::ClosedLoop => BranchEnd::ClosedLoop,
                        TerminationReason::Stopped => BranchEnd::Stopped,
                        TerminationReason::Failed => BranchEnd::Stopped,
                    }
                }
                Err(e) => break BranchEnd::Failed(e),
            }
        };
        Ok(Branch {
            timings: self.timings,
            period,
            discretisation,
            points,
            specials,
            end,
        })
    }
}

/// Follows the branch of `hb`'s period from the solution `u0` at `omega0` towards increasing
/// (`direction > 0`) or decreasing `Omega`.
///
/// # Errors
/// When the start does not converge or the first point's stability fails; later failures end
/// the branch with [`BranchEnd::Failed`] and keep its points.
///
/// # Examples
/// The hardening Duffing oscillator's response through its two folds:
/// ```
/// use cont::branches::{follow, BranchSettings, HbProblem, SpecialKind};
/// use hb_core::models::{Duffing, DuffingParams};
/// use hb_core::{newton, Discretisation, HarmonicBalance};
/// let p = DuffingParams { mass: 1.0, damping: 0.05, stiffness: 1.0, cubic: 0.1, force: 0.1 };
/// let disc = Discretisation { harmonics: 3, samples: 16 };
/// let mut hb = HarmonicBalance::new(Duffing::new(p).unwrap(), 1, disc).unwrap();
/// let mut u = vec![0.0; hb.layout().len()];
/// newton::solve(&mut hb, &mut u, 0.5, &Default::default()).unwrap();
/// let settings = BranchSettings::new(0.5, 2.0).scales_for(&u, hb.layout());
/// let b = follow(HbProblem::in_omega(hb), &u, 0.5, 1.0, &settings, &mut |_| {}).unwrap();
/// let folds = b.specials.iter().filter(|s| s.kind == SpecialKind::Fold).count();
/// assert_eq!(folds, 2);
/// ```
pub fn follow<S: System + Clone>(
    problem: HbProblem<S>,
    u0: &[f64],
    omega0: f64,
    direction: f64,
    settings: &BranchSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<Branch, ContError> {
    let cont = Continuation::new(problem, u0, omega0, direction, settings.cont)?;
    let first = cont.current().clone();
    Follower {
        settings,
        cont,
        switched: false,
        junctions: vec![],
        progress,
        timings: Timings::default(),
        fine: None,
    }
    .run(None, first)
}

/// Switches at the period-doubling point `pd` of a period-`nu` branch onto the period-`2 nu`
/// branch born there and follows it until it leaves the range, returns to a PD point of the
/// period-`nu` branch, closes or reaches the step limit.
///
/// The predictor is the doubled orbit plus `switch_amplitude` along the odd-harmonic null
/// vector of the doubled Jacobian (the Floquet eigenvector of -1 in the doubled harmonics),
/// corrected on the plane of fixed odd amplitude, which excludes the period-`nu` branch. The
/// two signs of the amplitude give the two copies of the same orbit shifted by `nu T_vc`, so
/// one direction covers the branch.
///
/// # Errors
/// When the corrector fails at the first point.
pub fn switch_period_doubling<S: System + Clone>(
    parent: &HbProblem<S>,
    pd: &SpecialPoint,
    parent_pds: &[&SpecialPoint],
    disc2: Discretisation,
    settings: &BranchSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<Branch, ContError> {
    let t_switch = std::time::Instant::now();
    let mut p2 = parent.with(2 * parent.hb.period(), disc2)?;
    let lambda = pd.parameter;
    let base = doubled_solution(parent, &mut p2, &pd.at.point.u, lambda)?;
    let mut junctions = Vec::new();
    for other in parent_pds {
        junctions.push((
            other.parameter,
            doubled_solution(parent, &mut p2, &other.at.point.u, other.parameter)?,
        ));
    }
    p2.prepare(lambda)?;
    let (dir, _) = odd_null_direction(&mut p2.hb, &base, pd.omega);
    let omega = lambda;
    let eps = settings.switch_amplitude;
    let careful = engine::Settings {
        max_lambda_step: 5.0 * eps,
        max_corrector_iterations: 60,
        ..settings.cont
    };
    let mut cont = Continuation::from_point(
        p2,
        Point {
            u: base.clone(),
            lambda: omega,
            tangent: vec![],
            iterations: 0,
            residual_norm: 0.0,
            det_sign: 1.0,
            arclength: 0.0,
        },
        careful,
    )?;
    let wb = cont.scaled(&base, omega);
    let mut normal = cont.scaled(&dir, 0.0);
    let norm = normal.iter().map(|x| x * x).sum::<f64>().sqrt();
    normal.iter_mut().for_each(|x| *x /= norm);
    let guess: Vec<f64> = wb.iter().zip(&normal).map(|(w, v)| w + eps * v).collect();
    let c: f64 = normal.iter().zip(&guess).map(|(v, w)| v * w).sum();
    let mut first = cont.correct(&guess, &normal, c)?;
    first.arclength = cont
        .w(&first)
        .iter()
        .zip(&wb)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    let cont = Continuation::from_point(cont.problem().clone(), first.clone(), settings.cont)?;
    let timings = Timings {
        switching: t_switch.elapsed(),
        ..Timings::default()
    };
    let mut follower = Follower {
        settings,
        cont,
        switched: true,
        junctions,
        progress,
        timings,
        fine: None,
    };
    let birth = follower.junction_point(&base, omega, &first);
    follower.run(Some(birth), first)
}

/// The period-`nu` solution `u` of `parent` written as an odd-free solution of the doubled
/// system `hb2`. Where the doubled discretisation embeds the parent (converged preset) this is
/// exact; otherwise (paper preset) the doubled system is first solved on its odd-free subspace,
/// which the half-period shift leaves invariant.
fn doubled_solution<S: System + Clone>(
    parent: &HbProblem<S>,
    p2: &mut HbProblem<S>,
    u: &[f64],
    lambda: f64,
) -> Result<Vec<f64>, ContError> {
    let mut base = rebase(u, parent.hb.layout(), p2.hb.layout(), 2);
    let (d1, d2) = (parent.hb.discretisation(), p2.hb.discretisation());
    if d2.harmonics < 2 * d1.harmonics || d2.samples != 2 * d1.samples {
        p2.solve(&mut base, lambda, &NewtonSettings::default())?;
    }
    Ok(base)
}

/// A branch of the diagram with its id and origin.
#[derive(Debug, Clone)]
pub struct DiagramBranch {
    /// Id: `p1`, `p2-a`, `p2-b`, `p4-a`, ...
    pub id: String,
    /// Id of the special point it was switched from.
    pub parent: Option<String>,
    /// The branch.
    pub branch: Branch,
}

/// A special point of the diagram with its id.
#[derive(Debug, Clone)]
pub struct DiagramSpecial {
    /// Id: `pd-1`, `fold-1`, ...
    pub id: String,
    /// Branch id.
    pub branch: String,
    /// The point.
    pub special: SpecialPoint,
    /// The branch switched onto from here, or that arrived here.
    pub child: Option<String>,
}

/// The whole branch diagram.
#[derive(Debug, Clone)]
pub struct Diagram {
    /// Where the time went, summed over the branches.
    pub timings: Timings,
    /// Branches, in the order computed.
    pub branches: Vec<DiagramBranch>,
    /// Special points, in the order found.
    pub specials: Vec<DiagramSpecial>,
}

/// Computes the period-1 branch from the solution `u0` at `omega_min` (of `hb1`) up to
/// `omega_max`, then every period-`2 nu` branch born at a period-doubling point of a
/// period-`nu` branch, for `2 nu <= max_period`. A branch that returns to a PD point of its
/// parent ends there and that point is not switched from again.
///
/// `progress` receives the branch id and the `Omega` of every new point.
///
/// # Errors
/// When the period-1 branch cannot start. Failures later end the affected branch (kept, with
/// [`BranchEnd::Failed`]).
pub fn diagram<S: System + Clone>(
    hb1: HbProblem<S>,
    u0: &[f64],
    disc: impl Fn(usize) -> Discretisation,
    max_period: usize,
    settings: &BranchSettings,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Diagram, ContError> {
    let omega0 = settings.cont.lambda_min;
    let mut hbs = vec![hb1.clone()];
    let p1 = follow(hb1, u0, omega0, 1.0, settings, &mut |w| progress("p1", w))?;
    let mut out = Diagram {
        timings: p1.timings,
        branches: vec![],
        specials: vec![],
    };
    let mut counters: std::collections::BTreeMap<&'static str, usize> = Default::default();
    let mut letters: std::collections::BTreeMap<usize, u8> = Default::default();
    let mut label = |out: &mut Diagram, branch_id: &str, b: &Branch| {
        for sp in &b.specials {
            let n = counters.entry(sp.kind.label()).or_insert(0);
            *n += 1;
            out.specials.push(DiagramSpecial {
                id: format!("{}-{}", sp.kind.label(), n),
                branch: branch_id.to_string(),
                special: sp.clone(),
                child: None,
            });
        }
    };
    label(&mut out, "p1", &p1);
    out.branches.push(DiagramBranch {
        id: "p1".into(),
        parent: None,
        branch: p1,
    });
    let mut next = 0;
    while next < out.specials.len() {
        let idx = next;
        next += 1;
        let sp = out.specials[idx].clone();
        if sp.special.kind != SpecialKind::PeriodDoubling || sp.child.is_some() {
            continue;
        }
        let bi = out
            .branches
            .iter()
            .position(|b| b.id == sp.branch)
            .expect("branch of a special point");
        let period = out.branches[bi].branch.period;
        if 2 * period > max_period {
            continue;
        }
        let parent_hb = hbs
            .iter()
            .find(|h| h.hb.period() == period)
            .expect("parent system")
            .clone();
        let letter = letters.entry(2 * period).or_insert(b'a');
        let id = format!("p{}-{}", 2 * period, *letter as char);
        *letter += 1;
        let parent_pds: Vec<&SpecialPoint> = out
            .specials
            .iter()
            .filter(|s| s.branch == sp.branch && s.special.kind == SpecialKind::PeriodDoubling)
            .map(|s| &s.special)
            .collect();
        let branch = match switch_period_doubling(
            &parent_hb,
            &sp.special,
            &parent_pds,
            disc(2 * period),
            settings,
            &mut |w| progress(&id, w),
        ) {
            Ok(b) => b,
            Err(e) => {
                log::warn!(
                    "switching at {} (Omega = {}) failed: {e}",
                    sp.id,
                    sp.special.parameter
                );
                continue;
            }
        };
        if !hbs.iter().any(|h| h.hb.period() == 2 * period) {
            hbs.push(parent_hb.with(2 * period, disc(2 * period))?);
        }
        out.specials[idx].child = Some(id.clone());
        if let BranchEnd::Returned(w) = branch.end {
            // The parent's PD point nearest to the return, not yet used.
            let target = out
                .specials
                .iter()
                .enumerate()
                .filter(|(j, s)| {
                    *j != idx
                        && s.branch == sp.branch
                        && s.special.kind == SpecialKind::PeriodDoubling
                        && s.child.is_none()
                })
                .min_by(|a, b| {
                    (a.1.special.parameter - w)
                        .abs()
                        .total_cmp(&(b.1.special.parameter - w).abs())
                })
                .map(|(j, s)| (j, (s.special.parameter - w).abs()));
            match target {
                Some((j, d)) if d < 1e-3 * settings.cont.lambda_scale => out.specials[j].child = Some(id.clone()),
                _ => log::warn!("{id} returned to period {period} at Omega = {w} away from any located PD point"),
            }
        }
        label(&mut out, &id, &branch);
        out.timings += branch.timings;
        out.branches.push(DiagramBranch {
            id,
            parent: Some(sp.id.clone()),
            branch,
        });
    }
    Ok(out)
}

/// A converged period-`nu` solution at `omega` from a cold start `cold`. When Newton fails
/// there (for example next to a resonance, far from the cold start), cold starts are tried at
/// speeds stepping away from `omega` (by 2% of `omega`, alternately above and below, within
/// `[omega / 2, 2 omega]`), and the first one that converges is continued to `omega` by
/// pseudo-arclength (through any folds on the way).
///
/// # Errors
/// The Newton error at `omega` when no start converges or no continuation reaches `omega`.
pub fn solve_with_fallback<S: System + Clone>(
    hb: &mut HbProblem<S>,
    cold: &[f64],
    omega: f64,
    settings: &BranchSettings,
) -> Result<Vec<f64>, ContError> {
    let mut u = cold.to_vec();
    let first = match hb.solve(&mut u, omega, &NewtonSettings::default()) {
        Ok(_) => return Ok(u),
        Err(e) => e,
    };
    log::info!("cold start failed at Omega = {omega} rad/s ({first}); trying nearby speeds");
    for k in 1..=25 {
        for sign in [1.0, -1.0] {
            let w = omega * (1.0 + sign * 0.02 * k as f64);
            if w <= 0.5 * omega || w >= 2.0 * omega {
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
                    log::info!("reached Omega = {omega} rad/s by continuation from {w} rad/s");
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
