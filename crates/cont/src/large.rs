//! The leading Floquet multipliers of an orbit of a large model (a [`Condensed`] balance),
//! without forming the `2n x 2n` monodromy matrix.
//!
//! The variational equation of the whole structure about the orbit is
//!
//! ```text
//! M y'' + (C + Omega G + E C_N(t) E^T) y' + (K + E K_N(t) E^T) y = 0,
//! ```
//!
//! where `K_N = df/dq` and `C_N = df/dq'` are the elements' tangents on the nonlinear dofs
//! (`E` selects them) at the orbit's `q_N(t)`. Each action of the monodromy matrix is one
//! integration of it over the orbit's period by Alexander's three-stage SDIRK method (order 3,
//! L-stable: the stiff, heavily damped modes of a fine mesh are damped, not reflected). Its
//! stages solve `(M + g h C_t + g^2 h^2 K_t) V = r` in second-order form; the constant part is a
//! band matrix in reverse Cuthill-McKee order factorised once per step size, and the
//! time-varying part on the nonlinear dofs enters by the Sherman-Morrison-Woodbury identity
//! through a matrix of their size. Each action integrates with `m`, `2m` and `4m` steps (on
//! meshes graded towards the switching times, nested) and extrapolates twice, order 3 to 4
//! (`(8 y_2m - y_m) / 7`, and the same for `4m`/`2m`) to 5 (`(16 r_4m - r_2m) / 15`).
//!
//! Arnoldi's method ([`floquet::arnoldi`]) on the order-5 action gives the multipliers of
//! largest modulus. Their error estimate is the larger of Arnoldi's (residual times
//! condition number) and the distance between them and the eigenvalues of the finer order-4
//! action in the same Krylov space (that action's error: an upper estimate where the
//! extrapolation is asymptotic). The acceptance rule doubles `m` while the estimate exceeds
//! the tolerance, as the small-model path does.
//!
//! Reference: R. Alexander, "Diagonally implicit Runge-Kutta methods for stiff O.D.E.'s",
//! SIAM J. Numer. Anal. 14 (1977), table 6 (`gamma = 0.4358665215`).

use floquet::arnoldi::{self, Arnoldi};
use floquet::{Multipliers, Stability};
use hb_core::banded::{reverse_cuthill_mckee, BandLu, BandMatrix};
use hb_core::newton::{self, ErrorEstimate, NewtonReport, NewtonSettings};
use hb_core::{Balance, Condensed, Discretisation, HbError, Layout, Orbit, System};
use nalgebra::DMatrix;

use crate::branches::BranchProblem;
use crate::stability::{StabilityReport, StabilitySettings};
use crate::ContError;

/// Settings of the large-model stability.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LargeStability {
    /// Steps of the coarser integration per orbit period (the finer has twice as many).
    pub steps: usize,
    /// Arnoldi's settings (how many multipliers, the Krylov dimension, the residual).
    pub arnoldi: Arnoldi,
    /// The acceptance rule (as `StabilitySettings::multiplier_tolerance`): the estimated
    /// error must be at most this; otherwise the steps are doubled, up to `refinements` times,
    /// and then the multipliers are kept, marked unconverged.
    pub tolerance: f64,
    /// Step doublings tried before the multipliers are marked unconverged.
    pub refinements: usize,
}

impl Default for LargeStability {
    fn default() -> Self {
        Self {
            steps: 400,
            tolerance: 1e-7,
            refinements: 4,
            arnoldi: Arnoldi::default(),
        }
    }
}

/// The leading multipliers of one orbit of a large model.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct LeadingMultipliers {
    /// The multipliers of largest modulus over the orbit's minimal period, modulus descending.
    pub multipliers: Multipliers,
    /// Classification from the leading one.
    pub stability: Stability,
    /// Estimated error of the multipliers (absolute): the larger of the integration's and
    /// Arnoldi's.
    pub error: f64,
    /// The integration's part of it: the distance between the reported values and the
    /// eigenvalues of the finer order-4 extrapolation (`2m`/`4m`) in the same Krylov space.
    pub integration_error: f64,
    /// Arnoldi's part: the largest residual times condition number of a reported value.
    pub arnoldi_error: f64,
    /// Actions of the monodromy matrix (Krylov dimension).
    pub actions: usize,
    /// Steps per period of the three integrations (`m`, `2m`, `4m`; graded towards the
    /// switching times).
    pub steps: (usize, usize, usize),
    /// Whether Arnoldi met its residual tolerance and the error the acceptance rule.
    pub converged: bool,
}

impl LeadingMultipliers {
    /// The multipliers as the stability layer's report (label `arnoldi-sdirk3`, the estimate
    /// as the accurate method's error, its finest step count, no monodromy matrix).
    pub fn report(&self) -> crate::stability::StabilityReport {
        crate::stability::StabilityReport {
            multipliers: self.multipliers.clone(),
            stability: self.stability,
            method: crate::stability::Method::Accurate,
            label: "arnoldi-sdirk3",
            monodromy: None,
            method_difference: None,
            accurate_error: Some(self.error),
            accurate_steps: Some(self.steps.2),
            hsu_steps: None,
            converged: self.converged,
            rotations: Vec::new(),
        }
    }
}

/// A condensed balance in Omega as a continuation problem of the engine and a
/// [`BranchProblem`]: the condensed unknowns are the engine's, so its bordered systems have the
/// nonlinear dofs' size; the orbits are expanded to every dof; the multipliers are the leading
/// ones by Arnoldi ([`leading_multipliers`] under `stability`, with the acceptance tolerance of
/// the branch's stability settings); the error estimates and error bars are computed on
/// condensed balances with the refined discretisations. Where the linear part is singular at
/// some Omega the residual is not finite there (the corrector fails and the step is shortened).
#[derive(Debug, Clone)]
pub struct LargeProblem {
    /// The condensed balance.
    pub cond: Condensed,
    /// The leading multipliers' settings (the tolerance is the branch's).
    pub stability: LargeStability,
}

impl LargeProblem {
    /// Continuation of `cond` in Omega with the default leading-multiplier settings.
    pub fn new(cond: Condensed) -> Self {
        Self {
            cond,
            stability: LargeStability::default(),
        }
    }

    /// A condensed balance of the same model with the discretisation `disc`.
    fn rebuilt(&self, disc: Discretisation) -> Result<Condensed, HbError> {
        Condensed::new(self.cond.model(), self.cond.local().period(), disc)
    }

    fn leading(
        &self,
        cond: &Condensed,
        u: &[f64],
        omega: f64,
        settings: &StabilitySettings,
    ) -> Result<StabilityReport, ContError> {
        let s = LargeStability {
            tolerance: settings.multiplier_tolerance,
            ..self.stability
        };
        Ok(leading_multipliers(cond, u, omega, &s)?.report())
    }
}

impl crate::engine::Problem for LargeProblem {
    fn dim(&self) -> usize {
        self.cond.layout().len()
    }
    fn residual(&mut self, u: &[f64], lambda: f64, r: &mut [f64]) {
        if self.cond.try_residual(u, lambda, r).is_err() {
            r.fill(f64::NAN);
        }
    }
    fn jacobian(
        &mut self,
        u: &[f64],
        lambda: f64,
        r: &mut [f64],
        ju: &mut DMatrix<f64>,
        jl: &mut [f64],
    ) {
        if self
            .cond
            .try_residual_and_jacobian(u, lambda, r, ju, jl)
            .is_err()
        {
            r.fill(f64::NAN);
        }
    }
    /// The condensed residual's round-off floor can lie above the engine's tolerance: the
    /// linear dofs' solve is as ill-conditioned as the structure is near a resonance of its
    /// own, and the 1000-dof chain's period-2 residual stays at 1e-9 N (period 1: 1e-11 N),
    /// the corrector's scaled step at about 1e-8. A point there is still accurate to 1e-6 of
    /// the scale of its coefficients, far inside its discretisation error.
    fn stall_tolerance(&self, _u_scale: f64, _lambda_scale: f64) -> f64 {
        1e-6
    }
}

impl BranchProblem for LargeProblem {
    type Refined = Condensed;
    /// The leading multipliers already take both cores (the three step counts of each
    /// action) and most of the memory: one point at a time, right after its step.
    fn analysis_alongside(&self) -> bool {
        false
    }
    /// The large-model path continues in Omega, which must be positive.
    fn admits(&self, lambda: f64) -> bool {
        lambda.is_finite() && lambda > 0.0
    }
    fn layout(&self) -> Layout {
        self.cond.layout()
    }
    fn period(&self) -> usize {
        self.cond.local().period()
    }
    fn discretisation(&self) -> Discretisation {
        self.cond.local().discretisation()
    }
    fn in_omega(&self) -> bool {
        true
    }
    fn omega(&self, lambda: f64) -> f64 {
        lambda
    }
    fn prepare(&mut self, _lambda: f64) -> Result<(), HbError> {
        Ok(())
    }
    fn orbit(&mut self, u: &[f64], lambda: f64) -> Result<Orbit, HbError> {
        let coeffs = self.cond.expand(u, lambda)?;
        Ok(Orbit {
            omega: lambda,
            period: self.cond.local().period(),
            layout: self.cond.full_layout(),
            coeffs,
            rho: self.cond.local().rho(),
        })
    }
    fn stability(
        &self,
        u: &[f64],
        orbit: &Orbit,
        settings: &StabilitySettings,
    ) -> Result<StabilityReport, ContError> {
        self.leading(&self.cond, u, orbit.omega, settings)
    }
    fn with(&self, period: usize, disc: Discretisation) -> Result<Self, HbError> {
        Ok(Self {
            cond: Condensed::new(self.cond.model(), period, disc)?,
            stability: self.stability,
        })
    }
    fn solve(
        &mut self,
        u: &mut [f64],
        lambda: f64,
        settings: &NewtonSettings,
    ) -> Result<NewtonReport, HbError> {
        newton::solve(&mut self.cond, u, lambda, settings)
    }
    fn balance_at(&mut self, _lambda: f64) -> Result<&mut dyn Balance, HbError> {
        Ok(&mut self.cond)
    }
    fn refined(&self) -> Result<Self::Refined, HbError> {
        let local = self.cond.local();
        let events = local.event_quadrature().is_some();
        self.rebuilt(newton::refined_discretisation(
            local.discretisation(),
            events,
        ))
    }
    fn refined_fully(&self, estimates: Option<&Self::Refined>) -> Result<Self::Refined, HbError> {
        let full = newton::fully_refined(self.cond.local());
        match estimates.filter(|f| f.local().discretisation() == full) {
            Some(f) => Ok(f.clone()),
            None => self.rebuilt(full),
        }
    }
    fn estimate(
        &mut self,
        fine: &mut Self::Refined,
        point: &crate::engine::Point,
    ) -> Result<ErrorEstimate, ContError> {
        Ok(newton::error_estimate_on(
            fine,
            self.cond.layout(),
            &point.u,
            point.lambda,
        )?)
    }
    fn fold_shift(
        &mut self,
        full: &mut Self::Refined,
        u: &[f64],
        lambda: f64,
    ) -> Result<f64, ContError> {
        Ok(newton::fold_shift_on(full, self.cond.layout(), u, lambda)?)
    }
    fn refined_stability(
        &mut self,
        full: &mut Self::Refined,
        u: &[f64],
        lambda: f64,
        settings: &StabilitySettings,
    ) -> Result<StabilityReport, ContError> {
        let (refined, _) = newton::refined_solution_on(full, self.cond.layout(), u, lambda)?;
        self.leading(full, &refined, lambda, settings)
    }
}

/// Alexander's L-stable SDIRK3: `gamma`, the nodes `c` and the lower triangle `a` (the last row
/// is `b`: stiffly accurate).
const GAMMA: f64 = 0.435_866_521_508_459;
fn tableau() -> ([f64; 3], [[f64; 3]; 3]) {
    let g = GAMMA;
    let b1 = -(6.0 * g * g - 16.0 * g + 1.0) / 4.0;
    let b2 = (6.0 * g * g - 20.0 * g + 5.0) / 4.0;
    (
        [g, (1.0 + g) / 2.0, 1.0],
        [[g, 0.0, 0.0], [(1.0 - g) / 2.0, g, 0.0], [b1, b2, g]],
    )
}

/// The linear structure in band order: `M`, `C + Omega G`, `K` as band matrices, and the
/// band positions of the nonlinear dofs.
struct Structure {
    n: usize,
    m: BandMatrix<f64>,
    c: BandMatrix<f64>,
    k: BandMatrix<f64>,
    /// Band position of nonlinear dof `i` (the restricted model's dof `i`).
    at: Vec<usize>,
}

impl Structure {
    fn new(cond: &Condensed, omega: f64) -> Self {
        let model = cond.model();
        let n = model.ndof();
        let mats = cond.matrices();
        let mut graph = vec![Vec::new(); n];
        let nl = cond.dofs();
        for a in mats {
            for (i, j, _) in a.triplet_iter() {
                if i != j {
                    graph[i].push(j);
                    graph[j].push(i);
                }
            }
        }
        for &i in nl {
            for &j in nl {
                if i != j {
                    graph[i].push(j);
                }
            }
        }
        let order = reverse_cuthill_mckee(&graph);
        let mut pos = vec![0; n];
        for (b, &d) in order.iter().enumerate() {
            pos[d] = b;
        }
        let (mut kl, mut ku) = (0, 0);
        for (i, nb) in graph.iter().enumerate() {
            for &j in nb {
                kl = kl.max(pos[i].saturating_sub(pos[j]));
                ku = ku.max(pos[j].saturating_sub(pos[i]));
            }
        }
        // M in its own (often diagonal) band: it is applied four times per step.
        let (mut mkl, mut mku) = (0, 0);
        for (i, j, _) in mats[0].triplet_iter() {
            mkl = mkl.max(pos[i].saturating_sub(pos[j]));
            mku = mku.max(pos[j].saturating_sub(pos[i]));
        }
        let band = |which: &[(usize, f64)], kl: usize, ku: usize| {
            let mut b = BandMatrix::zeros(n, kl, ku);
            for &(w, scale) in which {
                for (i, j, v) in mats[w].triplet_iter() {
                    b.add(pos[i], pos[j], scale * v);
                }
            }
            b
        };
        Self {
            n,
            m: band(&[(0, 1.0)], mkl, mku),
            c: band(&[(1, 1.0), (3, omega)], kl, ku),
            k: band(&[(2, 1.0)], kl, ku),
            at: nl.iter().map(|&d| pos[d]).collect(),
        }
    }
}

/// The tangents on the nonlinear dofs at one stage time and the Woodbury factor
/// `W = (I + T Z)^-1 T`, `T = g h C_N + g^2 h^2 K_N`, `Z = E^T A0^-1 E`.
struct Stage {
    kn: DMatrix<f64>,
    w: DMatrix<f64>,
}

/// One step: its length, `A0 = M + g h C + g^2 h^2 K` factorised, `A0^-1 E` (one column of
/// length `n` per nonlinear dof) and its three stages.
struct Step {
    h: f64,
    lu: BandLu<f64>,
    q0: Vec<Vec<f64>>,
    stages: [Stage; 3],
}

/// The step times over one period: uniform without switching times; with them, each piece
/// between two of them gets steps in proportion to its length (at least two), graded towards
/// both ends by [`floquet::grading`] (the grading of `floquet::magnus`, which keeps the order
/// at the square-root onsets of Hertz contact). `refine` halves every step in
/// `s`, so that the two meshes of the Richardson pair are nested.
fn mesh(period: f64, switching: &[f64], steps: usize, refine: usize) -> Vec<f64> {
    let mut knots: Vec<f64> = switching
        .iter()
        .copied()
        .filter(|t| *t > 0.0 && *t < period)
        .collect();
    knots.sort_by(f64::total_cmp);
    knots.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * period);
    let graded = !knots.is_empty();
    knots.insert(0, 0.0);
    knots.push(period);
    let mut times = vec![0.0];
    for w in knots.windows(2) {
        let len = w[1] - w[0];
        let pieces = if graded {
            ((steps as f64 * len / period).round() as usize).max(2)
        } else {
            steps
        } * refine;
        for i in 1..=pieces {
            let s = i as f64 / pieces as f64;
            let u = if graded { floquet::grading(s) } else { s };
            times.push(if i == pieces { w[1] } else { w[0] + len * u });
        }
    }
    times
}

/// One integration of the variational equation over a mesh of the period.
struct Integrator<'a> {
    s: &'a Structure,
    steps: Vec<Step>,
}

impl<'a> Integrator<'a> {
    fn new(
        s: &'a Structure,
        local: &hb_core::models::Model,
        orbit: &Orbit,
        times: &[f64],
    ) -> Result<Self, ContError> {
        let n = s.n;
        let nn = s.at.len();
        let (c, _) = tableau();
        let (mut q, mut qd) = (vec![0.0; nn], vec![0.0; nn]);
        let (mut f, mut kq, mut kqd) = (vec![0.0; nn], vec![0.0; nn * nn], vec![0.0; nn * nn]);
        let omega = orbit.omega;
        let mut steps = Vec::with_capacity(times.len() - 1);
        for w in times.windows(2) {
            let (t0, h) = (w[0], w[1] - w[0]);
            let gh = GAMMA * h;
            let (kl, ku) = s.k.bandwidths();
            let lu = BandMatrix::zeros(n, kl, ku)
                .combined(&[(&s.m, 1.0), (&s.c, gh), (&s.k, gh * gh)])
                .factor()
                .map_err(|col| ContError::InvalidSetting {
                    field: "mass",
                    value: format!("singular M + g h C + g^2 h^2 K at band column {col}"),
                    allowed: "a positive definite mass matrix".into(),
                })?;
            let mut q0 = Vec::with_capacity(nn);
            for &p in &s.at {
                let mut e = vec![0.0; n];
                e[p] = 1.0;
                lu.solve(&mut e);
                q0.push(e);
            }
            let z = DMatrix::from_fn(nn, nn, |i, j| q0[j][s.at[i]]);
            let mut stage = |ci: f64| -> Result<Stage, ContError> {
                let t = t0 + ci * h;
                orbit.eval(t, &mut q, &mut qd);
                kqd.fill(0.0);
                local.force_and_tangents(omega * t, &q, &qd, &mut f, &mut kq, &mut kqd);
                if kq.iter().chain(kqd.iter()).any(|v| !v.is_finite()) {
                    return Err(ContError::Floquet {
                        omega,
                        error: floquet::FloquetError::NonFinite { t },
                    });
                }
                let kn = DMatrix::from_row_slice(nn, nn, &kq);
                let cn = DMatrix::from_row_slice(nn, nn, &kqd);
                let tm = &cn * gh + &kn * (gh * gh);
                let w = (DMatrix::identity(nn, nn) + &tm * &z)
                    .lu()
                    .solve(&tm)
                    .ok_or(ContError::Singular { lambda: omega })?;
                Ok(Stage { kn, w })
            };
            let stages = [stage(c[0])?, stage(c[1])?, stage(c[2])?];
            steps.push(Step { h, lu, q0, stages });
        }
        Ok(Self { s, steps })
    }

    /// `y += (K + E K_N E^T) x` (or with `C` and `C_N`).
    fn add_tangent(&self, band: &BandMatrix<f64>, local: &DMatrix<f64>, x: &[f64], y: &mut [f64]) {
        band.mul_add(x, y);
        let at = &self.s.at;
        for (i, &pi) in at.iter().enumerate() {
            for (j, &pj) in at.iter().enumerate() {
                y[pi] += local[(i, j)] * x[pj];
            }
        }
    }

    /// Solves `(A0 + E T E^T) x = r` in place (Woodbury with the stage's `W`).
    fn solve(&self, step: &Step, stage: &Stage, r: &mut [f64]) {
        step.lu.solve(r);
        let at = &self.s.at;
        let nn = at.len();
        // E^T x0 first: the correction below overwrites r.
        let mut e = [0.0; 8];
        let small = nn <= e.len();
        let ex: Vec<f64>;
        let ex: &[f64] = if small {
            for (ei, &p) in e.iter_mut().zip(at) {
                *ei = r[p];
            }
            &e[..nn]
        } else {
            ex = at.iter().map(|&p| r[p]).collect();
            &ex
        };
        for (i, q0) in step.q0.iter().enumerate() {
            let ci: f64 = (0..nn).map(|j| stage.w[(i, j)] * ex[j]).sum();
            if ci != 0.0 {
                for (ri, qi) in r.iter_mut().zip(q0) {
                    *ri -= ci * qi;
                }
            }
        }
    }

    /// Advances `(q, v)` over the period in place.
    fn run(&self, q: &mut [f64], v: &mut [f64]) {
        let n = self.s.n;
        let (_, a) = tableau();
        let mut vs = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let mut fs = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let (mut qa, mut b, mut rhs, mut mv) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for step in &self.steps {
            let (h, gh) = (step.h, GAMMA * step.h);
            mv.fill(0.0);
            self.s.m.mul_add(v, &mut mv);
            for i in 0..3 {
                qa.copy_from_slice(q);
                b.copy_from_slice(&mv);
                for j in 0..i {
                    let aij = h * a[i][j];
                    for ((x, y), (vj, fj)) in qa
                        .iter_mut()
                        .zip(b.iter_mut())
                        .zip(vs[j].iter().zip(&fs[j]))
                    {
                        *x += aij * vj;
                        *y += aij * fj;
                    }
                }
                let st = &step.stages[i];
                // rhs = b - g h K_t qa.
                rhs.fill(0.0);
                self.add_tangent(&self.s.k, &st.kn, &qa, &mut rhs);
                for (r, bi) in rhs.iter_mut().zip(&b) {
                    *r = bi - gh * *r;
                }
                self.solve(step, st, &mut rhs);
                // Q_i = qa + g h V_i; F_i = -(K_t Q_i + C_t V_i) = (M V_i - b) / (g h), from
                // the stage equation M V_i = b + g h F_i (one product instead of two).
                vs[i].copy_from_slice(&rhs);
                for (x, vv) in qa.iter_mut().zip(&rhs) {
                    *x += gh * vv;
                }
                let fi = &mut fs[i];
                fi.fill(0.0);
                self.s.m.mul_add(&vs[i], fi);
                for (x, bi) in fi.iter_mut().zip(&b) {
                    *x = (*x - bi) / gh;
                }
            }
            q.copy_from_slice(&qa);
            v.copy_from_slice(&vs[2]);
        }
    }
}

/// The leading multipliers of the orbit `p` (the condensed unknowns) of `cond` at `omega`,
/// under the acceptance rule of [`LargeStability::tolerance`].
///
/// # Errors
/// [`ContError::Floquet`] for non-finite tangents, [`ContError::InvalidSetting`] for a mass
/// matrix that makes the stage matrix singular or a zero step count.
pub fn leading_multipliers(
    cond: &Condensed,
    p: &[f64],
    omega: f64,
    settings: &LargeStability,
) -> Result<LeadingMultipliers, ContError> {
    let mut attempt = *settings;
    let started = std::time::Instant::now();
    for refinement in 0..=settings.refinements {
        let mut got = attempt_multipliers(cond, p, omega, &attempt)?;
        let accepted = got.error <= settings.tolerance;
        got.converged &= accepted;
        if accepted || refinement == settings.refinements {
            if !accepted {
                log::warn!(
                    "leading multipliers at Omega = {omega} not converged: error {:.3e} (tolerance {:.1e}) with {} steps per period after {refinement} doublings, the limit",
                    got.error,
                    settings.tolerance,
                    attempt.steps
                );
            }
            return Ok(got);
        }
        let elapsed = started.elapsed().as_secs_f64();
        if elapsed >= crate::stability::SLOW_POINT_SECONDS {
            log::warn!(
                "leading multipliers at Omega = {omega}: error {:.3e} > {:.1e} after {elapsed:.0} s; doubling to {} steps per period ({} of {} doublings)",
                got.error,
                settings.tolerance,
                2 * attempt.steps,
                refinement + 1,
                settings.refinements
            );
        }
        log::debug!(
            "leading multipliers at Omega = {omega}: error {:.3e} > {:.3e} with {} steps (integration {:.3e}, Arnoldi {:.3e} after {} actions), doubling",
            got.error,
            settings.tolerance,
            attempt.steps,
            got.integration_error,
            got.arnoldi_error,
            got.actions
        );
        attempt.steps *= 2;
    }
    unreachable!("the last refinement returns")
}

/// One attempt of [`leading_multipliers`] with `settings.steps`.
fn attempt_multipliers(
    cond: &Condensed,
    p: &[f64],
    omega: f64,
    settings: &LargeStability,
) -> Result<LeadingMultipliers, ContError> {
    if settings.steps == 0 {
        return Err(ContError::InvalidSetting {
            field: "steps",
            value: "0".into(),
            allowed: "an integer >= 1".into(),
        });
    }
    let s = Structure::new(cond, omega);
    let local = cond.local().system();
    let orbit = hb_core::newton::orbit(cond.local(), p, omega);
    let switching = crate::stability::switching_times(local, &orbit);
    let meshes: Vec<Vec<f64>> = [1, 2, 4]
        .iter()
        .map(|&r| mesh(orbit.duration(), &switching, settings.steps, r))
        .collect();
    let (pair, finest) = rayon::join(
        || {
            rayon::join(
                || Integrator::new(&s, local, &orbit, &meshes[0]),
                || Integrator::new(&s, local, &orbit, &meshes[1]),
            )
        },
        || Integrator::new(&s, local, &orbit, &meshes[2]),
    );
    let (coarse, fine, finest) = (pair.0?, pair.1?, finest?);
    let n = s.n;
    // The velocities scaled by the orbit's frequency, so that both halves of the state are
    // of one size.
    let scale = orbit.omega_f();
    let run = |integ: &Integrator, x: &[f64]| -> Vec<f64> {
        let mut q = x[..n].to_vec();
        let mut v: Vec<f64> = x[n..].iter().map(|v| v * scale).collect();
        integ.run(&mut q, &mut v);
        q.extend(v.iter().map(|v| v / scale));
        q
    };
    let mut images_order4: Vec<Vec<f64>> = Vec::new();
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let start: Vec<f64> = (0..2 * n)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    let ritz =
        arnoldi::leading_eigenvalues::<ContError>(2 * n, &start, &settings.arnoldi, |x, y| {
            // m and 2m steps on one core, 4m on the other (about the same work).
            let ((y1, y2), y4) =
                rayon::join(|| (run(&coarse, x), run(&fine, x)), || run(&finest, x));
            // Order 3 -> 4 (two pairs) -> 5.
            let mut r4 = vec![0.0; 2 * n];
            for i in 0..2 * n {
                let coarse4 = (8.0 * y2[i] - y1[i]) / 7.0;
                r4[i] = (8.0 * y4[i] - y2[i]) / 7.0;
                y[i] = (16.0 * r4[i] - coarse4) / 15.0;
            }
            images_order4.push(r4);
            Ok(())
        })?;
    let multipliers = Multipliers {
        values: ritz.values.clone(),
    };
    if multipliers
        .values
        .iter()
        .any(|v| !v.re.is_finite() || !v.im.is_finite())
    {
        return Err(ContError::Floquet {
            omega,
            error: floquet::FloquetError::Eigen,
        });
    }
    // The finer order-4 action's eigenvalues in the same Krylov space: their distance to the
    // reported order-5 ones estimates the error of the order-4 ones, an upper estimate.
    let order4 = arnoldi::projected_eigenvalues(&ritz.basis, &images_order4);
    let order4 = Multipliers {
        values: order4[..order4.len().min(multipliers.values.len())].to_vec(),
    };
    let integration_error = multipliers.distance(&order4);
    let arnoldi_error = ritz
        .residuals
        .iter()
        .zip(&ritz.conditions)
        .fold(0.0_f64, |a, (r, c)| a.max(r * c));
    Ok(LeadingMultipliers {
        stability: multipliers.stability(),
        multipliers,
        error: integration_error.max(arnoldi_error),
        integration_error,
        arnoldi_error,
        actions: ritz.basis.len(),
        steps: (
            meshes[0].len() - 1,
            meshes[1].len() - 1,
            meshes[2].len() - 1,
        ),
        converged: ritz.converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Continuation of the condensed chain in Omega: every point it accepts is a solution of the
    /// condensed balance (residual), and the point it reaches at 650 rad/s (by a correction on
    /// that Omega) equals Newton's from the cold start there.
    #[test]
    fn continuation_runs_on_the_condensed_balance() {
        use crate::engine::{Continuation, Settings};
        let model = hb_core::models::Chain { n: 5 }.model();
        let disc = hb_core::Discretisation::sampled(8, 128);
        let mut cond = Condensed::new(&model, 1, disc).unwrap();
        let mut p = cond.cold_start().unwrap();
        hb_core::newton::solve(&mut cond, &mut p, 600.0, &Default::default()).unwrap();
        let scale = p.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let settings = Settings {
            ds: 0.5,
            ds_max: 2.0,
            lambda_min: 590.0,
            lambda_max: 700.0,
            max_steps: 200,
            u_scale: scale,
            lambda_scale: 1.0,
            ..Settings::default()
        };
        let mut c =
            Continuation::new(LargeProblem::new(cond.clone()), &p, 600.0, 1.0, settings).unwrap();
        let mut passed = false;
        let mut prev = c.current().clone();
        for _ in 0..200 {
            let point = match c.step() {
                Ok(crate::engine::StepOutcome::Point(p)) => p,
                _ => break,
            };
            let r = c.problem_mut().cond.residual_norm(&point.u, point.lambda);
            assert!(r < 1e-8, "residual {r:e} at {}", point.lambda);
            if point.lambda > 650.0 && prev.lambda <= 650.0 {
                passed = true;
                let at = c.point_at_parameter(&prev, &point, 650.0).unwrap();
                let mut q = cond.cold_start().unwrap();
                hb_core::newton::solve(&mut cond, &mut q, 650.0, &Default::default()).unwrap();
                let d =
                    at.u.iter()
                        .zip(&q)
                        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(d < 1e-9 * scale, "{d:e}");
            }
            prev = point;
        }
        assert!(passed, "reached 650 rad/s");
    }
    use hb_core::models::Chain;
    use hb_core::{newton, Discretisation};

    /// The chain's leading multipliers by Arnoldi on the integrated action equal those of the
    /// full monodromy matrix (adaptive Magnus-6 with breakpoints, the small-model path, at a
    /// tolerance of 1e-13 so that the reference is exact to the digits compared) within the
    /// stated error, and the stated error meets the acceptance rule.
    #[test]
    fn leading_multipliers_match_the_full_monodromy() {
        for (masses, omega) in [(2, 600.0), (5, 600.0), (5, 900.0)] {
            let model = Chain { n: masses }.model();
            let disc = Discretisation::sampled(16, 1024);
            let mut cond = Condensed::new(&model, 1, disc).unwrap();
            let mut p = cond.cold_start().unwrap();
            newton::solve(&mut cond, &mut p, omega, &Default::default()).unwrap();
            let full = cond.expand(&p, omega).unwrap();
            let hb = hb_core::HarmonicBalance::new(model.clone(), 1, disc).unwrap();
            let orbit = newton::orbit(&hb, &full, omega);
            let mut tight = crate::stability::StabilitySettings::default();
            tight.magnus.tolerance = 1e-13;
            tight.magnus.max_steps *= 16;
            let reference = crate::stability::orbit_stability(&model, &orbit, &tight).unwrap();
            let got = leading_multipliers(&cond, &p, omega, &LargeStability::default()).unwrap();
            let want = Multipliers {
                values: reference.multipliers.values[..got.multipliers.values.len()].to_vec(),
            };
            let d = got.multipliers.distance(&want);
            eprintln!(
                "{masses} masses at {omega}: distance {d:.3e}, stated {:.3e} (integration {:.3e}, arnoldi {:.3e}), {} actions, leading {} vs {}",
                got.error,
                got.integration_error,
                got.arnoldi_error,
                got.actions,
                got.multipliers.leading(),
                want.leading()
            );
            assert!(got.converged);
            assert!(
                d <= got.error.max(1e-9),
                "distance {d:e} > stated {:e}",
                got.error
            );
            assert!(got.error <= 1e-7, "stated error {:e}", got.error);
            assert_eq!(got.stability, reference.stability);
        }
    }
}
