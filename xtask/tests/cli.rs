//! The command line end to end: outputs, bad input (clear error, non-zero exit, no partial
//! files), byte-identical reruns, schema validity.

mod common;

use std::path::Path;

use common::*;

#[test]
fn solve_json_is_one_point_object() {
    let o = xtask(&["solve", "--omega", "500", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is exactly one JSON object");
    assert_eq!(v["period"], 1);
    assert_eq!(v["harmonics"], 16);
    assert_eq!(v["samples"], 1024);
    assert_eq!(v["stable"], true);
    assert_eq!(v["multipliers"].as_array().unwrap().len(), 4);
    assert_eq!(
        v["schema_version"].as_u64(),
        None,
        "a point object carries no schema header"
    );
    let mean = v["dofs"]["x"]["mean"].as_f64().unwrap();
    assert_eq!(v["parameter"], v["omega"]);
    let (peak, amp) = (
        v["peak"]["x"].as_f64().unwrap(),
        v["amplitude"]["x"].as_f64().unwrap(),
    );
    assert!(
        peak > mean && amp > 0.0 && peak - 2.0 * amp < mean,
        "peak {peak}, amplitude {amp}, mean {mean}"
    );
    assert!((mean / 2.1025072313e-5 - 1.0).abs() < 1e-6, "{mean}");
    assert!(v["floquet"]["method_difference"].as_f64().unwrap() < 1e-3);
    assert!(
        v["error_estimate"]["first_harmonic_relative"]
            .as_f64()
            .unwrap()
            < 1e-6
    );
    // The cage-period option adds the literature's multipliers.
    let o = xtask(&[
        "solve",
        "--omega",
        "500",
        "--json",
        "--cage-multipliers",
        "--preset",
        "paper",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["floquet"]["method"], "hsu");
    let m = v["multipliers"][0]["re"]
        .as_f64()
        .unwrap()
        .hypot(v["multipliers"][0]["im"].as_f64().unwrap());
    let mc = v["multipliers_cage"][0]["re"]
        .as_f64()
        .unwrap()
        .hypot(v["multipliers_cage"][0]["im"].as_f64().unwrap());
    assert!((m.powi(9) / mc - 1.0).abs() < 1e-9);
}

/// A period-2 orbit away from the period-doubling points, found on the period-2 branch: at 750
/// rad/s it is the stable one between ns-2 and pd-3.
#[test]
fn solve_period_two_from_the_branch() {
    let o = xtask(&["solve", "--omega", "750", "--period", "2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["period"], 2);
    assert_eq!(v["harmonics"], 32);
    assert_eq!(v["samples"], 2048);
    assert_eq!(v["stable"], true);
    let c1 = v["dofs"]["x"]["cos"][0].as_f64().unwrap();
    assert!(
        c1 <= 0.0 && c1.abs() > 1e-9,
        "reported copy has xc_1 <= 0 and a real half harmonic: {c1}"
    );
}

/// Period 2 on the 9-ball bearing: the cage period is 4.5 orbit periods, so the cage
/// multipliers are over two cage periods (nine orbit periods). Liouville's formula fixes their
/// product independently of the Floquet computation: `|prod mu| = exp(-2 (c/m) t)` over the
/// time `t` spanned (x and y each contribute `-c/m` to the trace of `A`).
#[test]
fn cage_multipliers_of_period_two_span_the_least_common_multiple() {
    let o = xtask(&[
        "solve",
        "--omega",
        "750",
        "--period",
        "2",
        "--json",
        "--cage-multipliers",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["multipliers_cage_periods"], 2);
    let modulus =
        |m: &serde_json::Value| m["re"].as_f64().unwrap().hypot(m["im"].as_f64().unwrap());
    let cage: Vec<f64> = v["multipliers_cage"]
        .as_array()
        .unwrap()
        .iter()
        .map(modulus)
        .collect();
    let own: Vec<f64> = v["multipliers"]
        .as_array()
        .unwrap()
        .iter()
        .map(modulus)
        .collect();
    assert_eq!(cage.len(), 4);
    let product: f64 = cage.iter().product();
    let t = 2.0 * std::f64::consts::TAU / 750.0;
    let liouville = (-2.0 * (200.0 / 0.6) * t).exp();
    assert!(
        (product / liouville - 1.0).abs() < 1e-6,
        "{product} vs {liouville}"
    );
    assert!((cage[0] / own[0].powi(9) - 1.0).abs() < 1e-9);
    // The same in `branches`: every period-2 point carries them, nothing fails.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = xtask(&[
        "branches",
        "--cage-multipliers",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("p2-a.json")).unwrap()).unwrap();
    for p in b["points"].as_array().unwrap() {
        assert_eq!(p["multipliers_cage_periods"], 2);
        let w = p["parameter"].as_f64().unwrap();
        let product: f64 = p["multipliers_cage"]
            .as_array()
            .unwrap()
            .iter()
            .map(modulus)
            .product();
        let liouville = (-2.0 * (200.0 / 0.6) * 2.0 * std::f64::consts::TAU / w).exp();
        assert!(
            (product / liouville - 1.0).abs() < 1e-5,
            "at {w}: {product} vs {liouville}"
        );
    }
}

#[test]
fn bad_configs_name_the_field_and_exit_non_zero() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&str, String, &str); 8] = [
        (
            "missing",
            GOOD.replace("  \"mass\": 0.6,\n", ""),
            "missing field `mass`",
        ),
        (
            "unknown",
            GOOD.replace("\"load\"", "\"speed\": 1,\n  \"load\""),
            "unknown field `speed`",
        ),
        (
            "negative",
            GOOD.replace("200.0", "-200.0"),
            "`/damping`: -200: must be a finite number > 0",
        ),
        (
            "zero",
            GOOD.replace("6.0", "0"),
            "`/load`: 0: must be a finite number > 0",
        ),
        ("nonfinite", GOOD.replace("0.6", "NaN"), "`/mass`"),
        (
            "huge",
            GOOD.replace("0.6", "1e999"),
            "`/mass`: a non-finite number",
        ),
        (
            "balls",
            GOOD.replace("\"balls\": 9", "\"balls\": 0"),
            "`/balls`: 0: must be an integer from 1 to 1000",
        ),
        (
            "malformed",
            GOOD.replace("\"load\": 6.0,", "\"load\" 6.0,"),
            "line 6 column",
        ),
    ];
    for (name, text, expect) in cases {
        let c = config(tmp.path(), &format!("{name}.json"), &text);
        let out = tmp.path().join(format!("out-{name}"));
        for args in [
            vec!["solve", "--omega", "500", "--config", c.to_str().unwrap()],
            vec![
                "branches",
                "--config",
                c.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        ] {
            let o = xtask(&args);
            assert!(!o.status.success(), "{name}: must fail");
            assert!(
                stderr(&o).contains(expect),
                "{name}: stderr {:?} lacks {expect:?}",
                stderr(&o)
            );
            assert!(files_in(&out).is_empty(), "{name}: no output files");
        }
    }
    let o = xtask(&[
        "solve",
        "--omega",
        "500",
        "--config",
        "/nonexistent/bearing.json",
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("cannot read config"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_options_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o_ = out.to_str().unwrap();
    for (args, expect) in [
        (
            vec!["solve", "--omega", "0"],
            "--omega 0: must be a finite number > 0",
        ),
        (vec!["solve", "--omega=-5"], "--omega -5"),
        (
            vec!["solve", "--omega", "500", "--harmonics", "0"],
            "invalid value '0' for '--harmonics <HARMONICS>': must be an integer >= 1 (got 0)",
        ),
        (
            vec![
                "solve",
                "--omega",
                "500",
                "--harmonics",
                "8",
                "--samples",
                "16",
            ],
            "`samples` = 16: must be an integer > 2 * harmonics = 16",
        ),
        (
            vec!["solve", "--omega", "500", "--period", "3"],
            "--period 3: must be 1 or 2",
        ),
        (
            vec!["solve", "--omega", "500", "--preset", "fast"],
            "`preset` = fast",
        ),
        (
            vec![
                "branches",
                "--omega-min",
                "700",
                "--omega-max",
                "600",
                "--out",
                o_,
            ],
            "--omega-min 700 must be less than --omega-max 600",
        ),
        (
            vec!["branches", "--omega-min", "0", "--out", o_],
            "--omega-min 0",
        ),
        (
            vec!["branches", "--max-period", "3", "--out", o_],
            "--max-period 3",
        ),
    ] {
        let o = xtask(&args);
        assert!(!o.status.success(), "{args:?} must fail");
        assert!(stderr(&o).contains(expect), "{args:?}: {:?}", stderr(&o));
    }
    assert!(!out.exists(), "no output folder after refused options");
    // An output folder that cannot be created (its parent is a file).
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let bad = blocker.join("sub");
    let o = xtask(&[
        "branches",
        "--omega-min",
        "690",
        "--omega-max",
        "700",
        "--max-period",
        "1",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("cannot create output folder"),
        "{}",
        stderr(&o)
    );
    assert_eq!(files_in(tmp.path()), vec!["file".to_string()]);
}

#[test]
fn branches_twice_gives_identical_valid_files() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for d in [&a, &b] {
        let o = xtask(&[
            "branches",
            "--omega-min",
            "650",
            "--omega-max",
            "750",
            "--out",
            d.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let table = String::from_utf8_lossy(&o.stdout);
        assert!(
            table.contains("pd-1") && table.contains("697.50343"),
            "{table}"
        );
    }
    let mut names = files_in(&a);
    names.sort();
    assert_eq!(
        names,
        [
            ".hbcont-output",
            "diagram.json",
            "multipliers.png",
            "multipliers.svg",
            "p1.json",
            "p2-a.json",
            "peaks.png",
            "peaks.svg"
        ]
    );
    for n in &names {
        assert_eq!(
            std::fs::read(a.join(n)).unwrap(),
            std::fs::read(b.join(n)).unwrap(),
            "{n} differs between runs"
        );
    }
    let o = xtask(&["schema", "--validate", a.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = xtask(&["schema", "--check"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn simulate_and_sweep() {
    let o = xtask(&[
        "simulate",
        "--omega",
        "500",
        "--json",
        "--periods",
        "40",
        "--max-periods",
        "40",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["schema"], "hbcont.simulation");
    assert_eq!(v["motion"], "period-1");
    assert!(v["lyapunov"].as_f64().unwrap() < 0.0);
    assert_eq!(v["poincare"].as_array().unwrap().len(), 40);
    for (args, expect) in [
        (vec!["simulate", "--omega", "0"], "--omega 0"),
        (
            vec!["simulate", "--omega", "500", "--periods", "0"],
            "invalid value '0' for '--periods <PERIODS>': must be an integer >= 1 (got 0)",
        ),
        (
            vec!["simulate", "--omega", "500", "--steps-per-period", "0"],
            "invalid value '0' for '--steps-per-period <STEPS_PER_PERIOD>': must be an integer >= 1 (got 0)",
        ),
        (vec!["sweep", "--step", "0"], "--step 0"),
        (vec!["sweep", "--step=-1"], "--step -1"),
    ] {
        let o = xtask(&args);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(expect), "{args:?}: {}", stderr(&o));
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let o = xtask(&[
        "sweep",
        "--omega-min",
        "500",
        "--omega-max",
        "502",
        "--step",
        "1",
        "--transient",
        "50",
        "--periods",
        "20",
        "--no-hb",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(v["up"].as_array().unwrap().len(), 3);
    assert_eq!(v["down"][0]["omega"], 502.0);
    assert!(out.join("bifurcation.png").exists() && out.join("lyapunov.svg").exists());
}

/// Model files on every command: `solve`, `simulate` and `branches` (with `--plot-dof` and in a
/// model parameter) on the examples, their outputs in schema_version 2 with the dofs by name.
#[test]
fn model_files_on_every_command() {
    let m = "data/models/two-mass-unilateral.json";
    let o = xtask(&["solve", "--model", m, "--omega", "0.55", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["dofs"]["q1"]["cos"].is_array() && v["dofs"]["q2"]["mean"].is_number());
    assert_eq!(v["stable"], true);
    let o = xtask(&[
        "simulate",
        "--model",
        m,
        "--omega",
        "0.55",
        "--json",
        "--periods",
        "20",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["poincare"][0]["q"]["q2"].is_number() && v["poincare"][0]["qd"]["q1"].is_number());
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("gear");
    let o = xtask(&[
        "branches",
        "--model",
        "data/models/gear-pair.json",
        "--plot-dof",
        "e",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagram.json")).unwrap()).unwrap();
    assert_eq!(d["schema_version"], 2);
    assert_eq!(d["dofs"], serde_json::json!(["e"]));
    assert_eq!(d["settings"]["parameter"], "omega");
    assert_eq!(d["settings"]["omega_min"], 0.5);
    let o = xtask(&["schema", "--validate", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // In a model parameter: the load of the six-field bearing file at the Omega of pd-1.
    let out = tmp.path().join("load");
    let o = xtask(&[
        "branches",
        "--param",
        "/load",
        "--param-min",
        "5",
        "--param-max",
        "7",
        "--omega",
        "697.5034303771329",
        "--max-period",
        "1",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagram.json")).unwrap()).unwrap();
    assert_eq!(d["settings"]["parameter"], "/load");
    assert_eq!(d["settings"]["omega"], 697.5034303771329);
    let pd = &d["special_points"][0];
    assert_eq!(pd["kind"], "pd");
    assert!(
        (pd["parameter"].as_f64().unwrap() - 6.0).abs() < 1e-6,
        "{pd}"
    );
    let p1: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("p1.json")).unwrap()).unwrap();
    let pts = p1["points"].as_array().unwrap();
    assert!(pts.iter().all(|p| p["omega"] == 697.5034303771329));
    assert!(p1["termination"].as_str().unwrap().contains("/load = 7"));
}

/// Bad model-file input and bad model flags: the JSON pointer or the flag named, non-zero
/// exit, no output file.
#[test]
fn bad_model_input_names_the_pointer() {
    let tmp = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/models/two-mass-unilateral.json"),
    )
    .unwrap();
    let cases: Vec<(String, Vec<&str>, &str)> = vec![
        (
            good.replace("\"gap\": 1.0", "\"gap\": \"one\""),
            vec![],
            "`/elements/0/gap`",
        ),
        (
            good.replace("\"q1\": 1.0", "\"q9\": 1.0"),
            vec![],
            "`/elements/0/direction/q9`: unknown dof",
        ),
        (
            good.replace("unilateral_spring", "magic"),
            vec![],
            "`/elements/0/type`",
        ),
        (
            good.clone(),
            vec![
                "--param",
                "/elements/0/type",
                "--param-min",
                "1",
                "--param-max",
                "2",
                "--omega",
                "0.6",
            ],
            "does not point to a number",
        ),
        (
            good.clone(),
            vec!["--plot-dof", "q7"],
            "invalid --plot-dof `q7`: must be one of q1, q2",
        ),
        (
            good.clone(),
            vec!["--param", "/elements/0/gap", "--param-min", "1"],
            "--param needs --param-min, --param-max and --omega",
        ),
    ];
    for (i, (text, extra, expect)) in cases.into_iter().enumerate() {
        let model = config(tmp.path(), &format!("m{i}.json"), &text);
        let out = tmp.path().join(format!("out{i}"));
        let mut args = vec![
            "branches",
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let o = xtask(&args);
        assert!(!o.status.success(), "case {i} must fail");
        assert!(
            stderr(&o).contains(expect),
            "case {i}: {:?} lacks {expect:?}",
            stderr(&o)
        );
        assert!(files_in(&out).is_empty(), "case {i}: no output files");
    }
}

/// A model nobody has studied gets its discretisation from the error estimate: the Duffing
/// file's small orbit at 0.5 needs 4 harmonics (what `solve` uses there), the resonance along
/// the branch needs more, and the branch files carry the raised values. The bearing (either
/// file form) keeps its study's values; another bearing starts from them, checked likewise.
#[test]
fn discretisation_is_chosen_and_raised_along_the_branch() {
    let m = "data/models/duffing.json";
    let o = xtask(&["solve", "--model", m, "--omega", "0.5", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["harmonics"], 4);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("d");
    let o = xtask(&[
        "branches",
        "--model",
        m,
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagram.json")).unwrap()).unwrap();
    assert_eq!(d["settings"]["discretisation"], "auto");
    assert_eq!(d["settings"]["discretisation_target"], 1e-5);
    let h = d["settings"]["harmonics_p1"].as_u64().unwrap();
    assert!(h > 4, "raised along the branch: {h}");
    let p1: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("p1.json")).unwrap()).unwrap();
    assert_eq!(p1["harmonics"].as_u64(), Some(h));
    // The bearing keeps its committed study's values.
    let out = tmp.path().join("b");
    let o = xtask(&[
        "branches",
        "--model",
        "data/models/bearing.json",
        "--max-period",
        "1",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagram.json")).unwrap()).unwrap();
    assert_eq!(
        (
            d["settings"]["discretisation"].as_str(),
            d["settings"]["harmonics_p1"].as_u64(),
            d["settings"]["samples_p1"].as_u64()
        ),
        (Some("preset"), Some(16), Some(1024))
    );
    // Another bearing (half the load) starts from the study's values and is checked along
    // its branches like any model: `auto`, never coarser.
    let mut half = common::chart::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/models/bearing.json"),
    );
    half["excitation"]["constant"]["x"] = 3.0.into();
    let d = common::chart::diagram_of(tmp.path(), "half-load", &half, &["--max-period", "1"]);
    assert_eq!(d["settings"]["discretisation"], "auto");
    assert!(d["settings"]["harmonics_p1"].as_u64().unwrap() >= 16);
    assert!(d["settings"]["samples_p1"].as_u64().unwrap() >= 1024);
}

/// The gear pair's backlash opens near its folds: the chosen discretisation's sampling error is
/// above the target there, and the event-driven AFT, exact between the contact instants, meets
/// it with the samples that carry the harmonics (`--aft sampled` stops at the 4096 samples'
/// limit without meeting it). At the same harmonics the two AFTs' folds agree within the sum
/// of their error bars.
#[test]
fn the_automatic_discretisation_takes_the_event_driven_aft_at_a_gap() {
    let m = "data/models/gear-pair.json";
    let tmp = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| -> serde_json::Value {
        let out = tmp.path().join(name);
        let mut args = vec![
            "branches",
            "--model",
            m,
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = xtask(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_str(&std::fs::read_to_string(out.join("diagram.json")).unwrap()).unwrap()
    };
    let events = run("e", &[]);
    let sampled = run("s", &["--aft", "sampled"]);
    let settings = |d: &serde_json::Value| {
        (
            d["settings"]["discretisation"]
                .as_str()
                .unwrap()
                .to_string(),
            d["settings"]["aft"].as_str().unwrap().to_string(),
            d["settings"]["samples_p1"].as_u64().unwrap(),
        )
    };
    let h = events["settings"]["harmonics_p1"].as_u64().unwrap();
    assert_eq!(settings(&events), ("auto".into(), "events".into(), 8 * h));
    assert_eq!(
        settings(&sampled),
        ("auto-target-not-met".into(), "sampled".into(), 4096)
    );
    let same_h = h.to_string();
    let sampled = run(
        "sh",
        &[
            "--aft",
            "sampled",
            "--harmonics",
            &same_h,
            "--samples",
            "4096",
        ],
    );
    let folds = |d: &serde_json::Value| -> Vec<(f64, f64)> {
        d["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["kind"] == "fold")
            .map(|p| {
                (
                    p["omega"].as_f64().unwrap(),
                    p["parameter_error"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let (fe, fs) = (folds(&events), folds(&sampled));
    assert_eq!((fe.len(), fs.len()), (2, 2), "{fe:?} {fs:?}");
    for ((we, ee), (ws, es)) in fe.iter().zip(&fs) {
        assert!(
            (we - ws).abs() <= ee + es,
            "fold {we} vs {ws} (error bars {ee:e}, {es:e})"
        );
    }
}

/// Orbit and simulation plots for models of one and three dofs (the first two dofs, or the
/// phase plane of one), without panics.
#[test]
fn plots_for_any_number_of_dofs() {
    let tmp = tempfile::tempdir().unwrap();
    for m in ["data/models/duffing.json", "data/models/linear-chain.json"] {
        let dir = tmp.path().join("solve");
        let o = xtask(&[
            "solve",
            "--model",
            m,
            "--omega",
            "0.7",
            "--plot",
            dir.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        assert!(dir.join("orbit.png").exists() && dir.join("spectrum.svg").exists());
        let dir = tmp.path().join("sim");
        let o = xtask(&[
            "simulate",
            "--model",
            m,
            "--omega",
            "0.7",
            "--periods",
            "10",
            "--transient",
            "10",
            "--plot",
            dir.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        assert!(dir.join("poincare.png").exists());
    }
    let dir = tmp.path().join("sweep");
    let o = xtask(&[
        "sweep",
        "--model",
        "data/models/linear-chain.json",
        "--omega-min",
        "0.5",
        "--omega-max",
        "0.6",
        "--step",
        "0.05",
        "--transient",
        "5",
        "--periods",
        "5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("overlay.png").exists());
}

/// Counts a machine cannot hold are refused before anything is allocated, naming the options;
/// negative numbers reach the range checks in both spellings.
#[test]
fn counts_are_bounded_and_negative_numbers_reach_the_range_check() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let cases: [(Vec<&str>, &str); 10] = [
        (
            vec![
                "solve",
                "--omega",
                "500",
                "--harmonics",
                "1000000000",
                "--samples",
                "3000000000",
            ],
            "invalid --harmonics 1000000000 / --samples 3000000000 (period 1): needs",
        ),
        (
            vec!["simulate", "--omega", "500", "--periods", "1000000000"],
            "invalid --periods 1000000000 (up to --max-periods 20000) x --steps-per-period 256: needs",
        ),
        (
            vec!["sweep", "--step", "1e-9", "--out", o],
            "invalid --step 0.000000001 (520000000000 speeds from 480 to 1000)",
        ),
        (
            vec!["branches", "--omega-min", "-100", "--out", o],
            "invalid --omega-min -100: must be a finite number > 0",
        ),
        (
            vec!["branches", "--omega-min=-100", "--out", o],
            "invalid --omega-min -100: must be a finite number > 0",
        ),
        (
            vec!["sweep", "--omega-min", "-100", "--out", o],
            "invalid --omega-min -100: must be a finite number > 0",
        ),
        (
            vec!["simulate", "--omega", "-5"],
            "invalid --omega -5: must be a finite number > 0",
        ),
        (
            vec!["simulate", "--omega", "500", "--periods", "-5"],
            "must be an integer >= 1 (got -5)",
        ),
        (
            vec![
                "solve",
                "--omega",
                "500",
                "--harmonics",
                "100",
                "--samples",
                "30",
            ],
            "`samples` = 30: must be an integer > 2 * harmonics = 200",
        ),
        (
            vec!["branches", "--max-period", "-2", "--out", o],
            "must be an integer >= 1 (got -2)",
        ),
    ];
    for (args, expect) in cases {
        let r = xtask(&args);
        assert!(!r.status.success(), "{args:?} must fail");
        assert!(
            stderr(&r).contains(expect),
            "{args:?}: {:?} lacks {expect:?}",
            stderr(&r)
        );
        assert!(!out.exists(), "{args:?}: nothing written");
    }
    // A clearance of 1 m with a stiffness of 1e30 (it once hung in the static deflection):
    // the rotor never touches, and the run ends at once with the reason.
    let c = config(
        tmp.path(),
        "loose.json",
        &GOOD.replace("2.0e-5", "1").replace("7.055e9", "1e30"),
    );
    let r = xtask(&["solve", "--omega", "500", "--model", c.to_str().unwrap()]);
    assert!(!r.status.success());
    assert!(
        stderr(&r).contains("singular Jacobian at Omega = 500"),
        "{}",
        stderr(&r)
    );
}

/// With the event-driven AFT a point's estimate is its truncation, judged along the whole
/// branch: the gear pair (contact loss in the mesh) is raised from 4 harmonics, where points
/// near its folds were 2e-2 off, until every period-1 point meets the target; its period-2
/// bridge across the parametric tongue, at constant Omega, has its estimates normal to the
/// branch (at fixed Omega the correction of a singular Jacobian gave 0.36 beside 1e-10). Its
/// folds move by no more than their bars (or 1e-7) when the harmonics are doubled. The
/// two-mass unilateral model reaches the limits: its points above the target are marked and
/// the notes name them and the special points located among them.
#[test]
fn points_above_the_discretisation_target_are_marked_and_named() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |model: &str, dir: &str, extra: &[&str]| -> serde_json::Value {
        let out = tmp.path().join(dir);
        let mut args = vec!["branches", "--model", model, "--no-plots", "--out"];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        let o = xtask(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let read = |f: &str| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(out.join(f)).unwrap()).unwrap()
        };
        let mut d = read("diagram.json");
        let ids: Vec<String> = d["branches"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b["id"].as_str().unwrap().to_string())
            .collect();
        d["files"] = ids.iter().map(|id| read(&format!("{id}.json"))).collect();
        d
    };
    let marked = |d: &serde_json::Value, branch: &str| -> usize {
        d["files"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["id"] == branch)
            .flat_map(|f| f["points"].as_array().unwrap())
            .filter(|p| p["error_estimate"]["above_target"] == true)
            .count()
    };
    let gear = run("data/models/gear-pair.json", "g", &[]);
    let h = gear["settings"]["harmonics_p1"].as_u64().unwrap();
    assert_eq!(gear["settings"]["discretisation"], "auto");
    assert!(h > 4, "{h}");
    assert_eq!((marked(&gear, "p1"), marked(&gear, "p2-a")), (0, 0));
    assert!(
        gear["notes"].as_array().unwrap().iter().all(|n| !n
            .as_str()
            .unwrap()
            .contains("above the discretisation target")),
        "{}",
        gear["notes"]
    );
    let twice = (2 * h).to_string();
    let finer = run("data/models/gear-pair.json", "g2", &["--harmonics", &twice]);
    let folds = |d: &serde_json::Value| -> Vec<(f64, f64)> {
        d["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["kind"] == "fold" && s["branch"] == "p1")
            .map(|s| {
                (
                    s["parameter"].as_f64().unwrap(),
                    s["parameter_error"].as_f64().unwrap_or(0.0),
                )
            })
            .collect()
    };
    let (a, b) = (folds(&gear), folds(&finer));
    assert_eq!(a.len(), 2);
    assert_eq!(a.len(), b.len());
    for ((w, bar), (w2, _)) in a.iter().zip(&b) {
        assert!(
            (w - w2).abs() <= bar.max(1e-7),
            "{w} +- {bar:e} against {w2}"
        );
    }
    let two = run("data/models/two-mass-unilateral.json", "t", &[]);
    assert_eq!(two["settings"]["discretisation"], "auto-target-not-met");
    let notes: Vec<&str> = two["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    let n1 = marked(&two, "p1");
    assert!(n1 > 0);
    assert!(
        notes.iter().any(|n| n.starts_with(&format!("p1: {n1} of "))
            && n.contains("above the discretisation target")),
        "{notes:?}"
    );
    assert!(
        notes
            .iter()
            .any(|n| n.starts_with("fold-1: located between points whose error estimates exceed")),
        "{notes:?}"
    );
}
