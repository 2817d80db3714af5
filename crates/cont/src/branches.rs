//! Periodic-orbit branches of an HB system along `Omega`: stability at every point, special
//! points, and switching onto the period-doubled branches.

use hb_core::aft::Layout;
use hb_core::newton::{self, NewtonReport, NewtonSettings};
use hb_core::{Discretisation, HarmonicBalance, HbError, System};
use nalgebra::DMatrix;

/// Copies the coefficients of `p` (layout `from`) into a vector of layout `to`, harmonic by
/// harmonic scaled by `factor` (`factor = 2` writes harmonic `k` of a period-`nu` series as
/// harmonic `2k` of the doubled base); harmonics that do not fit are dropped.
pub fn rebase(p: &[f64], from: Layout, to: Layout, factor: usize) -> Vec<f64> {
    let mut out = vec![0.0; to.len()];
    for d in 0..from.ndof.min(to.ndof) {
        out[to.mean(d)] = p[from.mean(d)];
        for k in 1..=from.harmonics {
            let j = factor * k;
            if j <= to.harmonics {
                out[to.cos(d, j)] = p[from.cos(d, k)];
                out[to.sin(d, j)] = p[from.sin(d, k)];
            }
        }
    }
    out
}

/// Indices of the odd harmonics (cos and sin, every dof) of a layout.
pub fn odd_indices(lay: Layout) -> Vec<usize> {
    let mut idx = Vec::new();
    for d in 0..lay.ndof {
        for k in (1..=lay.harmonics).step_by(2) {
            idx.push(lay.cos(d, k));
            idx.push(lay.sin(d, k));
        }
    }
    idx
}

/// Max-norm of the odd harmonics relative to the max-norm of the whole vector.
pub fn odd_fraction(p: &[f64], lay: Layout) -> f64 {
    let all = p.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let odd = odd_indices(lay).iter().fold(0.0_f64, |m, &i| m.max(p[i].abs()));
    if all > 0.0 {
        odd / all
    } else {
        0.0
    }
}

/// The direction of the period-doubled branch at a doubled orbit `p2` (odd harmonics zero):
/// the right singular vector of the odd-harmonic block of `dR/dP` with the smallest singular
/// value, scattered into the full vector (unit max-norm). At a period-doubling point this
/// block is singular and the vector is the Floquet eigenvector of `-1` in the doubled
/// harmonics. Returns the vector and the block's smallest singular value relative to its largest.
pub fn odd_null_direction<S: System>(hb: &mut HarmonicBalance<S>, p2: &[f64], omega: f64) -> (Vec<f64>, f64) {
    let lay = hb.layout();
    let n = lay.len();
    let (mut r, mut dw, mut jac) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
    hb.residual_and_jacobian(p2, omega, &mut r, &mut jac, &mut dw);
    let odd = odd_indices(lay);
    let block = DMatrix::from_fn(odd.len(), odd.len(), |i, j| jac[(odd[i], odd[j])]);
    let svd = block.svd(false, true);
    let v_t = svd.v_t.expect("requested V^T");
    let sv = &svd.singular_values;
    let imin = (0..sv.len()).fold(0, |b, i| if sv[i] < sv[b] { i } else { b });
    let smax = sv.iter().fold(0.0_f64, |m, v| m.max(*v));
    let mut v = vec![0.0; n];
    for (j, &i) in odd.iter().enumerate() {
        v[i] = v_t[(imin, j)];
    }
    let m = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    v.iter_mut().for_each(|x| *x /= m);
    (v, sv[imin] / smax)
}

/// A period-`2 nu` orbit at `omega` started from the doubled period-`nu` solution `p1` plus a
/// perturbation of the odd (half) harmonics along [`odd_null_direction`]; amplitudes from 1% to
/// 100% of the mean deflection's harmonic scale are tried with both signs. The result is put
/// in the reported phase copy (`xc_1 <= 0`).
///
/// # Errors
/// [`HbError::NewtonDiverged`] (with the last attempt's numbers) when every start fails or
/// falls back onto the period-`nu` orbit.
pub fn period_doubled_orbit<S: System + Clone>(
    hb1: &HarmonicBalance<S>,
    p1: &[f64],
    omega: f64,
    disc2: Discretisation,
    settings: &NewtonSettings,
) -> Result<(HarmonicBalance<S>, Vec<f64>, NewtonReport), HbError> {
    let mut hb2 = hb1.with(2 * hb1.period(), disc2)?;
    let (l1, l2) = (hb1.layout(), hb2.layout());
    let base = rebase(p1, l1, l2, 2);
    let (dir, _) = odd_null_direction(&mut hb2, &base, omega);
    let scale = (1..=l1.harmonics)
        .map(|k| p1[l1.cos(0, k)].hypot(p1[l1.sin(0, k)]))
        .fold(0.0_f64, f64::max)
        .max(1e-3 * p1[l1.mean(0)].abs());
    let mut last = HbError::NewtonDiverged { omega, iterations: 0, residual_norm: f64::NAN, step_norm: f64::NAN };
    for amp in [0.05, 0.2, 0.5, 1.0, 2.0] {
        for sign in [1.0, -1.0] {
            let mut p: Vec<f64> = base.iter().zip(&dir).map(|(b, d)| b + sign * amp * scale * d).collect();
            match newton::solve(&mut hb2, &mut p, omega, settings) {
                Ok(rep) if odd_fraction(&p, l2) > 1e-6 => {
                    hb_core::orbit::flip_odd_if_positive(l2, &mut p);
                    return Ok((hb2, p, rep));
                }
                Ok(rep) => {
                    last = HbError::NewtonDiverged {
                        omega,
                        iterations: rep.iterations,
                        residual_norm: rep.residual_norm,
                        step_norm: rep.step_norm,
                    };
                }
                Err(e) => last = e,
            }
        }
    }
    Err(last)
}
