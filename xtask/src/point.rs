//! Building the wire form of one orbit.

use cont::stability::{cage_multipliers, StabilityReport};
use hb_core::newton::ErrorEstimate;
use hb_core::{Orbit, System};

use crate::wire::{nums, ComplexJson, ErrorJson, FloquetJson, Num, PointJson, Series};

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
pub fn point_json<S: System>(
    system: &S,
    orbit: &Orbit,
    stab: &StabilityReport,
    newton_iterations: usize,
    residual_norm: f64,
    error: Option<&ErrorEstimate>,
    cage: bool,
) -> PointJson {
    // Of the two copies of an even-period orbit shifted by half its period, report the one with
    // xc_1 <= 0 (model contract, section 2); the multipliers are the same for both.
    let mut orbit = orbit.clone();
    orbit.canonical_phase();
    let orbit = &orbit;
    let series = |d: usize| Series {
        mean: Num(orbit.mean(d)),
        cos: nums(&orbit.cos(d)),
        sin: nums(&orbit.sin(d)),
    };
    PointJson {
        period: None,
        harmonics: None,
        samples: None,
        omega: Num(orbit.omega),
        x: series(0),
        y: series(1),
        peak_x: Num(orbit.peak(0)),
        multipliers: complexes(&stab.multipliers.values),
        multipliers_cage: cage
            .then(|| complexes(&cage_multipliers(system, orbit, &stab.multipliers).values)),
        leading_modulus: Num(stab.multipliers.leading().norm()),
        stable: stab.stable(),
        floquet: FloquetJson {
            method: stab.label,
            method_difference: stab.method_difference.map(Num),
            accurate_error: stab.accurate_error.map(Num),
            accurate_steps: stab.accurate_steps,
            hsu_steps: stab.hsu_steps,
        },
        newton_iterations,
        residual_norm: Num(residual_norm),
        error_estimate: error.map(|e| ErrorJson {
            mean_relative: Num(e.mean),
            first_harmonic_relative: Num(e.first_harmonic),
            absolute: Num(e.absolute),
        }),
        arclength: None,
    }
}
