//! Rigid rotor in a deep-groove ball bearing: Hertz contact with radial clearance and
//! ball-passage (varying-compliance) excitation.
//!
//! ```text
//! m x'' + c x' + k_b sum_i G(delta_i)^(3/2) cos(theta_i) = W
//! m y'' + c y' + k_b sum_i G(delta_i)^(3/2) sin(theta_i) = 0
//! delta_i = x cos(theta_i) + y sin(theta_i) - delta_0,  theta_i = 2 pi (i-1)/N_b + Omega t,
//! G(d) = max(d, 0)
//! ```
//!
//! Units: SI (m, kg, N, s). The equations are periodic in `phi = Omega t` with period
//! `2 pi / N_b` (one ball passage). Tangent stiffness with `s_i = (3/2) k_b G(delta_i)^(1/2)`:
//! `K = sum_i s_i [cos^2, sin cos; sin cos, sin^2](theta_i)`.
//!
//! Reference: the rigid-rotor ball-bearing benchmark of Sankaravelu, Noah & Burger (ASME 1994)
//! and its HB-AFT/Floquet study; the exponent, sign and index misprints of the published
//! equations are corrected as in the workspace's model contract.

use serde::Deserialize;

use crate::models::elements::{ball_compressions, bearing_piece, bearing_sums};
use crate::FastPaths;
use crate::{check_positive, HbError, PieceNodes, System};

/// Bearing parameters (SI units), as read from a JSON configuration.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct BearingParams {
    /// Number of balls `N_b` (an integer >= 1).
    pub balls: f64,
    /// Radial clearance `delta_0` (m).
    pub clearance: f64,
    /// Hertz contact stiffness `k_b` (N/m^1.5).
    pub contact_stiffness: f64,
    /// Rotor plus inner-ring mass `m` (kg).
    pub mass: f64,
    /// Radial load `W` along +x (N).
    pub load: f64,
    /// Viscous damping `c` (N s/m).
    pub damping: f64,
}

impl Default for BearingParams {
    /// The published benchmark (model contract, section 1).
    fn default() -> Self {
        Self {
            balls: 9.0,
            clearance: 2.0e-5,
            contact_stiffness: 7.055e9,
            mass: 0.6,
            load: 6.0,
            damping: 200.0,
        }
    }
}

impl BearingParams {
    /// Checks every field: `balls` an integer in `1..=1000`, the others finite and `> 0`.
    ///
    /// # Errors
    /// [`HbError::InvalidParameter`] naming the first offending field and its allowed range.
    pub fn validate(&self) -> Result<(), HbError> {
        let b = self.balls;
        if !(b.is_finite() && b.fract() == 0.0 && (1.0..=1000.0).contains(&b)) {
            return Err(HbError::InvalidParameter {
                field: "balls".into(),
                value: b.to_string(),
                allowed: "an integer from 1 to 1000".into(),
            });
        }
        check_positive("clearance", self.clearance)?;
        check_positive("contact_stiffness", self.contact_stiffness)?;
        check_positive("mass", self.mass)?;
        check_positive("load", self.load)?;
        check_positive("damping", self.damping)?;
        Ok(())
    }
}

/// The bearing rotor as a 2-dof [`System`], `q = (x, y)`.
#[derive(Debug, Clone)]
pub struct Bearing {
    params: BearingParams,
    balls: usize,
    mass: [f64; 4],
    damping: [f64; 4],
    /// cos and sin of the ball offsets `2 pi (i-1) / N_b`.
    offsets: Vec<(f64, f64)>,
}

impl Bearing {
    /// Builds the model after validating the parameters.
    ///
    /// # Errors
    /// As [`BearingParams::validate`].
    pub fn new(params: BearingParams) -> Result<Self, HbError> {
        params.validate()?;
        let balls = params.balls as usize;
        let offsets = (0..balls)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / balls as f64;
                (a.cos(), a.sin())
            })
            .collect();
        let (m, c) = (params.mass, params.damping);
        Ok(Self {
            params,
            balls,
            mass: [m, 0.0, 0.0, m],
            damping: [c, 0.0, 0.0, c],
            offsets,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &BearingParams {
        &self.params
    }

    /// Number of balls `N_b`.
    pub fn balls(&self) -> usize {
        self.balls
    }

    /// Ball-passage period `T_vc = 2 pi / (N_b Omega)` (s).
    pub fn ball_passage_period(&self, omega: f64) -> f64 {
        2.0 * std::f64::consts::PI / (self.balls as f64 * omega)
    }

    /// The force and tangent sums `(fx, fy, kxx, kxy, kyy)` at the cage angle's sine and
    /// cosine (the general model's kernel, so that both give the same bits).
    #[inline(always)]
    fn sums<const TANGENTS: bool>(
        &self,
        sin_cos: (f64, f64),
        q: &[f64],
    ) -> (f64, f64, f64, f64, f64) {
        let p = &self.params;
        bearing_sums::<true, TANGENTS>(
            sin_cos,
            q[0],
            q[1],
            &self.offsets,
            p.clearance,
            p.contact_stiffness,
            1.5,
        )
    }

    /// Static deflection `x` (m, `y = 0`) that balances the load with the balls at `phi = 0`:
    /// the cold-start mean of the harmonic balance.
    pub fn static_deflection(&self) -> f64 {
        let p = &self.params;
        let cosines: Vec<f64> = self.offsets.iter().map(|o| o.0).collect();
        static_deflection_along(&cosines, p.clearance, p.contact_stiffness, 1.5, p.load)
    }
}

/// The deflection `r > clearance` along a load direction at which balls whose directions make
/// the cosines `cosines` with it carry the load `load` (N):
/// `sum_i k_b max(r c_i - clearance, 0)^exponent c_i = load`, by Newton safeguarded with
/// bisection on a bracket that grows until it holds the root.
pub fn static_deflection_along(
    cosines: &[f64],
    clearance: f64,
    contact_stiffness: f64,
    exponent: f64,
    load: f64,
) -> f64 {
    let net = |x: f64| -> (f64, f64) {
        let (mut f, mut df) = (-load, 0.0);
        for &c in cosines {
            let d = x * c - clearance;
            if d > 0.0 {
                if exponent == 1.5 {
                    let g = d.sqrt();
                    f += contact_stiffness * d * g * c;
                    df += 1.5 * contact_stiffness * g * c * c;
                } else {
                    let g = d.powf(exponent - 1.0);
                    f += contact_stiffness * d * g * c;
                    df += exponent * contact_stiffness * g * c * c;
                }
            }
        }
        (f, df)
    };
    if !cosines.iter().any(|c| *c > 0.0) || load.is_nan() || load <= 0.0 {
        return clearance;
    }
    // Bracket: below the clearance there is no force; above, the force grows without bound.
    let (mut lo, mut hi) = (
        clearance,
        clearance + (load / contact_stiffness).powf(1.0 / exponent),
    );
    for _ in 0..2000 {
        if net(hi).0 >= 0.0 {
            break;
        }
        hi = clearance + 2.0 * (hi - clearance);
    }
    let mut x = hi;
    for _ in 0..200 {
        let (f, df) = net(x);
        if f > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let newton = x - f / df;
        x = if df > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (hi - lo) <= 1e-15 * hi || f == 0.0 {
            break;
        }
    }
    x
}

impl System for Bearing {
    fn ndof(&self) -> usize {
        2
    }
    fn mass(&self) -> &[f64] {
        &self.mass
    }
    fn damping(&self) -> &[f64] {
        &self.damping
    }
    fn phase_period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.balls as f64
    }
    fn force(&self, phi: f64, q: &[f64], qd: &[f64], f: &mut [f64]) {
        self.force_at(phi, phi.sin_cos(), q, qd, f);
    }
    fn switching_count(&self) -> usize {
        self.balls
    }
    /// The ball compressions `delta_i` (m): contact is gained or lost where one changes sign.
    fn switching(&self, phi: f64, q: &[f64], out: &mut [f64]) {
        self.switching_at(phi, phi.sin_cos(), q, out);
    }
    fn excitation(&self, _phi: f64, f: &mut [f64]) {
        f[0] = self.params.load;
        f[1] = 0.0;
    }
    fn force_and_tangents(
        &self,
        phi: f64,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    ) {
        self.force_and_tangents_at(phi, phi.sin_cos(), q, qd, f, kq, kqd);
    }
    fn fast_paths(&self) -> Option<&dyn FastPaths> {
        Some(self)
    }
}

impl FastPaths for Bearing {
    fn force_at(&self, _phi: f64, sin_cos: (f64, f64), q: &[f64], _qd: &[f64], f: &mut [f64]) {
        let (fx, fy, ..) = self.sums::<false>(sin_cos, q);
        f[0] = fx;
        f[1] = fy;
    }
    fn switching_at(&self, _phi: f64, sin_cos: (f64, f64), q: &[f64], out: &mut [f64]) {
        let offsets = &self.offsets;
        ball_compressions(sin_cos, q[0], q[1], offsets, self.params.clearance, out);
    }
    fn force_and_tangents_at(
        &self,
        _phi: f64,
        sin_cos: (f64, f64),
        q: &[f64],
        _qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        _kqd: &mut [f64],
    ) {
        let (fx, fy, kxx, kxy, kyy) = self.sums::<true>(sin_cos, q);
        f[0] = fx;
        f[1] = fy;
        kq[0] = kxx;
        kq[1] = kxy;
        kq[2] = kxy;
        kq[3] = kyy;
    }
    /// Every ball out of contact.
    fn vanishes_on(&self, positive: &[bool]) -> bool {
        positive.iter().all(|p| !p)
    }
    /// The balls in contact on the piece, many nodes at once (the general model's kernel).
    fn piece_forces(
        &self,
        nodes: &PieceNodes,
        tangents: bool,
        f: &mut [f64],
        kq: &mut [f64],
        _kqd: &mut [f64],
    ) -> bool {
        let p = &self.params;
        let law = (p.clearance, p.contact_stiffness, 1.5);
        let (offsets, active) = (&self.offsets, nodes.positive);
        if tangents {
            bearing_piece::<true, true>(nodes, (0, 1, 2), offsets, active, law, f, kq);
        } else {
            bearing_piece::<true, false>(nodes, (0, 1, 2), offsets, active, law, f, kq);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn bearing() -> Bearing {
        Bearing::new(BearingParams::default()).unwrap()
    }

    proptest! {
        /// The tangent stiffness against central differences of the force, over states where
        /// no, some or all balls are in contact.
        #[test]
        fn tangent_matches_central_differences(
            phi in 0.0..std::f64::consts::TAU,
            x in -3.0e-5..4.0e-5f64,
            y in -3.0e-5..3.0e-5f64,
        ) {
            let b = bearing();
            let (mut f, mut k, mut kd) = ([0.0; 2], [0.0; 4], [0.0; 4]);
            b.force_and_tangents(phi, &[x, y], &[0.0; 2], &mut f, &mut k, &mut kd);
            let mut f2 = [0.0; 2];
            b.force(phi, &[x, y], &[0.0; 2], &mut f2);
            prop_assert_eq!(f, f2);
            let h = 1e-10;
            for j in 0..2 {
                let (mut qp, mut qm) = ([x, y], [x, y]);
                qp[j] += h;
                qm[j] -= h;
                let (mut fp, mut fm) = ([0.0; 2], [0.0; 2]);
                b.force(phi, &qp, &[0.0; 2], &mut fp);
                b.force(phi, &qm, &[0.0; 2], &mut fm);
                for i in 0..2 {
                    let fd = (fp[i] - fm[i]) / (2.0 * h);
                    // G^(3/2) has a square-root second derivative at contact onset: the
                    // central difference is accurate to about k_b h^(1/2) there.
                    let tol = 1e-6 * k[i * 2 + j].abs() + 1.5 * 7.055e9 * h.sqrt();
                    prop_assert!((fd - k[i * 2 + j]).abs() <= tol, "K[{i}{j}] {} vs fd {}", k[i*2+j], fd);
                }
            }
        }
    }

    #[test]
    fn static_deflection_balances_the_load() {
        let b = bearing();
        let x = b.static_deflection();
        let mut f = [0.0; 2];
        b.force(0.0, &[x, 0.0], &[0.0; 2], &mut f);
        assert!((f[0] - 6.0).abs() < 1e-9, "{}", f[0]);
        assert!(x > 2.0e-5 && x < 2.2e-5);
    }

    #[test]
    fn validation_names_the_field() {
        for (field, p) in [
            (
                "balls",
                BearingParams {
                    balls: 0.0,
                    ..Default::default()
                },
            ),
            (
                "balls",
                BearingParams {
                    balls: 2.5,
                    ..Default::default()
                },
            ),
            (
                "clearance",
                BearingParams {
                    clearance: -1.0,
                    ..Default::default()
                },
            ),
            (
                "contact_stiffness",
                BearingParams {
                    contact_stiffness: f64::NAN,
                    ..Default::default()
                },
            ),
            (
                "mass",
                BearingParams {
                    mass: 0.0,
                    ..Default::default()
                },
            ),
            (
                "load",
                BearingParams {
                    load: f64::INFINITY,
                    ..Default::default()
                },
            ),
            (
                "damping",
                BearingParams {
                    damping: -200.0,
                    ..Default::default()
                },
            ),
        ] {
            match Bearing::new(p) {
                Err(HbError::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
