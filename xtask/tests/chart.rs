//! `chart` against one-parameter runs: at several loads inside the window, `branches` finds
//! its period-doubling points on the chart's curves (the chart's points located exactly at
//! those loads with `--at`), the file is valid against its schema, and reruns are identical.

mod common;

use std::path::Path;

use common::chart::*;
use common::xtask;

#[test]
fn branches_finds_its_pd_points_on_the_load_chart() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("chart");
    let args = [
        "chart",
        "--param",
        "/load",
        "--param-min",
        "2",
        "--param-max",
        "20",
        "--max-period",
        "1",
        "--at",
        "3,4,9,15",
        "--regions",
        "4",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = xtask(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = std::fs::read(out.join("chart.json")).unwrap();
    let c = read(&out.join("chart.json"));
    assert_eq!(c["schema"], "hbcont.chart");
    // Valid against the committed schema.
    let schema =
        read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/schema/chart.schema.json"));
    let validator = jsonschema::validator_for(&schema).unwrap();
    assert!(validator.is_valid(&c), "chart.json violates its schema");
    let all = c["curves"].as_array().unwrap();
    let curves: Vec<&serde_json::Value> = all.iter().filter(|k| k["kind"] == "pd").collect();
    assert_eq!(curves.len(), 2, "the two PD points of p1 lie on two curves");
    // Instabilities absent at the model's 6 N start curves at the region levels where they
    // appear: period 1's NS (from 8.75 N) and a fold (17.75 N), with no special point of the
    // model's diagram on them.
    let seeded: Vec<(&str, f64)> = all
        .iter()
        .filter(|k| k["through"].as_array().unwrap().is_empty())
        .map(|k| {
            (
                k["kind"].as_str().unwrap(),
                k["start"]["parameter"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(seeded, [("ns", 8.75), ("fold", 17.75)], "{all:?}");
    // At one load: the special points of `kind` that `branches` finds there each lie on one of
    // the chart's `kind` curves at their points located exactly at that load, as many as
    // those; how many.
    let matches = |d: &serde_json::Value, kind: &str, load: f64| -> usize {
        let found: Vec<f64> = d["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["kind"] == kind)
            .map(|s| s["omega"].as_f64().unwrap())
            .collect();
        let on_chart: Vec<f64> = all
            .iter()
            .filter(|k| k["kind"] == kind)
            .flat_map(|k| k["at"].as_array().unwrap().iter())
            .filter(|p| (p["parameter"].as_f64().unwrap() - load).abs() < 1e-6)
            .map(|p| p["omega"].as_f64().unwrap())
            .collect();
        assert_eq!(
            found.len(),
            on_chart.len(),
            "load {load}: {kind} {found:?} against {on_chart:?}"
        );
        for w in &found {
            assert!(
                on_chart.iter().any(|x| (x - w).abs() < 1e-4),
                "load {load}: {kind} at {w} not on the chart {on_chart:?}"
            );
        }
        found.len()
    };
    let (mut matched, mut ns_matched) = (0, 0);
    for load in [3.0, 4.0, 9.0, 15.0] {
        let d = diagram_of(
            tmp.path(),
            &format!("load-{load}"),
            &bearing_with("load", load),
            &["--max-period", "1"],
        );
        matched += matches(&d, "pd", load);
        // Period 1's NS points (none at 3 and 4 N; at 9 and 15 N) on the seeded NS curve.
        ns_matched += matches(&d, "ns", load);
    }
    assert_eq!(ns_matched, 2);
    // Two at 3 and 4 N, one at 9 N, none at 15 N (pd-1 leaves the window above 13.5 N).
    assert_eq!(matched, 5);
    // The critical multiplier is -1 along the PD curves.
    for k in &curves {
        for p in k["points"].as_array().unwrap() {
            let re = p["multiplier"]["re"].as_f64().unwrap();
            assert!((re + 1.0).abs() < 1e-6, "{}: {re}", k["id"]);
        }
    }
    // The stability regions: at each level the period-1 orbit changes stability at every
    // period-1 PD curve's point there, so each such point ends an interval with no stable
    // period-1 orbit (other ends are Neimark-Sacker points).
    let regions = c["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 4);
    let mut ends_checked = 0;
    for r in regions {
        let level = r["parameter"].as_f64().unwrap();
        let ends: Vec<f64> = r["no_stable_period_1"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|i| [i[0].as_f64().unwrap(), i[1].as_f64().unwrap()])
            .collect();
        for k in curves
            .iter()
            .filter(|k| k["period"] == 1 && k["kind"] == "pd")
        {
            for p in k["at"].as_array().unwrap() {
                let w = p["omega"].as_f64().unwrap();
                // A curve's last step may end just past the Omega window.
                if (p["parameter"].as_f64().unwrap() - level).abs() < 1e-6 && w <= 1000.0 {
                    assert!(
                        ends.iter().any(|e| (e - w).abs() < 1e-4),
                        "level {level}: {} at {w} does not end a region {ends:?}",
                        k["id"]
                    );
                    ends_checked += 1;
                }
            }
        }
    }
    // Levels 4.25, 8.75 and 13.25 N: pd-1 and pd-2 at the first, pd-1 at the second.
    assert_eq!(ends_checked, 3);
    let again = xtask(&args);
    assert!(again.status.success());
    assert_eq!(
        std::fs::read(out.join("chart.json")).unwrap(),
        first,
        "a rerun gives the same file"
    );
}

/// Neimark-Sacker and period-2 PD curves: on a window around the default bearing's p2-a
/// between pd-4 and pd-2, `branches` at 5.75 and 6.25 N finds its NS and PD points (periods 1
/// and 2) on the chart's curves, at the points the chart locates exactly at those loads.
#[test]
fn branches_finds_its_ns_and_period_two_points_on_the_chart() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("chart");
    let o = xtask(&[
        "chart",
        "--param",
        "/load",
        "--param-min",
        "5.5",
        "--param-max",
        "6.5",
        "--omega-min",
        "860",
        "--omega-max",
        "960",
        "--at",
        "5.75,6.25",
        "--regions",
        "0",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = read(&out.join("chart.json"));
    let curves = c["curves"].as_array().unwrap();
    let kinds: Vec<&str> = curves.iter().map(|k| k["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["pd", "ns", "ns", "pd"]);
    let mut matched = 0;
    for load in [5.75, 6.25] {
        let d = diagram_of(
            tmp.path(),
            &format!("load-{load}"),
            &bearing_with("load", load),
            &["--omega-min", "860", "--omega-max", "960"],
        );
        for s in d["special_points"].as_array().unwrap() {
            let kind = s["kind"].as_str().unwrap();
            if kind != "pd" && kind != "ns" {
                continue;
            }
            let w = s["omega"].as_f64().unwrap();
            let on: Vec<f64> = curves
                .iter()
                .filter(|k| k["kind"] == kind)
                .flat_map(|k| k["at"].as_array().unwrap().iter())
                .filter(|p| (p["parameter"].as_f64().unwrap() - load).abs() < 1e-6)
                .map(|p| p["omega"].as_f64().unwrap())
                .collect();
            assert!(
                on.iter().any(|x| (x - w).abs() < 1e-4),
                "load {load}: {kind} at {w} not on the chart {on:?}"
            );
            matched += 1;
        }
    }
    // pd-2, ns-3 and ns-4 of the default diagram at both loads, and pd-4 at 6.25 N (at 5.75 N
    // it lies below 860 rad/s, where its curve leaves the window).
    assert_eq!(matched, 7);
    // NS points carry their angle, and their multiplier lies on the unit circle.
    for k in curves.iter().filter(|k| k["kind"] == "ns") {
        for p in k["points"].as_array().unwrap() {
            let (re, im) = (
                p["multiplier"]["re"].as_f64().unwrap(),
                p["multiplier"]["im"].as_f64().unwrap(),
            );
            assert!((re.hypot(im) - 1.0).abs() < 1e-6);
            assert!(p["angle"].as_f64().unwrap() > 0.0);
        }
    }
}

/// The clearance chart's period-1 PD curve turns at its lowest clearance: there the two PD
/// points of a one-parameter run merge. Above it `branches` finds two PD points whose
/// half-distance grows like the square root of the distance to the turn and whose midpoint
/// tends to the turn's Omega; below it, none.
#[test]
fn the_pd_points_of_one_parameter_runs_merge_at_the_clearance_charts_turn() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("chart");
    let o = xtask(&[
        "chart",
        "--param",
        "/clearance",
        "--param-min",
        "1e-5",
        "--param-max",
        "4e-5",
        "--max-period",
        "1",
        "--regions",
        "0",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = read(&out.join("chart.json"));
    let turns = codim2(&c, "turning");
    assert_eq!(turns.len(), 1, "one turning point: {turns:?}");
    let (p_turn, w_turn) = (
        turns[0]["parameter"].as_f64().unwrap(),
        turns[0]["omega"].as_f64().unwrap(),
    );
    let pd_points = |clearance: f64| -> Vec<f64> {
        diagram_of(
            tmp.path(),
            &format!("c-{clearance}"),
            &bearing_with("clearance", clearance),
            &["--max-period", "1"],
        )["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["kind"] == "pd")
            .map(|s| s["omega"].as_f64().unwrap())
            .collect()
    };
    assert!(
        pd_points(p_turn - 2e-8).is_empty(),
        "no PD point below the turn"
    );
    let (d1, d2) = (2e-8, 8e-8);
    let (a, b) = (pd_points(p_turn + d1), pd_points(p_turn + d2));
    assert_eq!((a.len(), b.len()), (2, 2), "{a:?} {b:?}");
    let (half1, half2) = ((a[1] - a[0]) / 2.0, (b[1] - b[0]) / 2.0);
    let (mid1, mid2) = ((a[1] + a[0]) / 2.0, (b[1] + b[0]) / 2.0);
    // Square-root law: half^2 is linear in the distance to the turn and vanishes there.
    let ratio = half2 / half1;
    assert!(
        (ratio / (d2 / d1).sqrt() - 1.0).abs() < 0.02,
        "ratio {ratio}"
    );
    let merge = d1 - half1 * half1 * (d2 - d1) / (half2 * half2 - half1 * half1);
    assert!(
        merge.abs() < 0.05 * d1,
        "the points merge {merge:e} from the turn"
    );
    // The midpoints tend to the turn's Omega.
    let mid0 = mid1 - d1 * (mid2 - mid1) / (d2 - d1);
    assert!(
        (mid0 - w_turn).abs() < 0.05,
        "midpoints tend to {mid0}, turn at {w_turn}"
    );
}

/// The period-2 PD curves of the load chart end at a corner: where the period-2 orbit's
/// test function has a kink (a contact appears or vanishes: the orbits on its two sides
/// have different numbers of switching instants), the two PD points pd-3 and pd-4
/// of a one-parameter run merge, and the chart follows the curve across it (one curve through
/// both, with a `corner` that is also a `turning` point, not two curves that stop). A corner,
/// not a smooth turn: the distance between the two points of `branches` closes linearly in
/// the load towards it (at a smooth turning point it would close like a square root). On the
/// same chart, the 1:4 resonance of an NS curve is where `branches` finds an NS point with the
/// angle pi / 2.
#[test]
fn the_period_two_pd_points_merge_at_a_corner_of_their_curve() {
    let tmp = tempfile::tempdir().unwrap();
    let model = bearing_file(tmp.path(), "load", 8.0);
    let window = ["--omega-min", "780", "--omega-max", "1000"];
    let mut args = vec![
        "--model",
        model.to_str().unwrap(),
        "--param",
        "/load",
        "--param-min",
        "7.5",
        "--param-max",
        "8.5",
        "--at",
        "7.8,7.9",
    ];
    args.extend_from_slice(&window);
    let c = chart_of(&tmp.path().join("chart"), &args);
    let pd2: Vec<&serde_json::Value> = c["curves"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|k| k["kind"] == "pd" && k["period"] == 2)
        .collect();
    assert_eq!(pd2.len(), 1, "one period-2 PD curve");
    let curve = pd2[0];
    assert_eq!(curve["through"], serde_json::json!(["pd-3", "pd-4"]));
    for end in curve["ends"].as_array().unwrap() {
        assert!(!end.as_str().unwrap().contains("failed"), "{end}");
    }
    let on_curve = |kind: &str| -> Vec<&serde_json::Value> {
        codim2(&c, kind)
            .into_iter()
            .filter(|p| p["curve"] == curve["id"])
            .collect()
    };
    let (corner, turning) = (on_curve("corner"), on_curve("turning"));
    assert_eq!(
        (corner.len(), turning.len()),
        (1, 1),
        "{corner:?} {turning:?}"
    );
    let p_corner = corner[0]["parameter"].as_f64().unwrap();
    assert_eq!(turning[0]["parameter"].as_f64().unwrap(), p_corner);
    assert!((8.12..8.14).contains(&p_corner), "corner at {p_corner}");
    let mu = &corner[0]["multipliers"][0];
    assert!((mu["re"].as_f64().unwrap() + 1.0).abs() < 1e-6, "{mu}");
    // A grazing: the orbit's contact instants differ in number on the two sides.
    let sw = &corner[0]["switching_instants"];
    assert!(
        sw[0].as_u64().unwrap() > 0 && sw[1].as_u64().unwrap() > 0,
        "{sw}"
    );
    assert_ne!(sw[0], sw[1], "the corner's switching instants {sw}");
    // One-parameter runs below the corner: both PD points on the curve.
    let mut widths = Vec::new();
    for load in [7.8, 7.9] {
        let d = diagram_of(
            tmp.path(),
            &format!("load-{load}"),
            &bearing_with("load", load),
            &window,
        );
        let pd: Vec<f64> = d["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["kind"] == "pd" && s["branch"].as_str().unwrap().starts_with("p2"))
            .map(|s| s["omega"].as_f64().unwrap())
            .collect();
        assert_eq!(pd.len(), 2, "load {load}: {pd:?}");
        let at: Vec<f64> = curve["at"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| (p["parameter"].as_f64().unwrap() - load).abs() < 1e-9)
            .map(|p| p["omega"].as_f64().unwrap())
            .collect();
        for w in &pd {
            assert!(
                at.iter().any(|x| (x - w).abs() < 1e-4),
                "load {load}: PD at {w} not on the curve {at:?}"
            );
        }
        widths.push((pd[0] - pd[1]).abs());
    }
    // Extrapolated to zero width: linearly, at the corner; like a square root, far from it.
    let linear = 7.9 + widths[1] * 0.1 / (widths[0] - widths[1]);
    let (s0, s1) = (widths[0].powi(2), widths[1].powi(2));
    let square_root = 7.9 + s1 * 0.1 / (s0 - s1);
    assert!(
        (linear - p_corner).abs() < 0.01,
        "linear closing at {linear}, corner at {p_corner}"
    );
    assert!(
        (square_root - p_corner).abs() > 0.05,
        "square-root closing at {square_root}, corner at {p_corner}"
    );
    // The same chart's 1:4 resonance on an NS curve: its pair at +-i, and `branches` at its
    // load finds an NS point there with the angle pi / 2.
    let r14 = *codim2(&c, "resonance-1:4")
        .first()
        .expect("a 1:4 resonance");
    assert_eq!(r14["located"], true);
    for (m, im) in r14["multipliers"]
        .as_array()
        .unwrap()
        .iter()
        .zip([1.0, -1.0])
    {
        assert!(m["re"].as_f64().unwrap().abs() < 1e-8, "{m}");
        assert!((m["im"].as_f64().unwrap() - im).abs() < 1e-8, "{m}");
    }
    let (load, w) = (
        r14["parameter"].as_f64().unwrap(),
        r14["omega"].as_f64().unwrap(),
    );
    let d = diagram_of(
        tmp.path(),
        "resonance",
        &bearing_with("load", load),
        &["--omega-min", "780", "--omega-max", "1010"],
    );
    let a = ns_angle_at(&d, w).unwrap_or_else(|| panic!("no NS point at {w} for load {load}"));
    assert!((a - std::f64::consts::FRAC_PI_2).abs() < 1e-6, "angle {a}");
}

/// A fold-flip point where the answer is known: a forced Duffing oscillator `x` beside an
/// unforced damped Mathieu oscillator `y` (uncoupled). The period-doubling points are the
/// tongue edges of `y`'s rest position, independent of the forcing `F`; the folds are `x`'s.
/// The chart in `F` locates two fold-flips on the upper fold's curve, exactly where that fold
/// crosses the tongue edges that `branches` locates at `F = 0.1`, with the multipliers `+1`
/// and `-1`; and `branches` at a fold-flip's `F` finds its fold and a PD point there together.
#[test]
fn fold_flips_lie_where_the_fold_curve_crosses_the_period_doubling_points() {
    let tmp = tempfile::tempdir().unwrap();
    let model = |force: f64| {
        serde_json::json!({
            "schema": "hbcont.model", "schema_version": 1,
            "dofs": ["x", "y"],
            "mass": { "diagonal": [1.0, 1.0] },
            "damping": { "diagonal": [0.05, 0.01] },
            "stiffness": { "diagonal": [1.0, 0.0] },
            "excitation": { "harmonics": [ { "k": 1, "cos": { "x": force } } ] },
            "elements": [
                { "type": "cubic_spring", "direction": { "x": 1.0 }, "stiffness": 0.5 },
                { "type": "linear_spring", "direction": { "y": 1.0 }, "stiffness": 0.5256,
                  "modulation": [ { "k": 1, "cos": 0.2 } ] }
            ],
            "omega": { "min": 0.5, "max": 2.0 }
        })
    };
    let specials = |force: f64, kind: &str| -> Vec<f64> {
        diagram_of(
            tmp.path(),
            &format!("f-{force}"),
            &model(force),
            &["--max-period", "1"],
        )["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["kind"] == kind)
            .map(|s| s["omega"].as_f64().unwrap())
            .collect()
    };
    let edges = specials(0.1, "pd");
    assert_eq!(edges.len(), 2, "{edges:?}");
    let c = forcing_chart(tmp.path(), &model(0.1), "0.05", "0.2");
    let flips = codim2(&c, "fold-flip");
    assert_eq!(flips.len(), 2, "{flips:?}");
    for (flip, edge) in flips.iter().zip(&edges) {
        assert_eq!(flip["located"], true);
        let w = flip["omega"].as_f64().unwrap();
        assert!(
            (w - edge).abs() < 1e-7,
            "fold-flip at {w}, tongue edge at {edge}"
        );
        let mu = flip["multipliers"].as_array().unwrap();
        let re = |i: usize| mu[i]["re"].as_f64().unwrap();
        assert!(
            (re(0) - 1.0).abs() < 1e-6 && (re(1) + 1.0).abs() < 1e-9,
            "{mu:?}"
        );
    }
    // The PD curves are the tongue edges at every F.
    for k in c["curves"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|k| k["kind"] == "pd")
    {
        for p in k["points"].as_array().unwrap() {
            let w = p["omega"].as_f64().unwrap();
            assert!(
                edges.iter().any(|e| (w - e).abs() < 1e-7),
                "PD curve at {w}"
            );
        }
    }
    // A one-parameter run at the first fold-flip's forcing: a fold on the PD point.
    let f = flips[0]["parameter"].as_f64().unwrap();
    let (folds, pds) = (specials(f, "fold"), specials(f, "pd"));
    assert!(
        folds.iter().any(|x| (x - edges[0]).abs() < 1e-4),
        "folds {folds:?} at F = {f}, tongue edge {}",
        edges[0]
    );
    assert!(pds.iter().any(|x| (x - edges[0]).abs() < 1e-7), "{pds:?}");
}

/// Strong resonances on the NS curves of a self-excited rotor (cross-coupled stiffness,
/// cubic springs) forced at Omega, charted in the forcing: the 1:3 and 1:4 points are where
/// `branches` finds NS points with the angles 2 pi / 3 and pi / 2, and an NS curve ends at a
/// 1:1 resonance (its pair at +1, where it becomes real) lying on a fold curve of the same
/// chart: the double multiplier +1 of such a point is a fold of the orbits.
#[test]
fn ns_curves_have_their_strong_resonances_where_one_parameter_runs_find_them() {
    let tmp = tempfile::tempdir().unwrap();
    let model = |force: f64| {
        serde_json::json!({
            "schema": "hbcont.model", "schema_version": 1,
            "dofs": ["x", "y"],
            "mass": { "diagonal": [1.0, 1.0] },
            "damping": { "diagonal": [0.05, 0.05] },
            "stiffness": { "dense": [[1.0, 0.1], [-0.1, 1.0]] },
            "excitation": { "harmonics": [ { "k": 1, "cos": { "x": force } } ] },
            "elements": [
                { "type": "cubic_spring", "direction": { "x": 1.0 }, "stiffness": 1.0 },
                { "type": "cubic_spring", "direction": { "y": 1.0 }, "stiffness": 1.0 }
            ],
            "omega": { "min": 0.5, "max": 2.5 }
        })
    };
    let c = forcing_chart(tmp.path(), &model(0.3), "0.01", "1.0");
    let curves = c["curves"].as_array().unwrap();
    // Those of the NS curve through ns-1 inside the Omega window (which a one-parameter run
    // from the window's start reaches; the other NS curve's 1:3 lies on orbits it does not).
    let first = curves
        .iter()
        .find(|k| k["kind"] == "ns" && k["through"][0] == "ns-1")
        .expect("the NS curve through ns-1");
    let mut seen = 0;
    for (order, angle) in [
        (3, std::f64::consts::TAU / 3.0),
        (4, std::f64::consts::FRAC_PI_2),
    ] {
        for r in codim2(&c, &format!("resonance-1:{order}")) {
            let (f, w) = (
                r["parameter"].as_f64().unwrap(),
                r["omega"].as_f64().unwrap(),
            );
            if r["curve"] != first["id"] || !(0.5..2.5).contains(&w) {
                continue;
            }
            seen += 1;
            assert_eq!(r["located"], true);
            let d = diagram_of(
                tmp.path(),
                &format!("r{seen}"),
                &model(f),
                &["--max-period", "1"],
            );
            let a = ns_angle_at(&d, w)
                .unwrap_or_else(|| panic!("1:{order}: no NS point at {w} for F = {f}"));
            assert!((a - angle).abs() < 1e-6, "1:{order}: angle {a}");
        }
    }
    assert_eq!(seen, 4, "two 1:3 and two 1:4 resonances inside the window");
    let ns_ids: Vec<&serde_json::Value> = curves
        .iter()
        .filter(|k| k["kind"] == "ns")
        .map(|k| &k["id"])
        .collect();
    let all_ones = codim2(&c, "resonance-1:1");
    let (ones, on_folds): (Vec<&serde_json::Value>, Vec<&serde_json::Value>) =
        all_ones.iter().partition(|r| ns_ids.contains(&&r["curve"]));
    assert_eq!(ones.len(), 1, "{ones:?}");
    let one = ones[0];
    let ends: Vec<&str> = curves
        .iter()
        .filter(|k| k["id"] == one["curve"])
        .flat_map(|k| k["ends"].as_array().unwrap().iter())
        .map(|e| e.as_str().unwrap())
        .collect();
    assert!(
        ends.iter().any(|e| e.starts_with("a 1:1 resonance")),
        "{ends:?}"
    );
    for m in one["multipliers"].as_array().unwrap() {
        let (re, im) = (m["re"].as_f64().unwrap(), m["im"].as_f64().unwrap());
        assert!((re - 1.0).abs() < 1e-3 && im.abs() < 0.05, "{m}");
    }
    // The NS curve's end (where its steps stopped) lies on a fold curve: the fold curves'
    // Omega at its forcing, interpolated between points.
    let ns = curves.iter().find(|k| k["id"] == one["curve"]).unwrap();
    let pts = ns["points"].as_array().unwrap();
    let ends = [&pts[0], &pts[pts.len() - 1]];
    let at = |q: &serde_json::Value| {
        (
            q["parameter"].as_f64().unwrap(),
            q["omega"].as_f64().unwrap(),
        )
    };
    let (f, w) = ends
        .iter()
        .map(|q| at(q))
        .min_by(|a, b| {
            let d = |x: &(f64, f64)| (x.0 - at(one).0).hypot(x.1 - at(one).1);
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    let off = curves
        .iter()
        .filter(|k| k["kind"] == "fold")
        .map(|k| off_curve(k, f, w))
        .fold(f64::INFINITY, f64::min);
    assert!(
        off < 1e-3,
        "the 1:1 point is {off} from the nearest fold curve"
    );
    // The fold curve locates it, where a second multiplier crosses +1: next to the NS
    // curve's end, with a double +1.
    let twin = on_folds
        .iter()
        .find(|r| {
            (r["parameter"].as_f64().unwrap() - f).abs() < 1e-4
                && (r["omega"].as_f64().unwrap() - w).abs() < 1e-4
        })
        .unwrap_or_else(|| panic!("no 1:1 on a fold curve next to ({f}, {w}): {on_folds:?}"));
    assert_eq!(twin["located"], true);
    // The NS curve's end takes that point.
    assert_eq!(one["located"], true);
    assert_eq!(
        (&one["omega"], &one["parameter"]),
        (&twin["omega"], &twin["parameter"])
    );
    for m in twin["multipliers"].as_array().unwrap() {
        let (re, im) = (m["re"].as_f64().unwrap(), m["im"].as_f64().unwrap());
        assert!((re - 1.0).abs() < 1e-5 && im.abs() < 1e-5, "{m}");
    }
}
