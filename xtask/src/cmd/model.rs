//! `cargo xtask model chain --n N`: generated example models, written as a model file with
//! its matrices in Matrix Market files (the way finite-element programs export them).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use crate::io::Staging;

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

/// The chain's physical constants: the default bearing's rotor (0.6 kg, 200 N s/m to ground,
/// 6 N of load) split into `n` equal masses, neighbours joined by springs `1e7 n` N/m (so
/// that the chain's series stiffness stays about 1e7 N/m, near the bearing's contact
/// stiffness at its load) with dampers `1e-5` s times the spring. `n = 1` is the default
/// bearing itself.
pub struct Chain {
    /// Masses.
    pub n: usize,
}

impl Chain {
    /// Total mass (kg).
    pub const MASS: f64 = 0.6;
    /// Total damping to ground (N s/m).
    pub const GROUND_DAMPING: f64 = 200.0;
    /// The load on the first mass, along x (N).
    pub const LOAD: f64 = 6.0;
    /// Coupling spring per mass count (N/m): `k = 1e7 n`.
    pub const COUPLING: f64 = 1e7;
    /// Coupling damper over spring (s).
    pub const COUPLING_DAMPING: f64 = 1e-5;

    /// Index of dof `x_i` (`i` from 0) and `y_i` is the next.
    fn x(i: usize) -> usize {
        2 * i
    }

    /// The lower triangle of the symmetric stiffness (`ground = 0`) or damping matrix:
    /// `(row, column, value)`, 0-based, row >= column, by row then column.
    pub fn lower(&self, coupling: f64, ground: f64) -> Vec<(usize, usize, f64)> {
        let n = self.n;
        let mut v = Vec::new();
        for i in 0..n {
            let neighbours = usize::from(i > 0) + usize::from(i + 1 < n);
            for axis in 0..2 {
                let d = Self::x(i) + axis;
                if i > 0 {
                    v.push((d, Self::x(i - 1) + axis, -coupling));
                }
                let diag = neighbours as f64 * coupling + ground;
                v.push((d, d, diag));
            }
        }
        v.retain(|e| e.2 != 0.0);
        v.sort_by_key(|&(r, c, _)| (r, c));
        v
    }

    /// `K` (N/m).
    pub fn stiffness(&self) -> Vec<(usize, usize, f64)> {
        self.lower(Self::COUPLING * self.n as f64, 0.0)
    }

    /// `C` (N s/m).
    pub fn damping(&self) -> Vec<(usize, usize, f64)> {
        let k = Self::COUPLING * self.n as f64;
        self.lower(
            Self::COUPLING_DAMPING * k,
            Self::GROUND_DAMPING / self.n as f64,
        )
    }

    /// The model file, its matrices in the Matrix Market files `k_file` and `c_file`.
    pub fn model_file(&self, k_file: &str, c_file: &str) -> serde_json::Value {
        let n = self.n;
        let dofs: Vec<String> = (1..=n)
            .flat_map(|i| [format!("x{i}"), format!("y{i}")])
            .collect();
        serde_json::json!({
            "schema": "hbcont.model",
            "schema_version": 1,
            "name": format!(
                "chain of {n} masses (x and y each), loaded on the first, ball bearing on the last"
            ),
            "dofs": dofs,
            "mass": { "diagonal": vec![Self::MASS / n as f64; 2 * n] },
            "damping": { "matrix_market": c_file },
            "stiffness": { "matrix_market": k_file },
            "excitation": { "constant": { "x1": Self::LOAD } },
            "elements": [{
                "type": "ball_bearing",
                "dofs": [format!("x{n}"), format!("y{n}")],
                "balls": 9,
                "clearance": 2e-5,
                "contact_stiffness": 7.055e9
            }],
            "omega": { "min": 480.0, "max": 1000.0, "unit": "rad/s" }
        })
    }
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
    let mut staging = Staging::claim(&out)?;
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
    let mut text = serde_json::to_string_pretty(&chain.model_file(&k_file, &c_file))?;
    text.push('\n');
    let model = out.join(format!("chain-{n}.json"));
    staging.write(&model, text.as_bytes())?;
    staging.commit()?;
    println!("{}", model.display());
    Ok(())
}
