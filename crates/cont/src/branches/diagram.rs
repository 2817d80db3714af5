//! The whole diagram: the period-1 branch and every period-doubled branch switched from it,
//! with ids for the branches and special points.

use hb_core::newton::{NewtonReport, NewtonSettings};
use hb_core::Discretisation;

use super::follower::hidden_period_doublings;
use super::test_functions::{on_circle, outside};
use super::{
    follow, odd_fraction, solve_with_fallback, switch_period_doubling, Branch, BranchEnd,
    BranchPoint, BranchProblem, BranchSettings, SpecialKind, SpecialPoint, Timings,
};
use crate::stability::StabilitySettings;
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
    /// Why switching from here failed (a period-doubling point without its branch).
    pub switch_error: Option<String>,
}

/// Something the diagram lacks, with its reason: a part of the range the period-1 branch does
/// not cover, a branch that failed or stopped early, a failed switch, a return to the parent
/// away from any located PD point.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Problem {
    /// The branch concerned, if any.
    pub branch: Option<String>,
    /// The special point concerned, if any.
    pub special: Option<String>,
    /// The uncovered parameter interval, for a gap of period 1.
    pub gap: Option<(f64, f64)>,
    /// What is missing and why.
    pub reason: String,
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
    /// What is missing, with reasons; empty for a complete diagram.
    pub problems: Vec<Problem>,
    /// What a reader should know that does not make the diagram incomplete: points whose
    /// multipliers missed the acceptance rule (marked on the points).
    pub notes: Vec<String>,
}

impl Diagram {
    /// Whether nothing is missing: period 1 covers the range, every branch ended on its own
    /// (range, return to its parent, closed loop), every PD point of a followed period has its
    /// branch.
    pub fn complete(&self) -> bool {
        self.problems.is_empty()
    }

    /// The parts of `[lo, hi]` no period-1 branch covers.
    pub fn period_one_gaps(&self, lo: f64, hi: f64, tolerance: f64) -> Vec<(f64, f64)> {
        let mut spans: Vec<(f64, f64)> = self
            .branches
            .iter()
            .filter(|b| b.branch.period == 1 && !b.branch.points.is_empty())
            .map(|b| {
                let ps = b.branch.points.iter().map(|p| p.parameter());
                let (a, z) = ps.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), x| {
                    (a.min(x), z.max(x))
                });
                (a, z)
            })
            .collect();
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut gaps = Vec::new();
        let mut covered = lo;
        for (a, z) in spans {
            if a > covered + tolerance {
                gaps.push((covered, a.min(hi)));
            }
            covered = covered.max(z);
        }
        if covered < hi - tolerance {
            gaps.push((covered, hi));
        }
        gaps
    }
}

/// The first index of `b`'s points that lies on `a`: where a second period-1 piece reaches
/// the first. A point within `1e-3` of one of `a`'s chords (in the continuation's scaled
/// coordinates) does; one within a quarter of the chord's length of it, at a parameter inside
/// the chord's, does when `a`'s orbit corrected at its parameter from the chord is that point
/// (within 1e-6): a chord of a long step departs from the curve by more than any fixed
/// tolerance.
fn joins<P: BranchProblem>(
    a: &Branch,
    b: &Branch,
    problem: &P,
    settings: &BranchSettings,
) -> Option<usize> {
    let cont = &settings.cont;
    let scale = |u: &[f64], l: f64| cont.scaled(u, l);
    let wa: Vec<Vec<f64>> = a
        .points
        .iter()
        .map(|p| scale(&p.point.u, p.point.lambda))
        .collect();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut corrector: Option<crate::engine::Continuation<P>> = None;
    b.points.iter().position(|p| {
        let w = scale(&p.point.u, p.point.lambda);
        wa.windows(2).enumerate().any(|(i, s)| {
            let (d, e): (Vec<f64>, Vec<f64>) = (
                s[1].iter().zip(&s[0]).map(|(x, y)| x - y).collect(),
                w.iter().zip(&s[0]).map(|(x, y)| x - y).collect(),
            );
            let dd: f64 = d.iter().map(|x| x * x).sum();
            let t = if dd > 0.0 {
                (d.iter().zip(&e).map(|(x, y)| x * y).sum::<f64>() / dd).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let off: Vec<f64> = e.iter().zip(&d).map(|(x, y)| x - t * y).collect();
            let dist = norm(&off);
            if dist < 1e-3 {
                return true;
            }
            let (pa, pb) = (&a.points[i].point, &a.points[i + 1].point);
            let inside = (p.point.lambda - pa.lambda) * (p.point.lambda - pb.lambda) < 0.0;
            if !(inside && dist <= 0.25 * dd.sqrt()) {
                return false;
            }
            let c = match corrector.as_mut() {
                Some(c) => c,
                None => {
                    let made =
                        crate::engine::Continuation::from_point(problem.clone(), pa.clone(), *cont);
                    match made {
                        Ok(c) => corrector.insert(c),
                        Err(_) => return false,
                    }
                }
            };
            match c.point_at_parameter(pa, pb, p.point.lambda) {
                Ok(q) => {
                    let wq = scale(&q.u, q.lambda);
                    let gap: Vec<f64> = wq.iter().zip(&w).map(|(x, y)| x - y).collect();
                    norm(&gap) <= 1e-6 * (1.0 + norm(&w))
                }
                Err(_) => false,
            }
        })
    })
}

/// Whether two special points are one: of one kind, within ten location tolerances `tol` of
/// each other in the parameter, their orbits within 1e-4 (scaled, relative) of each other.
fn same_special(
    a: &SpecialPoint,
    b: &SpecialPoint,
    cont: &crate::engine::Settings,
    tol: f64,
) -> bool {
    let (wa, wb) = (
        cont.scaled(&a.at.point.u, a.at.point.lambda),
        cont.scaled(&b.at.point.u, b.at.point.lambda),
    );
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    let gap = norm(&mut wa.iter().zip(&wb).map(|(x, y)| x - y));
    a.kind == b.kind
        && (a.parameter - b.parameter).abs() <= 10.0 * tol
        && gap <= 1e-4 * (1.0 + norm(&mut wa.iter().copied()))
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
pub fn diagram<P: BranchProblem>(
    hb1: P,
    u0: &[f64],
    disc: impl Fn(usize) -> Discretisation,
    max_period: usize,
    settings: &BranchSettings,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Diagram, ContError> {
    let (lo, hi) = (settings.cont.lambda_min, settings.cont.lambda_max);
    let mut hbs = vec![hb1.clone()];
    let p1 = follow(hb1.clone(), u0, lo, 1.0, settings, &mut |w| {
        progress("p1", w)
    })?;
    let mut out = Diagram {
        timings: p1.timings,
        branches: vec![],
        specials: vec![],
        problems: vec![],
        notes: vec![],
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
                switch_error: None,
            });
        }
    };
    let reached_top = p1
        .points
        .iter()
        .any(|p| p.parameter() >= hi - settings.parameter_tolerance);
    label(&mut out, "p1", &p1);
    out.branches.push(DiagramBranch {
        id: "p1".into(),
        parent: None,
        branch: p1,
    });
    // A period-1 branch that turns back before the top of the range (a fold whose partner lies
    // outside it, an isola) leaves the rest to another orbit: start again from the top, going
    // down, and stop that piece where it reaches the first.
    if !reached_top {
        let mut top = hb1.clone();
        match solve_with_fallback(&mut top, u0, hi, settings)
            .and_then(|u| follow(top, &u, hi, -1.0, settings, &mut |w| progress("p1-b", w)))
        {
            Ok(mut b) => {
                if let Some(k) = joins(&out.branches[0].branch, &b, &hb1, settings) {
                    let at = b.points[k].point.arclength;
                    b.points.truncate(k + 1);
                    b.specials.retain(|s| s.at.point.arclength <= at);
                    b.end = BranchEnd::Joined(b.points[k].parameter());
                }
                // A special point of the first piece met again is listed once.
                let first = &out.branches[0].branch;
                b.specials.retain(|s| {
                    !first
                        .specials
                        .iter()
                        .any(|f| same_special(f, s, &settings.cont, settings.parameter_tolerance))
                });
                out.timings += b.timings;
                label(&mut out, "p1-b", &b);
                out.branches.push(DiagramBranch {
                    id: "p1-b".into(),
                    parent: None,
                    branch: b,
                });
            }
            Err(e) => log::warn!("no period-1 orbit followed down from {hi}: {e}"),
        }
    }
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
            .find(|h| h.period() == period)
            .expect("parent system")
            .clone();
        let letter = letters.entry(2 * period).or_insert(b'a');
        let id = format!("p{}-{}", 2 * period, *letter as char);
        // The PD points of every branch of the parent's period (one period-1 family may come in
        // two pieces): where the new branch may return.
        let same_period: Vec<String> = out
            .branches
            .iter()
            .filter(|b| b.branch.period == period)
            .map(|b| b.id.clone())
            .collect();
        let parent_pds: Vec<&SpecialPoint> = out
            .specials
            .iter()
            .filter(|s| {
                same_period.contains(&s.branch) && s.special.kind == SpecialKind::PeriodDoubling
            })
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
                    "switching at {} (parameter {}) failed: {e}",
                    sp.id,
                    sp.special.parameter
                );
                out.specials[idx].switch_error = Some(e.to_string());
                out.problems.push(Problem {
                    branch: Some(sp.branch.clone()),
                    special: Some(sp.id.clone()),
                    gap: None,
                    reason: format!(
                        "no period-{} branch from {}: switching failed: {e}",
                        2 * period,
                        sp.id
                    ),
                });
                continue;
            }
        };
        *letters.get_mut(&(2 * period)).expect("letter") += 1;
        if !hbs.iter().any(|h| h.period() == 2 * period) {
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
                        && same_period.contains(&s.branch)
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
                Some((j, d)) if d < 1e-3 * settings.cont.lambda_scale => {
                    out.specials[j].child = Some(id.clone())
                }
                _ => {
                    // A PD point of the parent period the test functions missed (two crossings
                    // within one step): look for it on the segment of a parent-period branch
                    // that holds the orbit the branch returned to.
                    let hidden = hidden_junction(&out, &parent_hb, settings, period, w, &branch);
                    let n_before = out.specials.len();
                    if let Some((bid, k, inside, found)) = hidden {
                        let b = out
                            .branches
                            .iter()
                            .position(|b| b.id == bid)
                            .expect("branch");
                        // The segment's analysed points go into the branch, so that each point
                        // found lies between neighbours whose test functions differ in sign.
                        let shift = inside.len();
                        let parent_branch = &mut out.branches[b].branch;
                        parent_branch.points.splice(k + 1..k + 1, inside);
                        for s in parent_branch.specials.iter_mut().filter(|s| s.after > k) {
                            s.after += shift;
                        }
                        for s in out
                            .specials
                            .iter_mut()
                            .filter(|s| s.branch == bid && s.special.after > k)
                        {
                            s.special.after += shift;
                        }
                        for sp in &found {
                            out.branches[b].branch.specials.push(sp.clone());
                        }
                        let piece = Branch {
                            specials: found,
                            ..out.branches[b].branch.clone()
                        };
                        label(&mut out, &bid, &piece);
                    }
                    let nearest = (n_before..out.specials.len()).min_by(|&x, &y| {
                        (out.specials[x].special.parameter - w)
                            .abs()
                            .total_cmp(&(out.specials[y].special.parameter - w).abs())
                    });
                    match nearest {
                        Some(j) => {
                            log::info!("{id} returned to period {period} at {w}: located the PD point missed there, {}", out.specials[j].id);
                            out.specials[j].child = Some(id.clone());
                        }
                        None => {
                            log::warn!("{id} returned to period {period} at {w} away from any located PD point");
                            out.problems.push(Problem {
                                branch: Some(id.clone()),
                                special: None,
                                gap: None,
                                reason: format!("{id} returned to period {period} at {w}, away from any located PD point of {}", sp.branch),
                            });
                        }
                    }
                }
            }
        }
        label(&mut out, &id, &branch);
        out.timings += branch.timings;
        if let Some(reason) = early_end(&branch.end) {
            out.problems.push(Problem {
                branch: Some(id.clone()),
                special: None,
                gap: None,
                reason: format!("{id} {reason}"),
            });
        }
        out.branches.push(DiagramBranch {
            id,
            parent: Some(sp.id.clone()),
            branch,
        });
    }
    for b in out.branches.iter().filter(|b| b.branch.period == 1) {
        if let Some(reason) = early_end(&b.branch.end) {
            out.problems.push(Problem {
                branch: Some(b.id.clone()),
                special: None,
                gap: None,
                reason: format!("{} {reason}", b.id),
            });
        }
    }
    for b in &out.branches {
        let bad: Vec<f64> = b
            .branch
            .points
            .iter()
            .filter(|p| !p.stability.converged)
            .map(|p| p.stability.accurate_error.unwrap_or(f64::NAN))
            .collect();
        if !bad.is_empty() {
            out.notes.push(format!(
                "{}: {} points with unconverged multipliers (estimated error up to {:.2e} > {:.1e}); no special point is located next to them",
                b.id,
                bad.len(),
                bad.iter().fold(0.0_f64, |m, x| m.max(*x)),
                settings.stability.multiplier_tolerance
            ));
        }
    }
    // A fold of the balance is one of the orbit when a multiplier of its linearisation is +1
    // there (up to the square-root sensitivity of the multiplier at a fold to the
    // discretisation's shift of it); a critical multiplier far from +1 says the balance's
    // fold is not the orbit's.
    for s in &out.specials {
        let mu = s.special.multiplier;
        if s.special.kind == SpecialKind::Fold
            && ((mu - 1.0).norm() > FOLD_MULTIPLIER || mu.im.abs() > 1e-3)
        {
            out.notes.push(format!(
                "{}: its critical multiplier {:.6}{:+.6}i is not within {FOLD_MULTIPLIER} of +1: a fold of the balance that the orbit's linearisation does not confirm (an orbit not resolved by the discretisation, or a non-smooth one); compare with twice the harmonics",
                s.id, mu.re, mu.im
            ));
        }
    }
    for b in &out.branches {
        if let Some(u) = b.branch.unresolved.first() {
            out.notes.push(format!(
                "{}: {} step(s) where a special point may hide, left unresolved by the multipliers' step control, first between parameter = {} and {}: {}",
                b.id,
                b.branch.unresolved.len(),
                u.from,
                u.to,
                u.reason
            ));
        }
    }
    let mut notes = Vec::new();
    for b in &out.branches {
        let (mut missed, mut resolved) = (Vec::new(), Vec::new());
        for i in unexplained_stability_changes(&b.branch) {
            let pts = &b.branch.points;
            let (a, z) = (pts[i].parameter(), pts[i + 1].parameter());
            let mut problem = hb1.with(b.branch.period, b.branch.discretisation)?;
            match within_discretisation_error(&mut problem, &pts[i], &pts[i + 1], settings) {
                Ok(true) => resolved.push((a, z)),
                Ok(false) => missed.push((a, z)),
                Err(e) => {
                    log::warn!("{}: no refined multipliers between {a} and {z}: {e}", b.id);
                    missed.push((a, z));
                }
            }
        }
        if let Some(&(a, z)) = missed.first() {
            notes.push(format!(
                "{}: the number of multipliers outside the unit circle changes between consecutive points with no special point located between them {} time(s), first between parameter = {a} and {z} (two special points within one step, or one the test functions miss)",
                b.id,
                missed.len()
            ));
        }
        if let Some(&(a, z)) = resolved.first() {
            notes.push(format!(
                "{}: the number of multipliers outside the unit circle changes between consecutive points with no special point located between them {} time(s), first between parameter = {a} and {z} (within the discretisation error: one of the two points has its first harmonic uncertain by more than 10 %, or with twice the harmonics and samples as many multipliers outside the circle as the other)",
                b.id,
                resolved.len()
            ));
        }
    }
    out.notes.extend(notes);
    for (a, z) in out.period_one_gaps(lo, hi, settings.parameter_tolerance) {
        out.problems.push(Problem {
            branch: None,
            special: None,
            gap: Some((a, z)),
            reason: format!("no period-1 orbit followed from {a} to {z}"),
        });
    }
    Ok(out)
}

/// How far from +1 a fold's critical multiplier may lie before the fold is noted as
/// unconfirmed by the linearisation.
const FOLD_MULTIPLIER: f64 = 0.05;

/// The relative error estimate of a point's first harmonic above which its orbit is not
/// resolved by the discretisation (nor, then, its stability).
const UNRESOLVED_FIRST_HARMONIC: f64 = 0.1;

/// Whether the change in the number of multipliers outside the unit circle between the
/// consecutive points `a` and `b` of a branch of `problem` lies within the discretisation
/// error: the first harmonic of one of the points is uncertain by more than
/// [`UNRESOLVED_FIRST_HARMONIC`] (its error estimate; next to a junction the switched branch's
/// odd harmonics can be smaller than their error), or, corrected once on twice the harmonics
/// and samples ([`hb_core::newton::refined_fully`]), the multipliers of one of the points have
/// as many outside the circle as the other point's.
fn within_discretisation_error<P: BranchProblem>(
    problem: &mut P,
    a: &BranchPoint,
    b: &BranchPoint,
    settings: &BranchSettings,
) -> Result<bool, ContError> {
    let unresolved = |p: &BranchPoint| {
        p.error
            .is_some_and(|e| e.first_harmonic > UNRESOLVED_FIRST_HARMONIC)
    };
    if unresolved(a) || unresolved(b) {
        return Ok(true);
    }
    let stability = crate::stability::StabilitySettings {
        cross_check: false,
        ..settings.stability
    };
    let mut full = problem.refined_fully(None)?;
    let mut refined_count = |p: &BranchPoint| -> Result<usize, ContError> {
        let s = problem.refined_stability(&mut full, &p.point.u, p.parameter(), &stability)?;
        Ok(outside(&s.multipliers))
    };
    let (na, nb) = (
        outside(&a.stability.multipliers),
        outside(&b.stability.multipliers),
    );
    Ok(refined_count(a)? == nb || refined_count(b)? == na)
}

/// Consecutive points of `branch` (both with converged multipliers) between which the number of
/// multipliers outside the unit circle (by more than 1e-6) changes while no special point was
/// located between them: the index of the first of the two.
fn unexplained_stability_changes(branch: &super::Branch) -> Vec<usize> {
    let outside = |p: &super::BranchPoint| outside(&p.stability.multipliers);
    let on_circle = |p: &super::BranchPoint| on_circle(&p.stability.multipliers);
    branch
        .points
        .windows(2)
        .enumerate()
        .filter(|(i, w)| {
            w[0].stability.converged
                && w[1].stability.converged
                && !on_circle(&w[0])
                && !on_circle(&w[1])
                && outside(&w[0]) != outside(&w[1])
                && !branch.specials.iter().any(|s| s.after == *i)
        })
        .map(|(i, _)| i)
        .collect()
}

/// The hidden PD points on the parent-period branch segment that holds the orbit a switched
/// branch returned to at `w`: the segment bracketing `w` whose interpolated means (every dof)
/// are nearest to those of the switched branch's last point: the branch, the segment's first
/// index, the analysed points inside it and the PD points found. `None` when no segment
/// brackets `w` or none is found there.
fn hidden_junction<P: BranchProblem>(
    out: &Diagram,
    parent: &P,
    settings: &BranchSettings,
    period: usize,
    w: f64,
    child: &Branch,
) -> Option<(String, usize, Vec<BranchPoint>, Vec<SpecialPoint>)> {
    let last = child.points.last()?;
    let ndof = last.orbit.layout.ndof;
    let mut best: Option<(f64, &DiagramBranch, usize)> = None;
    for b in out.branches.iter().filter(|b| b.branch.period == period) {
        for (k, s) in b.branch.points.windows(2).enumerate() {
            let (la, lb) = (s[0].parameter(), s[1].parameter());
            if (la - w) * (lb - w) > 0.0 || la == lb {
                continue;
            }
            let t = (w - la) / (lb - la);
            let d: f64 = (0..ndof)
                .map(|d| {
                    let m = s[0].orbit.mean(d) + t * (s[1].orbit.mean(d) - s[0].orbit.mean(d));
                    (m - last.orbit.mean(d)).powi(2)
                })
                .sum();
            if best.as_ref().is_none_or(|(e, _, _)| d < *e) {
                best = Some((d, b, k));
            }
        }
    }
    let (_, b, k) = best?;
    let pts = &b.branch.points;
    match hidden_period_doublings(parent.clone(), settings, &pts[k], &pts[k + 1], k, 16) {
        Ok((inside, found)) if !found.is_empty() => Some((b.id.clone(), k, inside, found)),
        Ok(_) => None,
        Err(e) => {
            log::warn!("looking for a missed PD point on {} near {w}: {e}", b.id);
            None
        }
    }
}

/// Why a branch ended before it should have, or `None` for an end of its own.
fn early_end(end: &BranchEnd) -> Option<String> {
    match end {
        BranchEnd::Range(_)
        | BranchEnd::Returned(_)
        | BranchEnd::ClosedLoop
        | BranchEnd::Joined(_) => None,
        BranchEnd::MaxSteps => Some("stopped at the step limit".into()),
        BranchEnd::Stopped => Some("stopped before the end of its range".into()),
        BranchEnd::Failed(e) => Some(format!("failed: {e}")),
    }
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
pub fn orbits_at<P: BranchProblem>(
    diagram: &Diagram,
    problem: &mut P,
    lambda: f64,
    stability: &StabilitySettings,
) -> Result<Vec<OrbitOnBranch>, ContError> {
    let period = problem.period();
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
            let lay = problem.layout();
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
            let stable = problem.stability(&u, &orbit, &settings)?.stable();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::branches::{follow, HbProblem};
    use hb_core::models::{Duffing, DuffingParams};
    use hb_core::{newton, Discretisation, HarmonicBalance};

    /// A second piece of one curve joins the first at its first point inside the first's span,
    /// however long the first's steps: the hardening Duffing oscillator followed up from 0.5 to
    /// 0.9 (below its resonance, one orbit per Omega) with steps up to 20, and down from 2.0
    /// through both folds with the default steps.
    #[test]
    fn a_second_piece_joins_the_first_however_long_its_steps() {
        let p = DuffingParams {
            mass: 1.0,
            damping: 0.05,
            stiffness: 1.0,
            cubic: 0.5,
            force: 0.1,
        };
        let hb = HarmonicBalance::new(Duffing::new(p).unwrap(), 1, Discretisation::sampled(5, 32))
            .unwrap();
        let start = |w: f64| {
            let mut hb = hb.clone();
            let mut u = vec![0.0; hb.layout().len()];
            newton::solve(&mut hb, &mut u, w, &Default::default()).unwrap();
            u
        };
        let u0 = start(0.5);
        let mut long = BranchSettings::new(0.5, 0.9).scales_for(&u0, hb.layout());
        long.cont.ds_max = 20.0;
        long.cont.ds = 5.0;
        long.cont.max_angle = 1.0;
        let problem = HbProblem::in_omega(hb.clone());
        let a = follow(problem.clone(), &u0, 0.5, 1.0, &long, &mut |_| {}).unwrap();
        let down = BranchSettings::new(0.5, 2.0).scales_for(&u0, hb.layout());
        let b = follow(problem.clone(), &start(2.0), 2.0, -1.0, &down, &mut |_| {}).unwrap();
        let top = a.points.iter().map(|p| p.parameter()).fold(0.0, f64::max);
        let expected = b.points.iter().position(|p| p.parameter() < top).unwrap();
        assert_eq!(joins(&a, &b, &problem, &long), Some(expected));
    }
}
