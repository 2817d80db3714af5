//! A generic pseudo-arclength continuation engine for `R(u, lambda) = 0`, `R: R^n x R -> R^n`.
//!
//! The engine sees only the residual, its Jacobian `R_u` and `R_lambda` ([`Problem`]). It works
//! in scaled variables `w = (u / u_scale, lambda / lambda_scale)`, so that the arclength mixes
//! metres and rad/s sensibly. A step: tangent predictor `w_p = w_k + ds tau_k`; Newton corrector
//! on the bordered system
//!
//! ```text
//! [ R_w    ] dw = - [ R(w)                ]
//! [ tau_k^T]        [ tau_k . (w - w_p)   ]
//! ```
//!
//! then the new tangent from the same bordered matrix (`[R_w; tau_k^T] z = e_{n+1}`). The step
//! length grows after easy corrections, shrinks after hard or failed ones and when the tangent
//! turns by more than `max_angle`. The sign of `det [R_w; tau^T]` is kept at every point: it
//! changes at a simple branch point; the `lambda` component of the tangent changes sign at a fold.
//!
//! Reference: E. L. Allgower & K. Georg, *Introduction to Numerical Continuation Methods*,
//! SIAM 2003, ch. 2 and 8; H. B. Keller (1977).

use nalgebra::{DMatrix, DVector};

use crate::roots::{illinois, End, Located};
use crate::ContError;

/// Chord iterations at most at the end of one correction ([`Problem::chord_steps`]).
const CHORD_ITERATIONS: usize = 2;
/// A chord step larger than this times the Newton step before it is not contracting.
const CHORD_CONTRACTION: f64 = 0.1;

/// A parametrised nonlinear system `R(u, lambda) = 0`.
pub trait Problem {
    /// Number of unknowns `n` (and equations).
    fn dim(&self) -> usize;
    /// The residual `R(u, lambda)`.
    fn residual(&mut self, u: &[f64], lambda: f64, r: &mut [f64]);
    /// The residual, `R_u` (overwritten) and `R_lambda`.
    fn jacobian(
        &mut self,
        u: &[f64],
        lambda: f64,
        r: &mut [f64],
        ju: &mut DMatrix<f64>,
        jl: &mut [f64],
    );
    /// The scaled corrector step below which a corrector that has stopped contracting counts
    /// as converged (its step at least half the previous one, twice running): for a residual
    /// whose round-off floor lies above what [`Settings::tolerance`] asks of the step (a large
    /// model condensed onto a few dofs, whose linear part is ill-conditioned between its dense
    /// resonances). Zero (the default): only the tolerance converges. Asked after each
    /// Jacobian, with the continuation's scales of the unknowns and of lambda.
    fn stall_tolerance(&self, _u_scale: f64, _lambda_scale: f64) -> f64 {
        0.0
    }
    /// Whether the residual at the last Jacobian is at the problem's noise floor (a test
    /// function computed to a known error): a step below [`stall_tolerance`](Self::stall_tolerance)
    /// then converges at once, without waiting for the corrector to stop contracting.
    fn at_noise_floor(&self) -> bool {
        false
    }
    /// Whether a continuation step's corrector may finish with residual-only (chord)
    /// iterations on its last factorisation once Newton converges fast enough that one more
    /// Newton step would already meet the tolerance: for an exact residual much cheaper than
    /// its Jacobian and factorisation. False (the default): Newton to the end. The chord steps
    /// are verified like Newton's (the step below the tolerance); the tangent comes from the
    /// factorisation they used, one Newton step from the solution.
    fn chord_steps(&self) -> bool {
        false
    }
}

mod point;
mod settings;
pub use point::*;
pub use settings::*;

/// Why a continuation ended.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TerminationReason {
    /// The curve left `[lambda_min, lambda_max]`; the last point lies on the bound.
    LambdaBound {
        /// The bound reached.
        lambda: f64,
    },
    /// The step limit was reached.
    MaxSteps,
    /// The curve came back to its first point.
    ClosedLoop,
    /// Stopped by the caller (for example, the branch returned to its parent).
    Stopped,
    /// A step failed with an error (the iterator returned it); the points so far are valid.
    Failed,
}

/// The result of one [`Continuation::step`].
#[derive(Debug, Clone, PartialEq)]
pub enum StepOutcome {
    /// A new point.
    Point(Point),
    /// The continuation has ended.
    Done(TerminationReason),
}

/// A pseudo-arclength continuation in progress: a value you step.
#[derive(Debug, Clone)]
pub struct Continuation<P> {
    problem: P,
    settings: Settings,
    first: Point,
    last: Point,
    ds: f64,
    steps: usize,
    done: Option<TerminationReason>,
    r: Vec<f64>,
    jl: Vec<f64>,
    ju: DMatrix<f64>,
    defer: bool,
    pool: Pool,
}

impl<P: Problem> Continuation<P> {
    /// Starts at `(u0, lambda0)`: corrects `u0` at fixed `lambda0`, then orients the tangent
    /// so that `lambda` first moves with the sign of `direction`.
    ///
    /// # Errors
    /// [`ContError::InvalidSetting`]; [`ContError::CorrectorFailed`] when the start does not
    /// converge.
    pub fn new(
        problem: P,
        u0: &[f64],
        lambda0: f64,
        direction: f64,
        settings: Settings,
    ) -> Result<Self, ContError> {
        settings.validate()?;
        let mut c = Self::bare(problem, settings);
        c.restart(u0, lambda0, direction)?;
        Ok(c)
    }

    /// Starts again, on the same problem in its present state, at `(u0, lambda0)`, as
    /// [`Continuation::new`] starts (a curve found again beyond a point the steps could not
    /// pass).
    ///
    /// # Errors
    /// [`ContError::CorrectorFailed`] when the start does not converge.
    pub fn restart(&mut self, u0: &[f64], lambda0: f64, direction: f64) -> Result<(), ContError> {
        let n = self.problem.dim();
        let fresh = Self::bare_state(n);
        (self.first, self.last) = (fresh.0.clone(), fresh.0);
        (self.ds, self.steps, self.done) = (self.settings.ds, 0, None);
        (self.r, self.jl, self.ju) = (fresh.1, vec![0.0; n], DMatrix::zeros(n, n));
        (self.defer, self.pool) = (false, Pool::default());
        let mut normal = vec![0.0; n + 1];
        normal[n] = 1.0;
        let w0 = self.scaled(u0, lambda0);
        let mut p = self.correct(&w0, &normal, lambda0 / self.settings.lambda_scale)?;
        if direction < 0.0 {
            p.tangent.iter_mut().for_each(|t| *t = -*t);
            p.det_sign = -p.det_sign;
        }
        self.first = p.clone();
        self.last = p;
        Ok(())
    }

    /// The empty point and residual of a continuation of dimension `n` before its start.
    fn bare_state(n: usize) -> (Point, Vec<f64>) {
        (
            Point {
                u: vec![],
                lambda: 0.0,
                tangent: vec![],
                iterations: 0,
                residual_norm: 0.0,
                det_sign: 1.0,
                arclength: 0.0,
                factors: None,
            },
            vec![0.0; n],
        )
    }

    /// Starts from a converged point (for example one found by [`Continuation::correct`] on a
    /// new branch), continuing along its tangent.
    ///
    /// # Errors
    /// [`ContError::InvalidSetting`].
    pub fn from_point(problem: P, point: Point, settings: Settings) -> Result<Self, ContError> {
        settings.validate()?;
        let mut c = Self::bare(problem, settings);
        c.first = point.clone();
        c.last = point;
        Ok(c)
    }

    fn bare(problem: P, settings: Settings) -> Self {
        let n = problem.dim();
        let (empty, r) = Self::bare_state(n);
        Self {
            problem,
            settings,
            first: empty.clone(),
            last: empty,
            ds: settings.ds,
            steps: 0,
            done: None,
            r,
            jl: vec![0.0; n],
            ju: DMatrix::zeros(n, n),
            defer: false,
            pool: Pool::default(),
        }
    }

    /// With `on`, the points of [`Continuation::step`] come without their residual norm
    /// (`residual_norm` NaN): one residual evaluation per step less on the continuation's
    /// thread, for a caller that evaluates it elsewhere (the follower's analysis thread, on its
    /// own copy of the problem: the same number). Every other correction computes it.
    pub fn defer_residual_norm(&mut self, on: bool) {
        self.defer = on;
    }

    /// The problem.
    pub fn problem(&self) -> &P {
        &self.problem
    }
    /// The problem, mutably.
    pub fn problem_mut(&mut self) -> &mut P {
        &mut self.problem
    }
    /// The problem, ending the continuation (to start another on it elsewhere).
    pub fn into_problem(self) -> P {
        self.problem
    }
    /// Turns the current point's tangent round (with its determinant's sign) when it points
    /// against `along` (scaled, `n + 1` entries): the next step then moves along `along`.
    pub fn orient(&mut self, along: &[f64]) {
        let dot: f64 = self
            .last
            .tangent
            .iter()
            .zip(along)
            .map(|(a, b)| a * b)
            .sum();
        if dot < 0.0 {
            self.last.tangent.iter_mut().for_each(|t| *t = -*t);
            self.last.det_sign = -self.last.det_sign;
            if self.steps == 0 {
                self.first = self.last.clone();
            }
        }
    }
    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }
    /// The settings, mutably (for example to change the step limits between phases).
    pub fn settings_mut(&mut self) -> &mut Settings {
        &mut self.settings
    }
    /// The last accepted point.
    pub fn current(&self) -> &Point {
        &self.last
    }
    /// The current step length.
    pub fn step_length(&self) -> f64 {
        self.ds
    }
    /// Why the continuation ended, once it has.
    pub fn termination(&self) -> Option<TerminationReason> {
        self.done
    }
    /// Ends the continuation (the next [`step`](Self::step) returns `Done(Stopped)`).
    pub fn stop(&mut self) {
        self.done.get_or_insert(TerminationReason::Stopped);
    }

    /// Scaled coordinates `w` of `(u, lambda)` ([`Settings::scaled`]).
    pub fn scaled(&self, u: &[f64], lambda: f64) -> Vec<f64> {
        self.settings.scaled(u, lambda)
    }

    /// Scaled coordinates of a point.
    pub fn w(&self, p: &Point) -> Vec<f64> {
        self.scaled(&p.u, p.lambda)
    }

    /// Newton on `R(w) = 0`, `normal . w = c` from `w0` (scaled). The returned point's tangent
    /// satisfies `normal . tangent > 0`; its arclength is left at 0.
    ///
    /// # Errors
    /// [`ContError::CorrectorFailed`] after `max_corrector_iterations`, or on a non-finite or
    /// singular system.
    pub fn correct(&mut self, w0: &[f64], normal: &[f64], c: f64) -> Result<Point, ContError> {
        self.correct_with(w0, normal, c, false, false)
    }

    /// The size of the forces at `u`: `max |J_u u|` with the last Jacobian (the linear forces
    /// the residual balances).
    fn force_scale(&self, u: &[f64]) -> f64 {
        let n = u.len();
        (0..n)
            .map(|i| (0..n).map(|j| self.ju[(i, j)] * u[j]).sum::<f64>().abs())
            .fold(0.0_f64, f64::max)
    }

    /// The corrector's right-hand side at `w`: the last residual (`self.r`) and the plane's
    /// equation `normal . w - c`.
    fn bordered_rhs(&self, normal: &[f64], w: &[f64], c: f64) -> DVector<f64> {
        let n = self.r.len();
        let mut rhs = DVector::zeros(n + 1);
        rhs.as_mut_slice()[..n].copy_from_slice(&self.r);
        rhs[n] = normal.iter().zip(w).map(|(a, x)| a * x).sum::<f64>() - c;
        rhs
    }

    /// [`Continuation::correct`], without the residual norm of the result where `defer`, and
    /// finishing with chord iterations where `chord` ([`Problem::chord_steps`]).
    fn correct_with(
        &mut self,
        w0: &[f64],
        normal: &[f64],
        c: f64,
        defer: bool,
        chord: bool,
    ) -> Result<Point, ContError> {
        let n = self.problem.dim();
        let (su, sl) = (self.settings.u_scale, self.settings.lambda_scale);
        let mut w = w0.to_vec();
        let mut u = vec![0.0; n];
        // Every entry is written before the factorisation: a pooled matrix serves as it is.
        let mut b = {
            let mut pool = self
                .pool
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            let found = pool.iter().position(|m| m.shape() == (n + 1, n + 1));
            found.map(|i| pool.swap_remove(i))
        }
        .unwrap_or_else(|| DMatrix::zeros(n + 1, n + 1));
        let fail = |lambda: f64, it: usize, res: f64| ContError::CorrectorFailed {
            lambda,
            iterations: it,
            residual_norm: res,
        };
        let (mut previous, mut before) = (f64::INFINITY, f64::INFINITY);
        let mut chord_iterations = 0;
        for it in 1..=self.settings.max_corrector_iterations {
            if it + chord_iterations > self.settings.max_corrector_iterations {
                break;
            }
            for i in 0..n {
                u[i] = w[i] * su;
            }
            let lambda = w[n] * sl;
            self.problem
                .jacobian(&u, lambda, &mut self.r, &mut self.ju, &mut self.jl);
            let res = self.r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            if !res.is_finite() {
                return Err(fail(lambda, it, res));
            }
            // Column by column (both column-major): the same products, written contiguously.
            let columns = b.as_mut_slice().chunks_exact_mut(n + 1);
            for ((dst, src), &t) in columns.zip(self.ju.as_slice().chunks_exact(n)).zip(normal) {
                for (x, y) in dst[..n].iter_mut().zip(src) {
                    *x = y * su;
                }
                dst[n] = t;
            }
            {
                let last = &mut b.as_mut_slice()[n * (n + 1)..];
                for (x, y) in last[..n].iter_mut().zip(&self.jl) {
                    *x = y * sl;
                }
                last[n] = normal[n];
            }
            let rhs = self.bordered_rhs(normal, &w, c);
            // The factors' storage is the next iteration's matrix.
            let lu = hb_core::dense::Lu::new(std::mem::replace(&mut b, DMatrix::zeros(0, 0)));
            let Some(mut dw) = lu.solve(&rhs) else {
                return Err(ContError::Singular { lambda });
            };
            // The last iteration, at a point whose residual is at rounding against the forces
            // `J u` and which lies on the plane: on the curve. Newton's steps there stay large
            // where the Jacobian is nearly singular (the event times of a contact that grazes
            // its gap); the point is kept rather than the branch lost.
            if it == self.settings.max_corrector_iterations {
                log::debug!(
                    "corrector's last iteration at lambda = {lambda}: residual {res:.3e}, forces {:.3e}, plane {:.3e}, step {:.3e}",
                    self.force_scale(&u),
                    rhs[n],
                    dw.amax()
                );
            }
            if it == self.settings.max_corrector_iterations
                && rhs[n].abs() <= self.settings.tolerance
                && res <= 64.0 * f64::EPSILON * self.force_scale(&u)
            {
                log::debug!(
                    "corrector at lambda = {lambda}: residual {res:.3e} at rounding after {it} iterations, step {:.3e}: kept",
                    dw.amax()
                );
                dw.fill(0.0);
            }
            let mut damped = false;
            if dw[n].abs() > self.settings.max_lambda_step {
                dw *= self.settings.max_lambda_step / dw[n].abs();
                damped = true;
            }
            for i in 0..=n {
                w[i] -= dw[i];
            }
            let step = dw.amax();
            if !step.is_finite() {
                return Err(fail(lambda, it, res));
            }
            // After the Jacobian at this iterate: a problem's tolerance may follow its noise.
            let stall = self.problem.stall_tolerance(su, sl);
            let stalled = step <= stall
                && (self.problem.at_noise_floor()
                    || (step >= 0.5 * previous && previous >= 0.5 * before));
            (before, previous) = (previous, step);
            // Quadratic convergence predicts the next Newton step as `step^3 / before^2`
            // (`before` the step before this one). Where that meets the tolerance,
            // residual-only iterations on this factorisation (contracting by about `step`
            // times Newton's constant) finish the correction at the cost of residuals.
            let mut converged = (step <= self.settings.tolerance || stalled) && !damped;
            if chord
                && !converged
                && !damped
                && it >= 2
                && step < before
                && step.powi(3) <= self.settings.tolerance * before * before
            {
                // Counted with Newton's against `max_corrector_iterations`.
                let chords = CHORD_ITERATIONS.min(self.settings.max_corrector_iterations - it);
                for _ in 0..chords {
                    for i in 0..n {
                        u[i] = w[i] * su;
                    }
                    self.problem.residual(&u, w[n] * sl, &mut self.r);
                    let rhs = self.bordered_rhs(normal, &w, c);
                    let Some(dc) = lu.solve(&rhs) else {
                        return Err(ContError::Singular { lambda });
                    };
                    let chord_step = dc.amax();
                    if !chord_step.is_finite() || chord_step > CHORD_CONTRACTION * step {
                        // Not contracting as predicted: leave `w` and go on with Newton.
                        break;
                    }
                    for i in 0..=n {
                        w[i] -= dc[i];
                    }
                    chord_iterations += 1;
                    if chord_step <= self.settings.tolerance {
                        converged = true;
                        break;
                    }
                }
            }
            if converged {
                let mut e = DVector::zeros(n + 1);
                e[n] = 1.0;
                let z = lu.solve(&e).ok_or(ContError::Singular { lambda })?;
                let norm = z.norm();
                let tangent: Vec<f64> = z.iter().map(|v| v / norm).collect();
                let det_sign = lu.det_sign();
                for i in 0..n {
                    u[i] = w[i] * su;
                }
                let lambda = w[n] * sl;
                let residual_norm = if defer {
                    f64::NAN
                } else {
                    self.problem.residual(&u, lambda, &mut self.r);
                    self.r.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
                };
                return Ok(Point {
                    u,
                    lambda,
                    tangent,
                    iterations: it + chord_iterations,
                    residual_norm,
                    det_sign,
                    arclength: 0.0,
                    factors: Some(Factors {
                        lu: std::sync::Arc::new(Pooled {
                            lu: Some(lu),
                            pool: self.pool.clone(),
                        }),
                        u_scale: su,
                    }),
                });
            }
            b = lu.into_matrix();
        }
        let lambda = w[n] * sl;
        for i in 0..n {
            u[i] = w[i] * su;
        }
        self.problem.residual(&u, lambda, &mut self.r);
        let res = self.r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        Err(fail(lambda, self.settings.max_corrector_iterations, res))
    }

    /// One predictor-corrector step from `from` of length `s` along its tangent (no step
    /// control, no bookkeeping): the point on the plane `tau . (w - w_from) = s`.
    ///
    /// # Errors
    /// As [`correct`](Self::correct).
    pub fn point_at(&mut self, from: &Point, s: f64) -> Result<Point, ContError> {
        self.point_at_with(from, s, false, false)
    }

    /// [`Continuation::point_at`], without the residual norm where `defer` and with chord
    /// iterations at the end where `chord`.
    fn point_at_with(
        &mut self,
        from: &Point,
        s: f64,
        defer: bool,
        chord: bool,
    ) -> Result<Point, ContError> {
        let w0 = self.w(from);
        let pred: Vec<f64> = w0
            .iter()
            .zip(&from.tangent)
            .map(|(w, t)| w + s * t)
            .collect();
        let c: f64 = from.tangent.iter().zip(&pred).map(|(t, w)| t * w).sum();
        let tangent = from.tangent.clone();
        let mut p = self.correct_with(&pred, &tangent, c, defer, chord)?;
        p.arclength = from.arclength + s;
        Ok(p)
    }

    /// The point of the curve at `lambda = value` between the adjacent points `a` and `b`
    /// (`value` between their parameters): one correction on the plane `lambda = value` from
    /// the chord's point there, oriented along `b`'s tangent, its arclength from `a`.
    ///
    /// # Errors
    /// As [`correct`](Self::correct).
    pub fn point_at_parameter(
        &mut self,
        a: &Point,
        b: &Point,
        value: f64,
    ) -> Result<Point, ContError> {
        let t = (value - a.lambda) / (b.lambda - a.lambda);
        let (wa, wb) = (self.w(a), self.w(b));
        let guess: Vec<f64> = wa.iter().zip(&wb).map(|(x, y)| x + t * (y - x)).collect();
        let n = self.problem.dim();
        let mut normal = vec![0.0; n + 1];
        normal[n] = 1.0;
        let mut end = self.correct(&guess, &normal, value / self.settings.lambda_scale)?;
        end.lambda = value;
        // Keep the orientation of the curve.
        let dot: f64 = end.tangent.iter().zip(&b.tangent).map(|(x, y)| x * y).sum();
        if dot < 0.0 {
            end.tangent.iter_mut().for_each(|x| *x = -*x);
            end.det_sign = -end.det_sign;
        }
        end.arclength = a.arclength + chord(&wa, &self.w(&end));
        Ok(end)
    }

    /// Advances by one step.
    ///
    /// # Errors
    /// [`ContError::StepTooSmall`] when the corrector fails at `ds_min` (the continuation can
    /// not go on; the points so far stay valid).
    pub fn step(&mut self) -> Result<StepOutcome, ContError> {
        if let Some(reason) = self.done {
            return Ok(StepOutcome::Done(reason));
        }
        let s = self.settings;
        let cos_max = s.max_angle.cos();
        let last = self.last.clone();
        let point = loop {
            let chord = self.problem.chord_steps();
            match self.point_at_with(&last, self.ds, self.defer, chord) {
                Ok(mut p) => {
                    let dot: f64 = p
                        .tangent
                        .iter()
                        .zip(&last.tangent)
                        .map(|(a, b)| a * b)
                        .sum();
                    if dot >= cos_max || self.ds <= s.ds_min {
                        if dot < 0.0 {
                            p.tangent.iter_mut().for_each(|t| *t = -*t);
                        }
                        // Orientation of [R_w; tau^T]: flipping tau flips the determinant.
                        if dot < 0.0 {
                            p.det_sign = -p.det_sign;
                        }
                        break p;
                    }
                }
                Err(ContError::Singular { .. } | ContError::CorrectorFailed { .. }) => {}
                Err(e) => return Err(e),
            }
            self.ds *= 0.5;
            if self.ds < s.ds_min && 2.0 * self.ds > s.ds_min {
                // One last attempt at exactly ds_min, where a turn of the tangent beyond
                // max_angle is accepted (a kink of a non-smooth problem, such as a contact
                // that starts, turns the tangent at any step size).
                self.ds = s.ds_min;
                continue;
            }
            if self.ds < s.ds_min {
                return Err(ContError::StepTooSmall {
                    ds: self.ds,
                    ds_min: s.ds_min,
                    lambda: last.lambda + self.ds * 2.0 * last.tangent_lambda() * s.lambda_scale,
                    last_lambda: last.lambda,
                });
            }
        };
        let mut point = point;
        point.arclength = last.arclength + chord(&self.w(&last), &self.w(&point));
        // Step control from the corrector's effort.
        if point.iterations <= 3 {
            self.ds = (self.ds * 1.5).min(s.ds_max);
        } else if point.iterations >= 6 {
            self.ds = (self.ds * 0.6).max(s.ds_min);
        }
        self.steps += 1;
        // Leaving the parameter range: put the last point exactly on the bound.
        for bound in [s.lambda_min, s.lambda_max] {
            let crossed =
                (last.lambda - bound) * (point.lambda - bound) < 0.0 || point.lambda == bound;
            if crossed && bound.is_finite() {
                // When the correction onto the bound fails, end on the converged point just
                // beyond it (never on an unconverged point labelled with the bound).
                let end = self
                    .point_at_parameter(&last, &point, bound)
                    .unwrap_or_else(|_| {
                        let mut end = point.clone();
                        end.arclength = last.arclength + chord(&self.w(&last), &self.w(&end));
                        end
                    });
                self.done = Some(TerminationReason::LambdaBound { lambda: bound });
                self.last = end.clone();
                return Ok(StepOutcome::Point(end));
            }
        }
        // Back at the start: the plane through the first point, normal to its tangent, was
        // crossed close to it.
        if self.steps > 3 {
            let (w0, wl, wp) = (self.w(&self.first), self.w(&last), self.w(&point));
            let side = |w: &[f64]| -> f64 {
                self.first
                    .tangent
                    .iter()
                    .zip(w.iter().zip(&w0))
                    .map(|(t, (a, b))| t * (a - b))
                    .sum()
            };
            if side(&wl) < 0.0 && side(&wp) >= 0.0 && chord(&w0, &wp) <= 2.0 * chord(&wl, &wp) {
                self.done = Some(TerminationReason::ClosedLoop);
            }
        }
        if self.steps >= s.max_steps {
            self.done.get_or_insert(TerminationReason::MaxSteps);
        }
        self.last = point.clone();
        Ok(StepOutcome::Point(point))
    }

    /// Locates a root of the test function `g` between the points `a` and `b` (adjacent on
    /// the curve, `g(a) g(b) < 0`) by the Illinois variant of regula falsi on the arclength
    /// from `a`; stops when the bracket's `lambda` width is below `lambda_tol` or `g` vanishes.
    /// Returns the located point and its test value.
    ///
    /// # Errors
    /// As [`correct`](Self::correct), or an error from `g`.
    pub fn locate<E>(
        &mut self,
        a: &Point,
        b: &Point,
        ga: f64,
        gb: f64,
        lambda_tol: f64,
        mut g: impl FnMut(&mut Self, &Point) -> Result<f64, E>,
    ) -> Result<(Point, f64, bool), E>
    where
        E: From<ContError>,
    {
        let (wa, wb) = (self.w(a), self.w(b));
        let s_b: f64 = a
            .tangent
            .iter()
            .zip(wb.iter().zip(&wa))
            .map(|(t, (x, y))| t * (x - y))
            .sum();
        let lo = End {
            s: 0.0,
            g: ga,
            at: a.clone(),
        };
        let hi = End {
            s: s_b,
            g: gb,
            at: b.clone(),
        };
        let found = illinois(
            lo,
            hi,
            60,
            |lo, hi| (hi.at.lambda - lo.at.lambda).abs() < lambda_tol,
            |s, lo, hi| -> Result<Option<(f64, Point)>, E> {
                // Exactly at a branch point the bordered system is singular: nudge off it.
                let p = match self.point_between(a, s, lo, hi) {
                    Err(ContError::Singular { .. }) => {
                        let nudge = (1e-6 * (hi.s - lo.s).abs()).max(1e-9 * s_b.abs());
                        match self.point_at(a, s + nudge) {
                            Ok(p) => p,
                            Err(ContError::Singular { .. }) => return Ok(None),
                            Err(e) => return Err(e.into()),
                        }
                    }
                    other => other?,
                };
                let gp = g(self, &p)?;
                Ok(Some((gp, p)))
            },
        )?;
        match found {
            Located::Exact(e) => Ok((e.at, e.g, true)),
            Located::Bracket { lo, hi } => {
                let located = (hi.at.lambda - lo.at.lambda).abs() < lambda_tol;
                // Report the bracket end with the smaller test value (both are within the
                // tolerance).
                if lo.g.abs() <= hi.g.abs() {
                    Ok((lo.at, lo.g, located))
                } else {
                    Ok((hi.at, hi.g, located))
                }
            }
        }
    }
}

impl<P: Problem> Continuation<P> {
    /// The point on the plane `a.tangent . (w - w_a) = s` between the bracket ends `lo` and
    /// `hi` of [`Continuation::locate`] (their `s` on the same plane's coordinate): the
    /// corrector starts from the cubic Hermite interpolant of the two ends in `s` (slopes
    /// `dw/ds = t / (a.tangent . t)`), whose error falls as the bracket's fourth power, so
    /// that the last evaluations of a location take one or two iterations instead of the
    /// three or four from `a`'s tangent. The same point as [`Continuation::point_at`] to the
    /// corrector's tolerance; with a degenerate bracket, that predictor.
    fn point_between(
        &mut self,
        a: &Point,
        s: f64,
        lo: &End<Point>,
        hi: &End<Point>,
    ) -> Result<Point, ContError> {
        let h = hi.s - lo.s;
        let slope = |p: &Point| {
            a.tangent
                .iter()
                .zip(&p.tangent)
                .map(|(x, y)| x * y)
                .sum::<f64>()
        };
        let (dlo, dhi) = (slope(&lo.at), slope(&hi.at));
        if !(h.abs() > 0.0 && dlo > 0.1 && dhi > 0.1) {
            return self.point_at(a, s);
        }
        let x = (s - lo.s) / h;
        let (h00, h10) = (
            (1.0 + 2.0 * x) * (1.0 - x) * (1.0 - x),
            x * (1.0 - x) * (1.0 - x),
        );
        let (h01, h11) = (x * x * (3.0 - 2.0 * x), x * x * (x - 1.0));
        let (wlo, whi) = (self.w(&lo.at), self.w(&hi.at));
        let w0: Vec<f64> = (0..wlo.len())
            .map(|i| {
                h00 * wlo[i]
                    + h10 * h * lo.at.tangent[i] / dlo
                    + h01 * whi[i]
                    + h11 * h * hi.at.tangent[i] / dhi
            })
            .collect();
        let wa = self.w(a);
        let c: f64 = a.tangent.iter().zip(&wa).map(|(t, w)| t * w).sum::<f64>() + s;
        let mut p = self.correct_with(&w0, &a.tangent, c, false, false)?;
        p.arclength = a.arclength + s;
        Ok(p)
    }

    /// At a branch point `p`: the direction of the other branch, the unit vector of the kernel
    /// of `R_w` (two-dimensional at a simple branch point) orthogonal to the current tangent.
    pub fn branch_direction(&mut self, p: &Point) -> Vec<f64> {
        let n = self.problem.dim();
        let (su, sl) = (self.settings.u_scale, self.settings.lambda_scale);
        self.problem
            .jacobian(&p.u, p.lambda, &mut self.r, &mut self.ju, &mut self.jl);
        let mut a = DMatrix::zeros(n + 1, n + 1);
        for i in 0..n {
            for j in 0..n {
                a[(i, j)] = self.ju[(i, j)] * su;
            }
            a[(i, n)] = self.jl[i] * sl;
        }
        // The extra zero row keeps the matrix square so that the SVD returns all n + 1 vectors.
        let svd = a.svd(false, true);
        let v_t = svd.v_t.expect("requested V^T");
        let sv = &svd.singular_values;
        let mut order: Vec<usize> = (0..=n).collect();
        order.sort_by(|&i, &j| sv[i].total_cmp(&sv[j]));
        let (k1, k2) = (order[0], order[1]);
        let v1: Vec<f64> = v_t.row(k1).iter().copied().collect();
        let v2: Vec<f64> = v_t.row(k2).iter().copied().collect();
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
        let (a1, a2) = (dot(&v1, &p.tangent), dot(&v2, &p.tangent));
        // The kernel vector orthogonal to the tangent: a2 v1 - a1 v2.
        let mut d: Vec<f64> = v1.iter().zip(&v2).map(|(x, y)| a2 * x - a1 * y).collect();
        let norm = dot(&d, &d).sqrt();
        d.iter_mut().for_each(|x| *x /= norm);
        d
    }
}

fn chord(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

impl<P: Problem> Iterator for Continuation<P> {
    type Item = Result<Point, ContError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self.step() {
            Ok(StepOutcome::Point(p)) => Some(Ok(p)),
            Ok(StepOutcome::Done(_)) => None,
            Err(e) => {
                self.done = Some(TerminationReason::Failed);
                Some(Err(e))
            }
        }
    }
}

#[cfg(test)]
mod tests;
