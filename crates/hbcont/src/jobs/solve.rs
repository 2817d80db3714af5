//! One periodic orbit at one Omega: typed results, no files.

use super::checks::{check_count, check_omega};
use crate::error::{bail, Context, Result};
use cont::branches::{orbits_at, BranchProblem, BranchSettings, HbProblem, OrbitOnBranch};
use cont::discretisation::DiscretisationChoice;
use cont::large::LargeProblem;
use cont::stability::{StabilityReport, StabilitySettings};
use hb_core::models::Model;
use hb_core::newton::{ErrorEstimate, NewtonReport};
use hb_core::{Discretisation, HarmonicBalance, Orbit, Preset};

/// What `solve` computes: one periodic orbit at one Omega with its multipliers and error
/// estimate. [`SolveRequest::new`] has the command line's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveRequest {
    /// Omega (rad/s), > 0.
    pub omega: f64,
    /// Orbit period in excitation periods: 1 or 2.
    pub period: usize,
    /// Discretisation preset.
    pub preset: Preset,
    /// Period-1 harmonics instead of the preset's (period 2 uses twice as many), >= 1.
    pub harmonics: Option<usize>,
    /// Period-1 samples instead of the preset's (period 2 uses twice as many), > 2 harmonics.
    pub samples: Option<usize>,
    /// The AFT instead of the discretisation's.
    pub aft: Option<hb_core::Aft>,
    /// Also report the multipliers over the cage period.
    pub cage_multipliers: bool,
}

impl SolveRequest {
    /// The period-1 orbit at `omega`, with the command line's defaults otherwise.
    pub fn new(omega: f64) -> Self {
        Self {
            omega,
            period: 1,
            preset: Preset::Converged,
            harmonics: None,
            samples: None,
            aft: None,
            cage_multipliers: false,
        }
    }

    /// The orbit's period (1 or 2).
    #[must_use]
    pub fn period(mut self, period: usize) -> Self {
        self.period = period;
        self
    }

    /// The discretisation preset.
    #[must_use]
    pub fn preset(mut self, preset: Preset) -> Self {
        self.preset = preset;
        self
    }

    /// Period-1 harmonics and samples instead of the preset's.
    #[must_use]
    pub fn discretisation(mut self, harmonics: usize, samples: usize) -> Self {
        (self.harmonics, self.samples) = (Some(harmonics), Some(samples));
        self
    }

    /// Checks the request against the model `loaded` before any work: the job to run.
    ///
    /// # Errors
    /// An option out of range, or a discretisation that does not fit in memory.
    pub fn plan(&self, model: Model) -> Result<Plan> {
        check_omega("--omega", self.omega)?;
        if !(1..=2).contains(&self.period) {
            bail!("invalid --period {}: must be 1 or 2", self.period);
        }
        if let Some(h) = self.harmonics {
            check_count("--harmonics", h, 1)?;
        }
        if let Some(n) = self.samples {
            check_count("--samples", n, 1)?;
        }
        let preset = self.preset;
        let base = preset.discretisation(1);
        let (h, n) = (
            self.harmonics.unwrap_or(base.harmonics),
            self.samples.unwrap_or(base.samples),
        );
        let ndof = model.dofs.len();
        let large_refinements = if ndof > FASTER_LARGE_DOFS {
            let disc = Discretisation {
                harmonics: self.period * h,
                samples: self.period * n,
                ..base
            };
            super::checks::large_refinements(
                &format!(
                    "--harmonics {} / --samples {} for {ndof} dofs (large-model path)",
                    disc.harmonics, disc.samples,
                ),
                &model,
                disc,
                super::checks::refined_condensed(&model, disc),
            )?
        } else {
            0
        };
        if ndof <= LARGE_DOFS {
            // The largest systems of the job: the period-`nu` balance and its error estimate
            // (samples doubled), plus period 1 when `nu` = 2.
            let (h, n, nu) = (h as f64, n as f64, self.period as f64);
            let size = |h, n| super::checks::dense_balance_bytes(ndof, h, n);
            let need = size(nu * h, 2.0 * nu * n) + size(nu * h, nu * n) + size(h, n);
            crate::memory::check_fits(
                &format!(
                    "--harmonics {} / --samples {} (period {})",
                    h, n, self.period
                ),
                need,
            )?;
        }
        Ok(Plan {
            model,
            request: self.clone(),
            large_refinements,
        })
    }
}

/// The checked job of a [`SolveRequest`] on its model.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The model.
    pub model: Model,
    /// The request, checked.
    pub request: SolveRequest,
    /// On the large-model path: the step doublings the leading multipliers may take (as the
    /// memory allows; [`cont::large::LargeStability::refinements`]).
    pub large_refinements: usize,
}

/// Models with more dofs than this take the large-model path: the balance condensed onto the
/// elements' dofs ([`hb_core::Condensed`]) and the leading multipliers by
/// Arnoldi ([`cont::large`]). Up to it, the dense balance and the full monodromy matrix
/// (fixed-size Magnus and Hsu, which stop at 10 dofs).
pub const LARGE_DOFS: usize = 10;

/// Above this many dofs, and up to [`LARGE_DOFS`], `branches` and `solve` take the large-model
/// path where it gives the same answer and is faster ([`large_path`]). Measured on the chain,
/// the whole default diagram (`cargo run --release -p hbcont-examples --example path_crossover`): 2 masses (4 dofs) 2.4 s
/// dense against 3.7 s large; 3 masses 5.8 s against 5.5 s; 4 masses 16.3 s against 6.5 s;
/// 5 masses 35.6 s against 6.5 s.
pub const FASTER_LARGE_DOFS: usize = 4;

/// Whether `model` takes the large-model path: above [`LARGE_DOFS`] always; above
/// [`FASTER_LARGE_DOFS`] when the answer is the same on both paths and the condensation pays:
/// the `converged` preset's discretisation (a model with a ball bearing; the automatic choice
/// and the paper preset's Hsu multipliers stay dense), continuation in Omega (`in_omega`), and
/// at most half of the dofs touched by the elements.
pub fn large_path(model: &Model, preset: Preset, in_omega: bool) -> bool {
    let n = model.dofs.len();
    let bearing = || {
        model
            .elements()
            .iter()
            .any(|e| matches!(e, hb_core::models::Element::BallBearing { .. }))
    };
    n > LARGE_DOFS
        || (n > FASTER_LARGE_DOFS
            && in_omega
            && preset == Preset::Converged
            && bearing()
            && 2 * model.element_dofs().len() <= n)
}

/// The orbit with its stability and error estimate.
pub struct Solved {
    /// The model.
    pub model: Model,
    /// Omega (rad/s).
    pub omega: f64,
    /// Whether the point reports the multipliers over the cage period too.
    pub cage_multipliers: bool,
    /// The orbit's period in excitation periods.
    pub period: usize,
    /// Its discretisation.
    pub disc: Discretisation,
    /// Newton's report.
    pub report: NewtonReport,
    /// The orbit.
    pub orbit: Orbit,
    /// Its multipliers.
    pub stability: StabilityReport,
    /// The a-posteriori error estimate.
    pub error: ErrorEstimate,
    /// How many orbits of this period coexist at Omega (period 2: on the diagram's branches)
    /// and how many of them are stable; the reported one is the first stable one, else the
    /// first.
    pub coexisting: (usize, usize),
}

/// Solves the orbit: period 1 from the cold start (by continuation from nearby speeds when
/// Newton fails there); period 2 from the period-2 branches switched at the period-1 PD points
/// of a diagram over a range that contains `omega` (the model's range, widened by 10 %). Above
/// [`LARGE_DOFS`] on the large-model path (the condensed balance, the leading multipliers by
/// Arnoldi, the preset's discretisation), the same steps.
///
/// # Errors
/// Newton failure with its numbers, or no period-2 orbit at `omega`.
pub fn solve(req: &Plan) -> Result<Solved> {
    let omega = req.request.omega;
    let large = large_path(&req.model, req.request.preset, true);
    let mut choice = if large {
        DiscretisationChoice::Preset(req.request.preset.discretisation(1))
    } else {
        super::start::choose_discretisation(&req.model, req.request.preset, omega)?
    };
    if let Some(aft) = req.request.aft {
        choice = choice.with_aft(aft);
    }
    let mut disc1 = choice.period1();
    disc1.harmonics = req.request.harmonics.unwrap_or(disc1.harmonics);
    disc1.samples = req.request.samples.unwrap_or(disc1.samples);
    let disc2 = if req.request.harmonics.is_some() || req.request.samples.is_some() {
        Discretisation {
            harmonics: 2 * disc1.harmonics,
            samples: 2 * disc1.samples,
            ..disc1
        }
    } else {
        choice.period(2, req.request.preset)
    };
    let stability = match req.request.preset {
        Preset::Paper => StabilitySettings::paper(),
        Preset::Converged => StabilitySettings::accurate(),
    };
    if large {
        let (problem, cold) = large_problem(&req.model, disc1, req.large_refinements)?;
        solve_on(problem, &cold, req, disc2, &stability)
    } else {
        let hb1 = HarmonicBalance::new(req.model.clone(), 1, disc1)?;
        let cold = hb1.system().cold_start(hb1.layout());
        solve_on(HbProblem::in_omega(hb1), &cold, req, disc2, &stability)
    }
}

/// The large-model path's period-1 problem of `model` with `disc` (the condensed balance, its
/// multipliers' steps doubled up to `refinements` times) and its static cold start.
///
/// # Errors
/// When the condensed balance cannot be built or the static start fails.
pub fn large_problem(
    model: &Model,
    disc: Discretisation,
    refinements: usize,
) -> Result<(LargeProblem, Vec<f64>)> {
    let mut cond = hb_core::Condensed::new(model, 1, disc)?;
    log::info!(
        "large-model path: {} dofs condensed onto {} (bandwidths {:?})",
        model.dofs.len(),
        cond.dofs().len(),
        cond.bandwidths()
    );
    let cold = cond.cold_start()?;
    let mut problem = LargeProblem::new(cond);
    problem.stability.refinements = refinements;
    Ok((problem, cold))
}

/// [`solve`] on the period-1 problem `problem` from its cold start `cold`: the orbit, its
/// multipliers under `settings` and its error estimate.
fn solve_on<P: BranchProblem>(
    mut problem: P,
    cold: &[f64],
    req: &Plan,
    disc2: Discretisation,
    settings: &StabilitySettings,
) -> Result<Solved> {
    let omega = req.request.omega;
    // The time domain's orbit where Newton fails, on the dense path (the large one's unknowns
    // are the condensed dofs').
    let dense = problem.layout().ndof == req.model.dofs.len();
    let rescue = dense.then_some((&req.model, omega));
    let mut u1 = super::start::first_orbit(
        &mut problem,
        cold,
        omega,
        &BranchSettings::new(omega / 2.0, omega * 2.0),
        rescue,
    )
    .context("period-1 orbit")?;
    let report1 = problem
        .solve(&mut u1, omega, &Default::default())
        .context("period-1 orbit")?;
    let (mut problem, u, report, coexisting) = if req.request.period == 1 {
        (problem, u1, report1, (1, 0))
    } else {
        let (p2, o, coexisting) =
            period_two(&problem, cold, &req.model, omega, disc2, req.request.preset)?;
        (p2, o.u, o.report, coexisting)
    };
    let orbit = problem.orbit(&u, omega)?;
    let stability = problem.stability(&u, &orbit, settings)?;
    let mut fine = problem.refined()?;
    let error = problem.estimate(&mut fine, &cont::engine::Point::at(u.clone(), omega))?;
    Ok(Solved {
        period: problem.period(),
        disc: problem.discretisation(),
        model: req.model.clone(),
        omega,
        cage_multipliers: req.request.cage_multipliers,
        report,
        orbit,
        stability,
        error,
        coexisting,
    })
}

/// The period-2 orbits at `omega` on the diagram's period-2 branches; the first stable one.
fn period_two<P: BranchProblem>(
    p1: &P,
    cold: &[f64],
    model: &Model,
    omega: f64,
    disc2: Discretisation,
    preset: Preset,
) -> Result<(P, OrbitOnBranch, (usize, usize))> {
    let (d0, d1) = model.omega_range.unwrap_or((480.0, 1000.0));
    let (w0, w1) = ((0.9 * omega).min(d0), (1.1 * omega).max(d1));
    let mut start = p1.clone();
    let mut u0 = cold.to_vec();
    start
        .solve(&mut u0, w0, &Default::default())
        .with_context(|| format!("period-1 orbit at Omega = {w0} rad/s, the diagram's start"))?;
    let mut settings = BranchSettings::new(w0, w1).scales_for(&u0, start.layout());
    if preset == Preset::Paper {
        settings.stability = StabilitySettings::paper();
    }
    let disc1 = p1.discretisation();
    let diagram = cont::branches::diagram(
        start,
        &u0,
        |p| if p == 1 { disc1 } else { disc2 },
        2,
        &settings,
        &mut |_, _| {},
    )?;
    let mut p2 = p1.with(2, disc2)?;
    let mut found = orbits_at(&diagram, &mut p2, omega, &settings.stability)?;
    let stable = found.iter().filter(|f| f.stable).count();
    log::info!(
        "{} period-2 orbits at Omega = {omega} rad/s on the branches ({stable} stable)",
        found.len()
    );
    if found.is_empty() {
        crate::error::bail!(
            "no period-2 orbit at Omega = {omega} rad/s: no period-2 branch born at a \
             period-doubling point of period 1 passes through this speed"
        );
    }
    let count = found.len();
    let pick = found.iter().position(|f| f.stable).unwrap_or(0);
    Ok((p2, found.swap_remove(pick), (count, stable)))
}
