//! One periodic orbit at one Omega: typed results, no files.

use anyhow::{Context, Result};
use cont::branches::{orbits_at, solve_with_fallback, BranchSettings, HbProblem, OrbitOnBranch};
use cont::discretisation::discretisation_for;
use cont::stability::{orbit_stability, StabilityReport, StabilitySettings};
use hb_core::models::Model;
use hb_core::newton::{self, ErrorEstimate, NewtonReport};
use hb_core::{Discretisation, HarmonicBalance, Orbit, Preset};

/// What to solve.
#[derive(Debug, Clone)]
pub struct Request {
    /// The model.
    pub model: Model,
    /// Cage speed (rad/s).
    pub omega: f64,
    /// Orbit period in excitation periods: 1 or 2.
    pub period: usize,
    /// Discretisation preset.
    pub preset: Preset,
    /// Period-1 harmonics instead of the preset's (period 2 uses twice as many).
    pub harmonics: Option<usize>,
    /// Period-1 samples instead of the preset's (period 2 uses twice as many).
    pub samples: Option<usize>,
    /// The AFT instead of the discretisation's.
    pub aft: Option<hb_core::Aft>,
}

/// Models with more dofs than this take the large-model path: the balance condensed onto the
/// elements' dofs ([`hb_core::Condensed`]) and the leading multipliers by
/// Arnoldi ([`cont::large`]). Up to it, the dense balance and the full monodromy matrix
/// (fixed-size Magnus and Hsu, which stop at 10 dofs).
pub const LARGE_DOFS: usize = 10;

/// The orbit with its stability and error estimate.
pub struct Solved {
    /// The model.
    pub model: Model,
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
/// of a diagram over a range that contains `omega` (the model's range, widened by 10 %).
///
/// # Errors
/// Newton failure with its numbers, or no period-2 orbit at `omega`.
pub fn solve(req: &Request) -> Result<Solved> {
    if req.model.dofs.len() > LARGE_DOFS {
        return solve_large(req);
    }
    let omega = req.omega;
    let mut choice = discretisation_for(&req.model, req.preset, omega)
        .with_context(|| format!("choosing the discretisation at Omega = {omega}"))?;
    if let Some(aft) = req.aft {
        choice = choice.with_aft(aft);
    }
    let mut disc1 = choice.period1();
    disc1.harmonics = req.harmonics.unwrap_or(disc1.harmonics);
    disc1.samples = req.samples.unwrap_or(disc1.samples);
    let disc2 = if req.harmonics.is_some() || req.samples.is_some() {
        Discretisation {
            harmonics: 2 * disc1.harmonics,
            samples: 2 * disc1.samples,
            ..disc1
        }
    } else {
        choice.period(2, req.preset)
    };
    let stability = match req.preset {
        Preset::Paper => StabilitySettings::paper(),
        Preset::Converged => StabilitySettings::accurate(),
    };
    let hb1 = HarmonicBalance::new(req.model.clone(), 1, disc1)?;
    let cold = hb1.system().cold_start(hb1.layout());
    let mut problem = HbProblem::in_omega(hb1);
    let mut u1 = solve_with_fallback(
        &mut problem,
        &cold,
        omega,
        &BranchSettings::new(omega / 2.0, omega * 2.0),
    )
    .context("period-1 orbit")?;
    let mut hb1 = problem.hb;
    let report1 =
        newton::solve(&mut hb1, &mut u1, omega, &Default::default()).context("period-1 orbit")?;
    let (hb, u, report, coexisting) = if req.period == 1 {
        (hb1, u1, report1, (1, 0))
    } else {
        let (hb2, o, coexisting) = period_two(&hb1, omega, disc2, req.preset)?;
        (hb2, o.u, o.report, coexisting)
    };
    let orbit = newton::orbit(&hb, &u, omega);
    let stability = orbit_stability(hb.system(), &orbit, &stability)?;
    let error = newton::error_estimate(&hb, &u, omega)?;
    Ok(Solved {
        period: hb.period(),
        disc: hb.discretisation(),
        model: hb.system().clone(),
        report,
        orbit,
        stability,
        error,
        coexisting,
    })
}

/// The large-model path of [`solve`] (period 1, the preset's discretisation or the one asked
/// for): Newton on the condensed balance from its static cold start, the whole model's orbit
/// expanded, the leading multipliers by Arnoldi under the acceptance rule, and the error
/// estimate on the condensed balance with the samples doubled, or the harmonics with the
/// event-driven AFT (the nonlinear dofs' coefficients; the linear ones follow from them
/// exactly).
fn solve_large(req: &Request) -> Result<Solved> {
    let omega = req.omega;
    if req.period != 1 {
        anyhow::bail!(
            "--period {} for a model of {} dofs: the large-model path (more than {LARGE_DOFS} \
             dofs) solves period 1 only so far",
            req.period,
            req.model.dofs.len()
        );
    }
    let mut disc = req.preset.discretisation(1);
    if let Some(aft) = req.aft {
        disc = disc.with_aft(aft);
    }
    disc.harmonics = req.harmonics.unwrap_or(disc.harmonics);
    disc.samples = req.samples.unwrap_or(disc.samples);
    let mut cond = hb_core::Condensed::new(&req.model, 1, disc)?;
    log::info!(
        "large-model path: {} dofs condensed onto {} (bandwidths {:?})",
        req.model.dofs.len(),
        cond.dofs().len(),
        cond.bandwidths()
    );
    let mut p = cond.cold_start()?;
    let report = newton::solve(&mut cond, &mut p, omega, &Default::default())
        .context("period-1 orbit (condensed)")?;
    let coeffs = cond.expand(&p, omega)?;
    let orbit = Orbit {
        omega,
        period: 1,
        layout: cond.full_layout(),
        coeffs,
        rho: cond.local().rho(),
    };
    let settings = cont::large::LargeStability {
        tolerance: StabilitySettings::accurate().multiplier_tolerance,
        ..Default::default()
    };
    let lead = cont::large::leading_multipliers(&cond, &p, omega, &settings)?;
    let events = cond.local().event_quadrature().is_some();
    let mut fine =
        hb_core::Condensed::new(&req.model, 1, newton::refined_discretisation(disc, events))?;
    let error = newton::error_estimate_on(&mut fine, cond.layout(), &p, omega)?;
    Ok(Solved {
        model: req.model.clone(),
        period: 1,
        disc,
        report,
        orbit,
        stability: lead.report(),
        error,
        coexisting: (1, 0),
    })
}

/// The period-2 orbits at `omega` on the diagram's period-2 branches; the first stable one.
fn period_two(
    hb1: &HarmonicBalance<Model>,
    omega: f64,
    disc2: Discretisation,
    preset: Preset,
) -> Result<(HarmonicBalance<Model>, OrbitOnBranch, (usize, usize))> {
    let (d0, d1) = hb1.system().omega_range.unwrap_or((480.0, 1000.0));
    let (w0, w1) = ((0.9 * omega).min(d0), (1.1 * omega).max(d1));
    let mut hb = hb1.clone();
    let mut u0 = hb.system().cold_start(hb.layout());
    newton::solve(&mut hb, &mut u0, w0, &Default::default())
        .with_context(|| format!("period-1 orbit at Omega = {w0} rad/s, the diagram's start"))?;
    let mut settings = BranchSettings::new(w0, w1).scales_for(&u0, hb.layout());
    if preset == Preset::Paper {
        settings.stability = StabilitySettings::paper();
    }
    let diagram = cont::branches::diagram(
        HbProblem::in_omega(hb),
        &u0,
        |p| if p == 1 { hb1.discretisation() } else { disc2 },
        2,
        &settings,
        &mut |_, _| {},
    )?;
    let mut p2 = HbProblem::in_omega(hb1.with(2, disc2)?);
    let mut found = orbits_at(&diagram, &mut p2, omega, &settings.stability)?;
    let stable = found.iter().filter(|f| f.stable).count();
    log::info!(
        "{} period-2 orbits at Omega = {omega} rad/s on the branches ({stable} stable)",
        found.len()
    );
    if found.is_empty() {
        anyhow::bail!(
            "no period-2 orbit at Omega = {omega} rad/s: no period-2 branch born at a \
             period-doubling point of period 1 passes through this speed"
        );
    }
    let count = found.len();
    let pick = found.iter().position(|f| f.stable).unwrap_or(0);
    Ok((p2.hb, found.swap_remove(pick), (count, stable)))
}
