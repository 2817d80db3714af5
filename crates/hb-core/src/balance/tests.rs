//! The balance against finite differences, the dedicated models and its own identities.

use super::*;
use crate::models::{Bearing, BearingParams, Duffing, DuffingParams};
use crate::testing::lcg;
use proptest::prelude::*;

/// A 2-dof test model with velocity-dependent, parametric and coupled forces:
/// `f = [k (1 + e cos phi) x + g x'|x'| + a x y^2, k y + b x'^2 y + a x^2 y]`.
#[derive(Debug, Clone)]
struct Coupled;
impl System for Coupled {
    fn ndof(&self) -> usize {
        2
    }
    fn mass(&self) -> &[f64] {
        &[1.0, 0.2, 0.2, 2.0]
    }
    fn damping(&self) -> &[f64] {
        &[0.1, 0.0, 0.03, 0.2]
    }
    fn phase_period(&self) -> f64 {
        std::f64::consts::TAU
    }
    fn velocity_dependent(&self) -> bool {
        true
    }
    fn force(&self, phi: f64, q: &[f64], qd: &[f64], f: &mut [f64]) {
        let (x, y, u, v) = (q[0], q[1], qd[0], qd[1]);
        f[0] = 3.0 * (1.0 + 0.4 * phi.cos()) * x + 0.7 * u * u.abs() + 0.5 * x * y * y + 0.1 * v;
        f[1] = 2.0 * y + 0.3 * u * u * y + 0.5 * x * x * y;
    }
    fn excitation(&self, phi: f64, f: &mut [f64]) {
        f[0] = 0.2 + phi.sin();
        f[1] = 0.1 * (2.0 * phi).cos();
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
        self.force(phi, q, qd, f);
        let (x, y, u) = (q[0], q[1], qd[0]);
        kq.copy_from_slice(&[
            3.0 * (1.0 + 0.4 * phi.cos()) + 0.5 * y * y,
            x * y,
            x * y,
            2.0 + 0.3 * u * u + 0.5 * x * x,
        ]);
        kqd.copy_from_slice(&[1.4 * u.abs(), 0.1, 0.6 * u * y, 0.0]);
    }
}

/// Central-difference Jacobian and dR/dOmega of `hb` at `(p, omega)`.
fn fd_jacobian<S: System>(
    hb: &mut HarmonicBalance<S>,
    p: &[f64],
    omega: f64,
    h: f64,
) -> (DMatrix<f64>, Vec<f64>) {
    let n = p.len();
    let mut jac = DMatrix::zeros(n, n);
    let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
    for j in 0..n {
        let (mut pp, mut pm) = (p.to_vec(), p.to_vec());
        pp[j] += h;
        pm[j] -= h;
        hb.residual(&pp, omega, &mut rp);
        hb.residual(&pm, omega, &mut rm);
        for i in 0..n {
            jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
        }
    }
    let hw = 1e-6 * omega;
    hb.residual(p, omega + hw, &mut rp);
    hb.residual(p, omega - hw, &mut rm);
    let dw = rp
        .iter()
        .zip(&rm)
        .map(|(a, b)| (a - b) / (2.0 * hw))
        .collect();
    (jac, dw)
}

fn analytic<S: System>(
    hb: &mut HarmonicBalance<S>,
    p: &[f64],
    omega: f64,
) -> (DMatrix<f64>, Vec<f64>) {
    let n = p.len();
    let (mut r, mut dw, mut jac) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
    hb.residual_and_jacobian(p, omega, &mut r, &mut jac, &mut dw);
    let mut r2 = vec![0.0; n];
    hb.residual(p, omega, &mut r2);
    assert_eq!(r, r2, "residual_and_jacobian and residual agree");
    (jac, dw)
}

/// Column-wise relative comparison: `|J_a - J_fd|` per column against `rtol |J_a| + atol`.
fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, rtol: f64, atol: f64) {
    let scale = a.amax();
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            let d = (a[(i, j)] - b[(i, j)]).abs();
            assert!(
                d <= rtol * scale + atol,
                "J[{i},{j}] analytic {} fd {} (scale {scale})",
                a[(i, j)],
                b[(i, j)]
            );
        }
    }
}

/// The analytic Jacobian and `dR/dOmega` of `system` against central differences at random
/// states, for each `(period, harmonics, samples)`.
fn jacobian_matches_fd<S: System + Clone>(
    system: &S,
    cases: &[(usize, usize, usize)],
    omega: f64,
    mut seed: u64,
) {
    for &(period, h, n) in cases {
        let disc = Discretisation::sampled(h, n);
        let mut hb = HarmonicBalance::new(system.clone(), period, disc).unwrap();
        let p: Vec<f64> = (0..hb.layout().len()).map(|_| lcg(&mut seed)).collect();
        let (ja, dwa) = analytic(&mut hb, &p, omega);
        let (jf, dwf) = fd_jacobian(&mut hb, &p, omega, 1e-6);
        assert_close(&ja, &jf, 1e-7, 1e-7);
        for (a, f) in dwa.iter().zip(&dwf) {
            assert!(
                (a - f).abs() < 1e-6 * (1.0 + a.abs()),
                "dR/dOmega {a} vs {f}"
            );
        }
    }
}

#[test]
fn velocity_dependent_jacobian_matches_central_differences() {
    jacobian_matches_fd(
        &Coupled,
        &[(1, 1, 3), (1, 2, 5), (2, 3, 8), (1, 5, 16)],
        1.3,
        11,
    );
}

/// A general model with every linear term (`K`, gyroscopic `Omega G`, `Omega^2`-scaled
/// unbalance) and smooth elements (cubic, modulated linear, friction): analytic Jacobian
/// and `dR/dOmega` against central differences.
#[test]
fn general_model_jacobian_and_domega_match_central_differences() {
    use crate::models::general::{Element, Harmonic, Law, Model, ModelParts};
    let model = Model::new(ModelParts {
        dofs: vec!["x".into(), "y".into(), "z".into()],
        mass: crate::models::Matrix::from(vec![2.0, 0.1, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 1.5]),
        damping: crate::models::Matrix::from(vec![
            0.05, 0.0, 0.0, 0.0, 0.08, 0.01, 0.0, 0.01, 0.03,
        ]),
        stiffness: Some(crate::models::Matrix::from(vec![
            3.0, -1.0, 0.0, -1.0, 2.0, -0.5, 0.0, -0.5, 1.0,
        ])),
        gyroscopic: Some(crate::models::Matrix::from(vec![
            0.0, 0.4, 0.0, -0.4, 0.0, 0.0, 0.0, 0.0, 0.0,
        ])),
        constant: vec![0.1, 0.0, -0.2],
        harmonics: vec![
            Harmonic {
                k: 1,
                cos: vec![0.3, 0.0, 0.0],
                sin: vec![0.0, 0.2, 0.0],
                omega_squared: true,
            },
            Harmonic {
                k: 2,
                cos: vec![0.0, 0.0, 0.5],
                sin: vec![0.1, 0.0, 0.0],
                omega_squared: false,
            },
        ],
        elements: vec![
            Element::Directional {
                direction: vec![(0, 1.0), (2, -1.0)],
                law: Law::Cubic { stiffness: 0.8 },
                modulation: vec![],
            },
            Element::Directional {
                direction: vec![(1, 1.0)],
                law: Law::Linear { stiffness: 0.6 },
                modulation: vec![(2.0, 0.3, 0.1)],
            },
            Element::Directional {
                direction: vec![(2, 1.0)],
                law: Law::TanhFriction {
                    limit: 0.2,
                    velocity_scale: 0.5,
                },
                modulation: vec![],
            },
        ],
        ..Default::default()
    })
    .unwrap();
    jacobian_matches_fd(&model, &[(1, 1, 3), (1, 3, 9), (2, 4, 16)], 1.7, 5);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// The bearing's analytic Jacobian against central differences, at random states where
    /// all, some or none of the balls are in contact (mean from 0 to 2.3e-5 m, harmonics up
    /// to 4e-6 m), for periods 1 and 2 and edge sizes of H.
    #[test]
    fn bearing_jacobian_matches_central_differences(
        seed in 0u64..1_000_000,
        mean_x in 0.0..2.3e-5f64,
        amp in 0.0..4.0e-6f64,
        period in 1usize..=2,
        h in 1usize..=5,
        extra in 1usize..=12,
        omega in 450.0..1000.0f64,
    ) {
        let bearing = Bearing::new(BearingParams::default()).unwrap();
        let disc = Discretisation::sampled(h, 2 * h + extra);
        let mut hb = HarmonicBalance::new(bearing, period, disc).unwrap();
        let lay = hb.layout();
        let mut s = seed;
        let mut p: Vec<f64> = (0..lay.len()).map(|_| amp * lcg(&mut s)).collect();
        p[lay.mean(0)] = mean_x;
        p[lay.mean(1)] = 2.0e-6 * lcg(&mut s);
        let (ja, dwa) = analytic(&mut hb, &p, omega);
        let step = 1e-12;
        let (jf, dwf) = fd_jacobian(&mut hb, &p, omega, step);
        // Central differences of a C^1 force whose second derivative has a square-root
        // singularity at contact onset: error about k_b sqrt(step) ~ 7e3 N/m against
        // entries of 1e7..1e10 N/m.
        assert_close(&ja, &jf, 1e-6, 1.5 * 7.055e9 * step.sqrt());
        let scale = dwa.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for (a, f) in dwa.iter().zip(&dwf) {
            prop_assert!((a - f).abs() <= 1e-6 * scale + 1e-12, "dR/dOmega {} vs {}", a, f);
        }
    }
}

/// A linear oscillator `m x'' + c x' + k x = F cos(Omega t)` (Duffing with `k3 = 0`): the
/// harmonic balance is exact and matches the closed form `X = F / (k - m W^2 + i c W)`.
#[test]
fn linear_oscillator_matches_closed_form() {
    let p = DuffingParams {
        mass: 2.0,
        damping: 0.3,
        stiffness: 5.0,
        cubic: 0.0,
        force: 0.7,
    };
    let sys = Duffing::new(p).unwrap();
    for &omega in &[0.5, 1.58, 3.0] {
        let mut hb = HarmonicBalance::new(sys.clone(), 1, Discretisation::sampled(3, 8)).unwrap();
        let mut x = vec![0.0; hb.layout().len()];
        let rep = crate::newton::solve(&mut hb, &mut x, omega, &Default::default()).unwrap();
        assert!(rep.iterations <= 2);
        let (re, im) = (p.stiffness - p.mass * omega * omega, p.damping * omega);
        let den = re * re + im * im;
        // x = Re(X e^{i W t}) = Re X cos - Im X sin.
        let (xr, xi) = (p.force * re / den, -p.force * im / den);
        let lay = hb.layout();
        assert!(
            (x[lay.cos(0, 1)] - xr).abs() < 1e-14,
            "{} vs {xr}",
            x[lay.cos(0, 1)]
        );
        assert!((x[lay.sin(0, 1)] + xi).abs() < 1e-14);
        for k in 2..=3 {
            assert!(x[lay.cos(0, k)].abs() < 1e-15 && x[lay.sin(0, k)].abs() < 1e-15);
        }
        assert!(x[0].abs() < 1e-15);
    }
}
