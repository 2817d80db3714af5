//! Discretisation presets (model contract, section 6).
//!
//! * `paper`: the published discretisation, `H = 4` harmonics and `N = 16` samples per orbit
//!   period for period 1 and (as published, not embedding period 1) for period 2.
//! * `converged`: `H = 16` harmonics per ball-passage period for period 1 with the event-driven
//!   AFT (exact quadrature between the contact instants: the truncation is the only error, 5e-11
//!   relative on the bearing's orbits, and the special points' error bars are 1e-4 rad/s or
//!   less; `docs/convergence.md`); `N = 1024` samples carry the excitation and the error
//!   estimates of a model without switching functions, which keeps the sampled AFT. Period
//!   `nu` uses `nu H` and `nu N` so that period 1 embeds exactly. With `N = 1024` samples the
//!   sampled AFT costs about as much per Newton step and adds a fold next to pd-1 that is not
//!   there (docs/convergence.md).

/// How the Fourier coefficients of the nonlinear force are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum Aft {
    /// The sampled AFT: `N` equally spaced samples and a real FFT ([`crate::aft`]).
    #[default]
    Sampled,
    /// The event-driven AFT ([`crate::events`]): Gauss-Legendre quadrature on the pieces
    /// between the switching instants of the current orbit, exact to round-off for forces that
    /// are smooth between them and continuous across them (every law of the element library;
    /// a force that jumps at an instant would need the instants' dependence in the Jacobian).
    /// A model without switching functions keeps the sampled AFT.
    Events,
}

impl std::str::FromStr for Aft {
    type Err = crate::HbError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "sampled" => Ok(Aft::Sampled),
            "events" => Ok(Aft::Events),
            other => Err(crate::HbError::InvalidParameter {
                field: "aft".into(),
                value: other.into(),
                allowed: "`sampled` or `events`".into(),
            }),
        }
    }
}

impl Aft {
    /// The name in output files (`sampled` or `events`).
    pub fn name(self) -> &'static str {
        match self {
            Aft::Sampled => "sampled",
            Aft::Events => "events",
        }
    }
}

/// Harmonics and samples per orbit period, and the AFT.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Discretisation {
    /// Harmonics `H` of the orbit's fundamental.
    pub harmonics: usize,
    /// Samples `N` per orbit period (`N > 2H`). With [`Aft::Events`] they only carry the
    /// excitation (exact for its harmonics below `N / 2`).
    pub samples: usize,
    /// The AFT.
    #[cfg_attr(feature = "serde", serde(default))]
    pub aft: Aft,
}

impl Discretisation {
    /// `H` harmonics and `N` samples with the sampled AFT.
    pub const fn sampled(harmonics: usize, samples: usize) -> Self {
        Self {
            harmonics,
            samples,
            aft: Aft::Sampled,
        }
    }
    /// The same with the AFT `aft`.
    pub const fn with_aft(self, aft: Aft) -> Self {
        Self { aft, ..self }
    }
}

/// A named discretisation preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Preset {
    /// The published discretisation (not converged).
    Paper,
    /// The converged default.
    Converged,
}

/// Period-1 harmonics of the converged preset.
pub const CONVERGED_HARMONICS: usize = 16;
/// Period-1 samples of the converged preset.
pub const CONVERGED_SAMPLES: usize = 1024;

impl Preset {
    /// The discretisation for orbits of period `nu` (in ball passages).
    pub fn discretisation(self, period: usize) -> Discretisation {
        match self {
            Preset::Paper => Discretisation::sampled(4, 16),
            Preset::Converged => {
                Discretisation::sampled(CONVERGED_HARMONICS * period, CONVERGED_SAMPLES * period)
                    .with_aft(Aft::Events)
            }
        }
    }
    /// The preset's name on the command line and in output files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Converged => "converged",
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = crate::HbError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(Preset::Paper),
            "converged" => Ok(Preset::Converged),
            other => Err(crate::HbError::InvalidParameter {
                field: "preset".into(),
                value: other.into(),
                allowed: "`paper` or `converged`".into(),
            }),
        }
    }
}

/// The discretisation of a model nobody has studied, chosen from a-posteriori estimates of the
/// error of the quantities the study of the bearing judged (the means and the first harmonics),
/// as NLvib's PEACE add-on does by hand: starting from `H = 4`, `N = 8 H`, the period-1 orbit at
/// `omega` is solved, and
///
/// * the samples are doubled while the one-step error estimate with `2 N` samples
///   ([`crate::newton::error_estimate`]: the largest change of a coefficient, relative to the
///   largest coefficient) exceeds `target` (the sampled force, with its kinks, is resolved too
///   coarsely);
/// * then the harmonics are doubled while solving with `2 H` harmonics changes a mean or a
///   first-harmonic coefficient by more than `target` (relative to the largest coefficient):
///   the series is truncated too early for the coefficients that matter (higher harmonics of a
///   contact force decay only algebraically and would never meet a tail criterion);
///
/// up to `max_harmonics` and `max_samples`.
///
/// For a model with switching functions the samples are not the only way to the target: the
/// event-driven AFT ([`Aft::Events`]) has no sampling error at all. Where the sampling error
/// exceeds the target, the AFT that costs less per residual and Jacobian at the target is taken
/// ([`AutoDiscretisation::prefers_events`]); with it, the harmonics alone are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AutoDiscretisation {
    /// Target of the relative discretisation error.
    pub target: f64,
    /// Largest harmonics tried.
    pub max_harmonics: usize,
    /// Largest samples tried.
    pub max_samples: usize,
}

impl Default for AutoDiscretisation {
    fn default() -> Self {
        Self {
            target: 1e-5,
            max_harmonics: 32,
            max_samples: 4096,
        }
    }
}

/// What [`AutoDiscretisation::choose`] found.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Chosen {
    /// The period-1 discretisation.
    pub discretisation: Discretisation,
    /// The solution at the chosen discretisation.
    pub solution: Vec<f64>,
    /// Its sampling error estimate.
    pub estimate: crate::newton::ErrorEstimate,
    /// Relative change of the means and first harmonics when the harmonics are doubled.
    pub truncation: f64,
    /// Whether the target was met within the limits.
    pub met: bool,
}

/// Solves at `disc` from `start` (layout `from`, copied harmonic by harmonic).
fn solve_at<S: crate::System + Clone>(
    system: &S,
    disc: Discretisation,
    omega: f64,
    start: &[f64],
    from: crate::Layout,
) -> Result<(crate::HarmonicBalance<S>, Vec<f64>), crate::HbError> {
    let mut hb = crate::HarmonicBalance::new(system.clone(), 1, disc)?;
    let mut u = crate::layout::rebase(start, from, hb.layout(), 1);
    crate::newton::solve(&mut hb, &mut u, omega, &Default::default())?;
    Ok((hb, u))
}

/// The cost of one residual and Jacobian with the event-driven AFT on `nodes` quadrature nodes
/// and `harmonics` harmonics, in samples of the sampled AFT at the same harmonics (whose cost is
/// close to proportional to `N`). Each node costs `2.2 + H / 20` samples: the direct sums over
/// `2H + 1` frequencies at every node and the trigonometric tables, against a real FFT per
/// signal. Measured by `cargo bench -p hb-core --bench hb -- aft-choice` (against 1024
/// samples) on the bearing at 500 rad/s and on the two-mass chain's unilateral spring at 0.6:
/// a node cost 2.1 and 2.4 samples at H = 4, 2.5 and 2.3 at H = 8, 3.3 and 2.8 at H = 16,
/// 4.7 and 3.5 at H = 32 (the rule: 2.4, 2.6, 3.0, 3.8; session 16, with some 40 % fewer
/// nodes per piece than before).
pub fn event_work(nodes: usize, harmonics: usize) -> f64 {
    nodes as f64 * (2.2 + harmonics as f64 / 20.0)
}

/// The samples the sampled AFT needs to bring the relative sampling error `error` at `samples`
/// down to `target`: `samples` doubled while the error, falling at least as `N^-2` (a force with a
/// kink: a unilateral spring, a gap; Hertz contact falls as `N^-5/2`), stays above the target,
/// up to `max_samples`.
pub fn samples_needed(samples: usize, error: f64, target: f64, max_samples: usize) -> usize {
    let (mut n, mut e) = (samples, error);
    while e > target && 2 * n <= max_samples {
        n *= 2;
        e /= 4.0;
    }
    n
}

impl AutoDiscretisation {
    /// Whether the event-driven AFT at the harmonics of `disc` costs less than the sampled AFT
    /// at the samples its relative sampling error `error` (at `disc.samples`) calls for
    /// ([`samples_needed`]): the event quadrature's nodes are counted along the period-1
    /// solution `u` (layout of `disc`) of `system` at `omega` and weighed by [`event_work`].
    /// False for a model without switching functions (it has no event-driven AFT).
    ///
    /// # Errors
    /// As [`crate::HarmonicBalance::new`].
    pub fn prefers_events<S: crate::System + Clone>(
        &self,
        system: &S,
        disc: Discretisation,
        omega: f64,
        u: &[f64],
        error: f64,
    ) -> Result<bool, crate::HbError> {
        if system.switching_count() == 0 {
            return Ok(false);
        }
        let mut hb = crate::HarmonicBalance::new(system.clone(), 1, disc.with_aft(Aft::Events))?;
        let mut r = vec![0.0; hb.layout().len()];
        hb.residual(u, omega, &mut r);
        let nodes = hb.event_quadrature().map_or(0, |(_, n)| n);
        let sampled = samples_needed(disc.samples, error, self.target, self.max_samples);
        Ok(event_work(nodes, disc.harmonics) <= sampled as f64)
    }

    /// The relative change of the means and first harmonics of the period-1 solution `u`
    /// (layout `lay`, discretisation `disc`) of `system` at `omega` when the harmonics are
    /// doubled, with the solution at the doubled discretisation.
    ///
    /// # Errors
    /// Newton's error at the doubled discretisation.
    pub fn truncation<S: crate::System + Clone>(
        system: &S,
        disc: Discretisation,
        omega: f64,
        u: &[f64],
    ) -> Result<(f64, Discretisation), crate::HbError> {
        let lay = crate::Layout {
            ndof: system.ndof(),
            harmonics: disc.harmonics,
        };
        let wide = Discretisation {
            harmonics: 2 * disc.harmonics,
            samples: disc.samples.max(16 * disc.harmonics),
            ..disc
        };
        let (hw, uw) = solve_at(system, wide, omega, u, lay)?;
        let lw = hw.layout();
        let scale = u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let mut change = 0.0_f64;
        for d in 0..lay.ndof {
            change = change
                .max((uw[lw.mean(d)] - u[lay.mean(d)]).abs())
                .max((uw[lw.cos(d, 1)] - u[lay.cos(d, 1)]).abs())
                .max((uw[lw.sin(d, 1)] - u[lay.sin(d, 1)]).abs());
        }
        Ok((if scale > 0.0 { change / scale } else { 0.0 }, wide))
    }

    /// Chooses the period-1 discretisation of `system` at `omega` from the static estimate
    /// `means` (one per dof).
    ///
    /// # Errors
    /// Newton's error at a discretisation tried.
    pub fn choose<S: crate::System + Clone>(
        &self,
        system: &S,
        omega: f64,
        means: &[f64],
    ) -> Result<Chosen, crate::HbError> {
        let start_layout = crate::Layout {
            ndof: means.len(),
            harmonics: 0,
        };
        self.choose_from(system, omega, means, start_layout)
    }

    /// [`AutoDiscretisation::choose`] from the coefficients `start` of layout `from` (an
    /// orbit from the time domain, where Newton does not converge from the means).
    ///
    /// # Errors
    /// As [`AutoDiscretisation::choose`].
    pub fn choose_from<S: crate::System + Clone>(
        &self,
        system: &S,
        omega: f64,
        start: &[f64],
        from: crate::Layout,
    ) -> Result<Chosen, crate::HbError> {
        let mut disc = Discretisation::sampled(4, 32);
        let (mut hb, mut u) = solve_at(system, disc, omega, start, from)?;
        loop {
            let lay = hb.layout();
            let scale = u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let relative = |x: f64| if scale > 0.0 { x / scale } else { 0.0 };
            let estimate = crate::newton::error_estimate(&hb, &u, omega)?;
            // With the event quadrature there is no sampling error (its estimate refines the
            // harmonics: the truncation, judged below on the coefficients that matter).
            let exact = disc.aft == Aft::Events && system.switching_count() > 0;
            let sampling = if exact {
                0.0
            } else {
                relative(estimate.absolute)
            };
            if sampling > self.target && self.prefers_events(system, disc, omega, &u, sampling)? {
                disc = disc.with_aft(Aft::Events);
                (hb, u) = solve_at(system, disc, omega, &u, lay)?;
                continue;
            }
            if sampling > self.target && 2 * disc.samples <= self.max_samples {
                disc.samples *= 2;
                (hb, u) = solve_at(system, disc, omega, &u, lay)?;
                continue;
            }
            // Harmonics doubled: the change of the means and first harmonics (also at the
            // limit, where it decides whether the target was met).
            let (truncation, wide) = Self::truncation(system, disc, omega, &u)?;
            if truncation > self.target && wide.harmonics <= self.max_harmonics {
                disc = wide;
                (hb, u) = solve_at(system, disc, omega, &u, lay)?;
                continue;
            }
            let met = sampling <= self.target && truncation <= self.target;
            return Ok(Chosen {
                discretisation: disc,
                solution: u,
                estimate,
                truncation,
                met,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{Duffing, DuffingParams};

    /// A linear oscillator needs one harmonic: the smallest discretisation is kept. A strongly
    /// nonlinear Duffing oscillator needs more harmonics than that; the chosen one meets the
    /// target, and its solution agrees with one at twice the harmonics and samples to the
    /// target.
    #[test]
    fn chooses_by_the_error_estimate() {
        let auto = AutoDiscretisation::default();
        let linear = Duffing::new(DuffingParams {
            mass: 1.0,
            damping: 0.1,
            stiffness: 1.0,
            cubic: 0.0,
            force: 1.0,
        })
        .unwrap();
        let c = auto.choose(&linear, 1.3, &[0.0]).unwrap();
        assert_eq!(c.discretisation, Discretisation::sampled(4, 32));
        assert!(c.met);
        let hard = Duffing::new(DuffingParams {
            mass: 1.0,
            damping: 0.05,
            stiffness: 1.0,
            cubic: 5.0,
            force: 2.0,
        })
        .unwrap();
        let c = auto.choose(&hard, 1.0, &[0.0]).unwrap();
        assert!(
            c.met && c.discretisation.harmonics > 4,
            "{:?}",
            c.discretisation
        );
        let fine = Discretisation {
            harmonics: 2 * c.discretisation.harmonics,
            samples: 2 * c.discretisation.samples,
            ..c.discretisation
        };
        let mut hb = crate::HarmonicBalance::new(hard, 1, fine).unwrap();
        let (lay, cl) = (
            hb.layout(),
            crate::Layout {
                ndof: 1,
                harmonics: c.discretisation.harmonics,
            },
        );
        let mut u = vec![0.0; lay.len()];
        for k in 1..=cl.harmonics {
            u[lay.cos(0, k)] = c.solution[cl.cos(0, k)];
            u[lay.sin(0, k)] = c.solution[cl.sin(0, k)];
        }
        crate::newton::solve(&mut hb, &mut u, 1.0, &Default::default()).unwrap();
        let a1 = u[lay.cos(0, 1)].hypot(u[lay.sin(0, 1)]);
        let c1 = c.solution[cl.cos(0, 1)].hypot(c.solution[cl.sin(0, 1)]);
        assert!((a1 - c1).abs() <= auto.target * a1, "{a1} vs {c1}");
    }
}
