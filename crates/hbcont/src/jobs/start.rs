//! Starts where Newton fails from the static estimate: from the orbit the time domain
//! settles on, for the automatic discretisation's choice and a job's first orbit.

use crate::error::{Context, Result};
use cont::branches::{solve_with_fallback, BranchProblem, BranchSettings};
use cont::discretisation::{discretisation_for, discretisation_from, DiscretisationChoice};
use hb_core::models::Model;
use hb_core::Preset;
use sim::{Simulator, Until};

/// The discretisation of `model` at `omega` ([`discretisation_for`]); where its Newton solves
/// fail from the static estimate, started from the time domain's orbit.
///
/// # Errors
/// Both starts failed, with both reasons.
pub fn choose_discretisation(
    model: &Model,
    preset: Preset,
    omega: f64,
) -> Result<DiscretisationChoice> {
    let e = match discretisation_for(model, preset, omega) {
        Ok(c) => return Ok(c),
        Err(e) => e,
    };
    log::info!("the discretisation's start failed at Omega = {omega} ({e}); from the time domain");
    let (start, from) = time_domain_start(model, omega, 8, 64)
        .with_context(|| format!("choosing the discretisation at Omega = {omega}: {e}"))?;
    discretisation_from(model, preset, omega, &start, from).with_context(|| {
        format!("choosing the discretisation at Omega = {omega} (from the time domain; from the static estimate: {e})")
    })
}

/// The first orbit of `problem` at `lambda` from `cold` ([`solve_with_fallback`] within
/// `settings`' range); where that fails and `rescue` gives the model at `lambda` and its
/// Omega, from the time domain's orbit there.
///
/// # Errors
/// Every start failed, with the reasons.
pub fn first_orbit<P: BranchProblem>(
    problem: &mut P,
    cold: &[f64],
    lambda: f64,
    settings: &BranchSettings,
    rescue: Option<(&Model, f64)>,
) -> Result<Vec<f64>> {
    let e = match solve_with_fallback(problem, cold, lambda, settings) {
        Ok(u) => return Ok(u),
        Err(e) => e,
    };
    let Some((model, omega)) = rescue else {
        return Err(crate::error::Error::from(e));
    };
    log::info!("the start failed at {lambda} ({e}); from the time domain");
    let lay = problem.layout();
    let samples = (8 * lay.harmonics).max(64);
    let (u, from) = time_domain_start(model, omega, lay.harmonics, samples)
        .with_context(|| format!("{e}; from the time domain"))?;
    let mut u = hb_core::layout::rebase(&u, from, lay, 1);
    problem
        .solve(&mut u, lambda, &Default::default())
        .with_context(|| format!("from the time domain (from the static estimate: {e})"))?;
    Ok(u)
}

/// A start for Newton from the time domain: `model` integrated at `omega` from the static
/// estimate at rest until its Poincare points settle (the zones' settings: 300 periods grown
/// up to 3000), then one excitation period sampled at `samples` points (as many RK4 steps);
/// their Fourier coefficients up to `harmonics`, per dof, in the layout of period-1 orbits
/// (`hb_core::layout`). Where Newton does not converge from the static estimate (a softening
/// or stiffness-free model far from rest), the attractor the motion settles on does.
///
/// # Errors
/// A diverged integration, or one that does not settle within the cap.
pub fn time_domain_start(
    model: &Model,
    omega: f64,
    harmonics: usize,
    samples: usize,
) -> Result<(Vec<f64>, hb_core::Layout)> {
    let s = super::zones::SAMPLE_SETTINGS;
    let mut sim = Simulator::new(model, omega)?;
    let p = sim.poincare_until(
        0.0,
        &super::simulate::start_state(model),
        s.steps_per_period,
        s.transient,
        Until {
            min_periods: 32,
            max_periods: 32,
            ..s.until()
        },
    )?;
    if !p.settled {
        return Err(crate::error::Error::numerics(format!(
            "no time-domain start at Omega = {omega}: the motion did not settle within {} periods",
            p.transient_periods
        )));
    }
    let n = model.dofs.len();
    let h = sim.period() / samples as f64;
    let (mut y, mut t) = (p.state.clone(), p.t);
    let mut q = vec![vec![0.0; samples]; n];
    for i in 0..samples {
        for (d, qd) in q.iter_mut().enumerate() {
            qd[i] = y[d];
        }
        t = sim.rk4(t, &mut y, h, 1)?;
    }
    let layout = hb_core::Layout { ndof: n, harmonics };
    let mut plan = hb_core::AftPlan::new(n, harmonics, samples)?;
    let mut u = vec![0.0; layout.len()];
    let bl = layout.block();
    for (d, qd) in q.iter().enumerate() {
        plan.to_freq(qd, &mut u[d * bl..(d + 1) * bl]);
    }
    Ok((u, layout))
}
