//! Floquet stability of HB orbits.
//!
//! Linearised along the orbit `q*(t)` given by its Fourier series, with the blocks of `A(t)`
//! from the shared first-order form of [`hb_core::first_order`]:
//!
//! ```text
//! U' = A(t) U,   A = [ 0  I ; -M^-1 (K + K_q(t))   -M^-1 (C + Omega G + K_v(t)) ]
//! ```
//!
//! The Floquet state is ordered per dof, `U = (q_1, q_1', q_2, q_2', ...)` (a permutation of
//! the time domain's `(q, q')`; the multipliers are the same, and this order keeps the
//! bearing's monodromy matrices bit-identical to those of the first release).
//!
//! with `K_q = df/dq`, `K_v = df/dq'` from the model at `phi = Omega t`. The monodromy matrix is
//! taken over the orbit's minimal period `nu * phase_period / Omega` (`nu T_vc` for the
//! bearing); multipliers over the cage period are their `N_b`-th powers
//! ([`cage_multipliers`]). For the accurate method the switching functions of the model (ball
//! compressions) are scanned along the orbit and their roots passed to `floquet::magnus` as
//! breakpoints.

use floquet::{Exit, Hsu, Magnus, Multipliers, Stability};
use hb_core::first_order::FirstOrder;
use hb_core::{Orbit, System};
use nalgebra::{DMatrix, SMatrix};

use crate::ContError;

/// Which monodromy method is primary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Method {
    /// Hsu's products (the published method).
    Hsu,
    /// Adaptive Magnus (order 6 by default) with breakpoints (the accurate reference).
    Accurate,
}

/// Stability settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StabilitySettings {
    /// The method whose multipliers are reported.
    pub method: Method,
    /// Also compute the other method and report the difference (the error bar).
    pub cross_check: bool,
    /// Hsu's Taylor terms `n_j`.
    pub hsu_terms: usize,
    /// Hsu's steps per cage period `2 pi / Omega` (scaled to the orbit's period).
    pub hsu_steps_per_cage_period: usize,
    /// The accurate method's settings.
    pub magnus: Magnus,
    /// The acceptance rule, one for every point: the accurate method's multiplier error
    /// estimate must be at most this (absolute). A point that fails is computed again with the
    /// monodromy tolerance 100 times tighter and 4 times the step limit, up to `refinements`
    /// times and within a budget of steps set by the number of states; if it still fails, it
    /// is kept, marked unconverged with its estimate, and the log says which limit stopped it.
    pub multiplier_tolerance: f64,
    /// Refinements tried before a point is marked unconverged.
    pub refinements: usize,
}

impl StabilitySettings {
    /// The published setting: Hsu, `n_j = 5`, `Nbar = 20000` per cage period, cross-checked.
    pub fn paper() -> Self {
        Self {
            method: Method::Hsu,
            ..Self::accurate()
        }
    }
    /// The default: adaptive Magnus-6 (estimated error 1e-9), cross-checked against Hsu.
    pub fn accurate() -> Self {
        Self {
            method: Method::Accurate,
            cross_check: true,
            hsu_terms: 5,
            hsu_steps_per_cage_period: 20000,
            magnus: Magnus {
                order: floquet::MagnusOrder::Six,
                tolerance: 1e-9,
                initial_steps: 3,
                max_steps: 1 << 18,
            },
            multiplier_tolerance: 1e-7,
            refinements: 2,
        }
    }
}

/// The accurate multipliers of one point by `attempt` (the Magnus product with the settings
/// given), refined until the acceptance rule holds: each refinement with the monodromy
/// tolerance 100 times tighter and the step limit 4 times larger, up to
/// `settings.refinements` and within [`magnus_budget`] for `states` states. Returns the last
/// attempt, whether it meets the rule, and the steps spent. A limit reached is logged with its
/// reason; a point still refining after [`SLOW_POINT_SECONDS`] says so before each refinement.
fn refine<const N: usize>(
    settings: &StabilitySettings,
    states: usize,
    intervals: usize,
    omega: f64,
    mut attempt: impl FnMut(&Magnus) -> Result<floquet::Accurate<N>, ContError>,
) -> Result<(floquet::Accurate<N>, bool), ContError> {
    let mut magnus = settings.magnus;
    let budget = magnus_budget(&settings.magnus, settings.refinements, states, intervals);
    let (mut refinement, mut spent) = (0, 0_usize);
    let started = std::time::Instant::now();
    loop {
        magnus.max_steps = magnus.max_steps.min(budget - spent).max(1);
        let a = attempt(&magnus)?;
        spent = spent.saturating_add(a.steps);
        // The acceptance rule is on the multipliers: a monodromy tolerance tightened for a
        // refinement and stalled at round-off is no reason to go on, or to mark multipliers
        // unconverged whose own estimate meets the rule.
        let ok = a.multiplier_error <= settings.multiplier_tolerance;
        let exhausted = spent >= budget;
        if ok || refinement >= settings.refinements || exhausted {
            if !ok {
                let why = if exhausted {
                    format!("the budget of {budget} Magnus steps for {states} states and {intervals} smooth pieces is spent")
                } else {
                    format!("after {refinement} refinements")
                };
                log::warn!(
                    "multipliers at Omega = {omega} not converged: estimated error {:.3e} (tolerance {:.1e}) after {spent} steps: {why}",
                    a.multiplier_error,
                    settings.multiplier_tolerance,
                );
            }
            return Ok((a, ok));
        }
        refinement += 1;
        let elapsed = started.elapsed().as_secs_f64();
        if elapsed >= SLOW_POINT_SECONDS {
            log::warn!(
                "multipliers at Omega = {omega}: refinement {refinement} of {} after {elapsed:.0} s and {spent} of {budget} Magnus steps (estimated error {:.3e}, tolerance {:.1e})",
                settings.refinements,
                a.multiplier_error,
                settings.multiplier_tolerance
            );
        }
        magnus.tolerance *= 1e-2;
        magnus.max_steps = settings
            .magnus
            .max_steps
            .saturating_mul(4usize.saturating_pow(refinement as u32));
    }
}

/// Seconds of one point's multipliers after which each further refinement says so in the log.
pub(crate) const SLOW_POINT_SECONDS: f64 = 5.0;

/// The Magnus steps one point may take over all its attempts, for `states` states (`2 n`) and
/// `intervals` smooth pieces of the period (between the switching times): the first attempt's
/// limit and each refinement's four times more, scaled by `(4 / states)^3` (a step's
/// exponential costs `states^3`), and at most [`STEPS_PER_INTERVAL`] per piece; at least 2^14.
/// The bearing's points take 72 to 432 steps. A six-dof model (12 states) spends at most what
/// the bearing may, not 27 times more (2.4 to 3.6 million steps per point made one such model
/// run past ten minutes); a piece whose exponents converge only to first order (a Hertz
/// contact's square root where the period holds many) gets no more than it can use.
fn magnus_budget(magnus: &Magnus, refinements: usize, states: usize, intervals: usize) -> usize {
    let full: usize = (0..=refinements)
        .map(|r| {
            magnus
                .max_steps
                .saturating_mul(4usize.saturating_pow(r as u32))
        })
        .fold(0, usize::saturating_add);
    let scale = (4.0 / states.max(1) as f64).powi(3).min(1.0);
    let sized = ((full as f64 * scale) as usize).min(STEPS_PER_INTERVAL.saturating_mul(intervals));
    sized.max(1 << 14)
}

/// The Magnus steps a point may spend per smooth piece of its period over all its attempts:
/// Gauss-Magnus-6 on a smooth piece meets 1e-9 in tens of steps; where it needs thousands, its
/// convergence is of first order (a square-root switch), and 8192 steps (an error of about
/// 1e-4) is what more steps can still buy at that order within a second.
const STEPS_PER_INTERVAL: usize = 1 << 13;

impl Default for StabilitySettings {
    fn default() -> Self {
        Self::accurate()
    }
}

/// Multipliers of one orbit, with their error estimates.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StabilityReport {
    /// Multipliers of the primary method over the orbit's minimal period, modulus descending.
    pub multipliers: Multipliers,
    /// Classification of the primary multipliers.
    pub stability: Stability,
    /// The primary method.
    pub method: Method,
    /// Its label (`hsu`, `magnus4`, `magnus6`).
    pub label: &'static str,
    /// The monodromy matrix of the primary method (`None` on the large-model path, which
    /// never forms it: [`crate::large`]).
    pub monodromy: Option<DMatrix<f64>>,
    /// Largest difference between the Hsu and accurate multipliers (when cross-checked).
    pub method_difference: Option<f64>,
    /// The accurate method's own multiplier error estimate (step doubling), when computed.
    pub accurate_error: Option<f64>,
    /// Steps of the accurate method, when computed.
    pub accurate_steps: Option<usize>,
    /// Steps of Hsu's method, when computed.
    pub hsu_steps: Option<usize>,
    /// Whether the accurate multipliers met the acceptance rule
    /// ([`StabilitySettings::multiplier_tolerance`]) after the refinements; `true` when they
    /// were not computed (Hsu alone has no estimate of its own). Special points are located
    /// only between points with converged multipliers.
    pub converged: bool,
    /// The multipliers' angles unwrapped, ascending: `Im(lambda) T` for the exponents
    /// `lambda` (upper half-plane) of the period-averaged `A(t)` whose multipliers
    /// `exp(lambda T)` lie near the unit circle (`|Re(lambda)| T <= ln 20`). A multiplier's own
    /// angle is known only modulo `2 pi`; these say how far the angles turn between two points,
    /// for the branches' step control. Empty on the large-model path.
    pub rotations: Vec<f64>,
}

impl StabilitySettings {
    /// The label of the primary method in output files: `hsu`, `magnus4` or `magnus6`.
    pub fn label(&self) -> &'static str {
        match (self.method, self.magnus.order) {
            (Method::Hsu, _) => "hsu",
            (Method::Accurate, floquet::MagnusOrder::Four) => "magnus4",
            (Method::Accurate, floquet::MagnusOrder::Six) => "magnus6",
        }
    }
}

impl StabilityReport {
    /// Whether every multiplier lies strictly inside the unit circle.
    pub fn stable(&self) -> bool {
        self.stability == Stability::Stable
    }
}

/// Multipliers over the cage period, or over the least common multiple of the cage period
/// `2 pi / Omega` and the orbit period when the cage period is not a whole number of orbit
/// periods.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CageMultipliers {
    /// The multipliers over `cage_periods` cage periods (= `orbit_periods` orbit periods).
    pub multipliers: Multipliers,
    /// Cage periods spanned (1 when the cage period is a whole number of orbit periods).
    pub cage_periods: usize,
    /// Orbit periods spanned: the power of the minimal-period multipliers.
    pub orbit_periods: usize,
}

/// The literature's habit: multipliers over the cage period `2 pi / Omega`. The cage period is
/// `r = 2 pi / (nu phase_period)` orbit periods (`N_b / nu` for the bearing); with `r = q / p` in
/// lowest terms (`p <= 64`), the multipliers over `p` cage periods, the least common multiple of
/// the two periods, are the `q`-th powers of the minimal-period ones. A period-2 orbit of a
/// 9-ball bearing gives `p = 2`, `q = 9`. `None` only when the ratio is not rational with a
/// denominator up to 64 (a model whose phase period is not a fraction of the cage angle).
pub fn cage_multipliers<S: System>(
    system: &S,
    orbit: &Orbit,
    m: &Multipliers,
) -> Option<CageMultipliers> {
    let ratio = std::f64::consts::TAU / (orbit.period as f64 * system.phase_period());
    (1..=64usize).find_map(|p| {
        let q = (ratio * p as f64).round();
        ((ratio * p as f64 - q).abs() < 1e-9 * ratio * p as f64 && q >= 1.0).then(|| {
            CageMultipliers {
                multipliers: m.powi(q as i32),
                cage_periods: p,
                orbit_periods: q as usize,
            }
        })
    })
}

/// The orbit and the pieces of its `A(t)`.
struct Linearised<'a, S: System> {
    system: &'a S,
    orbit: &'a Orbit,
}

impl<'a, S: System> Linearised<'a, S> {
    fn new(system: &'a S, orbit: &'a Orbit) -> Result<Self, ContError> {
        // Checks the mass matrix once, before any integration.
        FirstOrder::new(system, orbit.omega)?;
        Ok(Self { system, orbit })
    }

    /// `A(t)` of the shared first-order form (state `(q, q')`) along the orbit.
    fn a_matrix<const D: usize>(&self) -> impl FnMut(f64) -> SMatrix<f64, D, D> + '_ {
        let n = self.system.ndof();
        let mut q = vec![0.0; n];
        let mut qd = vec![0.0; n];
        let omega = self.orbit.omega;
        let mut form = FirstOrder::new(self.system, omega).expect("checked in new");
        // A force independent of the velocities is given them as zero (the model contract).
        let velocities = self.system.velocity_dependent();
        move |t| {
            if velocities {
                self.orbit.eval(t, &mut q, &mut qd);
            } else {
                self.orbit.eval_positions(t, &mut q);
            }
            form.tangents(omega * t, &q, &qd);
            let mut a = SMatrix::<f64, D, D>::zeros();
            for d in 0..n {
                a[(2 * d, 2 * d + 1)] = 1.0;
            }
            form.for_each_a(|d, e, k, c| {
                a[(2 * d + 1, 2 * e)] = k;
                a[(2 * d + 1, 2 * e + 1)] = c;
            });
            a
        }
    }

    /// Roots in `(0, T)` of the model's switching functions along the orbit, by
    /// [`hb_core::events::switching_roots`] on a scan at `4 max(H, 8)` times.
    fn breakpoints(&self) -> Vec<f64> {
        let n = self.system.ndof();
        let omega = self.orbit.omega;
        let scale = self
            .orbit
            .coeffs
            .iter()
            .fold(0.0_f64, |m, c| m.max(c.abs()));
        let mut q = vec![0.0; n];
        let (count, period) = (self.system.switching_count(), self.orbit.duration());
        let scan = 4 * self.orbit.layout.harmonics.max(8);
        let mut eval = |t: f64, out: &mut [f64]| {
            self.orbit.eval_positions(t, &mut q);
            self.system.switching(omega * t, &q, out);
        };
        let dt = period / scan as f64;
        let mut table = vec![0.0; (scan + 1) * count];
        if count > 0 {
            for (i, row) in table.chunks_mut(count).enumerate() {
                eval(i as f64 * dt, row);
            }
        }
        hb_core::events::switching_roots(count, period, scan, scale, &table, eval)
    }

    /// [`StabilityReport::rotations`]: `A(t)` averaged over `2 max(H, 8)` equally spaced times
    /// of the period (the averaged system's exponents approximate the Floquet exponents up to
    /// their imaginary part's multiple of `2 pi / T`, which is what the multipliers lose).
    fn rotations<const D: usize>(&self) -> Vec<f64> {
        let period = self.orbit.duration();
        let samples = 2 * self.orbit.layout.harmonics.max(8);
        let mut a = self.a_matrix::<D>();
        let mut mean = SMatrix::<f64, D, D>::zeros();
        for i in 0..samples {
            mean += a(period * i as f64 / samples as f64);
        }
        mean /= samples as f64;
        let near = 20.0_f64.ln();
        let mut out: Vec<f64> = DMatrix::from_column_slice(D, D, mean.as_slice())
            .complex_eigenvalues()
            .iter()
            .filter(|l| l.im > 0.0 && l.is_finite() && (l.re * period).abs() <= near)
            .map(|l| l.im * period)
            .collect();
        out.sort_by(f64::total_cmp);
        out
    }

    fn hsu_steps(&self, settings: &StabilitySettings) -> usize {
        let cages = self.orbit.period as f64 * self.system.phase_period() / std::f64::consts::TAU;
        ((settings.hsu_steps_per_cage_period as f64 * cages).round() as usize).max(1)
    }

    fn run<const D: usize>(
        &self,
        settings: &StabilitySettings,
    ) -> Result<StabilityReport, ContError> {
        let omega = self.orbit.omega;
        let period = self.orbit.duration();
        let fl = |error| ContError::Floquet { omega, error };
        let want_hsu = settings.method == Method::Hsu || settings.cross_check;
        let want_acc = settings.method == Method::Accurate || settings.cross_check;
        let hsu_steps = self.hsu_steps(settings);
        let hsu = if want_hsu {
            let m = floquet::hsu(
                self.a_matrix::<D>(),
                period,
                &Hsu {
                    terms: settings.hsu_terms,
                    steps: hsu_steps,
                },
            )
            .map_err(fl)?;
            Some((m, Multipliers::of(&m).map_err(fl)?))
        } else {
            None
        };
        let acc = if want_acc {
            let bps = self.breakpoints();
            log::debug!("breakpoints {:?} of period {}", bps, period);
            Some(refine(settings, D, bps.len() + 1, omega, |magnus| {
                floquet::magnus(self.a_matrix::<D>(), period, &bps, magnus).map_err(fl)
            })?)
        } else {
            None
        };
        let converged = acc.as_ref().is_none_or(|(_, ok)| *ok);
        let acc = acc.map(|(a, _)| a);
        let method_difference = match (&hsu, &acc) {
            (Some((_, h)), Some(a)) => Some(h.distance(&a.multipliers)),
            _ => None,
        };
        let (monodromy, multipliers) = match settings.method {
            Method::Hsu => {
                let (m, mu) = hsu.clone().expect("computed");
                (m, mu)
            }
            Method::Accurate => {
                let a = acc.as_ref().expect("computed");
                (a.monodromy, a.multipliers.clone())
            }
        };
        Ok(StabilityReport {
            stability: multipliers.stability(),
            multipliers,
            method: settings.method,
            label: settings.label(),
            monodromy: Some(DMatrix::from_column_slice(D, D, monodromy.as_slice())),
            method_difference,
            accurate_error: acc.as_ref().map(|a| a.multiplier_error),
            accurate_steps: acc.as_ref().map(|a| a.steps),
            hsu_steps: hsu.as_ref().map(|_| hsu_steps),
            converged,
            rotations: self.rotations::<D>(),
        })
    }
}

/// Floquet multipliers of an HB orbit of `system`.
///
/// # Errors
/// [`ContError::Floquet`] (non-finite `A`, accurate method not converged),
/// [`ContError::UnsupportedDimension`] for more than 10 dofs (fixed-size matrices up to 20 x 20; larger models need the sparse path of issue 10).
pub fn orbit_stability<S: System>(
    system: &S,
    orbit: &Orbit,
    settings: &StabilitySettings,
) -> Result<StabilityReport, ContError> {
    let lin = Linearised::new(system, orbit)?;
    match system.ndof() {
        1 => lin.run::<2>(settings),
        2 => lin.run::<4>(settings),
        3 => lin.run::<6>(settings),
        4 => lin.run::<8>(settings),
        5 => lin.run::<10>(settings),
        6 => lin.run::<12>(settings),
        7 => lin.run::<14>(settings),
        8 => lin.run::<16>(settings),
        9 => lin.run::<18>(settings),
        10 => lin.run::<20>(settings),
        ndof => Err(ContError::UnsupportedDimension { ndof }),
    }
}

/// The roots in `(0, T)` of the switching functions of `system` along `orbit` (see
/// `Linearised::breakpoints`), unsorted: where `A(t)` is not smooth.
pub(crate) fn switching_times<S: System>(system: &S, orbit: &Orbit) -> Vec<f64> {
    Linearised { system, orbit }.breakpoints()
}

/// The leading multiplier's way out, as a short label (`"stable"`, `"pd"`, `"fold"`, `"ns"`).
pub fn stability_label(s: Stability) -> &'static str {
    match s {
        Stability::Stable => "stable",
        Stability::Unstable(Exit::PeriodDoubling) => "pd",
        Stability::Unstable(Exit::Fold) => "fold",
        Stability::Unstable(Exit::NeimarkSacker) => "ns",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hb_core::models::{Element, Law, Model, ModelParts};
    use hb_core::Layout;

    /// The refinements' work is bounded by the states' and smooth pieces' counts: an attempt
    /// that never meets the rule gets the bearing's limits for 4 states (2^18, then 4 and 16
    /// times more) and, for 12 states, no more steps in all than `(4/12)^3` of theirs, and no
    /// more than 8192 per smooth piece of the period; multipliers whose estimate
    /// meets the rule are accepted even where the monodromy's own tolerance was not met.
    #[test]
    fn refinements_stay_within_the_budget_of_their_size() {
        let fake = |error: f64, converged: bool| {
            move |magnus: &Magnus| -> Result<floquet::Accurate<2>, ContError> {
                let m = SMatrix::<f64, 2, 2>::new(0.5, 0.0, 0.0, 0.25);
                Ok(floquet::Accurate {
                    monodromy: m,
                    steps: magnus.max_steps,
                    error,
                    multipliers: floquet::Multipliers::of(&m).unwrap(),
                    multiplier_error: error,
                    converged,
                })
            }
        };
        let settings = StabilitySettings::accurate();
        let run_in = |states: usize, intervals: usize, error: f64, converged: bool| {
            let mut limits = Vec::new();
            let f = fake(error, converged);
            let (_, ok) = refine(&settings, states, intervals, 1.0, |m| {
                limits.push(m.max_steps);
                f(m)
            })
            .unwrap();
            (ok, limits)
        };
        let run =
            |states: usize, error: f64, converged: bool| run_in(states, 1000, error, converged);
        let (ok, limits) = run(4, 1e-3, false);
        assert!(!ok);
        assert_eq!(limits, vec![1 << 18, 1 << 20, 1 << 22]);
        let (ok, limits) = run(12, 1e-3, false);
        let full: usize = (1 << 18) + (1 << 20) + (1 << 22);
        assert!(!ok);
        assert!(limits.iter().sum::<usize>() <= full / 27, "{limits:?}");
        assert_eq!(
            run(12, 1e-9, false),
            (true, vec![(1_usize << 18).min(full / 27)])
        );
        // Seventeen smooth pieces (8 balls in contact once each over a cage period): no more
        // than 8192 steps each in all.
        let (ok, limits) = run_in(4, 17, 1e-3, false);
        assert!(!ok);
        assert!(limits.iter().sum::<usize>() <= 17 << 13, "{limits:?}");
    }

    /// A contact shorter than the scan spacing, between two scan times, is found: its two
    /// switching times are the closed-form roots of `cos(tau - 0.1) = gap`.
    #[test]
    fn a_short_contact_between_scan_times_gives_two_breakpoints() {
        let gap = 0.999;
        let model = Model::new(ModelParts {
            dofs: vec!["q".into()],
            mass: vec![1.0].into(),
            damping: vec![0.1].into(),
            constant: vec![0.0],
            harmonics: vec![hb_core::models::general::Harmonic {
                k: 1,
                cos: vec![1.0],
                sin: vec![0.0],
                omega_squared: false,
            }],
            elements: vec![Element::Directional {
                direction: vec![(0, 1.0)],
                law: Law::Unilateral {
                    gap,
                    stiffness: 10.0,
                },
                modulation: vec![],
            }],
            ..Default::default()
        })
        .unwrap();
        let layout = Layout {
            ndof: 1,
            harmonics: 8,
        };
        let mut coeffs = vec![0.0; layout.len()];
        coeffs[layout.cos(0, 1)] = 0.1f64.cos();
        coeffs[layout.sin(0, 1)] = 0.1f64.sin();
        let orbit = Orbit {
            omega: 2.0,
            period: 1,
            layout,
            coeffs,
            rho: 1.0,
        };
        let lin = Linearised::new(&model, &orbit).unwrap();
        let mut bps = lin.breakpoints();
        bps.sort_by(f64::total_cmp);
        // Scan spacing T / 32 = 0.196 rad of tau; the contact lasts 2 acos(0.999) = 0.089 rad.
        let half = gap.acos();
        let expect = [(0.1 - half) / 2.0, (0.1 + half) / 2.0];
        assert_eq!(bps.len(), 2, "{bps:?}");
        for (b, e) in bps.iter().zip(expect) {
            assert!((b - e).abs() < 1e-12, "{b} vs {e}");
        }
    }
}
