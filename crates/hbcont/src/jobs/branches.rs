//! The branch diagram of a model: typed results, no files.

use crate::error::{bail, Context, Result};
use cont::branches::{
    diagram, BranchEnd, BranchProblem, BranchSettings, Diagram, HbProblem, Parameter,
};
use cont::discretisation::DiscretisationChoice;
use cont::stability::StabilitySettings;
use hb_core::{HarmonicBalance, Preset};

use super::checks::{check_count, check_omega, check_range, check_value, omega_window};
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
    /// What the request asked of the results.
    pub options: Options,
}

/// What a request asks of a computed diagram's files and plots.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Highest period followed.
    pub max_period: usize,
    /// The multipliers over the cage period in the files too.
    pub cage_multipliers: bool,
    /// Time-domain samples in the danger zones.
    pub zones: Option<super::zones::Sampling>,
    /// The index of the dof drawn in the plots.
    pub plot_dof: usize,
}

/// What `branches` computes: the period-1 and period-2 branches of a model with their
/// stability and special points. Every field has the command line's default
/// ([`Default`]); [`BranchesRequest::plan`] checks it against a model before any work.
///
/// ```
/// use hbcont::jobs::branches::BranchesRequest;
/// let req = BranchesRequest::default().omega_range(600.0, 650.0).max_period(1);
/// assert_eq!(req.omega_max, Some(650.0));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct BranchesRequest {
    /// Lower end of the Omega range (default: the model file's `omega.min`, else 480).
    pub omega_min: Option<f64>,
    /// Upper end of the Omega range (default: the model file's `omega.max`, else 1000).
    pub omega_max: Option<f64>,
    /// Continue in the model number at this JSON pointer at the fixed `omega`, instead of in
    /// Omega.
    pub param: Option<String>,
    /// Start of the parameter range (with `param`).
    pub param_min: Option<f64>,
    /// End of the parameter range (with `param`).
    pub param_max: Option<f64>,
    /// The fixed Omega (with `param`).
    pub omega: Option<f64>,
    /// The dof drawn in the plots (default: the first).
    pub plot_dof: Option<String>,
    /// Discretisation preset.
    pub preset: Preset,
    /// The AFT instead of the preset's.
    pub aft: Option<hb_core::Aft>,
    /// Period-1 harmonics instead of the preset's or the automatic choice's (period `nu` uses
    /// `nu` times as many); the discretisation is then the user's, never refined.
    pub harmonics: Option<usize>,
    /// Period-1 samples instead of the preset's or the automatic choice's (with `harmonics`
    /// alone: the chosen samples, or `8 H` rounded up to a power of two when more).
    pub samples: Option<usize>,
    /// Highest period followed (1, 2, 4, 8 or 16).
    pub max_period: usize,
    /// Also write the multipliers over the cage period.
    pub cage_multipliers: bool,
    /// In every danger zone, integrate in the time domain at `zone_samples` speeds.
    pub zones: bool,
    /// Time-domain samples per danger zone (with `zones`; default 3).
    pub zone_samples: Option<usize>,
    /// Width to which each edge of a chaotic window is bisected (with `zones`; rad/s;
    /// default 0.5).
    pub zone_resolution: Option<f64>,
}

impl Default for BranchesRequest {
    fn default() -> Self {
        Self {
            omega_min: None,
            omega_max: None,
            param: None,
            param_min: None,
            param_max: None,
            omega: None,
            plot_dof: None,
            preset: Preset::Converged,
            aft: None,
            harmonics: None,
            samples: None,
            max_period: 2,
            cage_multipliers: false,
            zones: false,
            zone_samples: None,
            zone_resolution: None,
        }
    }
}

impl BranchesRequest {
    /// Continuation in Omega over `min .. max`.
    #[must_use]
    pub fn omega_range(mut self, min: f64, max: f64) -> Self {
        (self.omega_min, self.omega_max) = (Some(min), Some(max));
        self
    }

    /// Continuation in the model number at the JSON pointer `pointer` over `min .. max` at
    /// the fixed `omega`.
    #[must_use]
    pub fn parameter(mut self, pointer: &str, min: f64, max: f64, omega: f64) -> Self {
        self.param = Some(pointer.to_string());
        (self.param_min, self.param_max, self.omega) = (Some(min), Some(max), Some(omega));
        self
    }

    /// The discretisation preset.
    #[must_use]
    pub fn preset(mut self, preset: Preset) -> Self {
        self.preset = preset;
        self
    }

    /// The AFT instead of the preset's.
    #[must_use]
    pub fn aft(mut self, aft: hb_core::Aft) -> Self {
        self.aft = Some(aft);
        self
    }

    /// Period-1 harmonics and samples of the user's instead of the preset's or the automatic
    /// choice's.
    #[must_use]
    pub fn discretisation(mut self, harmonics: usize, samples: usize) -> Self {
        (self.harmonics, self.samples) = (Some(harmonics), Some(samples));
        self
    }

    /// The highest period followed.
    #[must_use]
    pub fn max_period(mut self, max_period: usize) -> Self {
        self.max_period = max_period;
        self
    }

    /// The multipliers over the cage period too.
    #[must_use]
    pub fn cage_multipliers(mut self, yes: bool) -> Self {
        self.cage_multipliers = yes;
        self
    }

    /// Time-domain samples in the danger zones: `samples` per zone, chaotic windows' edges
    /// bisected to `resolution` (rad/s).
    #[must_use]
    pub fn zones(mut self, samples: usize, resolution: f64) -> Self {
        self.zones = true;
        (self.zone_samples, self.zone_resolution) = (Some(samples), Some(resolution));
        self
    }

    /// The dof drawn in the plots.
    #[must_use]
    pub fn plot_dof(mut self, dof: &str) -> Self {
        self.plot_dof = Some(dof.to_string());
        self
    }

    /// The range of the run from the request and the model file.
    fn range(&self, model: &hb_core::models::Model) -> Result<Range> {
        let Some(ptr) = &self.param else {
            let given: Vec<&str> = [
                ("--param-min", self.param_min.is_some()),
                ("--param-max", self.param_max.is_some()),
                ("--omega", self.omega.is_some()),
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
            let (lo, hi) = omega_window(model, self.omega_min, self.omega_max)?;
            return Ok(Range {
                min: lo,
                max: hi,
                omega: None,
            });
        };
        if self.omega_min.is_some() || self.omega_max.is_some() {
            bail!(
                "--omega-min and --omega-max set the range of a continuation in Omega; with \
                 --param {ptr}, Omega is fixed by --omega"
            );
        }
        if self.zones {
            bail!(
                "--zones maps a continuation in Omega (the time-domain samples are taken at speeds); \
                 it cannot be combined with --param {ptr}"
            );
        }
        let (Some(a), Some(b), Some(w)) = (self.param_min, self.param_max, self.omega) else {
            bail!("--param needs --param-min, --param-max and --omega");
        };
        check_value("--param-min", a)?;
        check_value("--param-max", b)?;
        check_omega("--omega", w)?;
        check_range(("--param-min", a), ("--param-max", b))?;
        Ok(Range {
            min: a,
            max: b,
            omega: Some(w),
        })
    }

    /// Checks the request against the model `loaded` before any work (every option, the
    /// parameter's pointer and the model at the range's ends, the memory): the job to run.
    ///
    /// # Errors
    /// An option out of range or in conflict with another, naming it and what is allowed.
    pub fn plan(&self, loaded: Loaded) -> Result<Plan> {
        if !self.zones && (self.zone_samples.is_some() || self.zone_resolution.is_some()) {
            bail!("--zone-samples and --zone-resolution set the time-domain samples of --zones: give --zones too, or neither");
        }
        if !(self.max_period >= 1 && self.max_period.is_power_of_two() && self.max_period <= 16) {
            bail!(
                "invalid --max-period {}: must be 1, 2, 4, 8 or 16",
                self.max_period
            );
        }
        if let Some(n) = self.zone_samples {
            check_count("--zone-samples", n, 1)?;
        }
        if let Some(h) = self.harmonics {
            check_count("--harmonics", h, 1)?;
        }
        if let Some(n) = self.samples {
            check_count("--samples", n, 1)?;
            if self.harmonics.is_none() {
                bail!("--samples needs --harmonics: the samples are the user's only with the harmonics");
            }
        }
        if let Some(r) = self.zone_resolution {
            if !(r.is_finite() && r > 0.0) {
                bail!("invalid --zone-resolution {r}: must be a finite number > 0 (rad/s)");
            }
        }
        let preset = self.preset;
        let (ndof, large) = (loaded.model.dofs.len(), super::solve::LARGE_DOFS);
        if self.zones && ndof > large {
            bail!(
                "invalid --zones for a model of {ndof} dofs: the time-domain samples of the zones \
                 run on the dense path (up to {large} dofs) so far"
            );
        }
        let plot_dof = match &self.plot_dof {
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
        let range = self.range(&loaded.model)?;
        // The parameter's pointer and the model at the range's ends, checked before any work.
        parameter(&loaded, self.param.as_deref(), range)?;
        let base = preset.discretisation(1);
        let given = self.harmonics.map(|h| hb_core::Discretisation {
            harmonics: h,
            samples: self
                .samples
                .unwrap_or_else(|| (8 * h).next_power_of_two().max(base.samples)),
            ..base
        });
        if let Some(d) = given {
            // The largest systems of the job: the highest period's balance and its error
            // estimate (samples doubled), before anything is allocated.
            let nu = self.max_period as f64;
            let size = |h, n| super::checks::dense_balance_bytes(ndof, h, n);
            let (h, n) = (d.harmonics as f64, d.samples as f64);
            if ndof <= large {
                crate::memory::check_fits(
                    &format!("--harmonics {h} / --samples {n} (up to period {nu})"),
                    size(nu * h, 2.0 * nu * n) + size(nu * h, nu * n),
                )?;
            }
        }
        let large_refinements = if ndof > super::solve::FASTER_LARGE_DOFS {
            let disc = match given {
                Some(d) => hb_core::Discretisation {
                    harmonics: self.max_period * d.harmonics,
                    samples: self.max_period * d.samples,
                    ..d
                },
                None => preset.discretisation(self.max_period.max(1)),
            };
            super::checks::large_refinements(
                &format!(
                    "--max-period {} for {ndof} dofs (large-model path)",
                    self.max_period
                ),
                &loaded.model,
                disc,
                super::checks::refined_condensed(&loaded.model, disc),
            )?
        } else {
            0
        };
        let zones = self.zones.then(|| super::zones::Sampling {
            samples: self.zone_samples.unwrap_or(3),
            resolution: self.zone_resolution.unwrap_or(0.5),
            settings: super::zones::SAMPLE_SETTINGS,
        });
        Ok(Plan {
            large_refinements,
            loaded,
            preset,
            range,
            param: self.param.clone(),
            max_period: self.max_period,
            aft: self.aft,
            cage_multipliers: self.cage_multipliers,
            zones,
            plot_dof,
            given,
        })
    }
}

/// The checked job of a [`BranchesRequest`] on its model.
#[derive(Debug, Clone)]
pub struct Plan {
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
    /// The multipliers over the cage period in the files too.
    pub cage_multipliers: bool,
    /// Time-domain samples in the danger zones (`None`: the zones without samples).
    pub zones: Option<super::zones::Sampling>,
    /// The index of the dof drawn in the plots.
    pub plot_dof: usize,
    /// The user's period-1 discretisation (`None`: the preset's or the automatic choice).
    pub given: Option<hb_core::Discretisation>,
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
    let h = cont::branches::difference_step(range.min, scale);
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
pub fn compute(plan: Plan, progress: &mut dyn FnMut(&str, f64)) -> Result<Computed> {
    let Plan {
        loaded,
        preset,
        range,
        param: param_pointer,
        max_period,
        aft,
        large_refinements,
        cage_multipliers,
        zones,
        plot_dof,
        given,
    } = plan;
    let options = Options {
        max_period,
        cage_multipliers,
        zones,
        plot_dof,
    };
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
        let mut choice = match given {
            Some(d) => DiscretisationChoice::Given(d),
            None => DiscretisationChoice::Preset(preset.discretisation(1)),
        };
        if let Some(aft) = aft {
            choice = choice.with_aft(aft);
        }
        let (problem, cold) = large_problem(&model, choice.period1(), large_refinements)?;
        let (diagram, settings) = diagram_of(
            problem, &cold, None, range, preset, &choice, max_period, progress,
        )?;
        return Ok(Computed {
            loaded,
            range,
            preset,
            diagram,
            settings,
            param: param_pointer,
            choice,
            options,
        });
    }
    let mut choice = match given {
        Some(d) => DiscretisationChoice::Given(d),
        None => super::start::choose_discretisation(&model, preset, omega_start)?,
    };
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
        let (d, settings) = diagram_of(
            problem,
            &cold,
            Some((&model, omega_start)),
            range,
            preset,
            &choice,
            max_period,
            progress,
        )?;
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
    let mut computed = Computed {
        loaded,
        range,
        preset,
        diagram: d,
        settings,
        param: param_pointer,
        choice,
        options,
    };
    if let DiscretisationChoice::Auto { target, .. } = choice {
        let notes = cont::discretisation::above_target_notes(
            &computed.diagram,
            target,
            computed.parameter_name(),
        );
        computed.diagram.notes.extend(notes);
    }
    Ok(computed)
}

/// The diagram of `req` on the model `loaded`: [`BranchesRequest::plan`], then [`compute`].
///
/// ```
/// use hbcont::jobs::branches::{branches, zones_of, BranchesRequest};
/// let text = r#"{ "schema": "hbcont.model", "schema_version": 1, "dofs": ["x"],
///   "mass": { "diagonal": [1.0] }, "damping": { "diagonal": [0.05] },
///   "stiffness": { "diagonal": [1.0] },
///   "excitation": { "harmonics": [ { "k": 1, "cos": { "x": 0.1 } } ] },
///   "elements": [ { "type": "cubic_spring", "direction": { "x": 1.0 }, "stiffness": 0.1 } ] }"#;
/// let model = hbcont::io::model_from_text(text, std::path::Path::new(""), "duffing")?;
/// let req = BranchesRequest::default().omega_range(0.5, 2.0).max_period(1);
/// let diagram = branches(&req, model, &mut |_, _| {})?;
/// let folds = diagram.diagram.specials.iter().filter(|s| s.id.starts_with("fold")).count();
/// assert_eq!(folds, 2); // the hardening response's two folds
/// let files = hbcont::wire::diagram_files(&diagram, &zones_of(&diagram)?)?; // diagram.json, p1.json
/// assert_eq!(files[0].0, "diagram.json");
/// # Ok::<(), hbcont::error::Error>(())
/// ```
///
/// # Errors
/// An invalid request, a failed start.
pub fn branches(
    req: &BranchesRequest,
    loaded: Loaded,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Computed> {
    compute(req.plan(loaded)?, progress)
}

/// The diagram of `problem` over `range` from the cold start `cold`: the first orbit (robust
/// start), the settings with the scales of that orbit, the branches.
#[allow(clippy::too_many_arguments)]
fn diagram_of<P: BranchProblem>(
    mut problem: P,
    cold: &[f64],
    rescue: Option<(&hb_core::models::Model, f64)>,
    range: Range,
    preset: Preset,
    choice: &DiscretisationChoice,
    max_period: usize,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<(Diagram, BranchSettings)> {
    let (lo, hi) = (range.min.min(range.max), range.min.max(range.max));
    let u0 = super::start::first_orbit(
        &mut problem,
        cold,
        range.min,
        &BranchSettings::new(lo, hi),
        rescue,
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

/// The zones of the diagram; with time-domain samples asked for (continuation in Omega), the
/// samples in the danger zones (300 transient periods grown until settled, 100 to 2000
/// sampled until the exponent's error is 1 1/s or 1 %, 128 RK4 steps per period).
///
/// # Errors
/// A time-domain failure at a sample.
pub fn zones_of(c: &Computed) -> Result<Vec<super::zones::Zone>> {
    let (lo, hi) = (c.range.min.min(c.range.max), c.range.min.max(c.range.max));
    let sampling = c.options.zones.filter(|_| c.param.is_none());
    let model = sampling.is_some().then_some(&c.loaded.model);
    let sampling = sampling.unwrap_or(super::zones::Sampling {
        samples: 3,
        resolution: 0.5,
        settings: super::zones::SAMPLE_SETTINGS,
    });
    super::zones::zones(&c.diagram, lo, hi, model, sampling)
}
