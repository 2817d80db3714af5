//! The versioned wire format of the output files (`hbcont.diagram`, `hbcont.branch`) and of
//! `solve --json`. Library structs never leak here; every number goes through [`Num`], which
//! refuses to serialise a non-finite value.

use std::borrow::Cow;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::{Serialize, Serializer};

mod branches;
mod chart;
mod point;
mod simulate;
pub use branches::{diagram_documents, diagram_files, files_of};
pub use chart::{chart_document, chart_json, curve_end_label};
pub use point::{complexes, peaks, point_document, point_json};

/// Version of the diagram and branch schemas (and of `solve --json`): 2 carries the dofs by
/// name (`dofs`, `peak`, `amplitude`) and the continuation `parameter`.
pub const SCHEMA_VERSION: u32 = 2;

/// Values per dof name, serialised as a JSON object in the model's dof order.
#[derive(Debug, Clone)]
pub struct Named<T>(pub Vec<(String, T)>);

impl<T: Serialize> Serialize for Named<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// A finite `f64`; serialising a NaN or an infinity is an error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f64(self.0)
        } else {
            Err(serde::ser::Error::custom(format!(
                "refusing to write the non-finite number {}",
                self.0
            )))
        }
    }
}

impl JsonSchema for Num {
    fn schema_name() -> Cow<'static, str> {
        "Num".into()
    }
    fn inline_schema() -> bool {
        true
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({ "type": "number", "description": "a finite number (never NaN or infinite)" })
    }
}

impl<T: JsonSchema> JsonSchema for Named<T> {
    fn schema_name() -> Cow<'static, str> {
        format!("Named_{}", T::schema_name()).into()
    }
    fn inline_schema() -> bool {
        true
    }
    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "type": "object",
            "description": "one value per dof name, in the model's dof order",
            "additionalProperties": generator.subschema_for::<T>()
        })
    }
}

/// Wraps a slice of numbers.
pub fn nums(v: &[f64]) -> Vec<Num> {
    v.iter().copied().map(Num).collect()
}

/// One dof's Fourier coefficients (m): `q = mean + sum cos[k-1] cos(k w t) + sin[k-1] sin(k w t)`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Series {
    /// Mean (m).
    pub mean: Num,
    /// Cosine coefficients of harmonics 1..=harmonics (m).
    pub cos: Vec<Num>,
    /// Sine coefficients of harmonics 1..=harmonics (m).
    pub sin: Vec<Num>,
}

/// A complex number.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ComplexJson {
    /// Real part.
    pub re: Num,
    /// Imaginary part.
    pub im: Num,
}

/// A-posteriori discretisation error of the HB solution.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ErrorJson {
    /// Largest relative change of a mean when harmonics and samples are doubled.
    pub mean_relative: Num,
    /// Largest relative change of a first-harmonic amplitude under the same refinement.
    pub first_harmonic_relative: Num,
    /// Largest absolute change of any coefficient (m).
    pub absolute: Num,
    /// `absolute` over the largest coefficient exceeds the automatic discretisation's target
    /// (present only then, on branch points; `notes` names where).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub above_target: bool,
}

/// How the multipliers were computed, and their error bars.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FloquetJson {
    /// `"hsu"`, `"magnus4"` or `"magnus6"`: the method of `multipliers` (the full monodromy
    /// matrix); `"arnoldi-sdirk3"` for models of more than 10 dofs: the leading multipliers
    /// only, by Arnoldi on the monodromy action, each action an L-stable SDIRK3 integration of
    /// the variational equation extrapolated to order 5 (`accurate_error` its estimate,
    /// `accurate_steps` its finest step count).
    #[schemars(extend("enum" = ["hsu", "magnus4", "magnus6", "arnoldi-sdirk3"]))]
    pub method: &'static str,
    /// Largest distance between the Hsu and Magnus multipliers (the stability error bar).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method_difference: Option<Num>,
    /// The Magnus multipliers' own error estimate (Richardson step doubling).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accurate_error: Option<Num>,
    /// Magnus steps over the orbit's period.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accurate_steps: Option<usize>,
    /// Hsu steps over the orbit's period.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hsu_steps: Option<usize>,
    /// Whether the Magnus multipliers met the acceptance rule (`accurate_error` at most 1e-7
    /// after up to two refinements); `true` when only Hsu's were computed. Special points are
    /// located only between converged points.
    pub converged: bool,
}

/// One point of a branch (and the output of `solve --json`, with `period`, `harmonics`,
/// `samples` added).
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PointJson {
    /// Orbit period in ball passages (`solve --json` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub period: Option<usize>,
    /// Harmonics (`solve --json` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub harmonics: Option<usize>,
    /// Samples per orbit period (`solve --json` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// The AFT, `sampled` or `events` (`solve --json` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(extend("enum" = ["sampled", "events"]))]
    pub aft: Option<&'static str>,
    /// The excitation frequency Omega.
    pub omega: Num,
    /// The continuation parameter's value (equal to `omega` when continuing in Omega).
    pub parameter: Num,
    /// Fourier coefficients per dof.
    pub dofs: Named<Series>,
    /// Maximum over one period per dof.
    pub peak: Named<Num>,
    /// `(max - min) / 2` over one period per dof.
    pub amplitude: Named<Num>,
    /// All four multipliers over the orbit's minimal period, modulus descending.
    pub multipliers: Vec<ComplexJson>,
    /// Multipliers over the cage period 2 pi / Omega, or over the least common multiple of the
    /// cage and orbit periods when the cage period is not a whole number of orbit periods (only
    /// with `--cage-multipliers`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub multipliers_cage: Option<Vec<ComplexJson>>,
    /// How many cage periods `multipliers_cage` spans (1, or 2 for period 2 with an odd number of
    /// balls; only with `--cage-multipliers`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub multipliers_cage_periods: Option<usize>,
    /// Modulus of the leading multiplier.
    pub leading_modulus: Num,
    /// All multipliers strictly inside the unit circle.
    pub stable: bool,
    /// Floquet method and error bars.
    pub floquet: FloquetJson,
    /// Newton (corrector) iterations.
    pub newton_iterations: usize,
    /// Max-norm of the HB residual at the point (N).
    pub residual_norm: Num,
    /// A-posteriori discretisation error (only where computed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_estimate: Option<ErrorJson>,
    /// Pseudo-arclength from the branch's first point (scaled units; branches only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arclength: Option<Num>,
    /// The parameter's component of the unit continuation tangent in the scaled coordinates,
    /// oriented along the branch (branches only): the fold test function, which changes sign
    /// at every fold.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tangent_parameter: Option<Num>,
}

/// A branch file.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BranchJson {
    /// `"hbcont.branch"`.
    #[schemars(extend("const" = "hbcont.branch"))]
    pub schema: &'static str,
    /// Schema version.
    #[schemars(extend("const" = 2))]
    pub schema_version: u32,
    /// The run that wrote the file: 16 hexadecimal digits hashed from every file of the run
    /// (diagram.json and its branch files, each with this field as 16 zeros), the same in
    /// diagram.json and in every branch file it lists. Files of one folder with different ids
    /// come from two runs (a reader that opened them one by one while another run replaced
    /// the folder); the same command gives the same id.
    #[schemars(regex(pattern = r"^[0-9a-f]{16}$"))]
    pub run_id: String,
    /// Branch id.
    pub id: String,
    /// Period in ball passages.
    pub period: usize,
    /// Harmonics of `omega_f`.
    pub harmonics: usize,
    /// Samples per orbit period.
    pub samples: usize,
    /// The fundamental's definition.
    pub fundamental: String,
    /// Why the continuation stopped.
    pub termination: String,
    /// Points in continuation order.
    pub points: Vec<PointJson>,
}

/// The model: its name, file and definition (the file's JSON, Matrix Market inlined).
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelJson {
    /// The model's name.
    pub name: String,
    /// The model file as given on the command line.
    pub file: String,
    /// The file's content.
    pub definition: serde_json::Value,
}

/// Settings recorded in the diagram.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SettingsJson {
    /// Discretisation preset.
    #[schemars(extend("enum" = ["paper", "converged"]))]
    pub preset: &'static str,
    /// Lower end of the Omega range (rad/s).
    pub omega_min: Num,
    /// Upper end of the Omega range (rad/s).
    pub omega_max: Num,
    /// Highest period followed.
    pub max_period: usize,
    /// Period-1 harmonics.
    pub harmonics_p1: usize,
    /// Period-1 samples per ball passage.
    pub samples_p1: usize,
    /// The AFT: `sampled` (FFT on the samples) or `events` (quadrature between the contact
    /// instants; the samples then only carry the excitation).
    #[schemars(extend("enum" = ["sampled", "events"]))]
    pub aft: &'static str,
    /// Floquet method of the reported multipliers.
    #[schemars(extend("enum" = ["hsu", "magnus4", "magnus6"]))]
    pub floquet_method: &'static str,
    /// Location tolerance of special points in the continuation parameter.
    pub omega_tolerance: Num,
    /// `"omega"` or the JSON pointer of the continuation parameter.
    pub parameter: String,
    /// The fixed Omega when continuing in another parameter.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega: Option<Num>,
    /// How the period-1 discretisation was chosen: `preset` (the preset's values),
    /// `given` (`--harmonics` and `--samples`), `auto` (from the error estimate, target met)
    /// or `auto-target-not-met`.
    #[schemars(extend("enum" = ["preset", "given", "auto", "auto-target-not-met"]))]
    pub discretisation: &'static str,
    /// The target of the relative discretisation error (`auto` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discretisation_target: Option<Num>,
    /// Range of the continuation parameter.
    pub parameter_min: Num,
    /// Range of the continuation parameter.
    pub parameter_max: Num,
}

/// One branch in the diagram index.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BranchRef {
    /// Branch id.
    pub id: String,
    /// Period in ball passages.
    pub period: usize,
    /// File name in the output folder.
    pub file: String,
    /// Special point the branch was switched from, or null.
    pub parent: Option<String>,
}

/// A special point.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpecialJson {
    /// Id, for example `pd-1`.
    pub id: String,
    /// `"fold"`, `"bp"`, `"pd"` or `"ns"`.
    #[schemars(extend("enum" = ["fold", "bp", "pd", "ns"]))]
    pub kind: &'static str,
    /// Branch it lies on.
    pub branch: String,
    /// The excitation frequency Omega.
    pub omega: Num,
    /// The continuation parameter's value.
    pub parameter: Num,
    /// The critical multiplier.
    pub multiplier: ComplexJson,
    /// Argument of the critical multiplier (rad), NS points only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle: Option<Num>,
    /// Whether the point was located to `omega_tolerance`.
    pub located: bool,
    /// Location tolerance in Omega (rad/s).
    pub omega_tolerance: Num,
    /// The discretisation error of `parameter`: its first-order shift when the orbit is
    /// refined to twice the harmonics and twice the samples (absent for branch points and for
    /// folds in a model parameter).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameter_error: Option<Num>,
    /// Peak per dof at the point.
    pub peak: Named<Num>,
    /// Branch switched onto from this point, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub child: Option<String>,
    /// Why switching from this PD point failed (it then has no `child`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch_error: Option<String>,
}

/// An orbit stable over a zone.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct StableJson {
    /// Its branch.
    pub branch: String,
    /// Its period.
    pub period: usize,
}

/// A time-domain sample inside a danger zone.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ZoneSampleJson {
    /// The speed (rad/s).
    pub omega: Num,
    /// The class of motion (as `simulate` reports it).
    pub motion: String,
    /// The largest Lyapunov exponent (1/s).
    pub lyapunov: Num,
    /// Its error (1/s; absent below 4 sampled periods).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lyapunov_error: Option<Num>,
}

/// An interval of the continuation parameter with the same stable HB orbits throughout.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ZoneJson {
    /// Start of the interval.
    pub from: Num,
    /// End of the interval.
    pub to: Num,
    /// The stable HB orbits there; empty in a danger zone.
    pub stable: Vec<StableJson>,
    /// With `--zones`, in a danger zone: what the time domain does at speeds spread evenly
    /// inside it and at those of the window-edge bisections, by speed.
    pub samples: Vec<ZoneSampleJson>,
    /// With `--zones`, in a danger zone: the chaotic windows among the samples, each edge
    /// bracketed to `--zone-resolution`.
    pub windows: Vec<WindowJson>,
}

/// An interval of one class of time-domain motion inside a danger zone.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct WindowJson {
    /// The class (`chaotic`).
    pub motion: &'static str,
    /// Bracket of the lower edge: the last speed sampled outside the window (or the zone's
    /// edge) and the first inside, at most `--zone-resolution` apart.
    pub from: [Num; 2],
    /// Bracket of the upper edge: the last speed inside and the first outside.
    pub to: [Num; 2],
}

/// Something the diagram lacks, and why.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ProblemJson {
    /// The branch concerned, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub branch: Option<String>,
    /// The special point concerned, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub special: Option<String>,
    /// The parameter interval no period-1 orbit covers, for a gap.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap: Option<[Num; 2]>,
    /// What is missing and why.
    pub reason: String,
}

/// The diagram index.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagramJson {
    /// `"hbcont.diagram"`.
    #[schemars(extend("const" = "hbcont.diagram"))]
    pub schema: &'static str,
    /// Schema version.
    #[schemars(extend("const" = 2))]
    pub schema_version: u32,
    /// The run that wrote the file: 16 hexadecimal digits hashed from every file of the run
    /// (diagram.json and its branch files, each with this field as 16 zeros), the same in
    /// diagram.json and in every branch file it lists. Files of one folder with different ids
    /// come from two runs (a reader that opened them one by one while another run replaced
    /// the folder); the same command gives the same id.
    #[schemars(regex(pattern = r"^[0-9a-f]{16}$"))]
    pub run_id: String,
    /// The model.
    pub model: ModelJson,
    /// The dof names.
    pub dofs: Vec<String>,
    /// Settings.
    pub settings: SettingsJson,
    /// Branches.
    pub branches: Vec<BranchRef>,
    /// Special points.
    pub special_points: Vec<SpecialJson>,
    /// Whether the diagram is complete: period 1 covers the range, every branch ended on its
    /// own (range bound, return to its parent, closed loop, joined), every PD point of a followed
    /// period has its branch. Otherwise `problems` says what is missing.
    pub complete: bool,
    /// What is missing, with reasons (empty when complete).
    pub problems: Vec<ProblemJson>,
    /// What a reader should know that does not make the diagram incomplete (points with
    /// unconverged multipliers, marked `floquet.converged: false`).
    pub notes: Vec<String>,
    /// The zones covering the whole range: each interval with the HB orbits stable there
    /// (period and branch); where none is, a danger zone, with time-domain samples when asked
    /// for (`--zones`).
    pub zones: Vec<ZoneJson>,
}

// ---------------------------------------------------------------------------------------------
// The time domain: `simulate --json` (`hbcont.simulation`) and `sweep.json` (`hbcont.sweep`).

/// One Poincare point: positions and velocities per dof.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoincareJson {
    /// Positions.
    pub q: Named<Num>,
    /// Velocities.
    pub qd: Named<Num>,
}

/// The output of `simulate --json`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimulationJson {
    /// `"hbcont.simulation"`.
    pub schema: &'static str,
    /// Schema version.
    pub schema_version: u32,
    /// The excitation frequency Omega (rad/s).
    pub omega: Num,
    /// Transient periods used: `--transient`, grown in windows of 32 until the last two
    /// windows of Poincare points agree, up to `--max-transient`.
    pub transient_periods: usize,
    /// Whether the transient ended settled (else it ended at `--max-transient`).
    pub settled: bool,
    /// Sampled periods.
    pub sampled_periods: usize,
    /// RK4 steps per period.
    pub steps_per_period: usize,
    /// `period-1`, `period-2`, ..., `quasi-periodic`, `chaotic`, `unsettled` or
    /// `unclassified`.
    pub motion: String,
    /// Evidence of the class: distinct Poincare points (up to 64, within 1e-6 of the state's
    /// scale).
    pub distinct_points: usize,
    /// Evidence of the class for motion that does not repeat: the closed-curve test value
    /// (below 0.1: the points lie on a closed curve; about 1/3: they fill an area).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub curve_test: Option<Num>,
    /// Largest Lyapunov exponent (1/s).
    pub lyapunov: Num,
    /// Largest Lyapunov exponent per ball-passage period (dimensionless).
    pub lyapunov_per_period: Num,
    /// Statistical error of `lyapunov` (1/s): the standard error by batch means over 16
    /// blocks of the sampled periods; absent below 4 sampled periods.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lyapunov_error: Option<Num>,
    /// The error target `max(absolute, relative |lyapunov|)` (1/s) the run sampled towards.
    pub lyapunov_target: Num,
    /// Whether the error met its target before the cap `max_periods` (else `sampled_periods`
    /// is the cap).
    pub lyapunov_target_met: bool,
    /// For a settled periodic motion of k periods, the exact exponent beside the sampled one:
    /// `ln |mu_1| / (k T)` from the monodromy of the settled orbit (1/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lyapunov_monodromy: Option<Num>,
    /// With `--spectrum`: all `2 n` exponents (1/s, descending) over as many periods as were
    /// sampled, from the final state (QR re-orthonormalised every period). They sum to the mean
    /// trace of the first-order matrix, `-trace(M^-1 C)` when no force depends on velocities.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lyapunov_spectrum: Option<Vec<Num>>,
    /// Poincare points, once per ball passage.
    pub poincare: Vec<PoincareJson>,
    /// Amplitude spectrum of x over the sampled periods: angular frequencies (rad/s) up to
    /// 4 Omega_vc, and one-sided amplitudes (m).
    pub spectrum_frequency: Vec<Num>,
    /// Amplitudes matching `spectrum_frequency` (m).
    pub spectrum_amplitude: Vec<Num>,
}

/// One speed of a sweep.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepPoint {
    /// The excitation frequency Omega (rad/s).
    pub omega: Num,
    /// Poincare samples of x (m).
    pub x: Vec<Num>,
    /// Largest Lyapunov exponent (1/s).
    pub lyapunov: Num,
    /// Its statistical error (1/s, batch means; absent below 4 sampled periods).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lyapunov_error: Option<Num>,
    /// Transient periods used at this speed (grown until settled).
    pub transient_periods: usize,
    /// Whether the transient ended settled.
    pub settled: bool,
    /// Kind of motion.
    pub motion: String,
}

/// The output `sweep.json`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepJson {
    /// `"hbcont.sweep"`.
    pub schema: &'static str,
    /// Schema version.
    pub schema_version: u32,
    /// Transient periods per speed.
    pub transient_periods: usize,
    /// Sampled periods per speed.
    pub sampled_periods: usize,
    /// RK4 steps per period.
    pub steps_per_period: usize,
    /// Increasing speed, each starting from the last state of the previous one.
    pub up: Vec<SweepPoint>,
    /// Decreasing speed, likewise.
    pub down: Vec<SweepPoint>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_numbers_are_refused_at_write_time() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let s = Series {
                mean: Num(1.0),
                cos: nums(&[0.5, bad]),
                sin: vec![],
            };
            let err = serde_json::to_string(&s).unwrap_err().to_string();
            assert!(err.contains("non-finite"), "{err}");
            assert!(super::to_json(&s).is_err());
        }
        assert_eq!(serde_json::to_string(&Num(2.5e-5)).unwrap(), "0.000025");
    }
}

/// `chart.json` (`hbcont.chart`, version 1): fold and period-doubling curves in the
/// (Omega, parameter) plane.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ChartJson {
    /// `hbcont.chart`.
    pub schema: &'static str,
    /// 1.
    pub schema_version: u32,
    /// The model.
    pub model: ModelJson,
    /// The parameter's JSON pointer.
    pub parameter: String,
    /// Its value in the model (where the curves start, from the diagram there).
    pub value: Num,
    /// The settings.
    pub settings: ChartSettingsJson,
    /// The curves.
    pub curves: Vec<CurveJson>,
    /// The stability regions, sampled at `settings.regions` levels of the parameter (one
    /// diagram each): at each level, the Omega intervals where no period-1 orbit is stable and
    /// where no followed orbit (period 1 or 2) is.
    pub regions: Vec<RegionJson>,
    /// The codimension-2 points found on the curves, with their critical multipliers:
    /// `turning` (a curve turns in the parameter: beyond it, in the direction it turns from,
    /// the curve's instability does not exist at any Omega of the window; on a fold curve
    /// where two folds merge: the cusp of a hysteresis), the resonances, fold-flips and
    /// corners (see `kind`).
    pub codim2: Vec<Codim2Json>,
}

/// The settings of a chart.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ChartSettingsJson {
    /// The parameter's window.
    pub parameter_min: Num,
    /// The parameter's window.
    pub parameter_max: Num,
    /// The Omega window.
    pub omega_min: Num,
    /// The Omega window.
    pub omega_max: Num,
    /// The discretisation preset.
    pub preset: &'static str,
    /// Highest period of the diagram whose points are followed.
    pub max_period: usize,
    /// Location tolerance of the turning points in the parameter.
    pub parameter_tolerance: Num,
    /// Levels at which the stability regions are sampled.
    pub regions: usize,
    /// Levels of Omega at which the model was continued in the parameter to seed curves
    /// (`--omega-levels`).
    pub omega_levels: usize,
}

/// The stability regions at one level of the parameter.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct RegionJson {
    /// The level.
    pub parameter: Num,
    /// The band it stands for (the distance between levels).
    pub height: Num,
    /// Omega intervals where no period-1 orbit is stable.
    pub no_stable_period_1: Vec<[Num; 2]>,
    /// Omega intervals where no followed orbit is stable (the danger zones).
    pub no_stable: Vec<[Num; 2]>,
}

/// One curve of a chart.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct CurveJson {
    /// `fold-c1`, `pd-c2`, ...
    pub id: String,
    /// `fold`, `pd` or `ns`.
    pub kind: &'static str,
    /// The period of its orbits (ball passages).
    pub period: usize,
    /// The special points of the diagram at the model's value on this curve (empty for an
    /// instability absent there).
    pub through: Vec<String>,
    /// Where it was started: a special point of the diagram at the model's value, or, for an
    /// instability absent there, of the diagram at a region level.
    pub start: CurveStartJson,
    /// Its points in order along the curve.
    pub points: Vec<CurvePointJson>,
    /// Why its two ends ended.
    pub ends: [String; 2],
    /// Its points located exactly at the `--at` values, in order along the curve.
    pub at: Vec<CurvePointJson>,
}

/// Where a curve was started.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct CurveStartJson {
    /// The parameter.
    pub parameter: Num,
    /// Omega (rad/s).
    pub omega: Num,
}

/// A point of a curve.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct CurvePointJson {
    /// Omega (rad/s).
    pub omega: Num,
    /// The parameter.
    pub parameter: Num,
    /// The critical multiplier over the orbit's period: nearest `+1` (fold), `-1` (PD), or
    /// the complex one on the unit circle (NS).
    pub multiplier: ComplexJson,
    /// The critical pair's angle `|arg mu|` (rad), for a complex multiplier (NS curves).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle: Option<Num>,
}

/// A codimension-2 point of a chart.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct Codim2Json {
    /// `turning`; `resonance-1:1` .. `resonance-1:4` (a strong resonance on an NS curve:
    /// the pair's angle passes 2 pi / 3 or pi / 2, or the pair becomes real at +1 or -1,
    /// which ends the curve, located where half the pair's trace crosses +1 or -1; a 1:2
    /// also on the PD curve it meets, where a second multiplier crosses -1; a 1:1 also on a
    /// fold curve, where a second multiplier crosses +1); `fold-flip` (a multiplier crosses
    /// -1 on a fold curve: where `det(M + I)` changes sign, located on the curve);
    /// `degenerate-pd` (a GPD point: the orbits of a period-2 fold curve become period-1
    /// orbits at a PD of those, which changes there from super- to subcritical; the fold
    /// curve ends there); `corner` (a PD or NS
    /// curve crosses a kink of its test function, where a contact appears or vanishes along
    /// the orbit, a grazing, and its direction jumps; given at the last point before the
    /// kink, `located` false; a corner where the curve turns back in the parameter is also a
    /// `turning` point).
    pub kind: String,
    /// The curve it lies on.
    pub curve: String,
    /// Omega (rad/s).
    pub omega: Num,
    /// The parameter.
    pub parameter: Num,
    /// Whether its location met the tolerance.
    pub located: bool,
    /// The critical multipliers of the orbit there: nearest `+1` on a fold curve, nearest
    /// `-1` on a PD curve, the complex pair nearest the unit circle on an NS curve; at a
    /// fold-flip the one nearest `+1` and the one nearest `-1`; at a 1:1 or 1:2 resonance
    /// the two nearest `+1` or `-1`.
    pub multipliers: Vec<ComplexJson>,
    /// At a `corner`, with the event-driven AFT: the number of switching instants (contacts
    /// gained or lost) along the orbit at the last point before it and at the first point
    /// beyond it; they differ where a contact appears or vanishes (a grazing).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switching_instants: Option<[usize; 2]>,
}

/// Serialises `value` as pretty JSON with a trailing newline; fails on a non-finite number.
///
/// # Errors
/// When a number is not finite.
pub fn to_json<T: serde::Serialize>(value: &T) -> crate::error::Result<Vec<u8>> {
    use crate::error::Context;
    let mut v = serde_json::to_vec_pretty(value).context("serialising output")?;
    v.push(b'\n');
    Ok(v)
}

/// The run id's value while the files are serialised, replaced by [`stamp_run_id`].
pub const RUN_ID_BLANK: &str = "0000000000000000";

/// Gives every file of a run (serialised with [`RUN_ID_BLANK`] as its `run_id`) the run's id:
/// FNV-1a (64 bits) of all their bytes in order, as 16 hexadecimal digits, written in place.
///
/// # Errors
/// When a file has no blank `run_id` field.
pub fn stamp_run_id(files: &mut [(String, Vec<u8>)]) -> crate::error::Result<()> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (_, bytes) in files.iter() {
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    let id = format!("{h:016x}");
    let field = format!("\"run_id\": \"{RUN_ID_BLANK}\"");
    for (path, bytes) in files.iter_mut() {
        let at = bytes
            .windows(field.len())
            .position(|w| w == field.as_bytes())
            .ok_or_else(|| crate::error::input!("`{path}` has no run_id to stamp"))?;
        let start = at + field.len() - 1 - RUN_ID_BLANK.len();
        bytes[start..start + RUN_ID_BLANK.len()].copy_from_slice(id.as_bytes());
    }
    Ok(())
}
