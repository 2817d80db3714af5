//! The time domain against closed forms: orders, classes, monodromy, Lyapunov exponents.

use super::*;
use hb_core::models::{Duffing, DuffingParams};

fn linear(c: f64) -> Duffing {
    Duffing::new(DuffingParams {
        mass: 1.0,
        damping: c,
        stiffness: 4.0,
        cubic: 0.0,
        force: 0.0,
    })
    .unwrap()
}

/// Free damped oscillator `x'' + c x' + 4 x = 0`, `x(0) = 1`, `x'(0) = 0`, in closed form.
fn exact(c: f64, t: f64) -> f64 {
    let a = c / 2.0;
    let wd = (4.0 - a * a).sqrt();
    (-a * t).exp() * ((wd * t).cos() + a / wd * (wd * t).sin())
}

/// RK4's global error falls as h^4 on the linear oscillator (fitted slope).
#[test]
fn rk4_is_fourth_order() {
    let sys = linear(0.3);
    let mut sim = Simulator::new(&sys, 1.0).unwrap();
    let t1 = 5.0;
    let pts: Vec<(f64, f64)> = [50usize, 100, 200, 400]
        .iter()
        .map(|&n| {
            let mut y = vec![1.0, 0.0];
            sim.rk4(0.0, &mut y, t1 / n as f64, n).unwrap();
            (t1 / n as f64, (y[0] - exact(0.3, t1)).abs())
        })
        .collect();
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for &(h, e) in &pts {
        let (lx, ly) = (h.ln(), e.ln());
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
    }
    let slope = (4.0 * sxy - sx * sy) / (4.0 * sxx - sx * sx);
    assert!((slope - 4.0).abs() < 0.15, "order {slope}: {pts:?}");
}

/// The largest Lyapunov exponent of a damped linear oscillator is the real part of its
/// eigenvalues, -c/(2m).
/// Each class with its evidence, on points whose nature is known: a period-3 orbit, an
/// irrational rotation on a circle (quasi-periodic), the same points with a positive
/// exponent beyond its error (chaotic), points filling a disc (not on a curve), and an
/// unsettled run.
#[test]
fn classes_with_evidence() {
    let orbit: Vec<Vec<f64>> = (0..60).map(|k| vec![[1.0, 2.0, 3.0][k % 3], 0.5]).collect();
    let c = classify_motion(&orbit, -10.0, 0.1, true, true, 16, 1e-6);
    assert_eq!((c.motion, c.distinct_points), (Motion::Periodic(3), 3));
    assert_eq!(
        classify_motion(&orbit, -10.0, 0.1, true, true, 2, 1e-6).motion,
        Motion::Unclassified
    );
    let golden = 0.5 * (5.0_f64.sqrt() - 1.0);
    let circle: Vec<Vec<f64>> = (0..400)
        .map(|k| {
            let a = std::f64::consts::TAU * golden * k as f64;
            vec![2.0 + a.cos(), 1.0 + 0.5 * a.sin()]
        })
        .collect();
    let q = classify_motion(&circle, 0.3, 1.0, true, true, 16, 1e-6);
    assert_eq!(q.motion, Motion::QuasiPeriodic);
    assert_eq!(
        classify_motion(&circle, 0.3, 1.0, true, false, 16, 1e-6).motion,
        Motion::Unclassified,
        "an error above its target decides nothing"
    );
    assert!(q.curve_test.unwrap() < 0.02 && q.distinct_points == 64);
    assert_eq!(
        classify_motion(&circle, 5.0, 1.0, true, true, 16, 1e-6).motion,
        Motion::Chaotic
    );
    let mut x = 0.3_f64;
    let disc: Vec<Vec<f64>> = (0..400)
        .map(|k| {
            x = 4.0 * x * (1.0 - x);
            let a = std::f64::consts::TAU * golden * k as f64;
            vec![x * a.cos(), x * a.sin()]
        })
        .collect();
    let d = classify_motion(&disc, 0.3, 1.0, true, true, 16, 1e-6);
    assert_eq!(d.motion, Motion::Unclassified);
    assert!(d.curve_test.unwrap() > 0.2, "{:?}", d.curve_test);
    assert_eq!(
        classify_motion(&orbit, -10.0, 0.1, false, true, 16, 1e-6).motion,
        Motion::Unsettled
    );
}

/// Settledness: a reached period-3 orbit, a decaying transient and a statistically
/// stationary cloud.
#[test]
fn settledness_of_windows() {
    let orbit: Vec<Vec<f64>> = (0..32).map(|k| vec![[1.0, 2.0, 3.0][k % 3], 0.5]).collect();
    assert!(settled(&orbit[..16], &orbit[16..]));
    let decaying: Vec<Vec<f64>> = (0..32)
        .map(|k| vec![1.0 + 0.9_f64.powi(k) * (k as f64).cos(), 0.0])
        .collect();
    assert!(!settled(&decaying[..16], &decaying[16..]));
    let mut x = 0.3_f64;
    let cloud: Vec<Vec<f64>> = (0..4000)
        .map(|_| {
            x = 4.0 * x * (1.0 - x);
            vec![x, 1.0 - x]
        })
        .collect();
    assert!(settled(&cloud[..2000], &cloud[2000..]));
    assert!(!settled(&[], &cloud[..1]));
    // Windows of 32 points of one chaotic cloud: their means differ by a fair part of the
    // spread, which only the test sized to the windows accepts; the decaying transient
    // stays unsettled under it.
    let small = (0..50)
        .filter(|k| {
            settled(
                &cloud[64 * k..64 * k + 32],
                &cloud[64 * k + 32..64 * k + 64],
            )
        })
        .count();
    let sized = (0..50)
        .filter(|k| {
            settled_chaotic(
                &cloud[64 * k..64 * k + 32],
                &cloud[64 * k + 32..64 * k + 64],
            )
        })
        .count();
    assert!(
        small < 25 && sized >= 48,
        "fixed {small}/50, sized {sized}/50"
    );
    assert!(!settled_chaotic(&decaying[..16], &decaying[16..]));
}

/// A period-1 orbit approached under a multiplier -0.988 (`P_j = L + a mu^j v`): its points
/// alternate, so every second one repeats within 1e-6 long before consecutive ones do. The
/// cycle it converges to is period 1, once the alternation is below the tolerance, and no
/// period while it is above; a true period-2 orbit approached the same way stays period 2.
#[test]
fn a_decaying_alternation_is_period_one() {
    let mu = -0.988_f64;
    let approach = |a: f64, period_two: f64| -> Vec<Vec<f64>> {
        (0..100)
            .map(|j| {
                let d = a * mu.powi(j);
                let flip = if j % 2 == 0 { period_two } else { -period_two };
                vec![1.0 + d + flip, 0.5 - d]
            })
            .collect()
    };
    let tol = 1e-6;
    let near = approach(1.5e-6, 0.0);
    let end = 1.5e-6 * mu.abs().powi(99);
    assert!(
        2.0 * end < tol && 2.0 * 1.5e-6 > tol,
        "a window where only the limit decides"
    );
    assert!(
        (0..98).all(|j| (near[j][0] - near[j + 2][0]).abs() <= tol),
        "every second point repeats within the tolerance"
    );
    let (tail, fitted) = cycle_tail(&near, 1);
    assert!(
        fitted && (tail - end).abs() <= 1e-3 * end,
        "{tail} against {end}"
    );
    assert_eq!(converged_period(&near, 16, tol), Some(1));
    assert_eq!(
        classify_motion(&near, -10.0, 0.1, true, true, 16, tol).motion,
        Motion::Periodic(1)
    );
    let far = approach(2e-4, 0.0);
    assert_eq!(
        converged_period(&far, 16, tol),
        None,
        "still alternating by 1e-4"
    );
    let two = approach(1.5e-6, 1e-3);
    assert_eq!(converged_period(&two, 16, tol), Some(2));
}

/// The monodromy of the free damped oscillator over one period: both multipliers have
/// the modulus `exp(-c T / 2)`, and their product is Liouville's `exp(-c T)`, to RK4's
/// fourth order in the step (the error falls 16-fold when the steps double).
#[test]
fn monodromy_of_a_damped_linear_oscillator() {
    let c = 0.2;
    let sys = linear(c);
    let mut sim = Simulator::new(&sys, 1.3).unwrap();
    let t = sim.period();
    let want = (-0.5 * c * t).exp();
    let error = |sim: &mut Simulator<Duffing>, steps: usize| {
        let m = sim.monodromy(0.0, &[0.0, 0.0], steps, 1).unwrap();
        let modulus = m
            .complex_eigenvalues()
            .iter()
            .fold(0.0_f64, |e, z| e.max((z.norm() / want - 1.0).abs()));
        let liouville = (m.determinant() / (-c * t).exp() - 1.0).abs();
        modulus.max(liouville)
    };
    let (e1, e2) = (error(&mut sim, 128), error(&mut sim, 256));
    assert!(e2 < 1e-7, "{e2}");
    assert!(e1 / e2 > 12.0 && e1 / e2 < 20.0, "order: {e1} / {e2}");
    assert!(sim.monodromy(0.0, &[0.0, 0.0], 256, 0).is_err());
}

/// The batch-means error of independent growths with standard deviation `sigma` per
/// period is `sigma / sqrt(n) / T` (within the sampling spread of 16 blocks), and a run
/// with a target samples until it is met.
#[test]
fn lyapunov_error_by_batch_means() {
    // A deterministic pseudo-random sequence with mean 0 and variance 1/3 (uniform -1..1).
    let mut x = 0.123_f64;
    let growth: Vec<f64> = (0..16_000)
        .map(|_| {
            x = (x * 7919.0 + 0.5).fract();
            2.0 * x - 1.0
        })
        .collect();
    let period = 0.5;
    let want = (1.0_f64 / 3.0).sqrt() / (growth.len() as f64).sqrt() / period;
    let got = lyapunov_error(&growth, period);
    // For independent growths the range of the random walk, about 1.25 sqrt(n) sigma
    // over n T, is of the same order: the estimate is the standard error within a few.
    assert!(got >= 0.5 * want && got <= 4.0 * want, "{got} vs {want}");
    assert_eq!(lyapunov_error(&growth[..3], period), f64::INFINITY);
    // Underdamped x'' + c x' + 4 x = 0: every exponent is -c/2; the growth per period
    // oscillates with the perturbation, which turns by 1.54 turns a period at Omega = 1.3.
    // The run stops once the error is 1e-3. (A turn close to a whole number drifts slowly:
    // a run shorter than the drift cannot tell it from a different rate.)
    let sys = linear(0.2);
    let mut sim = Simulator::new(&sys, 1.3).unwrap();
    let until = Until {
        min_periods: 50,
        max_periods: 100_000,
        absolute: 1e-3,
        relative: 0.0,
        settle_window: 0,
        max_transient: 10,
    };
    let p = sim.poincare_until(0.0, &[1.0, 0.0], 64, 10, until).unwrap();
    assert!(
        p.target_met && p.lyapunov_error <= 1e-3,
        "{}",
        p.lyapunov_error
    );
    assert!(
        (p.lyapunov + 0.1).abs() <= 3.0 * p.lyapunov_error.max(1e-6),
        "{} +- {} after {}",
        p.lyapunov,
        p.lyapunov_error,
        p.points.len()
    );
    assert_eq!(p.points.len() % 50, 0);
    // A cap below what the target needs: stopped there, target not met.
    let capped = Until {
        absolute: 1e-12,
        max_periods: 120,
        ..until
    };
    let q = sim
        .poincare_until(0.0, &[1.0, 0.0], 64, 10, capped)
        .unwrap();
    assert!(!q.target_met && q.points.len() == 120);
}

#[test]
fn lyapunov_of_a_damped_linear_oscillator() {
    let c = 0.1;
    let sys = linear(c);
    let mut sim = Simulator::new(&sys, 1.0).unwrap();
    let p = sim.poincare(0.0, &[1.0, 0.0], 64, 10, 2000).unwrap();
    assert!(
        (p.lyapunov + c / 2.0).abs() < 1e-3,
        "{} vs {}",
        p.lyapunov,
        -c / 2.0
    );
}

#[test]
fn spectrum_and_classification() {
    let dt = 0.01;
    let x: Vec<f64> = (0..1000)
        .map(|i| 0.7 * (2.0 * std::f64::consts::PI * 3.0 * i as f64 * dt).cos())
        .collect();
    let s = amplitude_spectrum(&x, dt);
    let peak = s
        .iter()
        .cloned()
        .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    assert!(
        (peak.0 - 2.0 * std::f64::consts::PI * 3.0).abs() < 1e-9 && (peak.1 - 0.7).abs() < 1e-12
    );
    let p2: Vec<Vec<f64>> = (0..10)
        .map(|k| vec![if k % 2 == 0 { 1.0 } else { 2.0 }])
        .collect();
    assert_eq!(classify(&p2, 0.0, 1e-9), Motion::Periodic(2));
    let q: Vec<Vec<f64>> = (0..50).map(|k| vec![(k as f64 * 0.7).sin()]).collect();
    assert_eq!(classify(&q, 0.0, 1e-9), Motion::QuasiPeriodic);
    assert_eq!(classify(&q, 0.1, 1e-9), Motion::Chaotic);
}

#[test]
fn bad_settings_and_divergence_are_errors() {
    let sys = linear(0.3);
    assert!(matches!(
        Simulator::new(&sys, 0.0),
        Err(SimError::InvalidParameter { field: "omega", .. })
    ));
    let mut sim = Simulator::new(&sys, 1.0).unwrap();
    let mut y = vec![1.0, 0.0];
    assert!(matches!(
        sim.rk4(0.0, &mut y, -0.1, 10),
        Err(SimError::InvalidParameter { field: "step", .. })
    ));
    assert!(matches!(
        sim.rk4(0.0, &mut y, 0.1, 0),
        Err(SimError::InvalidParameter { field: "steps", .. })
    ));
    assert!(matches!(
        sim.poincare(0.0, &[1.0, 0.0], 0, 1, 1),
        Err(SimError::InvalidParameter { .. })
    ));
    assert!(matches!(
        sim.poincare(0.0, &[1.0, 0.0], 8, 1, 0),
        Err(SimError::InvalidParameter { .. })
    ));
    // A step far beyond RK4's stability limit blows up: an error naming the speed.
    let mut y = vec![1.0, 0.0];
    match sim.rk4(0.0, &mut y, 50.0, 400) {
        Err(SimError::Diverged { omega, .. }) => assert_eq!(omega, 1.0),
        other => panic!("{other:?}"),
    }
}
