//! The serde types of the model file (`hbcont.model`, schema version 1), from which its JSON
//! Schema is derived.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A matrix in one of the file's forms.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum MatrixSpec {
    /// `n` rows of `n` values.
    Dense(Vec<Vec<f64>>),
    /// `n` diagonal values.
    Diagonal(Vec<f64>),
    /// `[i, j, value]`, 0-based, duplicates summed.
    Triplets(Vec<(f64, f64, f64)>),
    /// A Matrix Market file (coordinate real general or symmetric), relative to the model file.
    MatrixMarket(String),
}

/// How a harmonic's amplitude scales with Omega.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Independent of Omega.
    #[default]
    Constant,
    /// Multiplied by `Omega^2` (unbalance).
    OmegaSquared,
}

/// One harmonic of the excitation.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct HarmonicSpec {
    /// Order `k >= 1` (of `phi`).
    pub k: f64,
    /// Cosine amplitude per dof name.
    #[serde(default)]
    pub cos: BTreeMap<String, f64>,
    /// Sine amplitude per dof name.
    #[serde(default)]
    pub sin: BTreeMap<String, f64>,
    /// Scaling with Omega.
    #[serde(default)]
    pub scale: Scale,
}

/// The excitation.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ExcitationSpec {
    /// Static force per dof name.
    #[serde(default)]
    pub constant: BTreeMap<String, f64>,
    /// Harmonic terms.
    #[serde(default)]
    pub harmonics: Vec<HarmonicSpec>,
}

/// One stiffness-modulation term.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ModulationSpec {
    /// Order `k >= 1`.
    pub k: f64,
    /// Relative cosine amplitude.
    #[serde(default)]
    pub cos: f64,
    /// Relative sine amplitude.
    #[serde(default)]
    pub sin: f64,
}

fn default_exponent() -> f64 {
    1.5
}

/// An element of the library (version 1), tagged by `type`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ElementSpec {
    /// Rotor-bearing force on two dofs.
    BallBearing(BallBearingSpec),
    /// `k(phi) u`.
    LinearSpring(LinearSpringSpec),
    /// `k(phi) max(u - gap, 0)`.
    UnilateralSpring(UnilateralSpringSpec),
    /// `k max(u - gap, 0)^exponent`.
    HertzContact(HertzContactSpec),
    /// Backlash.
    DeadZoneSpring(DeadZoneSpringSpec),
    /// `k u^3`.
    CubicSpring(CubicSpringSpec),
    /// `limit tanh(u' / velocity_scale)`.
    TanhFriction(TanhFrictionSpec),
}

/// Rotor-bearing force on two dofs.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct BallBearingSpec {
    /// `[x, y]` dof names.
    pub(super) dofs: Vec<String>,
    /// Number of balls.
    pub(super) balls: f64,
    /// Radial clearance.
    pub(super) clearance: f64,
    /// Contact stiffness.
    pub(super) contact_stiffness: f64,
    /// Contact exponent.
    #[serde(default = "default_exponent")]
    pub(super) exponent: f64,
}

/// `k(phi) u`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LinearSpringSpec {
    /// Direction.
    pub(super) direction: BTreeMap<String, f64>,
    /// Stiffness.
    pub(super) stiffness: f64,
    /// Modulation.
    #[serde(default)]
    pub(super) modulation: Vec<ModulationSpec>,
}

/// `k(phi) max(u - gap, 0)`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct UnilateralSpringSpec {
    /// Direction.
    pub(super) direction: BTreeMap<String, f64>,
    /// Gap.
    pub(super) gap: f64,
    /// Stiffness.
    pub(super) stiffness: f64,
    /// Modulation.
    #[serde(default)]
    pub(super) modulation: Vec<ModulationSpec>,
}

/// `k max(u - gap, 0)^exponent`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct HertzContactSpec {
    /// Direction.
    pub(super) direction: BTreeMap<String, f64>,
    /// Gap.
    pub(super) gap: f64,
    /// Stiffness.
    pub(super) stiffness: f64,
    /// Exponent.
    pub(super) exponent: f64,
}

/// Backlash.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct DeadZoneSpringSpec {
    /// Direction.
    pub(super) direction: BTreeMap<String, f64>,
    /// Half-width.
    pub(super) gap: f64,
    /// Stiffness.
    pub(super) stiffness: f64,
    /// Modulation.
    #[serde(default)]
    pub(super) modulation: Vec<ModulationSpec>,
}

/// `k u^3`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CubicSpringSpec {
    /// Direction.
    pub(super) direction: BTreeMap<String, f64>,
    /// Stiffness.
    pub(super) stiffness: f64,
}

/// `limit tanh(u' / velocity_scale)`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TanhFrictionSpec {
    /// Direction.
    pub(super) direction: BTreeMap<String, f64>,
    /// Friction force limit.
    pub(super) limit: f64,
    /// Velocity scale.
    pub(super) velocity_scale: f64,
}

/// The default Omega range.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OmegaSpec {
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
    /// Unit label (free text, default `rad/s`).
    #[serde(default)]
    pub unit: Option<String>,
}

/// The model file, version 1.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// `"hbcont.model"`.
    pub schema: String,
    /// `1`.
    pub schema_version: u32,
    /// Free text.
    #[serde(default)]
    pub name: Option<String>,
    /// Dof names.
    pub dofs: Vec<String>,
    /// `M` (required).
    pub mass: MatrixSpec,
    /// `C`.
    #[serde(default)]
    pub damping: Option<MatrixSpec>,
    /// `K`.
    #[serde(default)]
    pub stiffness: Option<MatrixSpec>,
    /// `G` (multiplied by Omega).
    #[serde(default)]
    pub gyroscopic: Option<MatrixSpec>,
    /// Excitation.
    #[serde(default)]
    pub excitation: ExcitationSpec,
    /// Nonlinear elements.
    #[serde(default)]
    pub elements: Vec<ElementSpec>,
    /// Default Omega range.
    #[serde(default)]
    pub omega: Option<OmegaSpec>,
}
