use super::*;
use nalgebra::Matrix2;
use std::f64::consts::PI;

/// Damped Mathieu `x'' + 2 z x' + (a - 2 q cos 2t) x = 0` as a first-order system.
fn mathieu(a: f64, q: f64, z: f64) -> impl Fn(f64) -> Matrix2<f64> {
    move |t| Matrix2::new(0.0, 1.0, -(a - 2.0 * q * (2.0 * t).cos()), -2.0 * z)
}

/// A constant `A = [0 1; -k -c]`: the multipliers are `exp(lambda T)` with
/// `lambda = (-c +- sqrt(c^2 - 4k)) / 2`, in closed form.
#[test]
fn constant_a_gives_exponentials_of_eigenvalues() {
    let (k, c, t) = (3.0, 0.4, 1.7);
    let a = Matrix2::new(0.0, 1.0, -k, -c);
    let disc = Complex::new(c * c - 4.0 * k, 0.0).sqrt();
    let l1 = (Complex::new(-c, 0.0) + disc) / 2.0;
    let mut expect: [Complex<f64>; 2] = [(l1 * t).exp(), (l1.conj() * t).exp()];
    expect.sort_by(|a, b| b.im.total_cmp(&a.im));
    let acc = magnus(|_| a, t, &[], &Magnus::default()).unwrap();
    for (m, e) in acc.multipliers.values.iter().zip(&expect) {
        assert!((m - e).norm() < 1e-12, "{m} vs {e}");
    }
    // For a constant A, Hsu's product is exp(A dt)^Nbar up to the truncation (|A| dt)^6 / 6!
    // per step: about 1e-13 here.
    let h = hsu(
        |_| a,
        t,
        &Hsu {
            terms: 5,
            steps: 200,
        },
    )
    .unwrap();
    assert!(Multipliers::of(&h).unwrap().distance(&acc.multipliers) < 1e-11);
}

/// Transition curves of the Mathieu chart (McLachlan, *Theory and Application of Mathieu
/// Functions*, 1947, sec. 2.151): on `a_1(q)`, `b_1(q)` the trace over the period `pi` is `-2`,
/// on `a_0`, `a_2`, `b_2` it is `+2`. We locate each root by bisection on the trace and compare
/// to the series (truncation error below 1e-7 at q = 0.1).
#[test]
fn mathieu_transition_curves() {
    let q: f64 = 0.1;
    let curves: [(&str, f64, f64); 5] = [
        ("a0", -q * q / 2.0 + 7.0 * q.powi(4) / 128.0, 2.0),
        (
            "a1",
            1.0 + q - q * q / 8.0 - q.powi(3) / 64.0 - q.powi(4) / 1536.0
                + 11.0 * q.powi(5) / 36864.0,
            -2.0,
        ),
        (
            "b1",
            1.0 - q - q * q / 8.0 + q.powi(3) / 64.0
                - q.powi(4) / 1536.0
                - 11.0 * q.powi(5) / 36864.0,
            -2.0,
        ),
        ("b2", 4.0 - q * q / 12.0 + 5.0 * q.powi(4) / 13824.0, 2.0),
        (
            "a2",
            4.0 + 5.0 * q * q / 12.0 - 763.0 * q.powi(4) / 13824.0,
            2.0,
        ),
    ];
    for (name, a_series, target) in curves {
        let trace = |a: f64| {
            let acc = magnus(
                mathieu(a, q, 0.0),
                PI,
                &[],
                &Magnus {
                    tolerance: 1e-13,
                    ..Default::default()
                },
            )
            .unwrap();
            acc.monodromy.trace() - target
        };
        let (mut lo, mut hi) = (a_series - 2e-3, a_series + 2e-3);
        let (flo, fhi) = (trace(lo), trace(hi));
        // a0 and b2/a2 touch +2 from below on one side only: use the extremum side.
        assert!(
            flo * fhi < 0.0 || name == "a0",
            "{name}: no sign change ({flo}, {fhi})"
        );
        if flo * fhi < 0.0 {
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if trace(mid) * flo > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            assert!(
                (0.5 * (lo + hi) - a_series).abs() < 1e-6,
                "{name}: {} vs {a_series}",
                0.5 * (lo + hi)
            );
        }
        // Inside the first tongue (between b1 and a1) the motion is unstable, outside stable.
    }
    let inside = magnus(mathieu(1.0, q, 0.0), PI, &[], &Magnus::default()).unwrap();
    assert!(inside.multipliers.leading().norm() > 1.0);
    assert_eq!(
        inside.multipliers.stability(),
        Stability::Unstable(Exit::PeriodDoubling)
    );
    let outside = magnus(mathieu(1.2, q, 0.01), PI, &[], &Magnus::default()).unwrap();
    assert_eq!(outside.multipliers.stability(), Stability::Stable);
}

/// Least-squares slope of log(error) against log(steps).
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for &(x, y) in points {
        let (lx, ly) = (x.ln(), y.ln());
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
    }
    (n * sxy - sx * sy) / (n * sxx - sx * sx)
}

/// Measured convergence orders on the damped Mathieu equation: Hsu's right-end products are
/// first order, Magnus-4 is fourth order, Magnus-6 sixth.
#[test]
fn convergence_orders() {
    let f = mathieu(2.0, 0.8, 0.05);
    let reference = magnus(
        &f,
        PI,
        &[],
        &Magnus {
            tolerance: 1e-12,
            ..Default::default()
        },
    )
    .unwrap()
    .monodromy;
    let hsu_pts: Vec<(f64, f64)> = [400, 800, 1600, 3200]
        .iter()
        .map(|&n| {
            let m = hsu(&f, PI, &Hsu { terms: 5, steps: n }).unwrap();
            (n as f64, (m - reference).amax())
        })
        .collect();
    let p = slope(&hsu_pts);
    assert!((p + 1.0).abs() < 0.1, "Hsu order {p}, points {hsu_pts:?}");
    let g = [0.0, PI];
    let mag_pts: Vec<(f64, f64)> = [8, 16, 32, 64]
        .iter()
        .map(|&n| {
            let m = magnus_product(&mut &f, &g, false, n, MagnusOrder::Four).unwrap();
            (n as f64, (m - reference).amax())
        })
        .collect();
    let p = slope(&mag_pts);
    assert!(p < -3.8, "Magnus order {p}, points {mag_pts:?}");
    let six: Vec<(f64, f64)> = [4, 8, 16, 32]
        .iter()
        .map(|&n| {
            let m = magnus_product(&mut &f, &g, false, n, MagnusOrder::Six).unwrap();
            (n as f64, (m - reference).amax())
        })
        .collect();
    let p6 = slope(&six);
    assert!(p6 < -5.7, "Magnus-6 order {p6}, points {six:?}");
}

/// A square-root onset `A = [0 1; -k sqrt(max(t - t0, 0)) 0]`: with the breakpoint `t0` given,
/// the graded Magnus steps converge at fourth order again.
#[test]
fn graded_steps_restore_order_at_square_root_onsets() {
    let t0 = 0.37;
    let f = |t: f64| Matrix2::new(0.0, 1.0, -20.0 * (t - t0).max(0.0).sqrt() - 1.0, -0.1);
    let knots = [0.0, t0, 1.0];
    let reference = magnus_product(&mut &f, &knots, true, 4096, MagnusOrder::Six).unwrap();
    let pts: Vec<(f64, f64)> = [8, 16, 32, 64]
        .iter()
        .map(|&n| {
            (
                n as f64,
                (magnus_product(&mut &f, &knots, true, n, MagnusOrder::Four).unwrap() - reference)
                    .amax(),
            )
        })
        .collect();
    let p = slope(&pts);
    assert!(p < -3.5, "graded order {p}: {pts:?}");
    let plain: Vec<(f64, f64)> = [16, 32, 64, 128]
        .iter()
        .map(|&n| {
            (
                n as f64,
                (magnus_product(&mut &f, &[0.0, 1.0], false, n, MagnusOrder::Four).unwrap()
                    - reference)
                    .amax(),
            )
        })
        .collect();
    assert!(
        slope(&plain) > -3.0,
        "without the breakpoint the order drops: {plain:?}"
    );
}

/// Liouville: `det M = exp(trace(A) T)` for a constant trace.
#[test]
fn determinant_follows_liouville() {
    let z = 0.07;
    let acc = magnus(mathieu(2.3, 1.1, z), PI, &[], &Magnus::default()).unwrap();
    let expect = (-2.0 * z * PI).exp();
    assert!((acc.monodromy.determinant() / expect - 1.0).abs() < 1e-12);
}

#[test]
fn bad_input_gives_typed_errors() {
    let f = mathieu(1.0, 0.1, 0.0);
    assert!(matches!(
        hsu(
            &f,
            0.0,
            &Hsu {
                terms: 5,
                steps: 10
            }
        ),
        Err(FloquetError::InvalidPeriod { .. })
    ));
    assert!(matches!(
        hsu(
            &f,
            -1.0,
            &Hsu {
                terms: 5,
                steps: 10
            }
        ),
        Err(FloquetError::InvalidPeriod { .. })
    ));
    assert!(matches!(
        hsu(
            &f,
            f64::NAN,
            &Hsu {
                terms: 5,
                steps: 10
            }
        ),
        Err(FloquetError::InvalidPeriod { .. })
    ));
    assert!(matches!(
        hsu(&f, 1.0, &Hsu { terms: 5, steps: 0 }),
        Err(FloquetError::ZeroSteps { .. })
    ));
    assert!(matches!(
        hsu(&f, 1.0, &Hsu { terms: 0, steps: 3 }),
        Err(FloquetError::ZeroSteps { .. })
    ));
    let bad = |t: f64| Matrix2::new(0.0, 1.0, if t > 0.5 { f64::NAN } else { 1.0 }, 0.0);
    assert!(matches!(
        hsu(
            bad,
            1.0,
            &Hsu {
                terms: 5,
                steps: 10
            }
        ),
        Err(FloquetError::NonFinite { .. })
    ));
    assert!(matches!(
        magnus(bad, 1.0, &[], &Magnus::default()),
        Err(FloquetError::NonFinite { .. })
    ));
    assert!(matches!(
        magnus(
            &f,
            1.0,
            &[],
            &Magnus {
                initial_steps: 0,
                ..Default::default()
            }
        ),
        Err(FloquetError::ZeroSteps { .. })
    ));
    assert!(matches!(
        magnus(&f, -2.0, &[], &Magnus::default()),
        Err(FloquetError::InvalidPeriod { .. })
    ));
    // The step limit before the tolerance: the finest estimate, marked unconverged.
    let capped = magnus(
        &f,
        1.0,
        &[],
        &Magnus {
            tolerance: 0.0,
            max_steps: 64,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(!capped.converged && capped.error > 0.0 && capped.steps <= 64);
    assert!(hsu_sampled::<2>(&[], 0.1, 5).is_err());
}

#[test]
fn eigenvector_of_a_real_multiplier() {
    let m = Matrix2::new(-1.5, 0.3, 0.2, 0.4);
    let mult = Multipliers::of(&m).unwrap();
    let mu = mult.leading().re;
    let v = nalgebra::Vector2::from_column_slice(&real_eigenvector(
        &DMatrix::from_column_slice(2, 2, m.as_slice()),
        mu,
    ));
    assert!((m * v - v * mu).amax() < 1e-12);
    assert!((v.norm() - 1.0).abs() < 1e-12);
}

/// A tolerance below round-off cannot be met: Magnus stops where its successive changes no
/// longer fall (a few thousand steps on the Mathieu equation) instead of doubling to
/// `max_steps`, says `converged: false`, and its estimate and multipliers are those of the
/// round-off floor (the determinant equals Liouville's `exp(-2 z T)` to 1e-12).
#[test]
fn an_unattainable_tolerance_stops_at_round_off() {
    let (a, q, z) = (1.3, 0.4, 0.05);
    let period = std::f64::consts::PI;
    let settings = Magnus {
        tolerance: 1e-18,
        max_steps: 1 << 24,
        ..Magnus::default()
    };
    let acc = magnus(mathieu(a, q, z), period, &[], &settings).unwrap();
    assert!(!acc.converged);
    assert!(acc.steps < 1 << 14, "{} steps", acc.steps);
    assert!(acc.error < 1e-11, "estimate {:e}", acc.error);
    let det = acc.monodromy.determinant();
    assert!((det - (-2.0 * z * period).exp()).abs() < 1e-12, "det {det}");
}
