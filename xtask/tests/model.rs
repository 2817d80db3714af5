//! `cargo xtask model chain`: the generated chain against models written independently.

use std::path::Path;
use std::process::{Command, Output};

fn xtask(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output()
        .expect("xtask runs")
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn read(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// One mass is the default rotor: the same ten special points, bit for bit.
#[test]
fn a_chain_of_one_mass_is_the_default_bearing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("chain");
    ok(&xtask(&[
        "model",
        "chain",
        "--n",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let model = dir.join("chain-1.json");
    ok(&xtask(&[
        "branches",
        "--model",
        model.to_str().unwrap(),
        "--no-plots",
        "--out",
        a.to_str().unwrap(),
    ]));
    ok(&xtask(&[
        "branches",
        "--no-plots",
        "--out",
        b.to_str().unwrap(),
    ]));
    let omegas = |d: &Path| -> Vec<(String, f64)> {
        read(&d.join("diagram.json"))["special_points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                (
                    s["id"].as_str().unwrap().to_string(),
                    s["omega"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let (sa, sb) = (omegas(&a), omegas(&b));
    assert_eq!(sa.len(), 9);
    assert_eq!(sa, sb);
}

/// The chain's Matrix Market files equal the same chain given as triplets, written here from
/// its description (springs `1e7 n` between neighbours, dampers `1e-5` s times them, `200 / n`
/// N s/m to ground): `solve` gives the same orbit to the last digit. Reruns of the generator
/// are identical, and a bad count is refused naming the flag.
#[test]
fn matrix_market_files_equal_the_same_chain_as_triplets() {
    let n = 3;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("chain");
    ok(&xtask(&[
        "model",
        "chain",
        "--n",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let first: Vec<Vec<u8>> = ["chain-3.json", "chain-3-K.mtx", "chain-3-C.mtx"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    ok(&xtask(&[
        "model",
        "chain",
        "--n",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]));
    for (f, bytes) in ["chain-3.json", "chain-3-K.mtx", "chain-3-C.mtx"]
        .iter()
        .zip(&first)
    {
        assert_eq!(
            &std::fs::read(dir.join(f)).unwrap(),
            bytes,
            "{f} differs on a rerun"
        );
    }
    let k = 1e7 * n as f64;
    let (c, g) = (1e-5 * k, 200.0 / n as f64);
    let mut kt = Vec::new();
    let mut ct = Vec::new();
    for i in 0..n {
        for axis in 0..2 {
            let d = 2 * i + axis;
            ct.push(serde_json::json!([d, d, g]));
            if i + 1 < n {
                let e = d + 2;
                for (t, v) in [(&mut kt, k), (&mut ct, c)] {
                    t.push(serde_json::json!([d, d, v]));
                    t.push(serde_json::json!([e, e, v]));
                    t.push(serde_json::json!([d, e, -v]));
                    t.push(serde_json::json!([e, d, -v]));
                }
            }
        }
    }
    let mut m = read(&dir.join("chain-3.json"));
    m["stiffness"] = serde_json::json!({ "triplets": kt });
    m["damping"] = serde_json::json!({ "triplets": ct });
    let triplets = tmp.path().join("triplets.json");
    std::fs::write(&triplets, serde_json::to_vec(&m).unwrap()).unwrap();
    let solve = |model: &Path| {
        ok(&xtask(&[
            "solve",
            "--model",
            model.to_str().unwrap(),
            "--omega",
            "600",
            "--json",
        ]))
    };
    let parse = |t: String| -> serde_json::Value { serde_json::from_str(&t).unwrap() };
    let (a, b) = (
        parse(solve(&dir.join("chain-3.json"))),
        parse(solve(&triplets)),
    );
    // The files' sums of duplicates round in another order than the generator's, so the
    // matrices agree to the last bit or so: the orbits to round-off, the multipliers within
    // their stated error (the adaptive method's steps follow the orbit).
    let numbers = |v: &serde_json::Value| -> Vec<f64> {
        let mut out = Vec::new();
        for d in v["dofs"].as_object().unwrap().values() {
            out.push(d["mean"].as_f64().unwrap());
            for part in ["cos", "sin"] {
                out.extend(
                    d[part]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap()),
                );
            }
        }
        out
    };
    let (na, nb) = (numbers(&a), numbers(&b));
    assert_eq!(na.len(), 6 * 33);
    let scale = na.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    for (x, y) in na.iter().zip(&nb) {
        assert!((x - y).abs() <= 1e-12 * scale, "{x:e} vs {y:e}");
    }
    let mults = |v: &serde_json::Value| -> Vec<(f64, f64)> {
        v["multipliers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| (m["re"].as_f64().unwrap(), m["im"].as_f64().unwrap()))
            .collect()
    };
    let (ma, mb) = (mults(&a), mults(&b));
    // Six dofs with one bearing: the large-model path, the 6 leading multipliers.
    assert_eq!(a["floquet"]["method"], "arnoldi-sdirk3");
    assert_eq!((ma.len(), mb.len()), (6, 6));
    for (x, y) in ma.iter().zip(&mb) {
        assert!((x.0 - y.0).hypot(x.1 - y.1) < 1e-9, "{x:?} vs {y:?}");
    }
    let bad = xtask(&["model", "chain", "--n", "0", "--out", dir.to_str().unwrap()]);
    assert!(!bad.status.success());
    let e = String::from_utf8_lossy(&bad.stderr);
    assert!(e.contains("--n") && e.contains(">= 1"), "{e}");
}

/// Above 10 dofs `solve` takes the large-model path: on a chain of 6 masses (12 dofs) it
/// reports the leading multipliers by Arnoldi (method `arnoldi-sdirk3`, converged, stable, at
/// least the four that decide stability), and its orbit solves the whole model's dense
/// balance, a check that does not go through the condensation. The commands and options not
/// on the large path are refused with their reasons.
#[test]
fn solve_takes_the_large_model_path_above_ten_dofs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("chain");
    let out = xtask(&["model", "chain", "--n", "6", "--out", dir.to_str().unwrap()]);
    ok(&out);
    let file = dir.join("chain-6.json");
    let text = ok(&xtask(&[
        "solve",
        "--model",
        file.to_str().unwrap(),
        "--omega",
        "600",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["floquet"]["method"], "arnoldi-sdirk3");
    assert_eq!(v["floquet"]["converged"], true);
    assert_eq!(v["stable"], true);
    assert!(v["multipliers"].as_array().unwrap().len() >= 4);
    let model = hbcont::io::read_model(&file).unwrap().model;
    let disc = hb_core::Preset::Converged.discretisation(1);
    let mut hb = hb_core::HarmonicBalance::new(model.clone(), 1, disc).unwrap();
    let lay = hb.layout();
    let mut u = vec![0.0; lay.len()];
    for (d, name) in model.dofs.iter().enumerate() {
        let s = &v["dofs"][name];
        u[lay.mean(d)] = s["mean"].as_f64().unwrap();
        for k in 1..=lay.harmonics {
            u[lay.cos(d, k)] = s["cos"][k - 1].as_f64().unwrap();
            u[lay.sin(d, k)] = s["sin"][k - 1].as_f64().unwrap();
        }
    }
    let residual = hb.residual_norm(&u, 600.0);
    assert!(residual < 1e-9, "dense residual {residual:e} N");
    // `chart`, `branches --param` and `branches --zones` are not on the large path yet:
    // refused at once with their reasons, no output.
    let out = tmp.path().join("out");
    for (args, reason) in [
        (
            vec![
                "branches",
                "--param",
                "/excitation/constant/x1",
                "--param-min",
                "2",
                "--param-max",
                "8",
                "--omega",
                "600",
            ],
            "in Omega only",
        ),
        (
            vec!["branches", "--zones"],
            "--zones for a model of 12 dofs",
        ),
        (
            vec![
                "chart",
                "--param",
                "/excitation/constant/x1",
                "--param-min",
                "2",
                "--param-max",
                "8",
            ],
            "up to 10 dofs",
        ),
    ] {
        let mut all = args.clone();
        all.extend([
            "--model",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let o = xtask(&all);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("12 dofs") && err.contains(reason), "{err}");
        assert!(!out.exists());
    }
}

/// The point's coefficients (`dofs` of a point object) in the layout `lay` of `model`.
fn coefficients(
    point: &serde_json::Value,
    model: &hb_core::models::Model,
    lay: hb_core::Layout,
) -> Vec<f64> {
    let mut u = vec![0.0; lay.len()];
    for (d, name) in model.dofs.iter().enumerate() {
        let s = &point["dofs"][name];
        u[lay.mean(d)] = s["mean"].as_f64().unwrap();
        for k in 1..=lay.harmonics {
            u[lay.cos(d, k)] = s["cos"][k - 1].as_f64().unwrap();
            u[lay.sin(d, k)] = s["sin"][k - 1].as_f64().unwrap();
        }
    }
    u
}

/// Above 10 dofs `branches` takes the large-model path (condensed balance, leading multipliers
/// by Arnoldi): chain-6's diagram has the special points of the chain family (two PD points on
/// period 1, the period-2 branch born at the first returning at the second, with a fold and
/// four NS points), every multiplier by `arnoldi-sdirk3` and converged, and the orbits of
/// every point of both branches solve the whole model's dense balance of their period, a check
/// that does not go through the condensation.
#[test]
fn branches_take_the_large_model_path_above_ten_dofs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("chain");
    ok(&xtask(&[
        "model",
        "chain",
        "--n",
        "6",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let file = dir.join("chain-6.json");
    let out = tmp.path().join("out");
    let table = ok(&xtask(&[
        "branches",
        "--model",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
    ]));
    let d = read(&out.join("diagram.json"));
    let specials = d["special_points"].as_array().unwrap();
    let ids: Vec<&str> = specials.iter().map(|s| s["id"].as_str().unwrap()).collect();
    assert_eq!(
        ids,
        ["pd-1", "pd-2", "fold-1", "ns-1", "ns-2", "ns-3", "ns-4"],
        "{table}"
    );
    for s in specials {
        assert!(table.contains(s["id"].as_str().unwrap()), "{table}");
    }
    let branches = d["branches"].as_array().unwrap();
    assert_eq!(branches.len(), 2);
    assert_eq!(branches[1]["parent"], "pd-1");
    let model = hbcont::io::read_model(&file).unwrap().model;
    for (name, period) in [("p1", 1), ("p2-a", 2)] {
        let b = read(&out.join(format!("{name}.json")));
        let disc = hb_core::Preset::Converged.discretisation(period);
        let mut hb = hb_core::HarmonicBalance::new(model.clone(), period, disc).unwrap();
        let lay = hb.layout();
        for p in b["points"].as_array().unwrap() {
            assert_eq!(p["floquet"]["method"], "arnoldi-sdirk3");
            assert_eq!(p["floquet"]["converged"], true, "{name} at {}", p["omega"]);
            let u = coefficients(p, &model, lay);
            let omega = p["omega"].as_f64().unwrap();
            let r = hb.residual_norm(&u, omega);
            assert!(r < 1e-9, "{name} at {omega}: dense residual {r:e} N");
        }
    }
    // `solve --period 2` on the large path: the orbit on p2-a at 800 rad/s, solving the dense
    // period-2 balance, with the stability of the branch's points around it.
    let text = ok(&xtask(&[
        "solve",
        "--model",
        file.to_str().unwrap(),
        "--omega",
        "800",
        "--period",
        "2",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["floquet"]["method"], "arnoldi-sdirk3");
    let disc = hb_core::Preset::Converged.discretisation(2);
    let mut hb = hb_core::HarmonicBalance::new(model.clone(), 2, disc).unwrap();
    let lay = hb.layout();
    let u = coefficients(&v, &model, lay);
    let r = hb.residual_norm(&u, 800.0);
    assert!(r < 1e-9, "period 2 at 800 rad/s: dense residual {r:e} N");
    assert!(
        hb_core::layout::odd_fraction(&u, lay) > 1e-3,
        "a period-2 orbit"
    );
    let p2 = read(&out.join("p2-a.json"));
    let pts = p2["points"].as_array().unwrap();
    let around = pts
        .windows(2)
        .find(|w| {
            let (a, b) = (
                w[0]["omega"].as_f64().unwrap(),
                w[1]["omega"].as_f64().unwrap(),
            );
            (a - 800.0) * (b - 800.0) <= 0.0
        })
        .expect("p2-a passes 800 rad/s");
    assert_eq!(around[0]["stable"], around[1]["stable"]);
    assert_eq!(v["stable"], around[0]["stable"]);
}
