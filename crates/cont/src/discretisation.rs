//! How the discretisation of a diagram is chosen: a preset's values, or, for a model nobody has
//! studied, harmonics and samples chosen from the a-posteriori error estimate and raised where
//! the diagram's branches need more.

use hb_core::models::Model;
use hb_core::HbError;

use crate::branches::Diagram;

/// How the period-1 discretisation of a model was chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DiscretisationChoice {
    /// The preset's values (the published one, or the bearing's committed convergence study,
    /// which holds for every model with a ball bearing).
    Preset(hb_core::Discretisation),
    /// Chosen from the a-posteriori error estimate of a model nobody has studied.
    Auto {
        /// The choice.
        discretisation: hb_core::Discretisation,
        /// The target of the relative error.
        target: f64,
        /// Whether the target was met within the limits.
        met: bool,
    },
}

impl DiscretisationChoice {
    /// For a chosen discretisation whose sampling error estimate exceeds the target somewhere
    /// in the diagram (a contact that starts part-way): the same harmonics with twice the
    /// samples, within the limits; `None` when the target is met everywhere or the
    /// discretisation is a preset's. At the limits the same discretisation comes back, marked
    /// `met: false`.
    pub fn refined(&self, d: &Diagram, model: Option<&Model>) -> Option<Self> {
        let Self::Auto {
            discretisation: disc,
            target,
            ..
        } = *self
        else {
            return None;
        };
        let limits = hb_core::preset::AutoDiscretisation::default();
        let mut sampled = 0.0_f64;
        // The period-1 point whose upper half of the harmonics is largest: where the
        // truncation matters most.
        let (mut tail, mut worst) = (0.0_f64, None);
        for b in &d.branches {
            for p in &b.branch.points {
                let scale = p.point.u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                if let (Some(e), true) = (&p.error, scale > 0.0) {
                    sampled = sampled.max(e.absolute / scale);
                }
                let lay = p.orbit.layout;
                if b.branch.period == 1 && scale > 0.0 {
                    let mut top = 0.0_f64;
                    for dof in 0..lay.ndof {
                        for k in lay.harmonics / 2 + 1..=lay.harmonics {
                            top = top
                                .max(p.point.u[lay.cos(dof, k)].hypot(p.point.u[lay.sin(dof, k)]));
                        }
                    }
                    if top / scale > tail {
                        (tail, worst) = (top / scale, Some(p));
                    }
                }
            }
        }
        // The harmonics, at that point (continuation in Omega only: the model there is known).
        let truncated = match (model, worst) {
            (Some(m), Some(p)) if 2 * disc.harmonics <= limits.max_harmonics => {
                hb_core::preset::AutoDiscretisation::truncation(m, disc, p.omega(), &p.point.u)
                    .map(|(t, _)| t > target)
                    .unwrap_or(false)
            }
            _ => false,
        };
        if sampled <= target && !truncated {
            return None;
        }
        let finer = if truncated {
            hb_core::Discretisation {
                harmonics: 2 * disc.harmonics,
                samples: disc.samples.max(16 * disc.harmonics),
                ..disc
            }
        } else if 2 * disc.samples <= limits.max_samples {
            hb_core::Discretisation {
                harmonics: disc.harmonics,
                samples: 2 * disc.samples,
                ..disc
            }
        } else {
            disc
        };
        Some(Self::Auto {
            discretisation: finer,
            target,
            met: finer != disc,
        })
    }

    /// The same choice with the AFT `aft` (every period).
    pub fn with_aft(self, aft: hb_core::Aft) -> Self {
        match self {
            Self::Preset(d) => Self::Preset(d.with_aft(aft)),
            Self::Auto {
                discretisation,
                target,
                met,
            } => Self::Auto {
                discretisation: discretisation.with_aft(aft),
                target,
                met,
            },
        }
    }

    /// The period-1 discretisation.
    pub fn period1(&self) -> hb_core::Discretisation {
        match *self {
            Self::Preset(d)
            | Self::Auto {
                discretisation: d, ..
            } => d,
        }
    }
    /// The discretisation of period `nu`: `nu H`, `nu N` (embeds period 1 exactly), as published
    /// for the paper preset.
    pub fn period(&self, nu: usize, preset: hb_core::Preset) -> hb_core::Discretisation {
        match (self, preset) {
            (Self::Preset(d), p) => p.discretisation(nu).with_aft(d.aft),
            (
                Self::Auto {
                    discretisation: d, ..
                },
                _,
            ) => hb_core::Discretisation {
                harmonics: nu * d.harmonics,
                samples: nu * d.samples,
                ..*d
            },
        }
    }
}

/// The period-1 discretisation of `model` at `omega` for `preset`: the converged preset uses
/// the bearing's convergence study for models with a ball bearing and chooses from the error
/// estimate for any other model ([`hb_core::preset::AutoDiscretisation`], target 1e-5).
///
/// # Errors
/// When Newton fails at the first discretisation tried (at `omega`).
pub fn discretisation_for(
    model: &Model,
    preset: hb_core::Preset,
    omega: f64,
) -> Result<DiscretisationChoice, HbError> {
    let has_bearing = model
        .elements()
        .iter()
        .any(|e| matches!(e, hb_core::models::Element::BallBearing { .. }));
    if preset == hb_core::Preset::Paper || has_bearing {
        return Ok(DiscretisationChoice::Preset(preset.discretisation(1)));
    }
    let auto = hb_core::preset::AutoDiscretisation::default();
    let c = auto.choose(model, omega, &model.static_guess())?;
    if !c.met {
        log::warn!(
            "discretisation target {:e} not met within H <= {}, N <= {}: truncation {:.2e}, sampling error {:.2e} (H = {}, N = {})",
            auto.target,
            auto.max_harmonics,
            auto.max_samples,
            c.truncation,
            c.estimate.absolute,
            c.discretisation.harmonics,
            c.discretisation.samples
        );
    }
    log::info!(
        "discretisation chosen for this model: H = {}, N = {}",
        c.discretisation.harmonics,
        c.discretisation.samples
    );
    Ok(DiscretisationChoice::Auto {
        discretisation: c.discretisation,
        target: auto.target,
        met: c.met,
    })
}
