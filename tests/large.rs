//! Branches on the large-model path: the diagram of a chain followed on its condensed balance
//! with the leading multipliers by Arnoldi ([`cont::large::LargeProblem`]) against the same
//! diagram on the dense balance with the full monodromy matrix.

use cont::branches::{diagram, BranchProblem, BranchSettings, Diagram, HbProblem, SpecialKind};
use cont::large::LargeProblem;
use hb_core::models::Chain;
use hb_core::{newton, Condensed, HarmonicBalance, Preset};

/// The diagram of `problem` over `lo..hi` (periods 1 and 2, converged preset) from its cold
/// start `cold`.
fn diagram_of<P: BranchProblem>(mut problem: P, cold: &[f64], lo: f64, hi: f64) -> Diagram {
    let preset = Preset::Converged;
    let mut u = cold.to_vec();
    problem.solve(&mut u, lo, &Default::default()).unwrap();
    let settings = BranchSettings::new(lo, hi).scales_for(&u, problem.layout());
    diagram(
        problem,
        &u,
        |p| preset.discretisation(p),
        2,
        &settings,
        &mut |_, _| {},
    )
    .unwrap()
}

/// A chain's diagram on the dense and on the large-model path.
fn both(masses: usize, lo: f64, hi: f64) -> (Diagram, Diagram) {
    let model = Chain { n: masses }.model();
    let disc = Preset::Converged.discretisation(1);
    let hb = HarmonicBalance::new(model.clone(), 1, disc).unwrap();
    let cold = hb.system().cold_start(hb.layout());
    let dense = diagram_of(HbProblem::in_omega(hb), &cold, lo, hi);
    let mut cond = Condensed::new(&model, 1, disc).unwrap();
    let cold = cond.cold_start().unwrap();
    let large = diagram_of(LargeProblem::new(cond), &cold, lo, hi);
    (dense, large)
}

/// Chain-2 (4 dofs, converged preset, 480..1000 rad/s, periods 1 and 2) on both paths: the
/// same special points (kind, branch, id, the period-2 branch switched at pd-1 returning at
/// pd-2), each at the same parameter within the two locations' tolerances (1e-6 rad/s each),
/// which is far inside its discretisation error bar, with the same critical multiplier within
/// the multipliers' error (1e-7, the acceptance rule); and the same stability along period 1.
#[test]
fn the_large_path_diagram_equals_the_dense_one() {
    let (dense, large) = both(2, 480.0, 1000.0);
    assert_eq!(dense.specials.len(), large.specials.len());
    assert_eq!(
        dense.specials.len(),
        7,
        "2 PD on p1, a fold and 4 NS on p2-a"
    );
    for (a, b) in dense.specials.iter().zip(&large.specials) {
        let d = (a.special.parameter - b.special.parameter).abs();
        let bar = a.special.error.expect("an error bar");
        eprintln!(
            "{} {} {:.10} vs {:.10}: {d:.3e} (tolerances {:.1e}, error bar {bar:.1e}), mu {} vs {}",
            a.id,
            a.branch,
            a.special.parameter,
            b.special.parameter,
            a.special.tolerance,
            a.special.multiplier,
            b.special.multiplier
        );
        assert_eq!(
            (&a.id, &a.branch, a.special.kind),
            (&b.id, &b.branch, b.special.kind)
        );
        assert_eq!(a.child, b.child, "{}", a.id);
        // What the multipliers' own errors allow: their stated errors over the rate at which
        // the critical multiplier's modulus crosses 1 (from the large branch's step).
        let allowed = match a.special.kind {
            SpecialKind::Fold | SpecialKind::BranchPoint => 0.0,
            _ => {
                let branch = &large
                    .branches
                    .iter()
                    .find(|x| x.id == b.branch)
                    .unwrap()
                    .branch;
                let (p, q) = (
                    &branch.points[b.special.after],
                    &branch.points[b.special.after + 1],
                );
                let modulus = |x: &cont::branches::BranchPoint| {
                    x.stability
                        .multipliers
                        .values
                        .iter()
                        .map(|m| (m - b.special.multiplier).norm())
                        .zip(&x.stability.multipliers.values)
                        .min_by(|u, v| u.0.total_cmp(&v.0))
                        .unwrap()
                        .1
                        .norm()
                };
                let rate = ((modulus(q) - modulus(p)) / (q.parameter() - p.parameter())).abs();
                let errors = a.special.at.stability.accurate_error.unwrap()
                    + b.special.at.stability.accurate_error.unwrap();
                errors / rate
            }
        };
        eprintln!("  allowed by the multipliers' errors: {allowed:.3e}");
        assert!(
            d <= a.special.tolerance + b.special.tolerance + allowed,
            "{}: {d:e}",
            a.id
        );
        assert!(
            d < 0.2 * bar,
            "{}: {d:e} against its error bar {bar:e}",
            a.id
        );
        let dm = (a.special.multiplier - b.special.multiplier).norm();
        assert!(dm < 1e-7, "{}: multipliers {dm:e} apart", a.id);
    }
    assert_eq!(dense.branches.len(), large.branches.len());
    let (p1d, p1l) = (&dense.branches[0].branch, &large.branches[0].branch);
    for p in &p1l.points {
        let inside = p1d
            .points
            .windows(2)
            .find(|w| (w[0].omega() - p.omega()) * (w[1].omega() - p.omega()) <= 0.0)
            .expect("a dense step around it");
        if inside[0].stability.stable() == inside[1].stability.stable() {
            assert_eq!(
                p.stability.stable(),
                inside[0].stability.stable(),
                "{}",
                p.omega()
            );
        }
    }
    assert!(large.problems.is_empty(), "{:?}", large.problems);
}

/// The large-model path never stores a model matrix dense: a chain of 20 masses (40 dofs) read
/// as a model stores `M`, `C`, `K` sparse, and after a condensed Newton solve, the leading
/// multipliers, the error estimate on the refined condensed balance and the orbit expanded to
/// every dof, neither the model nor the condensed balance's copy of it has built a dense form
/// (the dense path builds it on first use: checked on the same model).
#[test]
fn the_large_path_keeps_the_matrices_sparse() {
    let model = Chain { n: 20 }.model();
    let sparse = |m: &hb_core::models::Model| m.matrices().iter().flatten().all(|a| !a.has_dense());
    assert!(sparse(&model));
    let disc = Preset::Converged.discretisation(1);
    let mut cond = Condensed::new(&model, 1, disc).unwrap();
    let mut p = cond.cold_start().unwrap();
    newton::solve(&mut cond, &mut p, 600.0, &Default::default()).unwrap();
    let lead = cont::large::leading_multipliers(&cond, &p, 600.0, &Default::default()).unwrap();
    assert!(lead.converged);
    let mut problem = LargeProblem::new(cond);
    let mut fine = problem.refined().unwrap();
    problem
        .estimate(&mut fine, &cont::engine::Point::at(p.clone(), 600.0))
        .unwrap();
    let orbit = problem.orbit(&p, 600.0).unwrap();
    assert_eq!(orbit.layout.ndof, 40);
    assert!(sparse(&model) && sparse(problem.cond.model()) && sparse(fine.model()));
    use hb_core::System;
    assert_eq!(model.mass()[0], Chain::MASS / 20.0);
    assert!(model.matrices()[0].unwrap().has_dense());
}
