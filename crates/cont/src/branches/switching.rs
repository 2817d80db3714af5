//! Switching at a period-doubling point onto the period-doubled branch: the odd-harmonic null
//! direction of the doubled system and the first corrected point off the doubled orbit.

use hb_core::newton::NewtonSettings;
use hb_core::{Balance, Discretisation, HbError};
use nalgebra::DMatrix;

use super::follower::Follower;
use super::{odd_indices, rebase, Branch, BranchProblem, BranchSettings, SpecialPoint, Timings};
use crate::engine::{self, Continuation, Point};
use crate::ContError;

/// The direction of the period-doubled branch at a doubled orbit `p2` (odd harmonics zero):
/// the right singular vector of the odd-harmonic block of `dR/dP` with the smallest singular
/// value, scattered into the full vector (unit max-norm). At a period-doubling point this
/// block is singular and the vector is the Floquet eigenvector of `-1` in the doubled
/// harmonics. Returns the vector and the block's smallest singular value relative to its largest.
///
/// # Errors
/// When the balance cannot be evaluated at `omega`.
pub fn odd_null_direction<B: Balance + ?Sized>(
    hb: &mut B,
    p2: &[f64],
    omega: f64,
) -> Result<(Vec<f64>, f64), HbError> {
    let lay = hb.layout();
    let n = lay.len();
    let (mut r, mut dw, mut jac) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
    hb.try_residual_and_jacobian(p2, omega, &mut r, &mut jac, &mut dw)?;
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
    Ok((v, sv[imin] / smax))
}

/// Switches at the period-doubling point `pd` of a period-`nu` branch onto the period-`2 nu`
/// branch born there and follows it until it leaves the range, returns to a PD point of the
/// period-`nu` branch, closes or reaches the step limit.
///
/// The predictor is the doubled orbit plus `switch_amplitude` along the odd-harmonic null
/// vector of the doubled Jacobian (the Floquet eigenvector of -1 in the doubled harmonics),
/// corrected on the plane of fixed odd amplitude, which excludes the period-`nu` branch. The
/// two signs of the amplitude give the two copies of the same orbit shifted by `nu T_vc`, so
/// one direction covers the branch.
///
/// # Errors
/// When the corrector fails at the first point.
pub fn switch_period_doubling<P: BranchProblem>(
    parent: &P,
    pd: &SpecialPoint,
    parent_pds: &[&SpecialPoint],
    disc2: Discretisation,
    settings: &BranchSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<Branch, ContError> {
    let t_switch = std::time::Instant::now();
    let mut p2 = parent.with(2 * parent.period(), disc2)?;
    let lambda = pd.parameter;
    let base = doubled_solution(parent, &mut p2, &pd.at.point.u, lambda)?;
    let mut junctions = Vec::new();
    for other in parent_pds {
        junctions.push((
            other.parameter,
            doubled_solution(parent, &mut p2, &other.at.point.u, other.parameter)?,
        ));
    }
    let (dir, _) = odd_null_direction(p2.balance_at(lambda)?, &base, pd.omega)?;
    let eps = settings.switch_amplitude;
    let careful = engine::Settings {
        max_lambda_step: 5.0 * eps,
        max_corrector_iterations: 60,
        ..settings.cont
    };
    let mut cont = Continuation::from_point(
        p2,
        Point {
            residual_norm: 0.0,
            ..Point::at(base.clone(), lambda)
        },
        careful,
    )?;
    let wb = cont.scaled(&base, lambda);
    let mut normal = cont.scaled(&dir, 0.0);
    let norm = normal.iter().map(|x| x * x).sum::<f64>().sqrt();
    normal.iter_mut().for_each(|x| *x /= norm);
    let guess: Vec<f64> = wb.iter().zip(&normal).map(|(w, v)| w + eps * v).collect();
    let c: f64 = normal.iter().zip(&guess).map(|(v, w)| v * w).sum();
    let mut first = cont.correct(&guess, &normal, c)?;
    first.arclength = cont
        .w(&first)
        .iter()
        .zip(&wb)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    let cont = Continuation::from_point(cont.problem().clone(), first.clone(), settings.cont)?;
    let timings = Timings {
        switching: t_switch.elapsed(),
        ..Timings::default()
    };
    let mut follower = Follower {
        settings,
        cont,
        switched: true,
        junctions,
        progress,
        timings,
        fine: None,
        full: None,
    };
    let birth = follower.junction_point(&base, lambda, &first);
    follower.run(Some(birth), first)
}

/// The period-`nu` solution `u` of `parent` written as an odd-free solution of the doubled
/// system `hb2`. Where the doubled discretisation embeds the parent (converged preset) this is
/// exact; otherwise (paper preset) the doubled system is first solved on its odd-free subspace,
/// which the half-period shift leaves invariant.
fn doubled_solution<P: BranchProblem>(
    parent: &P,
    p2: &mut P,
    u: &[f64],
    lambda: f64,
) -> Result<Vec<f64>, ContError> {
    let mut base = rebase(u, parent.layout(), p2.layout(), 2);
    let (d1, d2) = (parent.discretisation(), p2.discretisation());
    if d2.harmonics < 2 * d1.harmonics || d2.samples != 2 * d1.samples {
        p2.solve(&mut base, lambda, &NewtonSettings::default())?;
    }
    Ok(base)
}
