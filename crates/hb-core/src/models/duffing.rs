//! Forced, damped Duffing oscillator (1 dof):
//!
//! ```text
//! m x'' + c x' + k x + k3 x^3 = F cos(Omega t)
//! ```
//!
//! Units: any consistent set (SI by default). Periodic in `phi = Omega t` with period `2 pi`.
//! Reference: Kovacic & Brennan, *The Duffing Equation* (Wiley 2011), ch. 4 (frequency response
//! by single-harmonic balance).

use serde::Deserialize;

use crate::{check_positive, HbError, System};

/// Duffing parameters.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DuffingParams {
    /// Mass `m` (kg), > 0.
    pub mass: f64,
    /// Viscous damping `c` (N s/m), > 0.
    pub damping: f64,
    /// Linear stiffness `k` (N/m), finite.
    pub stiffness: f64,
    /// Cubic stiffness `k3` (N/m^3), finite.
    pub cubic: f64,
    /// Forcing amplitude `F` (N), finite.
    pub force: f64,
}

impl Default for DuffingParams {
    fn default() -> Self {
        Self {
            mass: 1.0,
            damping: 0.05,
            stiffness: 1.0,
            cubic: 0.1,
            force: 0.1,
        }
    }
}

/// The Duffing oscillator as a 1-dof [`System`].
#[derive(Debug, Clone)]
pub struct Duffing {
    p: DuffingParams,
    m: [f64; 1],
    c: [f64; 1],
}

impl Duffing {
    /// Builds the model.
    ///
    /// # Errors
    /// [`HbError::InvalidParameter`] when `mass` or `damping` is not finite and positive, or
    /// another field is not finite.
    pub fn new(p: DuffingParams) -> Result<Self, HbError> {
        check_positive("mass", p.mass)?;
        check_positive("damping", p.damping)?;
        for (name, v) in [
            ("stiffness", p.stiffness),
            ("cubic", p.cubic),
            ("force", p.force),
        ] {
            if !v.is_finite() {
                return Err(HbError::InvalidParameter {
                    field: name.into(),
                    value: v.to_string(),
                    allowed: "a finite number".into(),
                });
            }
        }
        Ok(Self {
            p,
            m: [p.mass],
            c: [p.damping],
        })
    }
    /// The parameters.
    pub fn params(&self) -> &DuffingParams {
        &self.p
    }
}

impl System for Duffing {
    fn ndof(&self) -> usize {
        1
    }
    fn mass(&self) -> &[f64] {
        &self.m
    }
    fn damping(&self) -> &[f64] {
        &self.c
    }
    fn phase_period(&self) -> f64 {
        std::f64::consts::TAU
    }
    fn force(&self, _phi: f64, q: &[f64], _qd: &[f64], f: &mut [f64]) {
        let x = q[0];
        f[0] = self.p.stiffness * x + self.p.cubic * x * x * x;
    }
    fn excitation(&self, phi: f64, f: &mut [f64]) {
        f[0] = self.p.force * phi.cos();
    }
    fn force_and_tangents(
        &self,
        phi: f64,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        _kqd: &mut [f64],
    ) {
        self.force(phi, q, qd, f);
        kq[0] = self.p.stiffness + 3.0 * self.p.cubic * q[0] * q[0];
    }
}
