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

use hb_core::models::{Bearing, BearingParams};
use hb_core::{newton, HarmonicBalance, Orbit, Preset};

/// The default bearing's period-1 orbit at `omega` from a cold start.
pub fn bearing_p1(preset: Preset, omega: f64) -> (HarmonicBalance<Bearing>, Orbit) {
    let bearing = Bearing::new(BearingParams::default()).unwrap();
    let x0 = bearing.static_deflection();
    let mut hb = HarmonicBalance::new(bearing, 1, preset.discretisation(1)).unwrap();
    let mut p = vec![0.0; hb.layout().len()];
    p[hb.layout().mean(0)] = x0;
    newton::solve(&mut hb, &mut p, omega, &Default::default()).unwrap();
    let orbit = newton::orbit(&hb, &p, omega);
    (hb, orbit)
}
