//! The one curve tracer: a fold, PD or NS curve followed from its start in one direction of
//! the parameter, with what every curve gets (its points, its turning points in the
//! parameter, its points exactly at requested values, the sign changes of the caller's tests,
//! its end) and, through [`Traceable`], what its defining system adds (a fold curve's period
//! halving; a Floquet curve's resonances and its corners across kinks).

use super::*;

/// A point of a curve.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CurvePoint {
    /// The model parameter.
    pub parameter: f64,
    /// Omega (rad/s).
    pub omega: f64,
    /// The HB coefficients of the critical orbit.
    pub u: Vec<f64>,
    /// The parameter's component of the curve's tangent (scaled; changes sign at a turning
    /// point).
    pub tangent_parameter: f64,
    /// On a Floquet curve, its critical multipliers (a fold curve's come from the caller's
    /// tests).
    pub critical: Option<Critical>,
}

/// The critical multipliers of a Floquet curve's point.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Critical {
    /// The critical multiplier.
    pub multiplier: nalgebra::Complex<f64>,
    /// The critical pair: the multiplier nearest `-1` and the next nearest (PD), the pair
    /// whose product is 1 (NS).
    pub pair: [nalgebra::Complex<f64>; 2],
}

/// One half of a curve traced from its start in one direction of the parameter.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct HalfCurve {
    /// Its points, from the start.
    pub points: Vec<CurvePoint>,
    /// Its turning points in the parameter.
    pub turning: Vec<TurningPoint>,
    /// Its points located exactly at the requested parameter values (`marks`), in order.
    pub marked: Vec<CurvePoint>,
    /// Where the caller's test functions change sign along it, located to the parameter
    /// tolerance (on a fold curve: its fold-flip and 1:1 points).
    pub sign_changes: Vec<SignChange>,
    /// Where a fold curve ended at a degenerate period doubling of the orbits of half its
    /// period ([`CurveEnd::PeriodHalved`]; its last point).
    pub halved: Option<TurningPoint>,
    /// Strong resonances on an NS curve (and 1:2 points on a PD curve).
    pub resonances: Vec<Resonance>,
    /// The kinks of a Floquet curve's test function it stepped across.
    pub corners: Vec<Corner>,
    /// Why it ended.
    pub end: CurveEnd,
}

impl Default for CurveEnd {
    fn default() -> Self {
        CurveEnd::MaxSteps
    }
}

/// What a kind of curve adds to the tracer's steps.
pub enum StepEvents {
    /// Go on with the step.
    Continue,
    /// End the curve before the step's point (the kind pushed its own last point).
    EndBefore(CurveEnd),
    /// Take the step's point (possibly cut short by the kind), then end the curve.
    EndAfter(CurveEnd),
}

/// A curve's defining system as the tracer sees it.
pub trait Traceable: engine::Problem + Sized {
    /// Whether a step's marked points are located before its turning point (the order in
    /// which the defining system's warm starts were tuned).
    const MARKS_FIRST: bool;
    /// The continuation's unknowns at the orbit `u` and `omega` (the start).
    fn unknowns_at(&self, u: &[f64], omega: f64) -> Vec<f64>;
    /// Omega at the continuation's unknowns `z`.
    fn omega_of(&self, z: &[f64]) -> f64;
    /// The curve's point at the continuation's point `q`; `None` where the curve's critical
    /// multiplier left its kind.
    fn curve_point(c: &mut Continuation<Self>, q: &Point) -> Option<CurvePoint>;
    /// The orbit at a turning point `at` located between two points.
    fn turning_orbit(c: &mut Continuation<Self>, at: &Point) -> Vec<f64>;
    /// Set up once the first point `first` is known.
    ///
    /// # Errors
    /// When the curve cannot start there.
    fn started(c: &mut Continuation<Self>, first: &CurvePoint) -> Result<(), ContError> {
        let _ = (c, first);
        Ok(())
    }
    /// The kind's own events on the step from `last` to `q` (curve point `fp`), before the
    /// common ones: it may record them in `half`, cut the step short (`q`, `fp`), or end the
    /// curve.
    fn step_events(
        c: &mut Continuation<Self>,
        half: &mut HalfCurve,
        last: &Point,
        q: &mut Point,
        fp: &mut CurvePoint,
        p_tolerance: f64,
    ) -> StepEvents;
    /// The kind's own events on the step from `last` to `q` (curve point `fp`) once its
    /// turning point is located.
    fn after_turning(
        c: &mut Continuation<Self>,
        half: &mut HalfCurve,
        last: &Point,
        q: &Point,
        fp: &CurvePoint,
        p_tolerance: f64,
    ) {
        let _ = (c, half, last, q, fp, p_tolerance);
    }
    /// The step's point `fp` is taken: the kind's own update (a warm start on its orbit).
    ///
    /// # Errors
    /// How the curve ends when the update fails.
    fn accept(c: &mut Continuation<Self>, fp: &CurvePoint) -> Result<(), CurveEnd> {
        let _ = (c, fp);
        Ok(())
    }
    /// How the curve ends where a step's point has no curve point (`half.points` is the
    /// curve so far).
    fn lost(c: &Continuation<Self>, half: &mut HalfCurve) -> CurveEnd;
    /// After a failed step (`e`): go on (`Ok`, the continuation restarted beyond the
    /// trouble, its first point pushed onto `half`, `last` its point), or end.
    ///
    /// # Errors
    /// How the curve ends.
    fn recover(
        c: &mut Continuation<Self>,
        half: &mut HalfCurve,
        last: &mut Point,
        e: ContError,
        settings: &engine::Settings,
        progress: &mut dyn FnMut(f64, f64),
    ) -> Result<(), CurveEnd>;
    /// The curve's end as the kind reads it once the tracing stopped with `end`.
    fn finish(c: &Continuation<Self>, half: &mut HalfCurve, end: CurveEnd) -> CurveEnd {
        let _ = (c, half);
        end
    }
}

/// Traces the curve of `problem` from `(u0, omega0)` at `p0` in the direction `direction`
/// (`+1` or `-1` in p) within `settings`' parameter bounds and the Omega window
/// `[omega_min, omega_max]`, locating its turning points in p to `p_tolerance`, a point
/// exactly at each value of `marks` it passes (to `p_tolerance`), and, with `test`, the sign
/// changes of `test`'s values between its points (to `p_tolerance`;
/// [`HalfCurve::sign_changes`]).
///
/// # Errors
/// The start does not converge on the defining system.
#[allow(clippy::too_many_arguments)]
pub fn trace<C: Traceable>(
    problem: C,
    u0: &[f64],
    omega0: f64,
    p0: f64,
    direction: f64,
    settings: engine::Settings,
    omega_window: (f64, f64),
    p_tolerance: f64,
    marks: &[f64],
    mut test: Option<PointTest<'_>>,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<HalfCurve, ContError> {
    let z0 = problem.unknowns_at(u0, omega0);
    let mut c = Continuation::new(problem, &z0, p0, direction, settings)?;
    let mut last = c.current().clone();
    let Some(first) = C::curve_point(&mut c, &last) else {
        return Err(ContError::Singular { lambda: p0 });
    };
    C::started(&mut c, &first)?;
    let tested = |t: &mut Option<PointTest<'_>>, cp: &CurvePoint| -> Vec<f64> {
        t.as_mut()
            .and_then(|f| f(cp.parameter, cp.omega, &cp.u))
            .unwrap_or_default()
    };
    let mut g_last = tested(&mut test, &first);
    let mut half = HalfCurve {
        points: vec![first],
        ..HalfCurve::default()
    };
    let end = loop {
        match c.step() {
            Ok(StepOutcome::Point(q)) => {
                let Some(fp) = C::curve_point(&mut c, &q) else {
                    break C::lost(&c, &mut half);
                };
                let (mut q, mut fp) = (q, fp);
                let after =
                    match C::step_events(&mut c, &mut half, &last, &mut q, &mut fp, p_tolerance) {
                        StepEvents::Continue => None,
                        StepEvents::EndBefore(end) => break end,
                        StepEvents::EndAfter(end) => Some(end),
                    };
                if C::MARKS_FIRST {
                    marked(&mut c, &mut half, &last, &q, marks);
                }
                if let Some((at, ok)) = turning_point(&mut c, &last, &q, p_tolerance) {
                    let orbit = C::turning_orbit(&mut c, &at);
                    half.turning.push(TurningPoint {
                        parameter: at.lambda,
                        omega: c.problem().omega_of(&at.u),
                        located: ok,
                        orbit,
                    });
                }
                C::after_turning(&mut c, &mut half, &last, &q, &fp, p_tolerance);
                if !C::MARKS_FIRST {
                    marked(&mut c, &mut half, &last, &q, marks);
                }
                let g = tested(&mut test, &fp);
                for (i, (&ga, &gb)) in g_last.iter().zip(&g).enumerate() {
                    if ga * gb >= 0.0 {
                        continue;
                    }
                    let located = c.locate::<ContError>(&last, &q, ga, gb, p_tolerance, |c, x| {
                        let xp =
                            C::curve_point(c, x).ok_or(ContError::Singular { lambda: x.lambda })?;
                        Ok(tested(&mut test, &xp).get(i).copied().unwrap_or(f64::NAN))
                    });
                    if let Ok((at, _, ok)) = located {
                        if let Some(xp) = C::curve_point(&mut c, &at) {
                            half.sign_changes.push(SignChange {
                                test: i,
                                at: TurningPoint {
                                    parameter: xp.parameter,
                                    omega: xp.omega,
                                    located: ok,
                                    orbit: xp.u,
                                },
                            });
                        }
                    }
                }
                g_last = g;
                log::debug!(
                    "curve point p = {}, Omega = {}: {} corrector iterations, next ds {:.3e}",
                    fp.parameter,
                    fp.omega,
                    q.iterations,
                    c.step_length()
                );
                if let Err(end) = C::accept(&mut c, &fp) {
                    break end;
                }
                progress(fp.parameter, fp.omega);
                let outside = fp.omega < omega_window.0 || fp.omega > omega_window.1;
                half.points.push(fp);
                last = q;
                if outside {
                    break CurveEnd::LeftWindow {
                        omega: half.points.last().expect("a point").omega,
                    };
                }
                if let Some(end) = after {
                    break end;
                }
                if let Some(end) = c.termination().and_then(curve_end) {
                    break end;
                }
            }
            Ok(StepOutcome::Done(reason)) => break curve_end(reason).unwrap_or(CurveEnd::MaxSteps),
            Err(e) => {
                if let Err(end) = C::recover(&mut c, &mut half, &mut last, e, &settings, progress) {
                    break end;
                }
            }
        }
    };
    half.end = C::finish(&c, &mut half, end);
    Ok(half)
}

/// The points of the step from `last` to `q` exactly at the values of `marks` it passes.
fn marked<C: Traceable>(
    c: &mut Continuation<C>,
    half: &mut HalfCurve,
    last: &Point,
    q: &Point,
    marks: &[f64],
) {
    for &v in marks {
        if passes(last, q, v) {
            if let Ok(at) = c.point_at_parameter(last, q, v) {
                if let Some(mp) = C::curve_point(c, &at) {
                    half.marked.push(mp);
                }
            }
        }
    }
}

/// Test functions of a curve's points, `(p, Omega, u) -> values` (`None` where they cannot
/// be evaluated), whose sign changes [`trace`] locates, each value on its own.
pub type PointTest<'a> = &'a mut dyn FnMut(f64, f64, &[f64]) -> Option<Vec<f64>>;

/// Where one of [`trace`]'s test functions changes sign.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SignChange {
    /// Which value of the test.
    pub test: usize,
    /// The point, located to the parameter tolerance (or not: `located`).
    pub at: TurningPoint,
}

/// How a curve ends when the continuation stops for `reason` (`None`: it did not stop by
/// itself).
pub(super) fn curve_end(reason: TerminationReason) -> Option<CurveEnd> {
    match reason {
        TerminationReason::LambdaBound { lambda } => {
            Some(CurveEnd::ParameterBound { parameter: lambda })
        }
        TerminationReason::ClosedLoop => Some(CurveEnd::Closed),
        TerminationReason::MaxSteps => Some(CurveEnd::MaxSteps),
        _ => None,
    }
}

/// The turning point in the parameter between the adjacent points `a` and `b`, when the
/// tangent's parameter component changes sign between them: the located point and whether
/// it met `p_tolerance`.
pub(super) fn turning_point<P: engine::Problem>(
    c: &mut Continuation<P>,
    a: &Point,
    b: &Point,
    p_tolerance: f64,
) -> Option<(Point, bool)> {
    let sign = a.tangent_lambda() * b.tangent_lambda();
    if sign.is_nan() || sign >= 0.0 {
        return None;
    }
    c.locate::<ContError>(
        a,
        b,
        a.tangent_lambda(),
        b.tangent_lambda(),
        p_tolerance,
        |_, x| Ok(x.tangent_lambda()),
    )
    .ok()
    .map(|(at, _, ok)| (at, ok))
}

/// Whether the step from `a` to `b` passes the parameter value `v` (or ends on it).
pub(super) fn passes(a: &Point, b: &Point, v: f64) -> bool {
    (a.lambda - v) * (b.lambda - v) < 0.0 || b.lambda == v
}
