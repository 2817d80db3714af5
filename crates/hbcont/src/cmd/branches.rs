//! `hbcont branches`: the period-1 / period-2 branch diagram as JSON files and plots.

use std::path::PathBuf;
use std::time::Instant;

use crate::error::{bail, Context, Result};
use cont::discretisation::DiscretisationChoice;
use hb_core::models::Model;
use hb_core::Preset;
use indicatif::{ProgressBar, ProgressStyle};

use crate::io::{read_model, to_json, Staging};
use crate::jobs::branches::{compute, Request};
pub use crate::jobs::branches::{end_label, Computed, Range};
use crate::wire::*;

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
    /// The defaults of the command line for the model file `config`.
    pub fn defaults(config: PathBuf) -> Self {
        Self {
            config,
            out: "out/branches".into(),
            omega_min: None,
            omega_max: None,
            param: None,
            param_min: None,
            param_max: None,
            omega: None,
            plot_dof: None,
            preset: Preset::Converged,
            aft: None,
            max_period: 2,
            cage_multipliers: false,
            no_plots: false,
            zones: false,
            zone_samples: None,
            zone_resolution: None,
        }
    }
}

/// The range of the run from the options and the model file.
fn range(args: &BranchesArgs, model: &Model) -> Result<Range> {
    let Some(ptr) = &args.param else {
        let given: Vec<&str> = [
            ("--param-min", args.param_min.is_some()),
            ("--param-max", args.param_max.is_some()),
            ("--omega", args.omega.is_some()),
        ]
        .iter()
        .filter_map(|&(n, g)| g.then_some(n))
        .collect();
        if !given.is_empty() {
            bail!(
                "{} given without --param: they belong to a continuation in a model number \
                 (--param POINTER --param-min A --param-max B --omega W); a continuation in \
                 Omega takes --omega-min and --omega-max (one orbit at one speed: `solve --omega`)",
                given.join(", ")
            );
        }
        let (lo, hi) = super::omega_window(model, args.omega_min, args.omega_max)?;
        return Ok(Range {
            min: lo,
            max: hi,
            omega: None,
        });
    };
    if args.omega_min.is_some() || args.omega_max.is_some() {
        bail!(
            "--omega-min and --omega-max set the range of a continuation in Omega; with \
             --param {ptr}, Omega is fixed by --omega"
        );
    }
    if args.zones {
        bail!(
            "--zones maps a continuation in Omega (the time-domain samples are taken at speeds); \
             it cannot be combined with --param {ptr}"
        );
    }
    let (Some(a), Some(b), Some(w)) = (args.param_min, args.param_max, args.omega) else {
        bail!("--param needs --param-min, --param-max and --omega");
    };
    super::check_value("--param-min", a)?;
    super::check_value("--param-max", b)?;
    super::check_omega("--omega", w)?;
    super::check_range(("--param-min", a), ("--param-max", b))?;
    Ok(Range {
        min: a,
        max: b,
        omega: Some(w),
    })
}

/// Checks the options before any work.
fn validate(args: &BranchesArgs) -> Result<Preset> {
    if !args.zones && (args.zone_samples.is_some() || args.zone_resolution.is_some()) {
        bail!("--zone-samples and --zone-resolution set the time-domain samples of --zones: give --zones too, or neither");
    }
    if !(args.max_period >= 1 && args.max_period.is_power_of_two() && args.max_period <= 16) {
        bail!(
            "invalid --max-period {}: must be 1, 2, 4, 8 or 16",
            args.max_period
        );
    }
    Ok(args.preset)
}

/// Reads the model, checks the options and computes the diagram; also returns the index of
/// the dof drawn in the plots.
///
/// # Errors
/// Invalid options, an unreadable model file, a failed start.
pub fn computed(
    args: &BranchesArgs,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<(Computed, usize)> {
    let (req, plot_dof) = request(args, read_model(&args.config)?)?;
    Ok((compute(req, progress)?, plot_dof))
}

/// What `branches` computes for `args` on the model `loaded`, without the output folder.
pub struct Outputs {
    /// The diagram and its settings.
    pub computed: Computed,
    /// The map of zones.
    pub zones: Vec<crate::jobs::zones::Zone>,
    /// The JSON files as the command writes them (path under `args.out`, bytes).
    pub files: Vec<(PathBuf, Vec<u8>)>,
}

/// Computes the diagram, its zones and its JSON files for `args` on the model `loaded`
/// (read by the caller from `args.config` or given in memory), reporting progress as
/// `(branch id, parameter)`. Nothing is written.
///
/// # Errors
/// Invalid options, a failed start or time-domain sample.
pub fn outputs(
    args: &BranchesArgs,
    loaded: crate::io::Loaded,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Outputs> {
    let (req, _) = request(args, loaded)?;
    let computed = compute(req, progress)?;
    let zones = zones_of(args, &computed)?;
    let files = documents(args, &computed, &zones)?;
    Ok(Outputs {
        computed,
        zones,
        files,
    })
}

/// Reads the model and checks the options: the job to run and the index of the dof drawn in
/// the plots.
///
/// # Errors
/// Invalid options, an unreadable model file.
fn request(args: &BranchesArgs, loaded: crate::io::Loaded) -> Result<(Request, usize)> {
    let preset = validate(args)?;
    let (ndof, large) = (loaded.model.dofs.len(), crate::jobs::solve::LARGE_DOFS);
    if args.zones && ndof > large {
        crate::error::bail!(
            "invalid --zones for a model of {ndof} dofs: the time-domain samples of the zones \
             run on the dense path (up to {large} dofs) so far"
        );
    }
    let plot_dof = match &args.plot_dof {
        None => 0,
        Some(d) => loaded
            .model
            .dofs
            .iter()
            .position(|n| n == d)
            .with_context(|| {
                format!(
                    "invalid --plot-dof `{d}`: must be one of {}",
                    loaded.model.dofs.join(", ")
                )
            })?,
    };
    let range = range(args, &loaded.model)?;
    // The parameter's pointer and the model at the range's ends, checked before any work.
    crate::jobs::branches::parameter(&loaded, args.param.as_deref(), range)?;
    let large_refinements = if ndof > crate::jobs::solve::FASTER_LARGE_DOFS {
        let disc = preset.discretisation(args.max_period.max(1));
        super::large_refinements(
            &format!(
                "--max-period {} for {ndof} dofs (large-model path)",
                args.max_period
            ),
            &loaded.model,
            disc,
            super::refined_condensed(&loaded.model, disc),
        )?
    } else {
        0
    };
    let req = Request {
        large_refinements,
        loaded,
        preset,
        range,
        param: args.param.clone(),
        max_period: args.max_period,
        aft: args.aft,
    };
    Ok((req, plot_dof))
}

/// Runs `branches`.
pub fn run(args: &BranchesArgs) -> Result<()> {
    let t0 = Instant::now();
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg:>12} at {prefix}")
            .expect("progress template"),
    );
    let (req, plot_dof) = request(args, read_model(&args.config)?)?;
    let staging = Staging::claim(&args.out, &req.loaded.inputs)?;
    let computed = compute(req, &mut |id, w| {
        bar.set_message(id.to_string());
        bar.set_prefix(format!("{w:.3}"));
        bar.tick();
    })?;
    bar.finish_and_clear();
    let t_compute = t0.elapsed();
    let t1 = Instant::now();
    let zones = zones_of(args, &computed)?;
    write_outputs(args, &computed, plot_dof, &zones, staging)?;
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

/// The zones of the diagram; with `--zones` (continuation in Omega), time-domain samples in
/// the danger zones (300 transient periods grown until settled, 100 to 2000 sampled until the
/// exponent's error is 1 1/s or 1 %, 128 RK4 steps per period).
pub fn zones_of(args: &BranchesArgs, c: &Computed) -> Result<Vec<crate::jobs::zones::Zone>> {
    let (lo, hi) = (c.range.min.min(c.range.max), c.range.min.max(c.range.max));
    let model = (args.zones && c.param.is_none()).then_some(&c.loaded.model);
    let sampling = crate::jobs::zones::Sampling {
        samples: args.zone_samples.unwrap_or(3),
        resolution: args.zone_resolution.unwrap_or(0.5),
        settings: crate::jobs::zones::SAMPLE_SETTINGS,
    };
    crate::jobs::zones::zones(&c.diagram, lo, hi, model, sampling)
}

/// Writes diagram.json, the branch files and the plots into the claimed output folder and
/// swaps it in as one unit. Everything is serialised before the first file is written, so a
/// non-finite number leaves no file.
pub fn write_outputs(
    args: &BranchesArgs,
    c: &Computed,
    plot_dof: usize,
    zones: &[crate::jobs::zones::Zone],
    staging: Staging,
) -> Result<()> {
    // The documents and the plots side by side on both cores.
    let staged = &staging;
    let (written, plotted) = rayon::join(
        || {
            for (path, bytes) in &documents(args, c, zones)? {
                staged.write(path, bytes)?;
            }
            Ok::<(), crate::error::Error>(())
        },
        || {
            if args.no_plots {
                Ok(())
            } else {
                crate::plot::diagram_plots(staged, &args.out, c, plot_dof, zones)
            }
        },
    );
    written.and(plotted)?;
    staging.commit()
}

/// diagram.json and the branch files, serialised (paths under `args.out`).
///
/// # Errors
/// A non-finite number.
pub fn documents(
    args: &BranchesArgs,
    c: &Computed,
    zones: &[crate::jobs::zones::Zone],
) -> Result<Vec<(PathBuf, Vec<u8>)>> {
    let model = &c.loaded.model;
    let dofs = &model.dofs;
    let disc1 = c.choice.period1();
    let (discretisation, discretisation_target) = match c.choice {
        DiscretisationChoice::Preset(_) => ("preset", None),
        DiscretisationChoice::Auto { target, met, .. } => (
            if met { "auto" } else { "auto-target-not-met" },
            Some(Num(target)),
        ),
    };
    let (omega_min, omega_max) = match c.range.omega {
        None => (c.range.min, c.range.max),
        Some(w) => (w, w),
    };
    let diagram = DiagramJson {
        schema: "hbcont.diagram",
        schema_version: SCHEMA_VERSION,
        run_id: RUN_ID_BLANK.into(),
        model: ModelJson {
            name: model.name.clone(),
            file: args.config.display().to_string(),
            definition: c.loaded.value.clone(),
        },
        dofs: dofs.clone(),
        settings: SettingsJson {
            preset: c.preset.name(),
            omega_min: Num(omega_min),
            omega_max: Num(omega_max),
            parameter: args.param.clone().unwrap_or_else(|| "omega".into()),
            omega: c.range.omega.map(Num),
            discretisation,
            discretisation_target,
            parameter_min: Num(c.range.min),
            parameter_max: Num(c.range.max),
            max_period: args.max_period,
            harmonics_p1: disc1.harmonics,
            samples_p1: disc1.samples,
            aft: disc1.aft.name(),
            floquet_method: c.settings.stability.label(),
            omega_tolerance: Num(c.settings.omega_tolerance),
        },
        branches: c
            .diagram
            .branches
            .iter()
            .map(|b| BranchRef {
                id: b.id.clone(),
                period: b.branch.period,
                file: format!("{}.json", b.id),
                parent: b.parent.clone(),
            })
            .collect(),
        special_points: c
            .diagram
            .specials
            .iter()
            .map(|s| SpecialJson {
                id: s.id.clone(),
                kind: s.special.kind.label(),
                branch: s.branch.clone(),
                omega: Num(s.special.omega),
                parameter: Num(s.special.parameter),
                multiplier: complexes(&[s.special.multiplier])[0],
                angle: s.special.angle.map(Num),
                located: s.special.located,
                omega_tolerance: Num(s.special.tolerance),
                parameter_error: s.special.error.map(Num),
                peak: peaks(dofs, &s.special.at.orbit),
                child: s.child.clone(),
                switch_error: s.switch_error.clone(),
            })
            .collect(),
        complete: c.diagram.complete(),
        problems: c
            .diagram
            .problems
            .iter()
            .map(|p| ProblemJson {
                branch: p.branch.clone(),
                special: p.special.clone(),
                gap: p.gap.map(|(a, b)| [Num(a), Num(b)]),
                reason: p.reason.clone(),
            })
            .collect(),
        notes: c
            .loaded
            .notes
            .iter()
            .chain(&c.diagram.notes)
            .cloned()
            .collect(),
        zones: zones
            .iter()
            .map(|z| ZoneJson {
                from: Num(z.from),
                to: Num(z.to),
                stable: z
                    .stable
                    .iter()
                    .map(|s| StableJson {
                        branch: s.branch.clone(),
                        period: s.period,
                    })
                    .collect(),
                samples: z
                    .samples
                    .iter()
                    .map(|s| ZoneSampleJson {
                        omega: Num(s.omega),
                        motion: s.motion.clone(),
                        lyapunov: Num(s.lyapunov),
                        lyapunov_error: s
                            .lyapunov_error
                            .is_finite()
                            .then_some(Num(s.lyapunov_error)),
                    })
                    .collect(),
                windows: z
                    .windows
                    .iter()
                    .map(|w| WindowJson {
                        motion: "chaotic",
                        from: w.from.map(Num),
                        to: w.to.map(Num),
                    })
                    .collect(),
            })
            .collect(),
    };
    use rayon::prelude::*;
    let mut files: Vec<(PathBuf, Vec<u8>)> =
        vec![(args.out.join("diagram.json"), to_json(&diagram)?)];
    // The branch files, their points on both cores (in order).
    let branch_file = |b: &cont::branches::DiagramBranch| -> Result<(PathBuf, Vec<u8>)> {
        let points = b
            .branch
            .points
            .par_iter()
            .map(|bp| {
                let mut pj = point_json(
                    model,
                    dofs,
                    bp.parameter(),
                    &bp.orbit,
                    &bp.stability,
                    bp.point.iterations,
                    bp.point.residual_norm,
                    bp.error.as_ref(),
                    args.cage_multipliers,
                );
                pj.arclength = Some(Num(bp.point.arclength));
                pj.tangent_parameter = Some(Num(bp.point.tangent_lambda()));
                pj
            })
            .collect();
        let json = BranchJson {
            schema: "hbcont.branch",
            schema_version: SCHEMA_VERSION,
            run_id: RUN_ID_BLANK.into(),
            id: b.id.clone(),
            period: b.branch.period,
            harmonics: b.branch.discretisation.harmonics,
            samples: b.branch.discretisation.samples,
            fundamental: format!(
                "omega_f = {} * Omega / period (rad/s)",
                model.period_order()
            ),
            termination: end_label(&b.branch.end, c.parameter_name()),
            points,
        };
        Ok((args.out.join(format!("{}.json", b.id)), to_json(&json)?))
    };
    let branch_files: Vec<(PathBuf, Vec<u8>)> = c
        .diagram
        .branches
        .par_iter()
        .map(branch_file)
        .collect::<Result<_>>()?;
    files.extend(branch_files);
    stamp_run_id(&mut files)?;
    Ok(files)
}
