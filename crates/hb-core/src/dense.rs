//! Dense LU factorisation with partial pivoting, blocked for the cache, that reproduces
//! nalgebra's `LU` bit for bit.
//!
//! The balance's Jacobians (66 to a few hundred unknowns) are factorised at every Newton
//! iteration; nalgebra's right-looking LU streams the whole trailing matrix through the cache
//! once per pivot. Here the trailing columns are updated once per group of [`GROUP`] pivots: the
//! group's multipliers stay in L1 while each trailing column takes its `GROUP` updates in one
//! pass. Every entry still receives the same updates in the same pivot order, each rounded as
//! `a - l u` (nalgebra's `axpy(-u, l, 1)` rounds identically: `-u l` is exact negation and the
//! factors of one are exact), the pivot is the first entry of largest modulus, a column without
//! a non-zero pivot is skipped, and the triangular solves run in nalgebra's order; so the
//! factors, solutions and determinant signs are those of `DMatrix::lu` exactly (tested), and
//! every result computed through it is unchanged.

use nalgebra::{DMatrix, DVector};

/// Pivots whose updates a trailing column takes in one pass.
pub const GROUP: usize = 8;

/// An LU factorisation `P A = L U` of a square matrix (column-major storage; `L` unit lower
/// below the diagonal, `U` on and above it).
#[derive(Debug, Clone)]
pub struct Lu {
    n: usize,
    lu: Vec<f64>,
    /// The row exchanges `(i, p)` in the order they were made.
    swaps: Vec<(usize, usize)>,
}

impl Lu {
    /// Factorises the square matrix `m`.
    ///
    /// # Panics
    /// If `m` is not square.
    pub fn new(m: DMatrix<f64>) -> Self {
        assert_eq!(m.nrows(), m.ncols(), "LU of a square matrix");
        let n = m.nrows();
        let mut lu: Vec<f64> = m.data.into();
        let swaps = factorise(n, &mut lu);
        Self { n, lu, swaps }
    }

    /// The factors' storage as a matrix of the same shape (its entries are the factors), to be
    /// overwritten with the next matrix to factorise instead of allocating another.
    pub fn into_matrix(self) -> DMatrix<f64> {
        DMatrix::from_vec(self.n, self.n, self.lu)
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        self.lu[j * self.n + i]
    }

    /// Solves `A x = b` in place; false (with `b` partly overwritten) when `U` has a zero
    /// on its diagonal.
    ///
    /// # Panics
    /// If `b` does not have the dimension's length.
    pub fn solve_in_place(&self, b: &mut [f64]) -> bool {
        let n = self.n;
        assert_eq!(b.len(), n, "LU solve: right-hand side length");
        for &(i, p) in &self.swaps {
            b.swap(i, p);
        }
        // Unit lower: b[i+1..] -= b[i] L[i+1.., i].
        for i in 0..n.saturating_sub(1) {
            let c = b[i];
            let col = &self.lu[i * n + i + 1..(i + 1) * n];
            for (y, l) in b[i + 1..].iter_mut().zip(col) {
                *y -= c * l;
            }
        }
        // Upper, from the last row: b[i] /= U[i, i]; b[..i] -= b[i] U[..i, i].
        for i in (0..n).rev() {
            let d = self.at(i, i);
            if d == 0.0 {
                return false;
            }
            let c = b[i] / d;
            b[i] = c;
            let col = &self.lu[i * n..i * n + i];
            for (y, u) in b[..i].iter_mut().zip(col) {
                *y -= c * u;
            }
        }
        true
    }

    /// `A^-1 b`, or `None` when `U` has a zero on its diagonal.
    pub fn solve(&self, b: &DVector<f64>) -> Option<DVector<f64>> {
        let mut x = b.clone();
        self.solve_in_place(x.as_mut_slice()).then_some(x)
    }

    /// [`Lu::solve`] in place ([`Lu::solve_in_place`]).
    pub fn solve_mut(&self, b: &mut DVector<f64>) -> bool {
        self.solve_in_place(b.as_mut_slice())
    }

    /// `A^-1 B` column by column, or `None` when `U` has a zero on its diagonal.
    pub fn solve_matrix(&self, b: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        let mut x = b.clone();
        x.column_iter_mut()
            .all(|mut c| self.solve_in_place(c.as_mut_slice()))
            .then_some(x)
    }

    /// The sign of the determinant: the product of the signs of `U`'s diagonal (`signum`, so a
    /// zero counts by its sign bit) and of the permutation.
    pub fn det_sign(&self) -> f64 {
        let diag = (0..self.n).fold(1.0, |s, i| s * self.at(i, i).signum());
        let parity = self.swaps.iter().filter(|(i, p)| i != p).count();
        if parity % 2 == 0 {
            diag
        } else {
            -diag
        }
    }

    /// The diagonal of `U`.
    pub fn u_diagonal(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.at(i, i)).collect()
    }
}

/// The blocked factorisation of the column-major `n x n` matrix `a` in place; returns the row
/// exchanges.
fn factorise(n: usize, a: &mut [f64]) -> Vec<(usize, usize)> {
    let mut swaps = Vec::with_capacity(n);
    let mut k0 = 0;
    while k0 < n {
        let k1 = (k0 + GROUP).min(n);
        // The group's columns, right-looking among themselves; `live[p]` for a pivot with a
        // non-zero diagonal (nalgebra skips a column whose largest entry is zero).
        let mut live = [false; GROUP];
        let first_swap = swaps.len();
        for k in k0..k1 {
            let col = &a[k * n..(k + 1) * n];
            let mut piv = k;
            let mut max = col[k].abs();
            for (i, v) in col.iter().enumerate().skip(k + 1) {
                if v.abs() > max {
                    max = v.abs();
                    piv = i;
                }
            }
            let diag = col[piv];
            if diag == 0.0 {
                continue;
            }
            live[k - k0] = true;
            if piv != k {
                // The group's own columns now; the others take the group's exchanges in order
                // below, before anything else touches them (the same data moves).
                swaps.push((k, piv));
                for j in k0..k1 {
                    a.swap(j * n + k, j * n + piv);
                }
            }
            let inv = 1.0 / diag;
            for v in &mut a[k * n + k + 1..(k + 1) * n] {
                *v *= inv;
            }
            let (left, right) = a.split_at_mut((k + 1) * n);
            let l = &left[k * n + k + 1..(k + 1) * n];
            for j in k + 1..k1 {
                let col = &mut right[(j - k - 1) * n..(j - k) * n];
                let u = col[k];
                for (y, l) in col[k + 1..].iter_mut().zip(l) {
                    *y -= l * u;
                }
            }
        }
        let group_swaps = &swaps[first_swap..];
        for col in a[..k0 * n].chunks_exact_mut(n) {
            for &(i, p) in group_swaps {
                col.swap(i, p);
            }
        }
        // The trailing columns: each takes the group's exchanges, then its updates in one pass.
        let (left, right) = a.split_at_mut(k1 * n);
        let panel = &left[k0 * n..];
        let all_live = live[..k1 - k0].iter().all(|&x| x);
        for col in right.chunks_exact_mut(n) {
            for &(i, p) in group_swaps {
                col.swap(i, p);
            }
            // The rows of the group itself: row k's value is final once the earlier pivots of
            // the group have updated it.
            let mut u = [0.0; GROUP];
            for k in k0..k1 {
                u[k - k0] = col[k];
                if !live[k - k0] {
                    continue;
                }
                let l = &panel[(k - k0) * n..(k - k0 + 1) * n];
                for (y, l) in col[k + 1..k1].iter_mut().zip(&l[k + 1..k1]) {
                    *y -= l * u[k - k0];
                }
            }
            let below = &mut col[k1..];
            if all_live && k1 - k0 == GROUP {
                let l: [&[f64]; GROUP] = std::array::from_fn(|p| &panel[p * n + k1..(p + 1) * n]);
                group_update(below, &l, &u);
            } else {
                for k in k0..k1 {
                    if !live[k - k0] {
                        continue;
                    }
                    let l = &panel[(k - k0) * n + k1..(k - k0 + 1) * n];
                    for (y, l) in below.iter_mut().zip(l) {
                        *y -= l * u[k - k0];
                    }
                }
            }
        }
        k0 = k1;
    }
    swaps
}

/// `y[i] -= l[0][i] u[0]`, then `l[1][i] u[1]`, ... for every row `i` of `y`: each entry takes
/// the group's updates in pivot order, each rounded as `a - l u`. Four rows at a time, so that
/// their chains of dependent updates overlap (`lu/131` 250 us against 273 us one row at a
/// time, measured alongside; eight rows gain nothing more).
#[inline]
fn group_update(y: &mut [f64], l: &[&[f64]; GROUP], u: &[f64; GROUP]) {
    const ROWS: usize = 4;
    let m = y.len();
    let l: [&[f64]; GROUP] = std::array::from_fn(|p| &l[p][..m]);
    let mut chunks = y.chunks_exact_mut(ROWS);
    let mut i = 0;
    for c in &mut chunks {
        let mut v: [f64; ROWS] = std::array::from_fn(|j| c[j]);
        for p in 0..GROUP {
            let (lp, up) = (&l[p][i..i + ROWS], u[p]);
            for j in 0..ROWS {
                v[j] -= lp[j] * up;
            }
        }
        c.copy_from_slice(&v);
        i += ROWS;
    }
    for (k, y) in chunks.into_remainder().iter_mut().enumerate() {
        let mut v = *y;
        for p in 0..GROUP {
            v -= l[p][i + k] * u[p];
        }
        *y = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::lcg;

    fn random(n: usize, seed: &mut u64) -> DMatrix<f64> {
        DMatrix::from_fn(n, n, |_, _| lcg(seed))
    }

    /// Factors, solutions and determinant signs equal nalgebra's `LU` bit for bit, on random
    /// matrices of every size up to 70 and a few larger, on matrices with zero columns
    /// (skipped pivots) and with repeated entries (ties for the pivot).
    #[test]
    fn equals_nalgebra_bit_for_bit() {
        let mut seed = 7;
        let mut cases = Vec::new();
        for n in (1..=70).chain([97, 131, 200]) {
            cases.push(random(n, &mut seed));
        }
        for n in [5usize, 9, 17] {
            let mut m = random(n, &mut seed);
            m.column_mut(2).fill(0.0);
            m.column_mut(n - 1).fill(0.0);
            cases.push(m);
            // Ties: entries from a small set.
            cases.push(DMatrix::from_fn(n, n, |i, j| {
                ((i * 7 + j * 3) % 5) as f64 - 2.0
            }));
        }
        for m in cases {
            let n = m.nrows();
            let reference = m.clone().lu();
            let ours = Lu::new(m.clone());
            let r = reference.lu_internal();
            for j in 0..n {
                for i in 0..n {
                    assert_eq!(
                        ours.at(i, j).to_bits(),
                        r[(i, j)].to_bits(),
                        "n {n} entry ({i}, {j})"
                    );
                }
            }
            // The same bits, or both singular.
            let same = |x: Option<&[f64]>, y: Option<&[f64]>| match (x, y) {
                (Some(x), Some(y)) => x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits()),
                (x, y) => x.is_none() && y.is_none(),
            };
            let b = DVector::from_fn(n, |i, _| 1.0 + i as f64 * 0.25);
            let (x, y) = (reference.solve(&b), ours.solve(&b));
            assert!(
                same(
                    x.as_ref().map(|v| v.as_slice()),
                    y.as_ref().map(|v| v.as_slice())
                ),
                "n {n}"
            );
            if let Some(y) = &y {
                // And it solves the system.
                let res = (&m * y - &b).amax();
                assert!(res < 1e-9 * (1.0 + y.amax()), "n {n}: residual {res}");
            }
            let bm = DMatrix::from_fn(n, 2, |i, j| (i as f64 - j as f64 * 3.0).sin());
            let (x, y) = (reference.solve(&bm), ours.solve_matrix(&bm));
            assert!(
                same(
                    x.as_ref().map(|v| v.as_slice()),
                    y.as_ref().map(|v| v.as_slice())
                ),
                "n {n}"
            );
            let sign = reference
                .u()
                .diagonal()
                .iter()
                .fold(1.0, |s, d| s * d.signum())
                * reference.p().determinant::<f64>();
            assert_eq!(ours.det_sign(), sign, "n {n}");
        }
    }

    /// The determinant's sign against the closed form of a permuted diagonal matrix.
    #[test]
    fn determinant_sign_of_a_permuted_diagonal() {
        // The cyclic permutation of 3 is even, of 4 odd.
        for (n, sign) in [(3usize, 1.0), (4, -1.0)] {
            let m = DMatrix::from_fn(n, n, |i, j| if (i + 1) % n == j { 2.0 } else { 0.0 });
            assert_eq!(Lu::new(m).det_sign(), sign);
        }
        let m = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, -3.0, 2.0]));
        assert_eq!(Lu::new(m).det_sign(), -1.0);
    }
}
