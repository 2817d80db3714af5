//! Time-domain integration of any [`hb_core::System`]
//! `M q'' + (C + Omega G) q' + K q + f(q, q', phi) = f_ex(phi) + Omega^2 f_2(phi)`,
//! `phi = Omega t`, in the shared first-order form of [`hb_core::first_order`]
//! (`y = (q, q')`, the same `A(t)` as the stability layer):
//!
//! * fixed-step classical RK4 ([`Simulator::rk4`]);
//! * stroboscopic Poincare samples once per period of the equations
//!   (`T_vc = phase_period / Omega`, one ball passage for the bearing) and the largest Lyapunov
//!   exponent from the variational equation `d' = A(t) d` integrated alongside, renormalised
//!   once per period (Benettin et al. 1980; Wolf et al. 1985) ([`Simulator::poincare`]);
//! * the amplitude spectrum of a sampled steady response ([`amplitude_spectrum`]) and the kind of
//!   motion from the Poincare points ([`classify`]).
//!
//! References: E. Hairer, S. P. Norsett, G. Wanner, *Solving Ordinary Differential Equations I*,
//! Springer 1993, II.1 (Runge-Kutta); G. Benettin et al., Meccanica 15 (1980).

use hb_core::first_order::FirstOrder;
use hb_core::System;

/// Errors of the time integration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting is out of range.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    InvalidParameter {
        /// Setting name.
        field: &'static str,
        /// Value given.
        value: String,
        /// Allowed range.
        allowed: &'static str,
    },
    /// The state became non-finite.
    #[error("integration diverged at Omega = {omega} rad/s, t = {t} s (non-finite state)")]
    Diverged {
        /// The excitation frequency Omega (rad/s).
        omega: f64,
        /// Time reached (s).
        t: f64,
    },
}

fn positive_count(field: &'static str, v: usize) -> Result<(), SimError> {
    if v == 0 {
        Err(SimError::InvalidParameter {
            field,
            value: "0".into(),
            allowed: "an integer >= 1",
        })
    } else {
        Ok(())
    }
}

fn positive(field: &'static str, v: f64) -> Result<(), SimError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            field,
            value: v.to_string(),
            allowed: "a finite number > 0",
        })
    }
}

/// The result of a stroboscopic run.
#[derive(Debug, Clone, PartialEq)]
pub struct Poincare {
    /// State `(q, q')` at `t = t0 + k T` for each sampled period `k = 1..`.
    pub points: Vec<Vec<f64>>,
    /// Largest Lyapunov exponent (1/s) over the sampled periods.
    pub lyapunov: f64,
    /// Its statistical error (1/s): the standard error of the mean growth rate by batch means
    /// ([`lyapunov_error`]).
    pub lyapunov_error: f64,
    /// Whether the error meets the target of [`Until`] at the end of the run (always for a
    /// fixed number of periods, whose target is infinite).
    pub target_met: bool,
    /// The logarithmic growth of the perturbation over each sampled period.
    pub growth: Vec<f64>,
    /// Transient periods used (grown past the requested ones until settled, see [`Until`]).
    pub transient_periods: usize,
    /// Whether the motion settled (always with the test off): the transient's last two windows
    /// agreed ([`Until::settle_window`]), and so do the two halves of the sampled points (the
    /// attractor test: a chaotic transient that falls onto an orbit while it is sampled, or an
    /// orbit still approached, fails it).
    pub settled: bool,
    /// dof-0 displacement at every step of the sampled periods (for spectra).
    pub samples: Vec<f64>,
    /// All displacements at every step of the sampled periods, `ndof` per step.
    pub trace: Vec<f64>,
    /// The final state.
    pub state: Vec<f64>,
    /// Time at the end (s).
    pub t: f64,
}

/// When a run may stop sampling: after at least `min_periods` sampled periods, as soon as the
/// Lyapunov exponent's error is at most `max(absolute, relative |exponent|)` (checked every
/// `min_periods` periods), and at the latest after `max_periods`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Until {
    /// Periods sampled before the first check, and between checks.
    pub min_periods: usize,
    /// The cap.
    pub max_periods: usize,
    /// Absolute target of the error (1/s).
    pub absolute: f64,
    /// Relative target of the error.
    pub relative: f64,
    /// Settledness window (periods; 0: off). After the transient, the run goes on sampling
    /// only once the last two windows of Poincare points agree ([`settled`], or for an expanding
    /// motion [`settled_chaotic`]); otherwise the transient grows by one window, up to
    /// `max_transient`.
    pub settle_window: usize,
    /// The cap on the transient (periods).
    pub max_transient: usize,
}

/// Whether two consecutive windows of Poincare points `a` and `b` describe the same attractor:
/// every point of `b` lies within `1e-6` of the state's scale of a point of `a` (a periodic
/// orbit of up to a window's length, reached), or, for motion that does not repeat, the two
/// windows have, in every coordinate, means within a tenth and spreads within a fifth of the
/// spread (a decaying transient changes its spread from window to window).
pub fn settled(a: &[Vec<f64>], b: &[Vec<f64>]) -> bool {
    if a.is_empty() || b.is_empty() {
        return false;
    }
    let dim = a[0].len();
    let scale = a
        .iter()
        .chain(b)
        .flatten()
        .fold(0.0_f64, |m, x| m.max(x.abs()));
    let near = |p: &Vec<f64>, q: &Vec<f64>| {
        p.iter()
            .zip(q)
            .all(|(x, y)| (x - y).abs() <= 1e-6 * scale.max(f64::MIN_POSITIVE))
    };
    if b.iter().all(|p| a.iter().any(|q| near(p, q))) {
        let tol = 1e-6 * scale.max(f64::MIN_POSITIVE);
        let joined: Vec<Vec<f64>> = a.iter().chain(b).cloned().collect();
        if converged_period(&joined, a.len(), tol).is_some() {
            return true;
        }
    }
    stationary(a, b, dim, 0.1, 0.2)
}

/// The smallest period `k <= max_k` of the cycle the Poincare points have converged to within
/// `tol` (largest coordinate), if any: the last point within `tol` of the cycle's limit
/// ([`cycle_tail`]), and either every `|P_j - P_(j+k)| <= tol` (at least two repeats) or the
/// differences decaying geometrically to it. A period-1 orbit still alternating under a
/// multiplier near -1 is period 1 once its points are within `tol` of it, and period 2 never.
pub fn converged_period(points: &[Vec<f64>], max_k: usize, tol: f64) -> Option<usize> {
    (1..=max_k).find(|&k| {
        let (tail, fitted) = cycle_tail(points, k);
        tail <= tol
            && (fitted
                || (points.len() > 2 * k
                    && (0..points.len() - k).all(|j| {
                        points[j]
                            .iter()
                            .zip(&points[j + k])
                            .all(|(x, y)| (x - y).abs() <= tol)
                    })))
    })
}

/// How far the last Poincare points still are from the `k`-cycle they approach (largest
/// coordinate): with `e_j = P_(j+k) - P_j` and the approach `P_j = L_j + c mu^j v` of the
/// slowest decaying mode, `e_(j+1) = mu e_j` and `L_j - P_j = -e_j / (mu^k - 1)`, so the last
/// point is `|mu^k e_(n-1-k)| / |1 - mu^k|` from its limit. `mu` is
/// fitted by least squares over the last 16 differences; where that fit is poor (a complex
/// pair, or noise), the bound `rho^k |e| / (1 - rho^k)` with the differences' geometric rate of
/// decay `rho` is used. A multiplier -0.988 leaves consecutive points of a period-1 orbit
/// alternating long after each second point repeats: the tail for `k = 2` is then the
/// alternation itself, not the tiny difference `e_j`. Infinite when the differences do not
/// decay; the differences themselves when they are below `1e-10` of the state's scale (the
/// rounding of a period's integration, where no rate can be fitted). Also whether the
/// geometric fit held (a residual within a tenth of the differences).
pub fn cycle_tail(points: &[Vec<f64>], k: usize) -> (f64, bool) {
    let n = points.len();
    if k == 0 || n < k + 3 {
        return (f64::INFINITY, false);
    }
    let first = (n - k).saturating_sub(16);
    let e: Vec<Vec<f64>> = (first..n - k)
        .map(|j| {
            points[j + k]
                .iter()
                .zip(&points[j])
                .map(|(x, y)| x - y)
                .collect()
        })
        .collect();
    let max_abs = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let last = max_abs(&e[e.len() - 1]);
    let scale = points.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs()));
    if last <= 1e-10 * scale {
        return (last, false);
    }
    let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(x, y)| x * y).sum::<f64>();
    let (num, den) = e.windows(2).fold((0.0, 0.0), |(a, b), w| {
        (a + dot(&w[1], &w[0]), b + dot(&w[0], &w[0]))
    });
    let mu = num / den;
    let residual: f64 = e
        .windows(2)
        .map(|w| {
            w[1].iter()
                .zip(&w[0])
                .map(|(x, y)| (x - mu * y).powi(2))
                .sum::<f64>()
        })
        .sum();
    let total: f64 = e.windows(2).map(|w| dot(&w[1], &w[1])).sum();
    if mu.is_finite() && mu.abs() < 1.0 && residual <= 0.01 * total {
        let muk = mu.powi(k as i32);
        return (last * muk.abs() / (1.0 - muk).abs(), true);
    }
    let early = max_abs(&e[0]);
    let rho = (last / early).powf(1.0 / (e.len() - 1) as f64);
    if rho.is_finite() && rho < 1.0 {
        let rhok = rho.powi(k as i32);
        (last * rhok / (1.0 - rhok), false)
    } else {
        (f64::INFINITY, false)
    }
}

/// Whether two windows of Poincare points of an expanding motion (positive exponent beyond its
/// error over the windows) sample one chaotic attractor: in every coordinate, means and
/// spreads agree within four of their standard errors for windows of that size
/// (`4 sqrt(2/n)` and `4 / sqrt(n)` of the spread, and at least the tenth and fifth of
/// [`settled`]). A chaotic cloud of 32 points per window fluctuates by about a quarter of its
/// spread, so [`settled`]'s fixed tenth took it for a transient up to the cap.
pub fn settled_chaotic(a: &[Vec<f64>], b: &[Vec<f64>]) -> bool {
    if a.is_empty() || b.is_empty() {
        return false;
    }
    let n = a.len().min(b.len()) as f64;
    stationary(
        a,
        b,
        a[0].len(),
        (4.0 * (2.0 / n).sqrt()).max(0.1),
        (4.0 / n.sqrt()).max(0.2),
    )
}

/// Whether two consecutive stretches `a` and `b` of Poincare points, with the perturbation's
/// logarithmic growth over both periods of length `period`, sample one attractor. Contracting
/// motion (exponent negative beyond three errors) approaches a periodic orbit: its points must
/// have converged to a cycle within `1e-6` of the state's scale ([`converged_period`]), for
/// windows of similar means and spreads are also a slow approach (a multiplier of 0.998 changes
/// the spread by a tenth in 50 periods). Otherwise [`settled`], or for expanding motion
/// [`settled_chaotic`].
fn same_attractor(a: &[Vec<f64>], b: &[Vec<f64>], growth: &[f64], period: f64) -> bool {
    if a.is_empty() || b.is_empty() {
        return false;
    }
    let rate = growth.iter().sum::<f64>() / (growth.len() as f64 * period);
    let error = lyapunov_error(growth, period);
    if rate < -3.0 * error {
        let joined: Vec<Vec<f64>> = a.iter().chain(b).cloned().collect();
        let scale = joined
            .iter()
            .flatten()
            .fold(0.0_f64, |m, x| m.max(x.abs()))
            .max(f64::MIN_POSITIVE);
        return converged_period(&joined, joined.len() / 2, 1e-6 * scale).is_some();
    }
    settled(a, b) || (rate > 3.0 * error && settled_chaotic(a, b))
}

/// Means within `mean_tol` and spreads within `spread_tol` of the mean spread, per coordinate.
fn stationary(a: &[Vec<f64>], b: &[Vec<f64>], dim: usize, mean_tol: f64, spread_tol: f64) -> bool {
    let stats = |w: &[Vec<f64>], i: usize| {
        let m = w.iter().map(|p| p[i]).sum::<f64>() / w.len() as f64;
        let v = w.iter().map(|p| (p[i] - m).powi(2)).sum::<f64>() / w.len() as f64;
        (m, v.sqrt())
    };
    (0..dim).all(|i| {
        let ((ma, sa), (mb, sb)) = (stats(a, i), stats(b, i));
        let spread = 0.5 * (sa + sb);
        spread > 0.0
            && (ma - mb).abs() <= mean_tol * spread
            && (sa - sb).abs() <= spread_tol * spread
    })
}

/// The error (1/s) of the mean growth rate of `growth` (log growth per period of length
/// `period`): the larger of two estimates.
/// * The standard error by batch means: the periods cut into 16 consecutive blocks (fewer for
///   short runs, at least 2 periods each), the spread of the block means over the square root
///   of their number. Right for chaotic motion, whose growths decorrelate within a block.
/// * The range of the detrended cumulative growth over the run's length: the bounded
///   oscillation of the perturbation's norm on a regular orbit (a complex multiplier pair
///   turns the perturbation; near a resonance of that turn with the period it drifts slowly,
///   correlated over many blocks, and batch means would see no spread).
///
/// `f64::INFINITY` below 4 periods.
pub fn lyapunov_error(growth: &[f64], period: f64) -> f64 {
    let n = growth.len();
    let blocks = (n / 2).min(16);
    if blocks < 2 {
        return f64::INFINITY;
    }
    let len = n / blocks;
    let means: Vec<f64> = (0..blocks)
        .map(|b| growth[b * len..(b + 1) * len].iter().sum::<f64>() / len as f64)
        .collect();
    let mean = means.iter().sum::<f64>() / blocks as f64;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    let batch = (var / blocks as f64).sqrt() / period;
    let rate = growth.iter().sum::<f64>() / n as f64;
    let (mut cum, mut lo, mut hi) = (0.0_f64, 0.0_f64, 0.0_f64);
    for g in growth {
        cum += g - rate;
        (lo, hi) = (lo.min(cum), hi.max(cum));
    }
    batch.max((hi - lo) / (n as f64 * period))
}

/// Kinds of steady motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Periodic with the given number of periods of the equations.
    Periodic(usize),
    /// Bounded, not periodic, largest Lyapunov exponent not positive.
    QuasiPeriodic,
    /// Positive largest Lyapunov exponent.
    Chaotic,
    /// The transient did not settle within its cap.
    Unsettled,
    /// None of the above holds with confidence: for example an exponent negative beyond its
    /// error without a recurrence up to the largest period tried (a long period or a slow
    /// approach), or an exponent zero within its error with points not on a closed curve.
    Unclassified,
}

impl Motion {
    /// Label: `period-1`, `period-2`, ..., `quasi-periodic`, `chaotic`.
    pub fn label(&self) -> String {
        match self {
            Motion::Periodic(p) => format!("period-{p}"),
            Motion::QuasiPeriodic => "quasi-periodic".into(),
            Motion::Chaotic => "chaotic".into(),
            Motion::Unsettled => "unsettled".into(),
            Motion::Unclassified => "unclassified".into(),
        }
    }
}

/// A class of motion with the evidence behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct Classified {
    /// The class.
    pub motion: Motion,
    /// Distinct Poincare points (within the recurrence tolerance), up to 64.
    pub distinct_points: usize,
    /// The closed-curve test value for motion that does not repeat (see [`curve_test`]).
    pub curve_test: Option<f64>,
}

/// How far the points (pairs of coordinates) are from lying on one closed curve around their
/// centroid: sorted by angle, the mean jump of the distance to
/// the centroid between angular neighbours over the range of that distance. Points on a smooth
/// closed curve (the section of a torus: quasi-periodic motion) give a value that falls with
/// their number (below 0.1 for a few hundred); points filling an area give about 1/3.
pub fn curve_test(points: &[Vec<f64>]) -> f64 {
    let n = points.len() as f64;
    let (cx, cy) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    let mut polar: Vec<(f64, f64)> = points
        .iter()
        .map(|p| ((p[1] - cy).atan2(p[0] - cx), (p[0] - cx).hypot(p[1] - cy)))
        .collect();
    polar.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (lo, hi) = polar.iter().fold((f64::INFINITY, 0.0_f64), |(l, h), p| {
        (l.min(p.1), h.max(p.1))
    });
    let jumps: f64 = polar.windows(2).map(|w| (w[1].1 - w[0].1).abs()).sum();
    let range = (hi - lo).max(1e-300);
    jumps / ((polar.len() - 1).max(1) as f64 * range)
}

/// The class of a sampled motion from its Poincare points, its largest Lyapunov exponent and
/// the exponent's error (1/s), with the evidence:
/// * `unsettled` when the transient did not settle (or the sampled points fail the attractor
///   test, see [`Poincare::settled`]) and the exponent is not positive beyond three errors;
/// * `period-k` for the smallest `k <= max_period` with `|P_j - P_(j+k)| <= rtol max|P|` for
///   every `j` and the points converged to that cycle within the same tolerance, or with the
///   differences decaying geometrically to within it ([`converged_period`]: period 1, not 2,
///   while a multiplier near -1 still decays);
/// * `chaotic` when the exponent is positive beyond three times its error, settled or not
///   (weak chaos wanders too slowly for two windows of 32 points to agree);
/// * `quasi-periodic` when it is zero within three times its error, that error met its target
///   (`target_met`: an exponent of 127 +- 63 1/s is "zero within its error" too, and was
///   called quasi-periodic in a chaotic window), and the points lie on a closed curve
///   ([`curve_test`] below 0.1);
/// * `unclassified` otherwise.
pub fn classify_motion(
    points: &[Vec<f64>],
    lyapunov: f64,
    error: f64,
    settled: bool,
    target_met: bool,
    max_period: usize,
    rtol: f64,
) -> Classified {
    let scale = points
        .iter()
        .flatten()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let same =
        |a: &Vec<f64>, b: &Vec<f64>| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= rtol * scale);
    let mut distinct: Vec<&Vec<f64>> = Vec::new();
    for p in points {
        if distinct.len() < 64 && !distinct.iter().any(|q| same(p, q)) {
            distinct.push(p);
        }
    }
    let with = |motion, curve_test| Classified {
        motion,
        distinct_points: distinct.len(),
        curve_test,
    };
    let error = if error.is_finite() {
        error
    } else {
        f64::INFINITY
    };
    let expanding = lyapunov - 3.0 * error > 0.0;
    if !settled && !expanding {
        return with(Motion::Unsettled, None);
    }
    if let Some(k) = converged_period(points, max_period, rtol * scale) {
        return with(Motion::Periodic(k), None);
    }
    if !settled {
        return with(Motion::Chaotic, None);
    }
    // The closed-curve test in the plane of the first two coordinates and in the phase plane of
    // the first one (a torus section may cross itself in one projection); the better counts.
    let curve = (points.len() >= 8 && points[0].len() >= 2).then(|| {
        let half = points[0].len() / 2;
        [(0, 1), (0, half.max(1))]
            .iter()
            .map(|&(a, b)| {
                let plane: Vec<Vec<f64>> = points.iter().map(|p| vec![p[a], p[b]]).collect();
                curve_test(&plane)
            })
            .fold(f64::INFINITY, f64::min)
    });
    if expanding {
        with(Motion::Chaotic, curve)
    } else if target_met && lyapunov.abs() <= 3.0 * error && curve.is_some_and(|c| c < 0.1) {
        with(Motion::QuasiPeriodic, curve)
    } else {
        with(Motion::Unclassified, curve)
    }
}

/// The kind of motion from Poincare points: the smallest `p` in 1, 2, 3, 4, 6, 8, 16 with
/// `|P_k - P_{k+p}| <= rtol * max|P|` for all `k`; otherwise chaotic when the Lyapunov exponent
/// per period `lyapunov * period` exceeds `1e-3`, else quasi-periodic.
pub fn classify(points: &[Vec<f64>], lyapunov_per_period: f64, rtol: f64) -> Motion {
    let scale = points
        .iter()
        .flatten()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    for p in [1, 2, 3, 4, 6, 8, 16] {
        if points.len() > 2 * p
            && (0..points.len() - p).all(|k| {
                points[k]
                    .iter()
                    .zip(&points[k + p])
                    .all(|(a, b)| (a - b).abs() <= rtol * scale)
            })
        {
            return Motion::Periodic(p);
        }
    }
    if lyapunov_per_period > 1e-3 {
        Motion::Chaotic
    } else {
        Motion::QuasiPeriodic
    }
}

/// Amplitude spectrum of `x` sampled with step `dt`: `(angular frequency (rad/s), amplitude)`
/// for the non-negative frequencies, mean removed, one-sided amplitudes (a pure
/// `a cos(w t)` on an exact number of periods gives `a` at `w`).
pub fn amplitude_spectrum(x: &[f64], dt: f64) -> Vec<(f64, f64)> {
    let n = x.len();
    if n < 2 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut input: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut out = fft.make_output_vec();
    fft.process(&mut input, &mut out)
        .expect("lengths fixed by the plan");
    let dw = std::f64::consts::TAU / (n as f64 * dt);
    out.iter()
        .enumerate()
        .map(|(k, z)| {
            let scale = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                1.0
            } else {
                2.0
            };
            (k as f64 * dw, scale * z.norm() / n as f64)
        })
        .collect()
}

/// A time integrator for one system at one excitation frequency, with its scratch.
#[derive(Debug, Clone)]
pub struct Simulator<'a, S: System> {
    system: &'a S,
    omega: f64,
    n: usize,
    form: FirstOrder<'a, S>,
    a21: Vec<f64>,
    a22: Vec<f64>,
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
}

impl<'a, S: System> Simulator<'a, S> {
    /// An integrator for `system` at the excitation frequency `omega`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] when `omega` is not finite and positive or the mass
    /// matrix is singular.
    pub fn new(system: &'a S, omega: f64) -> Result<Self, SimError> {
        positive("omega", omega)?;
        let n = system.ndof();
        let form = FirstOrder::new(system, omega).map_err(|_| SimError::InvalidParameter {
            field: "mass",
            value: "singular".into(),
            allowed: "an invertible mass matrix",
        })?;
        let w = || vec![0.0; 4 * n];
        Ok(Self {
            system,
            omega,
            n,
            form,
            a21: vec![0.0; n * n],
            a22: vec![0.0; n * n],
            k: [w(), w(), w(), w()],
            tmp: w(),
        })
    }

    /// Period of the equations in time, `phase_period / Omega` (s).
    pub fn period(&self) -> f64 {
        self.system.phase_period() / self.omega
    }

    /// State length `2n` (positions, then velocities).
    pub fn state_len(&self) -> usize {
        2 * self.n
    }

    /// `y' = F(t, y)` of the shared first-order form ([`hb_core::first_order`]); with
    /// `variational`, `y` carries `2n` more entries `d` and `d' = A d`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64], variational: bool) {
        let n = self.n;
        let (q, qd) = (&y[..n], &y[n..2 * n]);
        let phi = self.omega * t;
        dy[..n].copy_from_slice(qd);
        self.form
            .acceleration(phi, q, qd, &mut dy[n..2 * n], variational);
        if variational {
            self.form.a_blocks(&mut self.a21, &mut self.a22);
            let (dq, dv) = (&y[2 * n..3 * n], &y[3 * n..4 * n]);
            for i in 0..n {
                dy[2 * n + i] = dv[i];
                let mut acc = 0.0;
                for l in 0..n {
                    acc += self.a21[i * n + l] * dq[l] + self.a22[i * n + l] * dv[l];
                }
                dy[3 * n + i] = acc;
            }
        }
    }

    /// One classical RK4 step of size `h` from `(t, y)` (in place).
    fn rk4_step(&mut self, t: f64, y: &mut [f64], h: f64, variational: bool) {
        let len = y.len();
        let mut k = std::mem::take(&mut self.k);
        let mut tmp = std::mem::take(&mut self.tmp);
        self.rhs(t, y, &mut k[0][..len], variational);
        for i in 0..len {
            tmp[i] = y[i] + 0.5 * h * k[0][i];
        }
        self.rhs(t + 0.5 * h, &tmp[..len], &mut k[1][..len], variational);
        for i in 0..len {
            tmp[i] = y[i] + 0.5 * h * k[1][i];
        }
        self.rhs(t + 0.5 * h, &tmp[..len], &mut k[2][..len], variational);
        for i in 0..len {
            tmp[i] = y[i] + h * k[2][i];
        }
        self.rhs(t + h, &tmp[..len], &mut k[3][..len], variational);
        for i in 0..len {
            y[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        self.k = k;
        self.tmp = tmp;
    }

    /// `steps` fixed RK4 steps of size `h` from `(t0, y)`; returns the final time.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for `h <= 0` or `steps == 0`; [`SimError::Diverged`].
    pub fn rk4(&mut self, t0: f64, y: &mut [f64], h: f64, steps: usize) -> Result<f64, SimError> {
        positive("step", h)?;
        positive_count("steps", steps)?;
        let mut t = t0;
        for i in 0..steps {
            self.rk4_step(t, y, h, false);
            t = t0 + (i + 1) as f64 * h;
            if !y.iter().all(|v| v.is_finite()) {
                return Err(SimError::Diverged {
                    omega: self.omega,
                    t,
                });
            }
        }
        Ok(t)
    }

    /// The monodromy matrix over `periods` periods of the equations from the state `y0` at
    /// `t0` (a point of a settled periodic orbit of that many periods): the variational
    /// equation integrated for each of the `2 n` unit perturbations with `steps_per_period`
    /// RK4 steps per period, alongside the state. Its largest multiplier's modulus gives the
    /// exact largest Lyapunov exponent of the orbit, `ln |mu_1| / (periods T)`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for zero counts; [`SimError::Diverged`].
    pub fn monodromy(
        &mut self,
        t0: f64,
        y0: &[f64],
        steps_per_period: usize,
        periods: usize,
    ) -> Result<nalgebra::DMatrix<f64>, SimError> {
        positive_count("steps_per_period", steps_per_period)?;
        positive_count("periods", periods)?;
        let (n, n2) = (self.n, 2 * self.n);
        let h = self.period() / steps_per_period as f64;
        // Every column along one trajectory: `A(t)` once per stage for all of them (the same
        // arithmetic per column as integrating each with its own copy of the trajectory).
        let mut y = y0.to_vec();
        let mut cols = vec![0.0; n2 * n2]; // column j at j * n2
        for j in 0..n2 {
            cols[j * n2 + j] = 1.0;
        }
        let (mut ky, mut ty) = (vec![vec![0.0; n2]; 4], vec![0.0; n2]);
        let (mut kc, mut tc) = (vec![vec![0.0; n2 * n2]; 4], vec![0.0; n2 * n2]);
        let mut t = t0;
        for _ in 0..periods * steps_per_period {
            for stage in 0..4 {
                let (dt, from) = match stage {
                    0 => (0.0, None),
                    1 => (0.5 * h, Some((0, 0.5 * h))),
                    2 => (0.5 * h, Some((1, 0.5 * h))),
                    _ => (h, Some((2, h))),
                };
                if let Some((k, c)) = from {
                    for i in 0..n2 {
                        ty[i] = y[i] + c * ky[k][i];
                    }
                    for i in 0..n2 * n2 {
                        tc[i] = cols[i] + c * kc[k][i];
                    }
                } else {
                    ty.copy_from_slice(&y);
                    tc.copy_from_slice(&cols);
                }
                let (q, qd) = (&ty[..n], &ty[n..n2]);
                let phi = self.omega * (t + dt);
                ky[stage][..n].copy_from_slice(qd);
                self.form
                    .acceleration(phi, q, qd, &mut ky[stage][n..n2], true);
                self.form.a_blocks(&mut self.a21, &mut self.a22);
                for j in 0..n2 {
                    let col = &tc[j * n2..(j + 1) * n2];
                    let out = &mut kc[stage][j * n2..(j + 1) * n2];
                    let (dq, dv) = (&col[..n], &col[n..n2]);
                    for i in 0..n {
                        out[i] = dv[i];
                        let mut acc = 0.0;
                        for l in 0..n {
                            acc += self.a21[i * n + l] * dq[l] + self.a22[i * n + l] * dv[l];
                        }
                        out[n + i] = acc;
                    }
                }
            }
            for i in 0..n2 {
                y[i] += h / 6.0 * (ky[0][i] + 2.0 * ky[1][i] + 2.0 * ky[2][i] + ky[3][i]);
            }
            for i in 0..n2 * n2 {
                cols[i] += h / 6.0 * (kc[0][i] + 2.0 * kc[1][i] + 2.0 * kc[2][i] + kc[3][i]);
            }
            t += h;
        }
        if !cols.iter().chain(&y).all(|v| v.is_finite()) {
            return Err(SimError::Diverged {
                omega: self.omega,
                t,
            });
        }
        Ok(nalgebra::DMatrix::from_column_slice(n2, n2, &cols))
    }

    /// The full Lyapunov spectrum (1/s, descending) from the state `y0` at `t0`: `2 n`
    /// perturbations integrated along the trajectory for `periods` periods with
    /// `steps_per_period` RK4 steps each, re-orthonormalised every period (modified
    /// Gram-Schmidt), the logarithms of the diagonal of the triangular factor averaged. Their
    /// sum is the mean of `trace A(t)` along the trajectory (Liouville): `-trace(M^-1 C)` when
    /// no force depends on the velocities. Also returns the final state.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for zero counts; [`SimError::Diverged`].
    pub fn spectrum(
        &mut self,
        t0: f64,
        y0: &[f64],
        steps_per_period: usize,
        periods: usize,
    ) -> Result<(Vec<f64>, Vec<f64>), SimError> {
        positive_count("steps_per_period", steps_per_period)?;
        positive_count("periods", periods)?;
        let n2 = 2 * self.n;
        let h = self.period() / steps_per_period as f64;
        let mut q: Vec<Vec<f64>> = (0..n2)
            .map(|j| (0..n2).map(|i| if i == j { 1.0 } else { 0.0 }).collect())
            .collect();
        let (mut state, mut t) = (y0.to_vec(), t0);
        let mut sums = vec![0.0; n2];
        for _ in 0..periods {
            let mut end = state.clone();
            for v in q.iter_mut() {
                let mut y = vec![0.0; 2 * n2];
                y[..n2].copy_from_slice(&state);
                y[n2..].copy_from_slice(v);
                let mut tt = t;
                for _ in 0..steps_per_period {
                    self.rk4_step(tt, &mut y, h, true);
                    tt += h;
                }
                if !y.iter().all(|x| x.is_finite()) {
                    return Err(SimError::Diverged {
                        omega: self.omega,
                        t: tt,
                    });
                }
                v.copy_from_slice(&y[n2..]);
                end.copy_from_slice(&y[..n2]);
            }
            // Modified Gram-Schmidt: q_j <- (q_j - sum_{i<j} (q_i . q_j) q_i) / r_jj.
            for j in 0..n2 {
                for i in 0..j {
                    let d: f64 = q[i].iter().zip(&q[j]).map(|(a, b)| a * b).sum();
                    let qi = q[i].clone();
                    q[j].iter_mut().zip(&qi).for_each(|(b, a)| *b -= d * a);
                }
                let r = q[j].iter().map(|x| x * x).sum::<f64>().sqrt();
                if r == 0.0 || !r.is_finite() {
                    return Err(SimError::Diverged {
                        omega: self.omega,
                        t,
                    });
                }
                q[j].iter_mut().for_each(|x| *x /= r);
                sums[j] += r.ln();
            }
            state = end;
            t += self.period();
        }
        let total = periods as f64 * self.period();
        let mut exps: Vec<f64> = sums.iter().map(|s| s / total).collect();
        exps.sort_by(|a, b| b.total_cmp(a));
        Ok((exps, state))
    }

    /// Integrates from `(t0, y0)` with `steps_per_period` RK4 steps per period of the
    /// equations: `transient` periods to settle, then `sampled` periods whose end states are
    /// the Poincare points. The variational equation runs alongside (started along `(1, 1, ...)`
    /// and renormalised every period); its growth over the sampled periods gives the largest
    /// Lyapunov exponent.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for zero counts; [`SimError::Diverged`].
    pub fn poincare(
        &mut self,
        t0: f64,
        y0: &[f64],
        steps_per_period: usize,
        transient: usize,
        sampled: usize,
    ) -> Result<Poincare, SimError> {
        let until = Until {
            min_periods: sampled,
            max_periods: sampled,
            absolute: f64::INFINITY,
            relative: 0.0,
            settle_window: 0,
            max_transient: transient,
        };
        self.poincare_until(t0, y0, steps_per_period, transient, until)
    }

    /// As [`Simulator::poincare`], sampling until the Lyapunov exponent's error meets the
    /// target of `until` or its cap.
    ///
    /// # Errors
    /// As [`Simulator::poincare`].
    pub fn poincare_until(
        &mut self,
        t0: f64,
        y0: &[f64],
        steps_per_period: usize,
        transient: usize,
        until: Until,
    ) -> Result<Poincare, SimError> {
        positive_count("steps_per_period", steps_per_period)?;
        positive_count("sampled periods", until.min_periods)?;
        let sampled = until.min_periods;
        let n2 = 2 * self.n;
        let mut y = vec![0.0; 2 * n2];
        y[..n2].copy_from_slice(y0);
        let d0 = 1.0 / (n2 as f64).sqrt();
        y[n2..].iter_mut().for_each(|v| *v = d0);
        // Scale of the perturbation: positions and velocities in the state's own units.
        let period = self.period();
        let h = period / steps_per_period as f64;
        let mut t = t0;
        let (mut growth, mut points, mut samples, mut trace) = (
            Vec::with_capacity(sampled),
            Vec::with_capacity(sampled),
            Vec::new(),
            Vec::new(),
        );
        let mut p = 0;
        let mut transient = transient;
        let window = until.settle_window;
        let mut recent: std::collections::VecDeque<Vec<f64>> = Default::default();
        let mut recent_growth: std::collections::VecDeque<f64> = Default::default();
        let mut is_settled = window == 0;
        // The attractor test on the sampled points' halves; when it fails while the cap on the
        // transient allows, the sampled periods become transient and sampling starts again.
        let attractor = |points: &[Vec<f64>], growth: &[f64]| {
            let (a, b) = points.split_at(points.len() / 2);
            same_attractor(a, b, growth, period)
        };
        loop {
            let done = p - transient.min(p);
            let mut stop = p >= transient && done >= until.max_periods.max(until.min_periods);
            if !stop && p >= transient && done >= until.min_periods && done % until.min_periods == 0
            {
                let mean = growth.iter().sum::<f64>() / (growth.len() as f64 * period);
                let error = lyapunov_error(&growth, period);
                stop = error <= until.absolute.max(until.relative * mean.abs());
            }
            if stop {
                if window > 0
                    && is_settled
                    && p + window <= until.max_transient
                    && !attractor(&points, &growth)
                {
                    transient = p;
                    growth.clear();
                    points.clear();
                    samples.clear();
                    trace.clear();
                } else {
                    break;
                }
            }
            // Times from the period's count, not summed step by step: the sum's rounding
            // shifts the stroboscopic phase steadily, a drift of the Poincare points of
            // 3e-10 of their scale per period that no cycle survives.
            let start = t0 + p as f64 * period;
            for i in 0..steps_per_period {
                self.rk4_step(start + i as f64 * h, &mut y, h, true);
                t = start + (i + 1) as f64 * h;
                if p >= transient {
                    samples.push(y[0]);
                    trace.extend_from_slice(&y[..self.n]);
                }
            }
            if !y.iter().all(|v| v.is_finite()) {
                return Err(SimError::Diverged {
                    omega: self.omega,
                    t,
                });
            }
            // Norm with the displacements weighted by w_ref = 2 pi / T so that metres and
            // metres per second count alike (any norm gives the same exponent in the limit;
            // a balanced one fluctuates less over a finite run).
            let n = self.n;
            let w_ref = std::f64::consts::TAU / period;
            let norm = (y[n2..n2 + n]
                .iter()
                .map(|v| (w_ref * v).powi(2))
                .sum::<f64>()
                + y[n2 + n..].iter().map(|v| v * v).sum::<f64>())
            .sqrt();
            if norm == 0.0 || !norm.is_finite() {
                return Err(SimError::Diverged {
                    omega: self.omega,
                    t,
                });
            }
            y[n2..].iter_mut().for_each(|v| *v /= norm);
            if p >= transient {
                growth.push(norm.ln());
                points.push(y[..n2].to_vec());
            } else if window > 0 {
                recent.push_back(y[..n2].to_vec());
                recent_growth.push_back(norm.ln());
                if recent.len() > 2 * window {
                    recent.pop_front();
                    recent_growth.pop_front();
                }
                if p + 1 == transient {
                    let (a, b): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (
                        recent.iter().take(window).cloned().collect(),
                        recent.iter().skip(window).cloned().collect(),
                    );
                    let g: Vec<f64> = recent_growth.iter().copied().collect();
                    is_settled = recent.len() == 2 * window && same_attractor(&a, &b, &g, period);
                    if !is_settled && transient + window <= until.max_transient {
                        transient += window;
                    }
                }
            }
            p += 1;
        }
        let log_sum: f64 = growth.iter().sum();
        let lyapunov = log_sum / (growth.len() as f64 * period);
        let error = lyapunov_error(&growth, period);
        if window > 0 && is_settled {
            is_settled = attractor(&points, &growth);
        }
        Ok(Poincare {
            points,
            lyapunov,
            lyapunov_error: error,
            transient_periods: transient,
            settled: is_settled,
            target_met: error <= until.absolute.max(until.relative * lyapunov.abs()),
            growth,
            samples,
            trace,
            state: y[..n2].to_vec(),
            t,
        })
    }
}

#[cfg(test)]
mod tests;
