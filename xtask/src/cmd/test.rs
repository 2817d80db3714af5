//! `cargo xtask test`: the whole test suite on a fresh machine: the Rust tests, then the
//! Python package built and tested in a virtual environment of its own.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};

/// Options of `test`.
#[derive(Debug, clap::Args)]
pub struct TestArgs {
    /// Only the Rust tests (`cargo test --workspace --release`).
    #[arg(long, conflicts_with = "python_only")]
    pub rust_only: bool,
    /// Only the Python tests.
    #[arg(long)]
    pub python_only: bool,
    /// The Python interpreter that makes the virtual environment (CPython >= 3.9).
    #[arg(long, default_value = "python3")]
    pub python: String,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Runs `cmd` in the workspace root, failing with `what` when it does not succeed.
fn step(cmd: &mut Command, what: &str) -> Result<()> {
    log::info!("{what}: {cmd:?}");
    eprintln!("== {what}");
    let status = cmd
        .current_dir(root())
        .status()
        .with_context(|| format!("{what}: cannot start {:?}", cmd.get_program()))?;
    if !status.success() {
        bail!("{what} failed ({status})");
    }
    Ok(())
}

/// Runs `test`: `cargo test --workspace --release`; then a virtual environment in
/// `target/python-venv` with `python/requirements-test.txt` from the package index, the
/// package built from `python/` (maturin) into it, and `pytest python/tests` against this
/// very command line (`HBCONT_XTASK`).
pub fn run(a: &TestArgs) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    if !a.python_only {
        step(
            // --release: the tests share the optimised build of the command line that runs
            // them (and the Python extension's), instead of compiling everything again.
            Command::new(&cargo).args(["test", "--workspace", "--release"]),
            "Rust tests",
        )?;
    }
    if a.rust_only {
        return Ok(());
    }
    let venv = root().join("target").join("python-venv");
    let py = venv.join("bin").join("python");
    if !py.exists() {
        step(
            Command::new(&a.python).args(["-m", "venv"]).arg(&venv),
            "Python virtual environment",
        )?;
    }
    step(
        Command::new(&py).args([
            "-m",
            "pip",
            "install",
            "-q",
            "-r",
            "python/requirements-test.txt",
        ]),
        "Python test requirements",
    )?;
    step(
        Command::new(&py).args([
            "-m",
            "pip",
            "install",
            "-q",
            "--no-build-isolation",
            "--force-reinstall",
            "--no-deps",
            "./python",
        ]),
        "the Python package",
    )?;
    // `cargo test --release` may relink this very binary (dev-dependencies change the
    // features of shared crates): Linux then names the running file "... (deleted)", and the
    // fresh one, built from the same sources, is at the original path.
    let exe = std::env::current_exe().context("the path of this command line")?;
    let exe = match exe.to_str().and_then(|s| s.strip_suffix(" (deleted)")) {
        Some(fresh) => PathBuf::from(fresh),
        None => exe,
    };
    step(
        Command::new(&py)
            .args(["-m", "pytest", "-q", "python/tests"])
            .env("HBCONT_XTASK", exe),
        "Python tests",
    )
}
