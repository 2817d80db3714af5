//! Diagrams end to end on hard cases: the period-1 branch covering the range, chaotic windows,
//! gaps, zones against the branches, Lyapunov exponents with error bars, the event-driven AFT,
//! unexplained stability changes.

mod common;

use common::*;

/// Two bearings that once gave a wrong diagram with exit 0. On the first the period-1 branch
/// from 200 rad/s turns back at a fold and leaves at 200 again: the rest of the range comes from
/// the orbit followed down from 1500 (`p1-b`). On the second the period-2 branch born at pd-1
/// returned to period 1 at pd-2 without being matched to it, and pd-2 was switched again: the
/// same branch written twice.
#[test]
fn period_one_covers_the_range_and_no_branch_is_written_twice() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (
            "turns-back",
            r#"{"balls": 15, "clearance": 6.051858873282428e-05, "contact_stiffness": 21327202594.76637, "mass": 0.21199367391179508, "load": 2.8984699625433277, "damping": 90.4714197894548}"#,
        ),
        (
            "returns",
            r#"{"balls": 12, "clearance": 2.1530242967911607e-05, "contact_stiffness": 13588916803.529594, "mass": 1.878289797324389, "load": 4.1004791540083465, "damping": 802.9393270008588}"#,
        ),
    ];
    for (name, text) in cases {
        let c = config(tmp.path(), &format!("{name}.json"), text);
        let out = tmp.path().join(name);
        let o = xtask(&[
            "branches",
            "--model",
            c.to_str().unwrap(),
            "--omega-min",
            "200",
            "--omega-max",
            "1500",
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let d: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("diagram.json")).unwrap()).unwrap();
        assert_eq!(d["complete"], true, "{name}: {}", d["problems"]);
        let ids: Vec<&str> = d["branches"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b["id"].as_str().unwrap())
            .collect();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for b in d["branches"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|b| b["period"] == 1)
        {
            let f: serde_json::Value = serde_json::from_slice(
                &std::fs::read(out.join(b["file"].as_str().unwrap())).unwrap(),
            )
            .unwrap();
            for p in f["points"].as_array().unwrap() {
                let w = p["parameter"].as_f64().unwrap();
                (lo, hi) = (lo.min(w), hi.max(w));
            }
        }
        assert!(
            lo <= 200.0 && hi >= 1500.0,
            "{name}: period 1 covers {lo}..{hi}"
        );
        let pd1: Vec<&serde_json::Value> = d["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["kind"] == "pd" && s["branch"] == "p1")
            .collect();
        if name == "turns-back" {
            assert!(ids.contains(&"p1-b"), "{ids:?}");
        } else {
            // pd-1 and pd-2 joined by one period-2 branch, born at the first, ending at the second.
            assert_eq!(pd1.len(), 2);
            assert_eq!(ids, ["p1", "p2-a"]);
            assert!(pd1.iter().all(|s| s["child"] == "p2-a"));
        }
    }
}

/// `--zones`: inside the danger zones the time domain is sampled, and every chaotic window's
/// edges are bisected to `--zone-resolution`: each bracket is at most that wide, its inner end
/// a chaotic sample, its outer end a sample of another class or the zone's edge (where an HB
/// orbit is stable just outside). The peaks plot shades the danger zones and the windows.
#[test]
fn chaotic_windows_are_located_to_the_resolution() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = xtask(&[
        "branches",
        "--zones",
        "--zone-samples",
        "3",
        "--zone-resolution",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("diagram.json")).unwrap()).unwrap();
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let mut windows = 0;
    for z in d["zones"].as_array().unwrap() {
        let (from, to) = (num(&z["from"]), num(&z["to"]));
        let samples = z["samples"].as_array().unwrap();
        let class = |w: f64| -> Option<&str> {
            samples
                .iter()
                .find(|s| num(&s["omega"]) == w)
                .map(|s| s["motion"].as_str().unwrap())
        };
        for w in z["windows"].as_array().unwrap() {
            windows += 1;
            assert_eq!(w["motion"], "chaotic");
            let (a, b) = (&w["from"], &w["to"]);
            for (outer, inner) in [(num(&a[0]), num(&a[1])), (num(&b[1]), num(&b[0]))] {
                assert!((outer - inner).abs() <= 2.0, "bracket {outer} {inner}");
                assert!(from <= outer.min(inner) && outer.max(inner) <= to);
                assert_eq!(class(inner), Some("chaotic"), "{inner} in {w}");
                assert!(
                    outer == from || outer == to || class(outer).is_some_and(|c| c != "chaotic"),
                    "{outer}: {:?} in {w}",
                    class(outer)
                );
            }
            assert!(num(&a[1]) <= num(&b[0]), "{w}");
        }
        assert!(
            samples
                .windows(2)
                .all(|p| num(&p[0]["omega"]) < num(&p[1]["omega"])),
            "samples by speed"
        );
    }
    // The study's chaos after fold-1, between pd-3 and pd-4 and after ns-3.
    assert!(windows >= 3, "{}", d["zones"]);
    let svg = std::fs::read_to_string(out.join("peaks.svg")).unwrap();
    assert!(svg.contains("danger zone") && svg.contains("chaotic in the time domain"));
}

/// Where no period-1 orbit exists across the range the run says so: an undamped linear
/// oscillator (k = m = 1) has amplitude 1/(1 - Omega^2), infinite at Omega = 1, so the branches
/// from both ends approach 1 and cannot meet. The files are written with `complete: false` and
/// the gap around 1, and the exit is non-zero. Its multipliers stay on the unit circle
/// (`exp(+-i 2 pi / Omega)`), so the NS test function's sign is rounding there: no NS point.
#[test]
fn a_period_one_gap_is_written_and_exits_non_zero() {
    let tmp = tempfile::tempdir().unwrap();
    let c = config(
        tmp.path(),
        "undamped.json",
        r#"{
  "schema": "hbcont.model", "schema_version": 1,
  "name": "undamped linear oscillator",
  "dofs": ["x"],
  "mass": { "diagonal": [1.0] },
  "damping": { "diagonal": [0.0] },
  "stiffness": { "diagonal": [1.0] },
  "excitation": { "harmonics": [ { "k": 1, "cos": { "x": 1.0 } } ] },
  "omega": { "min": 0.7, "max": 1.3 }
}"#,
    );
    let out = tmp.path().join("out");
    let o = xtask(&[
        "branches",
        "--model",
        c.to_str().unwrap(),
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success(), "a gap must not exit 0");
    let err = stderr(&o);
    assert!(
        err.contains("the period-1 branch does not cover the range"),
        "{err}"
    );
    let d: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("diagram.json")).unwrap()).unwrap();
    assert_eq!(d["complete"], false);
    let gaps: Vec<&serde_json::Value> = d["problems"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| p.get("gap"))
        .collect();
    assert_eq!(gaps.len(), 1, "{}", d["problems"]);
    let (lo, hi) = (gaps[0][0].as_f64().unwrap(), gaps[0][1].as_f64().unwrap());
    assert!(lo < 1.0 && 1.0 < hi && hi - lo < 0.01, "gap {lo}..{hi}");
    assert_eq!(
        d["special_points"].as_array().unwrap().len(),
        0,
        "{}",
        d["special_points"]
    );
    // The branch files are there too and the two pieces come from both ends.
    for id in ["p1", "p1-b"] {
        assert!(out.join(format!("{id}.json")).exists(), "{id}");
    }
}

/// The Lyapunov exponent comes with its error and samples until the error meets its target.
/// At 750 rad/s the stable period-2 orbit's multipliers all have one modulus, so its exponent
/// is exactly -c/(2m) = -166.67 1/s (the pair sums to -c/m over the period); the old fixed
/// 100 periods gave -160.5 with no error bar.
#[test]
fn lyapunov_exponent_with_its_error_bar() {
    let o = xtask(&["simulate", "--omega", "750", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (l, e) = (
        v["lyapunov"].as_f64().unwrap(),
        v["lyapunov_error"].as_f64().unwrap(),
    );
    let exact = -200.0 / (2.0 * 0.6);
    assert_eq!(v["lyapunov_target_met"], true);
    assert!(e <= v["lyapunov_target"].as_f64().unwrap());
    assert!((l - exact).abs() <= 3.0 * e, "{l} +- {e} vs {exact}");
    assert!(v["sampled_periods"].as_u64().unwrap() > 100);
    // Beside it, the exact exponent from the monodromy of the settled orbit.
    let m = v["lyapunov_monodromy"].as_f64().unwrap();
    assert!((m / exact - 1.0).abs() < 1e-6, "{m} vs {exact}");
    // A cap below what the target needs is said.
    let o = xtask(&[
        "simulate",
        "--omega",
        "750",
        "--json",
        "--max-periods",
        "100",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["lyapunov_target_met"], false);
    assert_eq!(v["sampled_periods"], 100);
    // Inside the window of period 4 and 8 (820 rad/s): chaotic, the exponent positive beyond
    // three times its error, the points not repeating.
    let o = xtask(&[
        "simulate",
        "--omega",
        "820",
        "--json",
        "--max-periods",
        "2000",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (l, e) = (
        v["lyapunov"].as_f64().unwrap(),
        v["lyapunov_error"].as_f64().unwrap(),
    );
    assert_eq!(v["motion"], "chaotic");
    assert!(l > 3.0 * e && v["distinct_points"] == 64, "{l} +- {e}");
    let o = xtask(&["simulate", "--omega", "750", "--lyapunov-error", "0"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("invalid --lyapunov-error 0: must be a finite number > 0"));
}

/// A transient too short to reach the attractor is extended until two windows of Poincare
/// points agree: from 1 period at 500 rad/s the motion would be classed quasi-periodic (still
/// decaying onto the orbit); extended, it is the stable period-1 orbit of the HB branch, and
/// `transient_periods` says how long it took.
#[test]
fn the_transient_is_extended_until_settled() {
    let run = |extra: &[&str]| {
        let mut args = vec!["simulate", "--omega", "500", "--transient", "1", "--json"];
        args.extend_from_slice(extra);
        let o = xtask(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let v = run(&[]);
    assert_eq!(v["settled"], true);
    assert_eq!(v["motion"], "period-1");
    let used = v["transient_periods"].as_u64().unwrap();
    assert!(used > 1 && (used - 1) % 32 == 0, "{used}");
    let capped = run(&["--max-transient", "1"]);
    assert_eq!(
        (
            capped["settled"].clone(),
            capped["transient_periods"].clone()
        ),
        (false.into(), 1.into())
    );
    assert_ne!(
        capped["motion"], "period-1",
        "the unsettled run shows why the test is needed"
    );
}

/// The classes of `simulate` where the motion is slow to reveal itself on the bearing.
/// * 696.5 rad/s, 1 rad/s below pd-1: the period-1 orbit is stable with a multiplier -0.988
///   (the balance's Floquet), so its points alternate for thousands of periods; every second
///   one repeats long before consecutive ones do, yet the orbit is period 1.
/// * 500 rad/s over 2000 periods: the Poincare points of the settled orbit stay within 1e-9
///   of their scale (the times summed step by step drifted them by 3e-10 per period).
/// * 914.375 rad/s, weak chaos: the exponent is positive beyond three errors while windows
///   of 32 points do not agree yet; it is chaotic, not unsettled.
#[test]
fn slow_motions_are_classified_by_their_limit() {
    let run = |args: &[&str]| -> serde_json::Value {
        let o = xtask(args);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let hb = run(&["solve", "--omega", "696.5", "--json"]);
    let mu = &hb["multipliers"][0];
    assert!(hb["stable"] == true && num(&mu["im"]) == 0.0, "{hb}");
    assert!((-0.995..-0.98).contains(&num(&mu["re"])), "{mu}");
    let near_pd = run(&["simulate", "--omega", "696.5", "--json"]);
    assert_eq!(
        (near_pd["motion"].clone(), near_pd["settled"].clone()),
        ("period-1".into(), true.into())
    );
    let long = run(&[
        "simulate",
        "--omega",
        "500",
        "--periods",
        "2000",
        "--max-periods",
        "2000",
        "--json",
    ]);
    assert_eq!(long["motion"], "period-1");
    let points: Vec<Vec<f64>> = long["poincare"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            vec![
                num(&p["q"]["x"]),
                num(&p["q"]["y"]),
                num(&p["qd"]["x"]),
                num(&p["qd"]["y"]),
            ]
        })
        .collect();
    assert_eq!(points.len(), 2000);
    let scale = points.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs()));
    let drift = points
        .iter()
        .flat_map(|p| p.iter().zip(&points[0]).map(|(a, b)| (a - b).abs()))
        .fold(0.0_f64, f64::max);
    assert!(drift <= 1e-9 * scale, "drift {drift:e} of {scale:e}");
    let weak = run(&[
        "simulate",
        "--omega",
        "914.375",
        "--steps-per-period",
        "128",
        "--max-periods",
        "2000",
        "--json",
    ]);
    assert_eq!(weak["motion"], "chaotic", "{weak}");
    assert!(num(&weak["lyapunov"]) > 3.0 * num(&weak["lyapunov_error"]));
}

/// The zones cover the range without gap or overlap; each edge is a special point of a branch
/// whose stability changes there, or a range end, or (where the stability flag changes between
/// two points with no special point between them: multipliers within round-off of the unit
/// circle next to p2-a's birth, where pd-1 and fold-1 lie 1.5e-3 rad/s apart) within 1e-2 rad/s
/// of one; every point of a branch listed stable in a
/// zone is stable inside it, and no other branch has a stable point inside a danger zone. The
/// default bearing's danger zones are the published ones: from fold-1 to ns-2, pd-3 to pd-4,
/// ns-3 to ns-4.
#[test]
fn zones_cover_the_range_and_agree_with_the_branches() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = xtask(&["branches", "--no-plots", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(out.join(f)).unwrap()).unwrap()
    };
    let d = read("diagram.json");
    let zones = d["zones"].as_array().unwrap();
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    assert_eq!(num(&zones[0]["from"]), 480.0);
    assert_eq!(num(&zones[zones.len() - 1]["to"]), 1000.0);
    for w in zones.windows(2) {
        assert_eq!(num(&w[0]["to"]), num(&w[1]["from"]));
    }
    let specials: Vec<f64> = d["special_points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| num(&s["parameter"]))
        .collect();
    for z in zones {
        for e in [num(&z["from"]), num(&z["to"])] {
            assert!(
                e == 480.0 || e == 1000.0 || specials.iter().any(|s| (s - e).abs() < 1e-2),
                "edge {e} is not a special point"
            );
        }
    }
    // A branch that folds back passes a zone on several sheets: listed stable means stable on
    // one of them.
    for b in d["branches"].as_array().unwrap() {
        let id = b["id"].as_str().unwrap();
        let pts = read(b["file"].as_str().unwrap());
        for z in zones {
            let (from, to) = (num(&z["from"]), num(&z["to"]));
            let inside: Vec<bool> = pts["points"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|p| from < num(&p["parameter"]) && num(&p["parameter"]) < to)
                .map(|p| p["stable"].as_bool().unwrap())
                .collect();
            let listed = z["stable"]
                .as_array()
                .unwrap()
                .iter()
                .any(|s| s["branch"] == id);
            if !inside.is_empty() {
                assert_eq!(inside.iter().any(|s| *s), listed, "{id} in {from} .. {to}");
            }
        }
    }
    let danger: Vec<(f64, f64)> = zones
        .iter()
        .filter(|z| z["stable"].as_array().unwrap().is_empty())
        .map(|z| (num(&z["from"]), num(&z["to"])))
        .collect();
    let at = |id: &str| {
        num(&d["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == id)
            .unwrap()["parameter"])
    };
    assert_eq!(
        danger,
        [
            (at("pd-1"), at("ns-2")),
            (at("pd-3"), at("pd-4")),
            (at("ns-3"), at("ns-4"))
        ]
    );
}

/// A continuation parameter that cannot vary continuously (the ball count) is refused with the
/// model's own reason, not as a corrector that does not converge; a reversed range is refused.
#[test]
fn a_parameter_that_cannot_vary_says_why() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let r = xtask(&[
        "branches",
        "--param",
        "/balls",
        "--param-min",
        "9",
        "--param-max",
        "10",
        "--omega",
        "500",
        "--out",
        o,
    ]);
    assert!(!r.status.success());
    let e = stderr(&r);
    assert!(
        e.contains("--param /balls: the model is invalid at 9.0000")
            && e.contains("must be an integer from 1 to 1000"),
        "{e}"
    );
    let r = xtask(&[
        "branches",
        "--param",
        "/load",
        "--param-min",
        "7",
        "--param-max",
        "5",
        "--omega",
        "500",
        "--out",
        o,
    ]);
    assert!(
        stderr(&r).contains("--param-min 7 must be less than --param-max 5"),
        "{}",
        stderr(&r)
    );
    assert!(!out.exists());
}

/// The converged preset's event-driven AFT (the default, and `--aft events`): the point says
/// so, its coefficients are closer to the sampled AFT at 16 times the preset's samples than
/// `--aft sampled`'s at the preset's samples (the event-driven AFT is exact between contact
/// instants, the sampled one converges as N^-5/2 towards it), and an unknown AFT is refused
/// with the allowed values.
#[test]
fn solve_with_the_event_driven_aft() {
    let coefficients = |extra: &[&str]| -> (serde_json::Value, Vec<f64>) {
        let mut args = vec!["solve", "--omega", "500", "--json"];
        args.extend_from_slice(extra);
        let o = xtask(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let mut c = Vec::new();
        for d in ["x", "y"] {
            let s = &v["dofs"][d];
            c.push(s["mean"].as_f64().unwrap());
            for k in ["cos", "sin"] {
                c.extend(s[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()));
            }
        }
        (v, c)
    };
    let (ev, events) = coefficients(&["--aft", "events"]);
    assert_eq!(ev["aft"], "events");
    assert_eq!(ev["harmonics"], 16);
    let (dv, default) = coefficients(&[]);
    assert_eq!(dv["aft"], "events");
    assert_eq!(default, events);
    let (sv, preset) = coefficients(&["--aft", "sampled"]);
    assert_eq!(sv["aft"], "sampled");
    let (_, fine) = coefficients(&["--aft", "sampled", "--samples", "16384"]);
    let size = fine.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let gap = |a: &[f64]| {
        a.iter()
            .zip(&fine)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
            / size
    };
    let (ge, gs) = (gap(&events), gap(&preset));
    // Measured: 6.7e-12 against 1.3e-9 (the reference's own error is about 5e-11).
    assert!(
        ge < 1e-10 && gs > 10.0 * ge,
        "events {ge:.2e}, preset {gs:.2e}"
    );
    let bad = xtask(&["solve", "--omega", "500", "--aft", "fft"]);
    assert!(!bad.status.success());
    let msg = stderr(&bad);
    assert!(
        msg.contains("aft") && msg.contains("`sampled` or `events`"),
        "{msg}"
    );
}

/// A count of multipliers outside the unit circle that changes next to a multiplier on the
/// circle is no unexplained change: with the event-driven AFT the period-2 branch starts at
/// pd-1 with its leading multiplier +1 (the parent's -1, squared), 0.9999983 at its first
/// point and outside the circle beyond it; the diagram has no note about it.
#[test]
fn a_switched_branch_s_first_multiplier_on_the_circle_is_explained() {
    let dir = std::env::temp_dir().join(format!("hbcont-note-{}", std::process::id()));
    let o = xtask(&[
        "branches",
        "--aft",
        "events",
        "--no-plots",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join(f)).unwrap()).unwrap()
    };
    let d = read("diagram.json");
    assert_eq!(d["settings"]["aft"], "events");
    assert_eq!(d["notes"].as_array().unwrap().len(), 0, "{}", d["notes"]);
    let b = read("p2-a.json");
    let leading = |i: usize| -> f64 {
        let m = &b["points"][i]["multipliers"][0];
        m["re"].as_f64().unwrap().hypot(m["im"].as_f64().unwrap())
    };
    assert!((leading(0) - 1.0).abs() < 1e-5, "{}", leading(0));
    assert!(leading(2) > 1.0 + 1e-5, "{}", leading(2));
    std::fs::remove_dir_all(&dir).ok();
}

/// A step the multipliers' step control cannot resolve is named in the notes: on the undamped
/// Mathieu-Duffing oscillator's period-2 branch p2-a the pair of multipliers comes within 2e-5
/// of -1 near Omega = 1.6144 and turns back (a tangency of the PD test function, or a tongue
/// narrower than 12 halvings of the step resolve); the note names the step, no wider than 1e-4,
/// and its ends' multipliers lie within 1e-4 of -1.
#[test]
fn an_unresolved_step_is_noted() {
    let tmp = tempfile::tempdir().unwrap();
    let model: serde_json::Value = serde_json::from_str(
        r#"{ "schema": "hbcont.model", "schema_version": 1, "dofs": ["x"],
  "mass": { "dense": [[1.0]] }, "damping": { "dense": [[0.0]] },
  "stiffness": { "dense": [[0.0]] },
  "elements": [
    { "type": "linear_spring", "direction": { "x": 1.0 }, "stiffness": 1.0,
      "modulation": [ { "k": 1, "cos": 0.4 } ] },
    { "type": "cubic_spring", "direction": { "x": 1.0 }, "stiffness": 0.1 } ],
  "omega": { "min": 0.45, "max": 2.6 } }"#,
    )
    .unwrap();
    let d = common::chart::diagram_of(tmp.path(), "mathieu", &model, &[]);
    let notes: Vec<&str> = d["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    let note = notes
        .iter()
        .find(|n| n.starts_with("p2-a: 1 step(s) where a special point may hide"))
        .unwrap_or_else(|| panic!("{notes:?}"));
    assert!(note.contains("after 12 halvings"), "{note}");
    let between: Vec<f64> = note
        .split("parameter = ")
        .nth(1)
        .unwrap()
        .split(": ")
        .next()
        .unwrap()
        .split(" and ")
        .map(|v| v.parse().unwrap())
        .collect();
    assert!((between[1] - between[0]).abs() < 1e-4, "{between:?}");
    let b = common::chart::read(&tmp.path().join("b-mathieu").join("p2-a.json"));
    for w in between {
        let p = b["points"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["omega"].as_f64().unwrap() == w)
            .expect("a branch point at the noted parameter");
        let m = &p["multipliers"][0];
        let mu = (m["re"].as_f64().unwrap() + 1.0).hypot(m["im"].as_f64().unwrap());
        assert!(mu < 1e-4, "|mu + 1| = {mu} at {w}");
    }
}
