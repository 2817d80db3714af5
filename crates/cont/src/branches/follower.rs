//! The branch follower: continuation step by step, every point analysed (multipliers, error
//! estimate), special points detected and located, the branch's end decided.

use super::test_functions::{
    critical, det_m_minus_i, multiplier_tests, ns_at_rounding, tests_of, Tests,
};
use super::{
    odd_fraction, odd_indices, Branch, BranchEnd, BranchPoint, BranchProblem, BranchSettings,
    SpecialKind, SpecialPoint, Timings,
};
use crate::engine::{self, Continuation, Point, StepOutcome, TerminationReason};
use crate::stability::StabilitySettings;
use crate::ContError;

/// Continues one branch from a converged point, analysing every point (multipliers, error
/// estimate) and detecting and locating special points. A switched branch ends where its odd
/// harmonics vanish, at the nearest of `junctions` (the parent's PD points).
pub(super) struct Follower<'a, P: BranchProblem> {
    pub(super) settings: &'a BranchSettings,
    pub(super) cont: Continuation<P>,
    pub(super) switched: bool,
    /// For a switched branch: the parent's PD points written in this branch's layout
    /// (`Omega`, odd-free solution). A branch whose odd harmonics pass through zero ends at the
    /// nearest one.
    pub(super) junctions: Vec<(f64, Vec<f64>)>,
    pub(super) progress: &'a mut dyn FnMut(f64),
    pub(super) timings: Timings,
    /// The refined system of the error estimates, built on first use.
    pub(super) fine: Option<P::Refined>,
    /// The system with twice the harmonics and twice the samples of the special points' error
    /// bars, built on first use.
    pub(super) full: Option<P::Refined>,
}

/// Orbit and multipliers of a point on `problem`; the Hsu cross-check only where
/// `cross_check`; the error estimate too where `estimate` (on `fine`, built on first use).
fn analysed<P: BranchProblem>(
    problem: &mut P,
    fine: &mut Option<P::Refined>,
    settings: &BranchSettings,
    timings: &mut Timings,
    mut point: Point,
    cross_check: bool,
    estimate: bool,
) -> Result<BranchPoint, ContError> {
    if point.residual_norm.is_nan() {
        // Deferred by the continuation (`Continuation::defer_residual_norm`): the same
        // residual on this copy of the problem.
        let mut r = vec![0.0; point.u.len()];
        engine::Problem::residual(problem, &point.u, point.lambda, &mut r);
        point.residual_norm = r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    }
    let orbit = problem.orbit(&point.u, point.lambda)?;
    let stability_settings = StabilitySettings {
        cross_check: cross_check && settings.stability.cross_check,
        ..settings.stability
    };
    if !settings.error_estimates {
        // Kept for the error estimate alone.
        point.factors = None;
    }
    let t0 = std::time::Instant::now();
    let stability = problem.stability(&point.u, &orbit, &stability_settings)?;
    timings.floquet += t0.elapsed();
    let error = if estimate && settings.error_estimates {
        let t1 = std::time::Instant::now();
        if fine.is_none() {
            *fine = Some(problem.refined()?);
        }
        let fine = fine.as_mut().expect("built above");
        let e = problem.estimate(fine, &point)?;
        // The factorisation served its one use; a branch's points are kept without it.
        point.factors = None;
        timings.estimates += t1.elapsed();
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

/// `|tau_lambda|` (the unit tangent's parameter component, scaled) at or below which its sign
/// is rounding.
const FOLD_NOISE: f64 = 1e-10;

/// The multipliers of the orbit at the point `p` of the continuation `c` (without the
/// cross-check).
fn multipliers_at<P: BranchProblem>(
    c: &mut Continuation<P>,
    p: &Point,
    stab: &StabilitySettings,
) -> Result<floquet::Multipliers, ContError> {
    let orbit = c.problem_mut().orbit(&p.u, p.lambda)?;
    let settings = StabilitySettings {
        cross_check: false,
        ..*stab
    };
    Ok(c.problem().stability(&p.u, &orbit, &settings)?.multipliers)
}

/// The error estimate of an analysed point `b` on `fine`; one that fails (a singular refined
/// Jacobian) is left out with a warning.
fn estimate_or_warn<P: BranchProblem>(problem: &mut P, fine: &mut P::Refined, b: &mut BranchPoint) {
    match problem.estimate(fine, &b.point) {
        Ok(e) => b.error = Some(e),
        Err(e) => log::warn!("no error estimate at parameter = {}: {e}", b.parameter()),
    }
    // The corrector's factorisation served its one use.
    b.point.factors = None;
}

/// What a point sent to the analysis is to the branch.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    /// The birth or the first point: its failure is the branch's.
    Start,
    /// A continuation step: kept, and the step before it searched for special points.
    Step,
    /// The step across the parent branch of a switched branch: analysed (its failure ends the
    /// branch) but replaced by the junction.
    Crossing,
    /// The junction a switched branch ends at.
    Junction,
}

/// The points waiting for their analysis, by index, and whether more will come.
#[derive(Default)]
struct Queue {
    points: std::collections::VecDeque<(usize, Point)>,
    closed: bool,
}

/// The queue of points to analyse, shared by the continuation (which fills it) and the
/// analysis thread (which takes from its front); once the continuation has ended, its thread
/// takes from the back too.
#[derive(Default)]
struct Shared {
    queue: std::sync::Mutex<Queue>,
    ready: std::sync::Condvar,
    /// Set when an analysis failed: the branch ends at that point, so the continuation stops.
    failed: std::sync::atomic::AtomicBool,
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, Queue> {
        self.queue
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
    fn push(&self, i: usize, p: Point) {
        self.lock().points.push_back((i, p));
        self.ready.notify_one();
    }
    fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }
    /// The next point from the front, waiting for one until the queue is closed.
    fn front(&self) -> Option<(usize, Point)> {
        let mut q = self.lock();
        loop {
            if let Some(x) = q.points.pop_front() {
                return Some(x);
            }
            if q.closed {
                return None;
            }
            q = self
                .ready
                .wait(q)
                .unwrap_or_else(std::sync::PoisonError::into_inner);
        }
    }
    fn back(&self) -> Option<(usize, Point)> {
        self.lock().points.pop_back()
    }
}

/// Closes the queue when dropped: also when the continuation's thread unwinds, so that the
/// analysis thread, and with it the scope, ends.
struct CloseOnDrop<'a>(&'a Shared);

impl Drop for CloseOnDrop<'_> {
    fn drop(&mut self) {
        self.0.close();
    }
}

/// One analyst of the points of a branch: orbit, multipliers and error estimate (an estimate
/// that fails is left out with a warning), on its own copy of the problem and of the refined
/// system (the same numbers whichever copy analyses a point).
struct Analyst<'a, P: BranchProblem> {
    problem: P,
    fine: Option<P::Refined>,
    settings: &'a BranchSettings,
    timings: Timings,
    done: Vec<(usize, Result<BranchPoint, ContError>)>,
}

impl<P: BranchProblem> Analyst<'_, P> {
    fn take(&mut self, (i, point): (usize, Point), shared: &Shared) {
        let all = self.settings.cross_check_every_point;
        let (problem, fine, timings) = (&mut self.problem, &mut self.fine, &mut self.timings);
        let mut b = analysed(problem, fine, self.settings, timings, point, all, false);
        if let (Ok(b), Some(fine)) = (&mut b, fine.as_mut()) {
            let t0 = std::time::Instant::now();
            estimate_or_warn(problem, fine, b);
            timings.estimates += t0.elapsed();
        }
        if b.is_err() {
            shared
                .failed
                .store(true, std::sync::atomic::Ordering::Relaxed);
        }
        self.done.push((i, b));
    }
}

impl<P: BranchProblem> Follower<'_, P> {
    /// Orbit and multipliers of a point; the Hsu cross-check only where `cross_check`; the
    /// error estimate too where `estimate` (the branch's points get theirs at its end, in
    /// parallel: [`Self::estimate_all`]).
    fn analyse_with(
        &mut self,
        point: Point,
        cross_check: bool,
        estimate: bool,
    ) -> Result<BranchPoint, ContError> {
        analysed(
            self.cont.problem_mut(),
            &mut self.fine,
            self.settings,
            &mut self.timings,
            point,
            cross_check,
            estimate,
        )
    }

    fn analyse(&mut self, point: Point) -> Result<BranchPoint, ContError> {
        let all = self.settings.cross_check_every_point;
        self.analyse_with(point, all, false)
    }

    /// The error estimates of the points that have none, on the two cores: each one Newton
    /// correction on the refined system ([`hb_core::newton::refined`]) with the model at the
    /// point's parameter, independent of the others (the same numbers as one at a time). An
    /// estimate that fails (a singular refined Jacobian) is left out with a warning.
    fn estimate_all(&mut self, points: &mut [BranchPoint]) -> Result<(), ContError> {
        use rayon::prelude::*;
        if !self.settings.error_estimates {
            return Ok(());
        }
        let t0 = std::time::Instant::now();
        let problem = self.cont.problem();
        if self.fine.is_none() {
            self.fine = Some(problem.refined()?);
        }
        let fine = self.fine.as_ref().expect("built above");
        points
            .par_iter_mut()
            .filter(|p| p.error.is_none())
            .for_each_init(
                || (fine.clone(), problem.clone()),
                |(fine, problem), p| estimate_or_warn(problem, fine, p),
            );
        self.timings.estimates += t0.elapsed();
        Ok(())
    }

    /// A point at a junction with the parent branch (odd harmonics zero), with the tangent and
    /// orientation of the neighbouring point `near`.
    pub(super) fn junction_point(&mut self, u: &[f64], omega: f64, near: &Point) -> Point {
        let n = u.len();
        let mut r = vec![0.0; n];
        engine::Problem::residual(self.cont.problem_mut(), u, omega, &mut r);
        Point {
            tangent: near.tangent.clone(),
            residual_norm: r.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
            det_sign: near.det_sign,
            ..Point::at(u.to_vec(), omega)
        }
    }

    fn odd_dot(&self, a: &[f64], b: &[f64]) -> f64 {
        odd_indices(self.cont.problem().layout())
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
        let tol = self.settings.parameter_tolerance;
        // Every test value evaluated, with its parameter: the final bracket gives the test
        // function's slope at the root (for the error bar).
        let mut seen = vec![(a.parameter(), pick(&ta)), (b.parameter(), pick(&tb))];
        let (p, value, located) =
            self.cont
                .locate(&a.point, &b.point, pick(&ta), pick(&tb), tol, |c, p| {
                    let value = match kind {
                        SpecialKind::Fold => p.tangent_lambda(),
                        SpecialKind::BranchPoint => p.det_sign,
                        _ => {
                            let m = multipliers_at(c, p, &stab)?;
                            let (pd, ns) = multiplier_tests(&m);
                            if kind == SpecialKind::PeriodDoubling {
                                pd
                            } else {
                                ns
                            }
                        }
                    };
                    seen.push((p.lambda, value));
                    Ok::<f64, ContError>(value)
                })?;
        log::debug!(
            "{} located at {} after {} evaluations (bracket {} .. {})",
            kind.label(),
            p.lambda,
            seen.len() - 2,
            a.parameter(),
            b.parameter()
        );
        let at = self.analyse_with(p, true, true)?;
        let multiplier = critical(kind, &at.stability.multipliers);
        let error = match self.location_error(kind, &at, &seen) {
            Ok(e) => e,
            Err(e) => {
                log::warn!(
                    "no discretisation error for the {} point at {}: {e}",
                    kind.label(),
                    at.parameter()
                );
                None
            }
        };
        let error = if kind == SpecialKind::BranchPoint && self.settings.error_estimates {
            self.branch_point_error(a, b, &at).or_else(|e| {
                log::warn!(
                    "no error bar for the branch point at {}: {e}",
                    at.parameter()
                );
                Ok::<_, ContError>(None)
            })?
        } else {
            error
        };
        Ok(SpecialPoint {
            kind,
            omega: at.omega(),
            parameter: at.parameter(),
            multiplier,
            angle: (kind == SpecialKind::NeimarkSacker).then(|| multiplier.arg()),
            located,
            tolerance: tol,
            error,
            after,
            at,
            test_value: value,
        })
    }

    /// The error bar of the branch point `at` located between `a` and `b` where the balance's
    /// Jacobian is singular: its distance from the root of `Re prod (mu - 1)` of the accurate
    /// multipliers (where a multiplier of the orbit itself is +1) when that test changes sign
    /// between `a` and `b` too, the two being the same point up to the discretisation error;
    /// none otherwise.
    fn branch_point_error(
        &mut self,
        a: &BranchPoint,
        b: &BranchPoint,
        at: &BranchPoint,
    ) -> Result<Option<f64>, ContError> {
        let (fa, fb) = (
            det_m_minus_i(&a.stability.multipliers.values),
            det_m_minus_i(&b.stability.multipliers.values),
        );
        if !(a.stability.converged && b.stability.converged && fa * fb < 0.0) {
            return Ok(None);
        }
        let stab = self.settings.stability;
        let tol = self.settings.parameter_tolerance;
        let (q, _, _) = self.cont.locate(&a.point, &b.point, fa, fb, tol, |c, p| {
            Ok::<f64, ContError>(det_m_minus_i(&multipliers_at(c, p, &stab)?.values))
        })?;
        // The root of the multipliers is known to the location tolerance.
        Ok(Some((q.lambda - at.parameter()).abs() + tol))
    }

    /// The system of the error bars ([`BranchProblem::refined_fully`]) and the problem.
    fn full(&mut self) -> Result<(&mut P::Refined, &mut P), ContError> {
        if self.full.is_none() {
            self.full = Some(self.cont.problem().refined_fully(self.fine.as_ref())?);
        }
        let full = self.full.as_mut().expect("built above");
        Ok((full, self.cont.problem_mut()))
    }

    /// The discretisation error of the parameter of the special point `at`: its first-order
    /// shift when the discretisation is refined to twice the harmonics and twice the samples
    /// ([`hb_core::newton::refined_fully`]).
    ///
    /// - PD and NS: the orbit is corrected once on the refined system at the same parameter;
    ///   the change of the located test function divided by its slope is the shift. The slope
    ///   is the secant between the nearest values `seen` by the location on either side of the
    ///   root at least a thousandth of the step from it (a secant over the whole step can
    ///   follow another multiplier; one over the last bracket, the test values' own error).
    /// - Fold (in `Omega`): the fold's shift under the refined residual,
    ///   [`hb_core::newton::fold_shift_on`].
    /// - Branch points, folds in a model parameter, and every point when the settings turn the
    ///   error estimates off: none.
    fn location_error(
        &mut self,
        kind: SpecialKind,
        at: &BranchPoint,
        seen: &[(f64, f64)],
    ) -> Result<Option<f64>, ContError> {
        let in_omega = self.cont.problem().in_omega();
        let stability = StabilitySettings {
            cross_check: false,
            ..self.settings.stability
        };
        let (u, lambda) = (&at.point.u, at.parameter());
        match kind {
            _ if !self.settings.error_estimates => Ok(None),
            SpecialKind::BranchPoint => Ok(None),
            SpecialKind::Fold if !in_omega => Ok(None),
            SpecialKind::Fold => {
                let (full, problem) = self.full()?;
                let shift = problem.fold_shift(full, u, lambda)?;
                Ok(Some(shift.abs()))
            }
            SpecialKind::PeriodDoubling | SpecialKind::NeimarkSacker => {
                let test = |m: &floquet::Multipliers| {
                    let (pd, ns) = multiplier_tests(m);
                    if kind == SpecialKind::PeriodDoubling {
                        pd
                    } else {
                        ns
                    }
                };
                let (lambda, g_at) = (at.parameter(), test(&at.stability.multipliers));
                // At least a thousandth of the step from the root: nearer, the test values'
                // own error (the multipliers' 1e-10) shows in the slope.
                let step = seen.iter().map(|s| s.0).fold(f64::NEG_INFINITY, f64::max)
                    - seen.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
                let nearest = |below: bool| {
                    let side = || {
                        seen.iter()
                            .filter(|(l, _)| (*l < lambda) == below && *l != lambda)
                    };
                    side()
                        .filter(|(l, _)| (l - lambda).abs() >= 1e-3 * step)
                        .min_by(|x, y| (x.0 - lambda).abs().total_cmp(&(y.0 - lambda).abs()))
                        .or_else(|| {
                            side().max_by(|x, y| {
                                (x.0 - lambda).abs().total_cmp(&(y.0 - lambda).abs())
                            })
                        })
                        .copied()
                };
                let (Some(lo), Some(hi)) = (nearest(true), nearest(false)) else {
                    return Ok(None);
                };
                let slope = (hi.1 - lo.1) / (hi.0 - lo.0);
                let (full, problem) = self.full()?;
                let refined = problem.refined_stability(full, u, lambda, &stability)?;
                let shift = (test(&refined.multipliers) - g_at) / slope;
                Ok(shift.is_finite().then_some(shift.abs()))
            }
        }
    }

    /// The special points between `points[i]` and `points[i + 1]` for every `i` of `pending`
    /// (the steps of the branch), in order: each step's location independent of the others,
    /// on the two cores, by a copy of this follower (the same numbers as one at a time). On a
    /// failure: the first failing step, the points found before it, and the error.
    fn detect_all(
        &mut self,
        pending: &[usize],
        points: &[BranchPoint],
    ) -> Result<Vec<SpecialPoint>, (usize, Vec<SpecialPoint>, ContError)> {
        use rayon::prelude::*;
        let t0 = std::time::Instant::now();
        let steps: Vec<usize> = pending
            .iter()
            .copied()
            .filter(|&i| tests_of(&points[i]).any_sign_change(&tests_of(&points[i + 1])))
            .collect();
        let (settings, cont, fine, full) = (self.settings, &self.cont, &self.fine, &self.full);
        let switched = self.switched;
        let found: Vec<Result<Vec<SpecialPoint>, ContError>> = steps
            .par_iter()
            .map(|&i| {
                let mut quiet = |_: f64| {};
                let mut copy = Follower {
                    settings,
                    cont: cont.clone(),
                    switched,
                    junctions: vec![],
                    progress: &mut quiet,
                    timings: Timings::default(),
                    fine: fine.clone(),
                    full: full.clone(),
                };
                copy.detect_untimed(&points[i], &points[i + 1], i)
            })
            .collect();
        self.timings.location += t0.elapsed();
        let mut specials = Vec::new();
        for (&i, f) in steps.iter().zip(found) {
            match f {
                Ok(f) => specials.extend(f),
                Err(e) => return Err((i, specials, e)),
            }
        }
        Ok(specials)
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
        // A branch that runs at constant parameter (the period-doubled orbits at a parametric
        // resonance of a linear range, whose amplitude is free) has `tau_lambda` at rounding
        // on one side or both: its sign changes there are no folds.
        let turning = ta.fold.abs().min(tb.fold.abs()) > FOLD_NOISE;
        if ta.fold * tb.fold < 0.0 && !turning {
            log::debug!(
                "tau_lambda changes sign between {} and {} at rounding ({:.1e}, {:.1e}): the branch runs at constant parameter, no fold",
                a.parameter(),
                b.parameter(),
                ta.fold,
                tb.fold
            );
        }
        if ta.fold * tb.fold < 0.0 && turning {
            let fold = self.locate(SpecialKind::Fold, a, b, after)?;
            // A turn that moves the parameter by no more than rounding is the same: a branch
            // at constant parameter whose tangent's small parameter component is noise.
            let turn = (fold.parameter - a.parameter())
                .abs()
                .max((fold.parameter - b.parameter()).abs());
            if turn > 1e-12 * fold.parameter.abs().max(1.0) {
                found.push(fold);
            } else {
                log::debug!(
                    "no fold at {}: the parameter turns by {turn:.1e} only (rounding)",
                    fold.parameter
                );
            }
        }
        if ta.bp * tb.bp < 0.0 {
            found.push(self.locate(SpecialKind::BranchPoint, a, b, after)?);
        }
        // Multiplier test functions only between converged multipliers (one acceptance rule):
        // a sign change of an unconverged estimate locates nothing.
        let trusted = a.stability.converged && b.stability.converged;
        if !trusted && (ta.pd * tb.pd < 0.0 || ta.ns * tb.ns < 0.0) {
            log::warn!(
                "a multiplier test function changes sign between {} and {} on unconverged multipliers: not located",
                a.parameter(),
                b.parameter()
            );
        }
        if trusted && ta.pd * tb.pd < 0.0 {
            found.push(self.locate(SpecialKind::PeriodDoubling, a, b, after)?);
        }
        // An NS crossing needs the pair nearest unit product off it, beyond the acceptance
        // tolerance, on at least one side (a conservative system's sign is rounding).
        let tolerance = self.settings.stability.multiplier_tolerance;
        let rounding = ns_at_rounding(
            &a.stability.multipliers,
            &b.stability.multipliers,
            tolerance,
        );
        if trusted && ta.ns * tb.ns < 0.0 && rounding {
            log::debug!(
                "the NS test function changes sign between {} and {} with a pair of unit product on both sides: no crossing",
                a.parameter(),
                b.parameter()
            );
        } else if trusted && ta.ns * tb.ns < 0.0 {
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

    /// Follows the branch: the continuation steps on this thread while a second one analyses
    /// the points ([`Analyst`]) in order; when the continuation ends, this thread takes the
    /// points still waiting from the back of the queue (where the problem asks for it,
    /// [`BranchProblem::analysis_alongside`]; else each point right after its step, on this
    /// thread). Then the special points are detected and located on both cores. A point whose
    /// analysis fails ends the branch there, as if the continuation had stopped at it (the
    /// steps taken beyond it are dropped).
    pub(super) fn run(mut self, birth: Option<Point>, first: Point) -> Result<Branch, ContError> {
        let problem = self.cont.problem();
        let (period, discretisation) = (problem.period(), problem.discretisation());
        if self.settings.error_estimates && self.fine.is_none() {
            let t0 = std::time::Instant::now();
            self.fine = Some(problem.refined()?);
            self.timings.estimates += t0.elapsed();
        }
        let analyst = |settings| Analyst {
            problem: problem.clone(),
            fine: self.fine.clone(),
            settings,
            timings: Timings::default(),
            done: Vec::new(),
        };
        let alongside = problem.analysis_alongside();
        let mut second = alongside.then(|| analyst(self.settings));
        let mut own = analyst(self.settings);
        // The steps' residual norms are the analysis thread's too.
        self.cont.defer_residual_norm(alongside);
        let shared = Shared::default();
        let (end, roles) = std::thread::scope(|scope| {
            let worker = second.as_mut().map(|second| {
                scope.spawn(|| {
                    while let Some(x) = shared.front() {
                        second.take(x, &shared);
                    }
                })
            });
            let closing = CloseOnDrop(&shared);
            let mut roles = Vec::new();
            // Whether the continuation goes on: not past a point whose analysis failed.
            let mut give = |p: Point, role: Role| {
                shared.push(roles.len(), p);
                roles.push(role);
                if !alongside {
                    let x = shared.back().expect("just pushed");
                    own.take(x, &shared);
                }
                !shared.failed.load(std::sync::atomic::Ordering::Relaxed)
            };
            let mut going = birth.is_none_or(|b| give(b, Role::Start));
            let mut a = first.clone();
            going &= give(first, Role::Start);
            let end = if going {
                self.steps(&mut a, &mut give)
            } else {
                BranchEnd::Stopped
            };
            // The rest of the queue on both threads: this one from the back.
            drop(closing);
            let t0 = std::time::Instant::now();
            while let Some(x) = shared.back() {
                own.take(x, &shared);
            }
            if let Some(worker) = worker {
                worker
                    .join()
                    .unwrap_or_else(|e| std::panic::resume_unwind(e));
            }
            self.timings.waiting += t0.elapsed();
            (end, roles)
        });
        self.cont.defer_residual_norm(false);
        let second_done = match second {
            Some(second) => {
                self.timings += second.timings;
                second.done
            }
            None => Vec::new(),
        };
        self.timings += own.timings;
        let mut analysed: Vec<Option<Result<BranchPoint, ContError>>> =
            std::iter::repeat_with(|| None).take(roles.len()).collect();
        for (i, b) in second_done.into_iter().chain(own.done) {
            analysed[i] = Some(b);
        }
        let analysed = analysed
            .into_iter()
            .map(|b| b.expect("every point given is analysed"));
        let mut points = Vec::new();
        let mut pending = Vec::new();
        let mut end = end;
        for (role, analysed) in roles.into_iter().zip(analysed) {
            match (role, analysed) {
                (Role::Start, Err(e)) => return Err(e),
                (_, Err(e)) => {
                    end = BranchEnd::Failed(e);
                    break;
                }
                (Role::Step, Ok(b)) => {
                    // Special points are detected and located at the end, on both cores.
                    pending.push(points.len() - 1);
                    points.push(b);
                }
                (Role::Crossing, Ok(_)) => {}
                (Role::Start | Role::Junction, Ok(b)) => points.push(b),
            }
        }
        let unresolved = self.resolve_steps(&mut points, &mut pending);
        // The new points' error estimates, on both cores.
        if let Err(e) = self.estimate_all(&mut points) {
            log::warn!("no error estimates for the points of the multipliers' step control: {e}");
        }
        let (specials, end) = match self.detect_all(&pending, &points) {
            Ok(specials) => (specials, end),
            Err((i, specials, e)) => {
                // As if the branch had ended at the step whose location failed.
                points.truncate(i + 1);
                (specials, BranchEnd::Failed(e))
            }
        };
        Ok(Branch {
            timings: self.timings,
            period,
            discretisation,
            points,
            specials,
            end,
            unresolved,
        })
    }

    /// The step control on the multipliers ([`super::resolve`]): the steps of `pending` that
    /// are to be cut are halved, each new point analysed (on the two cores, by copies of the
    /// continuation: the same numbers as one at a time) and inserted into `points` (and its
    /// two halves into `pending`), until none is cut or a limit is reached; the steps still
    /// cut are returned. A half that cannot be corrected or analysed leaves its step as it was,
    /// returned with the reason.
    fn resolve_steps(
        &mut self,
        points: &mut Vec<BranchPoint>,
        pending: &mut Vec<usize>,
    ) -> Vec<super::Unresolved> {
        use rayon::prelude::*;
        let bounds = self.settings.multiplier_steps;
        let tolerance = self.settings.stability.multiplier_tolerance;
        let t0 = std::time::Instant::now();
        let mut budget = 2 * points.len() + 256;
        // Per point, the step after it: whether it is a continuation step, still open to
        // cuts, and how often it has been halved.
        #[derive(Clone, Copy)]
        struct Step {
            open: bool,
            halvings: u32,
        }
        let mut steps: Vec<Option<Step>> = vec![None; points.len()];
        for &i in pending.iter() {
            steps[i] = Some(Step {
                open: true,
                halvings: 0,
            });
        }
        let mut out: Vec<super::Unresolved> = Vec::new();
        let unresolved = |a: &BranchPoint, b: &BranchPoint, reason: String| super::Unresolved {
            from: a.parameter(),
            to: b.parameter(),
            reason,
        };
        loop {
            let cuts: Vec<(usize, super::resolve::Cut)> = (0..points.len().saturating_sub(1))
                .filter(|&i| steps[i].is_some_and(|s| s.open))
                .filter_map(|i| {
                    let before = i.checked_sub(1).map(|j| &points[j]);
                    let (a, b) = (&points[i], &points[i + 1]);
                    let after = points.get(i + 2);
                    super::resolve::cut(before, a, b, after, &bounds, tolerance).map(|c| (i, c))
                })
                .collect();
            let (go, stop): (Vec<_>, Vec<_>) = cuts
                .into_iter()
                .partition(|&(i, _)| steps[i].is_some_and(|s| s.halvings < bounds.halvings));
            let exhausted = go.len() > budget;
            for &(i, c) in stop.iter().chain(if exhausted { &go[..] } else { &[] }) {
                let reason = format!(
                    "{} after {} halvings",
                    c.describe(),
                    steps[i].map_or(0, |s| s.halvings)
                );
                out.push(unresolved(&points[i], &points[i + 1], reason));
                steps[i] = steps[i].map(|s| Step { open: false, ..s });
            }
            if go.is_empty() || exhausted {
                break;
            }
            budget -= go.len();
            let (settings, cont, fine) = (self.settings, &self.cont, &self.fine);
            let halves: Vec<Result<BranchPoint, ContError>> = go
                .par_iter()
                .map(|&(i, _)| {
                    let (a, b) = (&points[i], &points[i + 1]);
                    let mut cont = cont.clone();
                    let mut fine = fine.clone();
                    let mut timings = Timings::default();
                    let s = 0.5 * (b.point.arclength - a.point.arclength);
                    let p = cont.point_at(&a.point, s)?;
                    let problem = cont.problem_mut();
                    analysed(problem, &mut fine, settings, &mut timings, p, false, false)
                })
                .collect();
            // Inserted from the back, so that the indices in front stay valid.
            for (&(i, c), half) in go.iter().zip(halves).rev() {
                let step = steps[i].expect("a continuation step");
                match half {
                    Ok(h) => {
                        log::debug!(
                            "step {} .. {} halved: {}",
                            points[i].parameter(),
                            points[i + 1].parameter(),
                            c.describe()
                        );
                        points.insert(i + 1, h);
                        let half = Some(Step {
                            open: true,
                            halvings: step.halvings + 1,
                        });
                        steps[i] = half;
                        steps.insert(i + 1, half);
                    }
                    Err(e) => {
                        let reason = format!("{}; its middle point failed: {e}", c.describe());
                        out.push(unresolved(&points[i], &points[i + 1], reason));
                        steps[i] = Some(Step {
                            open: false,
                            ..step
                        });
                    }
                }
            }
        }
        *pending = (0..steps.len()).filter(|&i| steps[i].is_some()).collect();
        self.timings.location += t0.elapsed();
        out.sort_by(|x, y| x.from.total_cmp(&y.from));
        out
    }

    /// The continuation from `a` until the branch ends, each point given to the analysis
    /// with its role.
    fn steps(&mut self, a: &mut Point, give: &mut impl FnMut(Point, Role) -> bool) -> BranchEnd {
        let period = self.cont.problem().period();
        (self.progress)(a.lambda);
        loop {
            let t0 = std::time::Instant::now();
            let stepped = self.cont.step();
            self.timings.continuation += t0.elapsed();
            match stepped {
                Ok(StepOutcome::Point(b)) => {
                    log::debug!(
                        "period {period}: tau_lambda {:.3e} -> {:.3e}, Omega {:.6}, odd-harmonic product {:.3e}, {} corrector iterations, ds {:.3e}, odd fraction {:.3e}",
                        a.tangent_lambda(),
                        b.tangent_lambda(),
                        self.cont.problem().omega(b.lambda),
                        self.odd_dot(&a.u, &b.u),
                        b.iterations,
                        self.cont.step_length(),
                        odd_fraction(&b.u, self.cont.problem().layout()),
                    );
                    (self.progress)(b.lambda);
                    if self.switched && self.odd_dot(&a.u, &b.u) < 0.0 {
                        let (end, junction) = self.junction_end(a, &b);
                        if give(b, Role::Crossing) {
                            if let Some(j) = junction {
                                give(j, Role::Junction);
                            }
                        }
                        return end;
                    }
                    *a = b.clone();
                    if !give(b, Role::Step) {
                        // An analysis failed: the branch ends there (its error replaces this).
                        return BranchEnd::Stopped;
                    }
                }
                Ok(StepOutcome::Done(reason)) => {
                    return match reason {
                        TerminationReason::LambdaBound { lambda } => BranchEnd::Range(lambda),
                        TerminationReason::MaxSteps => BranchEnd::MaxSteps,
                        TerminationReason::ClosedLoop => BranchEnd::ClosedLoop,
                        TerminationReason::Stopped => BranchEnd::Stopped,
                        TerminationReason::Failed => BranchEnd::Stopped,
                    }
                }
                Err(e) => return BranchEnd::Failed(e),
            }
        }
    }

    /// The end of a switched branch whose step from `a` crossed the parent (its odd harmonics
    /// passed through zero): back on the parent branch, at one of its period-doubling points (a
    /// branch point of this system, where the corrector is singular). It ends exactly on the
    /// nearest parent PD point (returned) when one is near enough.
    fn junction_end(&mut self, a: &Point, b: &Point) -> (BranchEnd, Option<Point>) {
        let (oa, ob) = (self.odd_dot(&a.u, &a.u), self.odd_dot(&a.u, &b.u));
        let omega_c = a.lambda + (b.lambda - a.lambda) * oa / (oa - ob);
        // The parent's PD point the branch passed through: the junction nearest
        // to the crossing in the scaled coordinates of the continuation, no
        // farther from `a` than twice the step. (Not by the parameter alone:
        // at a PD the period-2 branch is a parabola touching the parent, both
        // points of the crossing step lie on one side of the junction and the
        // interpolated parameter is off by the parabola's height.)
        let (wa, wb) = (self.cont.w(a), self.cont.w(b));
        let t = oa / (oa - ob);
        let wc: Vec<f64> = wa.iter().zip(&wb).map(|(x, y)| x + t * (y - x)).collect();
        let dist = |x: &[f64], y: &[f64]| {
            x.iter()
                .zip(y)
                .map(|(p, q)| (p - q) * (p - q))
                .sum::<f64>()
                .sqrt()
        };
        let step = dist(&wa, &wb);
        let near = self
            .junctions
            .iter()
            .map(|j| (self.cont.scaled(&j.1, j.0), j))
            .min_by(|x, y| dist(&x.0, &wc).total_cmp(&dist(&y.0, &wc)))
            .filter(|(wj, _)| dist(wj, &wa) <= 2.0 * step)
            .map(|(_, j)| j.clone());
        if let Some((w, u)) = near {
            let mut end = self.junction_point(&u, w, a);
            end.arclength = a.arclength
                + (self
                    .cont
                    .w(&end)
                    .iter()
                    .zip(self.cont.w(a))
                    .map(|(x, y)| (x - y) * (x - y))
                    .sum::<f64>())
                .sqrt();
            return (BranchEnd::Returned(w), Some(end));
        }
        (BranchEnd::Returned(omega_c), None)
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
/// let disc = Discretisation::sampled(3, 16);
/// let mut hb = HarmonicBalance::new(Duffing::new(p).unwrap(), 1, disc).unwrap();
/// let mut u = vec![0.0; hb.layout().len()];
/// newton::solve(&mut hb, &mut u, 0.5, &Default::default()).unwrap();
/// let settings = BranchSettings::new(0.5, 2.0).scales_for(&u, hb.layout());
/// let b = follow(HbProblem::in_omega(hb), &u, 0.5, 1.0, &settings, &mut |_| {}).unwrap();
/// let folds = b.specials.iter().filter(|s| s.kind == SpecialKind::Fold).count();
/// assert_eq!(folds, 2);
/// ```
pub fn follow<P: BranchProblem>(
    problem: P,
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
        full: None,
    }
    .run(None, first)
}

/// The period-doubling points between the consecutive branch points `a` and `b` (index
/// `after` and `after + 1` of their branch) that the ends' test functions miss: a real
/// multiplier that crosses -1 and comes back within one step leaves `det(M + I)` with the same
/// sign at both ends. The segment is cut into `pieces` points along `a`'s tangent, each
/// analysed, and every sign change between them located. Used where a period-doubled branch
/// returns to its parent period away from every located PD point: the evidence that one was
/// missed there. Returns the `pieces - 1` analysed points inside the segment (to be inserted
/// after `a`, so that every point found lies between neighbours whose test functions differ
/// in sign) and the points found, their `after` counted with the inserted points.
///
/// # Errors
/// When a sub-point cannot be corrected or analysed.
pub fn hidden_period_doublings<P: BranchProblem>(
    problem: P,
    settings: &BranchSettings,
    a: &BranchPoint,
    b: &BranchPoint,
    after: usize,
    pieces: usize,
) -> Result<(Vec<BranchPoint>, Vec<SpecialPoint>), ContError> {
    let cont = Continuation::from_point(problem, a.point.clone(), settings.cont)?;
    let mut quiet = |_: f64| {};
    let mut f = Follower {
        settings,
        cont,
        switched: false,
        junctions: vec![],
        progress: &mut quiet,
        timings: Timings::default(),
        fine: None,
        full: None,
    };
    let length = b.point.arclength - a.point.arclength;
    let mut prev = a.clone();
    let (mut inside, mut found) = (Vec::new(), Vec::new());
    for i in 1..=pieces {
        let next = if i == pieces {
            b.clone()
        } else {
            let p = f
                .cont
                .point_at(&a.point, length * i as f64 / pieces as f64)?;
            f.analyse(p)?
        };
        found.extend(
            f.detect(&prev, &next, after + i - 1)?
                .into_iter()
                .filter(|s| s.kind == SpecialKind::PeriodDoubling),
        );
        if i < pieces {
            inside.push(next.clone());
        }
        prev = next;
    }
    f.estimate_all(&mut inside)?;
    Ok((inside, found))
}
