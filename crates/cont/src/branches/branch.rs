//! What a followed branch is made of: its points, special points, end, timings and settings.

use hb_core::{Discretisation, Orbit};
use nalgebra::Complex;

use crate::engine::{self, Point};
use crate::stability::{StabilityReport, StabilitySettings};
use crate::ContError;

/// Kinds of special points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SpecialKind {
    /// Fold (limit point): the tangent's `Omega` component changes sign.
    Fold,
    /// Branch point: the bordered determinant changes sign.
    BranchPoint,
    /// Period doubling: a real multiplier crosses -1.
    PeriodDoubling,
    /// Neimark-Sacker: a complex pair crosses the unit circle.
    NeimarkSacker,
}

impl SpecialKind {
    /// The label of the output files: `fold`, `bp`, `pd`, `ns`.
    pub fn label(self) -> &'static str {
        match self {
            SpecialKind::Fold => "fold",
            SpecialKind::BranchPoint => "bp",
            SpecialKind::PeriodDoubling => "pd",
            SpecialKind::NeimarkSacker => "ns",
        }
    }
}

/// One analysed point of a branch.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct BranchPoint {
    /// The continuation point (unknowns, `Omega`, tangent, ...).
    pub point: Point,
    /// The orbit.
    pub orbit: Orbit,
    /// Its Floquet multipliers and error bars.
    pub stability: StabilityReport,
    /// A-posteriori discretisation error (when the settings ask for it).
    pub error: Option<hb_core::newton::ErrorEstimate>,
}

impl BranchPoint {
    /// The excitation frequency `Omega` of the orbit.
    pub fn omega(&self) -> f64 {
        self.orbit.omega
    }
    /// The continuation parameter's value (`Omega` when continuing in `Omega`).
    pub fn parameter(&self) -> f64 {
        self.point.lambda
    }
}

/// A located special point.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SpecialPoint {
    /// Kind.
    pub kind: SpecialKind,
    /// The excitation frequency `Omega`.
    pub omega: f64,
    /// The continuation parameter's value (`Omega` when continuing in `Omega`).
    pub parameter: f64,
    /// The critical multiplier.
    pub multiplier: Complex<f64>,
    /// Argument of the critical multiplier (NS only, rad).
    pub angle: Option<f64>,
    /// Whether the location met the tolerance.
    pub located: bool,
    /// Location tolerance in the continuation parameter.
    pub tolerance: f64,
    /// The discretisation error of `parameter`: its first-order shift under twice the
    /// harmonics and twice the samples (`None` for branch points, folds in a model parameter,
    /// without error estimates, or when the refined system fails).
    pub error: Option<f64>,
    /// The special point lies between `points[after]` and `points[after + 1]` of its branch.
    pub after: usize,
    /// The located point.
    pub at: BranchPoint,
    /// Test-function value at the located point.
    pub test_value: f64,
}

/// How a branch ended.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum BranchEnd {
    /// Left the parameter range at this bound.
    Range(f64),
    /// Reached the step limit.
    MaxSteps,
    /// Stopped by the caller.
    Stopped,
    /// Closed on itself.
    ClosedLoop,
    /// Returned to the parent period (odd harmonics vanish) at this `Omega`: a PD point of the
    /// parent branch.
    Returned(f64),
    /// Reached, at this parameter value, the period-1 branch followed from the other end of the
    /// range (a second period-1 piece ends where it joins the first).
    Joined(f64),
    /// The continuation failed; the points so far are kept.
    Failed(#[cfg_attr(feature = "serde", serde(serialize_with = "as_message"))] ContError),
}

/// Wall time spent in the parts of a computation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Timings {
    /// Predictor-corrector steps (HB residuals, Jacobians, factorisations).
    pub continuation: std::time::Duration,
    /// Floquet multipliers of the branch points (on the analysis thread, alongside the
    /// continuation: not part of the wall time except through `waiting`).
    pub floquet: std::time::Duration,
    /// Location of special points (correctors and multipliers inside the bracket).
    pub location: std::time::Duration,
    /// Branch switching (doubled systems, null vectors, first corrector).
    pub switching: std::time::Duration,
    /// A-posteriori error estimates of the points (on the analysis thread, alongside the
    /// continuation, like `floquet`).
    pub estimates: std::time::Duration,
    /// The analysis of the points left when the continuation ended, on both threads: with
    /// `continuation`, `location` and `switching`, the wall time (zero when read from a
    /// result written before it existed).
    #[cfg_attr(feature = "serde", serde(default))]
    pub waiting: std::time::Duration,
}

impl Timings {
    /// The parts of the wall time it accounts for: continuation, waiting, location and
    /// switching (Floquet and the estimates run alongside).
    pub fn wall(&self) -> std::time::Duration {
        self.continuation + self.waiting + self.location + self.switching
    }
}

impl std::ops::AddAssign for Timings {
    fn add_assign(&mut self, o: Self) {
        self.continuation += o.continuation;
        self.floquet += o.floquet;
        self.location += o.location;
        self.switching += o.switching;
        self.estimates += o.estimates;
        self.waiting += o.waiting;
    }
}

/// A continued branch.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Branch {
    /// Where the time went.
    pub timings: Timings,
    /// Period in ball passages.
    pub period: usize,
    /// Discretisation.
    pub discretisation: Discretisation,
    /// Points in continuation order.
    pub points: Vec<BranchPoint>,
    /// Special points in continuation order.
    pub specials: Vec<SpecialPoint>,
    /// How it ended.
    pub end: BranchEnd,
    /// Steps the multipliers' step control could not resolve within its limits
    /// ([`super::MultiplierSteps`]).
    pub unresolved: Vec<Unresolved>,
}

/// A step of a branch that the multipliers' step control left unresolved: between the
/// parameters `from` and `to`, with the reason it would have been cut again.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Unresolved {
    /// The parameter at the step's first point.
    pub from: f64,
    /// The parameter at its second.
    pub to: f64,
    /// Why it is unresolved.
    pub reason: String,
}

/// Settings of branch computations.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BranchSettings {
    /// Continuation settings (`lambda` is `Omega`).
    pub cont: engine::Settings,
    /// Stability settings at every point.
    pub stability: StabilitySettings,
    /// Location tolerance in the continuation parameter (`1e-7 lambda_scale` by default:
    /// `1e-6` rad/s for the bearing).
    pub parameter_tolerance: f64,
    /// Odd-harmonic amplitude of the first point of a switched branch (scaled units).
    pub switch_amplitude: f64,
    /// Cross-check the multipliers with the other Floquet method at every point (by default
    /// only at special points; every point carries the accurate method's own error estimate).
    pub cross_check_every_point: bool,
    /// Give every point an a-posteriori discretisation error (one Newton correction on the
    /// refined discretisation, [`hb_core::newton::refined`]) and every located fold, PD and NS
    /// point its error bar ([`SpecialPoint::error`]).
    pub error_estimates: bool,
    /// The step control on the multipliers, after the continuation: [`super::MultiplierSteps`].
    pub multiplier_steps: super::MultiplierSteps,
}

impl BranchSettings {
    /// Defaults for continuation over `[lambda_min, lambda_max]`, with the scales derived from
    /// the range (see [`BranchSettings::scales_for`] for the unknowns' scale):
    /// `lambda_scale = 10^round(log10((lambda_max - lambda_min) / 50))` (10 rad/s for the
    /// bearing's 480..1000) and the location tolerance `1e-7 lambda_scale`. Powers of ten keep
    /// the path, and so every located point, unchanged under small changes of the inputs.
    pub fn new(lambda_min: f64, lambda_max: f64) -> Self {
        let lambda_scale = range_scale((lambda_max - lambda_min).abs());
        Self {
            cont: engine::Settings {
                ds: 0.2,
                ds_min: 1e-7,
                ds_max: 2.0,
                lambda_min,
                lambda_max,
                max_steps: 2000,
                tolerance: 1e-9,
                max_corrector_iterations: 8,
                max_angle: 0.3,
                max_lambda_step: f64::INFINITY,
                u_scale: 1e-7,
                lambda_scale,
            },
            stability: StabilitySettings::accurate(),
            parameter_tolerance: 1e-7 * lambda_scale,
            switch_amplitude: 0.02,
            cross_check_every_point: false,
            error_estimates: true,
            multiplier_steps: super::MultiplierSteps::default(),
        }
    }

    /// Sets the unknowns' scale from a solution `u0` of layout `lay`:
    /// `u_scale = 10^floor(log10(max(0.01 |means|_inf, |harmonics|_inf)))`. Along a branch the
    /// harmonics move and a static mean barely does, so the scale is that of the harmonics,
    /// but not below 1% of the mean (1e-7 m for the bearing, whose mean deflection is
    /// 2.1e-5 m); 1 when `u0` is zero. Powers of ten keep the path unchanged under small
    /// changes of the model.
    pub fn scales_for(mut self, u0: &[f64], lay: hb_core::Layout) -> Self {
        let (mut mean, mut harm) = (0.0_f64, 0.0_f64);
        for (i, v) in u0.iter().enumerate() {
            if i % lay.block() == 0 {
                mean = mean.max(v.abs());
            } else {
                harm = harm.max(v.abs());
            }
        }
        let m = (0.01 * mean).max(harm);
        self.cont.u_scale = if m > 0.0 && m.is_finite() {
            power_of_ten(m.log10().floor())
        } else {
            1.0
        };
        self
    }
}

/// The scale of a continuation parameter over a range of `width`:
/// `10^round(log10(width / 50))` (10 for the bearing's 480..1000 rad/s), 1 for a width that is
/// not finite and positive. Powers of ten keep the path, and so every located point, unchanged
/// under small changes of the inputs.
pub fn range_scale(width: f64) -> f64 {
    if width.is_finite() && width > 0.0 {
        power_of_ten((width / 50.0).log10().round())
    } else {
        1.0
    }
}

/// `10^e` for an integer-valued `e`, as the nearest double (`1e-7` exactly, which
/// `10f64.powf(-7.0)` is not).
pub fn power_of_ten(e: f64) -> f64 {
    format!("1e{}", e as i32)
        .parse()
        .expect("a decimal power of ten")
}

/// An error written as its message (results serialise; errors are not read back).
#[cfg(feature = "serde")]
fn as_message<S: serde::Serializer>(e: &ContError, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(e)
}
