//! The installed command runs from any directory: the default bearing is built in, and it is
//! the repository's `data/bearing.json` byte for byte (the same files from an empty directory
//! as from the repository).

use std::path::Path;
use std::process::Command;

fn hbcont(cwd: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hbcont"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("hbcont runs")
}

#[test]
fn the_default_diagram_from_an_empty_directory() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let empty = tempfile::tempdir().unwrap();
    let o = hbcont(
        empty.path(),
        &["branches", "--max-period", "1", "--no-plots"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let here = empty.path().join("out/branches");
    let from_repo = tempfile::tempdir().unwrap();
    let there = from_repo.path().join("out");
    let r = hbcont(
        &root,
        &[
            "branches",
            "--max-period",
            "1",
            "--no-plots",
            "--out",
            there.to_str().unwrap(),
        ],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for f in ["diagram.json", "p1.json", ".hbcont-output"] {
        let (a, b) = (
            std::fs::read(here.join(f)).unwrap(),
            std::fs::read(there.join(f)).unwrap(),
        );
        assert!(
            a == b,
            "{f} differs between the built-in and the repository's bearing"
        );
    }
    // One orbit, printed.
    let s = hbcont(empty.path(), &["solve", "--omega", "500", "--json"]);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let point: serde_json::Value = serde_json::from_slice(&s.stdout).unwrap();
    assert!(point["multipliers"].is_array(), "{point}");
}

/// A reader that closes the output early (`hbcont solve | head -1`) ends the command quietly,
/// not with a panic.
#[test]
fn a_closed_pipe_ends_the_command_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hbcont"))
        .args(["solve", "--omega", "500"])
        .current_dir(tempfile::tempdir().unwrap().path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && !err.contains("panicked"), "{err}");
}
