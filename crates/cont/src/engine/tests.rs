use super::*;

/// `R(u, lambda) = f(u, lambda)` for a scalar `u`, with derivatives.
struct Scalar<F: Fn(f64, f64) -> (f64, f64, f64)>(F);

impl<F: Fn(f64, f64) -> (f64, f64, f64)> Problem for Scalar<F> {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&mut self, u: &[f64], lambda: f64, r: &mut [f64]) {
        r[0] = (self.0)(u[0], lambda).0;
    }
    fn jacobian(
        &mut self,
        u: &[f64],
        lambda: f64,
        r: &mut [f64],
        ju: &mut DMatrix<f64>,
        jl: &mut [f64],
    ) {
        let (f, fu, fl) = (self.0)(u[0], lambda);
        r[0] = f;
        ju[(0, 0)] = fu;
        jl[0] = fl;
    }
}

fn settings() -> Settings {
    Settings {
        ds: 0.05,
        ds_max: 0.2,
        lambda_min: -2.0,
        lambda_max: 2.0,
        ..Default::default()
    }
}

/// `u^2 + lambda = 0`: passes the fold at (0, 0), locates it from the tangent's lambda
/// component, and leaves the range on the other side at lambda = -2.
#[test]
fn passes_and_locates_a_fold() {
    let prob = Scalar(|u: f64, l: f64| (u * u + l, 2.0 * u, 1.0));
    let mut c = Continuation::new(prob, &[1.0], -1.0, 1.0, settings()).unwrap();
    let mut pts = vec![c.current().clone()];
    while let StepOutcome::Point(p) = c.step().unwrap() {
        pts.push(p);
    }
    assert_eq!(
        c.termination(),
        Some(TerminationReason::LambdaBound { lambda: -2.0 })
    );
    let last = pts.last().unwrap();
    assert!(
        (last.u[0] + 2f64.sqrt()).abs() < 1e-10,
        "ended on the other side: {}",
        last.u[0]
    );
    let i = pts
        .windows(2)
        .position(|w| w[0].tangent_lambda() * w[1].tangent_lambda() < 0.0)
        .expect("fold seen");
    let (a, b) = (pts[i].clone(), pts[i + 1].clone());
    let (fold, _, located) = c
        .locate::<ContError>(
            &a,
            &b,
            a.tangent_lambda(),
            b.tangent_lambda(),
            1e-9,
            |_, p| Ok(p.tangent_lambda()),
        )
        .unwrap();
    assert!(located);
    assert!(
        fold.lambda.abs() < 1e-9 && fold.u[0].abs() < 1e-4,
        "fold at {} {}",
        fold.lambda,
        fold.u[0]
    );
}

/// `u^3 - lambda u = 0` along `u = 0`: the bordered determinant changes sign at the pitchfork
/// (0, 0); switching there follows `lambda = u^2`.
#[test]
fn detects_a_pitchfork_and_switches() {
    let f = |u: f64, l: f64| (u * u * u - l * u, 3.0 * u * u - l, -u);
    let mut c = Continuation::new(Scalar(f), &[0.0], -1.0, 1.0, settings()).unwrap();
    let mut pts = vec![c.current().clone()];
    while let StepOutcome::Point(p) = c.step().unwrap() {
        pts.push(p);
    }
    let i = pts
        .windows(2)
        .position(|w| w[0].det_sign != w[1].det_sign)
        .expect("branch point seen");
    let (a, b) = (pts[i].clone(), pts[i + 1].clone());
    assert!(a.lambda < 0.0 && b.lambda > 0.0);
    // Locate on lambda itself (the determinant's value is lambda along u = 0).
    let (bp, _, _) = c
        .locate::<ContError>(&a, &b, a.lambda, b.lambda, 1e-10, |_, p| Ok(p.lambda))
        .unwrap();
    assert!(bp.lambda.abs() < 1e-9);
    let d = c.branch_direction(&bp);
    assert!(d[0].abs() > 0.999, "new branch leaves along u: {d:?}");
    let mut w = c.w(&bp);
    w[0] += 0.1 * d[0].signum();
    let start = c.correct(&w, &[1.0, 0.0], 0.1).unwrap();
    assert!(
        (start.lambda - 0.01).abs() < 1e-10,
        "on lambda = u^2: {}",
        start.lambda
    );
    let mut c2 = Continuation::from_point(Scalar(f), start, settings()).unwrap();
    for _ in 0..5 {
        if let StepOutcome::Point(p) = c2.step().unwrap() {
            assert!((p.lambda - p.u[0] * p.u[0]).abs() < 1e-9);
        }
    }
}

/// The circle `u^2 + lambda^2 = 1` is closed: the continuation returns to its start and stops.
#[test]
fn goes_round_a_circle_and_stops() {
    let prob = Scalar(|u: f64, l: f64| (u * u + l * l - 1.0, 2.0 * u, 2.0 * l));
    let s = Settings {
        lambda_min: -5.0,
        lambda_max: 5.0,
        max_steps: 1000,
        ..settings()
    };
    let mut c = Continuation::new(prob, &[1.0], 0.0, 1.0, s).unwrap();
    let mut n = 0;
    let mut length = 0.0;
    while let StepOutcome::Point(p) = c.step().unwrap() {
        n += 1;
        length = p.arclength;
        assert!((p.u[0].hypot(p.lambda) - 1.0).abs() < 1e-10);
    }
    assert_eq!(c.termination(), Some(TerminationReason::ClosedLoop));
    assert!(n > 20 && n < 200, "{n} steps");
    assert!(
        (length - 2.0 * std::f64::consts::PI).abs() < 0.3,
        "length {length}"
    );
}

#[test]
fn settings_are_validated() {
    let prob = Scalar(|u: f64, l: f64| (u + l, 1.0, 1.0));
    let bad = Settings {
        ds: 0.0,
        ..settings()
    };
    assert!(matches!(
        Continuation::new(prob, &[0.0], 0.0, 1.0, bad),
        Err(ContError::InvalidSetting { field: "ds", .. })
    ));
    let prob = Scalar(|u: f64, l: f64| (u + l, 1.0, 1.0));
    let bad = Settings {
        lambda_min: 3.0,
        lambda_max: 1.0,
        ..settings()
    };
    assert!(Continuation::new(prob, &[0.0], 0.0, 1.0, bad).is_err());
}

/// A corrector that cannot converge ends in `StepTooSmall`, with the last good point kept.
#[test]
fn failure_at_the_minimum_step_is_a_typed_error() {
    // R = u - sqrt(0.5 - lambda) has no solution past the wall lambda = 0.5 (NaN there), and
    // its curve turns vertical at the wall, so every step beyond fails.
    let prob = Scalar(|u: f64, l: f64| (u - (0.5 - l).sqrt(), 1.0, 0.5 / (0.5 - l).sqrt()));
    let s = Settings {
        ds: 0.1,
        ds_min: 1e-6,
        max_angle: 3.0,
        ..settings()
    };
    let mut c = Continuation::new(prob, &[0.5f64.sqrt()], 0.0, 1.0, s).unwrap();
    let err = loop {
        match c.step() {
            Ok(StepOutcome::Point(_)) => {}
            Ok(StepOutcome::Done(r)) => panic!("ended without error: {r:?}"),
            Err(e) => break e,
        }
    };
    assert!(matches!(err, ContError::StepTooSmall { .. }), "{err}");
    assert!(
        c.current().lambda < 0.5 && c.current().lambda > 0.3,
        "last good point kept: {}",
        c.current().lambda
    );
}

/// `u = lambda`, with a residual that cannot be evaluated at exactly `lambda = 1.5` (the range
/// bound): the correction onto the bound fails, and the branch ends on the converged point
/// beyond it, not on an unconverged point labelled 1.5.
#[test]
fn failed_correction_onto_the_bound_keeps_a_converged_end() {
    let prob = Scalar(|u: f64, l: f64| {
        let f = if l == 1.5 { f64::NAN } else { u - l };
        (f, 1.0, -1.0)
    });
    let s = Settings {
        lambda_max: 1.5,
        ..settings()
    };
    let mut c = Continuation::new(prob, &[0.0], 0.0, 1.0, s).unwrap();
    let mut last = c.current().clone();
    while let StepOutcome::Point(p) = c.step().unwrap() {
        last = p;
    }
    assert_eq!(
        c.termination(),
        Some(TerminationReason::LambdaBound { lambda: 1.5 })
    );
    assert!(
        last.lambda > 1.5,
        "the end is the converged point beyond the bound"
    );
    assert!(
        (last.u[0] - last.lambda).abs() < 1e-12,
        "end point converged: u {} at lambda {}",
        last.u[0],
        last.lambda
    );
}

/// An error during iteration ends the iterator with `Failed`, not `Stopped`; `stop()` gives
/// `Stopped`.
#[test]
fn iterator_error_is_failed_not_stopped() {
    let prob = Scalar(|u: f64, l: f64| {
        let f = if l > 0.5 { f64::NAN } else { u - l };
        (f, 1.0, -1.0)
    });
    let mut c = Continuation::new(prob, &[0.0], 0.0, 1.0, settings()).unwrap();
    let results: Vec<_> = (&mut c).collect();
    assert!(results.last().unwrap().is_err());
    assert_eq!(c.termination(), Some(TerminationReason::Failed));
    let prob = Scalar(|u: f64, l: f64| (u - l, 1.0, -1.0));
    let mut c = Continuation::new(prob, &[0.0], 0.0, 1.0, settings()).unwrap();
    c.stop();
    assert_eq!(
        c.step().unwrap(),
        StepOutcome::Done(TerminationReason::Stopped)
    );
}

/// A kink (the curve `u = 10 max(lambda, 0)` turns by 84 degrees at `lambda = 0`, as a contact
/// that starts does): every step across it turns the tangent beyond `max_angle`, so the step
/// is accepted at `ds_min` and the continuation goes on to the bound.
#[test]
fn passes_a_kink_at_the_minimum_step() {
    let prob = Scalar(|u: f64, l: f64| {
        let (f, d) = if l > 0.0 {
            (10.0 * l, 10.0)
        } else {
            (0.0, 0.0)
        };
        (u - f, 1.0, -d)
    });
    let s = Settings {
        lambda_min: -1.0,
        lambda_max: 1.0,
        ..settings()
    };
    let mut c = Continuation::new(prob, &[0.0], -0.5, 1.0, s).unwrap();
    let mut last = c.current().clone();
    while let StepOutcome::Point(p) = c.step().unwrap() {
        last = p;
    }
    assert_eq!(
        c.termination(),
        Some(TerminationReason::LambdaBound { lambda: 1.0 })
    );
    assert!((last.u[0] - 10.0).abs() < 1e-9, "{}", last.u[0]);
}

/// A 2-unknown problem on the curve `u0 = sin(lambda)`, `u1 = u0^3 + lambda^2` (strongly curved
/// in `u1`, with a fold of `u1 - 3 u0` nowhere), counting its residuals and Jacobians, with
/// chord steps on or off.
struct Counted {
    chord: bool,
    residuals: usize,
    jacobians: usize,
}

impl Counted {
    fn eval(u: &[f64], l: f64) -> [f64; 2] {
        [
            u[0] - l.sin() - 0.3 * u[1] * u[1],
            u[1] - u[0].powi(3) - l * l,
        ]
    }
}

impl Problem for Counted {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&mut self, u: &[f64], lambda: f64, r: &mut [f64]) {
        self.residuals += 1;
        r.copy_from_slice(&Self::eval(u, lambda));
    }
    fn jacobian(
        &mut self,
        u: &[f64],
        lambda: f64,
        r: &mut [f64],
        ju: &mut DMatrix<f64>,
        jl: &mut [f64],
    ) {
        self.jacobians += 1;
        r.copy_from_slice(&Self::eval(u, lambda));
        ju[(0, 0)] = 1.0;
        ju[(0, 1)] = -0.6 * u[1];
        ju[(1, 0)] = -3.0 * u[0] * u[0];
        ju[(1, 1)] = 1.0;
        jl[0] = -lambda.cos();
        jl[1] = -2.0 * lambda;
    }
    fn chord_steps(&self) -> bool {
        self.chord
    }
}

fn counted_run(chord: bool) -> (Vec<Point>, usize, usize) {
    let prob = Counted {
        chord,
        residuals: 0,
        jacobians: 0,
    };
    let s = Settings {
        ds: 0.05,
        ds_max: 0.1,
        lambda_min: -1.0,
        lambda_max: 1.0,
        tolerance: 1e-10,
        ..Default::default()
    };
    let mut c = Continuation::new(prob, &[0.0, 0.0], 0.0, 1.0, s).unwrap();
    let mut pts = vec![c.current().clone()];
    while let StepOutcome::Point(p) = c.step().unwrap() {
        pts.push(p);
    }
    let (r, j) = (c.problem().residuals, c.problem().jacobians);
    (pts, r, j)
}

/// Chord iterations at the end of a step reach the curve to the tolerance, as Newton does:
/// every point's residual is at round-off and its tangent is the curve's to the size of the
/// Newton step the chord replaced; the steps need fewer Jacobians (each replaced by a
/// residual), and no iteration count exceeds the Newton run's by more than one.
#[test]
fn chord_iterations_finish_steps_on_the_curve_with_fewer_jacobians() {
    let (newton, _, jn) = counted_run(false);
    let (chord, rc, jc) = counted_run(true);
    assert!(chord.len() > 10, "{} points", chord.len());
    for p in &chord {
        let r = Counted::eval(&p.u, p.lambda);
        assert!(r[0].abs().max(r[1].abs()) < 1e-12, "residual {r:?}");
        // The exact tangent: d(u, lambda) from the Jacobian's null vector.
        let (u0, u1, l) = (p.u[0], p.u[1], p.lambda);
        let j = nalgebra::Matrix2x3::new(1.0, -0.6 * u1, -l.cos(), -3.0 * u0 * u0, 1.0, -2.0 * l);
        let t = j
            .row(0)
            .transpose()
            .cross(&j.row(1).transpose())
            .normalize();
        let dot: f64 = (0..3).map(|i| t[i] * p.tangent[i]).sum();
        assert!(
            1.0 - dot.abs() < 1e-8,
            "tangent off by {:.2e}",
            1.0 - dot.abs()
        );
    }
    assert!(
        chord.iter().any(|p| p.iterations >= 3),
        "some step finished with a chord iteration"
    );
    let most = |pts: &[Point]| pts.iter().map(|p| p.iterations).max().unwrap();
    assert!(most(&chord) <= most(&newton) + 1);
    assert!(
        (jc as f64) < 0.8 * jn as f64 && rc > 0,
        "Jacobians {jc} against {jn}"
    );
}

/// Location from the cubic Hermite start between the bracket ends finds the same fold as the
/// predictor from the bracket's first end, to the tolerance, with fewer corrector iterations.
#[test]
fn location_starts_between_the_bracket_ends() {
    let prob = Scalar(|u: f64, l: f64| (u * u * u / 3.0 - u + l, u * u - 1.0, 1.0));
    let mut c = Continuation::new(
        prob,
        &[-2.0],
        2.0 / 3.0,
        -1.0,
        Settings {
            ds: 0.3,
            ds_max: 0.6,
            lambda_min: -3.0,
            lambda_max: 3.0,
            ..Default::default()
        },
    )
    .unwrap();
    let mut pts = vec![c.current().clone()];
    while let StepOutcome::Point(p) = c.step().unwrap() {
        pts.push(p);
    }
    let i = pts
        .windows(2)
        .position(|w| w[0].tangent_lambda() * w[1].tangent_lambda() < 0.0)
        .expect("fold seen");
    let (a, b) = (pts[i].clone(), pts[i + 1].clone());
    let mut iterations = 0;
    let (fold, _, located) = c
        .locate::<ContError>(
            &a,
            &b,
            a.tangent_lambda(),
            b.tangent_lambda(),
            1e-12,
            |_, p| {
                iterations += p.iterations;
                Ok(p.tangent_lambda())
            },
        )
        .unwrap();
    assert!(located);
    // The fold of u^3/3 - u + lambda at u = -1, lambda = -2/3 (or u = 1, lambda = 2/3).
    assert!(
        (fold.lambda.abs() - 2.0 / 3.0).abs() < 1e-10 && (fold.u[0].abs() - 1.0).abs() < 1e-5,
        "fold at {} {}",
        fold.lambda,
        fold.u[0]
    );
    // Each evaluation from a's predictor alone takes at least as many iterations as the
    // first; from the Hermite start the later ones take fewer.
    let mut from_a = 0;
    let evaluations = {
        let mut n = 0;
        let _ = c.locate::<ContError>(
            &a,
            &b,
            a.tangent_lambda(),
            b.tangent_lambda(),
            1e-12,
            |c, p| {
                n += 1;
                let q = c.point_at(
                    &a,
                    c.settings()
                        .scaled(&p.u, p.lambda)
                        .iter()
                        .zip(&a.tangent)
                        .zip(c.w(&a))
                        .map(|((w, t), wa)| t * (w - wa))
                        .sum(),
                )?;
                from_a += q.iterations;
                Ok(p.tangent_lambda())
            },
        );
        n
    };
    assert!(evaluations >= 3, "{evaluations} evaluations");
    assert!(
        iterations < from_a,
        "Hermite start {iterations} iterations, a's predictor {from_a}"
    );
}

/// A step's point solves with its Jacobian by the corrector's factorisation of the bordered
/// matrix, made one corrector step from the point: `R_u x = y` to 1e-2 of `y`, and as an
/// approximate inverse it contracts the residual of the true Jacobian at the point by 1e-2 or
/// more per refinement, for several `y`; a point without factors cannot.
#[test]
fn points_solve_with_their_jacobian() {
    let (pts, _, _) = counted_run(true);
    let mut checked = 0;
    for p in pts.iter().skip(1) {
        let (u0, u1, l) = (p.u[0], p.u[1], p.lambda);
        let j = nalgebra::Matrix2::new(1.0, -0.6 * u1, -3.0 * u0 * u0, 1.0);
        for y in [[1.0, 0.0], [0.0, 1.0], [0.3, -2.0]] {
            let yv = nalgebra::Vector2::new(y[0], y[1]);
            let x = p.solve_jacobian(&y).expect("factors from the corrector");
            let x = nalgebra::Vector2::new(x[0], x[1]);
            let r = yv - j * x;
            assert!(
                r.amax() < 1e-2 * yv.amax(),
                "residual {:.2e} at lambda {l}",
                r.amax()
            );
            let dx = p.solve_jacobian(r.as_slice()).unwrap();
            let r2 = yv - j * (x + nalgebra::Vector2::new(dx[0], dx[1]));
            assert!(
                r2.amax() <= 1e-2 * r.amax() + 1e-14,
                "refined residual {:.2e} after {:.2e}",
                r2.amax(),
                r.amax()
            );
            checked += 1;
        }
    }
    assert!(checked > 30);
    assert!(Point::at(vec![0.0, 0.0], 0.0)
        .solve_jacobian(&[1.0, 0.0])
        .is_none());
}
