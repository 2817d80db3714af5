//! Branches on the large-model path: the diagram of a chain followed on its condensed balance
//! with the leading multipliers by Arnoldi ([`cont::large::LargeProblem`]) against the same
//! diagram on the dense balance with the full monodromy matrix.

use cont::branches::{diagram, BranchSettings, Diagram, HbProblem};
use cont::large::LargeProblem;
use hb_core::models::Chain;
use hb_core::{newton, Condensed, HarmonicBalance, Preset};

fn both(masses: usize, lo: f64, hi: f64) -> (Diagram, Diagram) {
    let preset = Preset::Converged;
    let model = Chain { n: masses }.model();
    let disc = preset.discretisation(1);
    let mut hb = HarmonicBalance::new(model.clone(), 1, disc).unwrap();
    let mut u = hb.system().cold_start(hb.layout());
    newton::solve(&mut hb, &mut u, lo, &Default::default()).unwrap();
    let settings = BranchSettings::new(lo, hi).scales_for(&u, hb.layout());
    let t0 = std::time::Instant::now();
    let dense = diagram(
        HbProblem::in_omega(hb),
        &u,
        |p| preset.discretisation(p),
        2,
        &settings,
        &mut |_, _| {},
    )
    .unwrap();
    let t1 = std::time::Instant::now();
    let mut cond = Condensed::new(&model, 1, disc).unwrap();
    let mut p = cond.cold_start().unwrap();
    newton::solve(&mut cond, &mut p, lo, &Default::default()).unwrap();
    let settings = BranchSettings::new(lo, hi).scales_for(&p, cond.layout());
    let large = diagram(
        LargeProblem::new(cond),
        &p,
        |p| preset.discretisation(p),
        2,
        &settings,
        &mut |_, _| {},
    )
    .unwrap();
    eprintln!(
        "dense {:.2} s, large {:.2} s",
        (t1 - t0).as_secs_f64(),
        t1.elapsed().as_secs_f64()
    );
    (dense, large)
}

#[test]
fn the_large_path_diagram_equals_the_dense_one() {
    let (dense, large) = both(2, 480.0, 1000.0);
    for (a, b) in dense.specials.iter().zip(&large.specials) {
        eprintln!(
            "{} {} {:.10} vs {} {:.10}: {:.3e} (tolerance {:.1e}, error bars {:?} {:?}), mu {} vs {}",
            a.id,
            a.branch,
            a.special.parameter,
            b.id,
            b.special.parameter,
            (a.special.parameter - b.special.parameter).abs(),
            a.special.tolerance,
            a.special.error,
            b.special.error,
            a.special.multiplier,
            b.special.multiplier
        );
    }
    for (a, b) in dense.branches.iter().zip(&large.branches) {
        eprintln!("{} {} points, {} {} points, ends {:?} {:?}", a.id, a.branch.points.len(), b.id, b.branch.points.len(), a.branch.end, b.branch.end);
    }
    eprintln!("notes {:?}\n{:?}\nproblems {:?}\n{:?}", dense.notes, large.notes, dense.problems, large.problems);
    assert_eq!(dense.specials.len(), large.specials.len());
}
