//! The user's files are never lost and nothing is left behind: output folders the tool did not
//! write (or that hold what the run reads, or the current directory) are refused; every option
//! and model value that can be checked is checked before the folder is claimed; unphysical
//! model files are refused with the JSON pointer of the field; the files of one run carry one
//! run id.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{files_in, snapshot, stderr, xtask};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn bearing() -> String {
    root().join("data/bearing.json").display().to_string()
}

/// Runs the command line in `cwd`.
fn run_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("xtask runs")
}

/// Every path under `dir` (links not followed) with its bytes or link target, sorted.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    fn walk(base: &Path, dir: &Path, out: &mut Vec<(String, Vec<u8>)>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(base).unwrap().display().to_string();
            let m = std::fs::symlink_metadata(&p).unwrap();
            if m.file_type().is_symlink() {
                let t = std::fs::read_link(&p).unwrap();
                out.push((rel, format!("-> {}", t.display()).into_bytes()));
            } else if m.is_dir() {
                out.push((format!("{rel}/"), vec![]));
                walk(base, &p, out);
            } else {
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Runs `args` in `cwd` and checks that it is refused with a message containing `words`,
/// leaving every file under `watch` as it was.
fn refused(cwd: &Path, watch: &Path, args: &[&str], words: &str) {
    let before = tree(watch);
    let o = run_in(cwd, args);
    assert!(!o.status.success(), "{args:?} should be refused");
    assert!(
        stderr(&o).contains(words),
        "{args:?}: `{}` should say `{words}`",
        stderr(&o)
    );
    assert_eq!(
        tree(watch),
        before,
        "{args:?} changed the files under {}",
        watch.display()
    );
}

/// A user's project folder: a model file, its Matrix Market file, notes.
fn project(dir: &Path) -> PathBuf {
    let proj = dir.join("proj");
    std::fs::create_dir(&proj).unwrap();
    let data = root().join("data/models");
    for f in ["linear-chain.json", "linear-chain-K.mtx"] {
        std::fs::copy(data.join(f), proj.join(f)).unwrap();
    }
    std::fs::write(proj.join("results.json"), "{\"mine\": true}\n").unwrap();
    proj
}

#[test]
fn a_folder_holding_the_model_file_is_refused_and_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let proj = project(tmp.path());
    let model = proj.join("linear-chain.json");
    let (m, p) = (model.to_str().unwrap(), proj.to_str().unwrap());
    refused(
        tmp.path(),
        tmp.path(),
        &["branches", "--model", m, "--out", p],
        "which this run reads",
    );
    // Its Matrix Market file too, with the model file elsewhere.
    let elsewhere = tmp.path().join("model");
    std::fs::create_dir(&elsewhere).unwrap();
    let text = std::fs::read_to_string(&model)
        .unwrap()
        .replace("linear-chain-K.mtx", "../proj/linear-chain-K.mtx");
    std::fs::write(elsewhere.join("m.json"), text).unwrap();
    let m2 = elsewhere.join("m.json");
    refused(
        tmp.path(),
        tmp.path(),
        &["branches", "--model", m2.to_str().unwrap(), "--out", p],
        "linear-chain-K.mtx`, which this run reads",
    );
    // A folder above the model file.
    refused(
        &proj,
        tmp.path(),
        &[
            "branches",
            "--model",
            m,
            "--out",
            tmp.path().to_str().unwrap(),
        ],
        "current directory",
    );
}

#[test]
fn only_empty_folders_and_hbcont_folders_that_hold_nothing_else_are_replaced() {
    let tmp = tempfile::tempdir().unwrap();
    let b = bearing();
    let refuse = |out: &str, words: &str| {
        refused(
            tmp.path(),
            tmp.path(),
            &["branches", "--model", &b, "--no-plots", "--out", out],
            words,
        )
    };
    // A folder of JSON files without the marker.
    let mine = tmp.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("diagram.json"), "{}\n").unwrap();
    let o = mine.to_str().unwrap();
    refuse(o, "no `.hbcont-output` marker");
    // An empty folder is used.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = empty.to_str().unwrap();
    let r = run_in(
        tmp.path(),
        &[
            "branches",
            "--model",
            &b,
            "--no-plots",
            "--max-period",
            "1",
            "--out",
            e,
        ],
    );
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(empty.join("p1.json").is_file() && empty.join(".hbcont-output").is_file());
    // Written by hbcont, then a user's file put in: refused, both kept.
    std::fs::write(empty.join("my-model.json"), "{\"keep\": 1}\n").unwrap();
    refuse(e, "holds `my-model.json`, which hbcont did not write");
    // A folder inside it, or a file the marker lists replaced by a link, is not ours either.
    std::fs::remove_file(empty.join("my-model.json")).unwrap();
    std::fs::create_dir(empty.join("sub")).unwrap();
    refuse(e, "holds `sub`");
    std::fs::remove_dir(empty.join("sub")).unwrap();
    std::fs::remove_file(empty.join("p1.json")).unwrap();
    std::os::unix::fs::symlink(&b, empty.join("p1.json")).unwrap();
    refuse(e, "holds `p1.json`");
    std::fs::remove_file(empty.join("p1.json")).unwrap();
    // The marker of an earlier version, without its list of files.
    std::fs::write(
        empty.join(".hbcont-output"),
        "This folder is written by hbcont and replaced as a whole by the next run into it.\n",
    )
    .unwrap();
    refuse(e, "earlier version");
    // A file, the current directory and its parent.
    let file = tmp.path().join("file");
    std::fs::write(&file, "x").unwrap();
    refused(
        tmp.path(),
        tmp.path(),
        &["branches", "--model", &b, "--out", file.to_str().unwrap()],
        "is not a folder",
    );
    let work = tmp.path().join("work");
    std::fs::create_dir(&work).unwrap();
    std::fs::write(work.join("notes.txt"), "mine").unwrap();
    for out in [".", "..", "./", work.to_str().unwrap()] {
        refused(
            &work,
            tmp.path(),
            &["branches", "--model", &b, "--out", out],
            "current directory",
        );
    }
}

#[test]
fn an_output_link_writes_into_its_target() {
    let tmp = tempfile::tempdir().unwrap();
    let b = bearing();
    let real = tmp.path().join("real");
    std::fs::create_dir(&real).unwrap();
    let link = tmp.path().join("link");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let l = link.to_str().unwrap();
    let run = |period: &str| {
        let r = run_in(
            tmp.path(),
            &[
                "branches",
                "--model",
                &b,
                "--no-plots",
                "--max-period",
                period,
                "--out",
                l,
            ],
        );
        assert!(r.status.success(), "{}", stderr(&r));
    };
    run("2");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(real.join("p2-a.json").is_file());
    // Again through the link, with fewer branches: the target holds the new run, no stale file.
    run("1");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read_link(&link).unwrap(), real);
    assert!(real.join("p1.json").is_file() && !real.join("p2-a.json").exists());
    let names: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names.len(),
        2,
        "only the link and its target remain: {names:?}"
    );
    // A link to nothing is refused, and nothing is created.
    let dangling = tmp.path().join("dangling");
    std::os::unix::fs::symlink(tmp.path().join("nowhere"), &dangling).unwrap();
    refused(
        tmp.path(),
        tmp.path(),
        &[
            "branches",
            "--model",
            &b,
            "--out",
            dangling.to_str().unwrap(),
        ],
        "symbolic link to nothing",
    );
}

/// Every option and value that can be checked is checked before the folder is claimed: a
/// refused run leaves no folder, lock or parent behind.
#[test]
fn refused_options_leave_nothing_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let b = bearing();
    let out = tmp.path().join("a/b/out");
    let o = out.to_str().unwrap();
    let param = ["--param-min", "5", "--param-max", "7", "--omega", "500"];
    let with = |extra: &[&'static str]| -> Vec<String> {
        let mut v: Vec<String> = ["branches", "--model", &b, "--out", o]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            with(&["--param", "/nope"])
                .into_iter()
                .chain(param.iter().map(|s| s.to_string()))
                .collect(),
            "does not point to a number",
        ),
        (
            with(&["--param", "/mass"])
                .into_iter()
                .chain(
                    ["--param-min", "-1", "--param-max", "1", "--omega", "500"]
                        .iter()
                        .map(|s| s.to_string()),
                )
                .collect(),
            "the model with /mass = -1",
        ),
        (
            with(&[
                "--param",
                "/clearance",
                "--param-min=-1e-5",
                "--param-max",
                "1e-5",
                "--omega",
                "500",
            ]),
            "/clearance = -0.00001",
        ),
        (with(&["--omega", "500"]), "--omega given without --param"),
        (
            with(&["--param-min", "1"]),
            "--param-min given without --param",
        ),
        (
            with(&["--param", "/load", "--omega-min", "400"])
                .into_iter()
                .chain(param.iter().map(|s| s.to_string()))
                .collect(),
            "Omega is fixed by --omega",
        ),
        (
            with(&["--param", "/load", "--zones"])
                .into_iter()
                .chain(param.iter().map(|s| s.to_string()))
                .collect(),
            "--zones maps a continuation in Omega",
        ),
        (with(&["--zone-samples", "4"]), "give --zones too"),
        (with(&["--omega-max", "1e308"]), "at most 1e100"),
        (
            with(&[
                "--param",
                "/load",
                "--param-min",
                "-1e308",
                "--param-max",
                "1e308",
                "--omega",
                "500",
            ]),
            "at most 1e100",
        ),
        (
            with(&[
                "--param",
                "/load",
                "--param-min",
                "6",
                "--param-max",
                "6.0000000000001",
                "--omega",
                "500",
            ]),
            "narrower than 1e-9",
        ),
        (with(&["--max-period", "3"]), "--max-period"),
        (with(&["--plot-dof", "z"]), "--plot-dof"),
    ];
    for (args, words) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(tmp.path(), tmp.path(), &args, words);
        assert!(!tmp.path().join("a").exists());
    }
    // The other commands that write folders.
    let plot = tmp.path().join("p/q").display().to_string();
    for (args, words) in [
        (
            vec!["solve", "--model", &b, "--omega", "1e308", "--plot", &plot],
            "at most 1e100",
        ),
        (
            vec!["simulate", "--model", &b, "--omega", "-3", "--plot", &plot],
            "must be a finite number > 0",
        ),
        (
            vec![
                "sweep",
                "--model",
                &b,
                "--omega-min",
                "500",
                "--omega-max",
                "1e300",
                "--out",
                &plot,
            ],
            "at most 1e100",
        ),
        (
            vec![
                "chart",
                "--model",
                &b,
                "--param",
                "/nope",
                "--param-min",
                "1",
                "--param-max",
                "2",
                "--out",
                &plot,
            ],
            "does not point to a number",
        ),
    ] {
        refused(tmp.path(), tmp.path(), &args, words);
    }
}

/// A model file to edit: the two-mass chain with a unilateral spring.
fn two_mass() -> serde_json::Value {
    let text =
        std::fs::read_to_string(root().join("data/models/two-mass-unilateral.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Unphysical but well-formed model files are refused with the pointer of the field, before
/// any folder is claimed.
#[test]
fn unphysical_models_are_refused_at_their_pointer() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("models");
    std::fs::create_dir(&dir).unwrap();
    let mtx = |name: &str, text: &str| std::fs::write(dir.join(name), text).unwrap();
    mtx(
        "big.mtx",
        "%%MatrixMarket matrix coordinate real symmetric\n3 3 1\n1 1 1.0\n",
    );
    mtx(
        "out.mtx",
        "%%MatrixMarket matrix coordinate real general\n% a comment\n2 2 2\n1 1 1.0\n2 3 1.0\n",
    );
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let edits: Vec<(&str, Edit, &str, &str)> = vec![
        (
            "negative",
            Box::new(|v| v["mass"] = serde_json::json!({"diagonal": [1.0, -1.0]})),
            "`/mass/diagonal/1`",
            "positive definite",
        ),
        (
            "indefinite",
            Box::new(|v| v["mass"] = serde_json::json!({"dense": [[1.0, 2.0], [2.0, 1.0]]})),
            "`/mass`",
            "not positive definite",
        ),
        (
            "asymmetric",
            Box::new(|v| v["mass"] = serde_json::json!({"dense": [[1.0, 0.5], [0.2, 1.0]]})),
            "`/mass`",
            "not symmetric",
        ),
        (
            "two-forms",
            Box::new(|v| v["stiffness"]["diagonal"] = serde_json::json!([1.0, 1.0])),
            "`/stiffness`",
            "2 forms at once",
        ),
        (
            "header",
            Box::new(|v| v["stiffness"] = serde_json::json!({"matrix_market": "big.mtx"})),
            "`/stiffness/matrix_market`",
            "`big.mtx` line 2: the matrix is 3 x 3: must be n x n = 2 x 2",
        ),
        (
            "entry",
            Box::new(|v| v["stiffness"] = serde_json::json!({"matrix_market": "out.mtx"})),
            "`/stiffness/matrix_market`",
            "`out.mtx` line 5: index `3`",
        ),
    ];
    let out = tmp.path().join("out");
    for (name, edit, pointer, words) in edits {
        let mut v = two_mass();
        edit(&mut v);
        let f = dir.join(format!("{name}.json"));
        std::fs::write(&f, serde_json::to_string_pretty(&v).unwrap()).unwrap();
        let o = run_in(
            tmp.path(),
            &[
                "branches",
                "--model",
                f.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert!(!o.status.success(), "{name} accepted");
        let e = stderr(&o);
        assert!(
            e.contains(pointer) && e.contains(words),
            "{name}: `{e}` should name {pointer} and say {words}"
        );
        assert!(!out.exists());
    }
    // A ball bearing with a negative clearance, as in the six-field file.
    let mut v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("data/models/bearing.json")).unwrap(),
    )
    .unwrap();
    let at = v["elements"]
        .as_array()
        .unwrap()
        .iter()
        .position(|e| e["type"] == "ball_bearing")
        .unwrap();
    v["elements"][at]["clearance"] = serde_json::json!(-1e-6);
    let f = dir.join("preload.json");
    std::fs::write(&f, serde_json::to_string(&v).unwrap()).unwrap();
    let o = run_in(
        tmp.path(),
        &["solve", "--model", f.to_str().unwrap(), "--omega", "500"],
    );
    assert!(
        stderr(&o).contains(&format!("`/elements/{at}/clearance`")) && stderr(&o).contains(">= 0"),
        "{}",
        stderr(&o)
    );
    // A byte-order mark.
    let mut text = vec![0xef, 0xbb, 0xbf];
    text.extend(std::fs::read(root().join("data/models/two-mass-unilateral.json")).unwrap());
    let f = dir.join("bom.json");
    std::fs::write(&f, text).unwrap();
    let o = run_in(
        tmp.path(),
        &["solve", "--model", f.to_str().unwrap(), "--omega", "0.6"],
    );
    assert!(
        !o.status.success() && stderr(&o).contains("byte-order mark"),
        "{}",
        stderr(&o)
    );
}

/// A damping matrix that is not symmetric is allowed, and the diagram says so.
#[test]
fn an_asymmetric_damping_is_noted() {
    let tmp = tempfile::tempdir().unwrap();
    let mut v = two_mass();
    v["damping"] = serde_json::json!({"dense": [[0.03, -0.02], [-0.03, 0.06]]});
    let f = tmp.path().join("m.json");
    std::fs::write(&f, serde_json::to_string(&v).unwrap()).unwrap();
    let out = tmp.path().join("out");
    let o = run_in(
        tmp.path(),
        &[
            "branches",
            "--model",
            f.to_str().unwrap(),
            "--no-plots",
            "--max-period",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let d: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("diagram.json")).unwrap()).unwrap();
    let notes: Vec<&str> = d["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert!(
        notes.iter().any(
            |n| n.starts_with("/damping is not symmetric (C[0][1] = -0.02 but C[1][0] = -0.03")
        ),
        "{notes:?}"
    );
}

/// The files of one run share its id; two runs that differ have different ids, so a reader
/// that mixed their files can tell; the same run gives the same id.
#[test]
fn the_files_of_a_run_carry_its_id() {
    let tmp = tempfile::tempdir().unwrap();
    let b = bearing();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let ids = |dir: &Path| -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .map(|p| {
                let d: serde_json::Value =
                    serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
                (
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    d["run_id"].as_str().unwrap().to_string(),
                )
            })
            .collect();
        v.sort();
        v
    };
    let run = |range: &str| {
        let r = run_in(
            tmp.path(),
            &[
                "branches",
                "--model",
                &b,
                "--no-plots",
                "--omega-max",
                range,
                "--out",
                o,
            ],
        );
        assert!(r.status.success(), "{}", stderr(&r));
        ids(&out)
    };
    let first = run("1000");
    assert!(first.len() >= 3, "{first:?}");
    assert!(first
        .iter()
        .all(|(_, id)| id == &first[0].1 && id.len() == 16 && id != "0000000000000000"));
    let p1_first = std::fs::read(out.join("p1.json")).unwrap();
    let second = run("990");
    assert_ne!(first[0].1, second[0].1);
    // A reader that opened diagram.json of the second run and p1.json of the first sees two ids.
    let mixed: serde_json::Value = serde_json::from_slice(&p1_first).unwrap();
    let diagram = second.iter().find(|(n, _)| n == "diagram.json").unwrap();
    assert_ne!(mixed["run_id"].as_str().unwrap(), diagram.1);
    assert_eq!(run("1000"), first);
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
