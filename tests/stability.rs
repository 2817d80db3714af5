//! Floquet stability of the bearing's HB orbits.

use cont::stability::{cage_multipliers, orbit_stability, StabilitySettings};
use floquet::{Exit, Stability};
use hb_core::{Preset, System};
use hbcont_tests::bearing_p1;

/// Liouville: `det M = exp(-2 c/m * nu T_vc)`, since `trace A = -2c/m` is constant.
#[test]
fn determinant_is_exp_of_damping_over_the_period() {
    for omega in [500.0, 800.0] {
        let (hb, orbit) = bearing_p1(Preset::Converged, omega);
        let p = hb.system().params();
        let rep = orbit_stability(hb.system(), &orbit, &StabilitySettings::accurate()).unwrap();
        let expect = (-2.0 * p.damping / p.mass * orbit.duration()).exp();
        let det = rep.monodromy.as_ref().unwrap().determinant();
        assert!(
            (det / expect - 1.0).abs() < 1e-10,
            "Omega {omega}: det {det} vs {expect}"
        );
        let mut prod = 1.0;
        for m in &rep.multipliers.values {
            prod *= m.norm();
        }
        assert!((prod / expect - 1.0).abs() < 1e-9);
    }
}

/// The bearing symmetry: the monodromy over the cage period `N_b T_vc` (computed by
/// integrating the 9-fold repeated orbit, with its own breakpoints) equals `M(T_vc)^N_b`.
#[test]
fn cage_period_monodromy_is_the_power_of_the_ball_passage_one() {
    let (hb, orbit) = bearing_p1(Preset::Converged, 600.0);
    let nb = hb.system().balls();
    let s = StabilitySettings {
        cross_check: false,
        ..StabilitySettings::accurate()
    };
    let one = orbit_stability(hb.system(), &orbit, &s).unwrap();
    let cage = orbit_stability(hb.system(), &orbit.repeated(nb), &s).unwrap();
    let power = one.monodromy.as_ref().unwrap().pow(nb as u32);
    let scale = cage.monodromy.as_ref().unwrap().amax();
    let diff = (&power - cage.monodromy.as_ref().unwrap()).amax() / scale;
    assert!(diff < 1e-8, "relative difference {diff}");
    let lit = cage_multipliers(hb.system(), &orbit, &one.multipliers).unwrap();
    assert_eq!((lit.cage_periods, lit.orbit_periods), (1, nb));
    assert!(lit.multipliers.distance(&cage.multipliers) < 1e-8 * scale);
    assert_eq!(
        hb.system().phase_period() * nb as f64,
        std::f64::consts::TAU
    );
}

/// At Omega = 500 the period-1 orbit is stable; at 800 it is unstable through a real
/// multiplier below -1 (period doubling). Both methods agree to Hsu's published accuracy.
#[test]
fn stable_at_500_flip_unstable_at_800() {
    let (hb, orbit) = bearing_p1(Preset::Converged, 500.0);
    let rep = orbit_stability(hb.system(), &orbit, &StabilitySettings::accurate()).unwrap();
    eprintln!(
        "500: {:?} diff {:?} err {:?} steps {:?}",
        rep.multipliers.values, rep.method_difference, rep.accurate_error, rep.accurate_steps
    );
    assert_eq!(rep.stability, Stability::Stable);
    assert!(rep.method_difference.unwrap() < 2e-3);
    assert!(rep.accurate_error.unwrap() < 1e-8);

    let (hb, orbit) = bearing_p1(Preset::Converged, 800.0);
    let rep = orbit_stability(hb.system(), &orbit, &StabilitySettings::accurate()).unwrap();
    eprintln!(
        "800: {:?} diff {:?}",
        rep.multipliers.values, rep.method_difference
    );
    assert_eq!(rep.stability, Stability::Unstable(Exit::PeriodDoubling));
    let lead = rep.multipliers.leading();
    assert!(lead.re < -1.0 && lead.im.abs() < 1e-9 * lead.norm());

    // The paper preset with the published Floquet setting tells the same story.
    let (hb, orbit) = bearing_p1(Preset::Paper, 800.0);
    let rep = orbit_stability(hb.system(), &orbit, &StabilitySettings::paper()).unwrap();
    assert_eq!(rep.stability, Stability::Unstable(Exit::PeriodDoubling));
}

/// The branch-switching direction (the odd-harmonic null vector of the doubled HB Jacobian at a
/// period-doubling point) is the Floquet eigenvector of -1: its state at t = 0 is parallel to
/// the monodromy's eigenvector for the multiplier closest to -1 (velocities scaled by
/// 1/omega_f so that both units count).
#[test]
fn switching_direction_is_the_floquet_eigenvector_of_minus_one() {
    let omega = 697.50343;
    let (hb, orbit) = bearing_p1(Preset::Converged, omega);
    let mut hb2 = hb.with(2, Preset::Converged.discretisation(2)).unwrap();
    let base = hb_core::layout::rebase(&orbit.coeffs, hb.layout(), hb2.layout(), 2);
    let (dir, sigma) = cont::branches::odd_null_direction(&mut hb2, &base, omega).unwrap();
    assert!(
        sigma < 1e-6,
        "odd block nearly singular at the PD: {sigma:e}"
    );
    let phi = hb_core::Orbit {
        coeffs: dir,
        layout: hb2.layout(),
        period: 2,
        rho: hb2.rho(),
        omega,
    };
    let (mut q, mut qd) = ([0.0; 2], [0.0; 2]);
    phi.eval(0.0, &mut q, &mut qd);
    let wf = orbit.omega_f();
    let v_hb = [q[0], qd[0] / wf, q[1], qd[1] / wf];
    let st = orbit_stability(hb.system(), &orbit, &StabilitySettings::accurate()).unwrap();
    let mu = st
        .multipliers
        .values
        .iter()
        .min_by(|a, b| (*a + 1.0).norm().total_cmp(&(*b + 1.0).norm()))
        .unwrap();
    assert!((mu + 1.0).norm() < 1e-6 && mu.im == 0.0, "{mu}");
    let v = floquet::real_eigenvector(st.monodromy.as_ref().unwrap(), mu.re);
    // Monodromy state order (x, x', y, y').
    let v_fl = [v[0], v[1] / wf, v[2], v[3] / wf];
    let dot: f64 = v_hb.iter().zip(&v_fl).map(|(a, b)| a * b).sum();
    let norm = |x: &[f64; 4]| x.iter().map(|a| a * a).sum::<f64>().sqrt();
    let cos = dot.abs() / (norm(&v_hb) * norm(&v_fl));
    eprintln!("cosine of the angle: {cos}");
    assert!(cos > 0.9999, "angle cosine {cos}");
}
