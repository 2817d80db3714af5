//! Time-domain cross-check of the HB orbits of the bearing.

use hb_core::{Orbit, Preset};
use hbcont_tests::bearing_p1;
use sim::{classify, Motion, Simulator};

/// The state `(x, y, x', y')` of an orbit at `t`.
fn state(orbit: &Orbit, t: f64) -> Vec<f64> {
    let (mut q, mut qd) = ([0.0; 2], [0.0; 2]);
    orbit.eval(t, &mut q, &mut qd);
    vec![q[0], q[1], qd[0], qd[1]]
}

/// First-harmonic (cos, sin) of dof `d` over one period sampled at `n` steps.
fn first_harmonic(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mut c, mut s) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let ph = std::f64::consts::TAU * (i as f64 + 1.0) / n;
        c += 2.0 * v * ph.cos() / n;
        s += 2.0 * v * ph.sin() / n;
    }
    (c, s)
}

/// At 500 rad/s the integration, started from the static deflection, settles on the converged
/// HB orbit: first harmonic of x to 1e-6 relative, and the motion is period 1.
#[test]
fn settles_on_the_hb_orbit_at_500() {
    let (hb, orbit) = bearing_p1(Preset::Converged, 500.0);
    let sys = hb.system();
    let mut sim = Simulator::new(sys, 500.0).unwrap();
    let steps = 1024;
    let start = vec![sys.static_deflection(), 0.0, 0.0, 0.0];
    let p = sim.poincare(0.0, &start, steps, 300, 40).unwrap();
    assert_eq!(
        classify(&p.points, p.lyapunov * sim.period(), 1e-7),
        Motion::Periodic(1)
    );
    assert!(p.lyapunov < 0.0);
    // The last sampled period's x(t) (samples at t_k = k h, k = 1..steps).
    let last = &p.samples[p.samples.len() - steps..];
    let (c, s) = first_harmonic(last);
    let (hc, hs) = (orbit.cos(0)[0], orbit.sin(0)[0]);
    let rel = (c - hc).hypot(s - hs) / hc.hypot(hs);
    assert!(
        rel < 1e-6,
        "first harmonic {c:e} {s:e} vs HB {hc:e} {hs:e}: {rel:e}"
    );
    // The Poincare point is the HB orbit's state at t = 0.
    let hb0 = state(&orbit, 0.0);
    let pt = p.points.last().unwrap();
    assert!(
        (pt[0] - hb0[0]).abs() < 1e-6 * hb0[0].abs(),
        "{} vs {}",
        pt[0],
        hb0[0]
    );
}

/// Where the HB orbit is unstable (period 1 at 800 rad/s, leading multiplier -1.37) the
/// integration started on it leaves it; where it is stable (500) it stays.
#[test]
fn leaves_the_unstable_orbit_and_keeps_the_stable_one() {
    for (omega, stable) in [(500.0, true), (800.0, false)] {
        let (hb, orbit) = bearing_p1(Preset::Converged, omega);
        let mut sim = Simulator::new(hb.system(), omega).unwrap();
        let start = state(&orbit, 0.0);
        let p = sim.poincare(0.0, &start, 512, 0, 120).unwrap();
        // Positions only (the HB velocities carry the truncated harmonics' k-weighted tail).
        let last = p.points.last().unwrap();
        let rel = (last[0] - start[0]).hypot(last[1] - start[1]) / start[0].hypot(start[1]);
        if stable {
            assert!(rel < 1e-6, "Omega {omega}: drifted {rel:e}");
        } else {
            assert!(
                rel > 1e-3,
                "Omega {omega}: stayed on the unstable orbit ({rel:e})"
            );
        }
    }
}

/// Two independent routes to the same number: on a stable period-1 orbit the largest Lyapunov
/// exponent of the time integration equals ln|mu_1| / T_vc from the Floquet multipliers of the
/// HB orbit (600 rad/s, leading |mu| = 0.8237).
#[test]
fn lyapunov_exponent_matches_the_floquet_multiplier() {
    let (hb, orbit) = bearing_p1(Preset::Converged, 600.0);
    let st = cont::stability::orbit_stability(hb.system(), &orbit, &Default::default()).unwrap();
    let expect = st.multipliers.leading().norm().ln() / orbit.duration();
    let mut sim = Simulator::new(hb.system(), 600.0).unwrap();
    let p = sim
        .poincare(0.0, &state(&orbit, 0.0), 256, 50, 400)
        .unwrap();
    assert!(
        ((p.lyapunov - expect) / expect).abs() < 0.03,
        "LLE {} vs Floquet {expect}",
        p.lyapunov
    );
}

/// The full Lyapunov spectrum of the bearing (M = m I, C = c I, no velocity-dependent force):
/// it sums to -trace(M^-1 C) = -2 c/m (Liouville, to the integrator's accuracy), and because the
/// flow is conformally symplectic its exponents pair up, `lambda_i + lambda_(5-i) = -c/m`, so
/// the largest is at least -c/(2m). Finite-time exponents carry an O(1/T) error, a bounded
/// term over the run's length set by where on the attractor it starts: the pairs' deviation
/// falls as 1/T (at least 6-fold from 400 to 4000 periods, 10-fold exactly here) and is below
/// 1e-2 relative at 4000 (5.4e-3 at 820 from the state after 301 periods).
/// At a period-1 speed (500) and inside the window of period 4 and 8 between pd-3 and pd-4
/// (820).
#[test]
fn lyapunov_spectrum_sums_and_pairs() {
    let (hb, _) = bearing_p1(Preset::Converged, 500.0);
    let sys = hb.system();
    let (c, m) = (200.0, 0.6);
    for omega in [500.0, 820.0] {
        let mut sim = Simulator::new(sys, omega).unwrap();
        let start = vec![sys.static_deflection(), 0.0, 0.0, 0.0];
        let settled = sim.poincare(0.0, &start, 256, 300, 1).unwrap().state;
        let mut deviation = Vec::new();
        for periods in [400, 4000] {
            let (l, _) = sim.spectrum(0.0, &settled, 256, periods).unwrap();
            let sum: f64 = l.iter().sum();
            assert!(
                (sum / (-2.0 * c / m) - 1.0).abs() < 1e-6,
                "{omega}: sum {sum}"
            );
            let worst = [(0, 3), (1, 2)]
                .iter()
                .map(|&(a, b)| ((l[a] + l[b]) / (-c / m) - 1.0).abs())
                .fold(0.0_f64, f64::max);
            deviation.push(worst);
            assert!(l[0] >= -c / (2.0 * m) * (1.0 + worst), "{l:?}");
        }
        assert!(
            deviation[1] < 1e-2 && deviation[1] < deviation[0] / 6.0,
            "{omega}: {deviation:?}"
        );
    }
}
