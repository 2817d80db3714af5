//! How the discretisation of a diagram is chosen: a preset's values, or, for a model nobody has
//! studied, harmonics and samples chosen from the a-posteriori error estimate and raised where
//! the diagram's branches need more.

use hb_core::models::Model;
use hb_core::HbError;

use crate::branches::{BranchEnd, BranchPoint, Diagram, DiagramBranch};

/// The relative discretisation error estimate of a point: its largest coefficient change under
/// the refinement over its largest coefficient (`None` without an estimate or for the zero
/// orbit).
pub fn relative_error(p: &BranchPoint) -> Option<f64> {
    let scale = p.point.u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    match &p.error {
        Some(e) if scale > 0.0 => Some(e.absolute / scale),
        _ => None,
    }
}

/// Whether point `i` of branch `b` has an error estimate above `target` ([`relative_error`]).
/// The ends of a switched branch at its parent's PD points are not judged: their orbit is the
/// parent's (estimated there), and the balance of the doubled period is singular at them, so
/// one correction of it says nothing (0.2 on the gear pair's bridge, 1e-15 a step inside).
pub fn above_target(b: &DiagramBranch, i: usize, target: f64) -> bool {
    let born = i == 0 && b.parent.is_some();
    let returned = i + 1 == b.branch.points.len() && matches!(b.branch.end, BranchEnd::Returned(_));
    !born
        && !returned
        && b.branch
            .points
            .get(i)
            .and_then(relative_error)
            .is_some_and(|e| e > target)
}

/// What a reader must know about the points of `d` whose error estimate exceeds `target`
/// ([`relative_error`]): per branch how many and where, with the largest; per special point
/// located between two points of which one exceeds it, that its place may be off by more
/// than its bar. Empty when every estimate meets the target.
pub fn above_target_notes(d: &Diagram, target: f64, parameter: &str) -> Vec<String> {
    let mut notes = Vec::new();
    for b in &d.branches {
        let over: Vec<&BranchPoint> = (0..b.branch.points.len())
            .filter(|&i| above_target(b, i, target))
            .map(|i| &b.branch.points[i])
            .collect();
        if over.is_empty() {
            continue;
        }
        let (lo, hi) = over
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p.parameter()), h.max(p.parameter()))
            });
        let worst = over
            .iter()
            .filter_map(|p| relative_error(p))
            .fold(0.0_f64, f64::max);
        notes.push(format!(
            "{}: {} of {} points ({parameter} {lo} .. {hi}) have error estimates above the discretisation target {target:e} (largest {worst:.2e}; marked `above_target`): their orbits and multipliers may be wrong by that much",
            b.id,
            over.len(),
            b.branch.points.len(),
        ));
    }
    for s in &d.specials {
        let Some(b) = d.branches.iter().find(|b| b.id == s.branch) else {
            continue;
        };
        let i = s.special.after;
        let worst = [i, i + 1]
            .iter()
            .filter(|&&j| above_target(b, j, target))
            .filter_map(|&j| relative_error(&b.branch.points[j]))
            .fold(0.0_f64, f64::max);
        if worst > 0.0 {
            notes.push(format!(
                "{}: located between points whose error estimates exceed the discretisation target {target:e} (up to {worst:.2e}): its {parameter} may be off by more than its bar",
                s.id
            ));
        }
    }
    notes
}

/// How the period-1 discretisation of a model was chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DiscretisationChoice {
    /// The preset's values (the published one, or the studied bearing's committed convergence
    /// study).
    Preset(hb_core::Discretisation),
    /// The user's harmonics and samples of period 1 (period `nu` uses `nu` times both, which
    /// embeds period 1 exactly); never refined.
    Given(hb_core::Discretisation),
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
    /// For a chosen discretisation whose error exceeds the target somewhere in the diagram (a
    /// contact that starts part-way): the next one to try, within the limits; `None` when the
    /// target is met everywhere or the discretisation is a preset's. At the limits the same
    /// discretisation comes back, marked `met: false`.
    ///
    /// * Sampling error above the target (the largest of the points' estimates): twice the
    ///   samples, or, for a model with switching functions where it costs less at the target
    ///   ([`hb_core::preset::AutoDiscretisation::prefers_events`]: its nodes counted at the
    ///   period-1 point of the largest sampling error, against the samples the diagram's
    ///   largest one calls for), the event-driven AFT, which has none. With the event-driven
    ///   AFT the points' estimates refine the harmonics, so they are not a sampling error.
    /// * Truncation above the target (the means and first harmonics move by more than the
    ///   target when the harmonics are doubled, at the period-1 point with the largest upper
    ///   half of the harmonics): twice the harmonics; at their limit, the same discretisation
    ///   marked `met: false`.
    ///
    /// Both need the model at the points: `model` is, in a continuation in Omega
    /// (`omega_mode`); in another parameter only the samples are refined. With `keep_aft` (the
    /// user chose the AFT) the samples are refined, never the AFT.
    pub fn refined(
        &self,
        d: &Diagram,
        model: &Model,
        omega_mode: bool,
        keep_aft: bool,
    ) -> Option<Self> {
        let Self::Auto {
            discretisation: disc,
            target,
            ..
        } = *self
        else {
            return None;
        };
        let limits = hb_core::preset::AutoDiscretisation {
            target,
            ..Default::default()
        };
        let exact = disc.aft == hb_core::Aft::Events && hb_core::System::switching_count(model) > 0;
        let model = omega_mode.then_some(model);
        // The period-1 point with the largest sampling error, and the one whose upper half of
        // the harmonics is largest: where the truncation matters most.
        let (mut sampled, mut sampled_p1, mut sampled_at) = (0.0_f64, 0.0_f64, None);
        let (mut tail, mut worst) = (0.0_f64, None);
        let mut exact_p1 = 0.0_f64;
        for b in &d.branches {
            for p in &b.branch.points {
                let scale = p.point.u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                if let (Some(relative), true, 1) = (relative_error(p), exact, b.branch.period) {
                    exact_p1 = exact_p1.max(relative);
                }
                if let (Some(relative), false) = (relative_error(p), exact) {
                    sampled = sampled.max(relative);
                    if b.branch.period == 1 && relative > sampled_p1 {
                        (sampled_p1, sampled_at) = (relative, Some(p));
                    }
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
        // Also at the limit of the harmonics, where it decides whether the target was met.
        let truncation_above = match (model, worst) {
            (Some(m), Some(p)) => {
                hb_core::preset::AutoDiscretisation::truncation(m, disc, p.omega(), &p.point.u)
                    .map(|(t, _)| t > target)
                    .unwrap_or(false)
            }
            _ => false,
        };
        // With the event-driven AFT a period-1 point's estimate is its truncation: the
        // harmonics are raised where it exceeds the target anywhere along the branch.
        let truncation_above = truncation_above || exact_p1 > target;
        if sampled <= target && !truncation_above {
            return None;
        }
        let truncated = truncation_above && 2 * disc.harmonics <= limits.max_harmonics;
        let events = match (model, sampled_at) {
            (Some(m), Some(p))
                if sampled > target && disc.aft == hb_core::Aft::Sampled && !keep_aft =>
            {
                // The nodes counted along the worst period-1 orbit, the samples needed for the
                // worst error of the diagram.
                limits
                    .prefers_events(m, disc, p.omega(), &p.point.u, sampled)
                    .unwrap_or(false)
            }
            _ => false,
        };
        let mut finer = disc;
        if events {
            finer.aft = hb_core::Aft::Events;
        }
        if truncated {
            finer.harmonics *= 2;
            finer.samples = disc.samples.max(16 * disc.harmonics);
        } else if sampled > target && !events && 2 * disc.samples <= limits.max_samples {
            finer.samples *= 2;
        }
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
            Self::Given(d) => Self::Given(d.with_aft(aft)),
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
            | Self::Given(d)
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
                Self::Given(d)
                | Self::Auto {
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
/// the convergence study of the studied bearing (its six-field file or the same model in the
/// general form) for it alone; another model with a ball bearing starts from the study's
/// values as an automatic choice, checked and raised along the diagram
/// ([`DiscretisationChoice::refined`]); any other model's is chosen from the error estimate
/// ([`hb_core::preset::AutoDiscretisation`], target 1e-5).
///
/// # Errors
/// When Newton fails at the first discretisation tried (at `omega`).
pub fn discretisation_for(
    model: &Model,
    preset: hb_core::Preset,
    omega: f64,
) -> Result<DiscretisationChoice, HbError> {
    let means = model.static_guess();
    let from = hb_core::Layout {
        ndof: means.len(),
        harmonics: 0,
    };
    discretisation_from(model, preset, omega, &means, from)
}

/// [`discretisation_for`] with the automatic choice started from the coefficients `start`
/// of layout `from` (an orbit from the time domain, where Newton does not converge from the
/// static estimate).
///
/// # Errors
/// As [`discretisation_for`].
pub fn discretisation_from(
    model: &Model,
    preset: hb_core::Preset,
    omega: f64,
    start: &[f64],
    from: hb_core::Layout,
) -> Result<DiscretisationChoice, HbError> {
    // The preset's convergence study holds for the studied bearing alone; any other model,
    // a ball bearing with other values included, gets the automatic choice.
    // (Its name and default range aside: the six-field file and its general form are one.)
    let physics = |m: &Model| {
        let mut m = m.clone();
        m.name.clear();
        m.omega_range = None;
        m
    };
    let flagship = physics(model)
        == physics(&Model::from_bearing(
            &hb_core::models::BearingParams::default(),
        ));
    if preset == hb_core::Preset::Paper || flagship {
        return Ok(DiscretisationChoice::Preset(preset.discretisation(1)));
    }
    let auto = hb_core::preset::AutoDiscretisation::default();
    let has_bearing = model
        .elements()
        .iter()
        .any(|e| matches!(e, hb_core::models::Element::BallBearing { .. }));
    if has_bearing {
        // Another bearing: the study's discretisation as the first, checked along the
        // diagram's branches and raised where their estimates or the special points' error
        // bars call for it ([`DiscretisationChoice::refined`]).
        return Ok(DiscretisationChoice::Auto {
            discretisation: preset.discretisation(1),
            target: auto.target,
            met: true,
        });
    }
    let c = auto.choose_from(model, omega, start, from)?;
    if !c.met {
        log::warn!(
            "discretisation target {:e} not met within H <= {}, N <= {}: truncation {:.2e}, {} {:.2e} (H = {}, N = {}, {} AFT)",
            auto.target,
            auto.max_harmonics,
            auto.max_samples,
            c.truncation,
            if c.discretisation.aft == hb_core::Aft::Events {
                "estimate with twice the harmonics (every coefficient)"
            } else {
                "sampling error"
            },
            c.estimate.absolute,
            c.discretisation.harmonics,
            c.discretisation.samples,
            c.discretisation.aft.name()
        );
    }
    log::info!(
        "discretisation chosen for this model: H = {}, N = {}, {} AFT",
        c.discretisation.harmonics,
        c.discretisation.samples,
        c.discretisation.aft.name()
    );
    Ok(DiscretisationChoice::Auto {
        discretisation: c.discretisation,
        target: auto.target,
        met: c.met,
    })
}
