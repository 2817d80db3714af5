//! `cargo xtask model chain --n N`: generated example models, written as a model file with
//! its matrices in Matrix Market files (the way finite-element programs export them).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use hb_core::models::Chain;

use hbcont::io::Staging;

/// Options of `model`.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// Which model.
    #[command(subcommand)]
    pub kind: ModelKind,
}

/// The generated models.
#[derive(Debug, clap::Subcommand)]
pub enum ModelKind {
    /// A chain of `n` point masses (x and y each) joined by springs and dampers, damped to
    /// ground, loaded on the first mass, with the default ball bearing on the last.
    Chain(ChainArgs),
}

/// Options of `model chain`.
#[derive(Debug, clap::Args)]
pub struct ChainArgs {
    /// Number of masses, 1 to 5000 (2 n dofs).
    #[arg(long, value_parser = super::count, allow_negative_numbers = true)]
    pub n: usize,
    /// Output folder (default `data/models/chain-N`), replaced as one unit.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The model file of `chain`, its matrices in the Matrix Market files `k_file` and `c_file`.
pub fn chain_model_file(chain: &Chain, k_file: &str, c_file: &str) -> serde_json::Value {
    let n = chain.n;
    let b = chain.bearing();
    serde_json::json!({
        "schema": "hbcont.model",
        "schema_version": 1,
        "name": format!(
            "chain of {n} masses (x and y each), loaded on the first, ball bearing on the last"
        ),
        "dofs": chain.dof_names(),
        "mass": { "diagonal": vec![Chain::MASS / n as f64; 2 * n] },
        "damping": { "matrix_market": c_file },
        "stiffness": { "matrix_market": k_file },
        "excitation": { "constant": { "x1": Chain::LOAD } },
        "elements": [{
            "type": "ball_bearing",
            "dofs": [format!("x{n}"), format!("y{n}")],
            "balls": b.balls as usize,
            "clearance": b.clearance,
            "contact_stiffness": b.contact_stiffness
        }],
        "omega": { "min": 480.0, "max": 1000.0, "unit": "rad/s" }
    })
}

/// A symmetric matrix's lower triangle as Matrix Market text (1-based).
pub fn matrix_market(size: usize, lower: &[(usize, usize, f64)], comment: &str) -> String {
    let mut s = String::from("%%MatrixMarket matrix coordinate real symmetric\n");
    for line in comment.lines() {
        let _ = writeln!(s, "% {line}");
    }
    let _ = writeln!(s, "{size} {size} {}", lower.len());
    for &(r, c, v) in lower {
        // `{:e}` is the shortest text that reads back as the same number.
        let _ = writeln!(s, "{} {} {v:e}", r + 1, c + 1);
    }
    s
}

/// Runs `model`.
pub fn run(args: &ModelArgs) -> Result<()> {
    match &args.kind {
        ModelKind::Chain(a) => chain(a),
    }
}

fn chain(args: &ChainArgs) -> Result<()> {
    if !(1..=5000).contains(&args.n) {
        bail!("invalid --n {}: must be an integer from 1 to 5000", args.n);
    }
    let n = args.n;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("data/models").join(format!("chain-{n}")));
    let chain = Chain { n };
    let (k_file, c_file) = (format!("chain-{n}-K.mtx"), format!("chain-{n}-C.mtx"));
    let staging = Staging::claim(&out, &[])?;
    let note = format!(
        "chain of {n} masses, x and y each (dofs x1, y1, x2, ...), written by `cargo xtask model chain --n {n}`"
    );
    staging.write(
        &out.join(&k_file),
        matrix_market(2 * n, &chain.stiffness(), &format!("K (N/m) of the {note}")).as_bytes(),
    )?;
    staging.write(
        &out.join(&c_file),
        matrix_market(2 * n, &chain.damping(), &format!("C (N s/m) of the {note}")).as_bytes(),
    )?;
    let mut text = serde_json::to_string_pretty(&chain_model_file(&chain, &k_file, &c_file))?;
    text.push('\n');
    let model = out.join(format!("chain-{n}.json"));
    staging.write(&model, text.as_bytes())?;
    staging.commit()?;
    println!("{}", model.display());
    Ok(())
}
