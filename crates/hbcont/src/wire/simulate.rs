//! The documents of the time domain: `hbcont.simulation` and `hbcont.sweep`.

use super::{
    nums, Named, Num, PoincareJson, SimulationJson, SweepJson, SweepPoint, SCHEMA_VERSION,
};
use crate::jobs::simulate::{Simulation, Sweep, SweepBoth};

impl From<&Simulation> for SimulationJson {
    fn from(s: &Simulation) -> Self {
        let (p, period) = (&s.poincare, s.period);
        let n = s.dofs.len();
        SimulationJson {
            schema: "hbcont.simulation",
            schema_version: SCHEMA_VERSION,
            omega: Num(s.omega),
            transient_periods: p.transient_periods,
            settled: p.settled,
            sampled_periods: p.points.len(),
            steps_per_period: s.settings.steps_per_period,
            motion: s.motion.clone(),
            distinct_points: s.classified.distinct_points,
            curve_test: s.classified.curve_test.map(Num),
            lyapunov: Num(p.lyapunov),
            lyapunov_per_period: Num(p.lyapunov * period),
            lyapunov_error: p
                .lyapunov_error
                .is_finite()
                .then_some(Num(p.lyapunov_error)),
            lyapunov_target: Num(s
                .settings
                .lyapunov_absolute
                .max(s.settings.lyapunov_relative * p.lyapunov.abs())),
            lyapunov_target_met: p.target_met,
            lyapunov_monodromy: s.monodromy_exponent.map(Num),
            lyapunov_spectrum: s.lyapunov_spectrum.as_ref().map(|l| nums(l)),
            poincare: p
                .points
                .iter()
                .map(|v| {
                    let named = |off: usize| {
                        Named(
                            s.dofs
                                .iter()
                                .enumerate()
                                .map(|(i, d)| (d.clone(), Num(v[off + i])))
                                .collect(),
                        )
                    };
                    PoincareJson {
                        q: named(0),
                        qd: named(n),
                    }
                })
                .collect(),
            spectrum_frequency: nums(&s.spectrum.iter().map(|s| s.0).collect::<Vec<_>>()),
            spectrum_amplitude: nums(&s.spectrum.iter().map(|s| s.1).collect::<Vec<_>>()),
        }
    }
}

fn sweep_points(r: &Sweep) -> Vec<SweepPoint> {
    r.iter()
        .map(|(w, x, l, m, e, tr, st)| SweepPoint {
            omega: Num(*w),
            x: nums(x),
            lyapunov: Num(*l),
            lyapunov_error: e.is_finite().then_some(Num(*e)),
            transient_periods: *tr,
            settled: *st,
            motion: m.clone(),
        })
        .collect()
}

impl From<&SweepBoth> for SweepJson {
    fn from(s: &SweepBoth) -> Self {
        SweepJson {
            schema: "hbcont.sweep",
            schema_version: SCHEMA_VERSION,
            transient_periods: s.settings.transient,
            sampled_periods: s.settings.periods,
            steps_per_period: s.settings.steps_per_period,
            up: sweep_points(&s.up),
            down: sweep_points(&s.down),
        }
    }
}
