//! The design chart: every fold and period-doubling point of the diagram at the model's own
//! value of a parameter, followed as a curve in the (Omega, parameter) plane on its defining
//! system (`cont::codim2`), with the curves' turning points in the parameter.

use anyhow::{bail, Context, Result};
use cont::codim2::{
    trace, trace_floquet, CurveEnd, CurveKind, CurveProblem, FloquetCondition, FloquetCurve,
    FloquetHalf, HalfCurve, Resonance, TurningPoint,
};
use cont::stability::{orbit_stability, StabilitySettings};
use hb_core::{HarmonicBalance, Preset};
use nalgebra::Complex;

use super::branches::{compute, Computed, Range, Request as DiagramRequest};
use super::model::Loaded;

/// What to chart.
#[derive(Debug, Clone)]
pub struct Request {
    /// The model.
    pub loaded: Loaded,
    /// The preset.
    pub preset: Preset,
    /// The Omega window.
    pub omega: (f64, f64),
    /// The parameter's JSON pointer.
    pub param: String,
    /// Its window.
    pub range: (f64, f64),
    /// Highest period of the diagram whose points are followed.
    pub max_period: usize,
    /// Parameter values at which every curve gets a point exactly.
    pub marks: Vec<f64>,
    /// Levels of the parameter at which the stability regions are sampled (0: none).
    pub regions: usize,
}

/// The stability regions at one level of the parameter, from the zones of the diagram there:
/// the Omega intervals where no period-1 orbit is stable, and where no orbit of a followed
/// period (1 or 2) is.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// The parameter's value.
    pub parameter: f64,
    /// The band's height (the distance between levels).
    pub height: f64,
    /// Where no period-1 orbit is stable.
    pub no_stable_period_1: Vec<(f64, f64)>,
    /// Where no followed orbit is stable.
    pub no_stable: Vec<(f64, f64)>,
}

/// A point of a curve with its critical multiplier.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Omega (rad/s).
    pub omega: f64,
    /// The parameter.
    pub parameter: f64,
    /// The multiplier nearest the curve's critical value (`+1` fold, `-1` PD).
    pub multiplier: Complex<f64>,
}

/// One curve.
#[derive(Debug, Clone)]
pub struct Curve {
    /// `fold-c1`, `pd-c2`, ...
    pub id: String,
    /// Its kind.
    pub kind: CurveKind,
    /// The period of its orbits (ball passages).
    pub period: usize,
    /// The special points of the diagram at the model's value that lie on it.
    pub through: Vec<String>,
    /// Its points, by increasing arclength.
    pub points: Vec<Point>,
    /// Its turning points in the parameter.
    pub turning: Vec<TurningPoint>,
    /// Strong resonances on an NS curve; on a fold curve, its fold-flip points (`order` 0:
    /// where a multiplier crosses -1, interpolated between the curve's neighbouring points).
    pub resonances: Vec<Resonance>,
    /// Why each end ended: `[first, last]`.
    pub ends: [CurveEnd; 2],
    /// Omega wherever the curve crosses the model's own value of the parameter.
    pub crossings: Vec<f64>,
    /// Its points exactly at the requested parameter values.
    pub marked: Vec<Point>,
}

impl Curve {
    /// Whether the curve crosses the model's value at `omega` (within `tol`).
    fn passes(&self, omega: f64, tol: f64) -> bool {
        self.crossings.iter().any(|w| (w - omega).abs() <= tol)
    }
}

/// The chart and the diagram it starts from.
pub struct Chart {
    /// The diagram at the model's value.
    pub base: Computed,
    /// The parameter's value in the model.
    pub value: f64,
    /// The curves.
    pub curves: Vec<Curve>,
    /// The special points whose curve could not be followed, with the reason.
    pub problems: Vec<(String, String)>,
    /// The stability regions, level by level.
    pub regions: Vec<Region>,
    /// The parameter's window.
    pub window: (f64, f64),
}

/// The model with `value` at `pointer`.
fn at_value(loaded: &Loaded, pointer: &str, value: f64) -> Result<Loaded> {
    let (_, build) = loaded.parameter(pointer)?;
    let mut v = loaded.value.clone();
    if let Some(slot) = v.pointer_mut(pointer) {
        *slot = serde_json::json!(value);
    }
    Ok(Loaded {
        model: build(value)?,
        value: v,
    })
}

/// Merges touching intervals.
fn merged(mut v: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (a, b) in v {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// The regions at `levels` evenly spread levels of the parameter (band centres), each from
/// the diagram's zones there; a level whose diagram fails is left out with a warning.
fn regions(req: &Request) -> Vec<Region> {
    let (pmin, pmax) = req.range;
    let n = req.regions;
    let height = (pmax - pmin) / n.max(1) as f64;
    let mut out = Vec::new();
    for j in 0..n {
        let p = pmin + (j as f64 + 0.5) * height;
        let run = || -> Result<Region> {
            let loaded = at_value(&req.loaded, &req.param, p)?;
            let c = compute(
                DiagramRequest {
                    loaded,
                    preset: req.preset,
                    range: Range {
                        min: req.omega.0,
                        max: req.omega.1,
                        omega: None,
                    },
                    param: None,
                    max_period: req.max_period,
                },
                &mut |_, _| {},
            )?;
            let zones = super::zones::zones(
                &c.diagram,
                req.omega.0,
                req.omega.1,
                None,
                super::zones::Sampling {
                    samples: 0,
                    resolution: 1.0,
                    settings: super::zones::SAMPLE_SETTINGS,
                },
            )?;
            let p1: Vec<(f64, f64)> = zones
                .iter()
                .filter(|z| !z.stable.iter().any(|s| s.period == 1))
                .map(|z| (z.from, z.to))
                .collect();
            let none: Vec<(f64, f64)> = zones
                .iter()
                .filter(|z| z.stable.is_empty())
                .map(|z| (z.from, z.to))
                .collect();
            Ok(Region {
                parameter: p,
                height,
                no_stable_period_1: merged(p1),
                no_stable: merged(none),
            })
        };
        match run() {
            Ok(r) => out.push(r),
            Err(e) => log::warn!("stability regions at {} = {p}: {e:#}", req.param),
        }
    }
    out
}

fn power_of_ten(e: f64) -> f64 {
    format!("1e{}", e as i32).parse().expect("a power of ten")
}

/// Where a path of `(parameter, Omega)` crosses `p0`, by linear interpolation of Omega.
fn crossings_of(points: &[(f64, f64)], p0: f64) -> Vec<f64> {
    points
        .windows(2)
        .filter(|w| (w[0].0 - p0) * (w[1].0 - p0) <= 0.0 && w[0].0 != w[1].0)
        .map(|w| {
            let t = (p0 - w[0].0) / (w[1].0 - w[0].0);
            w[0].1 + t * (w[1].1 - w[0].1)
        })
        .collect()
}

/// Runs `half` in both directions of the parameter (down, then up); the reason when either
/// fails to start.
fn both_ways<T>(
    mut half: impl FnMut(f64) -> Result<T, cont::ContError>,
    what: impl Fn() -> String,
) -> Result<[T; 2], String> {
    let down = half(-1.0).map_err(|e| format!("{}: {e}", what()))?;
    let up = half(1.0).map_err(|e| format!("{}: {e}", what()))?;
    Ok([down, up])
}

/// A curve's items by arclength from its two halves: the lower half reversed, then the upper
/// one, the shared start once when `shared`.
fn joined<T: Clone>(down: &[T], up: &[T], shared: bool) -> Vec<T> {
    let mut v: Vec<T> = down.iter().rev().cloned().collect();
    v.extend(up.iter().skip(usize::from(shared)).cloned());
    v
}

/// Charts the model.
///
/// # Errors
/// The model's value of the parameter outside its window, an invalid pointer, a failed
/// diagram, or a curve whose start does not converge.
pub fn chart(req: Request, progress: &mut dyn FnMut(&str, f64, f64)) -> Result<Chart> {
    let (value, build) = req.loaded.parameter(&req.param)?;
    let (pmin, pmax) = req.range;
    if !(pmin <= value && value <= pmax) {
        bail!(
            "the model's {} = {value} is outside --param-min {pmin} .. --param-max {pmax}: the chart starts from the diagram at the model's own value",
            req.param
        );
    }
    let base = compute(
        DiagramRequest {
            loaded: req.loaded.clone(),
            preset: req.preset,
            range: Range {
                min: req.omega.0,
                max: req.omega.1,
                omega: None,
            },
            param: None,
            max_period: req.max_period,
        },
        &mut |id, w| progress(id, value, w),
    )?;
    let p_scale = power_of_ten(((pmax - pmin) / 50.0).log10().round());
    let mut settings = base.settings.cont;
    settings.lambda_min = pmin;
    settings.lambda_max = pmax;
    settings.lambda_scale = p_scale;
    settings.max_steps = 500;
    settings.max_corrector_iterations = 20;
    settings.tolerance = 1e-7;
    let stability = StabilitySettings {
        cross_check: false,
        ..base.settings.stability
    };
    let window = (req.omega.0, req.omega.1);
    // Every curve also gets a point exactly at each region level (the regions' edges there).
    let mut marks = req.marks.clone();
    let height = (pmax - pmin) / req.regions.max(1) as f64;
    marks.extend((0..req.regions).map(|j| pmin + (j as f64 + 0.5) * height));
    let mut curves: Vec<Curve> = Vec::new();
    let mut problems = Vec::new();
    for s in &base.diagram.specials {
        let kind = match s.special.kind.label() {
            "fold" => CurveKind::Fold,
            "pd" => CurveKind::PeriodDoubling,
            "ns" => CurveKind::NeimarkSacker,
            _ => continue,
        };
        let b = base
            .diagram
            .branches
            .iter()
            .find(|b| b.id == s.branch)
            .expect("the special point's branch");
        let period = b.branch.period;
        // Already on a curve of the same kind and period (two folds joined at a cusp, a PD
        // point reached from both sides).
        let tol = 1e-4 * (window.1 - window.0);
        if let Some(c) = curves
            .iter_mut()
            .find(|c| c.kind == kind && c.period == period && c.passes(s.special.omega, tol))
        {
            c.through.push(s.id.clone());
            continue;
        }
        let hb = HarmonicBalance::new(base.loaded.model.clone(), period, b.branch.discretisation)?;
        let (u, omega) = (&s.special.at.point.u, s.special.omega);
        let id = format!("{}-c{}", kind.label(), curves.len() + 1);
        if kind != CurveKind::Fold {
            // PD and NS points: the zero set of the Floquet test function branches locates on.
            let condition = if kind == CurveKind::PeriodDoubling {
                FloquetCondition::PeriodDoubling
            } else {
                FloquetCondition::NeimarkSacker
            };
            let traced = both_ways(
                |dir| {
                    let problem = FloquetCurve::new(
                        condition,
                        hb.clone(),
                        build.clone(),
                        value,
                        value.abs().max(pmax - pmin),
                        1e-3 * base.settings.cont.lambda_scale,
                        u,
                        stability,
                    )?;
                    let mut fs = settings;
                    fs.u_scale = base.settings.cont.lambda_scale;
                    fs.tolerance = 1e-9;
                    // Each step is a few Newton solves and Floquet analyses: a bounded budget.
                    fs.max_steps = 200;
                    fs.ds_min = 1e-5;
                    trace_floquet(
                        problem,
                        omega,
                        value,
                        dir,
                        fs,
                        window,
                        1e-7 * p_scale,
                        &marks,
                        &mut |p, w| progress(&id, p, w),
                    )
                },
                || {
                    format!(
                        "the {} curve through {} at Omega = {omega}",
                        kind.label(),
                        s.id
                    )
                },
            );
            let [down, up]: [FloquetHalf; 2] = match traced {
                Ok(h) => h,
                Err(reason) => {
                    log::warn!("{reason}");
                    problems.push((s.id.clone(), reason));
                    continue;
                }
            };
            let conv = |p: &cont::codim2::FloquetPoint| Point {
                omega: p.omega,
                parameter: p.parameter,
                multiplier: p.multiplier,
            };
            let points: Vec<Point> = joined(&down.points, &up.points, true)
                .iter()
                .map(conv)
                .collect();
            let marked: Vec<Point> = joined(&down.marked, &up.marked, false)
                .iter()
                .map(conv)
                .collect();
            let turning = joined(&down.turning, &up.turning, false);
            let resonances = joined(&down.resonances, &up.resonances, false);
            let path: Vec<(f64, f64)> = points.iter().map(|p| (p.parameter, p.omega)).collect();
            curves.push(Curve {
                id,
                kind,
                period,
                through: vec![s.id.clone()],
                points,
                turning,
                resonances,
                ends: [down.end, up.end],
                crossings: crossings_of(&path, value),
                marked,
            });
            continue;
        }
        let traced = both_ways(
            |dir| {
                let problem = CurveProblem::new(
                    kind,
                    hb.clone(),
                    build.clone(),
                    value,
                    value.abs().max(pmax - pmin),
                    u,
                    omega,
                    settings.u_scale,
                    base.settings.cont.lambda_scale,
                )?;
                trace(
                    problem,
                    u,
                    omega,
                    value,
                    dir,
                    settings,
                    window,
                    1e-7 * p_scale,
                    &marks,
                    &mut |p, w| progress(&id, p, w),
                )
            },
            || {
                format!(
                    "the {} curve through {} at Omega = {omega}",
                    kind.label(),
                    s.id
                )
            },
        );
        let [down, up]: [HalfCurve; 2] = match traced {
            Ok(h) => h,
            Err(reason) => {
                log::warn!("{reason}");
                problems.push((s.id.clone(), reason));
                continue;
            }
        };
        let pts = joined(&down.points, &up.points, true);
        let mut hb_at = hb.clone();
        let mut pd_tests: Vec<f64> = Vec::new();
        let mut with_multiplier = |p: &cont::codim2::CurvePoint| -> Result<Point> {
            let m = build(p.parameter)?;
            hb_at.set_system(m);
            let orbit = hb_core::newton::orbit(&hb_at, &p.u, p.omega);
            let st = orbit_stability(hb_at.system(), &orbit, &stability).with_context(|| {
                format!("multipliers on {id} at {} = {}", req.param, p.parameter)
            })?;
            let target = if kind == CurveKind::Fold { 1.0 } else { -1.0 };
            let multiplier = *st
                .multipliers
                .values
                .iter()
                .min_by(|a, b| (*a - target).norm().total_cmp(&(*b - target).norm()))
                .expect("multipliers");
            // det(M + I): changes sign where a real multiplier crosses -1 (a fold-flip point
            // when it happens on a fold curve).
            let pd_test = st
                .multipliers
                .values
                .iter()
                .fold(Complex::new(1.0, 0.0), |acc, m| acc * (m + 1.0))
                .re;
            pd_tests.push(pd_test);
            Ok(Point {
                omega: p.omega,
                parameter: p.parameter,
                multiplier,
            })
        };
        let points = pts
            .iter()
            .map(&mut with_multiplier)
            .collect::<Result<Vec<_>>>()?;
        let marked = joined(&down.marked, &up.marked, false)
            .iter()
            .map(&mut with_multiplier)
            .collect::<Result<Vec<_>>>()?;
        let fold_flips: Vec<Resonance> = (0..points.len().saturating_sub(1))
            .filter(|&i| pd_tests[i] * pd_tests[i + 1] < 0.0)
            .map(|i| {
                let t = pd_tests[i] / (pd_tests[i] - pd_tests[i + 1]);
                let (a, b) = (&points[i], &points[i + 1]);
                Resonance {
                    order: 0,
                    parameter: a.parameter + t * (b.parameter - a.parameter),
                    omega: a.omega + t * (b.omega - a.omega),
                    located: false,
                }
            })
            .collect();
        let turning = joined(&down.turning, &up.turning, false);
        curves.push(Curve {
            id,
            kind,
            period,
            through: vec![s.id.clone()],
            points,
            turning,
            ends: [down.end, up.end],
            crossings: crossings_of(
                &pts.iter()
                    .map(|p| (p.parameter, p.omega))
                    .collect::<Vec<_>>(),
                value,
            ),
            marked,
            resonances: fold_flips,
        });
    }
    let regions = regions(&req);
    Ok(Chart {
        base,
        value,
        curves,
        problems,
        regions,
        window: req.range,
    })
}
