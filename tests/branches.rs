//! The bearing's branch diagram over 480..1000 rad/s (converged preset): the branch checker on
//! period 1 and on every branch switched from it, and the special points stated in the README.

use cont::branches::{diagram, BranchEnd, BranchSettings, SpecialKind};
use hb_core::Preset;
use hbcont_tests::{bearing_p1, check_branch};

fn bearing() -> hb_core::models::Bearing {
    hb_core::models::Bearing::new(hb_core::models::BearingParams::default()).unwrap()
}

/// The default bearing's diagram over 480..1000 rad/s up to `max_period`.
fn default_diagram(max_period: usize) -> cont::branches::Diagram {
    let preset = Preset::Converged;
    let (hb1, orbit) = bearing_p1(preset, 480.0);
    diagram(
        cont::branches::HbProblem::in_omega(hb1),
        &orbit.coeffs,
        |p| preset.discretisation(p),
        max_period,
        &BranchSettings::new(480.0, 1000.0),
        &mut |_, _| {},
    )
    .unwrap()
}

#[test]
fn default_bearing_diagram() {
    let d = default_diagram(2);
    for b in &d.branches {
        check_branch(&b.id, &bearing(), &b.branch, (480.0, 1000.0));
    }
    // Period 1: stable, then unstable through -1 between two PD points, then stable again.
    let p1 = &d.branches[0].branch;
    assert!(matches!(p1.end, BranchEnd::Range(w) if w == 1000.0));
    let pds: Vec<_> = d.specials.iter().filter(|s| s.branch == "p1").collect();
    assert_eq!(pds.len(), 2, "two special points on period 1");
    assert!(pds
        .iter()
        .all(|s| s.special.kind == SpecialKind::PeriodDoubling));
    // Values quoted in the README (Floquet location tolerance 1e-6 rad/s; the discretisation
    // moves them by about 1e-4 rad/s, see docs/convergence.md).
    assert!(
        (pds[0].special.omega - 697.50343).abs() < 1e-4,
        "{}",
        pds[0].special.omega
    );
    assert!(
        (pds[1].special.omega - 953.98951).abs() < 1e-4,
        "{}",
        pds[1].special.omega
    );
    for p in &p1.points {
        let inside = p.omega() > pds[0].special.omega && p.omega() < pds[1].special.omega;
        assert_eq!(
            p.stability.stable(),
            !inside,
            "p1 stability at {}",
            p.omega()
        );
    }
    // One period-2 branch joins both PD points: born at pd-1, it returns at pd-2, which is
    // therefore not switched from a second time.
    assert_eq!(d.branches.len(), 2);
    let p2 = &d.branches[1];
    assert_eq!(p2.parent.as_deref(), Some("pd-1"));
    assert!(
        matches!(p2.branch.end, BranchEnd::Returned(w) if (w - pds[1].special.omega).abs() < 1e-9)
    );
    assert_eq!(pds[0].child.as_deref(), Some("p2-a"));
    assert_eq!(pds[1].child.as_deref(), Some("p2-a"));
    // Its ends are the doubled period-1 orbits at the PD points (odd harmonics zero).
    let lay = p2.branch.points[0].orbit.layout;
    for end in [&p2.branch.points[0], p2.branch.points.last().unwrap()] {
        assert!(hb_core::layout::odd_fraction(&end.point.u, lay) == 0.0);
    }
    // The PD is subcritical: the branch runs down from pd-1 to a fold near 492.8 rad/s before
    // climbing to pd-2. (The sampled AFT at the preset's 1024 samples adds a second fold 1.5e-3
    // rad/s above pd-1, which 2048 samples and the event-driven AFT do not have:
    // `special_point_error_bars_predict_the_refined_locations`.)
    let kinds: Vec<(&str, f64)> = d
        .specials
        .iter()
        .filter(|s| s.branch == "p2-a")
        .map(|s| (s.special.kind.label(), s.special.omega))
        .collect();
    let folds: Vec<f64> = kinds
        .iter()
        .filter(|k| k.0 == "fold")
        .map(|k| k.1)
        .collect();
    assert_eq!(folds.len(), 1, "{kinds:?}");
    assert!((folds[0] - 492.79).abs() < 0.05, "{kinds:?}");
    assert_eq!(kinds.iter().filter(|k| k.0 == "pd").count(), 2, "{kinds:?}");
    assert_eq!(kinds.iter().filter(|k| k.0 == "ns").count(), 4, "{kinds:?}");
}

/// `max_period = 4` also follows the period-4 branch born on period 2: it joins pd-3 and pd-4
/// of the period-2 branch and passes the branch checker.
#[test]
fn period_four_branch_joins_two_period_two_pd_points() {
    let d = default_diagram(4);
    let p4: Vec<_> = d.branches.iter().filter(|b| b.branch.period == 4).collect();
    assert_eq!(p4.len(), 1);
    check_branch(&p4[0].id, &bearing(), &p4[0].branch, (480.0, 1000.0));
    let parent = d
        .specials
        .iter()
        .find(|s| Some(&s.id) == p4[0].parent.as_ref())
        .unwrap();
    assert_eq!(parent.branch, "p2-a");
    let BranchEnd::Returned(w) = p4[0].branch.end else {
        panic!("{:?}", p4[0].branch.end)
    };
    let arrival = d
        .specials
        .iter()
        .find(|s| s.branch == "p2-a" && (s.special.omega - w).abs() < 1e-9)
        .unwrap();
    assert_eq!(arrival.child.as_deref(), Some(p4[0].id.as_str()));
    assert!(
        (parent.special.omega - 785.3886).abs() < 1e-3 && (w - 864.6178).abs() < 1e-3,
        "{} {w}",
        parent.special.omega
    );
}

/// A corrector that cannot converge ends the branch with a typed error that carries Omega and
/// the last good point; the points computed so far are kept.
#[test]
fn failure_keeps_the_branch_and_reports_numbers() {
    let (hb, orbit) = bearing_p1(Preset::Converged, 480.0);
    let u0 = orbit.coeffs;
    let mut s = BranchSettings::new(480.0, 1000.0);
    // One corrector iteration can never reach the tolerance from a predictor.
    s.cont.max_corrector_iterations = 1;
    s.cont.ds_min = 1e-3;
    let b = cont::branches::follow(
        cont::branches::HbProblem::in_omega(hb),
        &u0,
        480.0,
        1.0,
        &s,
        &mut |_| {},
    )
    .unwrap();
    match &b.end {
        BranchEnd::Failed(cont::ContError::StepTooSmall {
            ds,
            ds_min,
            last_lambda,
            ..
        }) => {
            assert!(ds < ds_min);
            assert_eq!(*last_lambda, 480.0);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(b.points.len(), 1, "the first point is kept");
    assert!(b.points[0].stability.stable());
}

/// Continuation in a model parameter finds the same special points as continuation in Omega:
/// at the fixed Omega of pd-1 (located in Omega at load 6 N), continuing in the load from 5.5
/// to 6.5 N meets a period-doubling point at 6 N (to the location tolerances of both runs),
/// and switches onto its period-2 branch, whose orbits carry odd harmonics.
#[test]
fn period_doubling_in_the_load_matches_the_one_in_omega() {
    use cont::branches::{HbProblem, Parameter};
    use hb_core::models::{BearingParams, Model};
    let omega_pd = default_diagram(1)
        .specials
        .iter()
        .find(|s| s.id == "pd-1")
        .unwrap()
        .special
        .omega;
    let preset = Preset::Converged;
    let build = |load: f64| {
        Model::from_bearing(&BearingParams {
            load,
            ..Default::default()
        })
    };
    let model = build(5.5);
    let mut hb = hb_core::HarmonicBalance::new(model.clone(), 1, preset.discretisation(1)).unwrap();
    let lay = hb.layout();
    let mut u = model.cold_start(lay);
    hb_core::newton::solve(&mut hb, &mut u, omega_pd, &Default::default()).unwrap();
    let param = Parameter::Model {
        name: "/load".into(),
        omega: omega_pd,
        scale: 6.0,
        build: std::sync::Arc::new(move |l| Ok(build(l))),
    };
    let settings = BranchSettings::new(5.5, 6.5).scales_for(&u, lay);
    let d = diagram(
        HbProblem::new(hb, param),
        &u,
        |p| preset.discretisation(p),
        2,
        &settings,
        &mut |_, _| {},
    )
    .unwrap();
    let pds: Vec<_> = d
        .specials
        .iter()
        .filter(|s| s.branch == "p1" && s.special.kind == SpecialKind::PeriodDoubling)
        .collect();
    assert_eq!(pds.len(), 1, "one PD in 5.5..6.5 N at this speed");
    let pd = &pds[0].special;
    assert_eq!(pd.omega, omega_pd);
    // Omega was located to 1e-6 rad/s and the load is located to 1e-9 N; measured: the PD
    // lies at 6 - 1.1e-11 N.
    assert!(
        (pd.parameter - 6.0).abs() < 1e-6,
        "PD at load {}",
        pd.parameter
    );
    assert!((pd.multiplier.re + 1.0).abs() < 1e-6);
    let p2 = d
        .branches
        .iter()
        .find(|b| b.branch.period == 2)
        .expect("switched onto period 2");
    assert_eq!(p2.parent.as_deref(), Some(pds[0].id.as_str()));
    let inner = &p2.branch.points[p2.branch.points.len() / 2];
    assert!(hb_core::layout::odd_fraction(&inner.point.u, inner.orbit.layout) > 1e-3);
    assert!(inner.parameter() != pd.parameter && inner.omega() == omega_pd);
}

/// A switch that fails is recorded on its PD point with the reason and as a problem of the
/// diagram, no branch id is used up, and the other PD point still gets its branch.
#[test]
fn a_failed_switch_is_recorded_and_uses_no_id() {
    let preset = Preset::Converged;
    let (hb1, orbit) = bearing_p1(preset, 480.0);
    let mut s = BranchSettings::new(480.0, 1000.0);
    // An absurd first step off the doubled orbit: the corrector cannot converge there.
    s.switch_amplitude = 1e6;
    s.cont.max_corrector_iterations = 2;
    let d = diagram(
        cont::branches::HbProblem::in_omega(hb1),
        &orbit.coeffs,
        |p| preset.discretisation(p),
        2,
        &s,
        &mut |_, _| {},
    )
    .unwrap();
    let pds: Vec<_> = d
        .specials
        .iter()
        .filter(|x| x.branch == "p1" && x.special.kind == SpecialKind::PeriodDoubling)
        .collect();
    assert_eq!(pds.len(), 2);
    for p in &pds {
        assert!(p.child.is_none());
        let e = p.switch_error.as_deref().expect("reason recorded");
        assert!(!e.is_empty());
    }
    assert_eq!(d.branches.len(), 1, "no branch, no id used");
    assert!(!d.complete());
    assert_eq!(
        d.problems
            .iter()
            .filter(|p| p.reason.contains("switching failed"))
            .count(),
        2
    );
}

/// The bearing's diagram over 480..1000 rad/s with the event-driven AFT at `h` harmonics of
/// the period-1 orbits (`2h` on period 2).
fn events_diagram(h: usize, aft: hb_core::Aft) -> cont::branches::Diagram {
    let disc = move |p: usize| hb_core::Discretisation::sampled(p * h, p * 64 * h).with_aft(aft);
    let model = bearing();
    let x0 = model.static_deflection();
    let mut hb = hb_core::HarmonicBalance::new(model, 1, disc(1)).unwrap();
    let mut u = vec![0.0; hb.layout().len()];
    u[hb.layout().mean(0)] = x0;
    hb_core::newton::solve(&mut hb, &mut u, 480.0, &Default::default()).unwrap();
    diagram(
        cont::branches::HbProblem::in_omega(hb),
        &u,
        disc,
        2,
        &BranchSettings::new(480.0, 1000.0),
        &mut |_, _| {},
    )
    .unwrap()
}

/// Every special point's stated discretisation error predicts how far it moves when the
/// harmonics are doubled: with the event-driven AFT (no sampling error, so the truncation is
/// all), the H = 16 points lie within their error bar of the H = 32 points (twice the bar plus
/// both location tolerances), and the bars are not vacuous (at most twice the distance).
/// Measured: distance over bar from 0.94 to 1.05; pd-1's bar is 9.7e-5 rad/s. With the sampled
/// AFT at the preset's 1024 samples, the fold the sampling adds next to pd-1 (absent at 2048
/// samples and with events) has an error bar larger than its distance to pd-1.
#[test]
fn special_point_error_bars_predict_the_refined_locations() {
    let (coarse, fine) = (
        events_diagram(16, hb_core::Aft::Events),
        events_diagram(32, hb_core::Aft::Events),
    );
    let ids = |d: &cont::branches::Diagram| {
        d.specials
            .iter()
            .map(|s| (s.id.clone(), s.special.kind))
            .collect::<Vec<_>>()
    };
    assert_eq!(ids(&coarse), ids(&fine));
    assert_eq!(coarse.specials.len(), 9, "{:?}", ids(&coarse));
    for (c, f) in coarse.specials.iter().zip(&fine.specials) {
        let moved = (c.special.omega - f.special.omega).abs();
        let bar = c
            .special
            .error
            .expect("every fold, PD and NS point has an error bar");
        let slack = c.special.tolerance + f.special.tolerance;
        assert!(
            moved <= 2.0 * bar + slack,
            "{}: moved {moved:e}, bar {bar:e}",
            c.id
        );
        assert!(
            bar <= 2.0 * moved + slack,
            "{}: moved {moved:e}, bar {bar:e}",
            c.id
        );
    }
    let sampled = events_diagram(16, hb_core::Aft::Sampled);
    let pd1 = sampled.specials.iter().find(|s| s.id == "pd-1").unwrap();
    let artefact = sampled
        .specials
        .iter()
        .find(|s| {
            s.special.kind == cont::branches::SpecialKind::Fold
                && (s.special.omega - pd1.special.omega).abs() < 0.01
        })
        .expect("the sampled AFT's fold next to pd-1");
    let bar = artefact.special.error.unwrap();
    assert!(
        bar > (artefact.special.omega - pd1.special.omega).abs(),
        "bar {bar:e}"
    );
}
