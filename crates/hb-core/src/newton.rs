//! Damped Newton for `R(P, Omega) = 0` at fixed `Omega`, and an a-posteriori error estimate.
//!
//! Damping follows Deuflhard's natural monotonicity test: a step `lambda dP` is accepted when
//! the simplified correction `J^-1 R(P + lambda dP)` (same factorisation) is smaller than
//! `(1 - lambda/4) |dP|`; otherwise `lambda` is halved. The test is affine invariant, so it
//! does not care that the unknowns are about 1e-5 m and the residuals a few newtons.
//! Convergence is judged on the Newton step relative to the solution's scale.
//!
//! Reference: P. Deuflhard, *Newton Methods for Nonlinear Problems*, Springer 2004, ch. 3.

use nalgebra::{DMatrix, DVector};

use crate::balance::Balance;
use crate::{HarmonicBalance, HbError, Orbit, System};

/// Newton settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct NewtonSettings {
    /// Maximum Jacobian evaluations.
    pub max_iterations: usize,
    /// Converged when `|dP|_inf <= step_tolerance * max(|P|_inf, scale_floor)`.
    pub step_tolerance: f64,
    /// Lower bound of the scale used for the relative step (units of `P`).
    pub scale_floor: f64,
    /// Smallest damping factor before giving up.
    pub min_damping: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            max_iterations: 60,
            step_tolerance: 1e-11,
            scale_floor: 1e-300,
            min_damping: 1e-6,
        }
    }
}

/// What a converged Newton solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct NewtonReport {
    /// Jacobian evaluations.
    pub iterations: usize,
    /// Max-norm of the residual at the solution (N).
    pub residual_norm: f64,
    /// Relative max-norm of the last correction.
    pub step_norm: f64,
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// Solves `R(P, Omega) = 0` from the start `p` (overwritten with the solution).
///
/// # Errors
/// [`HbError::NewtonDiverged`] when the iteration limit is reached or the damping factor falls
/// below its minimum; [`HbError::SingularJacobian`]; [`HbError::NonFinite`].
pub fn solve<B: Balance + ?Sized>(
    hb: &mut B,
    p: &mut [f64],
    omega: f64,
    settings: &NewtonSettings,
) -> Result<NewtonReport, HbError> {
    let n = hb.unknowns();
    let mut r = vec![0.0; n];
    let mut rt = vec![0.0; n];
    let mut trial = vec![0.0; n];
    let mut drw = vec![0.0; n];
    let mut jac = DMatrix::zeros(n, n);
    let mut lambda: f64 = 1.0;
    let mut last_step = f64::INFINITY;
    for it in 1..=settings.max_iterations {
        hb.try_residual_and_jacobian(p, omega, &mut r, &mut jac, &mut drw)?;
        if r.iter().any(|v| !v.is_finite()) {
            return Err(HbError::NonFinite { omega });
        }
        let singular = HbError::SingularJacobian {
            omega,
            iteration: it,
        };
        let rv = DVector::from_column_slice(&r);
        // A Jacobian singular where the iteration starts, as for a model whose stiffness
        // vanishes at rest (a cubic spring alone, at zero amplitude): the least-squares step
        // of least norm moves along its regular directions only (singular values below 1e-10
        // of the largest count as zero, so round-off in the others does not move the orbit).
        // The solution itself must have a regular Jacobian: an iteration that ends on a
        // singular one is refused (an orbit that is not isolated, such as an undamped
        // resonance of an unforced harmonic).
        let mut lu = Solver::Lu(crate::dense::Lu::new(jac.clone()));
        let mut dp = lu.solve(&rv);
        let shifted = dp.is_none();
        if shifted && jac.iter().all(|v| v.is_finite()) {
            lu = Solver::least_squares(&jac);
            dp = lu.solve(&rv);
        }
        let dp = dp.ok_or_else(|| singular.clone())?;
        let dp: Vec<f64> = dp.iter().map(|v| -v).collect();
        let scale = inf_norm(p).max(settings.scale_floor);
        let dp_norm = inf_norm(&dp);
        last_step = dp_norm / scale;
        if !last_step.is_finite() {
            return Err(HbError::NonFinite { omega });
        }
        if last_step <= settings.step_tolerance {
            if shifted {
                return Err(singular);
            }
            for (pi, d) in p.iter_mut().zip(&dp) {
                *pi += d;
            }
            hb.try_residual(p, omega, &mut r)?;
            return Ok(NewtonReport {
                iterations: it,
                residual_norm: inf_norm(&r),
                step_norm: last_step,
            });
        }
        lambda = (2.0 * lambda).min(1.0);
        loop {
            for ((t, pi), d) in trial.iter_mut().zip(p.iter()).zip(&dp) {
                *t = pi + lambda * d;
            }
            hb.try_residual(&trial, omega, &mut rt)?;
            if rt.iter().all(|v| v.is_finite()) {
                if let Some(bar) = lu.solve(&DVector::from_column_slice(&rt)) {
                    let bar_norm = bar.amax();
                    if bar_norm <= (1.0 - 0.25 * lambda) * dp_norm {
                        p.copy_from_slice(&trial);
                        // A full step whose simplified correction is already negligible: done.
                        if lambda == 1.0 && bar_norm <= settings.step_tolerance * scale && !shifted
                        {
                            for (pi, b) in p.iter_mut().zip(bar.iter()) {
                                *pi -= b;
                            }
                            hb.try_residual(p, omega, &mut r)?;
                            return Ok(NewtonReport {
                                iterations: it,
                                residual_norm: inf_norm(&r),
                                step_norm: bar_norm / scale,
                            });
                        }
                        break;
                    }
                }
            }
            lambda *= 0.5;
            if lambda < settings.min_damping {
                hb.try_residual(p, omega, &mut r)?;
                return Err(HbError::NewtonDiverged {
                    omega,
                    iterations: it,
                    residual_norm: inf_norm(&r),
                    step_norm: last_step,
                });
            }
        }
    }
    hb.try_residual(p, omega, &mut r)?;
    Err(HbError::NewtonDiverged {
        omega,
        iterations: settings.max_iterations,
        residual_norm: inf_norm(&r),
        step_norm: last_step,
    })
}

/// The linear solves of one Newton iteration: the LU of the Jacobian, or, where it is
/// singular, its least-squares solution of least norm.
enum Solver {
    Lu(crate::dense::Lu),
    LeastSquares(
        nalgebra::linalg::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
        f64,
    ),
}

impl Solver {
    fn least_squares(jac: &DMatrix<f64>) -> Self {
        let svd = jac.clone().svd(true, true);
        let largest = svd.singular_values.max();
        Solver::LeastSquares(svd, 1e-10 * largest)
    }

    fn solve(&self, b: &DVector<f64>) -> Option<DVector<f64>> {
        match self {
            Solver::Lu(lu) => lu.solve(b),
            Solver::LeastSquares(svd, eps) => svd.solve(b, *eps).ok(),
        }
    }
}

/// A-posteriori discretisation error of a solution, from one Newton correction on a grid with
/// twice the samples (the sampled AFT error dominates; harmonics beyond the preset's change
/// nothing at the same samples, see `docs/convergence.md`), or, with the event-driven AFT
/// (exact quadrature), with twice the harmonics.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ErrorEstimate {
    /// Largest change of a mean, relative to that mean's magnitude (max over dofs).
    pub mean: f64,
    /// Largest change of a first-harmonic amplitude vector `(qc_1, qs_1)`, relative to its
    /// magnitude (max over dofs).
    pub first_harmonic: f64,
    /// Largest change of any coefficient (m), absolute.
    pub absolute: f64,
}

/// Estimates the discretisation error of the solution `p` of `hb` at `omega` by one Newton
/// correction on the refined discretisation `(H, 2N)`.
///
/// # Errors
/// [`HbError::SingularJacobian`] when the refined Jacobian cannot be factorised.
pub fn error_estimate<S: System + Clone>(
    hb: &HarmonicBalance<S>,
    p: &[f64],
    omega: f64,
) -> Result<ErrorEstimate, HbError> {
    let mut fine = refined(hb)?;
    error_estimate_on(&mut fine, hb.layout(), p, omega)
}

/// The refined harmonic balance `(H, 2N)` used by [`error_estimate_on`] (build it once for
/// many estimates); `(2H, 2N)` with the event-driven AFT, whose error is the truncation.
///
/// # Errors
/// As [`HarmonicBalance::new`].
pub fn refined<S: System + Clone>(hb: &HarmonicBalance<S>) -> Result<HarmonicBalance<S>, HbError> {
    let events = hb.event_quadrature().is_some();
    hb.with(
        hb.period(),
        refined_discretisation(hb.discretisation(), events),
    )
}

/// The discretisation of [`refined`] for `disc`: twice the samples, or, with the event-driven
/// AFT on a model with switching functions (`events`: the quadrature is exact to round-off,
/// what is left is the truncation), twice the harmonics as well.
pub fn refined_discretisation(disc: crate::Discretisation, events: bool) -> crate::Discretisation {
    let harmonics = if disc.aft == crate::Aft::Events && events {
        finer_harmonics(disc.harmonics)
    } else {
        disc.harmonics
    };
    crate::Discretisation {
        harmonics,
        samples: 2 * disc.samples,
        ..disc
    }
}

/// [`error_estimate`] with a prepared refined system `fine` (see [`refined`]); `lay` is the
/// coarse layout of `p`.
///
/// # Errors
/// [`HbError::SingularJacobian`] when the refined Jacobian cannot be factorised.
pub fn error_estimate_on<B: Balance + ?Sized>(
    fine: &mut B,
    lay: crate::Layout,
    p: &[f64],
    omega: f64,
) -> Result<ErrorEstimate, HbError> {
    refined_solution_with(fine, lay, p, omega, None).map(|(_, e)| e)
}

/// Solves with the coarse Jacobian at (or next to) the estimated solution, `x` with
/// `J x = y`, or `None` where it cannot.
pub type CoarseSolve<'a> = &'a dyn Fn(&[f64]) -> Option<Vec<f64>>;

/// [`error_estimate_on`] given a solver with the coarse Jacobian next to `p` (a continuation
/// corrector's factorisation): when the refinement adds harmonics, the kept coefficients'
/// system, the coarse Jacobian to round-off with the event-driven AFT, is solved by it with
/// iterative refinement against the refined block instead of a factorisation of its own;
/// the correction is that of [`error_estimate_on`] to `1e-10` of its size, and where the
/// refinement does not get there, the block is factorised after all.
///
/// # Errors
/// As [`error_estimate_on`].
pub fn error_estimate_with<B: Balance + ?Sized>(
    fine: &mut B,
    lay: crate::Layout,
    p: &[f64],
    omega: f64,
    coarse: Option<CoarseSolve<'_>>,
) -> Result<ErrorEstimate, HbError> {
    refined_solution_with(fine, lay, p, omega, coarse).map(|(_, e)| e)
}

/// [`error_estimate_on`] with `Omega` free and the correction kept orthogonal to `direction`
/// (the branch's tangent in the unknowns, coarse layout): one Newton step of the bordered
/// system `[J, dR/dOmega; t^T, 0] [d; dOmega] = [R; 0]`. Where the branch turns or runs at
/// constant `Omega` (a fold, a period-2 bridge across a tongue), `J` alone is singular and the
/// correction at fixed `Omega` jumps along the branch by far more than the discretisation
/// error (0.36 on the gear pair's bridge, whose error is 1e-10 a step away); the bordered
/// correction measures the distance to the refined branch instead.
///
/// # Errors
/// [`HbError::SingularJacobian`] when the bordered matrix cannot be factorised.
pub fn error_estimate_normal<B: Balance + ?Sized>(
    fine: &mut B,
    lay: crate::Layout,
    p: &[f64],
    omega: f64,
    direction: &[f64],
) -> Result<ErrorEstimate, HbError> {
    let flay = fine.layout();
    let Refined { pf, r, drw, jac } = Refined::at(fine, lay, p, omega)?;
    let n = flay.len();
    let t = crate::layout::rebase(direction, lay, flay, 1);
    let norm = t.iter().map(|v| v * v).sum::<f64>().sqrt();
    let singular = HbError::SingularJacobian {
        omega,
        iteration: 0,
    };
    if !(norm.is_finite() && norm > 0.0) {
        recycle(jac);
        return Err(singular);
    }
    let mut bordered = DMatrix::zeros(n + 1, n + 1);
    bordered.view_mut((0, 0), (n, n)).copy_from(&jac);
    recycle(jac);
    for i in 0..n {
        bordered[(i, n)] = drw[i];
        bordered[(n, i)] = t[i] / norm;
    }
    let mut rhs = DVector::zeros(n + 1);
    rhs.rows_mut(0, n).copy_from_slice(&r);
    let delta = crate::dense::Lu::new(bordered)
        .solve(&rhs)
        .ok_or(singular)?;
    Ok(estimate_of(&pf, &delta.as_slice()[..n], lay, flay))
}

/// The error estimate of the correction `delta` of `pf` (both in the refined layout `flay`).
fn estimate_of(
    pf: &[f64],
    delta: &[f64],
    lay: crate::Layout,
    flay: crate::Layout,
) -> ErrorEstimate {
    let (mut mean, mut first) = (0.0_f64, 0.0_f64);
    for d in 0..lay.ndof {
        let m = pf[flay.mean(d)].abs();
        if m > 0.0 {
            mean = mean.max(delta[flay.mean(d)].abs() / m);
        }
        let (c, s) = (pf[flay.cos(d, 1)], pf[flay.sin(d, 1)]);
        let a = c.hypot(s);
        if a > 0.0 {
            first = first.max(delta[flay.cos(d, 1)].hypot(delta[flay.sin(d, 1)]) / a);
        }
    }
    ErrorEstimate {
        mean,
        first_harmonic: first,
        absolute: delta.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
    }
}

/// A coarse solution written in a refined layout, with the refined residual, `dR/dOmega` and
/// Jacobian there.
struct Refined {
    pf: Vec<f64>,
    r: Vec<f64>,
    drw: Vec<f64>,
    jac: DMatrix<f64>,
}

impl Refined {
    fn at<B: Balance + ?Sized>(
        fine: &mut B,
        lay: crate::Layout,
        p: &[f64],
        omega: f64,
    ) -> Result<Self, HbError> {
        let flay = fine.layout();
        let pf = crate::layout::rebase(p, lay, flay, 1);
        let n = flay.len();
        let (mut r, mut drw) = (vec![0.0; n], vec![0.0; n]);
        // The Jacobian overwrites every entry: the thread's storage of the last one serves.
        let mut storage = REFINED_JACOBIAN.with(|s| std::mem::take(&mut *s.borrow_mut()));
        storage.resize(n * n, 0.0);
        let mut jac = DMatrix::from_vec(n, n, storage);
        let done = fine.try_residual_and_jacobian(&pf, omega, &mut r, &mut jac, &mut drw);
        match done {
            Ok(()) => Ok(Self { pf, r, drw, jac }),
            Err(e) => {
                recycle(jac);
                Err(e)
            }
        }
    }
}

/// Gives a refined Jacobian's storage back to the thread for the next refined system.
fn recycle(jac: DMatrix<f64>) {
    let storage: Vec<f64> = jac.data.into();
    REFINED_JACOBIAN.with(|s| *s.borrow_mut() = storage);
}

thread_local! {
    /// The storage of the last refined Jacobian on this thread. A refined period-2 Jacobian of
    /// the bearing is half a megabyte: allocated and zeroed for every point's estimate, its
    /// pages cost more than filling it.
    static REFINED_JACOBIAN: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The refined harmonic balance with twice the harmonics and twice the samples, whatever the
/// AFT: one correction on it estimates the whole discretisation error, truncation and
/// sampling (the special points' error bars; [`refined`] keeps the harmonics of a sampled
/// discretisation, whose error the samples dominate).
///
/// # Errors
/// As [`HarmonicBalance::new`].
pub fn refined_fully<S: System + Clone>(
    hb: &HarmonicBalance<S>,
) -> Result<HarmonicBalance<S>, HbError> {
    hb.with(hb.period(), fully_refined(hb))
}

/// The harmonics of a refinement of `h`: twice them, and at least two more (from one
/// harmonic, twice gives only the second, which an odd-symmetric orbit (a Duffing
/// oscillator's) does not have: its refinement would see no change at all).
pub fn finer_harmonics(h: usize) -> usize {
    (2 * h).max(h + 2)
}

/// The discretisation of [`refined_fully`]: twice the harmonics ([`finer_harmonics`]) and twice
/// the samples.
pub fn fully_refined<S: System>(hb: &HarmonicBalance<S>) -> crate::Discretisation {
    let disc = hb.discretisation();
    crate::Discretisation {
        harmonics: finer_harmonics(disc.harmonics),
        samples: 2 * disc.samples,
        ..disc
    }
}

/// [`error_estimate_on`] with the corrected solution: `p` written in the refined layout minus
/// the refined Newton correction (one step towards the refined solution), and the estimate.
///
/// # Errors
/// [`HbError::SingularJacobian`] when the refined Jacobian cannot be factorised.
pub fn refined_solution_on<B: Balance + ?Sized>(
    fine: &mut B,
    lay: crate::Layout,
    p: &[f64],
    omega: f64,
) -> Result<(Vec<f64>, ErrorEstimate), HbError> {
    refined_solution_with(fine, lay, p, omega, None)
}

fn refined_solution_with<B: Balance + ?Sized>(
    fine: &mut B,
    lay: crate::Layout,
    p: &[f64],
    omega: f64,
    coarse: Option<CoarseSolve<'_>>,
) -> Result<(Vec<f64>, ErrorEstimate), HbError> {
    let flay = fine.layout();
    let Refined { pf, r, jac, .. } = Refined::at(fine, lay, p, omega)?;
    let singular = HbError::SingularJacobian {
        omega,
        iteration: 0,
    };
    let delta = if flay.harmonics > lay.harmonics {
        let delta = tail_first_correction(&jac, &r, lay, flay, coarse);
        recycle(jac);
        delta.ok_or(singular)?
    } else {
        crate::dense::Lu::new(jac)
            .solve(&DVector::from_column_slice(&r))
            .ok_or(singular)?
    };
    let estimate = estimate_of(&pf, delta.as_slice(), lay, flay);
    let corrected = pf.iter().zip(delta.iter()).map(|(a, d)| a - d).collect();
    Ok((corrected, estimate))
}

/// The first-order shift of a fold of the coarse system under refinement: at the coarse fold
/// `p` (written in the refined layout), `dOmega = -psi . R / (psi . dR/dOmega)` with `R` the
/// refined residual and `psi` the refined Jacobian's left singular vector of the smallest
/// singular value (inverse iteration on the LU of `J^T`). The fold of `R(P, Omega) + e r`
/// moves by this to first order in `e`: only the component of the perturbation on the left
/// null vector moves a fold.
///
/// # Errors
/// [`HbError::SingularJacobian`] when the refined Jacobian cannot be factorised, or when
/// `dR/dOmega` has no component on the null vector (not a fold).
pub fn fold_shift_on<B: Balance + ?Sized>(
    fine: &mut B,
    lay: crate::Layout,
    p: &[f64],
    omega: f64,
) -> Result<f64, HbError> {
    let n = fine.layout().len();
    let Refined { r, drw, jac, .. } = Refined::at(fine, lay, p, omega)?;
    let singular = HbError::SingularJacobian {
        omega,
        iteration: 0,
    };
    let lu = crate::dense::Lu::new(jac.transpose());
    recycle(jac);
    // Inverse iteration on J^T from a vector with every component: the gap between the
    // smallest singular value (zero at the coarse fold, the discretisation error at the
    // refined one) and the next makes a few steps enough.
    let mut psi = DVector::from_fn(n, |i, _| 1.0 + (i % 7) as f64 / 7.0);
    for _ in 0..4 {
        let mut next = psi.clone();
        if !lu.solve_mut(&mut next) {
            return Err(singular);
        }
        let norm = next.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(singular);
        }
        psi = next / norm;
    }
    let (pr, pw) = psi
        .iter()
        .zip(r.iter().zip(&drw))
        .fold((0.0, 0.0), |(a, b), (s, (ri, wi))| (a + s * ri, b + s * wi));
    if pw == 0.0 || !pw.is_finite() {
        return Err(singular);
    }
    Ok(-pr / pw)
}

/// The refined Newton correction `J^-1 R` when the refinement adds harmonics, by one block
/// Gauss-Seidel sweep, the added harmonics first: `D d_t = R_t`, then `A d_c = R_c - B d_t`
/// (`A`, `B`, `D` the blocks of the refined Jacobian on the kept (`c`) and added (`t`)
/// coefficients). At a solution of the coarse system `R_c` is the coarse residual (zero with
/// an exact quadrature), so this is the exact correction but for the kept coefficients'
/// coupling back into the added ones; two factorisations of half the size instead of one of the
/// whole (a quarter of the work).
fn tail_first_correction(
    jac: &DMatrix<f64>,
    r: &[f64],
    lay: crate::Layout,
    flay: crate::Layout,
    coarse: Option<CoarseSolve<'_>>,
) -> Option<DVector<f64>> {
    let kept: Vec<usize> = (0..flay.ndof)
        .flat_map(|d| (0..lay.block()).map(move |i| d * flay.block() + i))
        .collect();
    let added: Vec<usize> = (0..flay.ndof)
        .flat_map(|d| (lay.block()..flay.block()).map(move |i| d * flay.block() + i))
        .collect();
    // Column by column from the Jacobian's contiguous columns (the same entries), written
    // once (no zeroing first).
    let block = |rows: &[usize], cols: &[usize]| {
        let (src, ld) = (jac.as_slice(), jac.nrows());
        let mut data = Vec::with_capacity(rows.len() * cols.len());
        for &c in cols {
            let col = &src[c * ld..(c + 1) * ld];
            data.extend(rows.iter().map(|&r| col[r]));
        }
        DMatrix::from_vec(rows.len(), cols.len(), data)
    };
    let rt = DVector::from_iterator(added.len(), added.iter().map(|&i| r[i]));
    let dt = crate::dense::Lu::new(block(&added, &added)).solve(&rt)?;
    let bdt = block(&kept, &added) * &dt;
    let rc = DVector::from_iterator(
        kept.len(),
        kept.iter().enumerate().map(|(k, &i)| r[i] - bdt[k]),
    );
    let a = block(&kept, &kept);
    let dc = match coarse.and_then(|solve| refined_solve(&a, &rc, solve)) {
        Some(dc) => dc,
        None => crate::dense::Lu::new(a).solve(&rc)?,
    };
    let mut delta = DVector::zeros(flay.len());
    for (k, &i) in kept.iter().enumerate() {
        delta[i] = dc[k];
    }
    for (k, &i) in added.iter().enumerate() {
        delta[i] = dt[k];
    }
    Some(delta)
}

/// `A x = b` by iterative refinement on `solve`, an approximate inverse of `A` (`A`'s coarse
/// twin one corrector step away): `x += solve(b - A x)` until the update is below `1e-10` of
/// `x` (at most four times); `None` when it does not get there.
fn refined_solve(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    solve: CoarseSolve<'_>,
) -> Option<DVector<f64>> {
    let mut x = DVector::from_vec(solve(b.as_slice())?);
    for _ in 0..4 {
        let res = b - a * &x;
        let dx = DVector::from_vec(solve(res.as_slice())?);
        x += &dx;
        let (size, update) = (x.amax(), dx.amax());
        if !(size.is_finite() && update.is_finite()) {
            return None;
        }
        if update <= 1e-10 * size {
            return Some(x);
        }
    }
    None
}

/// The orbit of a solution vector.
pub fn orbit<S: System>(hb: &HarmonicBalance<S>, p: &[f64], omega: f64) -> Orbit {
    Orbit {
        omega,
        period: hb.period(),
        layout: hb.layout(),
        coeffs: p.to_vec(),
        rho: hb.rho(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Iterative refinement on an approximate inverse reaches the exact solve: with the LU of
    /// a matrix off by 1e-4 of its entries, the solution agrees with the exact one to 1e-12
    /// of its size; with one off by half of them, it is refused rather than returned.
    #[test]
    fn refinement_on_a_nearby_factorisation_reaches_the_exact_solve() {
        let n = 40;
        let a = DMatrix::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 30.0 } else { 0.0 }
        });
        let b = DVector::from_fn(n, |i, _| (i as f64).sin());
        let exact = crate::dense::Lu::new(a.clone()).solve(&b).unwrap();
        let off = |eps: f64| {
            DMatrix::from_fn(n, n, |i, j| {
                a[(i, j)] * (1.0 + eps * ((i + 2 * j) % 5) as f64)
            })
        };
        let near = crate::dense::Lu::new(off(1e-4));
        let solve = |y: &[f64]| {
            near.solve(&DVector::from_column_slice(y))
                .map(|x| x.as_slice().to_vec())
        };
        let x = refined_solve(&a, &b, &solve).expect("converges");
        assert!((&x - &exact).amax() < 1e-12 * exact.amax());
        let far = crate::dense::Lu::new(off(0.5));
        let solve = |y: &[f64]| {
            far.solve(&DVector::from_column_slice(y))
                .map(|x| x.as_slice().to_vec())
        };
        assert!(refined_solve(&a, &b, &solve).is_none());
    }
}
