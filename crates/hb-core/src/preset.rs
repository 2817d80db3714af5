//! Discretisation presets (model contract, section 6).
//!
//! * `paper`: the published discretisation, `H = 4` harmonics and `N = 16` samples per orbit
//!   period for period 1 and (as published, not embedding period 1) for period 2.
//! * `converged`: `H = 16` harmonics and `N = 1024` samples per ball-passage period for
//!   period 1, chosen from the convergence study in `docs/convergence.md` (mean and first harmonic
//!   converged to about 1e-7 relative (x), 1e-6 (y mean)); period `nu` uses `nu H` and `nu N` so that period 1 embeds
//!   exactly.

/// Harmonics and samples per orbit period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Discretisation {
    /// Harmonics `H` of the orbit's fundamental.
    pub harmonics: usize,
    /// Samples `N` per orbit period (`N > 2H`).
    pub samples: usize,
}

/// A named discretisation preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Preset {
    /// The published discretisation (not converged).
    Paper,
    /// The converged default.
    Converged,
}

/// Period-1 harmonics of the converged preset.
pub const CONVERGED_HARMONICS: usize = 16;
/// Period-1 samples of the converged preset.
pub const CONVERGED_SAMPLES: usize = 1024;

impl Preset {
    /// The discretisation for orbits of period `nu` (in ball passages).
    pub fn discretisation(self, period: usize) -> Discretisation {
        match self {
            Preset::Paper => Discretisation {
                harmonics: 4,
                samples: 16,
            },
            Preset::Converged => Discretisation {
                harmonics: CONVERGED_HARMONICS * period,
                samples: CONVERGED_SAMPLES * period,
            },
        }
    }
    /// The preset's name on the command line and in output files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Converged => "converged",
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = crate::HbError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(Preset::Paper),
            "converged" => Ok(Preset::Converged),
            other => Err(crate::HbError::InvalidParameter {
                field: "preset".into(),
                value: other.into(),
                allowed: "`paper` or `converged`".into(),
            }),
        }
    }
}
