//! `hbcont chart`: the design chart, fold and period-doubling curves in the (Omega,
//! parameter) plane with their turning points.

use std::path::PathBuf;
use std::time::Instant;

use crate::error::Result;
use indicatif::{ProgressBar, ProgressStyle};

use crate::io::{read_model, Staging};
use crate::jobs::chart::{chart, ChartRequest};
use crate::wire::{chart_document, curve_end_label};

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

impl ChartArgs {
    /// The request these options make.
    pub fn request(&self) -> ChartRequest {
        ChartRequest {
            param: self.param.clone(),
            param_min: self.param_min,
            param_max: self.param_max,
            omega_min: self.omega_min,
            omega_max: self.omega_max,
            preset: self.preset,
            max_period: self.max_period,
            at: self.at.clone(),
            regions: self.regions,
            omega_levels: self.omega_levels,
        }
    }
}

/// Runs `chart`.
pub fn run(args: &ChartArgs) -> Result<()> {
    let t0 = Instant::now();
    let plan = args.request().plan(read_model(&args.config)?)?;
    let mut staging = Staging::claim(&args.out, &plan.loaded.inputs)?;
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg:>10} at {prefix}")
            .expect("progress template"),
    );
    let c = chart(plan, &mut |id, p, w| {
        bar.set_message(id.to_string());
        bar.set_prefix(format!("{p:.6}, Omega {w:.3}"));
        bar.tick();
    })?;
    bar.finish_and_clear();
    let bytes = chart_document(&c)?;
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
            curve_end_label(&k.ends[0], &args.param),
            curve_end_label(&k.ends[1], &args.param)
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
