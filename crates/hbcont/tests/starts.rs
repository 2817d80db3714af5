//! Starts where Newton fails from the static estimate: a cubic spring without linear
//! stiffness (its Jacobian at rest is singular, and Newton from the small-amplitude start
//! diverges at Omega = 1) is continued in its linear stiffness from zero, from the orbit the
//! time domain settles on; the branch meets the orbit `solve` finds from rest where that
//! converges, and its start is the time domain's orbit.

use std::path::Path;

use hbcont::io::model_from_text;
use hbcont::jobs::branches::{branches, BranchesRequest};
use hbcont::jobs::simulate::{simulate, SimulateRequest};
use hbcont::jobs::solve::{solve, SolveRequest};

const CUBIC: &str = r#"{ "schema": "hbcont.model", "schema_version": 1, "dofs": ["x"],
  "mass": { "diagonal": [1.0] }, "damping": { "diagonal": [0.1] },
  "stiffness": { "diagonal": [0.5] },
  "excitation": { "harmonics": [ { "k": 1, "cos": { "x": 0.5 } } ] },
  "elements": [ { "type": "cubic_spring", "direction": { "x": 1.0 }, "stiffness": 1.0 } ] }"#;

#[test]
fn a_branch_starts_from_the_time_domain_where_newton_fails() {
    let loaded = model_from_text(CUBIC, Path::new(""), "cubic").unwrap();
    let req = BranchesRequest::default()
        .parameter("/stiffness/diagonal/0", 0.0, 1.0, 1.0)
        .max_period(1);
    let c = branches(&req, loaded.clone(), &mut |_, _| {}).unwrap();
    assert!(c.diagram.complete(), "{:?}", c.diagram.problems);
    let p1 = &c.diagram.branches[0].branch;
    let (first, last) = (p1.points.first().unwrap(), p1.points.last().unwrap());
    assert_eq!(first.parameter(), 0.0);
    assert!(
        (last.parameter() - 1.0).abs() < 1e-9,
        "{}",
        last.parameter()
    );
    // Newton from rest at the model's own stiffness 0.5: the branch passes its orbit.
    let solved = solve(&SolveRequest::new(1.0).plan(loaded.model.clone()).unwrap()).unwrap();
    let peak = solved.orbit.peak(0);
    let near = p1
        .points
        .windows(2)
        .find(|w| (w[0].parameter() - 0.5) * (w[1].parameter() - 0.5) <= 0.0)
        .expect("the branch passes 0.5");
    let (a, b) = (&near[0], &near[1]);
    let t = (0.5 - a.parameter()) / (b.parameter() - a.parameter());
    let interpolated = a.orbit.peak(0) + t * (b.orbit.peak(0) - a.orbit.peak(0));
    assert!(
        (interpolated - peak).abs() <= 1e-3 * peak,
        "branch {interpolated} against solve {peak}"
    );
    // At zero stiffness the branch's first orbit is the settled motion of the time domain:
    // its displacement once per period against the Poincare points.
    let at_zero = model_from_text(
        &CUBIC.replace("[0.5] }", "[0.0] }"),
        Path::new(""),
        "cubic, k = 0",
    )
    .unwrap();
    // RK4 with 2048 steps per period: its error (h^4) far below the tolerance.
    let mut settings = SimulateRequest::new(1.0).settings;
    settings.steps_per_period = 2048;
    let s = simulate(&at_zero.model, 1.0, settings).unwrap();
    assert_eq!(s.motion, "period-1");
    let x_sim = s.poincare.points.last().unwrap()[0];
    let (mut q, mut qd) = (vec![0.0], vec![0.0]);
    first.orbit.eval(0.0, &mut q, &mut qd);
    // The automatic discretisation's target is 1e-5 (8 harmonics here; the 7th is 6e-5 of
    // the first): the displacement within a few times that.
    assert!(
        (q[0] - x_sim).abs() <= 5e-5 * x_sim.abs(),
        "HB {} against time domain {x_sim}",
        q[0]
    );
}
