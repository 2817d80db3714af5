//! Building the wire form of one orbit.

use cont::stability::{cage_multipliers, StabilityReport};
use hb_core::newton::ErrorEstimate;
use hb_core::{Orbit, System};

use super::{nums, ComplexJson, ErrorJson, FloquetJson, Named, Num, PointJson, Series};

/// Peak per dof of an orbit.
pub fn peaks(dofs: &[String], orbit: &Orbit) -> Named<Num> {
    Named(
        dofs.iter()
            .enumerate()
            .map(|(d, n)| (n.clone(), Num(orbit.peak(d))))
            .collect(),
    )
}

/// Complex multipliers to JSON.
pub fn complexes(values: &[nalgebra::Complex<f64>]) -> Vec<ComplexJson> {
    values
        .iter()
        .map(|c| ComplexJson {
            re: Num(c.re),
            im: Num(c.im),
        })
        .collect()
}

/// The wire form of one solved, analysed orbit.
#[allow(clippy::too_many_arguments)]
pub fn point_json<S: System>(
    system: &S,
    dofs: &[String],
    parameter: f64,
    orbit: &Orbit,
    stab: &StabilityReport,
    newton_iterations: usize,
    residual_norm: f64,
    error: Option<&ErrorEstimate>,
    cage: bool,
) -> PointJson {
    // Of the two copies of an even-period orbit shifted by half its period, report the one with
    // first-dof c_1 <= 0 (model contract, section 2); the multipliers are the same for both.
    let mut orbit = orbit.clone();
    orbit.canonical_phase();
    let orbit = &orbit;
    let extremes = orbit.extremes();
    let cage_values = cage
        .then(|| cage_multipliers(system, orbit, &stab.multipliers))
        .flatten();
    let series = |d: usize| Series {
        mean: Num(orbit.mean(d)),
        cos: nums(&orbit.cos(d)),
        sin: nums(&orbit.sin(d)),
    };
    PointJson {
        period: None,
        harmonics: None,
        samples: None,
        aft: None,
        omega: Num(orbit.omega),
        parameter: Num(parameter),
        dofs: Named(
            dofs.iter()
                .enumerate()
                .map(|(d, n)| (n.clone(), series(d)))
                .collect(),
        ),
        peak: Named(
            dofs.iter()
                .zip(&extremes)
                .map(|(n, (_, hi))| (n.clone(), Num(*hi)))
                .collect(),
        ),
        amplitude: Named(
            dofs.iter()
                .zip(&extremes)
                .map(|(n, (lo, hi))| (n.clone(), Num(0.5 * (hi - lo))))
                .collect(),
        ),
        multipliers: complexes(&stab.multipliers.values),
        multipliers_cage: cage_values
            .as_ref()
            .map(|c| complexes(&c.multipliers.values)),
        multipliers_cage_periods: cage_values.as_ref().map(|c| c.cage_periods),
        leading_modulus: Num(stab.multipliers.leading().norm()),
        stable: stab.stable(),
        floquet: FloquetJson {
            method: stab.label,
            method_difference: stab.method_difference.map(Num),
            accurate_error: stab.accurate_error.map(Num),
            accurate_steps: stab.accurate_steps,
            hsu_steps: stab.hsu_steps,
            converged: stab.converged,
        },
        newton_iterations,
        residual_norm: Num(residual_norm),
        error_estimate: error.map(|e| ErrorJson {
            mean_relative: Num(e.mean),
            first_harmonic_relative: Num(e.first_harmonic),
            absolute: Num(e.absolute),
            above_target: false,
        }),
        arclength: None,
        tangent_parameter: None,
    }
}

impl From<&crate::jobs::solve::Solved> for PointJson {
    /// The point object of one solved orbit (what `solve --json` prints).
    fn from(s: &crate::jobs::solve::Solved) -> Self {
        let mut point = point_json(
            &s.model,
            &s.model.dofs,
            s.omega,
            &s.orbit,
            &s.stability,
            s.report.iterations,
            s.report.residual_norm,
            Some(&s.error),
            s.cage_multipliers,
        );
        point.period = Some(s.period);
        point.harmonics = Some(s.disc.harmonics);
        point.samples = Some(s.disc.samples);
        point.aft = Some(s.disc.aft.name());
        point
    }
}

/// The point object of one solved orbit as `solve --json` prints it.
///
/// # Errors
/// A non-finite number.
pub fn point_document(s: &crate::jobs::solve::Solved) -> crate::error::Result<String> {
    Ok(serde_json::to_string_pretty(&PointJson::from(s))? + "\n")
}
