//! Reference tests: the period-1 orbit at Omega = 500 rad/s against the published coefficients
//! (paper preset) and the independently converged ones (converged preset).

use hb_core::models::{Bearing, BearingParams};
use hb_core::newton::{self, error_estimate};
use hb_core::{HarmonicBalance, Preset};

fn solve(preset: Preset, omega: f64) -> (HarmonicBalance<Bearing>, Vec<f64>) {
    let (hb, orbit) = hbcont_tests::bearing_p1(preset, omega);
    (hb, orbit.coeffs)
}

/// The published values are printed to 11 significant digits; our paper-preset solution must
/// reproduce them to 1e-6 relative on every term above 1e-9 m (the criterion).
#[test]
fn paper_preset_matches_published_coefficients() {
    let reference = hb_core_reference();
    let (hb, p) = solve(Preset::Paper, 500.0);
    let lay = hb.layout();
    let x = &reference.published.x;
    let mut pairs = vec![(p[lay.mean(0)], x.mean)];
    for k in 1..=4 {
        pairs.push((p[lay.cos(0, k)], x.cos[k - 1]));
        pairs.push((p[lay.sin(0, k)], x.sin[k - 1]));
    }
    let mut checked = 0;
    for (ours, theirs) in pairs {
        eprintln!("ours {ours:.10e} published {theirs:.10e}");
        if theirs.abs() > 1e-9 {
            assert!(
                ((ours - theirs) / theirs).abs() < 1e-6,
                "{ours} vs {theirs}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 6, "mean, c1, s1, c2, s2, c3 exceed 1e-9 m");
}

/// The converged preset against the independent 64-harmonic, 1024-sample reference: 1e-5
/// relative on the mean and the first harmonic of x and y.
#[test]
fn converged_preset_matches_converged_reference() {
    let reference = hb_core_reference();
    let (hb, p) = solve(Preset::Converged, 500.0);
    let lay = hb.layout();
    let y = reference.converged.y.as_ref().unwrap();
    for (d, c) in [(0, &reference.converged.x), (1, y)] {
        for (ours, theirs) in [
            (p[lay.mean(d)], c.mean),
            (p[lay.cos(d, 1)], c.cos[0]),
            (p[lay.sin(d, 1)], c.sin[0]),
        ] {
            eprintln!(
                "dof {d}: ours {ours:.10e} reference {theirs:.10e} rel {:.2e}",
                ((ours - theirs) / theirs).abs()
            );
            assert!(
                ((ours - theirs) / theirs).abs() < 1e-5,
                "dof {d}: {ours} vs {theirs}"
            );
        }
    }
    let est = error_estimate(&hb, &p, 500.0).unwrap();
    eprintln!("{est:?}");
    // The a-posteriori estimate must be small and consistent with the measured error.
    assert!(est.mean < 1e-5 && est.first_harmonic < 1e-5, "{est:?}");
}

fn hb_core_reference() -> hbcont_tests::Reference {
    hbcont_tests::p1_omega500()
}

/// A cold start (mean at clearance plus static deflection, harmonics zero) converges for period
/// 1 at every Omega from 450 to 1000 rad/s, in both presets, to a small residual.
#[test]
fn cold_start_converges_from_450_to_1000() {
    for preset in [Preset::Paper, Preset::Converged] {
        let mut omega: f64 = 450.0;
        while omega <= 1000.0 {
            let bearing = Bearing::new(BearingParams::default()).unwrap();
            let x0 = bearing.static_deflection();
            let mut hb = HarmonicBalance::new(bearing, 1, preset.discretisation(1)).unwrap();
            let mut p = vec![0.0; hb.layout().len()];
            p[hb.layout().mean(0)] = x0;
            let rep = newton::solve(&mut hb, &mut p, omega, &Default::default())
                .unwrap_or_else(|e| panic!("{preset:?} at {omega}: {e}"));
            assert!(
                rep.residual_norm < 1e-10,
                "{preset:?} at {omega}: residual {}",
                rep.residual_norm
            );
            omega += 5.0;
        }
    }
}

/// Non-convergence is an error carrying Omega, the iterations and the residual.
#[test]
fn newton_failure_reports_its_numbers() {
    let bearing = Bearing::new(BearingParams::default()).unwrap();
    let mut hb = HarmonicBalance::new(bearing, 1, Preset::Converged.discretisation(1)).unwrap();
    let mut p = vec![0.0; hb.layout().len()];
    p[0] = 2.3e-5;
    let settings = hb_core::NewtonSettings {
        max_iterations: 2,
        ..Default::default()
    };
    match newton::solve(&mut hb, &mut p, 640.0, &settings) {
        Err(hb_core::HbError::NewtonDiverged {
            omega,
            iterations,
            residual_norm,
            ..
        }) => {
            assert_eq!(omega, 640.0);
            assert_eq!(iterations, 2);
            assert!(residual_norm > 0.0 && residual_norm.is_finite());
            let msg = hb_core::HbError::NewtonDiverged {
                omega,
                iterations,
                residual_norm,
                step_norm: 0.1,
            }
            .to_string();
            assert!(msg.contains("640") && msg.contains("2 iterations"), "{msg}");
        }
        other => panic!("expected NewtonDiverged, got {other:?}"),
    }
    // All balls out of contact: the mean-force rows vanish and the Jacobian is singular.
    let mut q = vec![0.0; hb.layout().len()];
    assert!(matches!(
        newton::solve(&mut hb, &mut q, 640.0, &Default::default()),
        Err(hb_core::HbError::SingularJacobian { .. })
    ));
}

/// Next to a resonance the cold start can fail (8 balls, 1.5e-5 m clearance, 10 N at 480
/// rad/s); the fallback then starts at a nearby speed and continues to the requested one.
#[test]
fn cold_start_failure_falls_back_to_continuation() {
    let params = BearingParams {
        balls: 8.0,
        clearance: 1.5e-5,
        load: 10.0,
        ..Default::default()
    };
    let bearing = Bearing::new(params).unwrap();
    let mut hb =
        HarmonicBalance::new(bearing.clone(), 1, Preset::Converged.discretisation(1)).unwrap();
    let mut cold = vec![0.0; hb.layout().len()];
    cold[0] = bearing.static_deflection();
    let mut direct = cold.clone();
    assert!(
        newton::solve(&mut hb, &mut direct, 480.0, &Default::default()).is_err(),
        "the cold start fails here"
    );
    let settings = cont::branches::BranchSettings::new(240.0, 960.0);
    let mut problem = cont::branches::HbProblem::in_omega(hb.clone());
    let u = cont::branches::solve_with_fallback(&mut problem, &cold, 480.0, &settings).unwrap();
    assert!(hb.residual_norm(&u, 480.0) < 1e-10);
}
