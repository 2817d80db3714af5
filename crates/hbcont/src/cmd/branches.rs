//! `hbcont branches`: the period-1 / period-2 branch diagram as JSON files and plots.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{bail, Result};
use hb_core::Preset;
use indicatif::{ProgressBar, ProgressStyle};

use crate::io::{read_model, Staging};
use crate::jobs::branches::{compute, end_label, zones_of, BranchesRequest, Computed};
use crate::wire::diagram_files;

/// Options of `branches`.
#[derive(Debug, Clone, clap::Args)]
pub struct BranchesArgs {
    /// Model file (`hbcont.model` or the six-field bearing file; `--config` is the old name).
    #[arg(long = "model", alias = "config", default_value = crate::io::DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/branches")]
    pub out: PathBuf,
    /// Lower end of the Omega range (default: the model file's `omega.min`, else 480).
    #[arg(long, allow_negative_numbers = true)]
    pub omega_min: Option<f64>,
    /// Upper end of the Omega range (default: the model file's `omega.max`, else 1000).
    #[arg(long, allow_negative_numbers = true)]
    pub omega_max: Option<f64>,
    /// Continue in the model number at this JSON pointer (for example `/elements/0/clearance`
    /// or `/load`) at the fixed `--omega`, instead of continuing in Omega.
    #[arg(long)]
    pub param: Option<String>,
    /// Start of the parameter range (with `--param`).
    #[arg(long, allow_negative_numbers = true)]
    pub param_min: Option<f64>,
    /// End of the parameter range (with `--param`).
    #[arg(long, allow_negative_numbers = true)]
    pub param_max: Option<f64>,
    /// The fixed Omega (with `--param`).
    #[arg(long, allow_negative_numbers = true)]
    pub omega: Option<f64>,
    /// The dof drawn in the plots (default: the first).
    #[arg(long)]
    pub plot_dof: Option<String>,
    /// Discretisation preset: paper or converged.
    #[arg(long, default_value = "converged")]
    pub preset: Preset,
    /// Fourier coefficients of the force: `sampled` (FFT on the preset's samples) or `events`
    /// (quadrature between the contact instants, exact to round-off; see docs/convergence.md);
    /// default: the preset's (`events` for `converged`, `sampled` for `paper`).
    #[arg(long)]
    pub aft: Option<hb_core::Aft>,
    /// Period-1 harmonics instead of the preset's or the automatic choice's (period nu uses nu
    /// times as many; the diagram's discretisation is then `given`, never refined), >= 1.
    #[arg(long, value_parser = super::count, allow_negative_numbers = true)]
    pub harmonics: Option<usize>,
    /// Period-1 samples with `--harmonics` (default: the chosen samples, or 8 H rounded up to a
    /// power of two when more), > 2 * harmonics.
    #[arg(long, value_parser = super::count, allow_negative_numbers = true)]
    pub samples: Option<usize>,
    /// Highest period followed (1, 2, 4, ...; 2 follows the period-2 branches born on period 1).
    #[arg(long, default_value_t = 2, value_parser = super::count, allow_negative_numbers = true)]
    pub max_period: usize,
    /// Also write the multipliers over the cage period (the literature's convention).
    #[arg(long)]
    pub cage_multipliers: bool,
    /// Do not draw the plots.
    #[arg(long)]
    pub no_plots: bool,
    /// In every danger zone (no stable HB orbit), integrate in the time domain at
    /// `--zone-samples` speeds and report their motion and Lyapunov exponent.
    #[arg(long)]
    pub zones: bool,
    /// Time-domain samples per danger zone (with `--zones`; default 3).
    #[arg(long, value_parser = super::count, allow_negative_numbers = true)]
    pub zone_samples: Option<usize>,
    /// Width to which each edge of a chaotic window is bisected (with `--zones`; rad/s;
    /// default 0.5).
    #[arg(long, value_parser = super::positive, allow_negative_numbers = true)]
    pub zone_resolution: Option<f64>,
}

impl BranchesArgs {
    /// The request these options make: the one place the command line's options become a
    /// [`BranchesRequest`].
    pub fn request(&self) -> BranchesRequest {
        BranchesRequest {
            omega_min: self.omega_min,
            omega_max: self.omega_max,
            param: self.param.clone(),
            param_min: self.param_min,
            param_max: self.param_max,
            omega: self.omega,
            plot_dof: self.plot_dof.clone(),
            preset: self.preset,
            aft: self.aft,
            harmonics: self.harmonics,
            samples: self.samples,
            max_period: self.max_period,
            cage_multipliers: self.cage_multipliers,
            zones: self.zones,
            zone_samples: self.zone_samples,
            zone_resolution: self.zone_resolution,
        }
    }
}

/// Runs `branches`.
pub fn run(args: &BranchesArgs) -> Result<()> {
    let t0 = Instant::now();
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg:>12} at {prefix}")
            .expect("progress template"),
    );
    let plan = args.request().plan(read_model(&args.config)?)?;
    let staging = Staging::claim(&args.out, &plan.loaded.inputs)?;
    let computed = compute(plan, &mut |id, w| {
        bar.set_message(id.to_string());
        bar.set_prefix(format!("{w:.3}"));
        bar.tick();
    })?;
    bar.finish_and_clear();
    let t_compute = t0.elapsed();
    let t1 = Instant::now();
    let zones = zones_of(&computed)?;
    write_outputs(&args.out, &computed, &zones, !args.no_plots, staging)?;
    let t = computed.diagram.timings;
    log::info!(
        "time: total {:.3} s = continuation (HB) {:.3} s + waiting for the points' analysis {:.3} s + location {:.3} s + switching {:.3} s + start and rest {:.3} s (alongside the continuation: Floquet {:.3} s, error estimates {:.3} s); writing {:.3} s",
        t_compute.as_secs_f64(),
        t.continuation.as_secs_f64(),
        t.waiting.as_secs_f64(),
        t.location.as_secs_f64(),
        t.switching.as_secs_f64(),
        t_compute.saturating_sub(t.wall()).as_secs_f64(),
        t.floquet.as_secs_f64(),
        t.estimates.as_secs_f64(),
        t1.elapsed().as_secs_f64()
    );
    print_summary(&computed);
    let d = &computed.diagram;
    for p in &d.problems {
        eprintln!("incomplete: {}", p.reason);
    }
    for n in &d.notes {
        eprintln!("note: {n}");
    }
    let gaps: Vec<String> = d
        .problems
        .iter()
        .filter_map(|p| p.gap.map(|(a, b)| format!("{a} to {b}")))
        .collect();
    if !gaps.is_empty() {
        bail!(
            "the period-1 branch does not cover the range: nothing from {} (the files are written, with `complete: false`)",
            gaps.join(", ")
        );
    }
    Ok(())
}

fn print_summary(c: &Computed) {
    let head = match &c.param {
        None => "Omega (rad/s)".to_string(),
        Some(p) => p.clone(),
    };
    println!(
        "{:<8} {:<5} {:<7} {:>16} {:>9} {:>14} {:>14} {:>10}",
        "id", "kind", "branch", head, "+-", "mu re", "mu im", "|mu|"
    );
    for s in &c.diagram.specials {
        let m = s.special.multiplier;
        let error = s
            .special
            .error
            .map_or_else(|| "-".to_string(), |e| format!("{e:.1e}"));
        println!(
            "{:<8} {:<5} {:<7} {:>16.7} {:>9} {:>14.9} {:>14.9} {:>10.7}",
            s.id,
            s.special.kind.label(),
            s.branch,
            s.special.parameter,
            error,
            m.re,
            m.im,
            m.norm()
        );
    }
    for b in &c.diagram.branches {
        let first = b
            .branch
            .points
            .first()
            .map(|p| p.parameter())
            .unwrap_or(f64::NAN);
        let last = b
            .branch
            .points
            .last()
            .map(|p| p.parameter())
            .unwrap_or(f64::NAN);
        println!(
            "branch {:<6} period {} points {:>4} {} {:.4} -> {:.4} ({})",
            b.id,
            b.branch.period,
            b.branch.points.len(),
            c.parameter_name(),
            first,
            last,
            end_label(&b.branch.end, c.parameter_name())
        );
    }
}

/// Writes diagram.json, the branch files and the plots into the claimed output folder and
/// swaps it in as one unit. Everything is serialised before the first file is written, so a
/// non-finite number leaves no file.
///
/// # Errors
/// A non-finite number, a file that cannot be written.
pub fn write_outputs(
    out: &Path,
    c: &Computed,
    zones: &[crate::jobs::zones::Zone],
    plots: bool,
    staging: Staging,
) -> Result<()> {
    // The documents and the plots side by side on both cores.
    let staged = &staging;
    let (written, plotted) = rayon::join(
        || {
            for (name, bytes) in &diagram_files(c, zones)? {
                staged.write(&out.join(name), bytes)?;
            }
            Ok::<(), crate::error::Error>(())
        },
        || {
            if plots {
                crate::plot::diagram_plots(staged, out, c, c.options.plot_dof, zones)
            } else {
                Ok(())
            }
        },
    );
    written.and(plotted)?;
    staging.commit()
}
