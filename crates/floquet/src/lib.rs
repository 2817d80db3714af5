//! Monodromy matrices and Floquet multipliers of linear periodic systems `U' = A(t) U`,
//! `A(t + T) = A(t)`.
//!
//! Two methods:
//!
//! * [`hsu`]: Hsu's products of truncated exponentials, with `A` frozen at the right end of each
//!   of `Nbar` equal steps: `M = prod_{n=Nbar..1} (I + sum_{j=1..n_j} (A_n dt)^j / j!)`
//!   (first order in `dt`). Reference: C. S. Hsu, "Impulsive parametric excitation: theory",
//!   J. Appl. Mech. 39 (1972); Hsu & Cheng, J. Appl. Mech. 40 (1973).
//! * [`magnus`]: Magnus integrators of order 4 (two Gauss points,
//!   `Omega_n = h/2 (A_1 + A_2) + sqrt(3)/12 h^2 [A_2, A_1]`) or 6 (three Gauss points, the
//!   default), `M = prod exp(Omega_n)`, with the
//!   step count doubled, each pair of attempts Richardson-extrapolated (6th order), until two
//!   successive extrapolations agree to a tolerance. Optional
//!   breakpoints (times where `A` is not smooth) start sub-intervals whose steps are graded
//!   towards both ends (`t = a + L s^4 / (s^4 + (1-s)^4)`), which restores the order for the
//!   square-root onsets of Hertz contact. Reference: Blanes, Casas, Oteo & Ros, "The Magnus
//!   expansion and some of its applications", Phys. Rep. 470 (2009), section 5.
//!
//! [`Multipliers`] are the eigenvalues of the monodromy matrix sorted by modulus, largest first.
//! The crate knows nothing of harmonics or mechanics.

pub mod arnoldi;

use nalgebra::{Complex, DMatrix, SMatrix};

/// Errors of the Floquet computations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FloquetError {
    /// The period is not finite and positive.
    #[error("invalid period {period}: must be a finite number > 0")]
    InvalidPeriod {
        /// The period given.
        period: f64,
    },
    /// A step count of zero (or a truncation order of zero).
    #[error("invalid `{field}` = 0: must be an integer >= 1")]
    ZeroSteps {
        /// Which setting.
        field: &'static str,
    },
    /// `A(t)` had a non-finite entry.
    #[error("non-finite entry in A(t) at t = {t}")]
    NonFinite {
        /// Time of the sample.
        t: f64,
    },
    /// The adaptive method did not reach its tolerance within the step limit.
    #[error("monodromy not converged: {steps} steps, estimated error {error:.3e} > tolerance {tolerance:.3e}")]
    NotConverged {
        /// Steps of the last attempt.
        steps: usize,
        /// Error estimate of the last attempt.
        error: f64,
        /// The tolerance asked for.
        tolerance: f64,
    },
    /// The eigenvalue computation failed.
    #[error("eigenvalue computation of the monodromy matrix failed")]
    Eigen,
    /// The product of the step exponentials overflowed up to the step limit: steps too long
    /// for the system's time scales over the whole period.
    #[error("the monodromy matrix overflowed with up to {steps} Magnus steps over the period {period} s (steps too long against the system's time scales; raise the step limit)")]
    Overflow {
        /// Steps of the last attempt.
        steps: usize,
        /// The period (s).
        period: f64,
    },
}

/// Hsu's method settings: `n_j` Taylor terms, `Nbar` steps per period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Hsu {
    /// Terms of the truncated exponential, `n_j >= 1`.
    pub terms: usize,
    /// Steps per period, `Nbar >= 1`.
    pub steps: usize,
}

fn check_period(period: f64) -> Result<(), FloquetError> {
    if period.is_finite() && period > 0.0 {
        Ok(())
    } else {
        Err(FloquetError::InvalidPeriod { period })
    }
}

fn check_finite<const N: usize>(a: &SMatrix<f64, N, N>, t: f64) -> Result<(), FloquetError> {
    if a.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(FloquetError::NonFinite { t })
    }
}

/// Monodromy matrix by Hsu's products, `A` sampled at the right end of each step.
///
/// # Errors
/// [`FloquetError::InvalidPeriod`], [`FloquetError::ZeroSteps`], [`FloquetError::NonFinite`].
///
/// # Examples
/// ```
/// use nalgebra::Matrix2;
/// // x'' + x = 0 over 2 pi: the monodromy is the identity.
/// let m = floquet::hsu(|_t| Matrix2::new(0.0, 1.0, -1.0, 0.0), std::f64::consts::TAU,
///     &floquet::Hsu { terms: 5, steps: 2000 }).unwrap();
/// assert!((m - Matrix2::identity()).amax() < 1e-9);
/// ```
pub fn hsu<const N: usize>(
    mut a: impl FnMut(f64) -> SMatrix<f64, N, N>,
    period: f64,
    settings: &Hsu,
) -> Result<SMatrix<f64, N, N>, FloquetError> {
    check_period(period)?;
    if settings.steps == 0 {
        return Err(FloquetError::ZeroSteps { field: "steps" });
    }
    if settings.terms == 0 {
        return Err(FloquetError::ZeroSteps { field: "terms" });
    }
    let dt = period / settings.steps as f64;
    let mut m = SMatrix::<f64, N, N>::identity();
    for n in 1..=settings.steps {
        let t = n as f64 * dt;
        let an = a(t);
        check_finite(&an, t)?;
        m = truncated_exp(&(an * dt), settings.terms) * m;
    }
    Ok(m)
}

/// Hsu's products from `A` already sampled at the right ends `t_n = n dt`, `n = 1..=len`.
///
/// # Errors
/// As [`hsu`].
pub fn hsu_sampled<const N: usize>(
    samples: &[SMatrix<f64, N, N>],
    dt: f64,
    terms: usize,
) -> Result<SMatrix<f64, N, N>, FloquetError> {
    check_period(dt)?;
    if samples.is_empty() {
        return Err(FloquetError::ZeroSteps { field: "steps" });
    }
    if terms == 0 {
        return Err(FloquetError::ZeroSteps { field: "terms" });
    }
    let mut m = SMatrix::<f64, N, N>::identity();
    for (n, an) in samples.iter().enumerate() {
        check_finite(an, (n + 1) as f64 * dt)?;
        m = truncated_exp(&(an * dt), terms) * m;
    }
    Ok(m)
}

/// `I + sum_{j=1..terms} X^j / j!`.
fn truncated_exp<const N: usize>(x: &SMatrix<f64, N, N>, terms: usize) -> SMatrix<f64, N, N> {
    let mut sum = SMatrix::<f64, N, N>::identity();
    let mut term = SMatrix::<f64, N, N>::identity();
    for j in 1..=terms {
        term = term * x / j as f64;
        sum += term;
    }
    sum
}

/// The matrix exponential by scaling and squaring of a Taylor polynomial: the argument is
/// scaled to a 1-norm `<= 1/2`, and the series is summed until the next term's bound
/// `norm^(k+1) / (k+1)!` falls below `1e-17` (at most 14 terms; about 8 for the small
/// arguments of a Magnus step).
pub fn expm<const N: usize>(x: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    let norm = x.abs().row_sum().amax(); // 1-norm: the largest column sum of |x|
    let mut s = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 {
        scale *= 0.5;
        s += 1;
    }
    let y = x * scale;
    let ny = norm * scale;
    let mut terms = 1;
    let mut bound = ny;
    while terms < 14 && bound > 1e-17 {
        terms += 1;
        bound *= ny / terms as f64;
    }
    let mut e = truncated_exp(&y, terms);
    for _ in 0..s {
        e = e * e;
    }
    e
}

/// Order of the Magnus integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum MagnusOrder {
    /// Two Gauss points, one commutator.
    Four,
    /// Three Gauss points, three commutators.
    Six,
}

impl MagnusOrder {
    /// The order `p`.
    pub fn order(self) -> i32 {
        match self {
            MagnusOrder::Four => 4,
            MagnusOrder::Six => 6,
        }
    }
}

/// Adaptive Magnus settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Magnus {
    /// Order of the underlying integrator.
    pub order: MagnusOrder,
    /// Target for the estimated error of the monodromy, relative to `max(1, |M|_max)`.
    pub tolerance: f64,
    /// Steps per sub-interval of the first attempt.
    pub initial_steps: usize,
    /// Largest total step count.
    pub max_steps: usize,
}

impl Default for Magnus {
    fn default() -> Self {
        Self {
            order: MagnusOrder::Six,
            tolerance: 1e-10,
            initial_steps: 4,
            max_steps: 1 << 17,
        }
    }
}

/// An accurate monodromy matrix with its error estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Accurate<const N: usize> {
    /// The monodromy matrix: Richardson extrapolation of the two finest attempts.
    pub monodromy: SMatrix<f64, N, N>,
    /// Steps of the finest attempt.
    pub steps: usize,
    /// Estimated error of `monodromy`, relative to `max(1, |M|_max)`: the change of the
    /// Richardson-extrapolated monodromy between the last two doublings, divided by
    /// `2^(p+2) - 1` once the observed convergence confirms order `p + 2` (taken whole before).
    pub error: f64,
    /// Multipliers of `monodromy`.
    pub multipliers: Multipliers,
    /// Estimated error of the multipliers, from the last two attempts in the same way.
    pub multiplier_error: f64,
    /// Whether `error` met the tolerance. When `max_steps` came first, the finest estimate is
    /// returned with `converged: false`, and the caller decides what it is worth.
    pub converged: bool,
}

/// One Magnus product over `[0, period]` with the given sub-intervals, `n` steps each.
///
/// Order 4 (Gauss points `1/2 -+ sqrt(3)/6`):
/// `Omega = h/2 (A1 + A2) + sqrt(3)/12 h^2 [A2, A1]`.
/// Order 6 (Gauss points `1/2 - sqrt(15)/10, 1/2, 1/2 + sqrt(15)/10`), with
/// `a1 = h A2`, `a2 = sqrt(15) h / 3 (A3 - A1)`, `a3 = 10 h / 3 (A3 - 2 A2 + A1)`,
/// `C1 = [a1, a2]`, `C2 = -1/60 [a1, 2 a3 + C1]`:
/// `Omega = a1 + a3 / 12 + 1/240 [-20 a1 - a3 + C1, a2 + C2]`
/// (Blanes, Casas, Oteo & Ros 2009, eq. 253).
fn magnus_product<const N: usize>(
    a: &mut impl FnMut(f64) -> SMatrix<f64, N, N>,
    knots: &[f64],
    graded: bool,
    n: usize,
    order: MagnusOrder,
) -> Result<SMatrix<f64, N, N>, FloquetError> {
    let map = |s: f64| -> f64 {
        if graded {
            grading(s)
        } else {
            s
        }
    };
    let comm = |x: &SMatrix<f64, N, N>, y: &SMatrix<f64, N, N>| x * y - y * x;
    let mut m = SMatrix::<f64, N, N>::identity();
    for w in knots.windows(2) {
        let (t0, len) = (w[0], w[1] - w[0]);
        if len <= 0.0 {
            continue;
        }
        // Gauss points in s, mapped through the grading; the integrand in s is A(t(s)) t'(s).
        let ds = 1.0 / n as f64;
        let mut at = |s: f64| -> Result<SMatrix<f64, N, N>, FloquetError> {
            let t = t0 + len * map(s);
            let v = a(t) * (len * dmap(s, graded));
            check_finite(&v, t)?;
            Ok(v)
        };
        for i in 0..n {
            let s0 = i as f64 * ds;
            let omega = match order {
                MagnusOrder::Four => {
                    let g = 3f64.sqrt() / 6.0;
                    let (a1, a2) = (at(s0 + (0.5 - g) * ds)?, at(s0 + (0.5 + g) * ds)?);
                    (a1 + a2) * (0.5 * ds) + comm(&a2, &a1) * (3f64.sqrt() / 12.0 * ds * ds)
                }
                MagnusOrder::Six => {
                    let g = 15f64.sqrt() / 10.0;
                    let (b1, b2, b3) = (
                        at(s0 + (0.5 - g) * ds)?,
                        at(s0 + 0.5 * ds)?,
                        at(s0 + (0.5 + g) * ds)?,
                    );
                    let a1 = b2 * ds;
                    let a2 = (b3 - b1) * (15f64.sqrt() * ds / 3.0);
                    let a3 = (b3 - b2 * 2.0 + b1) * (10.0 * ds / 3.0);
                    let c1 = comm(&a1, &a2);
                    let c2 = comm(&a1, &(a3 * 2.0 + c1)) * (-1.0 / 60.0);
                    a1 + a3 / 12.0 + comm(&(a1 * -20.0 - a3 + c1), &(a2 + c2)) / 240.0
                }
            };
            m = expm(&omega) * m;
        }
    }
    Ok(m)
}

/// The grading of a sub-interval between breakpoints, `s -> s^2 / (s^2 + (1 - s)^2)` on
/// `[0, 1]`: steps shrink quadratically towards both ends, which keeps the order of a
/// method at the square-root onsets of Hertz contact.
pub fn grading(s: f64) -> f64 {
    let (p, q) = (s * s, (1.0 - s) * (1.0 - s));
    p / (p + q)
}

fn dmap(s: f64, graded: bool) -> f64 {
    if !graded {
        return 1.0;
    }
    let (p, q) = (s * s, (1.0 - s) * (1.0 - s));
    let (dp, dq) = (2.0 * s, -2.0 * (1.0 - s));
    (dp * (p + q) - p * (dp + dq)) / ((p + q) * (p + q))
}

/// Monodromy matrix by the adaptive Magnus method (order 4 or 6, Richardson-extrapolated).
///
/// `breakpoints` are times in `(0, period)` where `A` is not smooth (may be empty; sorted or
/// not). Without breakpoints the steps are uniform; with them, each sub-interval is graded
/// towards its ends.
///
/// # Errors
/// [`FloquetError::InvalidPeriod`], [`FloquetError::ZeroSteps`], [`FloquetError::NonFinite`],
/// [`FloquetError::Eigen`]. Reaching `max_steps` before the tolerance is not an error: the
/// finest estimate comes back with `converged: false`.
///
/// # Examples
/// ```
/// use nalgebra::Matrix2;
/// let acc = floquet::magnus(|_t| Matrix2::new(0.0, 1.0, -1.0, 0.0), std::f64::consts::TAU,
///     &[], &floquet::Magnus::default()).unwrap();
/// assert!((acc.monodromy - Matrix2::identity()).amax() < 1e-9);
/// ```
pub fn magnus<const N: usize>(
    mut a: impl FnMut(f64) -> SMatrix<f64, N, N>,
    period: f64,
    breakpoints: &[f64],
    settings: &Magnus,
) -> Result<Accurate<N>, FloquetError> {
    check_period(period)?;
    if settings.initial_steps == 0 {
        return Err(FloquetError::ZeroSteps {
            field: "initial_steps",
        });
    }
    let mut knots = vec![0.0];
    let mut inner: Vec<f64> = breakpoints
        .iter()
        .copied()
        .filter(|t| t.is_finite() && *t > 0.0 && *t < period)
        .collect();
    inner.sort_by(f64::total_cmp);
    inner.dedup_by(|x, y| (*x - *y).abs() <= 1e-14 * period);
    knots.extend(inner);
    knots.push(period);
    let graded = knots.len() > 2;
    let intervals = knots.len() - 1;
    // Diagonal balancing (Parlett-Reinsch, powers of 2) from |A| at a few times: states in
    // mixed units (metres and metres per second) give A entries of wildly different size, which
    // would inflate the step exponentials' norms; a similarity leaves the multipliers unchanged.
    let d = balance(&mut a, period);
    let mut a = |t: f64| {
        let m = a(t);
        SMatrix::<f64, N, N>::from_fn(|i, j| m[(i, j)] * d[j] / d[i])
    };
    let unbalance =
        |m: SMatrix<f64, N, N>| SMatrix::<f64, N, N>::from_fn(|i, j| m[(i, j)] * d[i] / d[j]);
    // Step doubling with Richardson extrapolation: the symmetric (Gauss) Magnus-p error expands
    // in h^p, h^(p+2), ..., so E_k = M_k + (M_k - M_{k-1}) / (2^p - 1) is of order p + 2. The
    // error estimate of E_k is |E_k - E_{k-1}| (about the error of E_{k-1}: conservative).
    let p = settings.order.order();
    let richardson = 2f64.powi(p) - 1.0;
    let (confirm, next_order) = (2f64.powi(p + 1), 2f64.powi(p + 2) - 1.0);
    let mut n = settings.initial_steps;
    let finite = |m: &SMatrix<f64, N, N>| m.iter().all(|v| v.is_finite());
    let overflow = |n: usize| FloquetError::Overflow {
        steps: n * intervals,
        period,
    };
    // Steps long against the system's time scales (a long period of a slowly forced, strongly
    // damped system: many natural periods per excitation period) can overflow the coarse
    // products' step exponentials: the steps are halved until the product is finite.
    let mut prev = magnus_product(&mut a, &knots, graded, n, settings.order)?;
    while !finite(&prev) {
        if 2 * n * intervals > settings.max_steps {
            return Err(overflow(n));
        }
        n *= 2;
        prev = magnus_product(&mut a, &knots, graded, n, settings.order)?;
    }
    let mut prev_extrapolated: Option<(SMatrix<f64, N, N>, Multipliers)> = None;
    let mut prev_change = f64::NAN;
    loop {
        n *= 2;
        let next = magnus_product(&mut a, &knots, graded, n, settings.order)?;
        if !finite(&next) {
            // Finite with half the steps, not with these: no convergence to speak of.
            return Err(overflow(n));
        }
        let extrapolated = next + (next - prev) / richardson;
        let mult = Multipliers::of(&extrapolated)?;
        if let Some((pe, pm)) = &prev_extrapolated {
            let scale = extrapolated.amax().max(1.0);
            let change = (extrapolated - pe).amax() / scale;
            // |E_k - E_{k-1}| is about the error of E_{k-1}. Once successive changes fall by
            // 2^(p+1) or more (observed order >= p + 1), E_k's own error is about
            // change / (2^(p+2) - 1); before that, keep the conservative estimate.
            let factor = if prev_change.is_finite() && prev_change >= confirm * change {
                1.0 / next_order
            } else {
                1.0
            };
            // Successive changes that no longer fall, once already tiny, are round-off: more
            // steps cannot meet a tolerance below it (they only cost time), so the estimate
            // stands as it is, not converged.
            let stalled = prev_change.is_finite() && change >= 0.5 * prev_change && change <= 1e-10;
            prev_change = change;
            let error = change * factor;
            let multiplier_error = mult.distance(pm) * factor;
            if error <= settings.tolerance {
                let monodromy = unbalance(extrapolated);
                let multipliers = Multipliers::of(&monodromy)?;
                return Ok(Accurate {
                    monodromy,
                    steps: n * intervals,
                    error,
                    multipliers,
                    multiplier_error,
                    converged: true,
                });
            }
            if stalled || 2 * n * intervals > settings.max_steps {
                log::debug!(
                    "Magnus stops at {} steps: change {change:.3e}{}",
                    n * intervals,
                    if stalled {
                        " (round-off: no longer falling)"
                    } else {
                        ""
                    }
                );
                let monodromy = unbalance(extrapolated);
                let multipliers = Multipliers::of(&monodromy)?;
                return Ok(Accurate {
                    monodromy,
                    steps: n * intervals,
                    error,
                    multipliers,
                    multiplier_error,
                    converged: false,
                });
            }
        }
        prev = next;
        prev_extrapolated = Some((extrapolated, mult));
    }
}

/// Diagonal scaling `d` (powers of two) that balances the row and column norms of
/// `sum_i |A(t_i)|` over 16 times in the period: `D^-1 A D` is better scaled.
fn balance<const N: usize>(a: &mut impl FnMut(f64) -> SMatrix<f64, N, N>, period: f64) -> [f64; N] {
    let mut s = SMatrix::<f64, N, N>::zeros();
    for i in 0..16 {
        s += a(period * (i as f64 + 0.5) / 16.0).abs();
    }
    let mut d = [1.0; N];
    for _ in 0..100 {
        let mut done = true;
        for i in 0..N {
            let (mut c, mut r) = (0.0, 0.0);
            for j in 0..N {
                if j != i {
                    c += s[(j, i)] * d[i] / d[j];
                    r += s[(i, j)] * d[j] / d[i];
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let mut f = 1.0;
            let (mut cc, rr) = (c, r);
            while cc < rr / 2.0 {
                cc *= 2.0;
                f *= 2.0;
            }
            while cc > rr * 2.0 {
                cc /= 2.0;
                f /= 2.0;
            }
            // Scaling column i by f and row i by 1/f: c -> c f, r -> r / f.
            if (c * f + r / f) < 0.95 * (c + r) {
                d[i] *= f;
                done = false;
            }
        }
        if done {
            break;
        }
    }
    d
}

/// Which way a multiplier leaves the unit circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Exit {
    /// A real multiplier beyond -1 (period doubling).
    PeriodDoubling,
    /// A real multiplier beyond +1 (fold or branch point).
    Fold,
    /// A complex pair outside the unit circle (Neimark-Sacker).
    NeimarkSacker,
}

/// Stability classification from the leading multiplier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Stability {
    /// All multipliers strictly inside the unit circle.
    Stable,
    /// The leading multiplier is outside, leaving as given.
    Unstable(Exit),
}

/// Floquet multipliers sorted by modulus, largest first (ties: larger real part, then larger
/// imaginary part first).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Multipliers {
    /// The multipliers.
    pub values: Vec<Complex<f64>>,
}

/// Imaginary parts below this fraction of the modulus count as real when classifying.
const REAL_TOL: f64 = 1e-9;

impl Multipliers {
    /// The eigenvalues of a monodromy matrix.
    ///
    /// # Errors
    /// [`FloquetError::Eigen`] when the matrix is not finite.
    pub fn of<const N: usize>(m: &SMatrix<f64, N, N>) -> Result<Self, FloquetError> {
        if !m.iter().all(|v| v.is_finite()) {
            return Err(FloquetError::Eigen);
        }
        let d = DMatrix::from_column_slice(N, N, m.as_slice());
        let mut values: Vec<Complex<f64>> = d.complex_eigenvalues().iter().copied().collect();
        sort(&mut values);
        Ok(Self { values })
    }

    /// The leading multiplier (largest modulus).
    pub fn leading(&self) -> Complex<f64> {
        self.values[0]
    }

    /// Stable when the leading modulus is below one; otherwise the way it leaves.
    pub fn stability(&self) -> Stability {
        let mu = self.leading();
        if mu.norm() < 1.0 {
            Stability::Stable
        } else if mu.im.abs() > REAL_TOL * mu.norm() {
            Stability::Unstable(Exit::NeimarkSacker)
        } else if mu.re < 0.0 {
            Stability::Unstable(Exit::PeriodDoubling)
        } else {
            Stability::Unstable(Exit::Fold)
        }
    }

    /// Largest distance between corresponding multipliers, matched greedily (both sorted).
    pub fn distance(&self, other: &Multipliers) -> f64 {
        let mut used = vec![false; other.values.len()];
        let mut worst = 0.0_f64;
        for a in &self.values {
            let mut best = (f64::INFINITY, usize::MAX);
            for (j, b) in other.values.iter().enumerate() {
                if !used[j] && (a - b).norm() < best.0 {
                    best = ((a - b).norm(), j);
                }
            }
            if best.1 != usize::MAX {
                used[best.1] = true;
                worst = worst.max(best.0);
            }
        }
        worst
    }

    /// The multipliers raised to the integer power `p` (for example over `N_b` ball passages:
    /// the cage-period convention of the literature).
    pub fn powi(&self, p: i32) -> Multipliers {
        let mut values: Vec<Complex<f64>> = self.values.iter().map(|v| v.powi(p)).collect();
        sort(&mut values);
        Multipliers { values }
    }
}

fn sort(values: &mut [Complex<f64>]) {
    // Snap conjugate pairs' tiny imaginary parts deterministically: order by modulus (rounded
    // to 14 digits so that a conjugate pair ties), then real part, then imaginary part.
    values.sort_by(|a, b| {
        let (na, nb) = (round14(a.norm()), round14(b.norm()));
        nb.total_cmp(&na)
            .then(b.re.total_cmp(&a.re))
            .then(b.im.total_cmp(&a.im))
    });
}

fn round14(x: f64) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    let e = 10f64.powi(13 - x.abs().log10().floor() as i32);
    (x * e).round() / e
}

/// A unit eigenvector of the real square matrix `m` for the real eigenvalue `mu`: the right
/// singular vector of `m - mu I` with the smallest singular value. Its sign makes the
/// largest-magnitude component positive.
///
/// # Panics
/// If `m` is not square.
pub fn real_eigenvector(m: &DMatrix<f64>, mu: f64) -> Vec<f64> {
    assert_eq!(m.nrows(), m.ncols(), "square matrix");
    let n = m.nrows();
    let d = m - DMatrix::identity(n, n) * mu;
    let svd = d.svd(false, true);
    let v_t = svd.v_t.expect("requested V^T");
    let (imin, _) =
        svd.singular_values
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |acc, (i, s)| if *s < acc.1 { (i, *s) } else { acc },
            );
    let mut v: Vec<f64> = v_t.row(imin).iter().copied().collect();
    let imax = (0..n).fold(0, |b, i| if v[i].abs() > v[b].abs() { i } else { b });
    if v[imax] < 0.0 {
        v.iter_mut().for_each(|x| *x = -*x);
    }
    v
}

#[cfg(test)]
mod tests;
