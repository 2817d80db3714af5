//! The leading eigenvalues of a linear operator known only by its action, by Arnoldi's method
//! with full (twice repeated Gram-Schmidt) reorthogonalisation: the multipliers of largest
//! modulus of a monodromy matrix too large to form, each action one integration of the
//! variational equation over a period.
//!
//! A monodromy matrix of a damped structure has a few multipliers of modest modulus and a
//! tail that falls geometrically towards zero (the stiff, heavily damped modes), so the Krylov
//! space finds the leading ones in a few tens of actions. A Ritz value `theta` with unit
//! eigenvector `y` of the Hessenberg matrix `H_m` has the residual
//! `|A V y - theta V y| = h_{m+1,m} |y_m|`, its error estimate; the iteration stops when the
//! wanted ones are below the tolerance, or when the space is invariant.
//!
//! Reference: Y. Saad, *Numerical Methods for Large Eigenvalue Problems*, SIAM 2011, ch. 6.

use nalgebra::{Complex, DMatrix, DVector};

/// Arnoldi settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Arnoldi {
    /// How many eigenvalues of largest modulus are wanted (a conjugate pair cut in two is
    /// completed).
    pub wanted: usize,
    /// Largest Krylov dimension (actions of the operator).
    pub max_dimension: usize,
    /// Converged when every wanted Ritz value's residual is at most this (absolute).
    pub tolerance: f64,
}

impl Default for Arnoldi {
    fn default() -> Self {
        Self {
            wanted: 6,
            max_dimension: 60,
            tolerance: 1e-10,
        }
    }
}

/// The outcome of [`leading_eigenvalues`].
#[derive(Debug, Clone, PartialEq)]
pub struct Ritz {
    /// The wanted eigenvalue estimates, modulus descending.
    pub values: Vec<Complex<f64>>,
    /// Their residuals `h_{m+1,m} |y_m|` (same order).
    pub residuals: Vec<f64>,
    /// Their unit eigenvectors `y` of the Hessenberg matrix (same order): the Ritz vectors are
    /// `sum_j y_j v_j`.
    pub vectors: Vec<DVector<Complex<f64>>>,
    /// Their condition numbers in the Hessenberg matrix, `1 / |w^H y|` (1 for a normal
    /// matrix): a Ritz value's error is about its residual times its condition number.
    pub conditions: Vec<f64>,
    /// The orthonormal Krylov basis `v_0 .. v_{m-1}` (the operator was applied to each, in
    /// that order).
    pub basis: Vec<Vec<f64>>,
    /// Whether every wanted residual met the tolerance (or the space was invariant).
    pub converged: bool,
}

/// The eigenvalues of the `m x m` matrix `h` (modulus descending), each with its unit
/// eigenvector and its condition number `1 / |w^H y|` (`w` the unit left eigenvector).
fn ritz_pairs(h: &DMatrix<f64>) -> Vec<(Complex<f64>, DVector<Complex<f64>>, f64)> {
    let m = h.nrows();
    let mut values: Vec<Complex<f64>> = h.complex_eigenvalues().iter().copied().collect();
    crate::sort(&mut values);
    let hc = h.map(|v| Complex::new(v, 0.0));
    let scale = h.amax().max(f64::MIN_POSITIVE);
    values
        .into_iter()
        .map(|theta| {
            // Two steps of inverse iteration from a fixed start, with a tiny shift so that the
            // factorisation is regular.
            let shift = theta + Complex::new(1e-13 * scale, 1e-13 * scale);
            let a = &hc - DMatrix::from_diagonal_element(m, m, shift);
            let inverse_iteration = |a: DMatrix<Complex<f64>>| {
                let lu = a.lu();
                let mut y = DVector::from_fn(m, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.0));
                for _ in 0..2 {
                    if let Some(z) = lu.solve(&y) {
                        let norm = z.norm();
                        if norm > 0.0 && norm.is_finite() {
                            y = z / Complex::new(norm, 0.0);
                        }
                    }
                }
                y
            };
            let y = inverse_iteration(a.clone());
            let w = inverse_iteration(a.adjoint());
            let overlap = w.dotc(&y).norm();
            let condition = if overlap > 0.0 {
                1.0 / overlap
            } else {
                f64::INFINITY
            };
            (theta, y, condition)
        })
        .collect()
}

/// The `wanted` leading eigenvalues of the operator `apply` (`apply(x, y)` writes `A x` into
/// `y`) on vectors of length `n`, from the start vector `start`.
///
/// # Errors
/// The first error of `apply`.
///
/// # Panics
/// If `start` is zero or not of length `n`.
pub fn leading_eigenvalues<E>(
    n: usize,
    start: &[f64],
    settings: &Arnoldi,
    mut apply: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
) -> Result<Ritz, E> {
    assert_eq!(start.len(), n, "start vector length");
    let norm = start.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(norm > 0.0, "a nonzero start vector");
    let max_m = settings.max_dimension.min(n).max(1);
    let mut basis: Vec<Vec<f64>> = vec![start.iter().map(|v| v / norm).collect()];
    let mut h = DMatrix::<f64>::zeros(max_m + 1, max_m);
    let mut w = vec![0.0; n];
    let mut last = (
        (Vec::new(), Vec::new(), Vec::new(), Vec::new()),
        f64::INFINITY,
    );
    for j in 0..max_m {
        apply(&basis[j], &mut w)?;
        let w_norm = w.iter().map(|v| v * v).sum::<f64>().sqrt();
        for _pass in 0..2 {
            for (i, v) in basis.iter().enumerate() {
                let c: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
                h[(i, j)] += c;
                w.iter_mut().zip(v).for_each(|(wi, vi)| *wi -= c * vi);
            }
        }
        let beta = w.iter().map(|v| v * v).sum::<f64>().sqrt();
        h[(j + 1, j)] = beta;
        let m = j + 1;
        let invariant = beta <= 1e-14 * w_norm.max(f64::MIN_POSITIVE) || m == n;
        if m >= settings.wanted.min(n) || invariant || m == max_m {
            let hm = h.view((0, 0), (m, m)).into_owned();
            let pairs = ritz_pairs(&hm);
            let mut k = settings.wanted.min(pairs.len());
            // Do not cut a conjugate pair.
            if k < pairs.len() && pairs[k - 1].0.im != 0.0 && pairs[k].0 == pairs[k - 1].0.conj() {
                k += 1;
            }
            let values: Vec<Complex<f64>> = pairs[..k].iter().map(|p| p.0).collect();
            let residuals: Vec<f64> = pairs[..k]
                .iter()
                .map(|p| {
                    if invariant {
                        0.0
                    } else {
                        beta * p.1[m - 1].norm()
                    }
                })
                .collect();
            let conditions: Vec<f64> = pairs[..k].iter().map(|p| p.2).collect();
            let vectors: Vec<DVector<Complex<f64>>> =
                pairs.into_iter().take(k).map(|p| p.1).collect();
            let worst = residuals.iter().fold(0.0_f64, |a, &b| a.max(b));
            last = ((values, residuals, vectors, conditions), worst);
            if invariant || worst <= settings.tolerance {
                let ((values, residuals, vectors, conditions), _) = last;
                return Ok(Ritz {
                    values,
                    residuals,
                    vectors,
                    conditions,
                    basis,
                    converged: true,
                });
            }
        }
        if m < max_m {
            basis.push(w.iter().map(|v| v / beta).collect());
        }
    }
    let ((values, residuals, vectors, conditions), worst) = last;
    log::debug!("Arnoldi stopped at dimension {max_m}: worst residual {worst:.3e}");
    Ok(Ritz {
        values,
        residuals,
        vectors,
        conditions,
        basis,
        converged: false,
    })
}

/// The eigenvalues (modulus descending) of `V^T B V` for an orthonormal basis `V` and the
/// images `B v_i` of its vectors: another operator's Ritz values in the same space (the
/// monodromy at another step count, for an error estimate).
pub fn projected_eigenvalues(basis: &[Vec<f64>], images: &[Vec<f64>]) -> Vec<Complex<f64>> {
    let m = basis.len().min(images.len());
    let p = DMatrix::from_fn(m, m, |i, j| {
        basis[i]
            .iter()
            .zip(&images[j])
            .map(|(a, b)| a * b)
            .sum::<f64>()
    });
    let mut values: Vec<Complex<f64>> = p.complex_eigenvalues().iter().copied().collect();
    crate::sort(&mut values);
    values
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    /// A non-normal 200 x 200 matrix `S D S^-1` with known eigenvalues (a few of modulus near
    /// one, among them a complex pair and a negative one, and a geometrically falling tail):
    /// the leading six to 1e-10, with residuals that bound their errors.
    #[test]
    fn finds_the_leading_eigenvalues_of_a_known_spectrum() {
        let n = 200;
        let mut seed = 5;
        // D: 2x2 rotation-scaling blocks for complex pairs, then reals.
        let mut d = DMatrix::<f64>::zeros(n, n);
        let pair = |d: &mut DMatrix<f64>, i: usize, r: f64, a: f64| {
            d[(i, i)] = r * a.cos();
            d[(i, i + 1)] = -r * a.sin();
            d[(i + 1, i)] = r * a.sin();
            d[(i + 1, i + 1)] = r * a.cos();
        };
        pair(&mut d, 0, 0.97, 0.8);
        d[(2, 2)] = -1.02;
        d[(3, 3)] = 0.6;
        pair(&mut d, 4, 0.45, 2.0);
        for i in 6..n {
            d[(i, i)] = 0.3 * 0.8_f64.powi(i as i32 - 6) * if i % 2 == 0 { 1.0 } else { -1.0 };
        }
        let s = DMatrix::from_fn(n, n, |i, j| {
            f64::from(u8::from(i == j)) + 0.3 * lcg(&mut seed) / (1.0 + i.abs_diff(j) as f64)
        });
        let a = &s * &d * s.clone().try_inverse().unwrap();
        let start: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let settings = Arnoldi::default();
        let ritz = leading_eigenvalues::<()>(n, &start, &settings, |x, y| {
            let v = &a * DVector::from_column_slice(x);
            y.copy_from_slice(v.as_slice());
            Ok(())
        })
        .unwrap();
        assert!(ritz.converged);
        let want = [
            Complex::new(-1.02, 0.0),
            Complex::from_polar(0.97, 0.8),
            Complex::from_polar(0.97, -0.8),
            Complex::new(0.6, 0.0),
            Complex::from_polar(0.45, 2.0),
            Complex::from_polar(0.45, -2.0),
        ];
        assert_eq!(ritz.values.len(), 6);
        for (got, want) in ritz.values.iter().zip(&want) {
            assert!((got - want).norm() < 1e-10, "{got} vs {want}");
        }
        assert!(ritz.basis.len() < 60, "{} actions", ritz.basis.len());
        // The same space with the exact operator projected: the same values.
        let images: Vec<Vec<f64>> = ritz
            .basis
            .iter()
            .map(|v| (&a * DVector::from_column_slice(v)).as_slice().to_vec())
            .collect();
        let projected = projected_eigenvalues(&ritz.basis, &images);
        for (got, want) in projected.iter().zip(&want) {
            assert!((got - want).norm() < 1e-9, "{got} vs {want}");
        }
    }

    /// A matrix of rank 3: the space becomes invariant after 3 actions and the values are
    /// exact.
    #[test]
    fn stops_on_an_invariant_space() {
        let n = 30;
        let u = DMatrix::from_fn(n, 3, |i, j| ((i + 1) as f64 * (j + 2) as f64).sin());
        let v = DMatrix::from_fn(3, n, |i, j| ((i + 3) as f64 * (j + 1) as f64).cos() / 10.0);
        let a = &u * &v;
        let want = (&v * &u).complex_eigenvalues();
        let ritz = leading_eigenvalues::<()>(n, &vec![1.0; n], &Arnoldi::default(), |x, y| {
            y.copy_from_slice((&a * DVector::from_column_slice(x)).as_slice());
            Ok(())
        })
        .unwrap();
        assert!(ritz.converged);
        assert!(ritz.basis.len() <= 4);
        for w in want.iter() {
            assert!(ritz.values.iter().any(|g| (g - w).norm() < 1e-12), "{w}");
        }
    }
}
