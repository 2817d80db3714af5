//! Tracing a Floquet curve: its points, resonances, the corners where the test function
//! kinks (a grazing), and `trace_floquet`.

use super::*;

/// A strong resonance on an NS curve: the critical pair's angle passes `2 pi / order`
/// (`order` 3 or 4), or the pair becomes real at `+1` (1:1) or `-1` (1:2), which ends the
/// curve.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Resonance {
    /// 1, 2, 3 or 4.
    pub order: u32,
    /// The parameter.
    pub parameter: f64,
    /// Omega there.
    pub omega: f64,
    /// Whether it was located to the tolerance (the ends at 1:1 and 1:2 are the last point
    /// where the pair is complex).
    pub located: bool,
    /// The HB coefficients of the orbit there (empty where the orbit was not computed).
    pub orbit: Vec<f64>,
}

impl Resonance {
    /// A 1:1 or 1:2 resonance where an NS curve ends, at its last point `lp` (not located).
    pub(super) fn at_end(order: u32, lp: &CurvePoint) -> Self {
        Self {
            order,
            parameter: lp.parameter,
            omega: lp.omega,
            located: false,
            orbit: lp.u.clone(),
        }
    }
}

/// A corner of a Floquet curve: a kink of its test function (where a contact appears or
/// vanishes along the orbit, a grazing, the multipliers are not differentiable in Omega and
/// p) at which the continuation's difference derivatives failed and the curve was found again
/// beyond it on a circle round its last point ([`trace_floquet`]).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Corner {
    /// The parameter at the last point before the kink (within a tenth of the Omega
    /// difference step of the kink).
    pub parameter: f64,
    /// Omega there.
    pub omega: f64,
    /// The angle between the curve's directions before and after it (degrees, in the scaled
    /// (Omega, p) plane of the continuation).
    pub angle: f64,
    /// Whether the curve turns back in the parameter there (a turning point at a corner:
    /// beyond it the instability does not exist).
    pub turns: bool,
    /// The relative difference of the test function's one-sided slopes at the last point.
    pub jump: f64,
    /// With the event-driven AFT, the number of switching instants along the orbit before
    /// and after the corner (at the last point of the curve outside the circle round it, and
    /// at the first beyond it, on the circle): different where a contact appears or vanishes
    /// (a grazing).
    pub switching: Option<[usize; 2]>,
    /// The HB coefficients of the orbit at the last point.
    pub orbit: Vec<f64>,
}

/// An NS curve that stops with its pair's angle within this of 0 or pi (rad) ends at a 1:1 or
/// 1:2 resonance.
pub(super) const STRONG_END: f64 = 0.05;

/// Within this of each other's point (`-1` or `+1`), two multipliers are a double one (a
/// 1:2 or 1:1 resonance): a double multiplier's error is about the square root of a simple
/// one's, some 1e-5.
pub const DOUBLE: f64 = 1e-3;

/// Samples of the test function on the circle round a kink.
pub(super) const CIRCLE_SAMPLES: usize = 48;

/// Kinks one half of a Floquet curve steps across before it ends there.
pub(super) const MAX_CORNERS: usize = 4;

/// Where the zero set of `problem`'s test function leaves the circle of scaled radius
/// `radius` round `centre = (Omega, p)`, a point of the curve next to a kink, other than where
/// it came in, at the scaled angle `way_in` (where the traced path crosses the circle):
/// `(Omega, p)` there. `scales` are the continuation's `(u_scale, lambda_scale)`.
///
/// The circle is sampled at [`CIRCLE_SAMPLES`] angles, offset so that the way in lies midway
/// between two; round every sample where `|psi|` dips (below both neighbours, all three of one
/// sign) the extremum is sought by golden section, since two crossings closer than the samples
/// (a thin wedge of the instability's region at a corner) show no sign change between them.
/// The sign change nearest the way in is the way in; exactly one other must remain, which is
/// located on the circle by the Illinois iteration.
///
/// # Errors
/// Why the curve was not found beyond the kink (no way in, or several ways out).
pub(super) fn across_kink<S: System + Clone>(
    problem: &mut FloquetCurve<S>,
    centre: (f64, f64),
    way_in: f64,
    radius: f64,
    scales: (f64, f64),
) -> Result<(f64, f64), String> {
    use std::f64::consts::{PI, TAU};
    let at = |theta: f64| {
        (
            centre.0 + radius * theta.cos() * scales.0,
            centre.1 + radius * theta.sin() * scales.1,
        )
    };
    let mut psi = |theta: f64| {
        let (w, p) = at(theta);
        problem.evaluate(w, p, false).map_or(f64::NAN, |x| x.0)
    };
    let step = TAU / CIRCLE_SAMPLES as f64;
    let start = way_in + 0.5 * step;
    let mut samples: Vec<(f64, f64)> = (0..CIRCLE_SAMPLES)
        .map(|k| {
            let theta = start + k as f64 * step;
            (theta, psi(theta))
        })
        .collect();
    log::debug!(
        "circle of scaled radius {radius:e} round {centre:?}, the way in at {way_in}: psi {:?}",
        samples.iter().map(|x| x.1).collect::<Vec<_>>()
    );
    let m = CIRCLE_SAMPLES;
    let dips: Vec<usize> = (0..m)
        .filter(|&k| {
            let (a, b, c) = (
                samples[(k + m - 1) % m].1,
                samples[k].1,
                samples[(k + 1) % m].1,
            );
            a * b > 0.0 && b * c > 0.0 && b.abs() < a.abs() && b.abs() < c.abs()
        })
        .collect();
    for k in dips {
        // Golden section for the extremum of psi towards zero on the two intervals round it.
        let sign = samples[k].1.signum();
        // The minimum of sign psi is the maximum of its negative (negation is exact), until
        // it crosses zero, turns non-finite or reaches the resolution (checked before every
        // step).
        let bracket = (samples[k].0 - step, samples[k].0 + step);
        let [(x1, f1), (x2, f2)] = crate::roots::golden_max(
            |t| -(sign * psi(t)),
            bracket,
            40,
            |_, lo, hi, f1, f2| {
                !(f1.is_finite() && f2.is_finite())
                    || f1 > 0.0
                    || f2 > 0.0
                    || radius * (hi - lo) < 1e-9
            },
        );
        let found = [(x1, -sign * f1), (x2, -sign * f2)];
        samples.extend(
            found
                .into_iter()
                .filter(|x| x.1.is_finite())
                .map(|(t, v)| (start + (t - start).rem_euclid(TAU), v)),
        );
    }
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = samples.len();
    // Sign changes between consecutive samples round the circle: (lower end, upper end).
    let mut changes: Vec<((f64, f64), (f64, f64))> = (0..n)
        .filter(|&k| samples[k].1 * samples[(k + 1) % n].1 < 0.0)
        .map(|k| {
            let (a, b) = (samples[k], samples[(k + 1) % n]);
            (a, if k + 1 == n { (b.0 + TAU, b.1) } else { b })
        })
        .collect();
    let off = |c: &((f64, f64), (f64, f64))| {
        let mid = 0.5 * (c.0 .0 + c.1 .0) - way_in;
        (mid - TAU * (mid / TAU).round()).abs()
    };
    let nearest = changes
        .iter()
        .enumerate()
        .min_by(|a, b| off(a.1).total_cmp(&off(b.1)))
        .map(|(i, c)| (i, off(c)));
    match nearest {
        Some((i, d)) if d < PI / 4.0 => {
            changes.remove(i);
        }
        _ => {
            return Err(format!(
                "on a circle of scaled radius {radius:.1e} round the last point the test function does not change sign where the curve came in"
            ))
        }
    }
    let [(a, b)] = changes[..] else {
        return Err(format!(
            "on a circle of scaled radius {radius:.1e} round the last point the test function changes sign {} times besides where the curve came in (1 expected)",
            changes.len()
        ));
    };
    let end = |x: (f64, f64)| hb_core::roots::End {
        s: x.0,
        g: x.1,
        at: (),
    };
    let found = hb_core::roots::illinois(
        end(a),
        end(b),
        60,
        |lo, hi| radius * (lo.s - hi.s).abs() < 1e-10,
        |s, _, _| {
            let g = psi(s);
            Ok::<_, ()>(g.is_finite().then_some((g, ())))
        },
    )
    .map_err(|()| "the location on the circle failed".to_string())?;
    let theta = match found {
        hb_core::roots::Located::Exact(e) => e.s,
        hb_core::roots::Located::Bracket { lo, hi } => {
            if lo.g.abs() <= hi.g.abs() {
                lo.s
            } else {
                hi.s
            }
        }
    };
    Ok(at(theta))
}

/// The scaled angle at which the path `points` crosses the circle of scaled radius `radius`
/// round its last point, coming in, with the index of the last point outside the circle;
/// `None` when the whole path lies inside it.
pub(super) fn way_in(
    points: &[CurvePoint],
    radius: f64,
    scales: (f64, f64),
) -> Option<(f64, usize)> {
    let c = points.last()?;
    let off = |q: &CurvePoint| {
        (
            (q.omega - c.omega) / scales.0,
            (q.parameter - c.parameter) / scales.1,
        )
    };
    let mut inner = (0.0_f64, 0.0_f64);
    for (i, q) in points.iter().enumerate().rev().skip(1) {
        let o = off(q);
        let (d, di) = (o.0.hypot(o.1), inner.0.hypot(inner.1));
        if d >= radius {
            let t = (radius - di) / (d - di);
            let x = (inner.0 + t * (o.0 - inner.0), inner.1 + t * (o.1 - inner.1));
            return Some((x.1.atan2(x.0), i));
        }
        inner = o;
    }
    None
}

/// Half the trace of `M` on the critical pair's plane: +1 at a 1:1 resonance, -1 at 1:2.
fn kappa(pair: &[nalgebra::Complex<f64>; 2]) -> f64 {
    0.5 * (pair[0] + pair[1]).re
}

/// The argument of a multiplier.
fn angle(m: &nalgebra::Complex<f64>) -> f64 {
    m.im.atan2(m.re)
}

/// The critical multipliers of a Floquet curve's point (every one has them).
fn critical_of(p: &CurvePoint) -> Critical {
    p.critical
        .expect("a Floquet curve's point has its critical multipliers")
}

impl<S: System + Clone> Traceable for FloquetCurve<S> {
    const MARKS_FIRST: bool = false;

    fn unknowns_at(&self, _u: &[f64], omega: f64) -> Vec<f64> {
        vec![omega]
    }

    fn omega_of(&self, z: &[f64]) -> f64 {
        z[0]
    }

    fn curve_point(c: &mut Continuation<Self>, q: &Point) -> Option<CurvePoint> {
        let (w, p) = (q.u[0], q.lambda);
        let a = c.problem_mut().analysed(w, p, true).ok()?;
        Some(CurvePoint {
            parameter: p,
            omega: w,
            u: a.u,
            tangent_parameter: q.tangent_lambda(),
            critical: Some(Critical {
                multiplier: a.multiplier,
                pair: a.pair,
            }),
        })
    }

    fn turning_orbit(c: &mut Continuation<Self>, at: &Point) -> Vec<f64> {
        c.problem_mut().orbit_at(at.u[0], at.lambda)
    }

    fn started(c: &mut Continuation<Self>, first: &CurvePoint) -> Result<(), ContError> {
        c.problem_mut()
            .anchor_at(first.omega, first.parameter, &first.u)
    }

    /// On an NS curve, a 1:1 or 1:2 resonance: half the pair's trace crosses +1 or -1, and
    /// beyond it the pair is real (a neutral saddle, no NS point). The curve ends there: the
    /// rest of the step is cut at the located point. On a PD curve, a 1:2 resonance: the next
    /// multiplier crosses -1 there too (the pair's product passes 1); the curve goes on.
    fn step_events(
        c: &mut Continuation<Self>,
        half: &mut HalfCurve,
        last: &Point,
        q: &mut Point,
        fp: &mut CurvePoint,
        p_tolerance: f64,
    ) -> StepEvents {
        let prev = critical_of(half.points.last().expect("a point"));
        if c.problem().condition == FloquetCondition::NeimarkSacker {
            let before = kappa(&prev.pair);
            for (order, target) in [(1u32, 1.0), (2, -1.0)] {
                let (ga, gb) = (before - target, kappa(&critical_of(fp).pair) - target);
                if ga * gb >= 0.0 {
                    continue;
                }
                let located = c.locate::<ContError>(last, q, ga, gb, p_tolerance, |c, x| {
                    let a = c.problem_mut().analysed(x.u[0], x.lambda, false)?;
                    Ok(kappa(&a.pair) - target)
                });
                let Some((at, ok, afp)) = located
                    .ok()
                    .and_then(|(at, _, ok)| Self::curve_point(c, &at).map(|f| (at, ok, f)))
                else {
                    break;
                };
                half.resonances.push(Resonance {
                    order,
                    parameter: afp.parameter,
                    omega: afp.omega,
                    located: ok,
                    orbit: afp.u.clone(),
                });
                let strong = CurveEnd::Resonance {
                    order,
                    angle: angle(&critical_of(&afp).multiplier).abs(),
                    located: ok,
                };
                (*q, *fp) = (at, afp);
                return StepEvents::EndAfter(strong);
            }
        } else {
            let g = pair_product_less_one;
            let (ga, gb) = (g(&prev.pair), g(&critical_of(fp).pair));
            if ga * gb < 0.0 {
                let located = c.locate::<ContError>(last, q, ga, gb, p_tolerance, |c, x| {
                    let a = c.problem_mut().analysed(x.u[0], x.lambda, false)?;
                    Ok(g(&a.pair))
                });
                if let Ok((at, _, ok)) = located {
                    let found = c.problem_mut().analysed(at.u[0], at.lambda, false);
                    // Not where the next nearest multiplier merely changed (two others
                    // equally far from -1 on either side of it).
                    if let Some(a) = found
                        .ok()
                        .filter(|a| a.pair.iter().all(|m| (m + 1.0).norm() < DOUBLE))
                    {
                        half.resonances.push(Resonance {
                            order: 2,
                            parameter: at.lambda,
                            omega: at.u[0],
                            located: ok,
                            orbit: a.u,
                        });
                    }
                }
            }
        }
        StepEvents::Continue
    }

    /// On an NS curve, the 1:3 and 1:4 resonances: the pair's angle passes `2 pi / order`.
    fn after_turning(
        c: &mut Continuation<Self>,
        half: &mut HalfCurve,
        last: &Point,
        q: &Point,
        fp: &CurvePoint,
        p_tolerance: f64,
    ) {
        if c.problem().condition != FloquetCondition::NeimarkSacker {
            return;
        }
        let prev = critical_of(half.points.last().expect("a point"));
        for order in [3u32, 4] {
            let target = std::f64::consts::TAU / order as f64;
            let (ga, gb) = (
                angle(&prev.multiplier) - target,
                angle(&critical_of(fp).multiplier) - target,
            );
            if ga * gb < 0.0 {
                let located = c.locate::<ContError>(last, q, ga, gb, p_tolerance, |c, x| {
                    let (_, m) = c.problem_mut().evaluate(x.u[0], x.lambda, false)?;
                    Ok(angle(&m) - target)
                });
                if let Ok((at, _, ok)) = located {
                    let orbit = c.problem_mut().orbit_at(at.u[0], at.lambda);
                    half.resonances.push(Resonance {
                        order,
                        parameter: at.lambda,
                        omega: at.u[0],
                        located: ok,
                        orbit,
                    });
                }
            }
        }
    }

    /// The warm start back on the newest point's orbit (a Newton solve from the last
    /// location's orbit could reach another orbit of the same balance), with its tangents.
    fn accept(c: &mut Continuation<Self>, fp: &CurvePoint) -> Result<(), CurveEnd> {
        c.problem_mut().u.clone_from(&fp.u);
        c.problem_mut()
            .anchor_at(fp.omega, fp.parameter, &fp.u)
            .map_err(|e| CurveEnd::Failed(e.to_string()))
    }

    /// The pair became real: on an NS curve a 1:1 or 1:2 resonance at the last point.
    fn lost(c: &Continuation<Self>, half: &mut HalfCurve) -> CurveEnd {
        if c.problem().condition == FloquetCondition::NeimarkSacker {
            let lp = half.points.last().expect("a point");
            let order = if critical_of(lp).multiplier.re > 0.0 {
                1
            } else {
                2
            };
            half.resonances.push(Resonance::at_end(order, lp));
        }
        CurveEnd::Failed("the critical multiplier left its kind".into())
    }

    /// Where the steps shrank to nothing, whether psi has a kink there; if so, the curve
    /// found again beyond it on a circle round the last point.
    fn recover(
        c: &mut Continuation<Self>,
        half: &mut HalfCurve,
        last: &mut Point,
        e: ContError,
        settings: &engine::Settings,
        progress: &mut dyn FnMut(f64, f64),
    ) -> Result<(), CurveEnd> {
        let lp = half.points.last().expect("a point").clone();
        let kink = matches!(e, ContError::StepTooSmall { .. })
            .then(|| c.problem_mut().kink(lp.omega, lp.parameter))
            .flatten();
        let Some(jump) = kink else {
            return Err(CurveEnd::Failed(e.to_string()));
        };
        let failed = |why: &str| {
            CurveEnd::Failed(format!(
                "{e}: the test function has a kink within a difference step of the last point (its one-sided slopes differ by {:.0} %), so the corrector's differences are no derivative there (with the sampled AFT, a contact transition crossing a sample time; with either AFT, one where a contact appears or vanishes, a grazing); {why}",
                100.0 * jump
            ))
        };
        if half.corners.len() == MAX_CORNERS {
            return Err(failed("the curve was not followed across it"));
        }
        let scales = (settings.u_scale, settings.lambda_scale);
        let radius = c.problem().kink_radius(lp.parameter, scales);
        let Some((way_in, outside)) = way_in(&half.points, radius, scales) else {
            return Err(failed(
                "the curve is shorter than the circle round the kink",
            ));
        };
        let incoming = (-way_in.cos(), -way_in.sin());
        let (w, p) = across_kink(
            c.problem_mut(),
            (lp.omega, lp.parameter),
            way_in,
            radius,
            scales,
        )
        .map_err(|why| failed(&why))?;
        c.problem_mut().fd_scale = 1.0;
        c.problem_mut().last_newton = None;
        c.restart(&[w], p, 1.0)
            .map_err(|e2| failed(&format!("the curve beyond it did not start: {e2}")))?;
        let q = c.current().clone();
        let out = (
            (q.u[0] - lp.omega) / scales.0,
            (q.lambda - lp.parameter) / scales.1,
        );
        c.orient(&[out.0, out.1]);
        let fp =
            Self::curve_point(c, &q).ok_or_else(|| failed("the test function failed beyond it"))?;
        c.problem_mut()
            .anchor_at(fp.omega, fp.parameter, &fp.u)
            .map_err(|e2| failed(&e2.to_string()))?;
        let cos = (incoming.0 * out.0 + incoming.1 * out.1)
            / (incoming.0.hypot(incoming.1) * out.0.hypot(out.1));
        // The contacts on the two sides: at the last point outside the circle (the kink lies
        // within a tenth of its radius from the last point) and beyond.
        let q0 = &half.points[outside];
        let before = c
            .problem_mut()
            .switching_instants(q0.omega, q0.parameter, &q0.u);
        let after = c
            .problem_mut()
            .switching_instants(fp.omega, fp.parameter, &fp.u);
        let corner = Corner {
            parameter: lp.parameter,
            omega: lp.omega,
            angle: cos.clamp(-1.0, 1.0).acos().to_degrees(),
            turns: incoming.1 * out.1 < 0.0,
            jump,
            switching: before.zip(after).map(|(a, b)| [a, b]),
            orbit: lp.u.clone(),
        };
        log::info!(
            "Floquet curve: across a kink at p = {}, Omega = {} (the direction turns by {:.1} degrees), on at p = {}, Omega = {}",
            corner.parameter,
            corner.omega,
            corner.angle,
            fp.parameter,
            fp.omega
        );
        // A turning point located within the circle comes from differences that straddle
        // the kink; the corner is the curve's turn there.
        let near = |t: &TurningPoint| {
            ((t.omega - lp.omega) / scales.0).hypot((t.parameter - lp.parameter) / scales.1)
                <= radius
        };
        half.turning.retain(|t| !near(t));
        if corner.turns {
            half.turning.push(TurningPoint {
                parameter: corner.parameter,
                omega: corner.omega,
                located: false,
                orbit: corner.orbit.clone(),
            });
        }
        half.corners.push(corner);
        progress(fp.parameter, fp.omega);
        half.points.push(fp);
        *last = c.current().clone();
        Ok(())
    }

    /// An NS curve that stops with its pair next to +1 or -1 ends at a 1:1 or 1:2 resonance:
    /// there the pair becomes real (at +1 on a fold curve of the orbits, where the multipliers
    /// change like a square root and the steps shrink to nothing).
    fn finish(c: &Continuation<Self>, half: &mut HalfCurve, end: CurveEnd) -> CurveEnd {
        let ns = c.problem().condition == FloquetCondition::NeimarkSacker;
        match end {
            CurveEnd::Failed(_) | CurveEnd::MaxSteps if ns => {
                let lp = half.points.last().expect("a point");
                let a = angle(&critical_of(lp).multiplier).abs();
                let order = if a < STRONG_END {
                    Some(1)
                } else if std::f64::consts::PI - a < STRONG_END {
                    Some(2)
                } else {
                    half.resonances
                        .last()
                        .filter(|r| r.order <= 2 && r.parameter == lp.parameter)
                        .map(|r| r.order)
                };
                match order {
                    Some(order) => {
                        if !half
                            .resonances
                            .iter()
                            .any(|r| r.order == order && r.parameter == lp.parameter)
                        {
                            let r = Resonance::at_end(order, lp);
                            half.resonances.push(r);
                        }
                        CurveEnd::Resonance {
                            order,
                            angle: a,
                            located: false,
                        }
                    }
                    None => end,
                }
            }
            e => e,
        }
    }
}
