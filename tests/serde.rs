//! The result types serialise (the `serde` feature of `cont`, `floquet` and `hb-core`): a
//! Duffing branch written with serde_json holds the branch's own numbers, bit for bit, and the
//! plain-data types read back equal.

use cont::branches::{follow, BranchEnd, BranchSettings, HbProblem, SpecialKind};
use cont::ContError;
use hb_core::models::{Duffing, DuffingParams};
use hb_core::{newton, Discretisation, HarmonicBalance, Orbit};

fn branch() -> cont::branches::Branch {
    let p = DuffingParams {
        mass: 1.0,
        damping: 0.05,
        stiffness: 1.0,
        cubic: 0.1,
        force: 0.1,
    };
    let disc = Discretisation::sampled(5, 64);
    let mut hb = HarmonicBalance::new(Duffing::new(p).unwrap(), 1, disc).unwrap();
    let mut u = vec![0.0; hb.layout().len()];
    newton::solve(&mut hb, &mut u, 0.5, &Default::default()).unwrap();
    let settings = BranchSettings::new(0.5, 2.0).scales_for(&u, hb.layout());
    follow(
        HbProblem::in_omega(hb),
        &u,
        0.5,
        1.0,
        &settings,
        &mut |_| {},
    )
    .unwrap()
}

#[test]
fn a_branch_serialises_with_its_own_numbers() {
    let b = branch();
    let v = serde_json::to_value(&b).unwrap();
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), b.points.len());
    for (p, j) in b.points.iter().zip(points) {
        assert_eq!(j["point"]["lambda"].as_f64().unwrap(), p.point.lambda);
        let u: Vec<f64> = serde_json::from_value(j["point"]["u"].clone()).unwrap();
        assert_eq!(u, p.point.u);
        let mu = &j["stability"]["multipliers"]["values"][0];
        let m0 = p.stability.multipliers.values[0];
        assert_eq!(
            (mu[0].as_f64().unwrap(), mu[1].as_f64().unwrap()),
            (m0.re, m0.im)
        );
        // The orbit reads back equal.
        let orbit: Orbit = serde_json::from_value(j["orbit"].clone()).unwrap();
        assert_eq!(orbit, p.orbit);
    }
    let folds: Vec<_> = v["specials"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["kind"] == "Fold")
        .collect();
    let n = b
        .specials
        .iter()
        .filter(|s| s.kind == SpecialKind::Fold)
        .count();
    assert_eq!((folds.len(), n), (2, 2));
    for (j, s) in folds
        .iter()
        .zip(b.specials.iter().filter(|s| s.kind == SpecialKind::Fold))
    {
        assert_eq!(j["parameter"].as_f64().unwrap(), s.parameter);
    }
}

#[test]
fn settings_read_back_and_a_failed_end_is_its_message() {
    let s = BranchSettings::new(480.0, 1000.0);
    assert_eq!(s.cont.max_lambda_step, f64::INFINITY);
    let back: BranchSettings = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(back, s);
    let mut free = s;
    free.cont.lambda_min = f64::NEG_INFINITY;
    let text = serde_json::to_string(&free).unwrap();
    assert!(text.contains("\"lambda_min\":\"-inf\""), "{text}");
    assert_eq!(serde_json::from_str::<BranchSettings>(&text).unwrap(), free);
    let end = BranchEnd::Failed(ContError::Singular { lambda: 2.5 });
    assert_eq!(
        serde_json::to_value(&end).unwrap(),
        serde_json::json!({ "Failed": "singular bordered system at lambda = 2.5" })
    );
}

/// A branch's timings read back, and those written before `waiting` existed read with it zero.
#[test]
fn timings_read_back_with_or_without_waiting() {
    let t = branch().timings;
    let v = serde_json::to_value(t).unwrap();
    let back: cont::branches::Timings = serde_json::from_value(v.clone()).unwrap();
    assert_eq!(back, t);
    let mut old = v;
    old.as_object_mut().unwrap().remove("waiting").unwrap();
    let back: cont::branches::Timings = serde_json::from_value(old).unwrap();
    assert_eq!(back.waiting, std::time::Duration::ZERO);
    assert_eq!(back.continuation, t.continuation);
}
