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
    serde_json::from_str(include_str!("../data/reference/p1-omega500.json"))
        .expect("reference file parses")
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

use cont::branches::{Branch, BranchEnd, SpecialKind};
use cont::stability::{orbit_stability, StabilitySettings};
use hb_core::first_order::FirstOrder;
use hb_core::System;
use nalgebra::Complex;

/// `int_0^T trace A(t) dt` along an orbit (trapezoidal rule on 512 samples; exact for a
/// model without velocity-dependent forces, whose trace is constant).
pub fn liouville<S: System>(system: &S, orbit: &Orbit) -> f64 {
    let n = system.ndof();
    let mut form = FirstOrder::new(system, orbit.omega).unwrap();
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    let steps = 512;
    let dt = orbit.duration() / steps as f64;
    let mut sum = 0.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        orbit.eval(t, &mut q, &mut qd);
        form.tangents(orbit.omega * t, &q, &qd);
        sum += form.trace();
    }
    sum * dt
}

/// The reusable branch-invariant checker: points in continuation order, every `stable` flag
/// agreeing with its multipliers, residuals small, and every special point lying between its
/// neighbours and satisfying its test function to tolerance.
///
/// # Panics
/// On the first violated invariant, with a message naming it.
pub fn check_branch<S: System>(name: &str, system: &S, b: &Branch, omega_range: (f64, f64)) {
    assert!(b.points.len() >= 2, "{name}: at least two points");
    for (i, w) in b.points.windows(2).enumerate() {
        assert!(
            w[1].point.arclength > w[0].point.arclength,
            "{name}: arclength increases at point {i}"
        );
    }
    let hsu = StabilitySettings {
        cross_check: false,
        ..StabilitySettings::paper()
    };
    for (i, p) in b.points.iter().enumerate() {
        // The stable flag against the other method (Hsu's products, first order, error about
        // 1e-3): wherever Hsu's leading modulus is clearly off the unit circle, they agree.
        let other = orbit_stability(system, &p.orbit, &hsu).unwrap();
        let lead = other.multipliers.leading().norm();
        if (lead - 1.0).abs() > 5e-3 {
            assert_eq!(
                p.stability.stable(),
                lead < 1.0,
                "{name}: point {i} stable flag vs Hsu's |mu| = {lead}"
            );
        }
        assert!(
            p.point.residual_norm < 1e-8,
            "{name}: point {i} residual {}",
            p.point.residual_norm
        );
        let w = p.omega();
        assert!(
            w >= omega_range.0 - 1e-9 && w <= omega_range.1 + 1e-9,
            "{name}: point {i} Omega {w} in range"
        );
        assert!(p.point.u.iter().all(|v| v.is_finite()));
        // Liouville: det M = exp(int_0^T trace A dt), trace A from the model's M, C, G and the
        // velocity tangent along the orbit (trapezoidal rule, 512 samples).
        let det = p
            .stability
            .monodromy
            .as_ref()
            .expect("the branches checked here are of small models, with the full monodromy")
            .determinant();
        let expect = liouville(system, &p.orbit).exp();
        assert!(
            (det / expect - 1.0).abs() < 1e-8,
            "{name}: point {i} det M {det} vs {expect}"
        );
    }
    for s in &b.specials {
        assert!(s.located, "{name}: {:?} at {} located", s.kind, s.omega);
        let (a, c) = (
            &b.points[s.after],
            &b.points[(s.after + 1).min(b.points.len() - 1)],
        );
        let (lo, hi) = (
            a.point.arclength.min(c.point.arclength),
            a.point.arclength.max(c.point.arclength),
        );
        let sa = s.at.point.arclength;
        assert!(
            sa >= lo - 1e-9 && sa <= hi + 1e-9,
            "{name}: {:?} at {} lies between its neighbours",
            s.kind,
            s.omega
        );
        // In Omega too, except for a fold: there Omega is extremal and may exceed both neighbours.
        let (wlo, whi) = (a.omega().min(c.omega()), a.omega().max(c.omega()));
        if s.kind != SpecialKind::Fold {
            assert!(
                s.omega >= wlo - 1e-6 && s.omega <= whi + 1e-6,
                "{name}: {:?} Omega {} in [{wlo}, {whi}]",
                s.kind,
                s.omega
            );
        } else {
            assert!(
                s.omega >= wlo - 1.0 && s.omega <= whi + 1.0,
                "{name}: fold Omega {} near [{wlo}, {whi}]",
                s.omega
            );
        }
        match s.kind {
            SpecialKind::PeriodDoubling => {
                assert!(
                    (s.multiplier + 1.0).norm() < 1e-6,
                    "{name}: PD multiplier {}",
                    s.multiplier
                )
            }
            SpecialKind::NeimarkSacker => {
                assert!(
                    (s.multiplier.norm() - 1.0).abs() < 1e-6 && s.multiplier.im > 0.0,
                    "{name}: NS multiplier {}",
                    s.multiplier
                );
                // The monodromy is real: the conjugate of the critical multiplier is one too,
                // at the angle -angle.
                let conj = Complex::from_polar(1.0, -s.angle.unwrap());
                assert!(
                    s.at.stability
                        .multipliers
                        .values
                        .iter()
                        .any(|m| (m - conj).norm() < 1e-6),
                    "{name}: NS angle {} has its conjugate among the multipliers",
                    s.angle.unwrap()
                );
            }
            SpecialKind::Fold => {
                assert!(
                    s.at.point.tangent_lambda().abs() < 1e-3,
                    "{name}: fold tangent {}",
                    s.at.point.tangent_lambda()
                )
            }
            SpecialKind::BranchPoint => {}
        }
    }
    if let BranchEnd::Failed(e) = &b.end {
        panic!("{name}: continuation failed: {e}");
    }
}
