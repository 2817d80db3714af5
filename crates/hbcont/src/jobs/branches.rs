//! The branch diagram of a model: typed results, no files.

use crate::error::{Context, Result};
use cont::branches::{
    diagram, BranchEnd, BranchProblem, BranchSettings, Diagram, HbProblem, Parameter,
};
use cont::discretisation::{discretisation_for, DiscretisationChoice};
use cont::stability::StabilitySettings;
use hb_core::{HarmonicBalance, Preset};

use super::model::Loaded;
use super::solve::{large_path, large_problem, LARGE_DOFS};

/// The continuation range: `(lambda_min, lambda_max, fixed Omega)`.
#[derive(Debug, Clone, Copy)]
pub struct Range {
    /// Start of the parameter range.
    pub min: f64,
    /// End of the parameter range.
    pub max: f64,
    /// The fixed Omega (continuation in a model parameter), or `None` (in Omega).
    pub omega: Option<f64>,
}

/// The computed diagram and what it took.
pub struct Computed {
    /// The model.
    pub loaded: Loaded,
    /// The range.
    pub range: Range,
    /// The preset.
    pub preset: Preset,
    /// The diagram.
    pub diagram: Diagram,
    /// Branch settings used.
    pub settings: BranchSettings,
    /// The continuation parameter's pointer (`None`: Omega).
    pub param: Option<String>,
    /// How the discretisation was chosen.
    pub choice: DiscretisationChoice,
}

/// What to compute: the diagram of `loaded` over `range`.
#[derive(Debug, Clone)]
pub struct Request {
    /// The model.
    pub loaded: Loaded,
    /// The preset.
    pub preset: Preset,
    /// The range (validated).
    pub range: Range,
    /// The continuation parameter's JSON pointer (`None`: Omega).
    pub param: Option<String>,
    /// Highest period followed.
    pub max_period: usize,
    /// The AFT instead of the discretisation's (the preset's or the automatic choice's).
    pub aft: Option<hb_core::Aft>,
    /// On the large-model path: the step doublings the leading multipliers may take (as the
    /// memory allows; [`cont::large::LargeStability::refinements`]).
    pub large_refinements: usize,
}

/// The model at the start of the range and the continuation parameter: Omega, or the number
/// at the JSON pointer `pointer` of the model file, checked to give a valid model at both ends
/// of the range and a difference step around the start (before any work).
///
/// # Errors
/// A pointer that does not resolve to a number, a value the model refuses.
pub fn parameter(
    loaded: &Loaded,
    pointer: Option<&str>,
    range: Range,
) -> Result<(hb_core::models::Model, Parameter<hb_core::models::Model>)> {
    let (Some(ptr), Some(omega)) = (pointer, range.omega) else {
        return Ok((loaded.model.clone(), Parameter::Omega));
    };
    let (value, build) = loaded.parameter(ptr)?;
    let model = build(range.min)
        .with_context(|| format!("--param {ptr}: the model with {ptr} = {}", range.min))?;
    let scale = value.abs().max((range.max - range.min).abs());
    // The continuation needs the model at the end of the range and on both sides of
    // every point for dR/dp (the central difference's step): say so with the model's
    // own reason rather than as a corrector that does not converge.
    let h = f64::EPSILON.cbrt() * range.min.abs().max(scale);
    for x in [range.min + h, range.min - h, range.max] {
        build(x).with_context(|| {
            format!(
                "--param {ptr}: the model is invalid at {x}, and the continuation needs it valid across the range and {h:.3e} around each point (a parameter that varies continuously)"
            )
        })?;
    }
    Ok((
        model,
        Parameter::Model {
            name: ptr.to_string(),
            omega,
            scale,
            build,
        },
    ))
}

/// Computes the diagram: the start, the branches, and, for a chosen discretisation, the
/// refinement wherever the error estimate exceeds its target.
///
/// # Errors
/// A parameter pointer that is not a number, a failed start.
pub fn compute(req: Request, progress: &mut dyn FnMut(&str, f64)) -> Result<Computed> {
    let Request {
        loaded,
        preset,
        range,
        param: param_pointer,
        max_period,
        aft,
        large_refinements,
    } = req;
    let (model, param) = parameter(&loaded, param_pointer.as_deref(), range)?;
    let omega_start = range.omega.unwrap_or(range.min);
    let ndof = model.dofs.len();
    if large_path(&model, preset, param_pointer.is_none()) {
        // The large-model path: the preset's discretisation, the condensed balance, the
        // leading multipliers by Arnoldi.
        if let Some(ptr) = &param_pointer {
            crate::error::bail!(
                "invalid --param {ptr} for a model of {ndof} dofs: the large-model path (more \
                 than {LARGE_DOFS} dofs) follows branches in Omega only so far"
            );
        }
        let mut choice = DiscretisationChoice::Preset(preset.discretisation(1));
        if let Some(aft) = aft {
            choice = choice.with_aft(aft);
        }
        let (problem, cold) = large_problem(&model, choice.period1(), large_refinements)?;
        let (diagram, settings) =
            diagram_of(problem, &cold, range, preset, &choice, max_period, progress)?;
        return Ok(Computed {
            loaded,
            range,
            preset,
            diagram,
            settings,
            param: param_pointer,
            choice,
        });
    }
    let mut choice = discretisation_for(&model, preset, omega_start)
        .with_context(|| format!("choosing the discretisation at Omega = {omega_start}"))?;
    if let Some(aft) = aft {
        choice = choice.with_aft(aft);
    }
    // With a chosen discretisation, the diagram is computed again with a finer one wherever
    // along its branches the error estimate grows beyond the target (a contact that starts
    // part-way), up to the limits.
    let (d, settings) = loop {
        let hb1 = HarmonicBalance::new(model.clone(), 1, choice.period1())?;
        let cold = hb1.system().cold_start(hb1.layout());
        let problem = HbProblem::new(hb1, param.clone());
        let (d, settings) =
            diagram_of(problem, &cold, range, preset, &choice, max_period, progress)?;
        let omega_mode = matches!(param, Parameter::Omega);
        match choice.refined(&d, &model, omega_mode, aft.is_some()) {
            Some(finer) if finer.period1() == choice.period1() => {
                choice = finer;
                break (d, settings);
            }
            Some(finer) => {
                log::info!(
                    "error estimate above the target along the branches: H = {}, N = {}, {} AFT -> H = {}, N = {}, {} AFT",
                    choice.period1().harmonics,
                    choice.period1().samples,
                    choice.period1().aft.name(),
                    finer.period1().harmonics,
                    finer.period1().samples,
                    finer.period1().aft.name()
                );
                choice = finer;
            }
            None => break (d, settings),
        }
    };
    Ok(Computed {
        loaded,
        range,
        preset,
        diagram: d,
        settings,
        param: param_pointer,
        choice,
    })
}

/// The diagram of `problem` over `range` from the cold start `cold`: the first orbit (robust
/// start), the settings with the scales of that orbit, the branches.
fn diagram_of<P: BranchProblem>(
    mut problem: P,
    cold: &[f64],
    range: Range,
    preset: Preset,
    choice: &DiscretisationChoice,
    max_period: usize,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<(Diagram, BranchSettings)> {
    let (lo, hi) = (range.min.min(range.max), range.min.max(range.max));
    let u0 = cont::branches::solve_with_fallback(
        &mut problem,
        cold,
        range.min,
        &BranchSettings::new(lo, hi),
    )
    .with_context(|| format!("period-1 orbit at the start, parameter = {}", range.min))?;
    let mut settings = BranchSettings::new(lo, hi).scales_for(&u0, problem.layout());
    if preset == Preset::Paper {
        settings.stability = StabilitySettings::paper();
    }
    let d = diagram(
        problem,
        &u0,
        |p| choice.period(p, preset),
        max_period,
        &settings,
        progress,
    )?;
    Ok((d, settings))
}

impl Computed {
    /// The continuation parameter's name in tables and reasons: `Omega` or the pointer.
    pub fn parameter_name(&self) -> &str {
        self.param.as_deref().unwrap_or("Omega")
    }
}

/// A readable termination reason.
pub fn end_label(e: &BranchEnd, parameter: &str) -> String {
    match e {
        BranchEnd::Range(w) => format!("left the range at {parameter} = {w}"),
        BranchEnd::MaxSteps => "step limit".into(),
        BranchEnd::Stopped => "stopped".into(),
        BranchEnd::ClosedLoop => "closed loop".into(),
        BranchEnd::Returned(w) => {
            format!("returned to the parent period at {parameter} = {w}")
        }
        BranchEnd::Failed(e) => format!("failed: {e}"),
        BranchEnd::Joined(w) => {
            format!("joined the period-1 branch from the other end at {parameter} = {w}")
        }
    }
}
