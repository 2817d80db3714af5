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
    assert_eq!(ma.len(), 12);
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
/// balance, a check that does not go through the condensation. `--period 2` is refused with
/// its reason.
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
    let model = xtask::io::read_model(&file).unwrap().model;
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
    let two = xtask(&[
        "solve",
        "--model",
        file.to_str().unwrap(),
        "--omega",
        "600",
        "--period",
        "2",
    ]);
    assert!(!two.status.success());
    let err = String::from_utf8_lossy(&two.stderr);
    assert!(err.contains("period 1 only"), "{err}");
    // `branches` and `chart` are not on the large path yet: refused at once, no output.
    let out = tmp.path().join("out");
    for args in [
        vec!["branches", "--no-plots"],
        vec![
            "chart",
            "--param",
            "/excitation/constant/x1",
            "--param-min",
            "2",
            "--param-max",
            "8",
        ],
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
        assert!(
            err.contains("12 dofs") && err.contains("up to 10 dofs"),
            "{err}"
        );
        assert!(!out.exists());
    }
}
