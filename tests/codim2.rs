//! Two-parameter curves against closed forms: the fold curve of the forced Duffing oscillator
//! in the (Omega, F) plane, followed on the harmonic balance's minimally augmented system with
//! one harmonic, lies on the fold locus of the single-harmonic amplitude equation, and its
//! turning point in F is the cusp of that equation.

use std::sync::Arc;

use cont::branches::{follow, BranchSettings, HbProblem, Rebuild, SpecialKind};
use cont::codim2::{trace, CurveEnd, CurveKind, CurveProblem};
use hb_core::models::{Duffing, DuffingParams};
use hb_core::{newton, Discretisation, HarmonicBalance};

const P: DuffingParams = DuffingParams {
    mass: 1.0,
    damping: 0.05,
    stiffness: 1.0,
    cubic: 0.5,
    force: 0.1,
};

/// `G(s, w) = s [(k - m w^2 + b s)^2 + (c w)^2]` with `s = A^2`, `b = 3/4 k3`: the amplitude
/// equation is `G = F^2`, and a fold in `w` at fixed `F` has `dG/ds = 0`:
/// `3 b^2 s^2 + 4 b kap s + kap^2 + c^2 w^2 = 0`, `kap = k - m w^2`.
fn fold_residuals(s: f64, w: f64, f: f64) -> (f64, f64) {
    let (m, c, k, b) = (P.mass, P.damping, P.stiffness, 0.75 * P.cubic);
    let kap = k - m * w * w;
    let g = s * ((kap + b * s).powi(2) + (c * w).powi(2));
    let gs = 3.0 * b * b * s * s + 4.0 * b * kap * s + kap * kap + (c * w).powi(2);
    (g - f * f, gs)
}

#[test]
fn duffing_fold_curve_is_the_amplitude_equations_and_turns_at_its_cusp() {
    let disc = Discretisation::sampled(1, 8);
    let model = Duffing::new(P).unwrap();
    let hb = HarmonicBalance::new(model, 1, disc).unwrap();
    // The folds of the response at F = 0.1 by one-parameter continuation.
    let mut u0 = vec![0.0; hb.layout().len()];
    let mut h = hb.clone();
    newton::solve(&mut h, &mut u0, 0.5, &Default::default()).unwrap();
    let settings = BranchSettings::new(0.5, 2.0).scales_for(&u0, hb.layout());
    let branch = follow(
        HbProblem::in_omega(h),
        &u0,
        0.5,
        1.0,
        &settings,
        &mut |_| {},
    )
    .unwrap();
    let folds: Vec<_> = branch
        .specials
        .iter()
        .filter(|s| s.kind == SpecialKind::Fold)
        .collect();
    assert_eq!(folds.len(), 2);
    let build: Rebuild<Duffing> = Arc::new(|f: f64| Duffing::new(DuffingParams { force: f, ..P }));
    let lay = hb.layout();
    let amp2 = |u: &[f64]| u[lay.cos(0, 1)].powi(2) + u[lay.sin(0, 1)].powi(2);
    let mut cusp = Vec::new();
    for fold in &folds {
        let (u, w) = (&fold.at.point.u, fold.omega);
        for dir in [1.0, -1.0] {
            let problem = CurveProblem::new(
                CurveKind::Fold,
                hb.clone(),
                build.clone(),
                P.force,
                P.force,
                u,
                w,
                settings.cont.u_scale,
                settings.cont.lambda_scale,
            )
            .unwrap();
            let mut cs = settings.cont;
            cs.lambda_min = 0.005;
            cs.lambda_max = 0.3;
            cs.lambda_scale = 0.01;
            cs.max_steps = 400;
            let half = trace(
                problem,
                u,
                w,
                P.force,
                dir,
                cs,
                (0.3, 3.0),
                1e-10,
                &[],
                None,
                &mut |_, _| {},
            )
            .unwrap();
            assert!(half.points.len() > 5, "{:?}", half.end);
            assert!(!matches!(half.end, CurveEnd::Failed(_)), "{:?}", half.end);
            for p in &half.points {
                let (g, gs) = fold_residuals(amp2(&p.u), p.omega, p.parameter);
                // Scales: G ~ F^2 and dG/ds ~ kap^2 near resonance.
                assert!(
                    g.abs() < 1e-9 * p.parameter.powi(2).max(1e-6),
                    "G at {p:?}: {g}"
                );
                assert!(
                    gs.abs() < 1e-7,
                    "dG/ds at F = {}, w = {}: {gs}",
                    p.parameter,
                    p.omega
                );
            }
            cusp.extend(half.turning.clone());
        }
    }
    // The two fold curves are one curve through the cusp, where the two roots s of dG/ds = 0
    // coincide: kap^2 = 3 (c w)^2 (hardening: kap = -sqrt(3) c w). Found from both folds.
    assert!(!cusp.is_empty());
    for t in &cusp {
        let (m, c, k) = (P.mass, P.damping, P.stiffness);
        let kap = k - m * t.omega * t.omega;
        assert!(t.located);
        assert!(
            (kap + 3f64.sqrt() * c * t.omega).abs() < 1e-6,
            "cusp at w = {}, F = {}: kap {kap} against {}",
            t.omega,
            t.parameter,
            -3f64.sqrt() * c * t.omega
        );
    }
}

/// The Mathieu oscillator `x'' + (1 + mu cos(Omega t)) x = 0` in `tau = Omega t / 2`:
/// `x'' + (a - 2 q cos 2 tau) x = 0` with `a = 4 / Omega^2`, `q = -2 mu / Omega^2`. Its rest
/// position is a period-1 orbit that period-doubles on the transition curves of the principal
/// tongue, `a = a1(q)` and `a = b1(q)`.
fn mathieu(mu: f64) -> Result<hb_core::models::Model, hb_core::HbError> {
    let text = format!(
        r#"{{
  "schema": "hbcont.model", "schema_version": 1,
  "dofs": ["x"],
  "mass": {{ "diagonal": [1.0] }},
  "excitation": {{ "constant": {{ "x": 0.0 }} }},
  "elements": [ {{ "type": "linear_spring", "direction": {{ "x": 1.0 }}, "stiffness": 1.0,
                  "modulation": [ {{ "k": 1, "cos": {mu:?} }} ] }} ]
}}"#
    );
    hb_core::models::file::model_from_str(&text, &|_: &str| Err("no files".to_string()))
}

/// The characteristic values of the classical recurrences for the period-`2 pi` Mathieu
/// functions: `ce_1` (`a1`) and `se_1` (`b1`), the smallest eigenvalue of the symmetric
/// tridiagonal matrix `diag(1 +- q, 9, 25, 49, ...)` with `q` off the diagonal (30 terms:
/// converged to rounding for `|q| < 1`). McLachlan's series to `q^5` agrees to 1e-8 only up to
/// `|q| = 0.2`.
fn characteristic(q: f64, sign: f64) -> f64 {
    let n = 30;
    let mut m = nalgebra::DMatrix::zeros(n, n);
    for k in 0..n {
        m[(k, k)] = ((2 * k + 1) * (2 * k + 1)) as f64;
        if k + 1 < n {
            m[(k, k + 1)] = q;
            m[(k + 1, k)] = q;
        }
    }
    m[(0, 0)] = 1.0 + sign * q;
    m.symmetric_eigen().eigenvalues.min()
}
fn a1(q: f64) -> f64 {
    characteristic(q, 1.0)
}
fn b1(q: f64) -> f64 {
    characteristic(q, -1.0)
}

#[test]
fn mathieu_period_doubling_curves_are_the_transition_curves() {
    let disc = Discretisation::sampled(8, 64);
    let mu0 = 0.2;
    let hb = HarmonicBalance::new(mathieu(mu0).unwrap(), 1, disc).unwrap();
    let u0 = vec![0.0; hb.layout().len()];
    let mut settings = BranchSettings::new(1.5, 2.5);
    settings.cont.u_scale = 1.0;
    let branch = follow(
        HbProblem::in_omega(hb.clone()),
        &u0,
        1.5,
        1.0,
        &settings,
        &mut |_| {},
    )
    .unwrap();
    let pds: Vec<_> = branch
        .specials
        .iter()
        .filter(|s| s.kind == SpecialKind::PeriodDoubling)
        .collect();
    assert_eq!(pds.len(), 2, "{:?}", branch.specials);
    let build: Rebuild<hb_core::models::Model> = Arc::new(mathieu);
    let mut seen = 0;
    for pd in &pds {
        for dir in [1.0, -1.0] {
            let problem = CurveProblem::new(
                CurveKind::PeriodDoubling,
                hb.clone(),
                build.clone(),
                mu0,
                mu0,
                &pd.at.point.u,
                pd.omega,
                1.0,
                settings.cont.lambda_scale,
            )
            .unwrap();
            let mut cs = settings.cont;
            cs.lambda_min = 0.02;
            cs.lambda_max = 0.5;
            cs.lambda_scale = 0.01;
            cs.max_steps = 400;
            let half = trace(
                problem,
                &pd.at.point.u,
                pd.omega,
                mu0,
                dir,
                cs,
                (1.0, 3.0),
                1e-10,
                &[],
                None,
                &mut |_, _| {},
            )
            .unwrap();
            assert!(
                matches!(half.end, CurveEnd::ParameterBound { .. }),
                "{:?} after {} points",
                half.end,
                half.points.len()
            );
            for p in &half.points {
                let (a, q) = (4.0 / p.omega.powi(2), -2.0 * p.parameter / p.omega.powi(2));
                let off = (a - a1(q)).abs().min((a - b1(q)).abs());
                assert!(
                    off < 1e-10,
                    "mu {}, Omega {}: a {a} against a1 {} b1 {}",
                    p.parameter,
                    p.omega,
                    a1(q),
                    b1(q)
                );
                // The orbit stays the rest position.
                assert!(p.u.iter().all(|x| x.abs() < 1e-12));
                seen += 1;
            }
        }
    }
    assert!(seen > 20, "{seen} points");
}
