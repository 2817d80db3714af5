//! Banded LU with partial pivoting (real or complex), and the reverse Cuthill-McKee ordering that makes
//! a structure's matrices banded.
//!
//! Finite-element structures (beams, shafts, chains of masses) couple each dof to a few
//! neighbours, so after a reverse Cuthill-McKee renumbering their matrices have a small
//! bandwidth `b` and factorise in `O(n b^2)` with `O(n b)` storage. The factorisation is the
//! one of LAPACK's `zgbtf2`: `A = P L U`, `L` unit lower with `kl` subdiagonals, `U` upper with
//! `kl + ku` superdiagonals (the room row exchanges need).

use nalgebra::ComplexField;

#[cfg(test)]
type C64 = nalgebra::Complex<f64>;

/// The reverse Cuthill-McKee order of the graph `neighbours` (symmetric adjacency lists):
/// `order[new] = old`. Each connected component is numbered by breadth-first search from a
/// node of least degree, neighbours in increasing degree, then the whole order is reversed.
pub fn reverse_cuthill_mckee(neighbours: &[Vec<usize>]) -> Vec<usize> {
    let n = neighbours.len();
    let degree: Vec<usize> = neighbours.iter().map(Vec::len).collect();
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&i| (degree[i], i));
    let mut seen = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for &start in &by_degree {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let mut head = order.len();
        order.push(start);
        while head < order.len() {
            let v = order[head];
            head += 1;
            let mut next: Vec<usize> = neighbours[v]
                .iter()
                .copied()
                .filter(|&w| !seen[w])
                .collect();
            next.sort_by_key(|&w| (degree[w], w));
            next.dedup();
            for w in next {
                seen[w] = true;
                order.push(w);
            }
        }
    }
    order.reverse();
    order
}

/// A square band matrix (entries `f64` or `Complex<f64>`) of order `n` with `kl` sub- and `ku`
/// superdiagonals, stored for factorisation (column `j`, row `i` at
/// `ab[j * ldab + kl + ku + i - j]`).
#[derive(Debug, Clone)]
pub struct BandMatrix<T> {
    n: usize,
    kl: usize,
    ku: usize,
    ab: Vec<T>,
}

impl<T: ComplexField<RealField = f64> + Copy> BandMatrix<T> {
    /// The zero band matrix.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        Self {
            n,
            kl,
            ku,
            ab: vec![T::zero(); n * (2 * kl + ku + 1)],
        }
    }

    fn ldab(&self) -> usize {
        2 * self.kl + self.ku + 1
    }

    /// Order `n`.
    pub fn order(&self) -> usize {
        self.n
    }

    /// The bandwidths `(kl, ku)`.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    /// Sets every entry to zero (the bandwidths stay).
    pub fn clear(&mut self) {
        self.ab.fill(T::zero());
    }

    /// Adds `v` to entry `(i, j)`.
    ///
    /// # Panics
    /// If `(i, j)` is outside the band.
    pub fn add(&mut self, i: usize, j: usize, v: T) {
        assert!(
            i < self.n && j < self.n && i <= j + self.kl && j <= i + self.ku,
            "entry ({i}, {j}) outside the band (kl {}, ku {})",
            self.kl,
            self.ku
        );
        let ld = self.ldab();
        self.ab[j * ld + self.kl + self.ku + i - j] += v;
    }

    /// `y += A x` (before factorisation).
    pub fn mul_add(&self, x: &[T], y: &mut [T]) {
        let (n, kl, ku) = (self.n as isize, self.kl as isize, self.ku as isize);
        let (ld, kv) = (self.ldab(), self.kl + self.ku);
        // Diagonal by diagonal: entry (i, i + o) sits at `(i + o) ld + kv - o`, a stride of
        // `ld` along the diagonal, and the rows are independent.
        for o in -kl..=ku {
            let (i0, i1) = ((-o).max(0), (n - o).min(n));
            if i0 >= i1 {
                continue;
            }
            let start = ((i0 + o) as usize) * ld + (kv as isize - o) as usize;
            let diag = self.ab[start..].iter().step_by(ld);
            let (i0, i1, j0) = (i0 as usize, i1 as usize, (i0 + o) as usize);
            for ((yi, xj), a) in y[i0..i1].iter_mut().zip(&x[j0..j0 + i1 - i0]).zip(diag) {
                *yi += *a * *xj;
            }
        }
    }

    /// `A + sum s_i B_i`, the `B_i` of the same order and bandwidths at most `A`'s.
    ///
    /// # Panics
    /// If a `B_i` is of another order or wider.
    pub fn combined(&self, terms: &[(&BandMatrix<T>, T)]) -> BandMatrix<T> {
        let mut out = self.clone();
        let (ld, kv) = (self.ldab(), self.kl + self.ku);
        for (b, s) in terms {
            assert!(
                b.n == self.n && b.kl <= self.kl && b.ku <= self.ku,
                "a band of the same order within this one's"
            );
            let (bld, bkv) = (b.ldab(), b.kl + b.ku);
            for j in 0..self.n {
                let lo = j.saturating_sub(b.ku);
                let hi = (j + b.kl).min(self.n - 1);
                for i in lo..=hi {
                    out.ab[j * ld + kv + i - j] += *s * b.ab[j * bld + bkv + i - j];
                }
            }
        }
        out
    }

    /// Factorises in place, `A = P L U`.
    ///
    /// # Errors
    /// The column (from 0) whose pivot is zero: the matrix is singular.
    pub fn factor(mut self) -> Result<BandLu<T>, usize> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let (ld, kv) = (self.ldab(), kl + ku);
        let mut pivots = vec![0; n];
        let mut ju = 0;
        let ab = &mut self.ab;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            let col = j * ld + kv;
            let mut jp = 0;
            let mut best = ab[col].norm1();
            for r in 1..=km {
                let a = ab[col + r].norm1();
                if a > best {
                    best = a;
                    jp = r;
                }
            }
            pivots[j] = j + jp;
            if best == 0.0 || !best.is_finite() {
                return Err(j);
            }
            ju = ju.max((j + ku + jp).min(n - 1));
            if jp != 0 {
                for c in j..=ju {
                    ab.swap(c * ld + kv + j - c, c * ld + kv + j + jp - c);
                }
            }
            let inv = T::one() / ab[col];
            for r in 1..=km {
                ab[col + r] *= inv;
            }
            for c in j + 1..=ju {
                let t = ab[c * ld + kv + j - c];
                if t != T::zero() {
                    for r in 1..=km {
                        let l = ab[col + r];
                        ab[c * ld + kv + j + r - c] -= l * t;
                    }
                }
            }
        }
        // Row exchanges widen U beyond ku only where they happened.
        let upper = (0..n)
            .map(|j| {
                let col = j * ld + kv;
                (1..=kv.min(j))
                    .rev()
                    .find(|&d| ab[col - d] != T::zero())
                    .unwrap_or(0)
            })
            .max()
            .unwrap_or(0);
        let inverse = (0..n).map(|j| T::one() / ab[j * ld + kv]).collect();
        Ok(BandLu {
            band: self,
            pivots,
            upper,
            inverse,
        })
    }
}

/// The factors of a [`BandMatrix`].
#[derive(Debug, Clone)]
pub struct BandLu<T> {
    band: BandMatrix<T>,
    pivots: Vec<usize>,
    /// The upper bandwidth of `U` (`ku` without row exchanges, up to `kl + ku` with them).
    upper: usize,
    /// `1 / U_jj`.
    inverse: Vec<T>,
}

impl<T: ComplexField<RealField = f64> + Copy> BandLu<T> {
    /// The upper bandwidth of `U`.
    pub fn upper(&self) -> usize {
        self.upper
    }

    /// Solves `A x = b` in place.
    pub fn solve(&self, b: &mut [T]) {
        let (n, kl, ku, ab) = (self.band.n, self.band.kl, self.band.ku, &self.band.ab);
        let ld = self.band.ldab();
        let kv = kl + ku;
        if kl == 1 && self.upper == 1 && n > 1 {
            // Tridiagonal factors (a path of dofs, as a chain in band order): the same
            // operations without the general loops' bookkeeping.
            for j in 0..n - 1 {
                let p = self.pivots[j];
                if p != j {
                    b.swap(j, p);
                }
                let bj = b[j];
                b[j + 1] -= ab[j * ld + kv + 1] * bj;
            }
            for j in (1..n).rev() {
                b[j] *= self.inverse[j];
                let bj = b[j];
                b[j - 1] -= ab[j * ld + kv - 1] * bj;
            }
            b[0] *= self.inverse[0];
            return;
        }
        for j in 0..n {
            let p = self.pivots[j];
            if p != j {
                b.swap(j, p);
            }
            let bj = b[j];
            let km = kl.min(n - 1 - j);
            if km > 0 && bj != T::zero() {
                let l = &ab[j * ld + kv + 1..j * ld + kv + 1 + km];
                for (bi, li) in b[j + 1..=j + km].iter_mut().zip(l) {
                    *bi -= *li * bj;
                }
            }
        }
        for j in (0..n).rev() {
            b[j] *= self.inverse[j];
            let bj = b[j];
            let lo = j.saturating_sub(self.upper);
            if lo < j && bj != T::zero() {
                let start = j * ld + kv + lo - j;
                let u = &ab[start..start + j - lo];
                for (bi, ui) in b[lo..j].iter_mut().zip(u) {
                    *bi -= *ui * bj;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::lcg;
    use nalgebra::DMatrix;

    /// Random band matrices whose leading entries are small (so rows must be exchanged): the
    /// banded solve equals nalgebra's dense complex LU to round-off.
    #[test]
    fn banded_solve_matches_dense_lu() {
        let mut seed = 7;
        for &(n, kl, ku) in &[
            (1, 0, 0),
            (5, 1, 1),
            (12, 2, 3),
            (30, 3, 1),
            (40, 0, 2),
            (9, 8, 8),
        ] {
            let mut band = BandMatrix::zeros(n, kl, ku);
            let mut dense = DMatrix::<C64>::zeros(n, n);
            for i in 0..n {
                for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                    let scale = if i == j { 1e-3 } else { 1.0 };
                    let v = C64::new(lcg(&mut seed), lcg(&mut seed)) * scale;
                    band.add(i, j, v);
                    dense[(i, j)] += v;
                }
            }
            let b: Vec<C64> = (0..n)
                .map(|_| C64::new(lcg(&mut seed), lcg(&mut seed)))
                .collect();
            let mut ax = vec![C64::new(0.0, 0.0); n];
            band.mul_add(&b, &mut ax);
            let dense_ax = &dense * nalgebra::DVector::from_column_slice(&b);
            for i in 0..n {
                assert!((ax[i] - dense_ax[i]).norm() < 1e-15 * (1.0 + dense_ax[i].norm()));
            }
            let want = dense
                .clone()
                .lu()
                .solve(&nalgebra::DVector::from_column_slice(&b))
                .unwrap();
            let lu = band.factor().unwrap();
            let mut x = b.clone();
            lu.solve(&mut x);
            let scale = want.iter().fold(0.0_f64, |m, v| m.max(v.norm()));
            for i in 0..n {
                assert!(
                    (x[i] - want[i]).norm() <= 1e-11 * scale,
                    "n {n} kl {kl} ku {ku}: x[{i}] {} vs {}",
                    x[i],
                    want[i]
                );
            }
        }
    }

    /// The real path with row exchanges, and `combined` against the dense sum.
    #[test]
    fn real_banded_solve_and_combination_match_dense() {
        let mut seed = 11;
        let (n, kl, ku) = (25, 2, 1);
        let mut a = BandMatrix::<f64>::zeros(n, kl, ku);
        let mut d = BandMatrix::<f64>::zeros(n, 0, 0);
        let mut dense = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                let v = lcg(&mut seed) * if i == j { 1e-3 } else { 1.0 };
                a.add(i, j, v);
                dense[(i, j)] += v;
            }
            let v = lcg(&mut seed);
            d.add(i, i, v);
            dense[(i, i)] += 0.5 * v;
        }
        let sum = a.combined(&[(&d, 0.5)]);
        let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let want = dense
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&b))
            .unwrap();
        let lu = sum.factor().unwrap();
        let mut x = b.clone();
        lu.solve(&mut x);
        for i in 0..n {
            assert!((x[i] - want[i]).abs() <= 1e-11 * want.amax(), "x[{i}]");
        }
    }

    /// A diagonally dominant tridiagonal matrix (no row exchanges: the tridiagonal path).
    #[test]
    fn tridiagonal_solve_matches_dense() {
        let mut seed = 13;
        let n = 40;
        let mut a = BandMatrix::<f64>::zeros(n, 1, 1);
        let mut dense = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(1)..(i + 2).min(n) {
                let v = if i == j {
                    4.0 + lcg(&mut seed)
                } else {
                    lcg(&mut seed)
                };
                a.add(i, j, v);
                dense[(i, j)] = v;
            }
        }
        let lu = a.factor().unwrap();
        assert_eq!(lu.upper(), 1);
        let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let want = dense
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&b))
            .unwrap();
        let mut x = b.clone();
        lu.solve(&mut x);
        for i in 0..n {
            assert!((x[i] - want[i]).abs() <= 1e-14 * want.amax(), "x[{i}]");
        }
    }

    #[test]
    fn singular_band_matrix_names_its_column() {
        let mut band = BandMatrix::zeros(3, 1, 1);
        band.add(0, 0, C64::new(1.0, 0.0));
        band.add(1, 0, C64::new(1.0, 0.0));
        band.add(2, 2, C64::new(1.0, 0.0));
        assert_eq!(band.factor().err(), Some(1));
    }

    /// A path graph numbered at random: reverse Cuthill-McKee gives it bandwidth 1, and the
    /// order is a permutation.
    #[test]
    fn rcm_orders_a_shuffled_path_with_bandwidth_one() {
        let n = 50;
        let mut label: Vec<usize> = (0..n).collect();
        let mut seed = 3;
        for i in (1..n).rev() {
            let j = ((lcg(&mut seed) + 0.5) * (i + 1) as f64) as usize % (i + 1);
            label.swap(i, j);
        }
        let mut nb = vec![Vec::new(); n];
        for i in 0..n - 1 {
            nb[label[i]].push(label[i + 1]);
            nb[label[i + 1]].push(label[i]);
        }
        let order = reverse_cuthill_mckee(&nb);
        let mut pos = vec![usize::MAX; n];
        for (new, &old) in order.iter().enumerate() {
            pos[old] = new;
        }
        assert!(pos.iter().all(|&p| p < n));
        let band = (0..n)
            .flat_map(|v| nb[v].iter().map(move |&w| (v, w)))
            .map(|(v, w)| pos[v].abs_diff(pos[w]))
            .max()
            .unwrap();
        assert_eq!(band, 1);
    }
}
