//! Shared helpers of the cross-crate tests: the reference values copied into `data/reference/`.

use serde::Deserialize;

/// One dof's coefficients in the plain convention.
#[derive(Debug, Clone, Deserialize)]
pub struct Coeffs {
    /// Mean (m).
    pub mean: f64,
    /// Cosine coefficients, harmonics 1.. (m).
    pub cos: Vec<f64>,
    /// Sine coefficients, harmonics 1.. (m).
    pub sin: Vec<f64>,
}

/// A set of reference coefficients.
#[derive(Debug, Clone, Deserialize)]
pub struct RefSet {
    /// x coefficients.
    pub x: Coeffs,
    /// y coefficients, when given.
    pub y: Option<Coeffs>,
}

/// The period-1 reference at Omega = 500 rad/s.
#[derive(Debug, Clone, Deserialize)]
pub struct Reference {
    /// The published (paper-preset) values.
    pub published: RefSet,
    /// The independently converged values.
    pub converged: RefSet,
}

/// Loads `data/reference/p1-omega500.json` (embedded at compile time).
pub fn p1_omega500() -> Reference {
    serde_json::from_str(include_str!("../data/reference/p1-omega500.json")).expect("reference file parses")
}
