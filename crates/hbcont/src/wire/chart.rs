//! The design chart's document (`chart.json`).

use cont::codim2::CurveEnd;

use super::*;
use crate::error::Result;
use crate::jobs::chart::Chart;

/// A readable end of a curve, naming the parameter `param`.
pub fn curve_end_label(e: &CurveEnd, param: &str) -> String {
    match e {
        CurveEnd::LeftWindow { omega } => format!("left the Omega window at {omega}"),
        CurveEnd::ParameterBound { parameter } => format!("reached {param} = {parameter}"),
        CurveEnd::Closed => "closed".into(),
        CurveEnd::MaxSteps => "step limit".into(),
        CurveEnd::Resonance {
            order,
            located: true,
            ..
        } => format!("a 1:{order} resonance (beyond it the pair is real: a neutral saddle)"),
        CurveEnd::Resonance { order, angle, .. } => format!(
            "a 1:{order} resonance (the pair's angle {angle:.4} rad at the last point, where the steps stopped)"
        ),
        CurveEnd::PeriodHalved { located } => format!(
            "a degenerate period doubling{} (the orbits' odd harmonics vanish: they become orbits of half the period, whose PD changes from super- to subcritical there)",
            if *located { "" } else { " (not located)" }
        ),
        CurveEnd::Failed(m) => format!("failed: {m}"),
    }
}

fn point_json(p: &crate::jobs::chart::Point) -> CurvePointJson {
    CurvePointJson {
        omega: Num(p.omega),
        parameter: Num(p.parameter),
        multiplier: complexes(&[p.multiplier])[0],
        angle: (p.multiplier.im.abs() > 1e-6)
            .then(|| Num(p.multiplier.im.atan2(p.multiplier.re).abs())),
    }
}

/// The chart's document (`chart.json`), serialised.
///
/// # Errors
/// A non-finite number.
pub fn chart_document(c: &Chart) -> Result<Vec<u8>> {
    to_json(&chart_json(c))
}

/// The chart's document (`chart.json`).
pub fn chart_json(c: &Chart) -> ChartJson {
    let p_scale = c.curves.first().map_or(1.0, |_| {
        cont::branches::range_scale(c.window.1 - c.window.0)
    });
    ChartJson {
        schema: "hbcont.chart",
        schema_version: 1,
        model: ModelJson {
            name: c.base.loaded.model.name.clone(),
            file: c.base.loaded.label.clone(),
            definition: c.base.loaded.value.clone(),
        },
        parameter: c.param.clone(),
        value: Num(c.value),
        settings: ChartSettingsJson {
            parameter_min: Num(c.window.0),
            parameter_max: Num(c.window.1),
            omega_min: Num(c.base.range.min),
            omega_max: Num(c.base.range.max),
            preset: c.base.preset.name(),
            max_period: c.max_period,
            parameter_tolerance: Num(1e-7 * p_scale),
            regions: c.levels.0,
            omega_levels: c.levels.1,
        },
        curves: c
            .curves
            .iter()
            .map(|k| CurveJson {
                id: k.id.clone(),
                kind: k.kind.label(),
                period: k.period,
                through: k.through.clone(),
                start: CurveStartJson {
                    parameter: Num(k.start.0),
                    omega: Num(k.start.1),
                },
                points: k.points.iter().map(point_json).collect(),
                ends: [
                    curve_end_label(&k.ends[0], &c.param),
                    curve_end_label(&k.ends[1], &c.param),
                ],
                at: k.marked.iter().map(point_json).collect(),
            })
            .collect(),
        regions: c
            .regions
            .iter()
            .map(|r| RegionJson {
                parameter: Num(r.parameter),
                height: Num(r.height),
                no_stable_period_1: r
                    .no_stable_period_1
                    .iter()
                    .map(|i| [Num(i.0), Num(i.1)])
                    .collect(),
                no_stable: r.no_stable.iter().map(|i| [Num(i.0), Num(i.1)]).collect(),
            })
            .collect(),
        codim2: c
            .curves
            .iter()
            .flat_map(|k| {
                k.codim2.iter().map(|p| Codim2Json {
                    kind: p.kind.label(),
                    curve: k.id.clone(),
                    omega: Num(p.omega),
                    parameter: Num(p.parameter),
                    located: p.located,
                    multipliers: complexes(&p.multipliers),
                    switching_instants: p.switching,
                })
            })
            .collect(),
    }
}
