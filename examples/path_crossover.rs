//! The timings behind the switch between the dense and the large-model path
//! (`hbcont::jobs::solve::large_path`, the README's table under "Large models"): the same
//! diagram of a chain of masses (480..1000 rad/s, periods 1 and 2, converged preset) on the
//! dense balance with the full monodromy matrix and on the condensed balance with the leading
//! multipliers by Arnoldi. Run with
//! `cargo run --release -p hbcont-examples --example path_crossover` (about 90 s).

use cont::branches::{diagram, BranchProblem, BranchSettings, HbProblem};
use cont::large::LargeProblem;
use hb_core::models::Chain;
use hb_core::{newton, Condensed, HarmonicBalance, Preset};

/// The diagram of `problem` from its cold start `cold`: seconds and special points.
fn timed<P: BranchProblem>(mut problem: P, cold: &[f64]) -> (f64, usize) {
    let preset = Preset::Converged;
    let (lo, hi) = (480.0, 1000.0);
    let t0 = std::time::Instant::now();
    let mut u = cold.to_vec();
    problem
        .solve(&mut u, lo, &newton::NewtonSettings::default())
        .expect("the first orbit");
    let settings = BranchSettings::new(lo, hi).scales_for(&u, problem.layout());
    let d = diagram(
        problem,
        &u,
        |p| preset.discretisation(p),
        2,
        &settings,
        &mut |_, _| {},
    )
    .expect("the diagram");
    (t0.elapsed().as_secs_f64(), d.specials.len())
}

fn main() {
    let disc = Preset::Converged.discretisation(1);
    println!("| dofs (masses) | dense path | large path | special points |");
    println!("|---|---|---|---|");
    for masses in 1..=5 {
        let model = Chain { n: masses }.model();
        let hb = HarmonicBalance::new(model.clone(), 1, disc).expect("the dense balance");
        let cold = hb.system().cold_start(hb.layout());
        let (dense, nd) = timed(HbProblem::in_omega(hb), &cold);
        let mut cond = Condensed::new(&model, 1, disc).expect("the condensed balance");
        let cold = cond.cold_start().expect("a static start");
        let (large, nl) = timed(LargeProblem::new(cond), &cold);
        println!(
            "| {} ({masses}) | {dense:.2} s | {large:.2} s | {nd} / {nl} |",
            2 * masses
        );
    }
}
