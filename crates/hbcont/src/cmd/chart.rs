//! `hbcont chart`: the design chart, fold and period-doubling curves in the (Omega,
//! parameter) plane with their turning points.

use std::path::PathBuf;
use std::time::Instant;

use crate::error::{bail, Result};
use cont::codim2::CurveEnd;
use indicatif::{ProgressBar, ProgressStyle};

use crate::io::{read_model, to_json, Loaded, Staging};
use crate::jobs::chart::{chart, Chart, Request};
use crate::wire::*;

/// Options of `chart`.
#[derive(Debug, clap::Args)]
pub struct ChartArgs {
    /// The model number charted against Omega (a JSON pointer such as `/load` or
    /// `/elements/0/clearance`).
    #[arg(long)]
    pub param: String,
    /// Lower end of the parameter's window.
    #[arg(long, allow_negative_numbers = true)]
    pub param_min: f64,
    /// Upper end of the parameter's window.
    #[arg(long, allow_negative_numbers = true)]
    pub param_max: f64,
    /// Model file (`hbcont.model` or the six-field bearing file).
    #[arg(long = "model", alias = "config", default_value = crate::io::DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// Lower end of the Omega window (default: the model file's `omega.min`, else 480).
    #[arg(long, allow_negative_numbers = true)]
    pub omega_min: Option<f64>,
    /// Upper end of the Omega window (default: the model file's `omega.max`, else 1000).
    #[arg(long, allow_negative_numbers = true)]
    pub omega_max: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "out/chart")]
    pub out: PathBuf,
    /// Discretisation preset: paper or converged.
    #[arg(long, default_value = "converged")]
    pub preset: hb_core::Preset,
    /// Highest period of the diagram whose fold and PD points are followed (1 or 2).
    #[arg(long, default_value_t = 2, value_parser = super::count, allow_negative_numbers = true)]
    pub max_period: usize,
    /// Parameter values at which every curve gets a point located exactly (comma-separated):
    /// the Omega of each instability at those values, in `curves[].at`.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub at: Vec<f64>,
    /// Levels of the parameter at which the stability regions are sampled (one diagram each;
    /// 0: none): where no period-1 orbit is stable, and where no followed orbit is, shaded in
    /// the plot. Every curve also gets a point exactly at each level.
    #[arg(long, default_value_t = 12, value_parser = super::count0, allow_negative_numbers = true)]
    pub regions: usize,
    /// Levels of Omega at which the model is continued in the parameter over its window (one
    /// continuation each; 0: none): every fold, PD and NS point there that no curve meets
    /// starts a curve, which finds islands of instability that no parameter level (of
    /// `--regions`) crosses.
    #[arg(long, default_value_t = 0, value_parser = super::count0, allow_negative_numbers = true)]
    pub omega_levels: usize,
    /// Do not draw the plot.
    #[arg(long)]
    pub no_plots: bool,
}

fn end_label(e: &CurveEnd, param: &str) -> String {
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

/// The chart's document.
///
/// # Errors
/// A non-finite number.
pub fn document(args: &ChartArgs, c: &Chart) -> Result<Vec<u8>> {
    let p_scale = c.curves.first().map_or(1.0, |_| {
        cont::branches::range_scale(args.param_max - args.param_min)
    });
    let doc = ChartJson {
        schema: "hbcont.chart",
        schema_version: 1,
        model: ModelJson {
            name: c.base.loaded.model.name.clone(),
            file: args.config.display().to_string(),
            definition: c.base.loaded.value.clone(),
        },
        parameter: args.param.clone(),
        value: Num(c.value),
        settings: ChartSettingsJson {
            parameter_min: Num(args.param_min),
            parameter_max: Num(args.param_max),
            omega_min: Num(c.base.range.min),
            omega_max: Num(c.base.range.max),
            preset: c.base.preset.name(),
            max_period: args.max_period,
            parameter_tolerance: Num(1e-7 * p_scale),
            regions: args.regions,
            omega_levels: args.omega_levels,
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
                    end_label(&k.ends[0], &args.param),
                    end_label(&k.ends[1], &args.param),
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
                    kind: p.kind.clone(),
                    curve: k.id.clone(),
                    omega: Num(p.omega),
                    parameter: Num(p.parameter),
                    located: p.located,
                    multipliers: complexes(&p.multipliers),
                    switching_instants: p.switching,
                })
            })
            .collect(),
    };
    to_json(&doc)
}

/// Checks the options against the model before any work: the job to run.
///
/// # Errors
/// An option out of range, a pointer that is not a number of the model file.
pub fn request(args: &ChartArgs, loaded: Loaded) -> Result<Request> {
    super::within_dense_path("chart", &loaded.model)?;
    super::check_value("--param-min", args.param_min)?;
    super::check_value("--param-max", args.param_max)?;
    super::check_range(
        ("--param-min", args.param_min),
        ("--param-max", args.param_max),
    )?;
    if !(1..=2).contains(&args.max_period) {
        bail!("invalid --max-period {}: must be 1 or 2", args.max_period);
    }
    let preset = args.preset;
    let (lo, hi) = super::omega_window(&loaded.model, args.omega_min, args.omega_max)?;
    loaded.parameter(&args.param)?;
    if let Some(v) = args
        .at
        .iter()
        .find(|v| !(v.is_finite() && args.param_min <= **v && **v <= args.param_max))
    {
        bail!(
            "invalid --at {v}: must lie in --param-min {} .. --param-max {}",
            args.param_min,
            args.param_max
        );
    }
    Ok(Request {
        loaded,
        preset,
        omega: (lo, hi),
        param: args.param.clone(),
        range: (args.param_min, args.param_max),
        max_period: args.max_period,
        marks: args.at.clone(),
        regions: args.regions,
        omega_levels: args.omega_levels,
    })
}

/// Runs `chart`.
pub fn run(args: &ChartArgs) -> Result<()> {
    let t0 = Instant::now();
    let req = request(args, read_model(&args.config)?)?;
    let mut staging = Staging::claim(&args.out, &req.loaded.inputs)?;
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg:>10} at {prefix}")
            .expect("progress template"),
    );
    let c = chart(req, &mut |id, p, w| {
        bar.set_message(id.to_string());
        bar.set_prefix(format!("{p:.6}, Omega {w:.3}"));
        bar.tick();
    })?;
    bar.finish_and_clear();
    let bytes = document(args, &c)?;
    staging.write(&args.out.join("chart.json"), &bytes)?;
    if !args.no_plots {
        crate::plot::chart_plots(&mut staging, &args.out, &c, &args.param)?;
    }
    staging.commit()?;
    println!(
        "{:<8} {:<5} {:>6} {:>7} {:<12} ends",
        "curve", "kind", "period", "points", "through"
    );
    for k in &c.curves {
        println!(
            "{:<8} {:<5} {:>6} {:>7} {:<12} {} / {}",
            k.id,
            k.kind.label(),
            k.period,
            k.points.len(),
            if k.through.is_empty() {
                format!("(from {})", k.start.0)
            } else {
                k.through.join(",")
            },
            end_label(&k.ends[0], &args.param),
            end_label(&k.ends[1], &args.param)
        );
        for r in &k.resonances {
            let what = if r.order == 0 {
                "fold-flip".to_string()
            } else {
                format!("1:{} resonance", r.order)
            };
            println!(
                "         {what} at {} = {:.9} (Omega {:.6})",
                args.param, r.parameter, r.omega
            );
        }
        for c in &k.corners {
            println!(
                "         corner at {} = {:.9} (Omega {:.6}): its direction turns by {:.1} degrees{}{}",
                args.param,
                c.parameter,
                c.omega,
                c.angle,
                if c.turns { ", back in the parameter" } else { "" },
                match c.switching {
                    Some([a, b]) if a != b =>
                        format!("; switching instants {a} -> {b} along the orbit: a grazing"),
                    Some([a, _]) => format!("; {a} switching instants on both sides"),
                    None => String::new(),
                }
            );
        }
        for t in &k.turning {
            println!(
                "         turns at {} = {:.9} (Omega {:.6}){}",
                args.param,
                t.parameter,
                t.omega,
                if t.located { "" } else { " (not located)" }
            );
        }
    }
    log::info!("chart in {:.2} s", t0.elapsed().as_secs_f64());
    eprintln!(
        "chart in {:.1} s; files in {}",
        t0.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}
