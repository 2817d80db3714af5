//! The design chart: every fold and period-doubling point of the diagram at the model's own
//! value of a parameter, followed as a curve in the (Omega, parameter) plane on its defining
//! system (`cont::codim2`), with the curves' turning points in the parameter.

use crate::error::{bail, Context, Result};
use cont::branches::SpecialKind;
use cont::codim2::{
    nearest_two, trace, Corner, CurveEnd, CurveKind, CurveProblem, FloquetCondition, FloquetCurve,
    HalfCurve, Resonance, TurningPoint, DOUBLE,
};
use cont::stability::{orbit_stability, StabilitySettings};
use floquet::Multipliers;
use hb_core::{HarmonicBalance, Preset};
use nalgebra::Complex;
use rayon::prelude::*;

use super::branches::{compute, Computed, Plan as DiagramRequest, Range};
use super::checks::{check_range, check_value, omega_window, within_dense_path};
use super::model::Loaded;

/// What `chart` computes: every fold and period-doubling point of the diagram at the
/// model's value of `param`, followed as a curve in the (Omega, parameter) plane over
/// `param_min .. param_max`. [`ChartRequest::new`] has the command line's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartRequest {
    /// The model number charted against Omega (a JSON pointer).
    pub param: String,
    /// Lower end of the parameter's window.
    pub param_min: f64,
    /// Upper end of the parameter's window.
    pub param_max: f64,
    /// Lower end of the Omega window (default: the model file's `omega.min`, else 480).
    pub omega_min: Option<f64>,
    /// Upper end of the Omega window (default: the model file's `omega.max`, else 1000).
    pub omega_max: Option<f64>,
    /// Discretisation preset.
    pub preset: Preset,
    /// Highest period of the diagram whose fold and PD points are followed (1 or 2).
    pub max_period: usize,
    /// Parameter values at which every curve gets a point located exactly.
    pub at: Vec<f64>,
    /// Levels of the parameter at which the stability regions are sampled (0: none).
    pub regions: usize,
    /// Levels of Omega at which the model is continued in the parameter (0: none).
    pub omega_levels: usize,
}

impl ChartRequest {
    /// The chart of `param` over `min .. max`, with the command line's defaults otherwise.
    pub fn new(param: &str, min: f64, max: f64) -> Self {
        Self {
            param: param.to_string(),
            param_min: min,
            param_max: max,
            omega_min: None,
            omega_max: None,
            preset: Preset::Converged,
            max_period: 2,
            at: Vec::new(),
            regions: 12,
            omega_levels: 0,
        }
    }

    /// The Omega window.
    #[must_use]
    pub fn omega_range(mut self, min: f64, max: f64) -> Self {
        (self.omega_min, self.omega_max) = (Some(min), Some(max));
        self
    }

    /// The parameter values where every curve gets a point exactly.
    #[must_use]
    pub fn at(mut self, values: &[f64]) -> Self {
        self.at = values.to_vec();
        self
    }

    /// The levels of the stability regions (0: none).
    #[must_use]
    pub fn regions(mut self, levels: usize) -> Self {
        self.regions = levels;
        self
    }

    /// Checks the request against the model `loaded` before any work: the job to run.
    ///
    /// # Errors
    /// An option out of range, a pointer that is not a number of the model file.
    pub fn plan(&self, loaded: Loaded) -> Result<Plan> {
        within_dense_path("chart", &loaded.model)?;
        check_value("--param-min", self.param_min)?;
        check_value("--param-max", self.param_max)?;
        check_range(
            ("--param-min", self.param_min),
            ("--param-max", self.param_max),
        )?;
        if !(1..=2).contains(&self.max_period) {
            bail!("invalid --max-period {}: must be 1 or 2", self.max_period);
        }
        let (lo, hi) = omega_window(&loaded.model, self.omega_min, self.omega_max)?;
        loaded.parameter(&self.param)?;
        if let Some(v) = self
            .at
            .iter()
            .find(|v| !(v.is_finite() && self.param_min <= **v && **v <= self.param_max))
        {
            bail!(
                "invalid --at {v}: must lie in --param-min {} .. --param-max {}",
                self.param_min,
                self.param_max
            );
        }
        Ok(Plan {
            loaded,
            preset: self.preset,
            omega: (lo, hi),
            param: self.param.clone(),
            range: (self.param_min, self.param_max),
            max_period: self.max_period,
            marks: self.at.clone(),
            regions: self.regions,
            omega_levels: self.omega_levels,
        })
    }
}

/// The checked job of a [`ChartRequest`] on its model.
#[derive(Debug, Clone)]
pub struct Plan {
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
    /// Levels of Omega at which a continuation in the parameter seeds the curves of
    /// instabilities that no parameter level meets (0: none).
    pub omega_levels: usize,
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
    /// Where it was started, `(parameter, Omega)`: a special point of the diagram at the
    /// model's value, or, for an instability absent there, of a region level's diagram.
    pub start: (f64, f64),
    /// Its points, by increasing arclength.
    pub points: Vec<Point>,
    /// Its turning points in the parameter.
    pub turning: Vec<TurningPoint>,
    /// Strong resonances on an NS curve; on a fold curve, its fold-flip points (`order` 0:
    /// where a multiplier crosses -1, located where `det(M + I)` changes sign).
    pub resonances: Vec<Resonance>,
    /// Why each end ended: `[first, last]`.
    pub ends: [CurveEnd; 2],
    /// The kinks of a Floquet curve's test function it was followed across.
    pub corners: Vec<Corner>,
    /// Its codimension-2 points (turning points, resonances, fold-flips, corners) with
    /// their critical multipliers.
    pub codim2: Vec<Codim2>,
    /// Omega wherever the curve crosses the model's own value of the parameter.
    pub crossings: Vec<f64>,
    /// Its points exactly at the requested parameter values.
    pub marked: Vec<Point>,
}

/// The kind of a codimension-2 point of a curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codim2Kind {
    /// A turning point in the parameter.
    Turning,
    /// A fold-flip: a multiplier at -1 on a fold curve.
    FoldFlip,
    /// A strong resonance `1:order` (1 to 4).
    Resonance(u32),
    /// A degenerate period doubling, where the orbits' odd harmonics vanish.
    DegeneratePd,
    /// A kink of a Floquet curve's test function (a grazing).
    Corner,
}

impl Codim2Kind {
    /// Its name in `chart.json`: `turning`, `fold-flip`, `resonance-1:k`, `degenerate-pd`,
    /// `corner`.
    pub fn label(self) -> String {
        match self {
            Self::Turning => "turning".into(),
            Self::FoldFlip => "fold-flip".into(),
            Self::Resonance(k) => format!("resonance-1:{k}"),
            Self::DegeneratePd => "degenerate-pd".into(),
            Self::Corner => "corner".into(),
        }
    }
}

/// A codimension-2 point of a curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Codim2 {
    /// Its kind.
    pub kind: Codim2Kind,
    /// Omega (rad/s).
    pub omega: f64,
    /// The parameter.
    pub parameter: f64,
    /// Whether its location met the tolerance.
    pub located: bool,
    /// The critical multipliers of the orbit there: nearest `+1` on a fold curve, nearest
    /// `-1` on a PD curve, the complex pair nearest the unit circle on an NS curve; at a
    /// fold-flip both the one nearest `+1` and the one nearest `-1`. Empty where the orbit
    /// was not computed.
    pub multipliers: Vec<Complex<f64>>,
    /// At a corner, with the event-driven AFT: the switching instants along the orbit before
    /// and after it.
    pub switching: Option<[usize; 2]>,
}

/// The critical multipliers of `m` at a codimension-2 point of kind `what` on a curve of
/// `kind` ([`Codim2::multipliers`]), as `branches` picks them at its special points.
/// The tests of a fold curve's point: `det(M + I)` (fold-flips), the product of the two
/// multipliers nearest +1 less 1 (1:1 resonances), and those two.
#[derive(Debug, Clone, Copy)]
struct FoldTests {
    flip: f64,
    double: f64,
    pair: [Complex<f64>; 2],
}

fn critical(m: &Multipliers, kind: CurveKind, what: Codim2Kind) -> Vec<Complex<f64>> {
    let of = |k: SpecialKind| cont::branches::critical(k, m);
    // The two multipliers nearest `target` (a double one at a 1:1 or 1:2 resonance).
    let double = |target: f64| nearest_two(&m.values, target).map_or_else(Vec::new, Vec::from);
    match what {
        Codim2Kind::FoldFlip => {
            return vec![of(SpecialKind::Fold), of(SpecialKind::PeriodDoubling)]
        }
        Codim2Kind::Resonance(1) => return double(1.0),
        Codim2Kind::Resonance(2) => return double(-1.0),
        _ => {}
    }
    match kind {
        CurveKind::Fold => vec![of(SpecialKind::Fold)],
        CurveKind::PeriodDoubling => vec![of(SpecialKind::PeriodDoubling)],
        CurveKind::NeimarkSacker if m.values.iter().any(|v| v.im > 0.0) => {
            let pair = of(SpecialKind::NeimarkSacker);
            vec![pair, pair.conj()]
        }
        CurveKind::NeimarkSacker => Vec::new(),
    }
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
    /// The parameter's JSON pointer.
    pub param: String,
    /// Highest period of the diagram whose points were followed.
    pub max_period: usize,
    /// The levels asked for: of the parameter (stability regions) and of Omega (seeds).
    pub levels: (usize, usize),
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
        label: loaded.label.clone(),
        value: v,
        inputs: loaded.inputs.clone(),
        notes: loaded.notes.clone(),
    })
}

/// The diagram of `loaded` over the chart's Omega window, up to its period.
fn diagram(req: &Plan, loaded: Loaded, progress: &mut dyn FnMut(&str, f64)) -> Result<Computed> {
    compute(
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
            aft: None,
            large_refinements: 0,
            cage_multipliers: false,
            zones: None,
            plot_dof: 0,
            given: None,
        },
        progress,
    )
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
/// the diagram's zones there, with that diagram; a level whose diagram fails is left out with
/// a warning.
fn regions(req: &Plan) -> Vec<(Region, Computed)> {
    let (pmin, pmax) = req.range;
    let height = (pmax - pmin) / req.regions.max(1) as f64;
    let levels: Vec<Option<(Region, Computed)>> = level_centres(pmin, pmax, req.regions)
        .into_par_iter()
        .map(|p| {
            let run = || -> Result<(Region, Computed)> {
                let loaded = at_value(&req.loaded, &req.param, p)?;
                let c = diagram(req, loaded, &mut |_, _| {})?;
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
                let region = Region {
                    parameter: p,
                    height,
                    no_stable_period_1: merged(p1),
                    no_stable: merged(none),
                };
                Ok((region, c))
            };
            run()
                .map_err(|e| log::warn!("stability regions at {} = {p}: {e:#}", req.param))
                .ok()
        })
        .collect();
    levels.into_iter().flatten().collect()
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

/// Runs `half` in both directions of the parameter (down and up, in parallel); the reason
/// when either fails to start.
fn both_ways<T: Send>(
    half: impl Fn(f64) -> Result<T, cont::ContError> + Sync,
    what: impl Fn() -> String,
) -> Result<[T; 2], String> {
    let (down, up) = rayon::join(|| half(-1.0), || half(1.0));
    let down = down.map_err(|e| format!("{}: {e}", what()))?;
    let up = up.map_err(|e| format!("{}: {e}", what()))?;
    Ok([down, up])
}

/// A curve's items by arclength from its two halves: the lower half reversed, then the upper
/// one, the shared start once when `shared`.
fn joined<T: Clone>(down: &[T], up: &[T], shared: bool) -> Vec<T> {
    let mut v: Vec<T> = down.iter().rev().cloned().collect();
    v.extend(up.iter().skip(usize::from(shared)).cloned());
    v
}

/// A progress report from any thread: the curve's id (or the diagram's branch), the
/// parameter and Omega.
type Report<'a> = &'a (dyn Fn(&str, f64, f64) + Sync);

/// Charts the model. The two halves of every curve and the stability regions' levels run in
/// parallel; `progress` is called on the calling thread.
///
/// # Errors
/// The model's value of the parameter outside its window, an invalid pointer, a failed
/// diagram, or a curve whose start does not converge.
pub fn chart(req: Plan, progress: &mut dyn FnMut(&str, f64, f64)) -> Result<Chart> {
    let (tx, rx) = std::sync::mpsc::channel::<(String, f64, f64)>();
    std::thread::scope(|scope| {
        let worker = scope.spawn(move || {
            let tx = std::sync::Mutex::new(tx);
            let report = |id: &str, p: f64, w: f64| {
                if let Ok(tx) = tx.lock() {
                    // The receiver outlives the work; a send cannot fail before it ends.
                    let _ = tx.send((id.to_string(), p, w));
                }
            };
            charted(req, &report)
        });
        for (id, p, w) in rx {
            progress(&id, p, w);
        }
        worker
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

mod tracer;
use tracer::*;

/// [`chart`] on the worker thread, reporting through `report`.
fn charted(req: Plan, report: Report<'_>) -> Result<Chart> {
    let (value, build) = req.loaded.parameter(&req.param)?;
    let (pmin, pmax) = req.range;
    if !(pmin <= value && value <= pmax) {
        bail!(
            "the model's {} = {value} is outside --param-min {pmin} .. --param-max {pmax}: the chart starts from the diagram at the model's own value",
            req.param
        );
    }
    // The regions' diagrams are independent of the curves: they run alongside.
    let (base_and_curves, regions) = rayon::join(
        || -> Result<_> {
            let base = diagram(&req, req.loaded.clone(), &mut |id, w| report(id, value, w))?;
            let tracer = tracer(&req, &base, value, build.clone(), report);
            let (curves, problems) = curves(&tracer, &base)?;
            Ok((base, curves, problems))
        },
        || rayon::join(|| regions(&req), || omega_levels(&req)),
    );
    let (regions, across) = regions;
    let (base, mut curves, mut problems) = base_and_curves?;
    let (regions, levels): (Vec<Region>, Vec<(f64, Computed)>) = regions
        .into_iter()
        .map(|(r, c)| {
            let p = r.parameter;
            (r, (p, c))
        })
        .unzip();
    let tracer = tracer(&req, &base, value, build, report);
    seeded(&tracer, &levels, &mut curves, &mut problems)?;
    seeded_across(&tracer, &across, &mut curves, &mut problems)?;
    one_to_one_on_folds(&mut curves, (tracer.omega_scale, tracer.p_scale));
    Ok(Chart {
        base,
        value,
        curves,
        problems,
        regions,
        window: req.range,
        param: req.param.clone(),
        max_period: req.max_period,
        levels: (req.regions, req.omega_levels),
    })
}

/// What the curves of a chart of `base` (the diagram at the model's `value`) share.
fn tracer<'a>(
    req: &'a Plan,
    base: &Computed,
    value: f64,
    build: cont::branches::Rebuild<hb_core::models::Model>,
    report: Report<'a>,
) -> Tracer<'a> {
    let (pmin, pmax) = req.range;
    let p_scale = cont::branches::range_scale(pmax - pmin);
    let mut settings = base.settings.cont;
    settings.lambda_min = pmin;
    settings.lambda_max = pmax;
    settings.lambda_scale = p_scale;
    settings.max_steps = 500;
    settings.max_corrector_iterations = 20;
    settings.tolerance = 1e-7;
    // Every curve also gets a point exactly at each region level (the regions' edges there).
    let mut marks = req.marks.clone();
    marks.extend(level_centres(pmin, pmax, req.regions));
    Tracer {
        req,
        build,
        value,
        settings,
        omega_scale: base.settings.cont.lambda_scale,
        stability: StabilitySettings {
            cross_check: false,
            ..base.settings.stability
        },
        window: req.omega,
        p_scale,
        marks,
        report,
    }
}

/// The diagrams of the continuation in the parameter over its window at `omega_levels`
/// evenly spread levels of Omega (band centres), each with its Omega; a level whose diagram
/// fails is left out with a warning.
fn omega_levels(req: &Plan) -> Vec<(f64, Computed)> {
    let levels: Vec<Option<(f64, Computed)>> =
        level_centres(req.omega.0, req.omega.1, req.omega_levels)
            .into_par_iter()
            .map(|w| {
                compute(
                    DiagramRequest {
                        loaded: req.loaded.clone(),
                        preset: req.preset,
                        range: Range {
                            min: req.range.0,
                            max: req.range.1,
                            omega: Some(w),
                        },
                        param: Some(req.param.clone()),
                        max_period: req.max_period,
                        aft: None,
                        large_refinements: 0,
                        cage_multipliers: false,
                        zones: None,
                        plot_dof: 0,
                        given: None,
                    },
                    &mut |_, _| {},
                )
                .map(|c| (w, c))
                .map_err(|e| log::warn!("the continuation in {} at Omega = {w}: {e:#}", req.param))
                .ok()
            })
            .collect();
    levels.into_iter().flatten().collect()
}

/// The curves of instabilities that no parameter level meets (an island of instability
/// between two levels): every fold, PD and NS point of an Omega level's continuation in the
/// parameter (`across`, in the order of Omega) that no curve of its kind and period crosses
/// there (within a ten-thousandth of the parameter's window between the Omega of two
/// adjacent points) starts a curve at its parameter value; the later points join it as in
/// [`seeded`].
fn seeded_across(
    tracer: &Tracer,
    across: &[(f64, Computed)],
    curves: &mut Vec<Curve>,
    problems: &mut Vec<(String, String)>,
) -> Result<()> {
    let (pmin, pmax) = tracer.req.range;
    let tol = 1e-4 * (pmax - pmin);
    for (w, level) in across {
        let w = *w;
        let crosses = |c: &Curve, p: f64| {
            c.points.windows(2).any(|s| {
                let (a, b) = (&s[0], &s[1]);
                (a.omega - w) * (b.omega - w) <= 0.0
                    && p >= a.parameter.min(b.parameter) - tol
                    && p <= a.parameter.max(b.parameter) + tol
            })
        };
        for ((kind, period), members) in special_groups(level) {
            for i in members {
                let s = &level.diagram.specials[i];
                let p = s.special.parameter;
                if curves
                    .iter()
                    .any(|c| (c.kind, c.period) == (kind, period) && crosses(c, p))
                {
                    continue;
                }
                let label = format!("{} at Omega = {w}", s.id);
                let at = Tracer {
                    value: p,
                    ..tracer.clone()
                };
                for (_, outcome) in at.group(level, kind, period, &[i])? {
                    match outcome {
                        Traced::New(c) => {
                            log::info!(
                                "{label} ({} = {p}), met by no curve: a new curve",
                                tracer.req.param
                            );
                            curves.push(adopted(*c, tracer.value, curves.len()));
                        }
                        Traced::On(_) => {}
                        Traced::Failed(reason) => problems.push((label.clone(), reason)),
                    }
                }
            }
        }
    }
    Ok(())
}

/// An NS curve ends at a 1:1 resonance where its steps stop short of it (it touches the fold
/// curve there, where its orbits fold), not located; the fold curve of the same period locates
/// the point, where a second multiplier crosses +1. Each such end within a hundredth of the
/// chart's scales `(Omega, p)` of a located 1:1 point on a fold curve takes that point (and
/// its multipliers), `located`.
fn one_to_one_on_folds(curves: &mut [Curve], scales: (f64, f64)) {
    let on_folds: Vec<(usize, Codim2)> = curves
        .iter()
        .filter(|c| c.kind == CurveKind::Fold)
        .flat_map(|c| {
            c.codim2
                .iter()
                .filter(|x| x.kind == Codim2Kind::Resonance(1) && x.located)
                .map(move |x| (c.period, x.clone()))
        })
        .collect();
    for c in curves
        .iter_mut()
        .filter(|c| c.kind == CurveKind::NeimarkSacker)
    {
        let period = c.period;
        for x in c
            .codim2
            .iter_mut()
            .filter(|x| x.kind == Codim2Kind::Resonance(1) && !x.located)
        {
            let near = on_folds.iter().find(|(q, f)| {
                *q == period
                    && ((f.omega - x.omega) / scales.0).abs() < 1e-2
                    && ((f.parameter - x.parameter) / scales.1).abs() < 1e-2
            });
            if let Some((_, f)) = near {
                log::info!(
                    "the 1:1 end of {} at Omega = {}, p = {}: located on a fold curve at Omega = {}, p = {}",
                    c.id,
                    x.omega,
                    x.parameter,
                    f.omega,
                    f.parameter
                );
                for r in c.resonances.iter_mut().filter(|r| {
                    r.order == 1 && !r.located && r.omega == x.omega && r.parameter == x.parameter
                }) {
                    (r.omega, r.parameter, r.located) = (f.omega, f.parameter, true);
                }
                *x = f.clone();
            }
        }
    }
}

/// A curve seeded away from the model's value `value` as the chart's curve number `n + 1`:
/// through none of the model's diagram's points, with its crossings of `value`.
fn adopted(mut c: Curve, value: f64, n: usize) -> Curve {
    c.id = format!("{}-c{}", c.kind.label(), n + 1);
    c.through.clear();
    let path: Vec<(f64, f64)> = c.points.iter().map(|q| (q.parameter, q.omega)).collect();
    c.crossings = crossings_of(&path, value);
    c
}

/// `n` levels evenly spread over `lo..hi`: the centres of its `n` equal bands.
fn level_centres(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let width = (hi - lo) / n.max(1) as f64;
    (0..n).map(|j| lo + (j as f64 + 0.5) * width).collect()
}

/// The special points of `d` by (kind, period), each group in the diagram's order.
fn special_groups(d: &Computed) -> Vec<((CurveKind, usize), Vec<usize>)> {
    let mut groups: Vec<((CurveKind, usize), Vec<usize>)> = Vec::new();
    for (i, s) in d.diagram.specials.iter().enumerate() {
        let kind = match s.special.kind.label() {
            "fold" => CurveKind::Fold,
            "pd" => CurveKind::PeriodDoubling,
            "ns" => CurveKind::NeimarkSacker,
            _ => continue,
        };
        let period = d
            .diagram
            .branches
            .iter()
            .find(|b| b.id == s.branch)
            .expect("the special point's branch")
            .branch
            .period;
        match groups.iter_mut().find(|(key, _)| *key == (kind, period)) {
            Some((_, members)) => members.push(i),
            None => groups.push(((kind, period), vec![i])),
        }
    }
    groups
}

/// The curves of the instabilities absent at the model's value: every fold, PD and NS point
/// of a region level's diagram (`levels`, in the order of the parameter) that no curve of its
/// kind and period crosses at that level (within the tolerance that joins a diagram's points
/// to one curve) starts a curve there; a curve started at one level takes the points of the
/// later levels it crosses. Their `through` is empty, their crossings are those at the
/// model's value; a curve that does not start is a problem named by its point and level.
fn seeded(
    tracer: &Tracer,
    levels: &[(f64, Computed)],
    curves: &mut Vec<Curve>,
    problems: &mut Vec<(String, String)>,
) -> Result<()> {
    let tol = 1e-4 * (tracer.window.1 - tracer.window.0);
    for (p, level) in levels {
        let p = *p;
        let at = Tracer {
            value: p,
            ..tracer.clone()
        };
        // A curve crosses the level at `w`: at its point located exactly there (`marks`), or,
        // where that location failed, within the Omega span of the step that brackets it.
        let crosses = |c: &Curve, w: f64| {
            let at_level = |q: &Point| (q.parameter - p).abs() <= 1e-9 * p.abs().max(1.0);
            if c.marked.iter().any(at_level) {
                return c
                    .marked
                    .iter()
                    .any(|q| at_level(q) && (q.omega - w).abs() <= tol);
            }
            c.points.windows(2).any(|s| {
                let (a, b) = (&s[0], &s[1]);
                (a.parameter - p) * (b.parameter - p) <= 0.0
                    && w >= a.omega.min(b.omega) - tol
                    && w <= a.omega.max(b.omega) + tol
            })
        };
        let fresh: Vec<((CurveKind, usize), Vec<usize>)> = special_groups(level)
            .into_iter()
            .map(|(key, members)| {
                let members: Vec<usize> = members
                    .into_iter()
                    .filter(|&i| {
                        let w = level.diagram.specials[i].special.omega;
                        !curves
                            .iter()
                            .any(|c| (c.kind, c.period) == key && crosses(c, w))
                    })
                    .collect();
                (key, members)
            })
            .filter(|(_, members)| !members.is_empty())
            .collect();
        let traced: Vec<Vec<(usize, Traced)>> = fresh
            .par_iter()
            .map(|&((kind, period), ref members)| at.group(level, kind, period, members))
            .collect::<Result<_>>()?;
        let mut outcomes: Vec<(usize, Traced)> = traced.into_iter().flatten().collect();
        outcomes.sort_by_key(|o| o.0);
        for (i, outcome) in outcomes {
            let label = format!(
                "{} at {} = {p}",
                level.diagram.specials[i].id, tracer.req.param
            );
            match outcome {
                Traced::New(c) => {
                    log::info!("{label}, absent at the model's value: a new curve");
                    curves.push(adopted(*c, tracer.value, curves.len()));
                }
                Traced::On(_) => {}
                Traced::Failed(reason) => problems.push((label, reason)),
            }
        }
    }
    Ok(())
}

/// The curves through every special point of `base`, with the special points whose curve did
/// not start and why.
fn curves(tracer: &Tracer, base: &Computed) -> Result<Curves> {
    // The special points by (kind, period), each group in the diagram's order: a point on a
    // curve of its group already traced joins that curve (two folds joined at a cusp, a PD
    // point reached from both sides). Groups are independent and run in parallel.
    let groups = special_groups(base);
    let traced: Vec<Vec<(usize, Traced)>> = groups
        .par_iter()
        .map(|&((kind, period), ref members)| tracer.group(base, kind, period, members))
        .collect::<Result<_>>()?;
    // Ids in the diagram's order of the points.
    let mut outcomes: Vec<(usize, usize, Traced)> = traced
        .into_iter()
        .enumerate()
        .flat_map(|(g, v)| v.into_iter().map(move |(i, t)| (i, g, t)))
        .collect();
    outcomes.sort_by_key(|o| o.0);
    let mut curves: Vec<Curve> = Vec::new();
    let mut problems = Vec::new();
    // (group, index within the group) -> index in `curves`.
    let mut placed: Vec<((usize, usize), usize)> = Vec::new();
    let mut counts = vec![0usize; groups.len()];
    for (i, g, outcome) in outcomes {
        let special = &base.diagram.specials[i].id;
        match outcome {
            Traced::New(c) => {
                let mut c = *c;
                c.id = format!("{}-c{}", c.kind.label(), curves.len() + 1);
                placed.push(((g, counts[g]), curves.len()));
                counts[g] += 1;
                curves.push(c);
            }
            Traced::On(k) => {
                let at = placed
                    .iter()
                    .find(|(key, _)| *key == (g, k))
                    .expect("a curve traced before")
                    .1;
                curves[at].through.push(special.clone());
            }
            Traced::Failed(reason) => problems.push((special.clone(), reason)),
        }
    }
    Ok((curves, problems))
}
