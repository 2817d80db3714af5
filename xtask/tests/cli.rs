//! The command line end to end: outputs, bad input (clear error, non-zero exit, no partial
//! files), byte-identical reruns, schema validity.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn xtask(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output()
        .expect("xtask runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const GOOD: &str = r#"{
  "balls": 9,
  "clearance": 2.0e-5,
  "contact_stiffness": 7.055e9,
  "mass": 0.6,
  "load": 6.0,
  "damping": 200.0
}"#;

fn config(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn files_in(dir: &Path) -> Vec<String> {
    match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => vec![],
    }
}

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
/// the branch needs more, and the branch files carry the raised values.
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
}

/// The gear pair's backlash opens near its folds: the chosen discretisation's sampling error is
/// above the target there, and the event-driven AFT, exact between the contact instants, meets
/// it at the first samples' cost (`--aft sampled` stops at the 4096 samples' limit without
/// meeting it). The two AFTs' folds agree within the folds' error bars.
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
    assert_eq!(settings(&events), ("auto".into(), "events".into(), 32));
    assert_eq!(
        settings(&sampled),
        ("auto-target-not-met".into(), "sampled".into(), 4096)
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
    for ((we, ee), (ws, _)) in fe.iter().zip(&fs) {
        assert!(
            (we - ws).abs() <= *ee,
            "fold {we} vs {ws} (error bar {ee:e})"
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

/// Every file of a folder with its bytes, sorted by name.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = files_in(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            (n, bytes)
        })
        .collect();
    v.sort();
    v
}

/// The output folder is replaced as one unit. A run killed at each step of the swap
/// (`HBCONT_FAULT_AT`) leaves the old folder or the new one, complete, never a mix; the next
/// run removes what the killed one left beside it; a folder that held more branches keeps no
/// stale file; a user's folder is never replaced.
#[test]
fn the_output_folder_is_replaced_as_one_unit() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let run = |fault: Option<&str>, max_period: &str| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
        c.args([
            "branches",
            "--no-plots",
            "--max-period",
            max_period,
            "--out",
            o,
        ])
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."));
        if let Some(f) = fault {
            c.env("HBCONT_FAULT_AT", f);
        }
        c.output().unwrap()
    };
    let leftovers = || {
        files_in(tmp.path())
            .into_iter()
            .filter(|n| n.starts_with(".out.staging-"))
            .count()
    };
    assert!(run(None, "2").status.success());
    let old = snapshot(&out);
    assert!(old.iter().any(|f| f.0 == "p2-a.json"));
    // The new run has no period-2 branch: p2-a.json must not survive it.
    let fresh = tempfile::tempdir().unwrap();
    let new_out = fresh.path().join("out");
    let r = xtask(&[
        "branches",
        "--no-plots",
        "--max-period",
        "1",
        "--out",
        new_out.to_str().unwrap(),
    ]);
    assert!(r.status.success());
    let new = snapshot(&new_out);
    assert!(!new.iter().any(|f| f.0 == "p2-a.json"));
    // Killed with every file staged: the old folder, untouched.
    let r = run(Some("staged"), "1");
    assert!(!r.status.success());
    assert_eq!(snapshot(&out), old);
    assert_eq!(leftovers(), 1);
    // Killed right after the swap: the new folder, complete.
    let r = run(Some("swapped"), "1");
    assert!(!r.status.success());
    assert_eq!(snapshot(&out), new);
    assert_eq!(leftovers(), 1, "the killed run's old folder is left beside");
    // The next run removes both runs' leftovers and writes the folder again.
    assert!(run(None, "1").status.success());
    assert_eq!(snapshot(&out), new);
    assert_eq!(leftovers(), 0);
    let v = xtask(&["schema", "--validate", o]);
    assert!(v.status.success(), "{}", stderr(&v));
    // A folder with a file hbcont did not write is refused before any work.
    let mine = tmp.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep me").unwrap();
    let r = xtask(&["branches", "--out", mine.to_str().unwrap()]);
    assert!(!r.status.success());
    assert!(
        stderr(&r).contains("no `.hbcont-output` marker; it holds `notes.txt`"),
        "{}",
        stderr(&r)
    );
    assert_eq!(files_in(&mine), vec!["notes.txt".to_string()]);
}

/// Two runs into one folder: the second fails at once with the reason, the first completes.
#[test]
fn a_second_writer_to_one_folder_fails_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let first = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["branches", "--out", o])
        .current_dir(&root)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the first run holds the folder (its staging folder exists).
    let start = std::time::Instant::now();
    while !files_in(tmp.path())
        .iter()
        .any(|n| n.starts_with(".out.staging-"))
    {
        assert!(
            start.elapsed().as_secs() < 30,
            "the first run never claimed the folder"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let second = xtask(&["branches", "--out", o]);
    let done = first.wait_with_output().unwrap();
    assert!(!second.status.success());
    assert!(
        stderr(&second).contains("is being written by another run"),
        "{}",
        stderr(&second)
    );
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let v = xtask(&["schema", "--validate", o]);
    assert!(v.status.success(), "{}", stderr(&v));
}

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

/// A diagram says where its stability changes with no special point to explain it: with the
/// event-driven AFT the period-2 branch's leading multiplier crosses +1 between two consecutive
/// points next to pd-1 with no special point located between them, and diagram.json's notes
/// name that interval; the branch file's multipliers at its ends lie on both sides of the unit
/// circle. The first of the two points is 2.4e-4 rad/s from pd-1, whose error bar is 1e-4
/// rad/s: its odd harmonics are smaller than their error (relative error 0.67), and with twice
/// the harmonics its leading multiplier moves outside the circle (0.9999983 to 1.0000056), so
/// the note says the change lies within the discretisation error.
#[test]
fn unexplained_stability_changes_are_noted() {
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
    let notes: Vec<String> = d["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    let note = notes
        .iter()
        .find(|n| n.starts_with("p2-a: the number of multipliers outside"))
        .unwrap_or_else(|| panic!("{notes:?}"));
    assert!(note.contains("(within the discretisation error"), "{note}");
    let pd1 = d["special_points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == "pd-1")
        .unwrap();
    let bar = pd1["parameter_error"].as_f64().unwrap();
    assert!(bar > 5e-5 && bar < 2e-4, "{bar}");
    let between: Vec<f64> = note
        .split("parameter = ")
        .nth(1)
        .unwrap()
        .split(" (")
        .next()
        .unwrap()
        .split(" and ")
        .map(|v| v.parse().unwrap())
        .collect();
    let b = read("p2-a.json");
    let leading = |w: f64| -> f64 {
        let p = b["points"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["omega"].as_f64().unwrap() == w)
            .expect("a branch point at the noted parameter");
        let m = &p["multipliers"][0];
        m["re"].as_f64().unwrap().hypot(m["im"].as_f64().unwrap())
    };
    let (a, z) = (leading(between[0]), leading(between[1]));
    assert!((a - 1.0) * (z - 1.0) < 0.0, "{a} and {z}");
    let specials = d["special_points"].as_array().unwrap();
    let (lo, hi) = (between[0].min(between[1]), between[0].max(between[1]));
    assert!(specials.iter().all(|s| {
        let w = s["omega"].as_f64().unwrap();
        w < lo || w > hi
    }));
    std::fs::remove_dir_all(&dir).ok();
}
