//! The coefficient layout of a harmonic series and every operation on it: indices, the
//! embedding of a period-`nu` series into a period-`m nu` one, the odd (half) harmonics of a
//! doubled series, and the reported phase copy of an even-period orbit. One home for these, used
//! by the AFT, the orbit, the error estimate and the branch switching.

/// Index map of the harmonic coefficients of an `ndof`-dof series with `harmonics` harmonics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Layout {
    /// Degrees of freedom.
    pub ndof: usize,
    /// Harmonics `H` (not counting the mean).
    pub harmonics: usize,
}

impl Layout {
    /// Coefficients per degree of freedom, `2H + 1`.
    pub fn block(&self) -> usize {
        2 * self.harmonics + 1
    }
    /// Total number of unknowns, `ndof (2H + 1)`.
    pub fn len(&self) -> usize {
        self.ndof * self.block()
    }
    /// Never true for a valid layout (there is always a mean).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Index of the mean of `dof`.
    pub fn mean(&self, dof: usize) -> usize {
        dof * self.block()
    }
    /// Index of the cosine coefficient of harmonic `k >= 1` of `dof`.
    pub fn cos(&self, dof: usize, k: usize) -> usize {
        dof * self.block() + 2 * k - 1
    }
    /// Index of the sine coefficient of harmonic `k >= 1` of `dof`.
    pub fn sin(&self, dof: usize, k: usize) -> usize {
        dof * self.block() + 2 * k
    }
}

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
    let odd = odd_indices(lay)
        .iter()
        .fold(0.0_f64, |m, &i| m.max(p[i].abs()));
    if all > 0.0 {
        odd / all
    } else {
        0.0
    }
}

/// Flips the odd harmonics of `p` when its first cosine coefficient of dof 0 is positive.
pub fn flip_odd_if_positive(layout: Layout, p: &mut [f64]) {
    if p[layout.cos(0, 1)] > 0.0 {
        for d in 0..layout.ndof {
            for k in (1..=layout.harmonics).step_by(2) {
                p[layout.cos(d, k)] = -p[layout.cos(d, k)];
                p[layout.sin(d, k)] = -p[layout.sin(d, k)];
            }
        }
    }
}
