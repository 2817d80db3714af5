//! `chart` at the resonances: NS curves ending at 1:2 points on the PD curves, the period-2
//! fold curve ending at a degenerate PD, and the flutter curves absent at the model's value that
//! the Omega levels find.

mod common;

use std::path::Path;

use common::chart::*;

/// The Omega of the special points of `kind` on the branches of period `period` of the
/// diagram `d`.
fn specials_of(d: &serde_json::Value, kind: &str, period: u64) -> Vec<f64> {
    let periods: std::collections::HashMap<&str, u64> = d["branches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| (b["id"].as_str().unwrap(), b["period"].as_u64().unwrap()))
        .collect();
    d["special_points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["kind"] == kind && periods[s["branch"].as_str().unwrap()] == period)
        .map(|s| s["omega"].as_f64().unwrap())
        .collect()
}

/// A linear 2-dof system with a follower (circulatory) stiffness and a parametric spring,
/// with the damping `c` on `x`: it flutters (NS of its rest position) below a damping that
/// depends little on Omega, except next to the principal parametric tongue (PD) at Omega
/// about 2, whose edges the flutter curves meet at 1:2 points.
fn flutter(c: f64) -> serde_json::Value {
    serde_json::json!({
        "schema": "hbcont.model", "schema_version": 1,
        "dofs": ["x", "y"],
        "mass": { "diagonal": [1.0, 1.0] },
        "damping": { "diagonal": [c, 0.1] },
        "stiffness": { "dense": [[0.8, 0.1], [-0.1, 1.0]] },
        "elements": [
            { "type": "linear_spring", "direction": { "x": 1.0 }, "stiffness": 0.2,
              "modulation": [ { "k": 1, "cos": 0.5 } ] }
        ],
        "omega": { "min": 1.5, "max": 2.5 }
    })
}

/// The chart in the damping of the flutter model in `file`, with `omega_levels` Omega levels.
fn flutter_chart(out: &Path, file: &Path, omega_levels: &str) -> serde_json::Value {
    chart_of(
        out,
        &[
            "--model",
            file.to_str().unwrap(),
            "--param",
            "/damping/diagonal/0",
            "--param-min",
            "0.09",
            "--param-max",
            "0.12",
            "--max-period",
            "1",
            "--omega-levels",
            omega_levels,
        ],
    )
}

/// The Omega of the special point of `kind` on a branch of period `period` of the diagram
/// `d` nearest `omega`.
fn nearest_special(d: &serde_json::Value, kind: &str, period: u64, omega: f64) -> Option<f64> {
    specials_of(d, kind, period)
        .into_iter()
        .min_by(|a, b| (a - omega).abs().total_cmp(&(b - omega).abs()))
}

/// 1:2 resonances where NS curves meet PD curves, on a linear 2-dof system with a circulatory
/// (follower) stiffness and a parametric spring, charted in a damping: the trivial orbit
/// loses stability by flutter (NS) outside the principal parametric tongue and by PD inside
/// it. Each NS curve ends at a located 1:2 point, with the pair at -1 double, and the PD
/// curve it meets is followed through it and finds the same point as the place where a
/// second multiplier crosses -1. Before, the NS curves ended at their last point with the
/// pair complex, and the PD curves crawled to the step limit short of it (the multiplier
/// nearest -1 alone behaves like a square root there).
#[test]
fn ns_curves_end_at_one_to_two_resonances_on_the_pd_curves() {
    let tmp = tempfile::tempdir().unwrap();
    let model = flutter(0.1005);
    let file = model_file(tmp.path(), "flutter", &model);
    let c = flutter_chart(&tmp.path().join("chart"), &file, "0");
    let curves = c["curves"].as_array().unwrap();
    let kind_of = |id: &serde_json::Value| {
        curves.iter().find(|k| &k["id"] == id).unwrap()["kind"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let ones = codim2(&c, "resonance-1:2");
    let on_ns: Vec<_> = ones
        .iter()
        .filter(|r| kind_of(&r["curve"]) == "ns")
        .collect();
    let on_pd: Vec<_> = ones
        .iter()
        .filter(|r| kind_of(&r["curve"]) == "pd")
        .collect();
    assert_eq!(on_ns.len(), 2, "{ones:?}");
    assert_eq!(on_pd.len(), 2, "{ones:?}");
    for r in &on_ns {
        assert_eq!(r["located"], true);
        let (p, w) = (
            r["parameter"].as_f64().unwrap(),
            r["omega"].as_f64().unwrap(),
        );
        // The NS curve ends there.
        let k = curves.iter().find(|k| k["id"] == r["curve"]).unwrap();
        let ends: Vec<&str> = k["ends"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_str().unwrap())
            .collect();
        assert!(
            ends.iter()
                .any(|e| e.starts_with("a 1:2 resonance (beyond")),
            "{ends:?}"
        );
        // The same point on a PD curve, found by a different test function.
        let twin = on_pd
            .iter()
            .find(|q| (q["omega"].as_f64().unwrap() - w).abs() < 1e-6)
            .unwrap_or_else(|| panic!("no 1:2 on a PD curve at Omega = {w}: {on_pd:?}"));
        assert!(
            (twin["parameter"].as_f64().unwrap() - p).abs() < 1e-8,
            "{r} {twin}"
        );
        for q in [*r, *twin] {
            for m in q["multipliers"].as_array().unwrap() {
                let (re, im) = (m["re"].as_f64().unwrap(), m["im"].as_f64().unwrap());
                assert!((re + 1.0).abs() < 1e-4 && im.abs() < 1e-4, "{m}");
            }
        }
        // One-parameter runs short of it: their NS and PD points next to it close in on
        // each other, linearly (the curves cross), at the located point.
        let mut gaps = Vec::new();
        let offsets = [4e-4, 1e-4];
        for (i, d) in offsets.into_iter().enumerate() {
            let mut m = model.clone();
            m["damping"]["diagonal"][0] = serde_json::json!(p - d);
            let (lo, hi) = (format!("{}", w - 0.03), format!("{}", w + 0.03));
            let dg = diagram_of(
                tmp.path(),
                &format!("near-{w:.3}-{i}"),
                &m,
                &["--max-period", "1", "--omega-min", &lo, "--omega-max", &hi],
            );
            let nearest = |kind: &str| {
                nearest_special(&dg, kind, 1, w)
                    .unwrap_or_else(|| panic!("no {kind} point near {w} at {}", p - d))
            };
            gaps.push((nearest("ns") - nearest("pd")).abs());
        }
        let merge = p - offsets[0] + (offsets[0] - offsets[1]) * gaps[0] / (gaps[0] - gaps[1]);
        assert!(
            (merge - p).abs() < 5e-5,
            "gaps {gaps:?}: they close at {merge}, the 1:2 point at {p}"
        );
    }
}

/// A degenerate period doubling (GPD) on the bearing's clearance chart: the fold curve of the
/// period-2 orbits born at the period-1 PD near 915 rad/s ends where their odd harmonics
/// vanish, on the period-1 PD curve, where that PD changes from sub- to supercritical. A
/// one-parameter run short of it finds the period-2 fold next to the PD point, closer by the
/// square of the distance (the fold of a subcritical PD's branch shrinks onto it like that).
/// Before, the curve went on through that point onto the orbits shifted by half their
/// period and traced itself a second time.
#[test]
fn the_period_two_fold_curve_ends_at_a_degenerate_period_doubling() {
    let tmp = tempfile::tempdir().unwrap();
    let file = bearing_file(tmp.path(), "clearance", 1.155e-5);
    let c = chart_of(
        &tmp.path().join("chart"),
        &[
            "--model",
            file.to_str().unwrap(),
            "--param",
            "/clearance",
            "--param-min",
            "1.14e-5",
            "--param-max",
            "1.17e-5",
            "--omega-min",
            "880",
            "--omega-max",
            "950",
        ],
    );
    let gpd = codim2(&c, "degenerate-pd");
    assert_eq!(gpd.len(), 1, "{gpd:?}");
    let (p, w) = (
        gpd[0]["parameter"].as_f64().unwrap(),
        gpd[0]["omega"].as_f64().unwrap(),
    );
    let k = c["curves"]
        .as_array()
        .unwrap()
        .iter()
        .find(|k| k["id"] == gpd[0]["curve"])
        .unwrap();
    assert_eq!(k["kind"], "fold");
    assert_eq!(k["period"], 2);
    assert!(
        k["ends"].as_array().unwrap().iter().any(|e| e
            .as_str()
            .unwrap()
            .starts_with("a degenerate period doubling")),
        "{k}"
    );
    // On the period-1 PD curve through both PD points of the model's diagram (which did not
    // start before: its corrector wandered in the multipliers' noise over the slow crossing),
    // interpolated between its points (0.7 rad/s apart there).
    let pd = c["curves"]
        .as_array()
        .unwrap()
        .iter()
        .find(|k| k["kind"] == "pd" && k["period"] == 1)
        .expect("the period-1 PD curve");
    assert_eq!(pd["through"], serde_json::json!(["pd-1", "pd-2"]));
    let off = off_curve(pd, p, w);
    assert!(off < 0.02, "the GPD is {off} rad/s from the PD curve");
    let mut gaps = Vec::new();
    let offsets = [3e-8, 1e-8];
    for (i, d) in offsets.into_iter().enumerate() {
        let dg = diagram_of(
            tmp.path(),
            &format!("short-{i}"),
            &bearing_with("clearance", p - d),
            &["--omega-min", "880", "--omega-max", "950"],
        );
        let nearest = |kind: &str, period: u64| {
            nearest_special(&dg, kind, period, w)
                .unwrap_or_else(|| panic!("no {kind} point near {w} at {}", p - d))
        };
        gaps.push((nearest("fold", 2) - nearest("pd", 1)).abs());
    }
    // The order of the closing, and where it closes.
    let order = (gaps[0] / gaps[1]).ln() / (offsets[0] / offsets[1]).ln();
    assert!((order - 2.0).abs() < 0.2, "gaps {gaps:?}: order {order}");
    let (r0, r1) = (gaps[0].sqrt(), gaps[1].sqrt());
    let merge = p - offsets[0] + (offsets[0] - offsets[1]) * r0 / (r0 - r1);
    assert!(
        (merge - p).abs() < 1e-9,
        "gaps {gaps:?}: they close at {merge}, the GPD at {p}"
    );
}

/// Omega levels find the instabilities absent at the model's value that no parameter level
/// meets: the flutter model at a damping of 0.115, above both 1:2 points, has no NS point
/// (only the tongue's edges), and without region levels its chart has no NS curve. With four
/// Omega levels, the continuations in the damping there find the flutter boundary and start
/// both NS curves, which end at the same 1:2 points that the PD curves find (1e-8).
#[test]
fn omega_levels_find_the_flutter_curves_absent_at_the_models_value() {
    let tmp = tempfile::tempdir().unwrap();
    let file = model_file(tmp.path(), "flutter", &flutter(0.115));
    let kinds = |c: &serde_json::Value, kind: &str| {
        c["curves"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|k| k["kind"] == kind)
            .count()
    };
    let without = flutter_chart(&tmp.path().join("without"), &file, "0");
    assert_eq!(kinds(&without, "ns"), 0);
    assert_eq!(kinds(&without, "pd"), 2);
    let with = flutter_chart(&tmp.path().join("with"), &file, "4");
    assert_eq!(kinds(&with, "ns"), 2);
    assert_eq!(with["settings"]["omega_levels"], 4);
    let curves = with["curves"].as_array().unwrap();
    let ones = codim2(&with, "resonance-1:2");
    for k in curves.iter().filter(|k| k["kind"] == "ns") {
        assert_eq!(k["through"], serde_json::json!([]));
        // Started at an Omega level: 1.625, 1.875, 2.125 or 2.375.
        let w0 = k["start"]["omega"].as_f64().unwrap();
        assert!(
            [1.625, 1.875, 2.125, 2.375]
                .iter()
                .any(|l| (w0 - l).abs() < 1e-12),
            "{w0}"
        );
        let end = ones
            .iter()
            .find(|r| r["curve"] == k["id"])
            .unwrap_or_else(|| panic!("{} has no 1:2 point", k["id"]));
        assert_eq!(end["located"], true);
        let on_pd = ones.iter().any(|r| {
            r["curve"] != k["id"]
                && (r["parameter"].as_f64().unwrap() - end["parameter"].as_f64().unwrap()).abs()
                    < 1e-8
                && (r["omega"].as_f64().unwrap() - end["omega"].as_f64().unwrap()).abs() < 1e-6
        });
        assert!(on_pd, "{end} on no PD curve: {ones:?}");
    }
}
