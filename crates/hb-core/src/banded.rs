//! Banded LU with partial pivoting (complex), and the reverse Cuthill-McKee ordering that makes
//! a structure's matrices banded.
//!
//! Finite-element structures (beams, shafts, chains of masses) couple each dof to a few
//! neighbours, so after a reverse Cuthill-McKee renumbering their matrices have a small
//! bandwidth `b` and factorise in `O(n b^2)` with `O(n b)` storage. The factorisation is the
//! one of LAPACK's `zgbtf2`: `A = P L U`, `L` unit lower with `kl` subdiagonals, `U` upper with
//! `kl + ku` superdiagonals (the room row exchanges need).

use nalgebra::Complex;

type C64 = Complex<f64>;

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

/// A square complex band matrix of order `n` with `kl` sub- and `ku` superdiagonals, stored for
/// factorisation (column `j`, row `i` at `ab[j * ldab + kl + ku + i - j]`).
#[derive(Debug, Clone)]
pub struct BandMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    ab: Vec<C64>,
}

impl BandMatrix {
    /// The zero band matrix.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        Self {
            n,
            kl,
            ku,
            ab: vec![C64::new(0.0, 0.0); n * (2 * kl + ku + 1)],
        }
    }

    fn ldab(&self) -> usize {
        2 * self.kl + self.ku + 1
    }

    /// Order `n`.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Sets every entry to zero (the bandwidths stay).
    pub fn clear(&mut self) {
        self.ab.fill(C64::new(0.0, 0.0));
    }

    /// Adds `v` to entry `(i, j)`.
    ///
    /// # Panics
    /// If `(i, j)` is outside the band.
    pub fn add(&mut self, i: usize, j: usize, v: C64) {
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
    pub fn mul_add(&self, x: &[C64], y: &mut [C64]) {
        let (ld, kv) = (self.ldab(), self.kl + self.ku);
        for (j, xj) in x.iter().enumerate().take(self.n) {
            let lo = j.saturating_sub(self.ku);
            let hi = (j + self.kl).min(self.n - 1);
            for (i, yi) in y.iter_mut().enumerate().take(hi + 1).skip(lo) {
                *yi += self.ab[j * ld + kv + i - j] * xj;
            }
        }
    }

    /// Factorises in place, `A = P L U`.
    ///
    /// # Errors
    /// The column (from 0) whose pivot is zero: the matrix is singular.
    pub fn factor(mut self) -> Result<BandLu, usize> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let (ld, kv) = (self.ldab(), kl + ku);
        let mut pivots = vec![0; n];
        let mut ju = 0;
        let ab = &mut self.ab;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            let col = j * ld + kv;
            let mut jp = 0;
            let mut best = ab[col].l1_norm();
            for r in 1..=km {
                let a = ab[col + r].l1_norm();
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
            let inv = ab[col].inv();
            for r in 1..=km {
                ab[col + r] *= inv;
            }
            for c in j + 1..=ju {
                let t = ab[c * ld + kv + j - c];
                if t != C64::new(0.0, 0.0) {
                    for r in 1..=km {
                        let l = ab[col + r];
                        ab[c * ld + kv + j + r - c] -= l * t;
                    }
                }
            }
        }
        Ok(BandLu { band: self, pivots })
    }
}

/// The factors of a [`BandMatrix`].
#[derive(Debug, Clone)]
pub struct BandLu {
    band: BandMatrix,
    pivots: Vec<usize>,
}

impl BandLu {
    /// Solves `A x = b` in place.
    pub fn solve(&self, b: &mut [C64]) {
        let BandMatrix { n, kl, ku, ref ab } = self.band;
        let ld = self.band.ldab();
        let kv = kl + ku;
        for j in 0..n {
            let p = self.pivots[j];
            if p != j {
                b.swap(j, p);
            }
            let bj = b[j];
            let km = kl.min(n - 1 - j);
            for r in 1..=km {
                b[j + r] -= ab[j * ld + kv + r] * bj;
            }
        }
        for j in (0..n).rev() {
            b[j] /= ab[j * ld + kv];
            let bj = b[j];
            for i in j.saturating_sub(kv)..j {
                b[i] -= ab[j * ld + kv + i - j] * bj;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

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
