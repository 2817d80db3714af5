//! Gauss-Legendre rules and the map of the pieces between switching instants.

use super::*;

/// The `n`-point Gauss-Legendre rule on `[0, 1]`: nodes ascending and weights (summing to 1).
/// Newton's iteration on the Legendre polynomial from Tricomi's first guess; exact for
/// polynomials of degree `2n - 1`.
///
/// # Panics
/// If `n == 0`.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(n >= 1, "at least one node");
    let (mut x, mut w) = (vec![0.0; n], vec![0.0; n]);
    let nf = n as f64;
    // Roots in groups of `LANES`, whose recurrences (a division per degree) overlap; each
    // root's arithmetic is that of the root alone.
    const LANES: usize = 4;
    let half = n.div_ceil(2);
    for first in (0..half).step_by(LANES) {
        let lanes = (half - first).min(LANES);
        // The i-th largest roots of P_n on [-1, 1].
        let mut z = [0.0; LANES];
        let mut dp = [1.0; LANES];
        let mut done = [true; LANES];
        for l in 0..lanes {
            z[l] = (std::f64::consts::PI * ((first + l) as f64 + 0.75) / (nf + 0.5)).cos();
            done[l] = false;
        }
        for _ in 0..20 {
            if done.iter().all(|&d| d) {
                break;
            }
            let (mut p0, mut p1) = ([1.0; LANES], z);
            for k in 2..=n {
                let kf = k as f64;
                for l in 0..LANES {
                    let p2 = ((2.0 * kf - 1.0) * z[l] * p1[l] - (kf - 1.0) * p0[l]) / kf;
                    (p0[l], p1[l]) = (p1[l], p2);
                }
            }
            for l in 0..lanes {
                if done[l] {
                    continue;
                }
                let pn = if n == 1 { z[l] } else { p1[l] };
                let pm = if n == 1 { 1.0 } else { p0[l] };
                dp[l] = nf * (z[l] * pn - pm) / (z[l] * z[l] - 1.0);
                let dz = pn / dp[l];
                z[l] -= dz;
                // Newton from Tricomi's guess converges in a few steps; below 1e-15 the next
                // step only moves round-off.
                if dz.abs() <= 1e-15 {
                    done[l] = true;
                }
            }
        }
        for l in 0..lanes {
            let (i, z, dp) = (first + l, z[l], dp[l]);
            let wi = 1.0 / ((1.0 - z * z) * dp * dp);
            // Map [-1, 1] to [0, 1]: x = (1 + z) / 2, weight w / 2 (the weights on [-1, 1] sum
            // to 2).
            x[n - 1 - i] = 0.5 * (1.0 + z);
            x[i] = 0.5 * (1.0 - z);
            w[n - 1 - i] = wi;
            w[i] = wi;
        }
    }
    (x, w)
}

/// The rule size used for `n` nodes: `n` rounded up to a multiple of 4 up to 32, and above to
/// a multiple of an eighth of the power of two below it (at most 1/8 more nodes). Each size is
/// computed once per process at `O(n^2)`; the refined systems of the error estimates need
/// pieces of several hundred nodes, whose sizes this ladder keeps to a few dozen.
pub fn rule_size(n: usize) -> usize {
    if n <= 32 {
        return n.next_multiple_of(4);
    }
    let step = (1usize << (usize::BITS - 1 - n.leading_zeros())) / 8;
    n.next_multiple_of(step)
}

/// The `n`-node rule of a piece between two switching instants, on `[0, 1]`: nodes ascending
/// and weights (summing to 1). Gauss-Legendre in `u` under the map
///
/// ```text
/// x = psi(u),   psi'(u) = C v / (v + e)^(3/2),   v = u (1 - u),   e = (MAP_WIDTH / n)^2,
/// psi(u) = 1/2 + A(u) / (2 A(1)),   A(u) = asin((2u - 1) / sqrt(1 + 4e)) - e (u - 1/2) / ((e + 1/4) sqrt(v + e)),
/// ```
///
/// which is quadratic at both ends (`psi ~ u^2 / (2 e^(3/2))` for `u << e`): a force growing
/// as `(x - a)^(3/2)` from a switching instant becomes `u^3` times a smooth function, so the
/// integrand is smooth and the rule converges spectrally. Away from the ends `psi'` is close
/// to `1 / sqrt(v)`, which undoes Gauss-Legendre's own clustering: the nodes are nearly
/// evenly spaced in `x` over most of the piece, where the cubic `u^2 (3 - 2u)` left them half
/// again as far apart in the middle as on average. The map's branch points lie a distance
/// about `e` outside `[0, 1]`, which limits Gauss-Legendre's convergence: `e` shrinks with
/// `n` as the rule can resolve it. With `MAP_WIDTH = 12` the map's own integral is exact to
/// round-off from 16 nodes up (10 leaves 5e-14 at 16 nodes, 8 leaves 7e-14 at 48; tested).
/// The nodes of the second half mirror the first.
///
/// # Panics
/// If `n == 0`.
pub fn piece_rule(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (u, w) = gauss_legendre(n);
    let e = (MAP_WIDTH / n as f64).powi(2);
    let (s, k) = ((1.0 + 4.0 * e).sqrt(), e / (e + 0.25));
    let big = |u: f64| ((2.0 * u - 1.0) / s).asin() - k * (u - 0.5) / (u * (1.0 - u) + e).sqrt();
    let c = 0.5 / big(1.0);
    let (mut x, mut wx) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n.div_ceil(2) {
        let (ui, v) = (u[i], u[i] * (1.0 - u[i]));
        let xi = if 2 * i + 1 == n {
            0.5
        } else {
            (0.5 + c * big(ui)).max(0.0)
        };
        let wi = w[i] * c * v / ((v + e) * (v + e).sqrt());
        (x[i], wx[i]) = (xi, wi);
        (x[n - 1 - i], wx[n - 1 - i]) = (1.0 - xi, wi);
    }
    (x, wx)
}

/// A piece's rule on `[0, 1]` ([`piece_rule`]): nodes and weights.
pub(super) type Rule = std::sync::Arc<(Vec<f64>, Vec<f64>)>;

/// The `n`-point rule from a table shared by every plan of the process (each rule is computed
/// once: a plan is built for every harmonic balance, refined ones included).
pub(super) fn shared_rule(n: usize) -> Rule {
    static TABLE: std::sync::Mutex<Vec<Option<Rule>>> = std::sync::Mutex::new(Vec::new());
    let table = || {
        TABLE
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    };
    if let Some(Some(rule)) = table().get(n) {
        return rule.clone();
    }
    // Computed outside the lock (other threads go on with the rules they have); a rule two
    // threads computed at once is the same either way, the first one stored is kept.
    let rule = std::sync::Arc::new(piece_rule(n));
    let mut table = table();
    if table.len() <= n {
        table.resize(n + 1, None);
    }
    table[n].get_or_insert(rule).clone()
}
