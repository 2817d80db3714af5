//! A model's linear matrix (`M`, `C`, `K` or `G`): stored sparse (CSR, nalgebra-sparse), with
//! its dense row-major form built on first use. The dense path (the full balance, the
//! monodromy matrix, the time domain: at most tens of dofs) reads the dense form; the
//! large-model path reads only the CSR, so a finite-element structure of thousands of dofs is
//! never stored `n x n`.

use std::sync::OnceLock;

use nalgebra_sparse::{CooMatrix, CsrMatrix};

/// A square matrix stored as CSR, its dense row-major form built on first use (or kept from
/// construction when given dense).
#[derive(Debug, Clone)]
pub struct Matrix {
    csr: CsrMatrix<f64>,
    dense: OnceLock<Vec<f64>>,
}

impl Matrix {
    /// The `n x n` zero matrix.
    pub fn zeros(n: usize) -> Self {
        Self::from_entries(n, std::iter::empty())
    }

    /// From its dense row-major entries (`a.len() = n^2`), kept as the dense form; the CSR
    /// holds the nonzero ones.
    ///
    /// # Panics
    /// When `a.len()` is not a square.
    pub fn from_dense(a: Vec<f64>) -> Self {
        let n = a.len().isqrt();
        assert_eq!(n * n, a.len(), "a square matrix's entries");
        let mut coo = CooMatrix::new(n, n);
        for i in 0..n {
            for j in 0..n {
                if a[i * n + j] != 0.0 {
                    coo.push(i, j, a[i * n + j]);
                }
            }
        }
        let dense = OnceLock::new();
        let _ = dense.set(a);
        Self {
            csr: CsrMatrix::from(&coo),
            dense,
        }
    }

    /// From entries `((i, j), value)` with distinct positions (duplicates summed by the
    /// caller, in its order); exact zeros are dropped, as [`Matrix::from_dense`] drops them.
    ///
    /// # Panics
    /// When a position repeats or lies outside `n x n`.
    pub fn from_entries(
        n: usize,
        entries: impl IntoIterator<Item = ((usize, usize), f64)>,
    ) -> Self {
        let mut coo = CooMatrix::new(n, n);
        for ((i, j), v) in entries {
            if v != 0.0 {
                coo.push(i, j, v);
            }
        }
        let csr = CsrMatrix::from(&coo);
        assert_eq!(csr.nnz(), coo.nnz(), "distinct positions");
        Self {
            csr,
            dense: OnceLock::new(),
        }
    }

    /// Its size `n`.
    pub fn n(&self) -> usize {
        self.csr.nrows()
    }

    /// The CSR form.
    pub fn csr(&self) -> &CsrMatrix<f64> {
        &self.csr
    }

    /// The dense row-major form, built on first use.
    pub fn dense(&self) -> &[f64] {
        self.dense.get_or_init(|| {
            let n = self.n();
            let mut a = vec![0.0; n * n];
            for (i, j, v) in self.csr.triplet_iter() {
                a[i * n + j] = *v;
            }
            a
        })
    }

    /// Whether the dense form exists (given at construction or built by [`Matrix::dense`]).
    pub fn has_dense(&self) -> bool {
        self.dense.get().is_some()
    }

    /// Entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        match self.csr.get_entry(i, j) {
            Some(e) => e.into_value(),
            None => 0.0,
        }
    }

    /// Whether every nonzero lies on the diagonal.
    pub fn is_diagonal(&self) -> bool {
        self.csr.triplet_iter().all(|(i, j, _)| i == j)
    }

    /// The largest entry's modulus.
    pub fn max_abs(&self) -> f64 {
        self.csr.values().iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    /// The entry pair `(i, j)`, `i < j`, whose difference `|a_ij - a_ji|` is largest, with that
    /// difference; `None` for a symmetric matrix (every pair within `tol` of each other).
    pub fn asymmetry(&self, tol: f64) -> Option<((usize, usize), f64)> {
        let mut worst: Option<((usize, usize), f64)> = None;
        for (i, j, v) in self.csr.triplet_iter() {
            let d = (v - self.get(j, i)).abs();
            if d > tol && worst.is_none_or(|(_, w)| d > w) {
                worst = Some(((i.min(j), i.max(j)), d));
            }
        }
        worst
    }

    /// Cholesky's pivots `d_k` (the squares of the factor's diagonal) of the symmetric matrix
    /// in the reverse Cuthill-McKee order of its pattern, banded (`O(n b^2)` for a bandwidth
    /// `b`): `Ok` with the smallest pivot and its dof when every pivot is positive (the matrix
    /// is positive definite), `Err` with the dof and the value of the first that is not.
    /// Only the lower triangle is read.
    pub fn cholesky_pivots(&self) -> Result<(usize, f64), (usize, f64)> {
        let n = self.n();
        let mut nb = vec![Vec::new(); n];
        for (i, j, _) in self.csr.triplet_iter() {
            if i != j {
                nb[i].push(j);
            }
        }
        for l in &mut nb {
            l.sort_unstable();
            l.dedup();
        }
        let order = crate::banded::reverse_cuthill_mckee(&nb);
        let mut pos = vec![0; n];
        for (new, &old) in order.iter().enumerate() {
            pos[old] = new;
        }
        let b = self
            .csr
            .triplet_iter()
            .map(|(i, j, _)| pos[i].abs_diff(pos[j]))
            .max()
            .unwrap_or(0);
        // Row r of the factor holds columns r - b ..= r at offsets 0 ..= b.
        let w = b + 1;
        let mut l = vec![0.0; n * w];
        for (i, j, &v) in self.csr.triplet_iter() {
            let (r, c) = (pos[i], pos[j]);
            if c <= r {
                l[r * w + (c + b - r)] = v;
            }
        }
        let mut smallest = (0, f64::INFINITY);
        for r in 0..n {
            for c in r.saturating_sub(b)..=r {
                let lo = r.saturating_sub(b).max(c.saturating_sub(b));
                let mut s = l[r * w + (c + b - r)];
                for k in lo..c {
                    s -= l[r * w + (k + b - r)] * l[c * w + (k + b - c)];
                }
                if c == r {
                    if s.is_nan() || s <= 0.0 {
                        return Err((order[r], s));
                    }
                    if s < smallest.1 {
                        smallest = (order[r], s);
                    }
                    l[r * w + b] = s.sqrt();
                } else {
                    l[r * w + (c + b - r)] = s / l[c * w + b];
                }
            }
        }
        Ok(smallest)
    }

    /// The block of the rows and columns `dofs` (in that order), dense.
    pub fn restricted(&self, dofs: &[usize]) -> Matrix {
        let mut at = vec![usize::MAX; self.n()];
        for (k, &d) in dofs.iter().enumerate() {
            at[d] = k;
        }
        let m = dofs.len();
        let mut a = vec![0.0; m * m];
        for (i, j, v) in self.csr.triplet_iter() {
            if at[i] != usize::MAX && at[j] != usize::MAX {
                a[at[i] * m + at[j]] = *v;
            }
        }
        Matrix::from_dense(a)
    }
}

impl Default for Matrix {
    /// The `0 x 0` matrix.
    fn default() -> Self {
        Matrix::zeros(0)
    }
}

impl From<Vec<f64>> for Matrix {
    fn from(a: Vec<f64>) -> Self {
        Matrix::from_dense(a)
    }
}

impl PartialEq for Matrix {
    /// Equal sizes and equal entries (the stored zeros and the dense form's presence aside).
    fn eq(&self, other: &Self) -> bool {
        self.n() == other.n()
            && self.csr.nnz() == other.csr.nnz()
            && self
                .csr
                .triplet_iter()
                .zip(other.csr.triplet_iter())
                .all(|(a, b)| a == b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dense and the entry constructions hold the same matrix: CSR, dense form, entries,
    /// a restricted block; the dense form is built from the CSR when not given.
    #[test]
    fn dense_and_sparse_forms_agree() {
        let dense = vec![2.0, -1.0, 0.0, -1.0, 2.0, -1.0, 0.0, -1.0, 2.0];
        let a = Matrix::from_dense(dense.clone());
        let b = Matrix::from_entries(
            3,
            (0..3)
                .flat_map(|i| (0..3).map(move |j| (i, j)))
                .map(|(i, j)| ((i, j), dense[i * 3 + j])),
        );
        assert_eq!(a, b);
        assert_eq!(b.dense(), &dense[..]);
        assert_eq!(b.csr().nnz(), 7);
        assert_eq!((b.get(0, 1), b.get(0, 2)), (-1.0, 0.0));
        assert!(!b.is_diagonal() && Matrix::from_dense(vec![1.0, 0.0, 0.0, 3.0]).is_diagonal());
        assert_eq!(b.restricted(&[2, 0]).dense(), &[2.0, 0.0, 0.0, 2.0][..]);
        assert_eq!(b.restricted(&[1, 2]).dense(), &[2.0, -1.0, -1.0, 2.0][..]);
        assert_eq!(Matrix::zeros(2).dense(), &[0.0; 4][..]);
    }

    /// The second-difference matrix `tridiag(-1, 2, -1)` of size `n`, shifted by `-s I`, in
    /// a scrambled dof order (so that the reverse Cuthill-McKee order matters).
    fn shifted_laplacian(n: usize, s: f64) -> Matrix {
        let p = |i: usize| (i * 7) % n;
        let mut e = std::collections::BTreeMap::new();
        for i in 0..n {
            e.insert((p(i), p(i)), 2.0 - s);
            if i + 1 < n {
                e.insert((p(i), p(i + 1)), -1.0);
                e.insert((p(i + 1), p(i)), -1.0);
            }
        }
        Matrix::from_entries(n, e)
    }

    /// Positive definite exactly below the smallest eigenvalue `2 - 2 cos(pi / (n + 1))`.
    #[test]
    fn cholesky_pivots_tell_definiteness_at_the_closed_form_eigenvalue() {
        let n = 50;
        let lmin = 2.0 - 2.0 * (std::f64::consts::PI / (n as f64 + 1.0)).cos();
        let below = shifted_laplacian(n, lmin * (1.0 - 1e-6));
        let above = shifted_laplacian(n, lmin * (1.0 + 1e-6));
        let (_, d) = below
            .cholesky_pivots()
            .expect("positive definite below lambda_min");
        assert!(d > 0.0 && d < 1e-3, "{d}");
        assert!(above.cholesky_pivots().is_err());
        assert!(below.asymmetry(0.0).is_none());
    }

    #[test]
    fn asymmetry_finds_the_largest_difference() {
        let m = Matrix::from_dense(vec![1.0, 2.0, 0.0, 2.5, 1.0, 3.0, 0.0, 1.0, 1.0]);
        assert_eq!(m.asymmetry(1e-12), Some(((1, 2), 2.0)));
        assert_eq!(m.max_abs(), 3.0);
    }
}
