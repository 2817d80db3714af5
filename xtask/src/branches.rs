//! `cargo xtask branches`: the period-1 / period-2 branch diagram as JSON files and plots.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use cont::branches::{diagram, BranchEnd, BranchSettings, Diagram};
use cont::stability::StabilitySettings;
use hb_core::models::Bearing;
use hb_core::{HarmonicBalance, Preset};
use indicatif::{ProgressBar, ProgressStyle};

use crate::io::{read_bearing, to_json, Staging};
use crate::point::{complexes, point_json};
use crate::wire::*;

/// Options of `branches`.
#[derive(Debug, Clone, clap::Args)]
pub struct BranchesArgs {
    /// Model file.
    #[arg(long, default_value = crate::io::DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/branches")]
    pub out: PathBuf,
    /// Lower end of the cage-speed range (rad/s).
    #[arg(long, default_value_t = 480.0)]
    pub omega_min: f64,
    /// Upper end of the cage-speed range (rad/s).
    #[arg(long, default_value_t = 1000.0)]
    pub omega_max: f64,
    /// Discretisation preset: paper or converged.
    #[arg(long, default_value = "converged")]
    pub preset: String,
    /// Highest period followed (1, 2, 4, ...; 2 follows the period-2 branches born on period 1).
    #[arg(long, default_value_t = 2)]
    pub max_period: usize,
    /// Also write the multipliers over the cage period (the literature's convention).
    #[arg(long)]
    pub cage_multipliers: bool,
    /// Do not draw the plots.
    #[arg(long)]
    pub no_plots: bool,
}

/// Checks the options before any work.
fn validate(args: &BranchesArgs) -> Result<Preset> {
    for (name, v) in [
        ("--omega-min", args.omega_min),
        ("--omega-max", args.omega_max),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("invalid {name} {v}: must be a finite number > 0 (rad/s)");
        }
    }
    if args.omega_min >= args.omega_max {
        bail!(
            "invalid range: --omega-min {} must be less than --omega-max {}",
            args.omega_min,
            args.omega_max
        );
    }
    if !(args.max_period >= 1 && args.max_period.is_power_of_two() && args.max_period <= 16) {
        bail!(
            "invalid --max-period {}: must be 1, 2, 4, 8 or 16",
            args.max_period
        );
    }
    Ok(args.preset.parse()?)
}

/// The computed diagram and what it took.
pub struct Computed {
    /// The model.
    pub bearing: Bearing,
    /// The preset.
    pub preset: Preset,
    /// The diagram.
    pub diagram: Diagram,
    /// Branch settings used.
    pub settings: BranchSettings,
}

/// Computes the diagram (no files).
///
/// # Errors
/// Invalid options, an unreadable config, a failed start.
pub fn compute(args: &BranchesArgs, progress: &mut dyn FnMut(&str, f64)) -> Result<Computed> {
    let preset = validate(args)?;
    let bearing = read_bearing(&args.config)?;
    let mut hb1 = HarmonicBalance::new(bearing.clone(), 1, preset.discretisation(1))?;
    let mut cold = vec![0.0; hb1.layout().len()];
    cold[hb1.layout().mean(0)] = bearing.static_deflection();
    let u0 = cont::branches::solve_with_fallback(
        &mut hb1,
        &cold,
        args.omega_min,
        &BranchSettings::new(args.omega_min, args.omega_max),
    )
    .with_context(|| format!("period-1 orbit at the start Omega = {}", args.omega_min))?;
    let mut settings = BranchSettings::new(args.omega_min, args.omega_max);
    if preset == Preset::Paper {
        settings.stability = StabilitySettings::paper();
    }
    let d = diagram(
        hb1,
        &u0,
        |p| preset.discretisation(p),
        args.max_period,
        &settings,
        progress,
    )?;
    Ok(Computed {
        bearing,
        preset,
        diagram: d,
        settings,
    })
}

/// Runs `branches`.
pub fn run(args: &BranchesArgs) -> Result<()> {
    let t0 = Instant::now();
    let bar = ProgressBar::new(((args.omega_max - args.omega_min) * 10.0) as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {msg:>12} Omega {prefix} rad/s",
        )
        .expect("progress template"),
    );
    let computed = compute(args, &mut |id, w| {
        bar.set_message(id.to_string());
        bar.set_prefix(format!("{w:.3}"));
        bar.tick();
    })?;
    bar.finish_and_clear();
    let t_compute = t0.elapsed();
    let t1 = Instant::now();
    write_outputs(args, &computed)?;
    let t = computed.diagram.timings;
    log::info!(
        "time: total {:.3} s = continuation (HB) {:.3} s + Floquet {:.3} s + location {:.3} s + switching {:.3} s + error estimates {:.3} s + start and rest {:.3} s; writing {:.3} s",
        t_compute.as_secs_f64(),
        t.continuation.as_secs_f64(),
        t.floquet.as_secs_f64(),
        t.location.as_secs_f64(),
        t.switching.as_secs_f64(),
        t.estimates.as_secs_f64(),
        (t_compute - t.continuation - t.floquet - t.location - t.switching - t.estimates).as_secs_f64(),
        t1.elapsed().as_secs_f64()
    );
    print_summary(&computed);
    Ok(())
}

fn print_summary(c: &Computed) {
    println!(
        "{:<8} {:<5} {:<7} {:>16} {:>14} {:>14} {:>10}",
        "id", "kind", "branch", "Omega (rad/s)", "mu re", "mu im", "|mu|"
    );
    for s in &c.diagram.specials {
        let m = s.special.multiplier;
        println!(
            "{:<8} {:<5} {:<7} {:>16.7} {:>14.9} {:>14.9} {:>10.7}",
            s.id,
            s.special.kind.label(),
            s.branch,
            s.special.omega,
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
            .map(|p| p.omega())
            .unwrap_or(f64::NAN);
        let last = b
            .branch
            .points
            .last()
            .map(|p| p.omega())
            .unwrap_or(f64::NAN);
        println!(
            "branch {:<6} period {} points {:>4} Omega {:.4} -> {:.4} ({})",
            b.id,
            b.branch.period,
            b.branch.points.len(),
            first,
            last,
            end_label(&b.branch.end)
        );
    }
}

/// A readable termination reason.
pub fn end_label(e: &BranchEnd) -> String {
    match e {
        BranchEnd::Range(w) => format!("left the range at Omega = {w}"),
        BranchEnd::MaxSteps => "step limit".into(),
        BranchEnd::ClosedLoop => "closed loop".into(),
        BranchEnd::Returned(w) => format!("returned to the parent period at Omega = {w}"),
        BranchEnd::Failed(e) => format!("failed: {e}"),
    }
}

fn param(value: f64, unit: &'static str) -> Param {
    Param {
        value: Num(value),
        unit,
    }
}

/// Writes diagram.json, the branch files and the plots, each atomically. Everything is
/// serialised before the first file is written, so a non-finite number leaves no file.
pub fn write_outputs(args: &BranchesArgs, c: &Computed) -> Result<()> {
    let p = c.bearing.params();
    let disc1 = c.preset.discretisation(1);
    let diagram = DiagramJson {
        schema: "hbcont.diagram",
        schema_version: SCHEMA_VERSION,
        model: ModelJson {
            name: "ball-bearing rotor",
            balls: param(p.balls, "-"),
            clearance: param(p.clearance, "m"),
            contact_stiffness: param(p.contact_stiffness, "N/m^1.5"),
            mass: param(p.mass, "kg"),
            load: param(p.load, "N"),
            damping: param(p.damping, "N s/m"),
        },
        settings: SettingsJson {
            preset: c.preset.name(),
            omega_min: Num(args.omega_min),
            omega_max: Num(args.omega_max),
            max_period: args.max_period,
            harmonics_p1: disc1.harmonics,
            samples_p1: disc1.samples,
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
                multiplier: complexes(&[s.special.multiplier])[0],
                angle: s.special.angle.map(Num),
                located: s.special.located,
                omega_tolerance: Num(s.special.tolerance),
                peak_x: Num(s.special.at.orbit.peak(0)),
                child: s.child.clone(),
            })
            .collect(),
    };
    let mut files: Vec<(PathBuf, Vec<u8>)> =
        vec![(args.out.join("diagram.json"), to_json(&diagram)?)];
    for b in &c.diagram.branches {
        let points = b
            .branch
            .points
            .iter()
            .map(|bp| {
                let mut pj = point_json(
                    &c.bearing,
                    &bp.orbit,
                    &bp.stability,
                    bp.point.iterations,
                    bp.point.residual_norm,
                    bp.error.as_ref(),
                    args.cage_multipliers,
                );
                pj.arclength = Some(Num(bp.point.arclength));
                pj
            })
            .collect();
        let json = BranchJson {
            schema: "hbcont.branch",
            schema_version: SCHEMA_VERSION,
            id: b.id.clone(),
            period: b.branch.period,
            harmonics: b.branch.discretisation.harmonics,
            samples: b.branch.discretisation.samples,
            fundamental: "omega_f = N_b * Omega / period",
            termination: end_label(&b.branch.end),
            points,
        };
        files.push((args.out.join(format!("{}.json", b.id)), to_json(&json)?));
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output folder `{}`", args.out.display()))?;
    let mut staging = Staging::default();
    for (path, bytes) in &files {
        staging.write(path, bytes)?;
    }
    if !args.no_plots {
        crate::plot::diagram_plots(&mut staging, &args.out, c)?;
    }
    staging.commit()
}
