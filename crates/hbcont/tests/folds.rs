//! A fold of the balance that the orbit's linearisation does not confirm is said so, and its
//! error bar sees the truncation: the hardening Duffing file (`data/models/duffing.json`,
//! cubic 0.5) balanced with one harmonic has its upper fold at 1.35049, where the
//! multipliers along the single-harmonic orbit are 0.81 +- 0.37i (no multiplier near +1); the
//! diagram notes it, and its error bar (the shift when the harmonics are raised, which from
//! one harmonic must add the third: the second alone changes nothing on an odd-symmetric
//! orbit) covers at least nine tenths of the distance to the fold of the automatic
//! discretisation, which has a multiplier within 1e-6 of +1 and no note.

use std::path::Path;

use cont::branches::SpecialKind;
use hbcont::io::model_from_text;
use hbcont::jobs::branches::{branches, BranchesRequest};

const DUFFING: &str = include_str!("../../../data/models/duffing.json");

fn upper_fold(req: &BranchesRequest) -> (f64, f64, nalgebra::Complex<f64>, Vec<String>) {
    let loaded = model_from_text(DUFFING, Path::new(""), "duffing").unwrap();
    let c = branches(req, loaded, &mut |_, _| {}).unwrap();
    let d = &c.diagram;
    let fold = d
        .specials
        .iter()
        .filter(|s| s.special.kind == SpecialKind::Fold)
        .max_by(|a, b| a.special.parameter.total_cmp(&b.special.parameter))
        .expect("the upper fold");
    let notes = d
        .notes
        .iter()
        .filter(|n| n.starts_with(&format!("{}:", fold.id)))
        .cloned()
        .collect();
    (
        fold.special.parameter,
        fold.special
            .error
            .expect("a fold in Omega has an error bar"),
        fold.special.multiplier,
        notes,
    )
}

#[test]
fn an_unconfirmed_fold_is_noted_and_its_bar_sees_the_truncation() {
    let (w1, bar1, mu1, notes1) = upper_fold(&BranchesRequest {
        harmonics: Some(1),
        ..Default::default()
    });
    let (w, _, mu, notes) = upper_fold(&BranchesRequest::default());
    assert!((mu - 1.0).norm() < 1e-6, "{mu}");
    assert!(notes.is_empty(), "{notes:?}");
    assert!(mu1.im.abs() > 0.3, "{mu1}");
    assert_eq!(notes1.len(), 1, "{notes1:?}");
    assert!(notes1[0].contains("not within"), "{}", notes1[0]);
    assert!((w1 - w).abs() > 1e-3, "{w1} against {w}");
    assert!(
        bar1 >= 0.9 * (w1 - w).abs(),
        "bar {bar1:e} for {:e}",
        (w1 - w).abs()
    );
}
