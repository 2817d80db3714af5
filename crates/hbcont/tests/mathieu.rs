//! The parametrically excited Duffing oscillator `x'' + c x' + (1 + 0.4 cos Omega t) x +
//! 0.1 x^3 = 0` over `0.45 <= Omega <= 2.6`: its trivial orbit's stability is that of the damped
//! Mathieu equation, whose monodromy is integrated here independently (classical RK4 with 4000
//! steps per period, on the 2 x 2 fundamental matrix). Damped (`c = 0.05`), the diagram's
//! period-1 branch has exactly the PD points where `det(M + I)` of this monodromy vanishes
//! (its zeros bracketed on a fine scan and polished by bisection), and every point's stability
//! agrees with it. (The undamped tongues against the Mathieu characteristic values are checked
//! in the Python tests, with `scipy.special.mathieu_a` and `mathieu_b`.)

use std::path::Path;

use cont::branches::SpecialKind;
use hbcont::io::model_from_text;
use hbcont::jobs::branches::{branches, BranchesRequest};

fn model(damping: f64) -> String {
    format!(
        r#"{{ "schema": "hbcont.model", "schema_version": 1, "dofs": ["x"],
  "mass": {{ "dense": [[1.0]] }}, "damping": {{ "dense": [[{damping}]] }},
  "stiffness": {{ "dense": [[0.0]] }},
  "elements": [
    {{ "type": "linear_spring", "direction": {{ "x": 1.0 }}, "stiffness": 1.0,
      "modulation": [ {{ "k": 1, "cos": 0.4 }} ] }},
    {{ "type": "cubic_spring", "direction": {{ "x": 1.0 }}, "stiffness": 0.1 }} ],
  "omega": {{ "min": 0.45, "max": 2.6 }} }}"#
    )
}

/// The monodromy of `x'' + c x' + (1 + 0.4 cos w t) x = 0` over `2 pi / w`: its trace and
/// determinant.
fn monodromy(c: f64, w: f64) -> (f64, f64) {
    let steps = 4000;
    let h = std::f64::consts::TAU / w / steps as f64;
    let f = |t: f64, y: [f64; 2]| [y[1], -c * y[1] - (1.0 + 0.4 * (w * t).cos()) * y[0]];
    let mut cols = [[1.0, 0.0], [0.0, 1.0]];
    for col in &mut cols {
        let mut y = *col;
        for i in 0..steps {
            let t = i as f64 * h;
            let k1 = f(t, y);
            let k2 = f(
                t + h / 2.0,
                [y[0] + h / 2.0 * k1[0], y[1] + h / 2.0 * k1[1]],
            );
            let k3 = f(
                t + h / 2.0,
                [y[0] + h / 2.0 * k2[0], y[1] + h / 2.0 * k2[1]],
            );
            let k4 = f(t + h, [y[0] + h * k3[0], y[1] + h * k3[1]]);
            for d in 0..2 {
                y[d] += h / 6.0 * (k1[d] + 2.0 * k2[d] + 2.0 * k3[d] + k4[d]);
            }
        }
        *col = y;
    }
    let trace = cols[0][0] + cols[1][1];
    let det = cols[0][0] * cols[1][1] - cols[1][0] * cols[0][1];
    (trace, det)
}

/// `det(M + I) = 1 + tr M + det M`.
fn pd_test(c: f64, w: f64) -> f64 {
    let (t, d) = monodromy(c, w);
    1.0 + t + d
}

/// Whether both multipliers lie inside the unit circle.
fn stable(c: f64, w: f64) -> bool {
    let (t, d) = monodromy(c, w);
    let disc = t * t - 4.0 * d;
    if disc < 0.0 {
        d < 1.0
    } else {
        (t.abs() + disc.sqrt()) / 2.0 < 1.0
    }
}

/// The zeros of `det(M + I)` over the range: a scan at 0.0005, each bracket bisected to 1e-12.
fn pd_edges(c: f64) -> Vec<f64> {
    let (lo, hi, step) = (0.45, 2.6, 0.0005);
    let n = ((hi - lo) / step) as usize;
    let mut out = Vec::new();
    let mut prev = (lo, pd_test(c, lo));
    for i in 1..=n {
        let w = lo + i as f64 * step;
        let g = pd_test(c, w);
        if g * prev.1 < 0.0 {
            let (mut a, mut b, ga) = (prev.0, w, prev.1);
            while b - a > 1e-12 {
                let m = 0.5 * (a + b);
                if pd_test(c, m) * ga > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            out.push(0.5 * (a + b));
        }
        prev = (w, g);
    }
    out
}

#[test]
fn damped_mathieu_period_doublings_and_stability_match_an_own_monodromy() {
    let c = 0.05;
    let loaded = model_from_text(&model(c), Path::new(""), "mathieu").unwrap();
    let req = BranchesRequest::default().max_period(1);
    let computed = branches(&req, loaded, &mut |_, _| {}).unwrap();
    let d = &computed.diagram;
    assert!(d.complete(), "{:?}", d.problems);
    let p1 = &d.branches[0].branch;
    let edges = pd_edges(c);
    // With this damping only the first tongue (about Omega = 2) is left.
    assert_eq!(edges.len(), 2, "{edges:?}");
    let located: Vec<f64> = d
        .specials
        .iter()
        .filter(|s| s.branch == "p1")
        .map(|s| {
            assert_eq!(s.special.kind, SpecialKind::PeriodDoubling, "{s:?}");
            s.special.parameter
        })
        .collect();
    assert_eq!(located.len(), edges.len(), "{located:?} against {edges:?}");
    for (l, e) in located.iter().zip(&edges) {
        assert!((l - e).abs() < 1e-7, "PD at {l} against {e}");
    }
    for p in &p1.points {
        assert_eq!(
            p.stability.stable(),
            stable(c, p.parameter()),
            "stability at {}",
            p.parameter()
        );
    }
}

#[test]
fn undamped_mathieu_has_no_neimark_sacker_points_and_every_tongue_edge() {
    // The tongues' edges over the range, from the reference of the Python test (Mathieu
    // characteristic values a_n(q), b_n(q) with a = 4 / Omega^2, q = 0.8 / Omega^2): here
    // only their count and kinds, bracketed by this monodromy's test functions.
    let loaded = model_from_text(&model(0.0), Path::new(""), "mathieu").unwrap();
    let req = BranchesRequest::default().max_period(1);
    let computed = branches(&req, loaded, &mut |_, _| {}).unwrap();
    let d = &computed.diagram;
    let kinds: Vec<(SpecialKind, f64)> = d
        .specials
        .iter()
        .map(|s| (s.special.kind, s.special.parameter))
        .collect();
    assert!(
        kinds.iter().all(|k| k.0 != SpecialKind::NeimarkSacker),
        "{kinds:?}"
    );
    let pd = kinds.iter().filter(|k| k.0 == SpecialKind::PeriodDoubling);
    let bp = kinds.iter().filter(|k| k.0 == SpecialKind::BranchPoint);
    assert_eq!(
        (pd.clone().count(), bp.clone().count()),
        (4, 4),
        "{kinds:?}"
    );
    // Each PD point is a zero of this monodromy's det(M + I): its sign changes across it.
    for (_, w) in pd {
        let h = 1e-6;
        assert!(
            pd_test(0.0, w - h) * pd_test(0.0, w + h) < 0.0,
            "no sign change of det(M + I) at {w}"
        );
    }
    // Each branch point is where tr M = 2 (a multiplier +1): 2 - tr M changes sign across
    // it, within its error bar.
    for s in d
        .specials
        .iter()
        .filter(|s| s.special.kind == SpecialKind::BranchPoint)
    {
        let (w, bar) = (s.special.parameter, s.special.error.expect("an error bar"));
        let h = bar + 1e-8;
        let plus_one = |w: f64| 2.0 - monodromy(0.0, w).0;
        assert!(
            plus_one(w - h) * plus_one(w + h) < 0.0,
            "no multiplier +1 within {bar:.1e} of {w}"
        );
    }
}
