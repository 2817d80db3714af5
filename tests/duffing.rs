//! The forced Duffing oscillator through the same `System` trait: its frequency response is
//! continued through both folds, and the fold frequencies match the closed-form amplitude
//! equation of the single-harmonic balance, solved independently here.

use cont::branches::{follow, BranchEnd, BranchSettings, SpecialKind};
use cont::engine::Settings;
use cont::stability::{orbit_stability, StabilitySettings};
use hb_core::models::{Duffing, DuffingParams};
use hb_core::{newton, Discretisation, HarmonicBalance};
use nalgebra::Complex;

/// Single-harmonic balance of `m x'' + c x' + k x + k3 x^3 = F cos(w t)`:
/// `G(A, w) = [s^2 + (c w)^2] A^2 - F^2 = 0`, `s = k - m w^2 + 3/4 k3 A^2`. On the response
/// curve, `w^2` solves a quadratic for each amplitude `A`; a fold (`dw/dA = 0`) also has
/// `dG/dA = 2 A (s^2 + c^2 w^2) + 3 k3 A^3 s = 0`. The folds are bracketed by a scan of the two
/// sheets `w(A)` and polished by Newton on `(G, dG/dA)` with a difference Jacobian.
fn closed_form_folds(p: &DuffingParams) -> Vec<f64> {
    let (m, c, k, k3, f) = (p.mass, p.damping, p.stiffness, p.cubic, p.force);
    let g = |a: f64, w: f64| {
        let s = k - m * w * w + 0.75 * k3 * a * a;
        (s * s + c * c * w * w) * a * a - f * f
    };
    let ga = |a: f64, w: f64| {
        let s = k - m * w * w + 0.75 * k3 * a * a;
        2.0 * a * (s * s + c * c * w * w) + 3.0 * k3 * a * a * a * s
    };
    let sheets = |a: f64| -> Option<(f64, f64)> {
        let al = k + 0.75 * k3 * a * a;
        let (qa, qb, qc) = (m * m, c * c - 2.0 * al * m, al * al - f * f / (a * a));
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return None;
        }
        let (x1, x2) = (
            (-qb - disc.sqrt()) / (2.0 * qa),
            (-qb + disc.sqrt()) / (2.0 * qa),
        );
        Some((x1.max(0.0).sqrt(), x2.max(0.0).sqrt()))
    };
    let mut folds = Vec::new();
    for sheet in 0..2 {
        let pick = |a: f64| sheets(a).map(|s| if sheet == 0 { s.0 } else { s.1 });
        let n = 4000;
        let amp = |i: usize| 0.05 + 5.0 * i as f64 / n as f64;
        for i in 1..n - 1 {
            if let (Some(w0), Some(w1), Some(w2)) =
                (pick(amp(i - 1)), pick(amp(i)), pick(amp(i + 1)))
            {
                if (w1 - w0) * (w2 - w1) < 0.0 {
                    let (mut a, mut w) = (amp(i), w1);
                    for _ in 0..50 {
                        let (h, e) = (1e-7 * a, 1e-7 * w);
                        let j = [
                            [
                                (g(a + h, w) - g(a - h, w)) / (2.0 * h),
                                (g(a, w + e) - g(a, w - e)) / (2.0 * e),
                            ],
                            [
                                (ga(a + h, w) - ga(a - h, w)) / (2.0 * h),
                                (ga(a, w + e) - ga(a, w - e)) / (2.0 * e),
                            ],
                        ];
                        let (r0, r1) = (g(a, w), ga(a, w));
                        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
                        let da = (r0 * j[1][1] - j[0][1] * r1) / det;
                        let dw = (j[0][0] * r1 - j[1][0] * r0) / det;
                        a -= da;
                        w -= dw;
                        if da.abs() < 1e-15 && dw.abs() < 1e-15 {
                            break;
                        }
                    }
                    folds.push(w);
                }
            }
        }
    }
    folds.sort_by(f64::total_cmp);
    folds
}

/// The hardening oscillator of these tests.
fn hardening() -> DuffingParams {
    DuffingParams {
        mass: 1.0,
        damping: 0.05,
        stiffness: 1.0,
        cubic: 0.1,
        force: 0.1,
    }
}

#[test]
fn duffing_response_passes_both_folds() {
    let p = hardening();
    let sys = Duffing::new(p).unwrap();
    // One harmonic; 8 samples project the cubic exactly (no aliasing of harmonic 3 onto 1).
    let mut hb = HarmonicBalance::new(sys, 1, Discretisation::sampled(1, 8)).unwrap();
    let (w0, w1) = (0.5, 2.0);
    let mut u = vec![0.0; hb.layout().len()];
    newton::solve(&mut hb, &mut u, w0, &Default::default()).unwrap();
    let mut settings = BranchSettings::new(w0, w1);
    settings.cont = Settings {
        u_scale: 0.1,
        lambda_scale: 0.1,
        ds: 0.05,
        ds_max: 0.5,
        ..settings.cont
    };
    let branch = follow(
        cont::branches::HbProblem::in_omega(hb),
        &u,
        w0,
        1.0,
        &settings,
        &mut |_| {},
    )
    .unwrap();
    assert!(
        matches!(branch.end, BranchEnd::Range(w) if w == w1),
        "{:?}",
        branch.end
    );
    let folds: Vec<f64> = branch
        .specials
        .iter()
        .filter(|s| s.kind == SpecialKind::Fold)
        .map(|s| s.omega)
        .collect();
    assert_eq!(folds.len(), 2, "two folds: {folds:?}");
    // Independent: the closed-form amplitude equation.
    let reference = closed_form_folds(&p);
    assert_eq!(
        reference.len(),
        2,
        "closed form has two folds: {reference:?}"
    );
    let (lo, hi) = (folds[0].min(folds[1]), folds[0].max(folds[1]));
    assert!(
        ((lo - reference[0]) / reference[0]).abs() < 1e-6,
        "lower fold {lo} vs closed form {}",
        reference[0]
    );
    assert!(
        ((hi - reference[1]) / reference[1]).abs() < 1e-6,
        "upper fold {hi} vs closed form {}",
        reference[1]
    );
    eprintln!("folds {folds:?}, closed form {reference:?}");
    // The middle branch between the folds is unstable (a saddle: real multiplier > 1).
    let idx: Vec<usize> = branch
        .specials
        .iter()
        .filter(|s| s.kind == SpecialKind::Fold)
        .map(|s| s.after)
        .collect();
    let middle = &branch.points[idx[0] + 1..=idx[1]];
    // Floquet analysis linearises along the one-harmonic orbit, which is not the exact Duffing
    // orbit, so the multiplier +1 sits slightly off the HB folds; judge away from them.
    let mid = middle
        .iter()
        .min_by(|a, b| {
            (a.omega() - 0.5 * (lo + hi))
                .abs()
                .total_cmp(&(b.omega() - 0.5 * (lo + hi)).abs())
        })
        .unwrap();
    let mu = mid.stability.multipliers.leading();
    assert!(
        !mid.stability.stable() && mu.re > 1.0 && mu.im == 0.0,
        "saddle at {}: {mu}",
        mid.omega()
    );
    let outer: Vec<_> = branch.points[..idx[0]]
        .iter()
        .chain(&branch.points[idx[1] + 2..])
        .collect();
    for b in outer {
        assert!(
            b.stability.stable(),
            "outer branches stable at {}",
            b.omega()
        );
    }
    for s in &branch.specials {
        assert!(s.located);
    }
    // Each point's residual norm (the steps' evaluated on the analysis thread) is that of the
    // balance at the point, bit for bit, and within the corrector's reach of zero.
    let mut check =
        HarmonicBalance::new(Duffing::new(p).unwrap(), 1, Discretisation::sampled(1, 8)).unwrap();
    for b in &branch.points {
        let norm = check.residual_norm(&b.point.u, b.omega());
        assert_eq!(
            b.point.residual_norm.to_bits(),
            norm.to_bits(),
            "at {}: {} vs {norm}",
            b.omega(),
            b.point.residual_norm
        );
        assert!(norm < 1e-8, "at {}: {norm}", b.omega());
    }
}

/// The Magnus step limit reached part-way (going down in Omega the period grows, and with it
/// the steps needed) is no failure: those points are kept, marked unconverged with their
/// estimates, and the branch goes on to the end of its range.
#[test]
fn floquet_step_limit_mid_branch_marks_the_points() {
    let p = hardening();
    let sys = Duffing::new(p).unwrap();
    let disc = Discretisation::sampled(5, 32);
    let mut hb = HarmonicBalance::new(sys, 1, disc).unwrap();
    let (w0, w1) = (0.5, 2.0);
    let mut u = vec![0.0; hb.layout().len()];
    newton::solve(&mut hb, &mut u, w1, &Default::default()).unwrap();
    let mut settings = BranchSettings::new(w0, w1).scales_for(&u, hb.layout());
    // A step limit that the start meets is exceeded part-way; no refinement allowed. The
    // acceptance rule is on the multipliers' estimate, so it is the one made tight.
    settings.stability.magnus.max_steps = 48;
    settings.stability.magnus.tolerance = 1e-12;
    settings.stability.multiplier_tolerance = 1e-12;
    settings.stability.refinements = 0;
    let branch = follow(
        cont::branches::HbProblem::in_omega(hb),
        &u,
        w1,
        -1.0,
        &settings,
        &mut |_| {},
    )
    .unwrap();
    assert!(
        matches!(branch.end, BranchEnd::Range(w) if w == w0),
        "{:?}",
        branch.end
    );
    let first_bad = branch
        .points
        .iter()
        .position(|p| !p.stability.converged)
        .expect("the step limit is reached part-way");
    assert!(first_bad >= 1, "the start meets the limit");
    let w = branch.points[first_bad].parameter();
    assert!(w > w0 && w < w1, "{w}");
    for p in &branch.points[first_bad..] {
        assert!(p.stability.accurate_error.unwrap().is_finite());
    }
}

/// The amplitudes of the single-harmonic balance at `w`: the positive roots of `G(A, w) = 0`,
/// bracketed on a fine amplitude grid and polished by bisection.
fn closed_form_amplitudes(p: &DuffingParams, w: f64) -> Vec<f64> {
    let (m, c, k, k3, f) = (p.mass, p.damping, p.stiffness, p.cubic, p.force);
    let g = |a: f64| {
        let s = k - m * w * w + 0.75 * k3 * a * a;
        (s * s + c * c * w * w) * a * a - f * f
    };
    let grid: Vec<f64> = (0..=20000)
        .map(|i| 1e-4 + 5.0 * i as f64 / 20000.0)
        .collect();
    let mut roots = Vec::new();
    for ab in grid.windows(2) {
        let (mut a, mut b) = (ab[0], ab[1]);
        if g(a) * g(b) > 0.0 {
            continue;
        }
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if g(a) * g(mid) <= 0.0 {
                b = mid;
            } else {
                a = mid;
            }
        }
        roots.push(0.5 * (a + b));
    }
    roots
}

/// `orbits_at` finds every orbit a diagram holds at one frequency: three between the folds (the
/// outer two stable, the middle one unstable), one outside, each with the amplitude of the
/// closed-form single-harmonic balance (exact for one harmonic on 8 samples).
#[test]
fn orbits_at_finds_every_coexisting_orbit() {
    let p = hardening();
    let disc = Discretisation::sampled(1, 8);
    let mut hb = HarmonicBalance::new(Duffing::new(p).unwrap(), 1, disc).unwrap();
    let (w0, w1) = (0.5, 2.0);
    let mut u = vec![0.0; hb.layout().len()];
    newton::solve(&mut hb, &mut u, w0, &Default::default()).unwrap();
    let settings = BranchSettings::new(w0, w1).scales_for(&u, hb.layout());
    let problem = cont::branches::HbProblem::in_omega(hb);
    let mut at = problem.clone();
    let d = cont::branches::diagram(problem, &u, |_| disc, 1, &settings, &mut |_, _| {}).unwrap();
    let folds = closed_form_folds(&p);
    assert_eq!(folds.len(), 2);
    for (w, expect) in [(0.5 * (folds[0] + folds[1]), 3), (0.9, 1), (1.9, 1)] {
        let found = cont::branches::orbits_at(&d, &mut at, w, &settings.stability).unwrap();
        let exact = closed_form_amplitudes(&p, w);
        assert_eq!((found.len(), exact.len()), (expect, expect), "at w = {w}");
        let mut amps: Vec<(f64, bool)> = found
            .iter()
            .map(|o| (o.u[1].hypot(o.u[2]), o.stable))
            .collect();
        amps.sort_by(|a, b| a.0.total_cmp(&b.0));
        for ((a, _), e) in amps.iter().zip(&exact) {
            assert!((a / e - 1.0).abs() < 1e-9, "at w = {w}: {a} vs {e}");
        }
        let stable: Vec<bool> = amps.iter().map(|a| a.1).collect();
        let want = if expect == 3 {
            vec![true, false, true]
        } else {
            vec![true]
        };
        assert_eq!(stable, want, "at w = {w}");
    }
}

/// One acceptance rule for the multipliers: a point whose estimate misses the tolerance is
/// refined (more steps, a tighter monodromy tolerance); one that cannot meet it is kept and
/// marked, never an abort, and no multiplier special point is located on it.
#[test]
fn floquet_acceptance_refines_then_marks() {
    use cont::stability::{orbit_stability, StabilitySettings};
    let p = hardening();
    let disc = Discretisation::sampled(5, 64);
    let mut hb = HarmonicBalance::new(Duffing::new(p).unwrap(), 1, disc).unwrap();
    let mut u = vec![0.0; hb.layout().len()];
    newton::solve(&mut hb, &mut u, 1.2, &Default::default()).unwrap();
    let orbit = newton::orbit(&hb, &u, 1.2);
    let base = StabilitySettings {
        cross_check: false,
        ..StabilitySettings::accurate()
    };
    let first = orbit_stability(hb.system(), &orbit, &base).unwrap();
    let e0 = first.accurate_error.unwrap();
    assert!(first.converged && e0 <= base.multiplier_tolerance);
    // A tolerance the first attempt misses: refined until it is met.
    let tight = StabilitySettings {
        multiplier_tolerance: 0.1 * e0,
        ..base
    };
    let refined = orbit_stability(hb.system(), &orbit, &tight).unwrap();
    assert!(refined.converged, "{refined:?}");
    assert!(refined.accurate_error.unwrap() <= 0.1 * e0);
    assert!(refined.accurate_steps.unwrap() > first.accurate_steps.unwrap());
    assert!(refined.multipliers.distance(&first.multipliers) <= 2.0 * e0);
    // A tolerance nothing meets: kept, marked, with its estimate.
    let never = StabilitySettings {
        multiplier_tolerance: 0.0,
        refinements: 1,
        ..base
    };
    let marked = orbit_stability(hb.system(), &orbit, &never).unwrap();
    assert!(!marked.converged);
    assert!(marked.accurate_error.unwrap().is_finite());
    // A whole diagram on such multipliers: complete in its points, folds located (they do not
    // depend on the multipliers), the unconverged points listed as a problem.
    let (w0, w1) = (0.5, 2.0);
    let mut u0 = vec![0.0; hb.layout().len()];
    newton::solve(&mut hb, &mut u0, w0, &Default::default()).unwrap();
    let mut settings = BranchSettings::new(w0, w1).scales_for(&u0, hb.layout());
    settings.stability = never;
    let d = cont::branches::diagram(
        cont::branches::HbProblem::in_omega(hb),
        &u0,
        |_| disc,
        2,
        &settings,
        &mut |_, _| {},
    )
    .unwrap();
    let b = &d.branches[0].branch;
    assert!(matches!(b.end, BranchEnd::Range(w) if w == w1));
    assert!(b.points.iter().all(|p| !p.stability.converged));
    let folds = b
        .specials
        .iter()
        .filter(|s| s.kind == SpecialKind::Fold)
        .count();
    assert_eq!((folds, b.specials.len()), (2, 2));
    assert!(d.complete(), "{:?}", d.problems);
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("unconverged multipliers")),
        "{:?}",
        d.notes
    );
}

/// A panic on the continuation's thread (here from the model, after a number of force
/// evaluations on that thread) propagates out of `follow` instead of leaving the analysis
/// thread waiting for points that never come (which would hang the scope).
#[test]
fn a_panic_in_the_continuation_ends_the_analysis_thread() {
    use hb_core::System;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;
    #[derive(Clone)]
    struct Panicky {
        inner: Duffing,
        calls: Arc<AtomicUsize>,
    }
    impl Panicky {
        fn count(&self) {
            // The test's own thread is named; the analysis thread is not.
            if std::thread::current().name().is_some()
                && self.calls.fetch_add(1, Ordering::Relaxed) > 1_500
            {
                panic!("planned failure of the model");
            }
        }
    }
    impl System for Panicky {
        fn ndof(&self) -> usize {
            self.inner.ndof()
        }
        fn mass(&self) -> &[f64] {
            self.inner.mass()
        }
        fn damping(&self) -> &[f64] {
            self.inner.damping()
        }
        fn phase_period(&self) -> f64 {
            self.inner.phase_period()
        }
        fn force(&self, phi: f64, q: &[f64], qd: &[f64], f: &mut [f64]) {
            self.count();
            self.inner.force(phi, q, qd, f);
        }
        fn excitation(&self, phi: f64, f: &mut [f64]) {
            self.inner.excitation(phi, f);
        }
        fn force_and_tangents(
            &self,
            phi: f64,
            q: &[f64],
            qd: &[f64],
            f: &mut [f64],
            kq: &mut [f64],
            kqd: &mut [f64],
        ) {
            self.count();
            self.inner.force_and_tangents(phi, q, qd, f, kq, kqd);
        }
    }
    let p = DuffingParams {
        mass: 1.0,
        damping: 0.05,
        stiffness: 1.0,
        cubic: 0.1,
        force: 0.1,
    };
    let calls = Arc::new(AtomicUsize::new(0));
    let model = Panicky {
        inner: Duffing::new(p).unwrap(),
        calls: calls.clone(),
    };
    let mut hb = HarmonicBalance::new(model, 1, Discretisation::sampled(3, 16)).unwrap();
    let mut u = vec![0.0; hb.layout().len()];
    newton::solve(&mut hb, &mut u, 0.5, &Default::default()).unwrap();
    let settings = BranchSettings::new(0.5, 2.0).scales_for(&u, hb.layout());
    let (done, wait) = std::sync::mpsc::channel();
    std::thread::Builder::new()
        .name("follower".into())
        .spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                cont::branches::follow(
                    cont::branches::HbProblem::in_omega(hb),
                    &u,
                    0.5,
                    1.0,
                    &settings,
                    &mut |_| {},
                )
            }));
            let _ = done.send(r.is_err());
        })
        .unwrap();
    let panicked = wait
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("follow returned or panicked within a minute");
    assert!(panicked, "the planned panic reached the caller");
    assert!(calls.load(Ordering::Relaxed) > 1_500);
}

/// Strongly damped over a long period: pyHarm's tutorial Duffing (`c = 0.3`, `k = k3 = F = 1`)
/// at speeds down to 0.01 rad/s, where the multipliers are `e^(-c T / 2)`, 1e-41 at 0.01. The
/// accurate multipliers are computed (the coarse Magnus products overflow at first) and obey
/// Liouville's identity, `mu_1 mu_2 = det M = exp(-c T / m)`, and the product of Hsu's agrees.
#[test]
fn floquet_of_a_strongly_damped_orbit_over_a_long_period() {
    let p = DuffingParams {
        mass: 1.0,
        damping: 0.3,
        stiffness: 1.0,
        cubic: 1.0,
        force: 1.0,
    };
    let model = Duffing::new(p).unwrap();
    for omega in [0.01, 0.03, 0.1, 0.15] {
        let mut hb =
            HarmonicBalance::new(model.clone(), 1, Discretisation::sampled(16, 128)).unwrap();
        let mut u = vec![0.0; hb.layout().len()];
        newton::solve(&mut hb, &mut u, omega, &Default::default()).unwrap();
        let orbit = newton::orbit(&hb, &u, omega);
        let period = std::f64::consts::TAU / omega;
        let liouville = (-p.damping * period / p.mass).exp();
        for settings in [StabilitySettings::accurate(), StabilitySettings::paper()] {
            let s = orbit_stability(&model, &orbit, &settings)
                .unwrap_or_else(|e| panic!("Omega = {omega}: {e}"));
            let det: Complex<f64> = s.multipliers.values.iter().product();
            // The methods' tolerances are absolute (what decides stability): relative to
            // multipliers of 1e-41 they still give three digits.
            assert!(
                (det - liouville).norm() <= 1e-3 * liouville,
                "Omega = {omega}: det {det} against exp(-c T) = {liouville:e}"
            );
            for mu in &s.multipliers.values {
                let bar = s.accurate_error.unwrap_or(0.0) + 1e-3 * liouville.sqrt();
                assert!(
                    (mu.norm() - liouville.sqrt()).abs() <= bar,
                    "Omega = {omega}: {mu}"
                );
            }
            assert!(s.stable() && s.converged, "Omega = {omega}");
        }
    }
}

/// A model without linear stiffness (a cubic spring alone) has a singular Jacobian at rest:
/// no stiffness acts on the mean. Newton from zero now steps along the regular directions and
/// ends on the orbit of the single-harmonic balance's closed form (exact for one harmonic on
/// 8 samples); an orbit whose own Jacobian is singular is still refused (the undamped
/// oscillator with its second harmonic at resonance, an unforced free oscillation).
#[test]
fn newton_starts_where_the_jacobian_is_singular_at_rest() {
    let p = DuffingParams {
        mass: 1.0,
        damping: 0.1,
        stiffness: 0.0,
        cubic: 1.0,
        force: 0.5,
    };
    let model = Duffing::new(p).unwrap();
    for w in [2.0, 3.0] {
        let mut hb = HarmonicBalance::new(model.clone(), 1, Discretisation::sampled(1, 8)).unwrap();
        let mut u = vec![0.0; hb.layout().len()];
        newton::solve(&mut hb, &mut u, w, &Default::default()).unwrap();
        let lay = hb.layout();
        let a = u[lay.cos(0, 1)].hypot(u[lay.sin(0, 1)]);
        let closed = closed_form_amplitudes(&p, w);
        assert!(
            closed.iter().any(|c| (a - c).abs() <= 1e-9 * c),
            "Omega = {w}: amplitude {a} against {closed:?}"
        );
        assert!(u[lay.mean(0)].abs() <= 1e-12, "mean {}", u[lay.mean(0)]);
    }
    let undamped = hb_core::models::file::model_from_str(
        r#"{ "schema": "hbcont.model", "schema_version": 1, "dofs": ["x"],
          "mass": { "diagonal": [1.0] }, "damping": { "diagonal": [0.0] },
          "stiffness": { "diagonal": [1.0] },
          "excitation": { "harmonics": [ { "k": 1, "cos": { "x": 1.0 } } ] } }"#,
        &|_| Err("no files".into()),
    )
    .unwrap();
    let mut hb = HarmonicBalance::new(undamped, 1, Discretisation::sampled(4, 16)).unwrap();
    let mut u = vec![0.0; hb.layout().len()];
    let e = newton::solve(&mut hb, &mut u, 0.5, &Default::default()).unwrap_err();
    assert!(
        matches!(e, hb_core::HbError::SingularJacobian { .. }),
        "{e}"
    );
}

/// `branches` with the user's discretisation (`--harmonics 1 --samples 8`, through the typed
/// request) on a model file of the hardening Duffing: its folds are the closed form's of the
/// single-harmonic balance, and the diagram says its discretisation is `given`.
#[test]
fn a_given_discretisation_gives_the_single_harmonic_folds() {
    let p = hardening();
    let text = format!(
        r#"{{ "schema": "hbcont.model", "schema_version": 1, "dofs": ["x"],
          "mass": {{ "diagonal": [{}] }}, "damping": {{ "diagonal": [{}] }},
          "stiffness": {{ "diagonal": [{}] }},
          "excitation": {{ "harmonics": [ {{ "k": 1, "cos": {{ "x": {} }} }} ] }},
          "elements": [ {{ "type": "cubic_spring", "direction": {{ "x": 1.0 }}, "stiffness": {} }} ] }}"#,
        p.mass, p.damping, p.stiffness, p.force, p.cubic
    );
    let loaded = hbcont::io::model_from_text(&text, std::path::Path::new(""), "duffing").unwrap();
    let req = hbcont::jobs::branches::BranchesRequest::default()
        .omega_range(0.5, 2.0)
        .discretisation(1, 8)
        .max_period(1);
    let c = hbcont::jobs::branches::branches(&req, loaded, &mut |_, _| {}).unwrap();
    let mut folds: Vec<f64> = c
        .diagram
        .specials
        .iter()
        .filter(|s| s.special.kind == SpecialKind::Fold)
        .map(|s| s.special.parameter)
        .collect();
    folds.sort_by(f64::total_cmp);
    let mut closed = closed_form_folds(&p);
    closed.sort_by(f64::total_cmp);
    assert_eq!(folds.len(), closed.len(), "{folds:?} against {closed:?}");
    for (f, c) in folds.iter().zip(&closed) {
        assert!(
            (f - c).abs() <= 1e-7 * c,
            "fold {f} against the closed form's {c}"
        );
    }
    let files = hbcont::wire::diagram_files(&c, &[]).unwrap();
    let diagram: serde_json::Value = serde_json::from_slice(&files[0].1).unwrap();
    assert_eq!(diagram["settings"]["discretisation"], "given");
    assert_eq!(diagram["settings"]["harmonics_p1"], 1);
}
