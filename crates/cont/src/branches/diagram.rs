//! The whole diagram: the period-1 branch and every period-doubled branch switched from it,
//! with ids for the branches and special points.

use hb_core::newton::{NewtonReport, NewtonSettings};
use hb_core::{Discretisation, System};

use super::{
    follow, odd_fraction, switch_period_doubling, Branch, BranchEnd, BranchSettings, HbProblem,
    SpecialKind, SpecialPoint, Timings,
};
use crate::stability::{orbit_stability, StabilitySettings};
use crate::ContError;

/// A branch of the diagram with its id and origin.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DiagramBranch {
    /// Id: `p1`, `p2-a`, `p2-b`, `p4-a`, ...
    pub id: String,
    /// Id of the special point it was switched from.
    pub parent: Option<String>,
    /// The branch.
    pub branch: Branch,
}

/// A special point of the diagram with its id.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DiagramSpecial {
    /// Id: `pd-1`, `fold-1`, ...
    pub id: String,
    /// Branch id.
    pub branch: String,
    /// The point.
    pub special: SpecialPoint,
    /// The branch switched onto from here, or that arrived here.
    pub child: Option<String>,
}

/// The whole branch diagram.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Diagram {
    /// Where the time went, summed over the branches.
    pub timings: Timings,
    /// Branches, in the order computed.
    pub branches: Vec<DiagramBranch>,
    /// Special points, in the order found.
    pub specials: Vec<DiagramSpecial>,
}

/// Computes the period-1 branch from the solution `u0` at `omega_min` (of `hb1`) up to
/// `omega_max`, then every period-`2 nu` branch born at a period-doubling point of a
/// period-`nu` branch, for `2 nu <= max_period`. A branch that returns to a PD point of its
/// parent ends there and that point is not switched from again.
///
/// `progress` receives the branch id and the `Omega` of every new point.
///
/// # Errors
/// When the period-1 branch cannot start. Failures later end the affected branch (kept, with
/// [`BranchEnd::Failed`]).
pub fn diagram<S: System + Clone>(
    hb1: HbProblem<S>,
    u0: &[f64],
    disc: impl Fn(usize) -> Discretisation,
    max_period: usize,
    settings: &BranchSettings,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Diagram, ContError> {
    let omega0 = settings.cont.lambda_min;
    let mut hbs = vec![hb1.clone()];
    let p1 = follow(hb1, u0, omega0, 1.0, settings, &mut |w| progress("p1", w))?;
    let mut out = Diagram {
        timings: p1.timings,
        branches: vec![],
        specials: vec![],
    };
    let mut counters: std::collections::BTreeMap<&'static str, usize> = Default::default();
    let mut letters: std::collections::BTreeMap<usize, u8> = Default::default();
    let mut label = |out: &mut Diagram, branch_id: &str, b: &Branch| {
        for sp in &b.specials {
            let n = counters.entry(sp.kind.label()).or_insert(0);
            *n += 1;
            out.specials.push(DiagramSpecial {
                id: format!("{}-{}", sp.kind.label(), n),
                branch: branch_id.to_string(),
                special: sp.clone(),
                child: None,
            });
        }
    };
    label(&mut out, "p1", &p1);
    out.branches.push(DiagramBranch {
        id: "p1".into(),
        parent: None,
        branch: p1,
    });
    let mut next = 0;
    while next < out.specials.len() {
        let idx = next;
        next += 1;
        let sp = out.specials[idx].clone();
        if sp.special.kind != SpecialKind::PeriodDoubling || sp.child.is_some() {
            continue;
        }
        let bi = out
            .branches
            .iter()
            .position(|b| b.id == sp.branch)
            .expect("branch of a special point");
        let period = out.branches[bi].branch.period;
        if 2 * period > max_period {
            continue;
        }
        let parent_hb = hbs
            .iter()
            .find(|h| h.hb.period() == period)
            .expect("parent system")
            .clone();
        let letter = letters.entry(2 * period).or_insert(b'a');
        let id = format!("p{}-{}", 2 * period, *letter as char);
        *letter += 1;
        let parent_pds: Vec<&SpecialPoint> = out
            .specials
            .iter()
            .filter(|s| s.branch == sp.branch && s.special.kind == SpecialKind::PeriodDoubling)
            .map(|s| &s.special)
            .collect();
        let branch = match switch_period_doubling(
            &parent_hb,
            &sp.special,
            &parent_pds,
            disc(2 * period),
            settings,
            &mut |w| progress(&id, w),
        ) {
            Ok(b) => b,
            Err(e) => {
                log::warn!(
                    "switching at {} (Omega = {}) failed: {e}",
                    sp.id,
                    sp.special.parameter
                );
                continue;
            }
        };
        if !hbs.iter().any(|h| h.hb.period() == 2 * period) {
            hbs.push(parent_hb.with(2 * period, disc(2 * period))?);
        }
        out.specials[idx].child = Some(id.clone());
        if let BranchEnd::Returned(w) = branch.end {
            // The parent's PD point nearest to the return, not yet used.
            let target = out
                .specials
                .iter()
                .enumerate()
                .filter(|(j, s)| {
                    *j != idx
                        && s.branch == sp.branch
                        && s.special.kind == SpecialKind::PeriodDoubling
                        && s.child.is_none()
                })
                .min_by(|a, b| {
                    (a.1.special.parameter - w)
                        .abs()
                        .total_cmp(&(b.1.special.parameter - w).abs())
                })
                .map(|(j, s)| (j, (s.special.parameter - w).abs()));
            match target {
                Some((j, d)) if d < 1e-3 * settings.cont.lambda_scale => out.specials[j].child = Some(id.clone()),
                _ => log::warn!("{id} returned to period {period} at Omega = {w} away from any located PD point"),
            }
        }
        label(&mut out, &id, &branch);
        out.timings += branch.timings;
        out.branches.push(DiagramBranch {
            id,
            parent: Some(sp.id.clone()),
            branch,
        });
    }
    Ok(out)
}

/// An orbit at one parameter value, taken from a branch of a diagram.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct OrbitOnBranch {
    /// Id of the branch it lies on.
    pub branch: String,
    /// The solution corrected at the parameter value (for period > 1 in the reported phase
    /// copy, `xc_1 <= 0` of the odd harmonics).
    pub u: Vec<f64>,
    /// Newton's report of the correction.
    pub report: NewtonReport,
    /// Whether it is stable (the accurate multipliers, without the Hsu cross-check).
    pub stable: bool,
}

/// Every distinct orbit of `problem`'s period at the parameter value `lambda` on the diagram's
/// branches of that period, in the diagram's order: each pair of neighbouring branch points that
/// brackets `lambda` gives a start (linear interpolation), corrected by Newton at `lambda`.
/// A period-`nu > 1` correction that falls back onto a doubled orbit of lower period (odd part
/// below 1e-8) is dropped, and so is a repeat of an orbit already found (every coefficient
/// within 1e-9 of the largest). This is how `solve --period 2` finds period-2 orbits: next to
/// the doubled period-1 orbit Newton converges back onto it, while the branches switched at the
/// PD points pass through every period-2 orbit connected to period 1.
///
/// # Errors
/// A stability error of a corrected orbit (a failed correction only drops its start).
pub fn orbits_at<S: System + Clone>(
    diagram: &Diagram,
    problem: &mut HbProblem<S>,
    lambda: f64,
    stability: &StabilitySettings,
) -> Result<Vec<OrbitOnBranch>, ContError> {
    let period = problem.hb.period();
    let settings = StabilitySettings {
        cross_check: false,
        ..*stability
    };
    let mut found: Vec<OrbitOnBranch> = Vec::new();
    for b in diagram
        .branches
        .iter()
        .filter(|b| b.branch.period == period)
    {
        for w in b.branch.points.windows(2) {
            let (la, lb) = (w[0].parameter(), w[1].parameter());
            if (la - lambda) * (lb - lambda) > 0.0 || la == lb {
                continue;
            }
            let t = (lambda - la) / (lb - la);
            let mut u: Vec<f64> = w[0]
                .point
                .u
                .iter()
                .zip(&w[1].point.u)
                .map(|(a, b)| a + t * (b - a))
                .collect();
            let Ok(report) = problem.solve(&mut u, lambda, &NewtonSettings::default()) else {
                continue;
            };
            let lay = problem.hb.layout();
            if period > 1 {
                if odd_fraction(&u, lay) < 1e-8 {
                    continue;
                }
                hb_core::orbit::flip_odd_if_positive(lay, &mut u);
            }
            let size = u.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            let repeat = found.iter().any(|f| {
                f.u.iter()
                    .zip(&u)
                    .all(|(a, b)| (a - b).abs() <= 1e-9 * size)
            });
            if repeat {
                continue;
            }
            let orbit = problem.orbit(&u, lambda)?;
            let stable = orbit_stability(problem.hb.system(), &orbit, &settings)?.stable();
            found.push(OrbitOnBranch {
                branch: b.id.clone(),
                u,
                report,
                stable,
            });
        }
    }
    Ok(found)
}
