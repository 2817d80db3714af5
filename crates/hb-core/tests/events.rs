//! The event-driven AFT (`Aft::Events`) against the sampled AFT at very large N, its Jacobian
//! and `dR/dOmega` against central differences on states with contacts gained and lost, and
//! Newton on it against the limit of the sampled solutions.

use hb_core::models::general::Harmonic;
use hb_core::models::{Bearing, BearingParams, Element, Law, Model, ModelParts};
use hb_core::{newton, Aft, Discretisation, FastPaths, HarmonicBalance, Preset, System};
use nalgebra::DMatrix;

fn bearing() -> Model {
    Model::from_bearing(&BearingParams::default())
}

fn events(h: usize) -> Discretisation {
    Discretisation::sampled(h, 64 * h).with_aft(Aft::Events)
}

/// The converged preset's solution of the bearing at `omega` (sampled AFT).
fn solved(omega: f64) -> Vec<f64> {
    let disc = Preset::Converged.discretisation(1).with_aft(Aft::Sampled);
    let mut hb = HarmonicBalance::new(bearing(), 1, disc).unwrap();
    let mut p = vec![0.0; hb.layout().len()];
    p[0] = Bearing::new(BearingParams::default())
        .unwrap()
        .static_deflection();
    newton::solve(&mut hb, &mut p, omega, &Default::default()).unwrap();
    p
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

fn residual<S: System>(hb: &mut HarmonicBalance<S>, p: &[f64], omega: f64) -> Vec<f64> {
    let mut r = vec![0.0; p.len()];
    hb.residual(p, omega, &mut r);
    r
}

/// A 2-dof model with every non-smooth law of the library (Hertz along a direction, a linear
/// unilateral contact, a dead zone with a modulated stiffness) and velocity-dependent friction,
/// under harmonic forcing, with its states: the forced linear response, large enough that every
/// contact opens and closes within the period.
fn contacts() -> (Model, Vec<f64>) {
    let (parts, p) = contact_parts();
    (Model::new(parts).unwrap(), p)
}

/// The parts of [`contacts`]' model, and its state.
fn contact_parts() -> (ModelParts, Vec<f64>) {
    let parts = ModelParts {
        dofs: vec!["x".into(), "y".into()],
        mass: vec![1.0, 0.1, 0.1, 2.0].into(),
        damping: vec![0.05, 0.0, 0.0, 0.08].into(),
        stiffness: Some(vec![1.0, -0.2, -0.2, 1.5].into()),
        constant: vec![0.1, 0.0],
        harmonics: vec![Harmonic {
            k: 1,
            cos: vec![0.5, 0.2],
            sin: vec![0.0, 0.3],
            omega_squared: false,
        }],
        elements: vec![
            Element::Directional {
                direction: vec![(0, 1.0)],
                law: Law::Hertz {
                    gap: 0.3,
                    stiffness: 4.0,
                    exponent: 1.5,
                },
                modulation: vec![],
            },
            Element::Directional {
                direction: vec![(0, 0.6), (1, -0.8)],
                law: Law::Unilateral {
                    gap: 0.2,
                    stiffness: 3.0,
                },
                modulation: vec![],
            },
            Element::Directional {
                direction: vec![(1, 1.0)],
                law: Law::DeadZone {
                    gap: 0.25,
                    stiffness: 2.0,
                },
                modulation: vec![(1.0, 0.3, 0.0)],
            },
            Element::Directional {
                direction: vec![(0, 1.0), (1, 1.0)],
                law: Law::TanhFriction {
                    limit: 0.05,
                    velocity_scale: 1.0,
                },
                modulation: vec![],
            },
        ],
        ..Default::default()
    };
    let lay = hb_core::Layout {
        ndof: 2,
        harmonics: 8,
    };
    let mut p = vec![0.0; lay.len()];
    for (i, v) in [0.05, 0.6, -0.4, 0.08, 0.05, 0.0, 0.02].iter().enumerate() {
        p[i] = *v;
    }
    for (i, v) in [-0.02, 0.3, 0.5, -0.1, 0.04, 0.03].iter().enumerate() {
        p[lay.block() + i] = *v;
    }
    (parts, p)
}

/// The event-driven coefficients are the limit of the sampled ones: at Omega = 500 and 800 rad/s
/// (two contact instants per ball passage) the sampled residual at `N = 2^20` agrees to 1e-12
/// of the load, and the sampled error falls as `N^-5/2` (Hertz contact) towards it (measured
/// from `2^14` to `2^18`, above round-off).
#[test]
fn the_bearing_residual_is_the_limit_of_the_sampled_aft() {
    let load = BearingParams::default().load;
    for omega in [500.0, 800.0] {
        let p = solved(omega);
        let mut ev = HarmonicBalance::new(bearing(), 1, events(16)).unwrap();
        let re = residual(&mut ev, &p, omega);
        let (instants, nodes) = ev.event_quadrature().unwrap();
        assert!(instants.len() >= 2, "{instants:?}");
        assert!(nodes < 256, "{nodes} nodes");
        let mut errors = Vec::new();
        for k in [14u32, 16, 18, 20] {
            let mut hs =
                HarmonicBalance::new(bearing(), 1, Discretisation::sampled(16, 1 << k)).unwrap();
            let rs = residual(&mut hs, &p, omega);
            let d: Vec<f64> = re.iter().zip(&rs).map(|(a, b)| a - b).collect();
            errors.push(max_abs(&d) / load);
        }
        // 16 times the samples (2^14 to 2^18, above round-off), at least 16^2.2 times smaller
        // (5/2 is the order; a sampled kink's error oscillates with where it falls between
        // samples).
        let order = (errors[0] / errors[2]).ln() / 16f64.ln();
        assert!(
            errors[3] < 1e-12 && order > 2.2,
            "order {order:.2}: {errors:?}"
        );
    }
}

/// The same on the model with every non-smooth law and friction, and on the model without
/// the friction (where the pieces with every contact open get no nodes): the sampled AFT
/// converges to the event-driven coefficients (to 1e-12 of the largest), at its own orders.
#[test]
fn every_non_smooth_law_is_the_limit_of_the_sampled_aft() {
    for (friction, (model, p)) in [(true, contacts()), (false, frictionless())] {
        let disc = Discretisation::sampled(8, 64).with_aft(Aft::Events);
        let mut ev = HarmonicBalance::new(model.clone(), 1, disc).unwrap();
        let re = residual(&mut ev, &p, 1.3);
        let (instants, nodes) = ev.event_quadrature().unwrap();
        // Hertz on and off, the unilateral contact on and off, both sides of the dead zone.
        assert!(instants.len() >= 6, "{instants:?}");
        let mut every = hb_core::events::EventPlan::new(hb_core::Layout {
            ndof: 2,
            harmonics: 8,
        });
        every.place_at(instants);
        // Friction never vanishes; without it the open pieces are dropped.
        assert_eq!(
            nodes == every.len(),
            friction,
            "{nodes} of {} nodes",
            every.len()
        );
        let scale = max_abs(&re);
        let mut hs = HarmonicBalance::new(model, 1, Discretisation::sampled(8, 1 << 21)).unwrap();
        let rs = residual(&mut hs, &p, 1.3);
        let d: Vec<f64> = re.iter().zip(&rs).map(|(a, b)| a - b).collect();
        // The linear contact's kink converges as N^-2 only: 2^21 samples give about 1e-13.
        assert!(max_abs(&d) < 1e-12 * scale, "{:.3e}", max_abs(&d) / scale);
    }
}

/// [`contacts`] without the friction: a force that vanishes where every contact is open and
/// the dead zone is inside its gap.
fn frictionless() -> (Model, Vec<f64>) {
    let (mut parts, p) = contact_parts();
    parts.elements.retain(|e| {
        !matches!(
            e,
            Element::Directional {
                law: Law::TanhFriction { .. },
                ..
            }
        )
    });
    (Model::new(parts).unwrap(), p)
}

/// Bearing states whose contacts are gained and lost, with their Omega: the converged
/// solutions at 500 and 800 rad/s, and the one at 600 rad/s pushed to a larger amplitude (more
/// balls switching).
fn bearing_states() -> Vec<(Vec<f64>, f64)> {
    let mut big = solved(600.0);
    let lay = hb_core::Layout {
        ndof: 2,
        harmonics: 16,
    };
    big[lay.cos(0, 1)] += 4e-6;
    big[lay.sin(1, 2)] += 2e-6;
    vec![(solved(500.0), 500.0), (solved(800.0), 800.0), (big, 600.0)]
}

/// The analytic Jacobian and `dR/dOmega` against central differences of the event-driven
/// residual, on states where contacts are gained and lost (the bearing's orbits, a bearing
/// state of larger amplitude with more balls switching, and the model with every law).
#[test]
fn jacobian_matches_central_differences() {
    let mut cases: Vec<(Model, Vec<f64>, f64, Discretisation)> = bearing_states()
        .into_iter()
        .map(|(p, omega)| (bearing(), p, omega, events(16)))
        .collect();
    for (model, p) in [contacts(), frictionless()] {
        cases.push((
            model,
            p,
            1.3,
            Discretisation::sampled(8, 64).with_aft(Aft::Events),
        ));
    }
    for (model, p, omega, disc) in cases {
        let mut hb = HarmonicBalance::new(model, 1, disc).unwrap();
        let n = p.len();
        let (mut r, mut dw, mut jac) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
        hb.residual_and_jacobian(&p, omega, &mut r, &mut jac, &mut dw);
        let switching = hb.event_quadrature().unwrap().0.len();
        assert!(switching >= 2, "{switching} instants");
        let scale = jac.amax();
        let h = 1e-6 * max_abs(&p);
        let mut worst = 0.0_f64;
        for j in 0..n {
            let (mut a, mut b) = (p.clone(), p.clone());
            a[j] += h;
            b[j] -= h;
            let (ra, rb) = (residual(&mut hb, &a, omega), residual(&mut hb, &b, omega));
            for i in 0..n {
                let fd = (ra[i] - rb[i]) / (2.0 * h);
                worst = worst.max((fd - jac[(i, j)]).abs() / scale);
            }
        }
        assert!(worst < 1e-7, "Jacobian: {worst:.3e} of its largest entry");
        let dh = 1e-6 * omega;
        let (ra, rb) = (
            residual(&mut hb, &p, omega + dh),
            residual(&mut hb, &p, omega - dh),
        );
        let scale = max_abs(&dw);
        for i in 0..n {
            let fd = (ra[i] - rb[i]) / (2.0 * dh);
            assert!(
                (fd - dw[i]).abs() < 1e-7 * scale,
                "dR/dOmega[{i}]: {fd} vs {}",
                dw[i]
            );
        }
    }
}

/// Newton on the event-driven balance converges, and the sampled solutions tend to its solution
/// as `N^-5/2`: from N = 1024 to 65536 the difference falls at an order above 2.2 to below 1e-12
/// of the largest coefficient, and the one at N = 1024 (the converged preset) lies within twice
/// the preset's own error estimate.
#[test]
fn newton_converges_to_the_limit_of_the_sampled_solutions() {
    let omega = 500.0;
    let start = solved(omega);
    // Newton to round-off, so that the gaps measure the discretisation alone.
    let tight = newton::NewtonSettings {
        step_tolerance: 1e-14,
        ..Default::default()
    };
    let mut ev = HarmonicBalance::new(bearing(), 1, events(16)).unwrap();
    let mut pe = start.clone();
    let report = newton::solve(&mut ev, &mut pe, omega, &tight).unwrap();
    assert!(report.iterations <= 4, "{report:?}");
    assert!(ev.residual_norm(&pe, omega) < 1e-9);
    let size = max_abs(&pe);
    let mut gaps = Vec::new();
    for samples in [1024, 4096, 16384, 65536] {
        let mut hs =
            HarmonicBalance::new(bearing(), 1, Discretisation::sampled(16, samples)).unwrap();
        let mut ps = start.clone();
        newton::solve(&mut hs, &mut ps, omega, &tight).unwrap();
        let d: Vec<f64> = ps.iter().zip(&pe).map(|(a, b)| a - b).collect();
        gaps.push(max_abs(&d) / size);
        if samples == 1024 {
            let est = newton::error_estimate(&hs, &ps, omega).unwrap();
            assert!(
                max_abs(&d) <= 2.0 * est.absolute,
                "gap {:.3e} m, estimate {:.3e} m",
                max_abs(&d),
                est.absolute
            );
        }
    }
    // The error of a sampled kink oscillates with where the kink falls between samples, so the
    // order is measured over the whole range: 64 times the samples, at least 64^2.2 smaller.
    let order = (gaps[0] / gaps[3]).ln() / 64f64.ln();
    assert!(order > 2.2 && gaps[3] < 1e-12, "order {order:.2}: {gaps:?}");
}

/// With the event-driven AFT the error estimate is the truncation's (one Newton correction with
/// twice the harmonics, by a block sweep): at H = 8 and 12 it equals the whole refined Newton
/// correction to 1e-3 and the distance, over the first 2H harmonics, between the solution
/// (extended by zeros) and the one at H = 64 to 5 % (measured: 4 digits).
#[test]
fn the_error_estimate_measures_the_truncation() {
    let omega = 500.0;
    let start = solved(omega);
    let lay16 = hb_core::Layout {
        ndof: 2,
        harmonics: 16,
    };
    let solve = |h: usize| {
        let mut hb = HarmonicBalance::new(bearing(), 1, events(h)).unwrap();
        let mut p = hb_core::layout::rebase(&start, lay16, hb.layout(), 1);
        newton::solve(&mut hb, &mut p, omega, &Default::default()).unwrap();
        (hb, p)
    };
    let (fine, pf) = solve(64);
    for h in [8, 12] {
        let (hb, p) = solve(h);
        let est = newton::error_estimate(&hb, &p, omega).unwrap();
        // What the estimate measures: the solution, extended by zeros to 2H harmonics, against
        // the converged one's first 2H harmonics.
        let two = hb_core::Layout {
            ndof: 2,
            harmonics: 2 * h,
        };
        let ext = hb_core::layout::rebase(&p, hb.layout(), two, 1);
        let cut = hb_core::layout::rebase(&pf, fine.layout(), two, 1);
        let gap = max_abs(&ext.iter().zip(&cut).map(|(a, b)| a - b).collect::<Vec<_>>());
        // The estimate's block sweep against the whole refined Newton correction (measured:
        // equal to 4 digits, 2.318e-11 and 3.600e-12 m).
        let mut fine_hb = newton::refined(&hb).unwrap();
        let pf = hb_core::layout::rebase(&p, hb.layout(), fine_hb.layout(), 1);
        let m = pf.len();
        let (mut r, mut dw, mut jac) = (vec![0.0; m], vec![0.0; m], DMatrix::zeros(m, m));
        fine_hb.residual_and_jacobian(&pf, omega, &mut r, &mut jac, &mut dw);
        let full = jac
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&r))
            .unwrap()
            .amax();
        assert!(
            (est.absolute - full).abs() <= 1e-3 * full,
            "H = {h}: block sweep {:.3e}, whole correction {full:.3e}",
            est.absolute
        );
        assert!(
            (est.absolute - gap).abs() <= 0.05 * gap,
            "H = {h}: gap {gap:.3e} m, estimate {:.3e} m",
            est.absolute
        );
    }
}

/// The force's coefficients (harmonics `0..H`) and the tangents' Galerkin coefficients
/// (`0..2H`, positions and velocities) of `system` along `p` on `plan`, each as one vector.
fn projections<S: FastPaths>(
    plan: &mut hb_core::events::EventPlan,
    system: &S,
    p: &[f64],
    phase_per_tau: f64,
    lay: hb_core::Layout,
) -> (Vec<f64>, Vec<f64>) {
    let (n, bl, mm) = (lay.ndof, lay.block(), 2 * lay.harmonics + 1);
    plan.place(system, p, phase_per_tau);
    let m = plan.len();
    let (mut q, mut qd) = (vec![vec![0.0; m]; n], vec![vec![0.0; m]; n]);
    for d in 0..n {
        plan.to_nodes(&p[d * bl..(d + 1) * bl], &mut q[d]);
        plan.derivative_to_nodes(&p[d * bl..(d + 1) * bl], 1.0, &mut qd[d]);
    }
    let (mut f, mut kq, mut kqd) = (
        vec![vec![0.0; m]; n],
        vec![vec![0.0; m]; n * n],
        vec![vec![0.0; m]; n * n],
    );
    let (phi, sin, cos) = {
        let (a, b, c) = plan.phases();
        (a.to_vec(), b.to_vec(), c.to_vec())
    };
    let (mut fi, mut ki, mut kdi) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
    for i in 0..m {
        let qi: Vec<f64> = q.iter().map(|v| v[i]).collect();
        let qdi: Vec<f64> = qd.iter().map(|v| v[i]).collect();
        system.force_and_tangents_at(
            phi[i],
            (sin[i], cos[i]),
            &qi,
            &qdi,
            &mut fi,
            &mut ki,
            &mut kdi,
        );
        for d in 0..n {
            f[d][i] = fi[d];
        }
        for e in 0..n * n {
            kq[e][i] = ki[e];
            kqd[e][i] = kdi[e];
        }
    }
    let mut coeffs = vec![0.0; n * bl];
    for d in 0..n {
        plan.to_freq(&f[d], &mut coeffs[d * bl..(d + 1) * bl]);
    }
    let mut tangents = Vec::new();
    for k in kq.iter().chain(&kqd) {
        let (mut a, mut b) = (vec![0.0; mm], vec![0.0; mm]);
        plan.galerkin_coefficients(k, &mut a, &mut b);
        tangents.extend(a.into_iter().chain(b));
    }
    (coeffs, tangents)
}

/// The default rule against one four to five times as fine (80 nodes per piece plus 10 per
/// harmonic and period instead of 16 and 2): on the converged bearing at 500 and 800 rad/s
/// (100 and 104 nodes against 500), on a bearing state of larger amplitude, and on the model
/// with every law (eight pieces, 176 nodes), the force's coefficients agree to 5e-15 of the
/// largest, and the tangents' Galerkin coefficients to 5e-15 of the largest on the bearing and
/// 5e-14 on the model with every law (2.4e-14: its short pieces; a base of 20 nodes brings it
/// to 1.3e-15). Round-off alone: the fine rule and one finer still (120 and 14) differ by up
/// to 2e-15 and 2.4e-15. 12 nodes with 1.8 per harmonic leave 3e-10 in the bearing's tangents.
#[test]
fn the_default_rule_is_converged() {
    let mut cases: Vec<(Model, Vec<f64>, usize)> = bearing_states()
        .into_iter()
        .map(|(p, _)| (bearing(), p, 16))
        .collect();
    let (model, p) = contacts();
    cases.push((model, p, 8));
    for (model, p, h) in cases {
        let lay = hb_core::Layout {
            ndof: model.ndof(),
            harmonics: h,
        };
        let ppt = model.phase_period() / std::f64::consts::TAU;
        let mut coarse = hb_core::events::EventPlan::new(lay);
        let mut fine = hb_core::events::EventPlan::with_density(lay, 80, 10.0);
        let (fc, kc) = projections(&mut coarse, &model, &p, ppt, lay);
        let (ff, kf) = projections(&mut fine, &model, &p, ppt, lay);
        assert!(coarse.events().len() >= 2, "{:?}", coarse.events());
        assert!(
            fine.len() as f64 > 3.5 * coarse.len() as f64,
            "{} and {} nodes",
            coarse.len(),
            fine.len()
        );
        let worst = |a: &[f64], b: &[f64]| {
            let d = a
                .iter()
                .zip(b)
                .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
            d / max_abs(b)
        };
        let (ef, ek) = (worst(&fc, &ff), worst(&kc, &kf));
        let tangents = if model.switching_count() == 9 {
            5e-15
        } else {
            5e-14
        };
        assert!(
            ef < 5e-15 && ek < tangents,
            "{} nodes: force {ef:.1e}, tangents {ek:.1e}",
            coarse.len()
        );
    }
}

/// The ball bearing's force and tangents over each piece at once (`System::piece_forces`, the
/// balls in contact on the piece only, vectorised) against node by node
/// (`System::force_and_tangents_at`, every ball's compression tested): the same bits at every
/// node of the bearing's states, for the general model and the dedicated one, with and
/// without tangents; a model with another element has no such path.
#[test]
fn piece_forces_are_those_node_by_node() {
    let lay = hb_core::Layout {
        ndof: 2,
        harmonics: 16,
    };
    let dedicated = Bearing::new(BearingParams::default()).unwrap();
    for (p, _) in bearing_states() {
        piece_forces_match(&bearing(), &p, lay);
        piece_forces_match(&dedicated, &p, lay);
    }
    let (model, p) = contacts();
    let mut plan = hb_core::events::EventPlan::new(hb_core::Layout {
        ndof: 2,
        harmonics: 8,
    });
    plan.place(&model, &p, model.phase_period() / std::f64::consts::TAU);
    let (ranges, positive) = plan.piece(0);
    let (phi, sin, cos) = plan.phases();
    let nodes = hb_core::PieceNodes {
        positive: positive.unwrap(),
        phi: &phi[ranges[0].clone()],
        sin: &sin[ranges[0].clone()],
        cos: &cos[ranges[0].clone()],
        q: &[],
        qd: &[],
        stride: 0,
    };
    assert!(!model.piece_forces(&nodes, true, &mut [], &mut [], &mut []));
}

fn piece_forces_match<S: FastPaths>(system: &S, p: &[f64], lay: hb_core::Layout) {
    let ppt = system.phase_period() / std::f64::consts::TAU;
    let mut plan = hb_core::events::EventPlan::new(lay);
    plan.place(system, p, ppt);
    let m = plan.len();
    let mut q = vec![0.0; 2 * m];
    plan.series_to_nodes(p, Some(&mut q), None);
    let (phi, sin, cos) = plan.phases();
    let (mut f, mut kq) = (vec![f64::NAN; 2 * m], vec![f64::NAN; 4 * m]);
    let mut f_only = vec![f64::NAN; 2 * m];
    assert!(plan.piece_count() >= 1, "a piece in contact");
    for k in 0..plan.piece_count() {
        let (ranges, positive) = plan.piece(k);
        let positive = positive.expect("signs after place");
        for range in ranges {
            let at = range.start;
            let nodes = hb_core::PieceNodes {
                positive,
                phi: &phi[range.clone()],
                sin: &sin[range.clone()],
                cos: &cos[range],
                q: &q[at..],
                qd: &[],
                stride: m,
            };
            assert!(system.piece_forces(&nodes, true, &mut f[at..], &mut kq[at..], &mut []));
            assert!(system.piece_forces(&nodes, false, &mut f_only[at..], &mut [], &mut []));
        }
    }
    let (mut fi, mut ki) = ([0.0; 2], [0.0; 4]);
    for i in 0..m {
        let qi = [q[i], q[m + i]];
        let (mut kd, qd) = ([0.0; 4], [0.0; 2]);
        system.force_and_tangents_at(
            phi[i],
            (sin[i], cos[i]),
            &qi,
            &qd,
            &mut fi,
            &mut ki,
            &mut kd,
        );
        for d in 0..2 {
            assert_eq!(
                f[d * m + i].to_bits(),
                fi[d].to_bits(),
                "node {i} force {d}"
            );
            assert_eq!(
                f_only[d * m + i].to_bits(),
                fi[d].to_bits(),
                "node {i} force {d}"
            );
        }
        for e in 0..4 {
            assert_eq!(
                kq[e * m + i].to_bits(),
                ki[e].to_bits(),
                "node {i} tangent {e}"
            );
        }
    }
}

/// The force's coefficients (harmonics `0..H`) of `system` along `p` on the plan's nodes, at
/// the plan's phases or, with `phase_per_tau` (a plan laid out by `place_at`, without phases
/// of its own), at `phase_per_tau tau` with the library's sines and cosines; and the number of
/// nodes without contact, where the force is checked to vanish.
fn force_coefficients<S: FastPaths>(
    plan: &mut hb_core::events::EventPlan,
    system: &S,
    p: &[f64],
    lay: hb_core::Layout,
    phase_per_tau: Option<f64>,
) -> (Vec<f64>, usize) {
    let (n, bl, m) = (lay.ndof, lay.block(), plan.len());
    let mut q = vec![0.0; n * m];
    plan.series_to_nodes(p, Some(&mut q), None);
    let mut f = vec![0.0; n * m];
    let (mut fi, mut signs) = (vec![0.0; n], vec![0.0; system.switching_count()]);
    let mut open = 0;
    for i in 0..m {
        let qi: Vec<f64> = (0..n).map(|d| q[d * m + i]).collect();
        let (phi, sin_cos) = match phase_per_tau {
            Some(ppt) => {
                let phi = ppt * plan.nodes()[i];
                (phi, phi.sin_cos())
            }
            None => {
                let (phi, sin, cos) = plan.phases();
                (phi[i], (sin[i], cos[i]))
            }
        };
        system.force_at(phi, sin_cos, &qi, &vec![0.0; n], &mut fi);
        system.switching(phi, &qi, &mut signs);
        if signs.iter().all(|s| *s <= 0.0) {
            assert!(fi.iter().all(|f| *f == 0.0), "no contact, no force");
            open += 1;
        }
        for d in 0..n {
            f[d * m + i] = fi[d];
        }
    }
    let mut coeffs = vec![0.0; n * bl];
    for d in 0..n {
        plan.to_freq(&f[d * m..(d + 1) * m], &mut coeffs[d * bl..(d + 1) * bl]);
    }
    (coeffs, open)
}

/// A piece where every ball is out of contact (`System::vanishes_on`) gets no nodes: on the
/// bearing's states the force's coefficients are those with nodes on every piece to round-off
/// (under 1e-15 of the largest), with at least a fifth fewer nodes, and the force is zero at
/// every node of the pieces dropped.
#[test]
fn pieces_without_contact_get_no_nodes() {
    let lay = hb_core::Layout {
        ndof: 2,
        harmonics: 16,
    };
    let system = bearing();
    let ppt = system.phase_period() / std::f64::consts::TAU;
    for (p, omega) in bearing_states() {
        let mut kept = hb_core::events::EventPlan::new(lay);
        kept.place(&system, &p, ppt);
        let mut every = hb_core::events::EventPlan::new(lay);
        every.place_at(kept.events());
        assert!(
            (kept.len() as f64) < 0.8 * every.len() as f64,
            "{omega}: {} of {} nodes",
            kept.len(),
            every.len()
        );
        let (a, _) = force_coefficients(&mut kept, &system, &p, lay, None);
        let (b, open) = force_coefficients(&mut every, &system, &p, lay, Some(ppt));
        assert!(open > 0, "nodes without contact");
        // Round-off: the phases' sines and cosines by angle addition against the library's,
        // and sums over other pieces.
        let scale = max_abs(&b);
        let diff = a
            .iter()
            .zip(&b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(diff <= 2e-15 * scale, "{omega}: {diff:.2e} of {scale:.2e}");
    }
}

/// A state with every ball out of contact all the time (the journal centred) has no nodes at
/// all: the residual and Jacobian are the linear parts, as the sampled AFT gives them (to
/// round-off of the excitation's coefficients).
#[test]
fn a_state_without_contact_has_no_nodes() {
    let p = vec![0.0; 66];
    let mut ev = HarmonicBalance::new(bearing(), 1, events(16)).unwrap();
    let mut hs = HarmonicBalance::new(bearing(), 1, Discretisation::sampled(16, 1024)).unwrap();
    let (mut r, mut dw, mut jac) = (vec![0.0; 66], vec![0.0; 66], DMatrix::zeros(66, 66));
    let (mut rs, mut dws, mut jacs) = (vec![0.0; 66], vec![0.0; 66], DMatrix::zeros(66, 66));
    ev.residual_and_jacobian(&p, 500.0, &mut r, &mut jac, &mut dw);
    hs.residual_and_jacobian(&p, 500.0, &mut rs, &mut jacs, &mut dws);
    assert_eq!(ev.event_quadrature().unwrap().1, 0, "no nodes");
    let d = r
        .iter()
        .zip(&rs)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(d <= 1e-15 * max_abs(&rs), "residual {d:.2e}");
    assert!((&jac - &jacs).amax() <= 1e-15 * jacs.amax(), "Jacobian");
    assert!(jac.iter().all(|v| v.is_finite()) && max_abs(&r) > 0.0);
}
